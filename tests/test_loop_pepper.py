"""The whole loop on the `pepper` backend, over a real qi connection to the simulated Pepper."""

from pathlib import Path

import numpy as np
import pytest

qi = pytest.importorskip("qi")
cv2 = pytest.importorskip("cv2")

from agent.behaviour import parse_behaviour  # noqa: E402
from agent.loop import Agent, AgentConfig, Visit  # noqa: E402
from agent.robots.naoqi_sim import SimPepperServer  # noqa: E402
from agent.robots.pepper import PepperRobot  # noqa: E402
from agent.robots.pepper_channel import PepperChannel  # noqa: E402
from agent.session import Session, tour_places  # noqa: E402
from agent.state import StateDir  # noqa: E402
from dialogue import make_policy  # noqa: E402
from knowledge import NormKB  # noqa: E402
from normbot.errors import RobotConnectionError  # noqa: E402
from perception import CBCLPR, make_extractor  # noqa: E402


@pytest.fixture(scope="module")
def extractor():
    return make_extractor("efficientnet_lite0")


def write_photos(folder: Path, seed: int) -> Path:
    folder.mkdir()
    rng = np.random.default_rng(seed)
    for i in range(3):  # textured photos, distinct per folder
        image = (rng.random((240, 320, 3)) * 255).astype(np.uint8)
        image[:, : 100 + 60 * i] = (40 * seed, 200 - 30 * seed, 90)
        assert cv2.imwrite(str(folder / f"{i}.jpg"), image)
    return folder


def test_a_session_on_pepper_over_qi(tmp_path, extractor):
    photos = write_photos(tmp_path / "kitchen", 1)
    replies = iter(["kitchen", "yes", "yes", "yes", "yes"])  # name, read-back, three norm answers
    with SimPepperServer(images=photos, listen_url="tcp://127.0.0.1:0", time_scale=0.0) as server:
        robot = PepperRobot(server.url, connect_timeout_s=5.0)
        robot.setup()
        channel = PepperChannel(robot, input_fn=lambda prompt: next(replies), print_fn=lambda text: None)
        state = StateDir(tmp_path / "state")
        agent = Agent(robot, channel, NormKB(), make_policy("random", seed=0),
                      model=CBCLPR(extractor=extractor.name), extractor=extractor,
                      config=AgentConfig(clip_s=3.0, fps=2.0, ask_uncertain=False), state=state)
        behaviour = parse_behaviour([{"speak": "Hello kitchen"}, {"walk": [0.5, 0, 0]}])
        report = agent.visit(Visit("kitchen-1", behaviour=behaviour))
        log = server.log
        robot.close()
    assert report.prediction == "unknown" and report.label == "kitchen"
    calls = [f"{e['service']}.{e['method']}" for e in log]
    assert "ALVideoDevice.subscribeCamera" in calls and "ALVideoDevice.unsubscribe" in calls
    perceived = [e for e in agent.events.events if e["event"] == "perceived"]
    assert perceived[0]["frames"] == 6  # 3 s at 2 fps, through getImageRemote over qi
    assert "ALMotion.angleInterpolation" in calls  # the head sweep
    said = [e for e in log if f"{e['service']}.{e['method']}" == "ALTextToSpeech.say"]
    assert any("What is it called" in str(e.get("args")) for e in said)
    assert state.kb.exists() and state.model.exists()
    walk_permitted = report.decisions["walk"].permitted
    assert ("ALMotion.moveTo" in calls) == walk_permitted
    speech = [o for o in report.outcomes if o.step.kind == "speak"][0]
    if speech.action in ("talkLoudly", "talkQuietly"):
        assert "ALTextToSpeech.setVolume" in calls


def test_a_killed_robot_connection_saves_and_says_so(tmp_path, extractor):
    photos = write_photos(tmp_path / "office", 2)
    server = SimPepperServer(images=photos, listen_url="tcp://127.0.0.1:0", time_scale=0.0)
    server.start()
    robot = PepperRobot(server.url, connect_timeout_s=5.0)
    robot.setup()
    state = StateDir(tmp_path / "state")
    kb = NormKB()
    kb.add_answer("office", "walk", "P", True)
    agent = Agent(robot, PepperChannel(robot, input_fn=lambda p: "yes", print_fn=lambda t: None), kb,
                  make_policy("random"), model=CBCLPR(extractor=extractor.name), extractor=extractor,
                  config=AgentConfig(clip_s=2.0), state=state)
    server.stop()
    lost = Session(agent).run(tour_places([Visit("office-1")]))
    assert lost.outcome == "lost" and isinstance(lost.error, RobotConnectionError)
    assert NormKB.load(state.kb).read.interval("office", "walk") == (1.0, 1.0)  # saved on the way out
    robot.close()
