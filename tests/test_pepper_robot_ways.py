"""Issue 20: what a real Pepper does that normbot must cope with, reproduced by the simulated Pepper
(on by default) and met by whole sessions over a real libqi connection: the recogniser's grammar
error, Autonomous Life and basic awareness, the tablet's reach, camera subscribers, the master
volume, an interrupted walk, a link that goes dead, and NAOqi 2.9's secure port."""

from __future__ import annotations

import json
import socket
import threading
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pytest

qi = pytest.importorskip("qi")
cv2 = pytest.importorskip("cv2")

from agent.behaviour import parse_behaviour  # noqa: E402
from agent.loop import Agent, AgentConfig, Visit  # noqa: E402
from agent.robots.base import LOUD_VOLUME, QUIET_VOLUME  # noqa: E402
from agent.robots.naoqi_sim import SimPepperServer  # noqa: E402
from agent.robots.pepper import PepperRobot  # noqa: E402
from agent.robots.pepper_channel import PepperChannel  # noqa: E402
from agent.state import StateDir  # noqa: E402
from dialogue import make_policy  # noqa: E402
from knowledge import NormKB  # noqa: E402
from normbot.errors import RobotConnectionError, RobotError  # noqa: E402
from perception import CBCLPR, make_extractor  # noqa: E402

#: Hang guard for a session in a thread: it must end, however it ends (not a speed check).
ENDS_WITHIN_S = 120


@pytest.fixture(scope="module")
def extractor():
    return make_extractor("efficientnet_lite0")


@pytest.fixture()
def photos(tmp_path: Path) -> Path:
    folder = tmp_path / "kitchen"
    folder.mkdir()
    rng = np.random.default_rng(1)
    for i in range(3):
        image = (rng.random((240, 320, 3)) * 255).astype(np.uint8)
        image[:, : 100 + 60 * i] = (40, 170, 90)
        assert cv2.imwrite(str(folder / f"{i}.jpg"), image)
    return folder


class Speaker:
    """Says the next word each time the robot's recogniser is subscribed (a person answering)."""

    def __init__(self, words: Iterable[str] = ()) -> None:
        self.words = list(words)
        self.server: SimPepperServer | None = None

    def __call__(self, entry: dict[str, Any]) -> None:
        if (entry["service"], entry["method"]) == ("ALSpeechRecognition", "subscribe") and self.words:
            threading.Timer(0.05, self.server.hear, (self.words.pop(0),)).start()  # type: ignore[union-attr]


def sim(photos: Path, speaker: Speaker | None = None, **options: Any) -> SimPepperServer:
    server = SimPepperServer(images=photos, listen_url="tcp://127.0.0.1:0", time_scale=0.0,
                             on_record=speaker, **options)
    if speaker is not None:
        speaker.server = server
    return server


class Session:
    """One place visited by the whole agent on a PepperRobot over qi; typed replies from `typed`."""

    def __init__(self, server: SimPepperServer, tmp_path: Path, extractor: Any, *, typed: Iterable[str] = (),
                 speech: bool = False, behaviour: list | None = None, kb: NormKB | None = None,
                 budget: int = 2, printed: list[str] | None = None, **robot_options: Any) -> None:
        self.robot = PepperRobot(server.url, connect_timeout_s=5.0, **robot_options)
        self.typed = iter(typed)
        self.printed = printed if printed is not None else []
        self.state = StateDir(tmp_path / "state")
        self.channel = PepperChannel(self.robot, speech=speech, timeout_s=2.0, input_fn=self._type,
                                     print_fn=self.printed.append)
        self.kb = kb or NormKB()
        self.behaviour = parse_behaviour(behaviour if behaviour is not None else [{"speak": "Hello"}])
        self.budget = budget
        self.extractor = extractor

    def _type(self, prompt: str) -> str:
        return next(self.typed)

    def visit(self, place: str = "kitchen-1") -> Any:
        self.robot.setup()
        agent = Agent(self.robot, self.channel, self.kb, make_policy("random", seed=0),
                      model=CBCLPR(extractor=self.extractor.name), extractor=self.extractor,
                      config=AgentConfig(clip_s=2.0, fps=2.0, budget=self.budget, ask_uncertain=False),
                      state=self.state, notify=lambda text: None)
        try:
            return agent.visit(Visit(place, behaviour=self.behaviour))
        finally:
            agent.stop()
            self.robot.close()


def calls(log: list[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    return [e for e in log if f"{e['service']}.{e['method']}" == name]


# -- 1. speech vocabulary ---------------------------------------------------------------------------

def test_spoken_answers_all_session_long_despite_the_grammar_error(photos, tmp_path, extractor):
    """A repeated setVocabulary raises NuanceContext's error on the robot: the session used to end
    at the second yes/no question."""
    speaker = Speaker(["yes", "yes", "no"])  # the read-back, then two norm questions
    with sim(photos, speaker) as server:
        session = Session(server, tmp_path, extractor, typed=["kitchen"], speech=True)
        report = session.visit()
        log = server.log
    assert report.label == "kitchen" and len(report.questions) == 2
    assert [a for _, a in session.channel.transcript if _ == "human"][-3:] == ["yes", "yes", "no"]
    assert speaker.words == []  # all three were heard, none typed
    vocab = [e["method"] for e in log if e["method"] in ("setVocabulary", "removeAllContext")]
    assert vocab[0] == "setVocabulary" and not any(
        a == b == "setVocabulary" for a, b in zip(vocab, vocab[1:]))  # never twice without a removal


def test_a_recogniser_error_falls_back_to_the_keyboard_in_one_line(photos, tmp_path, extractor):
    """Speech recognition that fails (here: a language the robot has not installed) is said once,
    and the answers are typed; the session goes on to its end."""
    with sim(photos) as server:
        session = Session(server, tmp_path, extractor, typed=["kitchen", "yes", "yes", "no"], speech=True,
                          language="Klingon")
        report = session.visit()
    assert report.label == "kitchen" and len(report.questions) == 2
    failed = [line for line in session.printed if "speech recognition" in line and "typed" in line]
    assert len(failed) == 1 and "Klingon" in failed[0] and "\n" not in failed[0]


# -- 2. Autonomous Life and basic awareness ---------------------------------------------------------

def _during_captures(log: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Entries recorded while a camera subscription was open."""
    inside, out = False, []
    for e in log:
        if e["method"] == "subscribeCamera":
            inside = True
        elif e["method"] == "unsubscribe" and e["service"] == "ALVideoDevice":
            inside = False
        elif inside:
            out.append(e)
    return out


def test_basic_awareness_keeps_the_head_still_while_the_robot_looks(photos, tmp_path, extractor):
    """In Autonomous Life's solitary state the head turned to people during watch() and after the
    sweep; normbot pauses basic awareness while it looks and restores it at the end."""
    kb = NormKB()
    kb.add_answer("kitchen", "watch", "P", True)
    with sim(photos) as server:
        session = Session(server, tmp_path, extractor, typed=["kitchen", "yes", "yes", "yes"], kb=kb,
                          behaviour=[{"watch": 1}], autonomous_life="keep")
        report = session.visit()
        log = server.log
        paused_at_end, life_at_end = server.body.awareness_paused, server.body.life
    assert [o.executed for o in report.outcomes if o.action == "watch"] == [True]
    assert len(calls(log, "ALVideoDevice.subscribeCamera")) == 2  # the sweep, then watch
    turned = [e for e in _during_captures(log) if e["method"] == "headTurned"]
    assert turned == [], turned
    assert calls(log, "ALBasicAwareness.pauseAwareness") and not paused_at_end and life_at_end == "solitary"
    assert calls(log, "ALAutonomousLife.setState") == []  # kept, as asked


def test_autonomous_life_disabled_when_asked_and_restored(photos, tmp_path, extractor):
    questions: list[str] = []
    with sim(photos) as server:
        session = Session(server, tmp_path, extractor, typed=["kitchen", "yes", "yes", "yes"],
                          autonomous_life=None, ask=lambda q: questions.append(q) or True)
        session.visit()
        log = server.log
        life_at_end = server.body.life
    assert len(questions) == 1 and "solitary" in questions[0]
    states = [e["args"]["state"] for e in calls(log, "ALAutonomousLife.setState")]
    assert states == ["disabled", "solitary"] and life_at_end == "solitary"
    methods = [f"{e['service']}.{e['method']}" for e in log]
    assert methods.index("ALMotion.wakeUp") > methods.index("ALAutonomousLife.setState")  # stiff again
    assert [e for e in log if e["method"] == "headTurned"] == []


# -- 4. camera subscribers --------------------------------------------------------------------------

def test_subscriptions_left_by_a_killed_session_are_cleared_at_start(photos, tmp_path, extractor):
    """A killed session leaves its camera subscriptions on the robot; after six the next
    subscribeCamera gives "" and the session used to fail at its first look."""
    with sim(photos) as server:
        killed = qi.Session()
        killed.connect(server.url)
        video = killed.service("ALVideoDevice")
        leftovers = [video.subscribeCamera("normbot", 0, 1, 11, 2) for _ in range(6)]
        killed.close()  # gone without unsubscribing
        assert "" not in leftovers and len(server.calls) >= 6
        session = Session(server, tmp_path, extractor, typed=["kitchen", "yes", "yes", "yes"])
        report = session.visit()
        log = server.log
        remaining = server._served[2].getSubscribers()
    assert report.label == "kitchen"
    assert {e["args"]["handle"] for e in calls(log, "ALVideoDevice.unsubscribe")} >= set(leftovers)
    assert remaining == []  # and its own are released too


def test_an_empty_camera_handle_is_a_clear_error(photos, tmp_path):
    with sim(photos) as server:
        robot = PepperRobot(server.url)
        robot.setup()
        hog = qi.Session()
        hog.connect(server.url)
        for _ in range(6):  # another client takes every subscriber of the name
            hog.service("ALVideoDevice").subscribeCamera("normbot", 0, 1, 11, 2)
        with pytest.raises(RobotError) as info:
            robot.capture(1.0, 2.0)
        hog.close()
        robot.close()
    message = str(info.value)
    assert "no camera handle" in message and "6" in message and "\n" not in message


# -- 5. volume --------------------------------------------------------------------------------------

def test_the_master_volume_is_read_and_quiet_speech_stays_quiet(photos, tmp_path, extractor):
    with sim(photos, master_volume=80) as server:
        session = Session(server, tmp_path, extractor, typed=["kitchen", "yes", "yes", "yes"])
        session.visit()
        log = server.log
    volume = [e for e in session.robot.actions_log if e["action"] == "volume"]
    assert volume and volume[0]["master"] == 80 and volume[0]["gain"] == pytest.approx(1.0)
    assert calls(log, "ALAudioDevice.setOutputVolume") == []  # the owner's master volume is left alone
    said = [e for e in session.robot.actions_log if e["action"] == "say"]
    quiet = [e for e in said if e["volume"] == QUIET_VOLUME]
    assert quiet and all(e["level"] == pytest.approx(QUIET_VOLUME * 0.8) for e in quiet)
    assert all(e["level"] < LOUD_VOLUME * 0.8 for e in quiet)
    gains = [e["args"]["volume"] for e in calls(log, "ALTextToSpeech.setVolume")]
    assert gains[-1] == pytest.approx(1.0)  # the gain found at start is restored


# -- 6. walking -------------------------------------------------------------------------------------

def test_an_interrupted_walk_is_recorded_as_not_done(photos, tmp_path, extractor):
    kb = NormKB()
    kb.add_answer("kitchen", "walk", "P", True)
    with sim(photos, obstacle_m=0.3) as server:
        session = Session(server, tmp_path, extractor, typed=["kitchen", "yes", "yes", "yes"], kb=kb,
                          behaviour=[{"walk": [0.5, 0, 0]}])
        report = session.visit()
        log = server.log
    assert calls(log, "ALMotion.moveInterrupted")
    walk = [o for o in report.outcomes if o.action == "walk"]
    assert len(walk) == 1 and walk[0].executed is False and walk[0].detail.get("interrupted") is True
    assert "interrupted" in walk[0].reason
    assert [e["done"] for e in session.robot.actions_log if e["action"] == "walk"] == [False]
    events = [json.loads(line) for line in session.state.events.read_text().splitlines()]
    walked = [e for e in events if e.get("action") == "walk"]
    assert [(e["event"], e["executed"], e["interrupted"]) for e in walked] == [("interrupted", False, True)]


# -- 7. a link that goes dead -----------------------------------------------------------------------

def test_a_link_that_goes_dead_ends_the_session_with_the_answers_saved(photos, tmp_path, extractor):
    """The Wi-Fi drops and the socket stays open: every call used to wait for ever."""
    kb = walk_allowed()
    typed = ["kitchen", "yes", "no", "yes"]
    with sim(photos, obstacle_m=None) as reference:  # where the walk's moveTo comes in a session
        Session(reference, tmp_path / "ref", extractor, typed=typed, kb=walk_allowed(),
                behaviour=[{"walk": [0.5, 0, 0]}]).visit()
        freeze_at = reference.calls.index("ALMotion.moveTo")
    outcome: dict[str, Any] = {}
    with sim(photos, obstacle_m=None, freeze_after=freeze_at) as server:
        session = Session(server, tmp_path, extractor, typed=typed, kb=kb, behaviour=[{"walk": [0.5, 0, 0]}],
                          call_timeout_s=1.0)

        def run() -> None:
            try:
                session.visit()
            except BaseException as exc:  # noqa: BLE001 - the test looks at it below
                outcome["error"] = exc

        worker = threading.Thread(target=run, daemon=True)
        worker.start()
        worker.join(ENDS_WITHIN_S)
        assert not worker.is_alive(), "the session hung on a dead link"
        frozen = calls(server.log, "NormbotSim.frozen")
    assert frozen and frozen[0]["args"]["held"] == "ALMotion.moveTo"
    assert isinstance(outcome.get("error"), RobotConnectionError)
    assert "did not answer" in str(outcome["error"])
    saved = NormKB.load(session.state.kb)
    answers = [e for e in saved.read.evidence if e.location == "kitchen-1"]
    assert len(answers) == 2  # both norm answers taken before the link died are on disk


def walk_allowed() -> NormKB:
    kb = NormKB()
    kb.add_answer("kitchen", "walk", "P", True)
    return kb


# -- 8. NAOqi 2.9 -----------------------------------------------------------------------------------

def test_a_refused_naoqi_port_says_what_naoqi_2_9_needs():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    robot = PepperRobot(f"tcp://127.0.0.1:{port}", connect_timeout_s=3.0)
    with pytest.raises(RobotConnectionError) as info:
        robot.setup()
    message = str(info.value)
    for text in ("NAOqi 2.9", "tcps://127.0.0.1:9503", "--qi-user"):
        assert text in message
    assert "\n" not in message


def test_tcps_without_credentials_is_refused_before_connecting():
    robot = PepperRobot("tcps://127.0.0.1:9503")
    with pytest.raises(RobotConnectionError, match="--qi-user"):
        robot.setup()
