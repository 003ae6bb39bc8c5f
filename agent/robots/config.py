"""One options dataclass per robot kind, registered by name (after lerobot's robots/config.py).

`ROBOT_OPTIONS["pepper"]` is `PepperOptions`, `ROBOT_OPTIONS["sim"]` is `SimOptions`: what the
command line, a scenario or a test sets for that robot, typed and checked when it is made
(`robot_options(name, **values)`; a field the kind does not have is a TypeError, as a keyword
the robot does not take). The robot keeps its options (`robot.options`) and reads its settings
there. Importing this module pulls in neither qi nor cv2.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Callable, ClassVar, Mapping

from normbot.errors import RobotError

from .motion import SWEEP_YAW
from .pepper_codec import DEFAULT_QI_URL, MIN_CONFIDENCE
from .qi_link import QI_TIMEOUT_S

__all__ = ["RobotOptions", "SimOptions", "PepperOptions", "ROBOT_OPTIONS", "robot_options"]


@dataclass(frozen=True)
class RobotOptions:
    """The base of every robot kind's options; `kind` is the name it is registered under."""

    kind: ClassVar[str] = ""

    def to_dict(self) -> dict[str, Any]:
        """The options as keyword arguments (shallow: sources and callbacks as they are)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class SimOptions(RobotOptions):
    """The simulated robot's (agent.robots.sim.SimRobot): its frame source (one, or a mapping
    place -> source or looks), the utterances it hears, its voice's volume, its head sweep."""

    kind: ClassVar[str] = "sim"
    source: Any = None  # FrameSource | Mapping[str, FrameSource | Sequence[FrameSource]] | None
    heard: tuple[str, ...] = ()
    volume: float = 0.7
    sweep_yaw: float = SWEEP_YAW


@dataclass(frozen=True)
class PepperOptions(RobotOptions):
    """A Pepper over NAOqi's (agent.robots.pepper.PepperRobot).

    `qi_url`: the robot's NAOqi address (`tcp://<robot IP>:9559`, tcps://...:9503 with `qi_user`
    and `qi_password` for NAOqi 2.9) or a `normbot sim-pepper` URL; `call_timeout_s`: seconds any
    NAOqi call may take before the link counts as dead; `autonomous_life`: "keep" or "disable"
    Autonomous Life when it is on, None: `ask(question)` (no ask: keep); `notify`: one-line notices
    for the person at the computer; `keep`: where what the robot had before the session is
    recorded (a path, or an agent.state.RobotKeep; None: put back at close only).
    """

    kind: ClassVar[str] = "pepper"
    qi_url: str = DEFAULT_QI_URL
    connect_timeout_s: float = QI_TIMEOUT_S
    wake_up: bool = True
    sweep_yaw: float = SWEEP_YAW
    watch_fps: float = 2.0
    language: str = "English"
    listen_vocabulary: tuple[str, ...] = ("yes", "no")
    min_confidence: float = MIN_CONFIDENCE
    call_timeout_s: float = QI_TIMEOUT_S
    autonomous_life: str | None = "keep"
    ask: Callable[[str], bool] | None = None
    qi_user: str | None = None
    qi_password: str | None = field(default=None, repr=False)
    notify: Callable[[str], None] | None = None
    keep: Any = None

    def __post_init__(self) -> None:
        if self.autonomous_life not in (None, "keep", "disable"):
            raise RobotError(f"autonomous_life must be 'keep', 'disable' or None (ask), got {self.autonomous_life!r}")
        if not self.call_timeout_s > 0:
            raise RobotError(f"call_timeout_s must be > 0 seconds, got {self.call_timeout_s}")
        for name in ("connect_timeout_s", "sweep_yaw", "watch_fps", "min_confidence", "call_timeout_s"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "listen_vocabulary", tuple(self.listen_vocabulary))


#: Each robot kind's options, by the name ROBOTS knows it by.
ROBOT_OPTIONS: dict[str, type[RobotOptions]] = {"sim": SimOptions, "pepper": PepperOptions}


def robot_options(name: str, options: RobotOptions | Mapping[str, Any] | None = None,
                  **values: Any) -> RobotOptions:
    """Robot `name`'s options: `options` as they are (the kind's dataclass), or built from a
    mapping and/or keyword `values`. RobotError for an unknown kind or options of another kind."""
    try:
        kind = ROBOT_OPTIONS[name]
    except KeyError:
        raise RobotError(f"unknown robot {name!r}; choose one of {', '.join(sorted(ROBOT_OPTIONS))}") from None
    if isinstance(options, RobotOptions):
        if not isinstance(options, kind):
            raise RobotError(f"the {name} robot takes {kind.__name__}, got {type(options).__name__}")
        if values:
            from dataclasses import replace

            return replace(options, **values)
        return options
    return kind(**{**dict(options or {}), **values})
