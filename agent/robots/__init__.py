"""Robot backends behind the `Robot` protocol, by name.

`ROBOTS` maps a name to a factory taking that kind's options (`ROBOT_OPTIONS[name]`, one
dataclass per robot kind: agent/robots/config.py), or their fields as keywords
(``ROBOTS["pepper"](qi_url=...)``, ``ROBOTS["pepper"](PepperOptions(qi_url=...))``);
`ROBOT_CHANNELS` names the robots that say the words to a person themselves (Pepper), and the
channel that does it (``ROBOT_CHANNELS["pepper"](robot, speech=True)``). The factories import
their module on call, so importing this package pulls in neither qi nor cv2.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from .base import LOUD_VOLUME, QUIET_VOLUME, Robot, ShowsWebview, StreamsFrames
from .config import ROBOT_OPTIONS, PepperOptions, RobotOptions, SimOptions, robot_options

__all__ = ["ROBOTS", "ROBOT_CHANNELS", "ROBOT_OPTIONS", "LOUD_VOLUME", "QUIET_VOLUME", "Robot", "RobotOptions",
           "PepperOptions", "SimOptions", "ShowsWebview", "StreamsFrames", "make_robot", "robot_options"]


def _sim(options: SimOptions | None = None, **values: Any) -> Robot:
    from .sim import SimRobot

    o = robot_options("sim", options, **values)
    assert isinstance(o, SimOptions)
    return SimRobot.from_options(o)


def _pepper(options: PepperOptions | None = None, **values: Any) -> Robot:
    from .pepper import PepperRobot

    o = robot_options("pepper", options, **values)
    assert isinstance(o, PepperOptions)
    return PepperRobot(options=o)


ROBOTS: dict[str, Callable[..., Robot]] = {"sim": _sim, "pepper": _pepper}


def _pepper_channel(robot: Any, *, speech: bool = False, **options: Any) -> Any:
    from .pepper_channel import PepperChannel

    return PepperChannel(robot, speech=speech, **options)


#: The robots whose own voice is the channel for a person beside them (else: the terminal's).
ROBOT_CHANNELS: dict[str, Callable[..., Any]] = {"pepper": _pepper_channel}


def make_robot(name: str, options: RobotOptions | Mapping[str, Any] | None = None, **values: Any) -> Robot:
    """The robot called `name` (see ROBOTS), built from its options (the kind's dataclass, a
    mapping of its fields, or the fields as keywords); not yet set up."""
    from normbot.errors import RobotError

    try:
        factory = ROBOTS[name]
    except KeyError:
        raise RobotError(f"unknown robot {name!r}; choose one of {', '.join(sorted(ROBOTS))}") from None
    return factory(robot_options(name, options, **values))
