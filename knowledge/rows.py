"""Evidence records as rows of text fields: the in-memory and on-disk form of the evidence log.

A knowledge base may hold hundreds of thousands of answers. Keeping each one as a tuple of the
strings it is saved as makes loading and saving a matter of splitting and joining lines (the
YAML file holds the log as one `|`-separated block, see store.py); `Evidence` objects are made
only when someone asks for them.

Fields: id|context|action|operator|answer|source|location|time|reliability, where answer is
yes / no / unknown or "bel,pl" (a given norm from a pack), and "-" stands for a missing
location or reliability. `%`, `|`, control characters and a leading space are %-escaped.
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

from .ds import Interval

FIELDS = ("id", "context", "action", "operator", "answer", "source", "location", "time", "reliability")
SEP = "|"
NONE = "-"
#: The one mapping of a yes/no question's answer text to the answer a KB stores (None: "don't
#: know"), used by evidence rows, snapshots, transcripts, the dialogue's replies and `kb answer`.
ANSWERS: dict[str, bool | None] = {"yes": True, "no": False, "unknown": None}
#: ... and back.
ANSWER_TEXT: dict[bool | None, str] = {answer: text for text, answer in ANSWERS.items()}
#: Characters that cannot stand in a field of a YAML literal block line: the separator, the escape
#: character, control characters (C0, DEL, C1), YAML's extra line breaks and the BOM.
_SPECIAL = "%|\x00-\x1f\x7f-\x9f\u2028\u2029\ufeff"
_NEEDS_ESCAPE = re.compile(rf"[{_SPECIAL}]|^ |^-$")
_SPECIAL_CHAR = re.compile(rf"[{_SPECIAL}]")
_ESCAPED = re.compile(r"%u([0-9A-F]{4})|%([0-9A-F]{2})")
Row = str  # one evidence line, fields joined by SEP
#: the source of an answer that names none: the person the robot asks
DEFAULT_SOURCE = "human"


class Evidence(NamedTuple):
    """One answer (or one given norm from a pack) about a norm, as it was received.

    `answer` is True (yes), False (no) or None (don't know: logged, adds no evidence). A norm
    pack's entry has `given` (an interval) instead of an answer. `reliability` None means the
    rule's default for the source.
    """

    id: str
    context: str
    action: str
    operator: str
    answer: bool | None
    source: str = DEFAULT_SOURCE
    location: str | None = None
    time: str = ""
    reliability: float | None = None
    given: Interval | None = None


def escape(text: str) -> str:
    """Make `text` safe as a field: %XX / %uXXXX for special characters, a leading space, a lone "-"."""
    if not _NEEDS_ESCAPE.search(text):
        return text
    out = _SPECIAL_CHAR.sub(lambda m: f"%{ord(m.group()):02X}" if ord(m.group()) < 0x100 else f"%u{ord(m.group()):04X}", text)
    if out.startswith(" "):
        out = "%20" + out[1:]
    return "%2D" if out == "-" else out


def unescape(text: str) -> str:
    if "%" not in text:
        return text
    return _ESCAPED.sub(lambda m: chr(int(m.group(1) or m.group(2), 16)), text)


def to_row(ev: Evidence) -> Row:
    answer = f"{ev.given.bel!r},{ev.given.pl!r}" if ev.given is not None else ANSWER_TEXT[ev.answer]
    return SEP.join((
        escape(ev.id), escape(ev.context), escape(ev.action), ev.operator, answer, escape(ev.source),
        NONE if ev.location is None else escape(ev.location), escape(ev.time),
        NONE if ev.reliability is None else repr(float(ev.reliability)),
    ))


def parse_unit(text: str) -> float:
    """A number in [0, 1] from a row field; ValueError otherwise."""
    value = float(text)
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise ValueError(f"must be a finite number in [0, 1], got {text!r}")
    return value


def from_row(row: Row) -> Evidence:
    """The Evidence a (validated) row stands for."""
    eid, context, action, operator, answer, source, location, time, reliability = row.split(SEP)
    given = None
    if answer in ANSWERS:
        value = ANSWERS[answer]
    else:
        bel, pl = answer.split(",")
        given, value = Interval(float(bel), float(pl)), None
    return Evidence(
        unescape(eid), unescape(context), unescape(action), operator, value, unescape(source),
        None if location == NONE else unescape(location), unescape(time),
        None if reliability == NONE else float(reliability), given,
    )
