"""The Pepper robot as its helper modules see it (pepper_naoqi, pepper_safety, pepper_keep,
pepper_speech, pepper_check, pepper_tablet): `PepperClient`, a Protocol that `PepperRobot` meets,
and `SessionChanges`, what a session found on the robot and changed, which the helpers read and
write in the open. So no helper imports pepper.py, and none touches a private field of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Protocol

from .config import PepperOptions
from .qi_link import QiLink


@dataclass
class SessionChanges:
    """What this session read from the robot and what it changed, to be put back at close."""

    #: What the robot had before the session changed anything (pepper_keep's record), or None.
    before: dict[str, Any] | None = None
    #: The speech gain (ALTextToSpeech's volume) at setup, and the one set last.
    initial_gain: float | None = None
    gain: float | None = None
    #: Autonomous Life's state to put back (it was disabled for the session), or None.
    restore_life: str | None = None
    #: Basic awareness runs, so it is paused while the robot looks.
    pause_awareness: bool = False
    #: (language, words) given to ALSpeechRecognition, once per session.
    vocabulary: tuple[str, tuple[str, ...]] | None = None
    #: The camera subscription open now, or None.
    camera_handle: str | None = None


class StopCheck(Protocol):
    """What stops the session (pepper_safety.SafetyWatch)."""

    reason: str | None

    def check(self) -> None: ...


class PepperClient(Protocol):
    """What the helpers use of the robot: its options, its link, its notices and log, and the
    state they share with it."""

    options: PepperOptions
    link: QiLink
    changes: SessionChanges
    keep: Any  # agent.state.RobotKeep | None
    notify: Callable[[str], None]
    safety: StopCheck | None
    #: Read at setup: Autonomous Life's state, the master volume (0..100).
    life_state: str | None
    master_volume: int | None
    #: What the last `recognize` heard and did not take, or None.
    rejected: str | None

    @property
    def qi_url(self) -> str: ...

    @property
    def connected(self) -> bool: ...

    def call(self, service: str, method: str, *args: Any, async_: bool = False,
             timeout_s: float | None = None) -> Any: ...

    def record(self, action: str, **fields: Any) -> None: ...
