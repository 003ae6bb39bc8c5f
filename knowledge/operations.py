"""Whole-KB operations on a `NormKB` through its public face (its methods and its read side,
`kb.read`): recompute it under another rule, merge two, load a norm pack, check it against its
evidence log. (`NormKB.verify`, `absorb` and `load_pack` call these; the graph is `kb.read.graph`.)"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any, Protocol, TypeVar

from normbot.errors import KnowledgeBaseError

from . import corrections as cx
from .deontic import OPERATORS
from .names import MAX_NAME, check_record
from .rows import ANSWERS, NONE, from_row
from .packs import read_pack
from .reader import KBReader
from .rows import Evidence
from .vocabulary import Vocabulary


class Writable(Protocol):
    """What these operations need of a KB: `NormKB` (kb.py) is one; `type(kb)` makes new ones."""

    read: KBReader

    def __init__(self, rule: Any = ..., *, actions: Any = ..., inherit_reliability: float = ...,
                 vocabulary: Vocabulary | None = None) -> None: ...

    def add_evidence(self, ev: Evidence) -> bool: ...

    def take_vocabulary(self, other: Any) -> None: ...

    def refit(self) -> None: ...

    def __len__(self) -> int: ...


KB = TypeVar("KB", bound=Writable)


def empty_like(kb: KB, rule: Any = None) -> KB:
    """A KB with `kb`'s vocabulary and settings, no evidence (under `rule`, or its own)."""
    read = kb.read
    return type(kb)(rule if rule is not None else read.rule, actions=[], inherit_reliability=read.inherit_reliability,
                    vocabulary=read.vocabulary)


def with_rule(kb: KB, rule: Any) -> KB:
    """A copy whose intervals are recomputed from the same evidence under another rule."""
    out = empty_like(kb, rule)
    for ev in kb.read.evidence:
        out.add_evidence(ev)
    if kb.read.priors is not None:  # the new contexts keep their prior under the other rule
        out.use_priors(kb.read.priors.union(None))
    out.refit()
    return out


def merge(a: KB, b: KB) -> KB:
    """A new KB with both KBs' evidence, each evidence id counted once.

    Each KB's evidence keeps the order it was added in (the order an order-dependent rule,
    like the paper's, replays), and the two are interleaved by time: so merging a KB with
    itself changes none of its norms, even where a norm pack (dated 1970) was loaded after
    the answers. The rule and inheritance discount are `a`'s; actions, contexts and
    hierarchy are the union, and so are the new contexts' priors (knowledge/prior.py; a context
    begun as new in both keeps `a`'s first look).
    """
    out = empty_like(a)
    out.take_vocabulary(b)
    mine, theirs = a.read.evidence, b.read.evidence
    ids = {ev.id: ev for ev in mine}
    for ev in theirs:
        held = ids.setdefault(ev.id, ev)
        if held != ev:
            fields = [f for f in held._fields if getattr(held, f) != getattr(ev, f)]
            what = "; ".join(f"{f} {getattr(held, f)!r} against {getattr(ev, f)!r}" for f in fields)
            raise KnowledgeBaseError(f"cannot merge: evidence id {ev.id!r} differs between the two KBs ({what}); "
                                     "one id names one record: give one of them a new id")
    i = j = 0
    while i < len(mine) or j < len(theirs):  # merge two ordered lists by time; ties: this KB's first
        if j == len(theirs) or (i < len(mine) and mine[i].time <= theirs[j].time):
            out.add_evidence(mine[i])  # no change when it came in from `b` already
            i += 1
        else:
            out.add_evidence(theirs[j])
            j += 1
    pa, pb = a.read.priors, b.read.priors
    if pa is not None or pb is not None:
        out.use_priors(pa.union(pb) if pa is not None else pb.union(None))  # type: ignore[union-attr]
    out.refit()
    return out


def load_pack(kb: KB, path: "str | Path") -> int:
    """Load a norm pack (YAML file of given norms) into `kb`; returns how many were new."""
    added = 0
    for i, ev in enumerate(read_pack(path)):
        try:
            added += kb.add_evidence(ev)
        except KnowledgeBaseError as exc:
            hint = (" (the pack changed since it was loaded: its norms keep their ids, so load the new "
                    "pack into a KB without the old one, or give it a new name)") if "already holds" in str(exc) else ""
            raise KnowledgeBaseError(f"{path}: norms[{i}]: {exc}{hint}") from exc
    return added


def verify(kb: KB) -> list[str]:
    """Recompute the view from the evidence log, every record checked again (a refitting rule:
    under the held estimates); the disagreements (empty when consistent)."""
    read = kb.read
    if read.rule.refits:
        return _verify_counts(read)
    fresh = empty_like(kb)
    for i, ev in enumerate(read.log.records()):  # every record checked again, as when it was added
        try:
            if not fresh.add_evidence(ev):
                raise KnowledgeBaseError("duplicate evidence id")
        except KnowledgeBaseError as exc:
            raise KnowledgeBaseError(f"{read.log.file or 'evidence'}: record {i + 1} (id {ev.id}): {exc}") from exc
    return read.view.differences(fresh.read.view)


def _verify_counts(read: KBReader) -> list[str]:
    """`verify` under a refitting rule, in one pass over the log: its norms are a function of
    the counts and the held estimates, so every record is checked and counted, the counts are
    compared with the snapshot's, and the norms with what those counts give (`view.check`):
    `read validate` on 300,000 answers in a few seconds. Rows of plain printable text (nearly all)
    are checked field by field on the text; any other row goes through the full checks."""
    actions, tally = read.vocabulary.actions, read.view.tally
    kinds: Counter = Counter()
    unknown: Counter = Counter()
    packs: list = []
    seen: set[str] = set()
    latest = None
    corrected = False
    for i, row in enumerate(read.log.rows()):
        fields = row.split("|")
        if len(fields) == 9 and "%" not in row and row.isprintable():
            eid, c, a, op, answer, source, location, time, own = fields
            plain = (0 < len(eid) <= MAX_NAME and 0 < len(c) <= MAX_NAME and 0 < len(source) <= MAX_NAME
                     and 0 < len(time) <= MAX_NAME and len(location) <= MAX_NAME and location != "" and a in actions
                     and op in OPERATORS and answer in ANSWERS and own == NONE
                     and not (eid.isspace() or c.isspace() or source.isspace() or time.isspace()))
        else:
            plain = False
        if plain:
            if eid in seen:
                raise KnowledgeBaseError(f"{read.log.file}: record {i + 1} (id {eid}): duplicate evidence id")
            seen.add(eid)
            latest = source
            if ANSWERS[answer] is None:
                unknown[source] += 1
            else:
                kinds[(c, a, op, ANSWERS[answer], source, None)] += 1
            continue
        try:
            ev = from_row(row)
        except ValueError as exc:
            raise KnowledgeBaseError(f"{read.log.file}: record {i + 1} is not an evidence record: expected 9 "
                                     "'|'-separated fields id|context|action|operator|answer|source|location|time|"
                                     f"reliability ({exc}); restore the log from a copy") from None
        try:
            if ev.id in seen:
                raise KnowledgeBaseError("duplicate evidence id")
            seen.add(ev.id)
            check_record(ev)
            if cx.is_correction(ev):  # its "action" is its kind
                corrected = True
                continue
            read.vocabulary.check_action(ev.action)
        except KnowledgeBaseError as exc:
            raise KnowledgeBaseError(f"{read.log.file or 'evidence'}: record {i + 1} (id {ev.id}): {exc}") from exc
        if _count(ev, kinds, unknown, packs):
            latest = ev.source
    if corrected:  # every record checked above; the view counts the corrected history (corrections.py)
        kinds, unknown, packs, latest = Counter(), Counter(), [], None
        for ev in cx.effective(read.log.records()):
            if _count(ev, kinds, unknown, packs):
                latest = ev.source
    stored = Counter({(c, a, op, answer, source, own): n for (c, a), (op, answer, source, own), n in tally.kinds()})
    problems = []
    if stored != kinds:
        diff = next(iter((stored - kinds) + (kinds - stored)))
        problems.append(f"the answer counts differ from what the evidence log holds (e.g. {'|'.join(map(str, diff))})")
    answers, fixed = Counter(), Counter()
    for (_, _, _, _, source, own), n in kinds.items():
        answers[source] += n
        if own is not None:
            fixed[source] += n
    if (+Counter(tally.answers) != answers or +Counter(tally.fixed) != fixed
            or tally.answered_pairs != len({(c, a) for c, a, *_ in kinds})):
        # (a snapshot read one context at a time has each source's totals from its head)
        problems.append("the answer counts per source differ from what the evidence log holds")
    if Counter(tally.unknown) + Counter() != unknown or tally.latest_source != latest:
        problems.append("the don't-know counts or the latest source differ from what the evidence log holds")
    if list(read.view.packs.values()) != packs:
        problems.append("the norm-pack entries differ from what the evidence log holds")
    return problems + read.view.check()


def _count(ev: Evidence, kinds: Counter, unknown: Counter, packs: list) -> bool:
    """Count one checked record as the view does: an answer by its kind, a "don't know" per
    source, a pack entry in `packs`; whether it was an answer (its source the latest then)."""
    if ev.given is not None:
        packs.append(ev)
        return False
    if ev.answer is None:
        unknown[ev.source] += 1
    else:
        kinds[(ev.context, ev.action, ev.operator, ev.answer, ev.source, ev.reliability)] += 1
    return True


__all__ = ["Writable", "empty_like", "load_pack", "merge", "verify", "with_rule"]
