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
#: the default discount of an inherited norm per `is_a` step (a KB's `inherit_reliability`): the
#: one home of this number (NormKB's default, a KB file without the key, docs/knowledge.md)
INHERIT_RELIABILITY = 0.8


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
        bad = next((c for c in name if _refused(c)), None)
        if bad is not None:
            what = unicodedata.name(bad, "") or "a control character"
            raise KnowledgeBaseError(f"{kind} {name!r} holds the invisible or control character U+{ord(bad):04X} "
                                     f"({what}); use letters, digits, '_' and spaces")
    return name


#: The kinds of character a name may not hold: control, invisible formatting (bidi controls,
#: zero-width), line and paragraph separators, lone surrogates (bytes that are not UTF-8),
#: private-use and unassigned code points.
REFUSED_CATEGORIES = frozenset({"Cc", "Cf", "Zl", "Zp", "Cs", "Co", "Cn"})


def _refused(c: str) -> bool:
    return not c.isprintable() and c != " " and unicodedata.category(c) in REFUSED_CATEGORIES


def clean_name(text: str) -> str:
    """`text` made a name `check_name` takes, for names the robot makes from outside text (a
    tour folder's name becomes a place's): each run of refused characters (a line break, a tab,
    a bidi control, a byte that is not UTF-8) is one space, the ends are stripped, and it is cut
    to MAX_NAME characters. The same text always gives the same name (a resume finds its
    places); a name that is already fine is kept as it is. May be "" (nothing printable left)."""
    if text.isprintable() and len(text) <= MAX_NAME:
        return text
    out: list[str] = []
    gap = False
    for c in text:
        if _refused(c):
            gap = True
            continue
        if gap and out and out[-1] != " " and c != " ":
            out.append(" ")
        gap = False
        out.append(c)
    return "".join(out).strip()[:MAX_NAME].rstrip()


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


__all__ = ["ACTION_DESCRIPTIONS", "INHERIT_RELIABILITY", "MAX_NAME", "PEPPER_ACTIONS", "REFUSED_CATEGORIES", "check_name", "check_record",
           "clean_name", "now_iso"]
