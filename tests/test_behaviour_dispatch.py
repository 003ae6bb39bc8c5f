"""The behaviour's actions run through one table (agent.behaviour.ACTIONS) that a new action or
a robot's own way of doing one extends, and `execute` does what the decisions permit, nothing more."""

from __future__ import annotations

from typing import Any

from agent.behaviour import ACTIONS, Ran, Step, execute, parse_behaviour
from agent.reasoner import Decision, Status
from agent.robots import LOUD_VOLUME, QUIET_VOLUME, Robot
from agent.robots.sim import SimRobot
from knowledge import PEPPER_ACTIONS, Interval

ANY = Interval(0.0, 1.0)


def _decisions(permitted: set[str]) -> dict[str, Decision]:
    return {a: Decision(a, Status.ALLOWED if a in permitted else Status.BLOCKED, a in permitted,
                        "allowed-bel" if a in permitted else "blocked-pl", ANY, ANY)
            for a in PEPPER_ACTIONS}


def test_every_action_of_the_robot_has_a_runner() -> None:
    assert set(ACTIONS) == set(PEPPER_ACTIONS)


def test_the_permitted_steps_reach_the_robot_and_the_blocked_ones_are_told() -> None:
    robot = SimRobot(heard=["yes"])
    told: list[tuple[str, bool]] = []
    steps = parse_behaviour([{"speak": "Hi."}, {"listen": 2}, {"watch": 1}, {"walk": [0.5, 0, 0]}])
    outcomes = execute(steps, _decisions({"talkQuietly", "beQuiet", "listen", "walk"}), robot,
                       lambda text, aloud: told.append((text, aloud)))
    assert [(o.action, o.executed) for o in outcomes] == [
        ("talkQuietly", True), ("listen", True), ("watch", False), ("walk", True)]
    assert outcomes[0].detail == {"volume": QUIET_VOLUME} and outcomes[1].detail == {"heard": "yes"}
    assert [e["action"] for e in robot.actions_log] == ["say", "listen", "walk"]
    assert robot.actions_log[0]["volume"] == QUIET_VOLUME
    assert len(told) == 1 and told[0][0].startswith("I will not watch here: ") and told[0][1] is True


def test_a_place_where_no_speech_is_permitted_stays_quiet() -> None:
    robot = SimRobot()
    told: list[tuple[str, bool]] = []
    outcomes = execute([Step("speak", text="Hello.")], _decisions({"beQuiet"}), robot,
                       lambda text, aloud: told.append((text, aloud)))
    assert (outcomes[0].action, outcomes[0].executed) == ("beQuiet", True)
    assert outcomes[0].detail == {"silenced": "Hello."} and outcomes[0].reason.startswith("no speech is permitted")
    assert robot.actions_log == [] and told == []


class _Stopped(SimRobot):
    def walk(self, x: float, y: float, theta: float = 0.0) -> bool:
        super().walk(x, y, theta)
        return False


def test_a_walk_cut_short_is_not_done() -> None:
    outcomes = execute([Step("walk", move=(2.0, 0.0, 0.0))], _decisions({"walk"}), _Stopped(), lambda t, a: None)
    assert not outcomes[0].executed and outcomes[0].detail == {"move": [2.0, 0.0, 0.0], "interrupted": True}
    assert "interrupted" in outcomes[0].reason


def test_a_new_way_of_doing_an_action_is_one_more_table_entry() -> None:
    """A robot that speaks loudly its own way (here: twice as loud as the quiet voice, capped)
    plugs in its runner without touching execute."""
    calls: list[Any] = []

    def shout(robot: Robot, step: Step) -> Ran:
        calls.append(step.text)
        robot.say(step.text.upper(), min(1.0, 2 * QUIET_VOLUME))
        return Ran({"volume": min(1.0, 2 * QUIET_VOLUME), "shouted": True})

    robot = SimRobot()
    outcomes = execute([Step("talkLoudly", text="fire")], _decisions({"talkLoudly"}), robot,
                       lambda t, a: None, actions={**ACTIONS, "talkLoudly": shout})
    assert calls == ["fire"] and outcomes[0].detail["shouted"] is True
    assert robot.actions_log[0]["text"] == "FIRE" and robot.actions_log[0]["volume"] != LOUD_VOLUME
