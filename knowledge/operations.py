"""Whole-KB operations on a `NormKB` through its public face: recompute it under another rule,
merge two, load a norm pack, check it against its evidence log, and draw it as a graph. (kb.py's
methods of the same names call these.)"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from normbot.errors import KnowledgeBaseError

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
    """Recompute the view from the evidence log (a refitting rule: under the held estimates);
    the disagreements (empty when consistent)."""
    fresh = empty_like(kb)
    for i, ev in enumerate(kb.log.records()):  # every record checked again, as when it was added
        try:
            if not fresh.add_evidence(ev):
                raise KnowledgeBaseError("duplicate evidence id")
        except KnowledgeBaseError as exc:
            raise KnowledgeBaseError(f"{kb.log.file or 'evidence'}: record {i + 1} (id {ev.id}): {exc}") from exc
    if kb.rule.refits and kb.view.held is not None:  # its norms under the estimates held here
        fresh.view.held = kb.view.held
        fresh.view.norms = kb.rule.refit(fresh.view.tally, kb.view.held)
    return kb.view.differences(fresh.view)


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
