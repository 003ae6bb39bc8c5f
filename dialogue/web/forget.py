"""The page's "forget the last place" (issue 32): a wrong name taken back from the page.

`LastPlace` knows the last place the robot finished (the learning curve's latest point), whether
the robot is idle now (it waits at its keyboard between places, or the session is over) and the
handler that does the forgetting: what `normbot forget PLACE` does, on the session's own KB and
scene model, both on disk before it returns (agent.webview.forget_handler). The server's
POST /api/forget calls `forget`, which runs the handler only for the place offered, only while
the robot is idle, and under a lock that the robot takes before it goes back to work
(`idle(False)`): the KB and the model are never changed under the robot's feet. Its state is
the view's "forget" part (schema.ForgetPart).
"""

from __future__ import annotations

import threading
from typing import Callable

from normbot.errors import NormbotError

from .schema import ForgetPart
from .view import LiveView

#: What forgets a place: its id -> the correction's id (NormbotError when nothing could be forgotten).
Forgetter = Callable[[str], str]


class LastPlace:
    """Which place the page may forget now, and the forgetting itself (see the module docstring)."""

    def __init__(self, view: LiveView, refresh: Callable[[], None] | None = None) -> None:
        self.view, self.refresh = view, refresh
        self._handler: Forgetter | None = None
        self._lock = threading.Lock()  # held by a forget in flight; idle(False) waits for it
        self._place: str | None = None
        self._label: str | None = None
        self._idle = False
        self._forgotten: dict[str, str] = {}  # place id -> its correction's id

    def offer(self, handler: Forgetter) -> None:
        """The page may forget the last place with `handler` (the agent's side gives it)."""
        with self._lock:
            self._handler = handler
            self._publish()

    def finished(self, place_id: str, label: str | None) -> None:
        """The robot finished the place `place_id` (told `label`): it is the one offered now."""
        with self._lock:
            self._place, self._label = place_id, label
            self._publish()

    def idle(self, on: bool) -> None:
        """The robot waits now (`on`: at its keyboard, or the session is over) or goes back to
        work (after a forget in flight has finished: the lock)."""
        with self._lock:
            if self._idle != on:
                self._idle = on
                self._publish()

    def forget(self, place_id: str) -> tuple[int, dict[str, object]]:
        """Forget `place_id` if it is the one offered and the robot is idle: (HTTP status, reply)."""
        with self._lock:
            if self._handler is None:
                return 409, {"status": "refused", "error": "this session cannot forget a place from the page"}
            if place_id in self._forgotten:
                return 409, {"status": "already-forgotten", "place": place_id,
                             "correction": self._forgotten[place_id]}
            if self._place is None or place_id != self._place:
                return 409, {"status": "stale", "place": self._place,
                             "error": "only the last place the robot finished can be forgotten here"}
            if not self._idle:
                return 409, {"status": "busy", "place": place_id,
                             "error": "the robot is at work: forget the place when it waits between places "
                                      "or once the session is over"}
            try:
                ref = self._handler(place_id)
            except NormbotError as exc:
                return 422, {"status": "invalid", "place": place_id, "error": str(exc)}
            self._forgotten[place_id] = ref
            self._publish()
            if self.refresh is not None:
                self.refresh()  # the norm table without the place's answers (the robot still idle)
        return 200, {"status": "forgotten", "place": place_id, "correction": ref}

    def _publish(self) -> None:  # under the lock
        part: ForgetPart = {"place": self._place, "label": self._label, "offered": self._handler is not None,
                            "ready": self._handler is not None and self._idle and self._place is not None
                            and self._place not in self._forgotten,
                            "forgotten": self._forgotten.get(self._place) if self._place is not None else None}
        self.view.set("forget", part)
