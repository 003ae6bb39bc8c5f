"""Conformance checks run over every registry entry (after river's `river/checks/`): what each
plug-in must promise, checked by calling every method of its Protocol and looking at what comes
back (types, shapes, invariants), not by the names of its methods.

Registries: combination rules (`knowledge.RULES`), question policies (`dialogue.POLICIES`),
channels (`dialogue.CHANNELS`), robots (`agent.robots.ROBOTS`), frame sources
(`perception.sources.SOURCES`), feature extractors (`perception.extractors.EXTRACTORS`: every
factory, one cheap Lite0 build), and the scene model (CBCL-PR). A new entry in a registry fails
`test_every_registry_entry_has_a_conformance_check` until it is given one here.
"""

from __future__ import annotations

import inspect
import math
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pytest

from agent.robots import ROBOTS, Robot
from dialogue import CHANNELS, POLICIES, Question, TruthTable, make_policy, parse_reply
from dialogue.answers import Reply
from dialogue.channels import Channel, ask_via
from dialogue.policies import QuestionPolicy
from knowledge import OPERATORS, PEPPER_ACTIONS, RULES, NormKB, make_rule
from knowledge.ds import Interval
from knowledge.rules import CombinationRule
from normbot.errors import PerceptionError
from perception.types import FeatureExtractor, Frame, FrameSource

WALK = Question("kitchen", "walk", "P")


def _valid(iv: Any) -> bool:
    return isinstance(iv, Interval) and 0.0 <= iv.bel <= iv.pl <= 1.0


# -- combination rules ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(RULES))
def test_rule_conformance(name: str) -> None:
    rule = make_rule(name)
    assert isinstance(rule, CombinationRule)
    assert rule.name == name and isinstance(rule.refits, bool) and isinstance(rule.base_rate, bool)
    spec = rule.to_dict()
    assert spec["name"] == name and make_rule(spec).to_dict() == spec  # saved in a KB file, read back the same
    # fold: a yes never lowers Bel, a no never raises Pl, every result an interval in [0, 1]
    first_yes, first_no = rule.update(None, True, None), rule.update(None, False, None)
    assert _valid(first_yes) and _valid(first_no)
    for start in (None, first_yes, first_no, Interval(0.2, 0.9)):
        yes, no = rule.update(start, True, 0.9), rule.update(start, False, 0.9)
        assert _valid(yes) and _valid(no)
        if start is not None:
            assert yes.bel >= start.bel - 1e-12 and no.pl <= start.pl + 1e-12
        assert _valid(rule.combine(start, Interval(0.6, 1.0)))
    # estimate and refit on a KB's tally: every norm an interval; told is told on both sides
    kb = NormKB(name)
    for _ in range(3):
        kb.add_answer("kitchen", "walk", "P", True)
        kb.add_answer("kitchen", "talkLoudly", "P", False)
    kb.add_answer("library", "walk", "P", None)
    kb.refit()
    tally = kb.read.tally()
    est = rule.estimate(tally)
    assert all(0.0 <= s.error <= 1.0 for s in est.sources.values())
    assert 0.0 <= est.permitted_rate <= 1.0 and 0.0 <= est.obligation_rate <= 1.0
    norms = rule.refit(tally, est)
    assert isinstance(norms, dict) and all(_valid(iv) for iv in norms.values())
    assert rule.refits or norms == {}  # a folding rule's folds decide, not a refit
    one = rule.interval(("kitchen", "walk", "P"), tally, est)
    assert one is None if not rule.refits else _valid(one)
    assert kb.read.interval("kitchen", "walk", "P").bel > 0.5 and kb.read.interval("kitchen", "talkLoudly", "P").pl < 0.5
    again = rule.estimate(tally, start=est)  # warm start: the same fixed point
    assert again.permitted_rate == pytest.approx(est.permitted_rate, abs=1e-6)


# -- question policies ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(POLICIES))
def test_policy_conformance(name: str) -> None:
    kb = NormKB()
    kb.add_answer("kitchen", "walk", "P", True)

    def questions(seed: int, planned: tuple[str, ...] = ()) -> list[Question]:
        policy = make_policy(name, seed=seed)
        assert isinstance(policy, QuestionPolicy) and policy.name == name
        asked: list[Question] = []
        for _ in range(4 * len(PEPPER_ACTIONS) * len(OPERATORS)):
            q = policy.next_question(kb, "kitchen", asked=list(asked), planned=planned)
            if q is None:
                return asked
            assert isinstance(q, Question) and q.context == "kitchen"
            assert q.action in kb.read.actions and q.operator in OPERATORS and q.text
            asked.append(q)
        raise AssertionError(f"{name}: the policy never runs out of questions at one place")

    asked = questions(seed=0)
    assert asked, f"{name} asks nothing about a place it knows almost nothing of"
    families = [(q.action, "O" if q.operator == "O" else "P") for q in asked]
    assert len(families) == len(set(families))  # never the same question twice at a place
    assert questions(seed=0) == asked  # the seed decides
    assert questions(seed=0, planned=("walk",))  # a plan is taken


# -- channels ---------------------------------------------------------------------------------------
def _terminal(tmp_path: Path) -> Iterator[tuple[Channel, Callable[[], list[str]]]]:
    out: list[str] = []
    channel = CHANNELS["terminal"](input_fn=lambda prompt: "yes", print_fn=out.append)
    yield channel, lambda: out


def _scripted(tmp_path: Path) -> Iterator[tuple[Channel, Callable[[], list[str]]]]:
    channel = CHANNELS["scripted"](["yes"])
    yield channel, lambda: channel.said + channel.asked


def _oracle(tmp_path: Path) -> Iterator[tuple[Channel, Callable[[], list[str]]]]:
    truth = TruthTable.from_dict({"schema_version": 1, "contexts": {"kitchen": {"walk": {"P": True, "O": False,
                                                                                             "F": False}}}})
    channel = CHANNELS["oracle"](truth)
    yield channel, lambda: channel.said


def _speech(tmp_path: Path) -> Iterator[tuple[Channel, Callable[[], list[str]]]]:
    import shutil

    if shutil.which("espeak-ng") is None:
        pytest.skip("espeak-ng is not installed (test_dialogue_channels requires it under CI=true)")
    out: list[str] = []
    wav = tmp_path / "said.wav"
    channel = CHANNELS["speech"](wav_path=str(wav), input_fn=lambda prompt: "yes", print_fn=out.append)
    yield channel, lambda: out
    assert wav.stat().st_size > 44  # spoken: more than a WAV header


def _web(tmp_path: Path) -> Iterator[tuple[Channel, Callable[[], list[str]]]]:
    pytest.importorskip("starlette")
    httpx = pytest.importorskip("httpx")
    from dialogue import ScriptedChannel

    out: list[str] = []
    inner = ScriptedChannel()
    channel = CHANNELS["web"](inner, port=0, keyboard=False, kb=NormKB(), write=out.append)
    channel.start()
    base = f"http://127.0.0.1:{channel.server.port}"
    auth = {"X-Normbot-Token": channel.server.token} if channel.server.token else None
    params = {"token": channel.server.token} if channel.server.token else None

    def tap_yes() -> None:  # the human answers on the page
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            q = httpx.get(base + "/api/state", params=params).json()["question"]
            if q and q["open"]:
                threading.Thread(target=channel.recorded, daemon=True).start()
                httpx.post(base + "/api/answer", json={"id": q["id"], "reply": "yes"}, headers=auth)
                return
            time.sleep(0.01)

    tapper = threading.Thread(target=tap_yes, daemon=True)
    tapper.start()
    try:
        yield channel, lambda: out + inner.said + [str(httpx.get(base + "/api/state", params=params).json())]
    finally:
        tapper.join(10)
        channel.close()


CHANNEL_CASES = {"terminal": _terminal, "scripted": _scripted, "oracle": _oracle, "speech": _speech, "web": _web}


@pytest.mark.parametrize("name", list(CHANNELS))
def test_channel_conformance(name: str, tmp_path: Path) -> None:
    """A channel tells (say returns None, nothing asked back) and asks (the human's reply, as
    text the dialogue parses), through the dialogue's own entry point (ask_via)."""
    cases = CHANNEL_CASES[name](tmp_path)
    channel, said = next(cases)
    assert isinstance(channel, Channel)
    assert channel.say("Hello, I am Pepper.") is None
    reply = ask_via(channel, WALK.text, about=WALK)
    assert isinstance(reply, str) and parse_reply(reply) is Reply.YES
    assert any("Hello, I am Pepper." in s for s in said())
    next(cases, None)  # its own checks after use, and clean-up


# -- robots -----------------------------------------------------------------------------------------
def _photos(n: int = 3) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (120, 160, 3), dtype=np.uint8) for _ in range(n)]


def _sim_robot(tmp_path: Path) -> Iterator[Robot]:
    from perception.sources import PanSource

    yield ROBOTS["sim"](source={"loc-1": [PanSource(_photos(), duration_s=1.0, fps=4.0),
                                          PanSource(_photos(), duration_s=1.0, fps=4.0, seed=1)]})


def _pepper_robot(tmp_path: Path) -> Iterator[Robot]:
    pytest.importorskip("qi")
    cv2 = pytest.importorskip("cv2")
    from agent.robots.naoqi_sim import SimPepperServer

    folder = tmp_path / "photos"
    folder.mkdir()
    for i, image in enumerate(_photos()):
        cv2.imwrite(str(folder / f"{i:02d}.png"), image)
    with SimPepperServer(images=folder, listen_url="tcp://127.0.0.1:0", time_scale=0.0) as server:
        yield ROBOTS["pepper"](qi_url=server.url, connect_timeout_s=5.0)


ROBOT_CASES = {"sim": _sim_robot, "pepper": _pepper_robot}


def _frames_ok(frames: Any) -> None:
    assert isinstance(frames, list)
    for f in frames:
        assert isinstance(f, Frame) and f.image.dtype == np.uint8 and f.image.ndim == 3 and f.image.shape[2] == 3
        assert math.isfinite(f.t)
    assert [f.t for f in frames] == sorted(f.t for f in frames)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_robot_conformance(name: str, tmp_path: Path) -> None:
    """Built without connecting (setup connects); each action returns what the Protocol says
    and is logged; close is safe twice."""
    cases = ROBOT_CASES[name](tmp_path)
    robot = next(cases)
    try:
        assert isinstance(robot, Robot) and isinstance(robot.name, str) and robot.name
        assert robot.actions_log == []  # nothing reaches a robot before setup
        robot.setup()
        assert robot.arrive("loc-1") is None
        seen: list[Frame] = []
        frames = robot.capture(1.0, 4.0, on_frame=seen.append)
        _frames_ok(frames)
        assert frames and [id(f) for f in seen] == [id(f) for f in frames]  # each frame as it is taken
        _frames_ok(robot.look_again(1.0, 4.0, turn=False))
        assert robot.say("Hello.", volume=0.35) is None and robot.say("Hello again.") is None
        heard = robot.listen(0.2)
        assert heard is None or isinstance(heard, str)
        _frames_ok(robot.watch(0.5))
        # a 10 cm walk with nothing in the way (the sim-pepper's obstacle stands 1 m ahead) is done:
        # never False, which says the robot stopped short; the log records the move asked for
        assert robot.walk(0.1, 0.0, 0.0) is not False
        log = robot.actions_log
        assert all(isinstance(e, dict) and isinstance(e.get("action"), str) for e in log)
        assert {"say", "walk"} <= {e["action"] for e in log}
        walked = [e for e in log if e["action"] == "walk"][-1]
        assert (walked["x"], walked["y"], walked["theta"]) == (0.1, 0.0, 0.0)
        assert walked.get("done", True) is True
    finally:
        robot.close()
        robot.close()
        next(cases, None)


# -- frame sources ----------------------------------------------------------------------------------
def _folder(tmp_path: Path) -> FrameSource:
    cv2 = pytest.importorskip("cv2")
    from perception.sources import SOURCES

    for i, image in enumerate(_photos()):
        cv2.imwrite(str(tmp_path / f"{i:02d}.png"), image)
    return SOURCES["folder"](tmp_path)


def _video(tmp_path: Path) -> FrameSource:
    cv2 = pytest.importorskip("cv2")
    from perception.sources import SOURCES

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 4.0, (160, 120))
    for image in _photos(6):
        writer.write(image)
    writer.release()
    return SOURCES["video"](path)


def _pan(tmp_path: Path) -> FrameSource:
    from perception.sources import SOURCES

    return SOURCES["pan"](_photos(), duration_s=2.0, fps=2.0)


def _webcam(tmp_path: Path) -> FrameSource:
    pytest.importorskip("cv2")
    from perception.sources import SOURCES

    return SOURCES["webcam"](index=97, duration_s=0.5)  # no such camera here


SOURCE_CASES = {"folder": _folder, "video": _video, "pan": _pan, "webcam": _webcam}


def test_frame_source_conformance_covers_sources() -> None:
    from perception.sources import SOURCES

    assert set(SOURCE_CASES) == set(SOURCES)


@pytest.mark.parametrize("name", list(SOURCE_CASES))
def test_frame_source_conformance(name: str, tmp_path: Path) -> None:
    """A source yields RGB uint8 frames in time order and ends; a missing device is a
    PerceptionError (not a hang, not another error)."""
    source = SOURCE_CASES[name](tmp_path)
    assert isinstance(source, FrameSource) and isinstance(source.name, str) and source.name
    try:
        frames = list(source.frames())
    except PerceptionError:
        assert name == "webcam"  # only a device can be missing here
        return
    assert frames, name
    _frames_ok(frames)


# -- feature extractors -----------------------------------------------------------------------------
def test_every_extractor_factory_takes_the_documented_options_and_never_downloads() -> None:
    from perception.extractors import EXTRACTORS

    for name, factory in EXTRACTORS.items():
        params = inspect.signature(factory).parameters
        assert {"weights", "device", "features", "cache", "runtime"} <= set(params), name
        if "places365" in name:  # weights only from a file the user names: no network at run time
            with pytest.raises(PerceptionError, match="--weights"):
                factory(weights=None)


def test_feature_extractor_conformance_lite0() -> None:
    from perception.extractors import make_extractor

    ext = make_extractor("efficientnet_lite0")
    assert isinstance(ext, FeatureExtractor)
    assert isinstance(ext.name, str) and isinstance(ext.dimension, int) and ext.dimension > 0 and ext.device == "cpu"
    none = ext.embed([])
    assert none.shape == (0, ext.dimension) and none.dtype == np.float32
    a, b = _photos(2)
    F = ext.embed([a, b[:60, :100]])  # frames of different sizes in one batch
    assert F.shape == (2, ext.dimension) and F.dtype == np.float32 and np.all(np.isfinite(F))
    np.testing.assert_allclose(ext.embed([a])[0], F[0], rtol=1e-4, atol=1e-5)  # per frame, whatever the batch
    assert not np.allclose(F[0], F[1])
    with pytest.raises(PerceptionError):
        ext.embed([np.zeros((10, 10), np.float64)])


# -- the scene model --------------------------------------------------------------------------------
def test_scene_model_conformance() -> None:
    """CBCL-PR in river's shape: the constructor keeps hyper-parameters only, learn_many returns
    the model, predict_proba a distribution over the learned classes and unknown, predict one of them or unknown;
    the seed decides."""
    from perception.cbclpr import CBCLPR, UNKNOWN

    rng = np.random.default_rng(0)
    centres = {c: rng.normal(size=16) * 4 for c in ("kitchen", "office")}
    model = CBCLPR(extractor="plain", seed=3)
    params = model.get_params()
    assert not model.is_fitted and CBCLPR(**params).get_params() == params
    assert model.predict(centres["kitchen"] + rng.normal(size=(5, 16))) == UNKNOWN
    for c, m in centres.items():
        assert model.learn_many(m + 0.3 * rng.normal(size=(20, 16)), c) is model
    assert model.is_fitted and model.get_params() == params  # learning leaves the hyper-parameters
    probe = centres["office"] + 0.3 * rng.normal(size=(8, 16))
    proba = model.predict_proba(probe)
    assert set(proba) == {"kitchen", "office", UNKNOWN} and sum(proba.values()) == pytest.approx(1.0)
    assert all(0.0 <= p <= 1.0 for p in proba.values())
    assert model.predict(probe) == "office" and max(proba, key=proba.get) == "office"
    assert np.isfinite(model.distance(probe)) and model.distance(probe) >= 0
    twin = CBCLPR(**params)
    data = {c: m + 0.3 * np.random.default_rng(1).normal(size=(20, 16)) for c, m in centres.items()}
    again = CBCLPR(**params)
    for c, X in data.items():
        twin.learn_many(X, c)
        again.learn_many(X, c)
    assert twin.predict_proba(probe) == again.predict_proba(probe)  # the seed decides


def test_every_registry_entry_has_a_conformance_check() -> None:
    from perception.extractors import EXTRACTORS
    from perception.sources import SOURCES

    assert set(CHANNEL_CASES) == set(CHANNELS)
    assert set(ROBOT_CASES) == set(ROBOTS)
    assert set(SOURCE_CASES) == set(SOURCES)
    assert RULES and POLICIES and EXTRACTORS  # rules and policies: parametrized over the registry itself
