"""SimRobot: frames resampled from frame sources, actions recorded with a simulated clock."""

from __future__ import annotations

import subprocess
import sys
from typing import Iterator

import numpy as np
import pytest

from agent.robots import LOUD_VOLUME, QUIET_VOLUME, ROBOTS, Robot, make_robot
from agent.robots.sim import SimRobot, sweep_keyframes
from normbot.errors import RobotError
from perception.types import Frame


class ListSource:
    """A FrameSource over solid-colour frames with given timestamps; counts its passes."""

    def __init__(self, values: list[int], times: list[float] | None = None, name: str = "list") -> None:
        self.values = values
        self.times = times if times is not None else [float(i) for i in range(len(values))]
        self.name = name
        self.passes = 0

    def frames(self) -> Iterator[Frame]:
        self.passes += 1
        for v, t in zip(self.values, self.times):
            yield Frame(image=np.full((4, 6, 3), v, np.uint8), t=t, origin=f"{self.name}:{v}")


def values(frames: list[Frame]) -> list[int]:
    return [int(f.image[0, 0, 0]) for f in frames]


def test_registry_and_protocol() -> None:
    assert set(ROBOTS) >= {"sim", "pepper"}
    robot = make_robot("sim", source=ListSource([1]))
    assert isinstance(robot, Robot) and robot.name == "sim"
    assert isinstance(make_robot("pepper", qi_url="tcp://127.0.0.1:1"), Robot)
    with pytest.raises(RobotError, match="unknown robot"):
        make_robot("nao")


def test_importing_the_package_pulls_in_neither_qi_nor_cv2() -> None:
    code = ("import sys, agent.robots, agent.robots.sim, agent.robots.pepper, "
            "agent.robots.pepper_channel, agent.commands.sim_pepper; "
            "print('qi' in sys.modules, 'cv2' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_capture_cycles_a_short_source_and_records_the_sweep() -> None:
    robot = SimRobot(ListSource([10, 20, 30]))
    robot.setup()
    frames = robot.capture(duration_s=4.0, fps=2.0)
    # timestamps 0,1,2 s at 2 fps: each source frame once per pass, the source cycled
    assert values(frames) == [10, 20, 30, 10, 20, 30, 10, 20]
    assert [f.t for f in frames] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5]
    assert all(f.image.dtype == np.uint8 and f.image.shape == (4, 6, 3) for f in frames)
    motion = [e for e in robot.actions_log if e["action"] == "motion"]
    angles, times = sweep_keyframes(4.0)
    assert motion == [{"action": "motion", "t": 0.0, "method": "angleInterpolation",
                       "joint": "HeadYaw", "angles": angles, "times": times}]
    assert angles[0] > 0 > angles[1] and angles[2] == 0.0  # centre -> left -> right -> centre
    assert robot.clock_s == pytest.approx(4.0)


def test_capture_subsamples_a_dense_source_by_timestamp() -> None:
    source = ListSource(list(range(100)), [i / 10 for i in range(100)])  # 10 fps for 10 s
    frames = SimRobot(source).capture(duration_s=3.0, fps=2.0)
    assert values(frames) == [0, 5, 10, 15, 20, 25]
    assert source.passes == 1


def test_untimed_frames_are_taken_in_order() -> None:
    frames = SimRobot(ListSource([1, 2, 3], [0.0, 0.0, 0.0])).capture(2.0, 2.0)
    assert values(frames) == [1, 2, 3, 1]


def test_watch_has_no_sweep_and_arrive_switches_the_source() -> None:
    robot = SimRobot({"kitchen": ListSource([1]), "office": ListSource([2])})
    robot.arrive("kitchen")
    assert values(robot.watch(1.0)) == [1, 1]
    robot.arrive("office")
    assert values(robot.capture(0.5, 2.0, sweep=False)) == [2]
    assert not [e for e in robot.actions_log if e["action"] == "motion"]
    assert robot.actions_log[-1]["location"] == "office"
    robot.arrive("garden")
    with pytest.raises(RobotError, match="garden"):
        robot.capture(1.0, 2.0)


def test_errors_name_the_problem() -> None:
    with pytest.raises(RobotError, match="no frame source"):
        SimRobot().capture(1.0, 2.0)
    with pytest.raises(RobotError, match="yielded no frames"):
        SimRobot(ListSource([])).capture(1.0, 2.0)
    with pytest.raises(RobotError, match="fps"):
        SimRobot(ListSource([1])).capture(1.0, 0.0)
    with pytest.raises(RobotError, match="volume"):
        SimRobot().say("hi", volume=1.5)


def test_speech_listen_walk_are_recorded_in_order_with_volume() -> None:
    robot = SimRobot(heard=["yes"], volume=0.5)
    robot.say("hello")
    robot.say("LOUD", volume=LOUD_VOLUME)
    robot.say("still loud")
    robot.say("quiet", volume=QUIET_VOLUME)
    assert robot.listen(2.0) == "yes"
    assert robot.listen(1.0) is None
    robot.walk(0.7, 0.0, 0.5)
    robot.close()
    robot.close()
    log = robot.actions_log
    assert [(e["action"], e.get("text"), e.get("volume")) for e in log if e["action"] == "say"] == [
        ("say", "hello", 0.5), ("say", "LOUD", LOUD_VOLUME), ("say", "still loud", LOUD_VOLUME),
        ("say", "quiet", QUIET_VOLUME)]
    assert [e["heard"] for e in log if e["action"] == "listen"] == ["yes", None]
    assert [e for e in log if e["action"] == "walk"][0] | {"t": 0} == {
        "action": "walk", "t": 0, "x": 0.7, "y": 0.0, "theta": 0.5}
    assert [e["action"] for e in log].count("close") == 1
    times = [e["t"] for e in log]
    assert times == sorted(times) and times[-1] > 3.0  # simulated time, no sleeping


def test_deterministic() -> None:
    def run() -> list[dict]:
        robot = SimRobot(ListSource([3, 4]))
        robot.capture(2.0, 3.0)
        robot.say("x", volume=0.2)
        return robot.actions_log

    assert run() == run()
