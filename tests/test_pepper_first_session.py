"""Issue 29: a real robot's first session, as the NAOqi documentation says Pepper behaves, met
over a real libqi connection to sim-pepper (fast clocks): a void moveTo and its MoveFailed, the
head left pitched by basic awareness, what a killed session leaves changed (put back by the next
one, killed at random instants), answers outside the question's words, a fall mid-sweep and the
other safety states, "connection" in a service's error, one scripted word per listen."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

qi = pytest.importorskip("qi")
cv2 = pytest.importorskip("cv2")

from agent.robots.naoqi_sim import SimPepperServer  # noqa: E402
from agent.robots.pepper import PepperRobot  # noqa: E402
from agent.robots.pepper_channel import PepperChannel  # noqa: E402
from agent.robots.pepper_safety import RobotStoppedError  # noqa: E402
from agent.state import RobotKeep  # noqa: E402
from normbot.errors import RobotConnectionError, RobotError, SessionEnded  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture()
def photos(tmp_path: Path) -> Path:
    folder = tmp_path / "room"
    folder.mkdir()
    for i in range(2):
        assert cv2.imwrite(str(folder / f"{i}.jpg"), np.full((60, 80, 3), 40 * (i + 1), np.uint8))
    return folder


def sim(photos: Path, **options: Any) -> SimPepperServer:
    options.setdefault("time_scale", 0.0)
    return SimPepperServer(images=photos, listen_url="tcp://127.0.0.1:0", **options)


def robot_on(server: SimPepperServer, **options: Any) -> PepperRobot:
    options.setdefault("autonomous_life", "keep")
    robot = PepperRobot(server.url, connect_timeout_s=5.0, call_timeout_s=5.0, **options)
    robot.setup()
    return robot


def calls(server: SimPepperServer, name: str) -> list[dict[str, Any]]:
    return [e for e in server.log if f"{e['service']}.{e['method']}" == name]


# -- 1. a walk that did not finish is not done --------------------------------------------------------

def test_a_refused_or_interrupted_walk_is_not_done_though_moveto_returns_nothing(photos):
    with sim(photos, obstacle_m=1.0) as server:
        robot = robot_on(server)
        try:
            assert robot.walk(0.5, 0.0) is True  # arrives
            assert robot.walk(2.0, 0.0) is False  # the obstacle at 1 m: MoveFailed, odometry short
            server.set_hatch(True)
            assert robot.walk(0.3, 0.0) is False  # the hatch open: refused before it starts
            server.set_hatch(False)
            assert robot.walk(0.3, 0.0) is True
        finally:
            robot.close()
        failed = calls(server, "ALMotion.moveFailed")
    walks = [a for a in robot.actions_log if a["action"] == "walk"]
    assert [w["done"] for w in walks] == [True, False, False, True]
    assert "stopped on the way" in walks[1]["why"] and "refused before it started" in walks[2]["why"]
    assert [f["args"]["status"] for f in failed] == [1, 0]


# -- 2. Autonomous Life kept: its words and its head ---------------------------------------------------

def test_a_sweep_after_awareness_looked_up_at_a_face_shows_the_room_not_the_ceiling(photos):
    with sim(photos) as server:  # Autonomous Life "solitary", basic awareness on
        robot = robot_on(server)
        try:
            robot.capture(0.5, 4.0)  # awareness is paused, then resumed: it looks up at its person
            assert server.body.angles["HeadPitch"] < -0.2
            seen = len(server.body.frame_heads)
            robot.capture(0.5, 4.0)
        finally:
            robot.close()
        heads = server.body.frame_heads[seen:]
    assert heads and all(abs(pitch) < 0.05 for _, pitch in heads)  # every frame level


def test_words_from_another_grammar_or_outside_the_question_are_asked_again(photos):
    with sim(photos) as server:
        robot = robot_on(server)
        printed: list[str] = []
        channel = PepperChannel(robot, speech=True, timeout_s=2.0, input_fn=lambda p: "no",
                                print_fn=printed.append)
        heard = iter(["hello", "I don't know", "yes"])  # ALDialog's "hello", a phrase off the list

        def speak(entry: dict[str, Any]) -> None:
            if (entry["service"], entry["method"]) == ("ALSpeechRecognition", "subscribe"):
                word = next(heard, None)
                if word is not None:
                    import threading
                    threading.Timer(0.05, server.hear, (word, 0.9)).start()

        server._recorder.on_record = speak
        try:
            assert channel.ask("Can I talk loudly here?") == "yes"
        finally:
            robot.close()
        got = calls(server, "ALSpeechRecognition.heard")
    assert [g["args"]["word"] for g in got] == ["hello", "no", "yes"]  # what the engine said
    assert got[1]["args"]["confidence"] < 0.5  # "I don't know" came back as "no", unsure
    asked_again = [p for p in printed if "not taken, asked again" in p]
    assert len(asked_again) == 2 and "'hello' is not one of" in asked_again[0]
    assert "under 0.5" in asked_again[1]
    assert [t for s, t in channel.transcript if s == "human"] == ["yes"]


def test_q_typed_at_a_question_ends_the_session(photos):
    with sim(photos) as server:
        robot = robot_on(server)
        channel = PepperChannel(robot, input_fn=lambda p: "q", print_fn=lambda t: None)
        try:
            with pytest.raises(SessionEnded, match="typed at a question"):
                channel.ask("Can I walk here?")
        finally:
            robot.close()


# -- 3. a killed session leaves the robot as it was found ---------------------------------------------

KILLED = textwrap.dedent("""
    import sys, time
    from agent.robots.pepper import PepperRobot
    robot = PepperRobot(sys.argv[1], keep=sys.argv[2], autonomous_life="keep", connect_timeout_s=5.0)
    robot.setup()
    print("ready", flush=True)
    while True:
        robot.say("Hello there, this is quiet", volume=0.35)
        robot.capture(0.4, 5.0)
        robot.recognize(["yes", "no"], 0.2)
""")


def test_a_session_killed_at_random_instants_is_put_back_by_the_next(photos, tmp_path):
    rng = random.Random(29)
    script = tmp_path / "killed.py"
    script.write_text(KILLED)
    keep = tmp_path / "state" / RobotKeep.NAME
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with sim(photos, time_scale=0.5, volume=1.0, tts_language="Japanese", asr_language="French") as server:
        # two instants after the session is set up (mid-speech, mid-capture or mid-listen), and
        # one from the process's start (during its imports, its connection or its setup)
        instants = [("ready", rng.uniform(0.05, 1.5)) for _ in range(2)]
        instants += [("start", rng.uniform(0.3, 2.5))]
        for since, kill_after in instants:
            proc = subprocess.Popen([sys.executable, str(script), server.url, str(keep)], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                if since == "ready":
                    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready", proc.stderr
                time.sleep(kill_after)
            finally:
                proc.send_signal(signal.SIGKILL)
                proc.wait(10)
            record = RobotKeep(keep).read()
            if since == "ready":  # what the robot had is on disk before anything was changed
                assert record is not None
            if record is not None:
                assert record["before"]["gain"] == 1.0 and record["before"]["tts_language"] == "Japanese"
            robot = robot_on(server, keep=keep)  # the next session puts it back first, then records
            assert robot.changes.before is not None and robot.changes.before["gain"] == 1.0  # not the 0.35 left
            assert robot.changes.before["asr_language"] == "French" and robot.changes.before["awareness_paused"] is False
            robot.close()
            assert not keep.exists()
            tts = server._served[SimPepperServer.SERVICES.index("ALTextToSpeech")]
            asr = server._served[SimPepperServer.SERVICES.index("ALSpeechRecognition")]
            assert tts.getVolume() == pytest.approx(1.0) and tts.getLanguage() == "Japanese"
            assert asr.getLanguage() == "French" and not asr._subscribers and not asr._grammar
            assert server.body.awareness_paused is False and server.body.life == "solitary"
            video = server._served[SimPepperServer.SERVICES.index("ALVideoDevice")]
            assert not [h for h in video.getSubscribers() if h.startswith("normbot")]
            del tts, asr, video  # qi must be able to free the services when the server stops


def test_a_record_held_by_a_running_session_is_not_put_back(photos, tmp_path):
    keep = RobotKeep(tmp_path / RobotKeep.NAME)
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        keep.write("tcp://x", {"gain": 0.2})
        record = keep.read()
        assert record is not None
        record["pid"], record["process_start"] = proc.pid, None
        keep.path.write_text(__import__("json").dumps(record))
        with sim(photos) as server:
            with pytest.raises(RobotError, match="still runs"):
                robot_on(server, keep=keep.path)
            assert calls(server, "ALTextToSpeech.setVolume") == []
    finally:
        proc.kill()
        proc.wait()


# -- 6. safety states during a session -----------------------------------------------------------------

def test_a_robot_that_falls_mid_sweep_stops_the_session_and_says_it_in_one_line(photos):
    notices: list[str] = []
    with sim(photos, fall_at_frame=3) as server:
        robot = robot_on(server, notify=notices.append)
        try:
            with pytest.raises(RobotStoppedError, match="Pepper fell") as stopped:
                robot.capture(2.0, 5.0)
            assert isinstance(stopped.value, RobotConnectionError)  # saved, exit 3, resumable
            with pytest.raises(RobotStoppedError):
                robot.say("I think this is a kitchen")  # nothing said about a sweep that failed
        finally:
            robot.close()
        said = calls(server, "ALTextToSpeech.say")
        frames = len(server.body.frame_heads)
    assert said == [] and frames < 10  # the capture stopped within a few frames of the fall
    fell = [n for n in notices if "fell" in n]
    assert len(fell) == 1 and "\n" not in fell[0]
    assert not any(a["action"] == "capture" for a in robot.actions_log)


@pytest.mark.parametrize("happen", ["chest_double_click", "battery", "heat"])
def test_rest_a_low_battery_or_a_hot_motor_stop_before_the_next_action(photos, happen):
    with sim(photos) as server:
        robot = robot_on(server)
        try:
            robot.say("Hello")
            if happen == "battery":
                server.set_battery(10)
            elif happen == "heat":
                server.heat("WheelFL")
            else:
                server.chest_double_click()
            deadline = time.monotonic() + 3
            while robot.safety.reason is None and time.monotonic() < deadline:  # type: ignore[union-attr]
                time.sleep(0.02)
            with pytest.raises(RobotStoppedError, match="run again"):
                robot.walk(0.3, 0.0)
        finally:
            robot.close()
        moves = calls(server, "ALMotion.moveTo")
    assert moves == []  # the walk was not even tried


# -- 8. operator details -------------------------------------------------------------------------------

def test_an_error_that_speaks_of_a_connection_is_not_a_lost_link_while_the_session_is_up(photos):
    with sim(photos) as server:
        robot = robot_on(server)
        try:
            with pytest.raises(RobotError) as raised:  # NAOqi's own error text, the link is fine
                robot.call("ALTextToSpeech", "setLanguage", "connection-socket")
            assert not isinstance(raised.value, RobotConnectionError)
            robot.say("still here")
        finally:
            robot.close()


def test_each_scripted_word_is_heard_at_its_own_listen(photos):
    with sim(photos) as server:
        server.hear("yes")
        server.hear("no")
        robot = robot_on(server)
        try:
            assert robot.recognize(["yes", "no"], 2.0) == "yes"
            assert robot.recognize(["yes", "no"], 2.0) == "no"
        finally:
            robot.close()


# -- 4. the pre-flight check ---------------------------------------------------------------------------

def test_the_check_reads_what_the_robot_is_in_and_says_what_to_do(photos, tmp_path):
    from agent.robots.pepper_check import preflight

    def rows(server: SimPepperServer, **options: Any) -> dict[str, tuple[bool, str]]:
        robot = PepperRobot(server.url, connect_timeout_s=5.0, keep=tmp_path / RobotKeep.NAME)
        robot.connect()
        try:
            return {item: (ok, text) for item, ok, text in preflight(robot, **options)}
        finally:
            robot.close()

    with sim(photos) as server:
        ready = rows(server, tablet=False)
        changed = {e["method"] for e in server.log} & {"setState", "setVolume", "setLanguage", "wakeUp"}
    assert all(ok for ok, _ in ready.values()) and "tablet wi-fi" not in ready and changed == set()
    assert ready["wake"] == (True, "at rest: the session wakes it up (stand clear of it)")
    with sim(photos, battery=12, hatch_open=True, tts_language="Japanese") as server:
        server.heat("WheelFL")
        server.fall()
        found = rows(server, tablet=True)
    for item, words in (("autonomous life", "'safeguard'"), ("fallen", "set it upright"),
                        ("battery", "12 %: below 20 %, charge it"), ("power hatch", "close the power hatch"),
                        ("temperature", "let the robot cool down")):
        assert found[item][0] is False and words in found[item][1], (item, found[item])
    assert found["voice"] == (True, "Japanese: set to English for the session, and put back at its end")
    assert "tablet wi-fi" in found


# -- 7. the tablet's page can vanish ---------------------------------------------------------------------

def test_the_page_gone_from_the_tablet_is_shown_again_and_a_page_that_never_loads_is_said(photos):
    import threading
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    loaded: list[float] = []

    class Page(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            loaded.append(time.monotonic())
            self.send_response(200)
            self.end_headers()
            self.wfile.write(b"<html>normbot</html>")

        def log_message(self, *args: Any) -> None:
            pass

    web = ThreadingHTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=web.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{web.server_port}/"
    said: list[str] = []
    try:
        with sim(photos, strict_tablet=False) as server:  # this tablet reaches this machine's page
            robot = robot_on(server, notify=said.append)
            robot.tablet_loaded_at = lambda: loaded[-1] if loaded else None
            robot.tablet_load_s = 0.5
            try:
                robot.show_webview(url)
                robot.arrive("loc-1")
                assert len(calls(server, "ALTabletService.showWebview")) == 1  # still there
                server.tablet_sleep()  # the tablet slept while the robot was brought to the next place
                robot.arrive("loc-2")
                server.tablet_taken("the Launchpad")
                robot.arrive("loc-3")
                time.sleep(1.0)
                assert robot.tablet.blank is None  # each page shown reported in
            finally:
                robot.close()
            shown = calls(server, "ALTabletService.showWebview")
        assert len(shown) == 3 and len([s for s in said if "shown again" in s]) == 2
        with sim(photos) as server:  # strict: the loopback is the tablet's own, a blank page
            robot = robot_on(server, notify=said.append)
            robot.tablet_loaded_at = lambda: None
            robot.tablet_load_s = 0.3
            try:
                assert robot.show_webview(url) is True
                time.sleep(1.0)
            finally:
                robot.close()
        blank = [s for s in said if "blank page" in s]
        assert len(blank) == 1 and "loopback" in blank[0] and "--web-host" in blank[0]
    finally:
        web.shutdown()


def test_the_sim_pepper_console_makes_things_happen_to_the_robot(photos):
    from agent.commands.sim_pepper import happen

    with sim(photos) as server:
        assert happen(server, "battery 10") == "!battery 10 done" and server.body.battery == 10
        assert happen(server, "hatch open") == "!hatch open done" and server.body.hatch_open
        assert happen(server, "fall") == "!fall done" and server.body.life == "safeguard"
        assert happen(server, "upright") == "!upright done" and server.body.life == "solitary"
        assert happen(server, "tablet-sleep") == "!tablet-sleep done"
        assert happen(server, "jump").startswith("unknown !jump")


def test_a_robot_already_fallen_or_in_safeguard_is_refused_at_setup_and_left_as_it_was(photos, tmp_path):
    keep = tmp_path / RobotKeep.NAME
    with sim(photos) as server:
        server.fall()
        with pytest.raises(RobotStoppedError, match="safeguard"):
            robot_on(server, keep=keep)
        changed = {e["method"] for e in server.log} & {"setVolume", "setLanguage", "setState", "wakeUp"}
    assert changed == set() and not keep.exists()
