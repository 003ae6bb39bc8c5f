"""One typed options dataclass per robot kind, registered by name (agent/robots/config.py), and
the qi transport on its own (agent/robots/qi_link.py): what a caller of either relies on."""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest

from agent import robots
from agent.factory import AgentOptions, build_agent
from agent.robots import ROBOT_OPTIONS, ROBOTS, PepperOptions, RobotOptions, SimOptions, make_robot, robot_options
from agent.robots.qi_link import QiLink
from agent.robots.sim import SimRobot
from normbot.errors import RobotConnectionError, RobotError


def test_every_robot_kind_has_its_options_dataclass() -> None:
    assert set(ROBOT_OPTIONS) == set(ROBOTS)
    for name, kind in ROBOT_OPTIONS.items():
        assert dataclasses.is_dataclass(kind) and issubclass(kind, RobotOptions) and kind.kind == name


def test_a_robot_is_made_from_its_options_or_their_fields() -> None:
    options = PepperOptions(qi_url="tcp://127.0.0.1:1", call_timeout_s=3)
    robot = make_robot("pepper", options)
    assert robot.options is options and robot.qi_url == "tcp://127.0.0.1:1"  # type: ignore[attr-defined]
    assert robot.link.call_timeout_s == 3.0  # type: ignore[attr-defined]
    same = make_robot("pepper", {"qi_url": "tcp://127.0.0.1:1", "call_timeout_s": 3})
    assert same.options == options  # type: ignore[attr-defined]
    assert ROBOTS["pepper"](qi_url="tcp://127.0.0.1:1", call_timeout_s=3).options == options  # type: ignore[attr-defined]
    sim = make_robot("sim", SimOptions(heard=("yes",), volume=0.5))
    assert isinstance(sim, SimRobot) and sim.volume == 0.5 and sim.listen(1.0) == "yes"


def test_wrong_options_fail_before_anything_is_contacted() -> None:
    with pytest.raises(RobotError, match="takes PepperOptions, got SimOptions"):
        robot_options("pepper", SimOptions())
    with pytest.raises(TypeError):
        robot_options("sim", {"qi_url": "tcp://127.0.0.1:1"})  # not a field of the simulated robot
    with pytest.raises(RobotError, match="autonomous_life must be"):
        PepperOptions(autonomous_life="sometimes")
    with pytest.raises(RobotError, match="call_timeout_s must be > 0"):
        PepperOptions(call_timeout_s=0)
    with pytest.raises(RobotError, match="unknown robot 'nao'"):
        robot_options("nao")
    with pytest.raises(dataclasses.FrozenInstanceError):
        PepperOptions().qi_url = "tcp://elsewhere:9559"  # type: ignore[misc]
    assert "secret" not in repr(PepperOptions(qi_user="nao", qi_password="secret"))


@dataclasses.dataclass(frozen=True)
class ToyOptions(RobotOptions):
    kind = "toy"
    greeting: str = "hello"


class ToyRobot(SimRobot):
    name = "toy"

    def __init__(self, options: ToyOptions) -> None:
        super().__init__()
        self.options = options


def test_a_new_robot_kind_is_one_options_dataclass_and_one_factory(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(ROBOT_OPTIONS, "toy", ToyOptions)

    def toy(options: Any = None, **values: Any) -> ToyRobot:
        made = robot_options("toy", options, **values)
        assert isinstance(made, ToyOptions)
        return ToyRobot(made)

    monkeypatch.setitem(robots.ROBOTS, "toy", toy)
    with build_agent(AgentOptions(robot="toy", robot_options={"greeting": "hi"})) as built:
        assert isinstance(built.robot, ToyRobot) and built.robot.options == ToyOptions("hi")
        assert built.robot.actions_log[0]["action"] == "setup"  # set up by the factory


# -- the qi transport, against a stand-in for a qi session ------------------------------------------

class _Future:
    def __init__(self, value: Any = None, error: str | None = None, never: bool = False) -> None:
        self._value, self._error, self._never, self.cancelled = value, error, never, False

    def value(self, timeout_ms: int) -> Any:
        if self._never:
            raise RuntimeError("Future timeout")
        if self._error is not None:
            raise RuntimeError(self._error)
        return self._value

    def isFinished(self) -> bool:  # noqa: N802 - qi's name
        return not self._never

    def cancel(self) -> None:
        self.cancelled = True


class _Service:
    def __init__(self, sent: list[str], silent: set[str]) -> None:
        self._sent, self._silent = sent, silent

    def getVolume(self, _async: bool = False) -> _Future:  # noqa: N802 - NAOqi's name
        self._sent.append("getVolume")
        return _Future(never="getVolume" in self._silent, value=0.7)

    def say(self, text: str, _async: bool = False) -> _Future:
        self._sent.append("say")
        return _Future(error="ALTextToSpeech::say: bad text")


class _Session:
    def __init__(self) -> None:
        self.sent: list[str] = []
        self.silent: set[str] = set()
        self.up = True
        self.closed = False

    def isConnected(self) -> bool:  # noqa: N802 - qi's name
        return self.up

    def service(self, name: str, _async: bool = False) -> _Future:
        return _Future(_Service(self.sent, self.silent))

    def close(self) -> None:
        self.closed = True


def _link(monkeypatch: pytest.MonkeyPatch) -> tuple[QiLink, _Session]:
    import agent.robots.qi_link as qi_link

    session = _Session()
    monkeypatch.setattr(qi_link, "open_session", lambda url, timeout, user=None, password=None: session)
    link = QiLink("tcp://192.0.2.1:9559", call_timeout_s=0.01)
    link.open()
    return link, session


def test_an_unanswered_call_makes_the_link_dead_and_nothing_more_is_sent(monkeypatch: pytest.MonkeyPatch) -> None:
    link, session = _link(monkeypatch)
    assert link.call("ALTextToSpeech", "getVolume") == 0.7 and link.connected and link.dead is None
    session.silent.add("getVolume")
    with pytest.raises(RobotConnectionError, match="did not answer ALTextToSpeech.getVolume within 0.01 s"):
        link.call("ALTextToSpeech", "getVolume")
    assert link.dead is not None and not link.connected
    with pytest.raises(RobotConnectionError, match="say was not sent"):
        link.call("ALTextToSpeech", "say", "hello")
    assert session.sent == ["getVolume", "getVolume"]  # the say never left
    link.close()
    assert session.closed and not link.is_open


def test_a_failed_call_is_a_robot_error_a_lost_link_a_connection_error(monkeypatch: pytest.MonkeyPatch) -> None:
    link, session = _link(monkeypatch)
    with pytest.raises(RobotError, match="ALTextToSpeech.say failed on Pepper at tcp://192.0.2.1:9559") as caught:
        link.call("ALTextToSpeech", "say", "hello")
    assert not isinstance(caught.value, RobotConnectionError)
    with pytest.raises(RobotError, match="has no method 'dance'"):
        link.call("ALTextToSpeech", "dance")
    session.up = False  # the transport went down: the same error now means the link is lost
    with pytest.raises(RobotConnectionError, match="lost the connection to Pepper"):
        link.call("ALTextToSpeech", "say", "hello")
