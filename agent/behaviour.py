"""The planned behaviour at a location, and its execution through the reasoner's filter.

A behaviour is a list of steps, each one of the robot's actions or a wish to speak:

    - speak: "Hello, I am Pepper."     # becomes talkLoudly, talkQuietly or beQuiet (the reasoner)
    - listen: 3                         # seconds
    - watch: 2
    - walk: [1.0, 0.0, 0.0]             # x, y metres and theta radians, in the robot frame
    - talkQuietly: "Excuse me."         # a speech action named explicitly

Only what the reasoner permits reaches the robot; a blocked step is said (through the dialogue
channel, so in a quiet place it is printed, not spoken) and logged.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

from knowledge import PEPPER_ACTIONS
from normbot.datafile import Fields, read_data
from normbot.errors import ScenarioError

from .reasoner import Decision, speech_choice
from .robots.base import LOUD_VOLUME, QUIET_VOLUME, Robot

STEP_KINDS = ("speak", *PEPPER_ACTIONS)  # a wish to speak, or one of the robot's actions named


@dataclass(frozen=True)
class Step:
    kind: str
    text: str = ""
    duration_s: float = 2.0
    move: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def actions(self) -> tuple[str, ...]:
        """The actions this step may become (a wish to speak may become any speech mode)."""
        return ("talkLoudly", "talkQuietly") if self.kind == "speak" else (self.kind,)


@dataclass
class Outcome:
    step: Step
    action: str  # what it became (speak -> talkQuietly, ...)
    executed: bool
    reason: str
    detail: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"step": self.step.kind, "action": self.action, "executed": self.executed, "reason": self.reason,
                **({"text": self.step.text} if self.step.text else {}), **self.detail}


def parse_behaviour(raw: Any, where: str = "behaviour", *, path: str | os.PathLike[str] | None = None) -> list[Step]:
    """Steps from their YAML form (see the module docstring). `where` names the list in its file,
    `path` (when given) the file: a bad step then reports the file, the field and its line."""

    def fail(at: str, problem: str) -> ScenarioError:
        if path is None:
            return ScenarioError(f"{at}: {problem}")
        exc = Fields(path, ScenarioError).fail(at, problem)
        assert isinstance(exc, ScenarioError)
        return exc

    if raw is None:
        return []
    if not isinstance(raw, list):
        raise fail(where, f"expected a list of steps, got {type(raw).__name__}")
    steps = []
    for i, item in enumerate(raw):
        if isinstance(item, str):
            item = {item: None}
        if not isinstance(item, dict) or len(item) != 1:
            raise fail(f"{where}[{i}]", f"a step is one of {', '.join(STEP_KINDS)} with its argument, "
                                f"e.g. '- speak: Hello' or '- walk: [1, 0, 0]'; got {item!r}")
        (kind, arg), = item.items()
        if kind not in STEP_KINDS:
            raise fail(f"{where}[{i}]", f"unknown step {kind!r}; use one of {', '.join(STEP_KINDS)}")
        try:
            if kind == "walk":
                move = tuple(float(v) for v in (arg if isinstance(arg, list) else [0.5 if arg is None else arg, 0, 0]))
                if len(move) != 3 or not all(math.isfinite(v) for v in move):
                    raise ValueError("walk takes [x, y, theta], finite numbers")
                steps.append(Step(kind, move=move))  # type: ignore[arg-type]
            elif kind in ("listen", "watch"):
                duration = float(arg if arg is not None else 2.0)
                if not (math.isfinite(duration) and duration > 0):
                    raise ValueError("a duration in seconds must be a positive number")
                steps.append(Step(kind, duration_s=duration))
            else:
                steps.append(Step(kind, text=str(arg or "")))
        except (TypeError, ValueError) as exc:
            raise fail(f"{where}[{i}] ({kind})", f"bad argument {arg!r}: {exc}") from exc
    return steps


def load_behaviour(path: str | os.PathLike[str]) -> list[Step]:
    """The steps of a behaviour file (a YAML list of steps; see the module docstring)."""
    return parse_behaviour(read_data(path, "behaviour", ScenarioError), str(path))


def planned_actions(steps: Sequence[Step]) -> list[str]:
    """The actions the robot plans here, for the question policy's weighting."""
    out: list[str] = []
    for s in steps:
        out += [a for a in s.actions if a not in out]
    return out


def _clause(reason: str) -> str:
    """A reason said after a colon: "Not learned yet..." -> "not learned yet..." ("I ..." as it is)."""
    return reason if reason.startswith("I ") else reason[:1].lower() + reason[1:]


@dataclass(frozen=True)
class Ran:
    """What one action did on the robot: `detail` for the outcome, and `short` (why) when the
    robot stopped before the action's end (the step is then recorded as not done)."""

    detail: dict[str, Any] = field(default_factory=dict)
    short: str | None = None


#: How one action runs on a robot: the robot and the step, to what it did.
ActionRunner = Callable[[Robot, Step], Ran]


def _speak(volume: float) -> ActionRunner:
    def speak(robot: Robot, step: Step) -> Ran:
        robot.say(step.text or "Hello.", volume)
        return Ran({"volume": volume})
    return speak


def _be_quiet(robot: Robot, step: Step) -> Ran:  # Pepper says nothing
    return Ran({"silenced": step.text} if step.text else {})


def _listen(robot: Robot, step: Step) -> Ran:
    return Ran({"heard": robot.listen(step.duration_s)})


def _watch(robot: Robot, step: Step) -> Ran:
    return Ran({"frames": len(robot.watch(step.duration_s))})


def _walk(robot: Robot, step: Step) -> Ran:
    arrived = robot.walk(*step.move)
    detail: dict[str, Any] = {"move": list(step.move)}
    if arrived is False:  # the robot stopped short (Pepper: an obstacle, collision avoidance)
        detail["interrupted"] = True
        return Ran(detail, "the walk was interrupted before its end (the robot stopped short: an "
                           "obstacle, or collision avoidance)")
    return Ran(detail)


#: The action -> how it runs, for each of the robot's actions (knowledge.PEPPER_ACTIONS). A new
#: action (or a robot that runs one its own way) is one more entry: pass `actions=` to execute.
ACTIONS: dict[str, ActionRunner] = {
    "talkLoudly": _speak(LOUD_VOLUME), "talkQuietly": _speak(QUIET_VOLUME), "beQuiet": _be_quiet,
    "listen": _listen, "watch": _watch, "walk": _walk,
}


def execute(steps: Sequence[Step], decisions: Mapping[str, Decision], robot: Robot,
            tell: Callable[[str, bool], None], actions: Mapping[str, ActionRunner] = ACTIONS) -> list[Outcome]:
    """Run the steps on the robot, only those the decisions permit; returns what happened.

    Each permitted action runs through `actions` (ACTIONS: one runner per action). A blocked
    step is told: `tell(text, aloud)`, aloud only where some speech is permitted (in a place
    where the robot must be quiet it is printed and logged, not spoken).
    """
    outcomes = []
    speech = speech_choice(decisions)  # the decisions do not change while the steps run
    aloud = speech != "beQuiet"
    for step in steps:
        action = speech if step.kind == "speak" else step.kind
        d = decisions[action]
        fallback = step.kind == "speak" and action == "beQuiet"  # no speech permitted: stay quiet
        if not d.permitted and not fallback:
            outcomes.append(Outcome(step, action, False, d.reason))
            tell(f"I will not {_verb(action)} here: {_clause(d.reason)}.", aloud)
            continue
        ran = actions[action](robot, step)
        if ran.short is not None:
            outcomes.append(Outcome(step, action, False, ran.short, ran.detail))
            continue
        reason = (f"no speech is permitted: {decisions['talkQuietly'].reason}" if fallback else d.reason)
        outcomes.append(Outcome(step, action, True, reason, ran.detail))
    return outcomes


def _verb(action: str) -> str:
    return {"listen": "listen", "watch": "watch", "walk": "walk around", "talkLoudly": "talk loudly",
            "talkQuietly": "talk quietly", "beQuiet": "stay quiet"}.get(action, action)
