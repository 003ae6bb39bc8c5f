"""Corrections of what was told: a place's answers withdrawn, a context renamed or made another
name of one (issue 32). Nothing is deleted: a correction is one more record of the evidence log.

A **correction record** is an `Evidence` row of its own kind (`is_correction`: source
`correction`, id `cx-...`), appended through the log's public API like an answer:

    forget   context "place",       action "forget", location PLACE  (the place's answers withdrawn)
    rename   context OLD,           action "rename", location NEW    (OLD's answers count as NEW's)
    alias    context A,             action "alias",  location B      (A is another name of B: joined)
    undo     context "correction",  action "undo",   location ID     (correction ID no longer holds)

The norm view is a function of the **corrected history** (`effective`): the answers not withdrawn
by a forget that holds and comes after them, each renamed by the renames that hold and come after
it, in order. A correction recomputes the view from it (`rebuild`): the KB is then exactly what
answering that history from the start would have made (tests/test_knowledge_corrections.py
compares both to 1e-9). Answers given after a rename are the agent's to name rightly (it asks the
scene model, whose names are corrected alike); an undo of an undo restores the correction.

Costs: a correction reads the whole log and replays it (rare, measured in docs/BENCHMARKS.md); an
answer, a load and a save cost what they did (a correction in a loaded log's tail replays once).
"""

from __future__ import annotations

import uuid
from typing import Any, Iterable, Protocol

from normbot.errors import KnowledgeBaseError

from .names import now_iso
from .rows import Evidence



class Told(Protocol):
    """What `check` reads: the KB's read side, `kb.read` (reader.py)."""

    @property
    def evidence(self) -> list[Evidence]: ...

    @property
    def contexts(self) -> list[str]: ...

SOURCE = "correction"
KINDS = ("forget", "rename", "alias", "undo")
_SUBJECT = {"forget": "place", "undo": "correction"}


def is_correction(ev: Evidence) -> bool:
    """Whether a log record is a correction (see the module docstring), not an answer."""
    return ev.source == SOURCE and ev.id.startswith("cx-")


def correction(kind: str, subject: str, target: str) -> Evidence:
    """A new correction record: `forget` (subject: the place), `rename`/`alias` (OLD, NEW), `undo`
    (subject: the correction's id)."""
    if kind not in KINDS:
        raise KnowledgeBaseError(f"unknown correction {kind!r}; one of {', '.join(KINDS)}")
    if kind in ("forget", "undo"):
        subject, target = _SUBJECT[kind], subject
    return Evidence(f"cx-{uuid.uuid4().hex[:20]}", subject, kind, "P", None, SOURCE, target, now_iso(), None)


def holding(records: list[Evidence]) -> dict[str, bool]:
    """{correction id: whether it holds}: unless an undo of it holds (undos point back)."""
    held: dict[str, bool] = {}
    for ev in reversed(records):
        if is_correction(ev):
            held.setdefault(ev.id, True)
            if ev.action == "undo" and held[ev.id]:
                held[str(ev.location)] = False
    return held


def effective(records: list[Evidence]) -> list[Evidence]:
    """The answers of the corrected history, in order, with their corrected contexts."""
    held = holding(records)
    out: list[Evidence] = []
    # walking back, the corrections that come after each record are known when it is met
    forgotten: set[str] = set()
    renames: list[tuple[str, str]] = []  # (old, new), latest first
    for ev in reversed(records):
        if is_correction(ev):
            if held.get(ev.id):
                if ev.action == "forget":
                    forgotten.add(str(ev.location))
                elif ev.action in ("rename", "alias"):
                    renames.insert(0, (ev.context, str(ev.location)))
            continue
        if ev.location is not None and ev.location in forgotten:
            continue
        context = ev.context
        for old, new in renames:  # in the order they were made
            if context == old:
                context = new
        out.append(ev if context == ev.context else ev._replace(context=context))
    out.reverse()
    return out


def corrections(records: Iterable[Evidence]) -> list[dict[str, Any]]:
    """The corrections made, in order: id, kind, subject, target, time, whether it holds."""
    records = list(records)
    held = holding(records)
    return [{"id": ev.id, "kind": ev.action, "subject": ev.context if ev.action in ("rename", "alias") else ev.location,
             "target": ev.location if ev.action in ("rename", "alias") else None, "time": ev.time, "holds": held[ev.id]}
            for ev in records if is_correction(ev)]


def renames(records: list[Evidence]) -> list[tuple[str, str]]:
    """(old, new) of every rename and alias that holds, in the order they were made: what the
    `is_a` edges told are corrected by (Vocabulary.correct)."""
    held = holding(records)
    return [(ev.context, str(ev.location)) for ev in records
            if is_correction(ev) and held[ev.id] and ev.action in ("rename", "alias")]


def undone_names(records: list[Evidence]) -> set[str]:
    """The names only a rename or alias that was undone brought in (its NEW, where no correction
    that holds names it and no record before that correction did): no context of the corrected
    history either. Found in review: after `kb rename kitchen cookroom` and its undo, "cookroom"
    stayed a context, and the robot then offered it for a place told "cook room"."""
    held = holding(records)
    keep = {str(ev.location) for ev in records if is_correction(ev) and held[ev.id] and ev.action in ("rename", "alias")}
    out: set[str] = set()
    seen: set[str] = set()
    for ev in records:
        if is_correction(ev) and ev.action in ("rename", "alias"):
            new = str(ev.location)
            if not held[ev.id] and new not in seen and new not in keep:
                out.add(new)
            seen.add(ev.context)
            seen.add(new)
        elif not is_correction(ev):
            seen.add(ev.context)
    return out


def check(reader: Told, kind: str, subject: str, target: str | None = None) -> None:
    """Refuse a correction that would change nothing, naming what there is."""
    records = reader.evidence
    answers = effective(records)
    if kind == "forget":
        if not any(ev.location == subject for ev in answers):
            places = sorted({str(ev.location) for ev in answers if ev.location is not None})
            more = f", ... ({len(places)} in all)" if len(places) > 10 else ""
            raise KnowledgeBaseError(f"no answers at place {subject!r} to forget (places: "
                                     f"{', '.join(places[:10]) or 'none'}{more})")
    elif kind in ("rename", "alias"):
        contexts = set(reader.contexts)
        if subject not in contexts:
            raise KnowledgeBaseError(f"no context {subject!r} (contexts: {', '.join(sorted(contexts)) or 'none'})")
        if subject == target:
            raise KnowledgeBaseError(f"{subject!r} is already called {target!r}")
        if kind == "alias" and target not in contexts:
            raise KnowledgeBaseError(f"no context {target!r} to make {subject!r} another name of")
    elif kind == "undo":
        held = holding(records)
        if subject not in held:
            raise KnowledgeBaseError(f"no correction {subject!r} (corrections: {', '.join(held) or 'none'})")
        if not held[subject]:
            raise KnowledgeBaseError(f"correction {subject!r} is already undone")
