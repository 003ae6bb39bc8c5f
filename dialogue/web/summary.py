"""Plain data for the page: the norm table (the cells of `normbot kb show`), what a question is
about, and the names a person may tap to name a place (the places the robot knows, then the
indoor room types of dialogue/room_types.txt)."""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Any

from ..questions import Question, SceneTurn, Topic, action_phrase
from .schema import RoomsPart, TablePart

if TYPE_CHECKING:  # pragma: no cover
    from knowledge import NormKB

#: The operators the page shows, with their names.
TABLE_OPERATORS = (("P", "permitted"), ("O", "obligatory"), ("F", "forbidden"))


#: How many places the page's norm table shows: the one the robot is at, and the latest others
#: it first saw. A table of every place would cost a pass over all of them at every question (1.1 s
#: at 5,000 places: flat in history), and no phone shows 5,000 columns; `normbot kb show` lists
#: them all, and the page says how many more there are.
TABLE_PLACES = 12


def shown_contexts(kb: "NormKB", here: str | None = None, most: int = TABLE_PLACES) -> list[str]:
    """The places the page's table shows: the `most` latest first seen, with `here` (the place the
    robot is at) among them, in the order they were first seen."""
    contexts = kb.read.contexts
    recent = contexts[-most:] if most > 0 else []
    if here is not None and here not in recent and here in kb.read.vocabulary.contexts:
        recent = [here, *recent[1:]] if len(recent) >= most else [here, *recent]
    return recent


def table_view(kb: "NormKB", here: str | None = None) -> TablePart:
    """{"operators": {op: {"name", "contexts", "rows": [{"action", "cells": [{"text", "bel", "pl",
    "inherited", "prior"}]}], "more"}}}: per operator the same header and cells as `normbot kb show
    --operator OP` (knowledge.table.table_rows), for the places `shown_contexts` picks (`more`:
    how many other places the robot knows), with each cell's numbers for its colour ("-": none,
    never asked) and, for a cell that rests on a new place's prior alone, where the prior comes
    from ("like the bedroom and the office"; None otherwise)."""
    from knowledge.table import INHERITED, PRIOR, table_rows

    out: dict[str, Any] = {}
    shown = shown_contexts(kb, here)
    more = len(kb.read.vocabulary.contexts) - len(shown)
    for op, name in TABLE_OPERATORS:
        header, rows = table_rows(kb.read, op, shown)
        contexts = header[1:]
        grid = []
        for row in rows:
            action, cells = row[0], []
            for context, text in zip(contexts, row[1:]):
                if text == "-":
                    cells.append({"text": text, "bel": None, "pl": None, "inherited": False, "prior": None})
                    continue
                bel, pl = kb.read.interval(context, action, op)
                prior_row = kb.read.prior_row(context) if text.endswith(PRIOR) else None
                cells.append({"text": text, "bel": round(float(bel), 4), "pl": round(float(pl), 4),
                              "inherited": text.endswith(INHERITED),
                              "prior": prior_row.origin() if prior_row is not None else None})
            grid.append({"action": action, "phrase": action_phrase(action), "cells": cells})
        out[op] = {"name": name, "contexts": contexts, "rows": grid, "more": more}
    return {"operators": out}


def topic_view(about: Topic | None) -> dict[str, Any] | None:
    """What a question is about, for the page: a norm, or a step of the scene turn."""
    if isinstance(about, Question):
        return {"type": "norm", "context": about.context, "action": about.action, "operator": about.operator,
                "phrase": action_phrase(about.action)}
    if isinstance(about, SceneTurn):
        return {"type": "scene", "step": about.step, "label": about.label}
    return None


def question_kind(about: Topic | None) -> str:
    """ "name" for a place's name (typed), "yesno" for a norm or scene question, "text" otherwise."""
    if isinstance(about, SceneTurn) and about.step == "name":
        return "name"
    return "yesno" if about is not None else "text"


#: Shown as taps before anything is typed (all are in room_types.txt; a test checks it).
COMMON_ROOMS = ("kitchen", "bedroom", "bathroom", "living room", "office", "corridor", "dining room",
                "classroom", "library", "lobby")


@lru_cache(maxsize=1)
def room_types() -> tuple[str, ...]:
    """The indoor room types (Places365's indoor categories as words), from the package's
    dialogue/room_types.txt: one a line, lines starting with # are comments."""
    from importlib.resources import files

    text = files("dialogue").joinpath("room_types.txt").read_text(encoding="utf-8")
    return tuple(line.strip() for line in text.splitlines() if line.strip() and not line.startswith("#"))


def name_choices(labels: list[str]) -> dict[str, Any]:
    """What a place-name question offers besides the text field: the known place names (as
    the KB files them) and the few room types shown before anything is typed; the whole
    vocabulary the page filters as the person types is the view's "rooms" part (`rooms_view`),
    sent once, not with every question."""
    return {"labels": list(labels), "common": list(COMMON_ROOMS)}


def rooms_view() -> RoomsPart:
    """The view's "rooms" part: the room-type vocabulary (dialogue/room_types.txt)."""
    return {"rooms": list(room_types())}
