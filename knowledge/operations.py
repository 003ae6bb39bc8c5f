"""Whole-KB operations on a `NormKB` through its public face: recompute it under another rule,
merge two, load a norm pack, check it against its evidence log, and draw it as a graph. (kb.py's
methods of the same names call these.)"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Any

from normbot.errors import KnowledgeBaseError

from .deontic import OPERATORS
from .names import MAX_NAME, check_record
from .rows import ANSWERS, NONE, from_row
from .packs import read_pack

if TYPE_CHECKING:
    from .kb import NormKB


def empty_like(kb: NormKB, rule: Any = None) -> NormKB:
    """A KB with `kb`'s vocabulary and settings, no evidence (under `rule`, or its own)."""
    out = type(kb)(rule if rule is not None else kb.rule, actions=[], inherit_reliability=kb.inherit_reliability)
    out.vocabulary = kb.vocabulary.copy()
    return out


def with_rule(kb: NormKB, rule: Any) -> NormKB:
    """A copy whose intervals are recomputed from the same evidence under another rule."""
    out = empty_like(kb, rule)
    for ev in kb.evidence:
        out.add_evidence(ev)
    out.refit()
    return out


def merge(a: NormKB, b: NormKB) -> NormKB:
    """A new KB with both KBs' evidence, each evidence id counted once.

    Each KB's evidence keeps the order it was added in (the order an order-dependent rule,
    like the paper's, replays), and the two are interleaved by time: so merging a KB with
    itself changes none of its norms, even where a norm pack (dated 1970) was loaded after
    the answers. The rule and inheritance discount are `a`'s; actions, contexts and
    hierarchy are the union.
    """
    out = empty_like(a)
    out.take_vocabulary(b)
    mine, theirs = a.evidence, b.evidence
    ids = {ev.id: ev for ev in mine}
    for ev in theirs:
        if ids.setdefault(ev.id, ev) != ev:
            raise KnowledgeBaseError(f"cannot merge: evidence id {ev.id!r} differs between the two KBs")
    i = j = 0
    while i < len(mine) or j < len(theirs):  # merge two ordered lists by time; ties: this KB's first
        if j == len(theirs) or (i < len(mine) and mine[i].time <= theirs[j].time):
            out.add_evidence(mine[i])  # no change when it came in from `b` already
            i += 1
        else:
            out.add_evidence(theirs[j])
            j += 1
    out.refit()
    return out


def load_pack(kb: NormKB, path: "str | Path") -> int:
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


def verify(kb: NormKB) -> list[str]:
    """Recompute the view from the evidence log, every record checked again (a refitting rule:
    under the held estimates); the disagreements (empty when consistent)."""
    if kb.rule.refits:
        return _verify_counts(kb)
    fresh = empty_like(kb)
    for i, ev in enumerate(kb.log.records()):  # every record checked again, as when it was added
        try:
            if not fresh.add_evidence(ev):
                raise KnowledgeBaseError("duplicate evidence id")
        except KnowledgeBaseError as exc:
            raise KnowledgeBaseError(f"{kb.log.file or 'evidence'}: record {i + 1} (id {ev.id}): {exc}") from exc
    return kb.view.differences(fresh.view)


def _verify_counts(kb: NormKB) -> list[str]:
    """`verify` under a refitting rule, in one pass over the log: its norms are a function of
    the counts and the held estimates, so every record is checked and counted, the counts are
    compared with the snapshot's, and the norms with what those counts give (`view.check`):
    `kb validate` on 300,000 answers in a few seconds. Rows of plain printable text (nearly all)
    are checked field by field on the text; any other row goes through the full checks."""
    actions, tally = kb.vocabulary.actions, kb.view.tally
    kinds: Counter = Counter()
    unknown: Counter = Counter()
    packs: list = []
    seen: set[str] = set()
    latest = None
    for i, row in enumerate(kb.log.rows()):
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
                raise KnowledgeBaseError(f"{kb.log.file}: record {i + 1} (id {eid}): duplicate evidence id")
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
            raise KnowledgeBaseError(f"{kb.log.file}: record {i + 1} is not an evidence record: expected 9 "
                                     "'|'-separated fields id|context|action|operator|answer|source|location|time|"
                                     f"reliability ({exc}); restore the log from a copy") from None
        try:
            if ev.id in seen:
                raise KnowledgeBaseError("duplicate evidence id")
            seen.add(ev.id)
            check_record(ev)
            kb.vocabulary.check_action(ev.action)
        except KnowledgeBaseError as exc:
            raise KnowledgeBaseError(f"{kb.log.file or 'evidence'}: record {i + 1} (id {ev.id}): {exc}") from exc
        if ev.given is not None:
            packs.append(ev)
            continue
        latest = ev.source
        if ev.answer is None:
            unknown[ev.source] += 1
        else:
            kinds[(ev.context, ev.action, ev.operator, ev.answer, ev.source, ev.reliability)] += 1
    stored = Counter({(c, a, op, answer, source, own): n for (c, a), (op, answer, source, own), n in tally.kinds()})
    problems = []
    if stored != kinds:
        diff = next(iter((stored - kinds) + (kinds - stored)))
        problems.append(f"the answer counts differ from what the evidence log holds (e.g. {'|'.join(map(str, diff))})")
    if Counter(tally.unknown) + Counter() != unknown or tally.latest_source != latest:
        problems.append("the don't-know counts or the latest source differ from what the evidence log holds")
    if list(kb.view.packs.values()) != packs:
        problems.append("the norm-pack entries differ from what the evidence log holds")
    return problems + kb.view.check()


def to_graph(kb: NormKB) -> Any:
    """The knowledge graph as a networkx MultiDiGraph (a fresh snapshot on every call).

    Nodes "context:NAME" (kind=context) and "action:NAME" (kind=action, description); norm
    edges context -> action keyed P or O with `interval`; `is_a` edges child -> parent.
    """
    import networkx as nx

    g = nx.MultiDiGraph()
    for name, desc in kb.vocabulary.actions.items():
        g.add_node(f"action:{name}", kind="action", name=name, description=desc)
    for name in kb.vocabulary.contexts:
        g.add_node(f"context:{name}", kind="context", name=name)
    for child, parent in kb.vocabulary.parents.items():
        g.add_edge(f"context:{child}", f"context:{parent}", key="is_a")
    for (c, a, op), iv in kb.view.norms.items():
        g.add_edge(f"context:{c}", f"action:{a}", key=op, interval=tuple(iv))
    return g


__all__ = ["empty_like", "load_pack", "merge", "to_graph", "verify", "with_rule"]
