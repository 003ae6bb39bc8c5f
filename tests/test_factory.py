"""One factory builds every agent (agent.factory): each registry's entries by name, the parts
wired when they are made, everything given back however the build ends; every command's choices
are its registry's."""

from __future__ import annotations

import argparse
import re
import socket
from pathlib import Path
from typing import Any

import pytest

from agent.factory import AgentOptions, BuiltAgent, WebOptions, build_agent
from agent.loop import AgentConfig, Visit
from agent.robots import ROBOTS
from agent.robots.sim import SimRobot
from agent.state import StateDir
from dialogue import CHANNELS, PERSON_CHANNELS, POLICIES, OracleChannel, ScriptedChannel, TruthTable
from knowledge import RULES
from normbot.errors import RobotConnectionError

TRUTH = TruthTable({"kitchen": {a: {"P": True} for a in ("talkLoudly", "talkQuietly", "beQuiet", "listen",
                                                         "watch", "walk")}})


def _channel_options(name: str) -> dict[str, Any]:
    if name == "oracle":
        return {"truth": TRUTH}
    if name == "scripted":
        return {"replies": ["yes"] * 3}
    if name in ("terminal", "speech"):
        return {"input_fn": lambda prompt: "yes", "print_fn": lambda text: None}
    return {}


@pytest.mark.parametrize("rule", list(RULES))
@pytest.mark.parametrize("policy", list(POLICIES))
@pytest.mark.parametrize("channel", [c for c in CHANNELS if c != "web"])
def test_the_factory_builds_each_channel_policy_and_rule_by_name(channel: str, policy: str, rule: str) -> None:
    if channel == "speech":
        import shutil

        if shutil.which("espeak-ng") is None:
            pytest.skip("espeak-ng is not installed")
    options = AgentOptions(channel=channel, channel_options=_channel_options(channel), policy=policy, rule=rule,
                           config=AgentConfig(budget=2, ask_uncertain=False))
    with build_agent(options) as built:
        agent = built.agent
        assert type(agent.channel) is type(built.human) is CHANNELS[channel]
        assert type(agent.policy) is POLICIES[policy] and agent.kb.rule.name == rule
        assert isinstance(agent.robot, SimRobot) and agent.model is None and agent.extractor is None
        if isinstance(built.human, OracleChannel):
            built.human.set_scene("kitchen")
        report = agent.visit(Visit("k-1", label="kitchen"))
        assert len(report.questions) == 2 and all(answer is True for _, answer in report.questions)
    assert built.robot.actions_log[0]["action"] == "setup" and built.robot.actions_log[-1]["action"] == "close"


def test_a_wrapped_channel_is_the_agents_and_the_human_stays_reachable() -> None:
    from agent.report import EchoChannel

    options = AgentOptions(channel="scripted", channel_options={"replies": ["no"]},
                           channel_wrap=lambda ch: EchoChannel(ch, open("/dev/null", "w")))
    with build_agent(options) as built:
        assert isinstance(built.agent.channel, EchoChannel) and isinstance(built.human, ScriptedChannel)
        assert built.agent.channel.inner is built.human


def test_a_state_path_is_held_while_built_and_given_back_at_close(tmp_path: Path) -> None:
    from agent.state import StateInUseError

    with build_agent(AgentOptions(channel="scripted", state=tmp_path / "s", rule="paper")) as built:
        assert isinstance(built.state, StateDir) and built.agent.state is built.state
        with pytest.raises(StateInUseError):
            build_agent(AgentOptions(channel="scripted", state=tmp_path / "s"))
        built.agent.kb.add_answer("kitchen", "walk", "P", True)
    # given back: a second build takes the folder, and reads the KB the first one saved
    with build_agent(AgentOptions(channel="scripted", state=tmp_path / "s")) as again:
        assert again.agent.kb.rule.name == "paper"  # a KB read from the folder keeps its own rule


def test_the_scene_model_is_made_for_its_feature_space_and_read_back_from_the_state(tmp_path: Path) -> None:
    import numpy as np

    options = AgentOptions(channel="scripted", channel_options={"replies": ["kitchen", "yes"]},
                           scene="test-features", state=tmp_path / "s", config=AgentConfig(budget=0))
    with build_agent(options) as built:
        assert built.agent.model.extractor == "test-features"
        built.agent.visit(Visit("k-1", features=np.random.default_rng(0).normal(size=(4, 8)).astype(np.float32)))
    with build_agent(options) as again:
        assert again.agent.model.is_fitted and again.agent.model.classes_ == ["kitchen"]


def _page_url(said: list[str]) -> str:
    match = re.search(r"(http://127\.0\.0\.1:\d+/)", " ".join(said))
    assert match, said
    return match.group(1)


def test_the_web_channel_is_wired_when_it_is_built_and_served_until_close() -> None:
    pytest.importorskip("starlette")
    httpx = pytest.importorskip("httpx")
    from agent.webview import FrameTap
    from dialogue import TerminalChannel
    from dialogue.web import WebChannel

    said: list[str] = []
    options = AgentOptions(channel="web", web=WebOptions("127.0.0.1", 0), say=said.append)
    with build_agent(options) as built:
        url = _page_url(said)
        web = built.web
        assert built.agent.channel is web.channel and isinstance(web.channel, WebChannel)
        assert isinstance(web.channel.inner, TerminalChannel) and web.channel.inner is built.human
        assert web.page.kb is built.agent.kb and web.channel.page is web.page
        assert isinstance(built.agent.robot, FrameTap) and built.webview is not None
        assert built.read_line == web.channel.read_line
        state = httpx.get(url + "api/state").json()
        assert state["status"]["text"] == "getting ready (loading the scene model)"
    with pytest.raises(httpx.HTTPError):
        httpx.get(url + "api/state", timeout=2)


def test_what_was_built_is_given_back_when_a_later_part_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("starlette")
    httpx = pytest.importorskip("httpx")
    import agent.robots as robots

    class Gone(SimRobot):
        def setup(self) -> None:
            raise RobotConnectionError("no robot at tcp://192.0.2.1:9559")

    monkeypatch.setattr(robots, "make_robot", lambda name, **options: Gone())
    said: list[str] = []
    with pytest.raises(RobotConnectionError):
        build_agent(AgentOptions(channel="web", web=WebOptions("127.0.0.1", 0), say=said.append))
    with pytest.raises(httpx.HTTPError):  # the page served first is not left behind
        httpx.get(_page_url(said) + "api/state", timeout=2)


def test_a_port_in_use_fails_before_the_robot_is_made(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("starlette")
    import agent.robots as robots
    from normbot.errors import DialogueError

    made: list[str] = []
    monkeypatch.setattr(robots, "make_robot", lambda name, **options: made.append(name) or SimRobot())
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        with pytest.raises(DialogueError, match="in use"):
            build_agent(AgentOptions(channel="web", web=WebOptions("127.0.0.1", taken.getsockname()[1]),
                                     say=lambda text: None))
    assert made == []


def test_robot_options_given_as_a_function_are_asked_for_once_the_page_is_served() -> None:
    pytest.importorskip("starlette")
    events: list[str] = []

    def options() -> dict[str, Any]:
        events.append("robot options")
        return {}

    with build_agent(AgentOptions(channel="web", web=WebOptions("127.0.0.1", 0), robot_options=options,
                                  say=lambda text: events.append("served"))) as built:
        assert isinstance(built, BuiltAgent)
    assert events[0] == "served" and events[-1] == "robot options"


def test_a_speaking_robot_says_the_words_itself() -> None:
    from agent.robots import ROBOT_CHANNELS

    assert set(ROBOT_CHANNELS) <= set(ROBOTS)
    pytest.importorskip("qi")
    from agent.robots.naoqi_sim import SimPepperServer
    from agent.robots.pepper_channel import PepperChannel

    with SimPepperServer(listen_url="tcp://127.0.0.1:0", time_scale=0.0) as server:
        options = AgentOptions(robot="pepper", robot_options={"qi_url": server.url, "connect_timeout_s": 5.0})
        with build_agent(options) as built:
            assert isinstance(built.agent.channel, PepperChannel) and built.agent.channel.robot is built.robot
            assert built.agent.voice is built.agent.channel  # its words follow the place's speech norms


# -- every command's choices are its registry's ------------------------------------------------------
def _parser(module: Any, name: str = "register") -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="normbot")
    getattr(module, name)(parser.add_subparsers())
    return parser


@pytest.mark.parametrize("option,registry", [("--robot", ROBOTS), ("--policy", POLICIES), ("--rule", RULES),
                                             ("--channel", {c: None for c in CHANNELS if c in PERSON_CHANNELS})])
def test_normbot_run_takes_every_registry_entry_and_nothing_else(option: str, registry: dict,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from agent.commands import run

    parser = _parser(run)
    for name in registry:
        assert getattr(parser.parse_args(["run", option, name]), option[2:]) == name
    with pytest.raises(SystemExit):
        parser.parse_args(["run", option, "no-such-entry"])
    assert "invalid choice" in capsys.readouterr().err


def test_scenario_demo_and_eval_take_every_rule_and_policy() -> None:
    from agent.commands import demo, eval_questions, scenario

    for name in RULES:
        assert _parser(demo).parse_args(["demo", "--rule", name]).rule == name
        assert _parser(scenario).parse_args(["scenario", "run", "x.yaml", "--rule", name]).rule == name
        assert _parser(eval_questions, "register_eval").parse_args(["questions", "--truth", "t", "--rule", name]).rule == name
    for name in POLICIES:
        assert _parser(eval_questions, "register_eval").parse_args(
            ["questions", "--truth", "t", "--policy", name]).policy == name


def test_an_extractor_loaded_in_the_background_is_named_and_checked_at_once() -> None:
    from agent.factory import LazyExtractor
    from normbot.errors import PerceptionError

    assert LazyExtractor("efficientnet_lite0", features="pooled").name == "efficientnet_lite0"
    assert LazyExtractor("efficientnet_lite2", features="both").name == "efficientnet_lite2_both"
    assert LazyExtractor("efficientnet_lite1_posterior").name == "efficientnet_lite1_posterior"
    with pytest.raises(PerceptionError, match="unknown extractor"):
        LazyExtractor("no_such_network")
