"""`TabletWatch`: keeps normbot's page on Pepper's chest tablet for a session (the robot's side of
ALTabletService; PepperRobot.show_webview makes one).

The page is re-shown when it is gone at the next place (the tablet slept, or an app took the
screen), and a page that never reports in within `load_s` (a blank page: an address the tablet
cannot reach) is said in one line with why.
"""

from __future__ import annotations

import threading
import time
from typing import Callable
from urllib.parse import urlparse

from normbot.errors import RobotConnectionError, RobotError

from .pepper_client import PepperClient
from .pepper_codec import is_loopback
from .pepper_naoqi import why_not_shown


class TabletWatch:
    """Keeps `url` on the robot's tablet for a session (see the module docstring).

    `loaded_at()` gives when a device last loaded the page (time.monotonic(), or None: the web
    app's view, `page_loaded_at`); without it a blank page cannot be told from a shown one."""

    def __init__(self, robot: PepperClient, url: str, loaded_at: Callable[[], float | None] | None,
                 load_s: float = 8.0, shown_at: float | None = None) -> None:
        self.robot, self.url, self.loaded_at, self.load_s = robot, url, loaded_at, float(load_s)
        self.shown_at = time.monotonic() if shown_at is None else shown_at
        self.blank: str | None = None  # what was said about a page that did not load
        self._timer: threading.Timer | None = None
        self.arm(self.shown_at)

    def arm(self, shown_at: float) -> None:
        """Check, `load_s` from now, that the page reported in after `shown_at` (when
        showWebview was sent: the tablet may load it before the call returns)."""
        self.shown_at = shown_at
        self.cancel()
        if self.loaded_at is not None:
            self._timer = threading.Timer(self.load_s, self.check_loaded)
            self._timer.daemon = True
            self._timer.start()

    def cancel(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None

    def reported(self) -> bool:
        """The page reported in since it was last shown."""
        at = self.loaded_at() if self.loaded_at is not None else None
        return at is not None and at >= self.shown_at

    def check_loaded(self) -> str | None:
        """Say, once, that the page did not load (a blank page); the reason, or None."""
        if self.loaded_at is None or self.reported() or self.blank is not None or not self.robot.connected:
            return None
        host = urlparse(self.url).hostname or ""
        try:
            why = why_not_shown(self.robot, self.url, host, is_loopback(host))
        except RobotError:
            why = f"Pepper's tablet did not show {self.url}"
        self.blank = (f"{why} (it shows a blank page: nothing loaded the page in {self.load_s:g} s); open it "
                      "on a phone or a laptop instead")
        self.robot.record("tablet", method="blank", url=self.url)
        self.robot.notify(self.blank)
        return self.blank

    def keep(self) -> bool:
        """At a new place: show the page again if it is gone (asleep, an activity took the
        screen); True when it was re-shown."""
        try:
            now = str(self.robot.call("ALTabletService", "getCurrentUrl"))
        except RobotConnectionError:
            raise
        except RobotError:
            return False  # a tablet that cannot say: nothing to compare
        if now == self.url:
            return False
        try:
            self.robot.call("ALTabletService", "wakeUp")
        except RobotConnectionError:
            raise
        except RobotError:
            pass
        sent = time.monotonic()
        shown = bool(self.robot.call("ALTabletService", "showWebview", self.url))
        self.robot.record("tablet", method="showWebview", url=self.url, shown=shown, again=True)
        self.robot.notify(f"the page on Pepper's tablet was gone (it slept, or an app took the screen): "
                          f"shown again ({self.url})")
        self.blank = None
        self.arm(sent)
        return True
