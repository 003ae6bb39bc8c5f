"""The KB's names: the robot's actions, and what a context, action, source or id may be called."""

from __future__ import annotations

import unicodedata
from datetime import datetime, timezone

from typing import TYPE_CHECKING

from normbot.errors import KnowledgeBaseError

from .deontic import check_operator

if TYPE_CHECKING:
    from .rows import Evidence

PEPPER_ACTIONS: tuple[str, ...] = ("talkLoudly", "talkQuietly", "beQuiet", "listen", "watch", "walk")
ACTION_DESCRIPTIONS: dict[str, str] = {
    "talkLoudly": "speak at a higher volume",
    "talkQuietly": "lower volume when speaking",
    "beQuiet": "do not speak",
    "listen": "process incoming audio",
    "watch": "capture images for processing",
    "walk": "move around",
}


#: The longest name (context, action, source, location, evidence id) a KB takes.
MAX_NAME = 200


def check_name(kind: str, name: object) -> str:
    """A name in the KB: a non-empty string of at most MAX_NAME characters that can be written
    as UTF-8, without control or invisible formatting characters (line breaks, tabs, bidi
    controls, zero-width characters), which would make two names look the same."""
    if not isinstance(name, str) or not name.strip():
        raise KnowledgeBaseError(f"{kind} must be a non-empty string, got {name!r}")
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise KnowledgeBaseError(f"{kind} {name!r} is not valid text (bytes that are not UTF-8?)") from None
    if len(name) > MAX_NAME:
        raise KnowledgeBaseError(f"{kind} is {len(name)} characters long; at most {MAX_NAME} are allowed")
    if not name.isprintable():  # fast path: most names are printable (a space is, a tab is not)
        bad = next(c for c in name if not c.isprintable() and c != " ")
        if unicodedata.category(bad) in ("Cc", "Cf", "Zl", "Zp", "Cs", "Co", "Cn"):
            what = unicodedata.name(bad, "") or "a control character"
            raise KnowledgeBaseError(f"{kind} {name!r} holds the invisible or control character U+{ord(bad):04X} "
                                     f"({what}); use letters, digits, '_' and spaces")
    return name


def check_record(ev: "Evidence") -> None:
    """An evidence record's names, operator and reliability, as a KB takes them (not its action,
    which is the KB's vocabulary's to check)."""
    for name in ("id", "context", "source", "time"):
        check_name(f"evidence {name}", getattr(ev, name))
    if ev.location is not None:
        check_name("evidence location", ev.location)
    check_operator(ev.operator)
    if ev.reliability is not None and not (0.0 <= ev.reliability <= 1.0):
        raise KnowledgeBaseError(f"reliability must be in [0, 1], got {ev.reliability!r}")


def now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="microseconds")


__all__ = ["ACTION_DESCRIPTIONS", "MAX_NAME", "PEPPER_ACTIONS", "check_name", "check_record", "now_iso"]
