"""`KBReader`: the read side of a `NormKB`, `kb.read` (issue 33).

Everything that asks the KB without changing it: the vocabulary (actions, contexts, the `is_a`
hierarchy), the norms' intervals with the deontic rules and inheritance applied (hierarchy.py),
the norms with their evidence, the evidence log's queries, the sources' estimates and the
question policies' `what_if`. The free functions of knowledge/ (hierarchy, operations, the
store, the snapshot, the tables) take this object, never the KB, so no module imports kb back.

The reader holds no state of its own but the query cache: it reads the KB's parts (`rule`,
`inherit_reliability`, `vocabulary`, `view`, `log`, `priors`) where they are now, so a part the
KB replaces (a correction's rebuild, `absorb`) is the one read next. `invalidate` is the KB's
call when its norms or vocabulary change.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, Sequence

from . import deontic
from . import hierarchy
from . import reliability as rel
from .deontic import OPERATORS, check_operator, primary_of
from .ds import VACUOUS, Interval
from .evidence import EvidenceLog, Mark
from .rows import Evidence
from .rules import CombinationRule
from .view import NormView
from .vocabulary import Vocabulary

if TYPE_CHECKING:  # annotations only; prior.py imports nothing of this module
    from .prior import PriorRow, Priors


class Parts(Protocol):
    """What the reader reads: a `NormKB`'s parts (kb.py), as attributes."""

    rule: CombinationRule
    inherit_reliability: float
    vocabulary: Vocabulary
    view: NormView
    log: EvidenceLog
    priors: "Priors | None"


@dataclass(frozen=True)
class Norm:
    """A norm D_C^[bel,pl] A as seen at query time (deontic rules and inheritance applied)."""

    context: str
    action: str
    operator: str
    interval: Interval
    evidence: tuple[Evidence, ...]
    inherited_from: str | None = None
    prior: str | None = None  # where a new context's prior filled it from: "like the bedroom and the office"


def _bears_on(ev: Evidence, primary: str) -> bool:
    if ev.answer is not None:
        return any(op == primary for op, _ in deontic.implications(ev.operator, ev.answer))
    if ev.given is not None:
        return any(op == primary for op, _ in deontic.given_implications(ev.operator, ev.given))
    return primary_of(ev.operator) == primary  # a don't-know is logged with the norm it was about


class KBReader:
    """The queries of one KB (`kb.read`); changes nothing but its cache."""

    __slots__ = ("_kb", "_closed")

    def __init__(self, parts: Parts) -> None:
        self._kb = parts
        # closed_intervals' cache (context -> row), and the prior rows' (("prior", context) -> PriorRow):
        # one dict, so whatever clears it on a change clears both
        self._closed: dict[Any, Any] = {}

    def invalidate(self) -> None:
        """Forget the cached rows: the KB's norms, vocabulary or priors changed."""
        self._closed.clear()

    # -- the KB's parts, as they are now ----------------------------------------------------------
    @property
    def rule(self) -> CombinationRule:
        return self._kb.rule

    @property
    def inherit_reliability(self) -> float:
        return self._kb.inherit_reliability

    @property
    def vocabulary(self) -> Vocabulary:
        return self._kb.vocabulary

    @property
    def view(self) -> NormView:
        return self._kb.view

    @property
    def log(self) -> EvidenceLog:
        return self._kb.log

    @property
    def priors(self) -> "Priors | None":
        """A new context's prior from the contexts it resembles (knowledge/prior.py); None: no priors."""
        return self._kb.priors

    # -- vocabulary -------------------------------------------------------------------------------
    @property
    def actions(self) -> tuple[str, ...]:
        return tuple(self._kb.vocabulary.actions)

    @property
    def contexts(self) -> list[str]:
        """Contexts in the order they were first seen."""
        return list(self._kb.vocabulary.contexts)

    @property
    def hierarchy(self) -> dict[str, str]:
        """The `is_a` edges, child -> parent (a copy)."""
        return dict(self._kb.vocabulary.parents)

    def parent(self, context: str) -> str | None:
        return self._kb.vocabulary.parents.get(context)

    def action_description(self, action: str) -> str:
        vocabulary = self._kb.vocabulary
        return vocabulary.actions[vocabulary.check_action(action)]

    @property
    def graph(self) -> Any:
        """The knowledge graph as a networkx MultiDiGraph (a fresh snapshot on every call).

        Nodes "context:NAME" (kind=context) and "action:NAME" (kind=action, description); norm
        edges context -> action keyed P or O with `interval`; `is_a` edges child -> parent.
        """
        import networkx as nx

        vocabulary = self._kb.vocabulary
        g = nx.MultiDiGraph()
        for name, desc in vocabulary.actions.items():
            g.add_node(f"action:{name}", kind="action", name=name, description=desc)
        for name in vocabulary.contexts:
            g.add_node(f"context:{name}", kind="context", name=name)
        for child, parent in vocabulary.parents.items():
            g.add_edge(f"context:{child}", f"context:{parent}", key="is_a")
        for (c, a, op), iv in self._kb.view.norms.items():
            g.add_edge(f"context:{c}", f"action:{a}", key=op, interval=tuple(iv))
        return g

    # -- evidence -------------------------------------------------------------------------------
    @property
    def evidence(self) -> list[Evidence]:
        """Every evidence record, in the order it was added (reads the log file's older part)."""
        return self._kb.log.records()

    def evidence_for(self, context: str, action: str, operator: str = "P") -> list[Evidence]:
        """The records that bear on this norm (by the deontic rules), don't-knows included."""
        primary = primary_of(check_operator(operator))
        return [ev for ev in self._kb.log.for_pair(context, action) if _bears_on(ev, primary)]

    def mark(self) -> Mark:
        """Where the evidence ends now; `since(mark)` gives what came after (evidence.py)."""
        return self._kb.log.mark()

    def since(self, mark: Mark) -> list[Evidence]:
        return self._kb.log.since(mark)

    # -- estimates (the adaptive rule's; reported under the others) --------------------------------
    def tally(self) -> rel.Tally:
        """The answers as counts per norm, source and pair (tally.py), kept up to date."""
        return self._kb.view.tally

    def estimates(self) -> rel.Estimates:
        """Every source's estimated error rate and the base rates, those held since the last
        `refit`: under `adaptive` the answers are weighed with them; under `paper` and `dempster`
        they are the default prior's fit, reported (and read by the question policy) only."""
        return self._kb.view.estimates()

    def sources(self) -> dict[str, rel.SourceEstimate]:
        """{source: its estimate} for every source that answered (`kb show` prints them)."""
        return self._kb.view.sources()

    def what_if(self, context: str, action: str, answers: Sequence[tuple[str, bool]], *,
                source: str | None = None) -> tuple[Interval, Interval]:
        """The closed (P, O) of `action` in `context` if `answers` [(operator, yes/no), ...] came
        in too, from `source`, the reliabilities held as they are: what a question policy weighs
        before it asks. Nothing in the KB changes."""
        return hierarchy.what_if(self, context, action, answers, source)

    # -- a new context's prior (prior.py) ---------------------------------------------------------
    def prior_row(self, context: str) -> "PriorRow | None":
        """The prior row of a context begun as new, cached until the KB changes; None otherwise."""
        priors = self._kb.priors
        if priors is None or context not in priors:
            return None
        key = ("prior", context)
        row = self._closed.get(key)
        if row is None:
            row = self._closed[key] = priors.row(self, context)
        return row

    def rests_on_prior(self, context: str, action: str, operator: str = "P") -> bool:
        """True when this norm has nothing but the prior: no answer, pack entry or ancestor's norm."""
        return self._primary(context, action, primary_of(check_operator(operator)))[1] == hierarchy.PRIOR

    # -- queries (inheritance: hierarchy.py) --------------------------------------------------------
    def _primary(self, context: str, action: str, op: str) -> tuple[Interval, str | None]:
        return hierarchy.primary(self, context, action, op)

    def interval(self, context: str, action: str, operator: str = "P") -> Interval:
        """The norm's interval [Bel, Pl]; vacuous [0, 1] if nothing is known (nor inherited)."""
        vocabulary = self._kb.vocabulary
        if action not in vocabulary.actions:
            vocabulary.check_action(action)
        if operator not in OPERATORS:
            check_operator(operator)
        return deontic.read(operator, *self.primary_intervals(context, action))

    def primary_intervals(self, context: str, action: str) -> tuple[Interval, Interval]:
        """(P, O) for one context and action, deontic rules and inheritance applied: one call
        where the reasoner would otherwise make two `interval` queries (no argument checks)."""
        kb = self._kb
        priors = kb.priors
        if context in kb.vocabulary.parents or (priors is not None and context in priors):
            return deontic.close(self._primary(context, action, "P")[0], self._primary(context, action, "O")[0])
        norms = kb.view.norms
        return deontic.close(norms.get((context, action, "P")) or VACUOUS, norms.get((context, action, "O")) or VACUOUS)

    def closed_intervals(self, context: str) -> tuple[tuple[Interval, Interval], ...]:
        """(P, O) of every action (in `actions` order) in `context`, cached until the KB changes:
        the reasoner's hot path."""
        row = self._closed.get(context)
        if row is None:
            row = self._closed[context] = tuple(self.primary_intervals(context, a) for a in self._kb.vocabulary.actions)
        return row

    def norm(self, context: str, action: str, operator: str = "P") -> Norm:
        interval = self.interval(context, action, operator)
        _, origin = self._primary(context, action, primary_of(operator))
        row = self.prior_row(context)
        prior = None
        if row is not None and row.get(action, primary_of(operator)) is not None and origin in (context, hierarchy.PRIOR):
            prior = row.origin()
        return Norm(context, action, operator, interval, tuple(self.evidence_for(context, action, operator)),
                    inherited_from=origin if origin not in (None, context, hierarchy.PRIOR) else None, prior=prior)

    def known_pairs(self) -> int:
        """How many (context, action) pairs have evidence of their own: a yes/no answer, or a
        pack entry (those with a norm, `has_evidence` for P or for O). From counts kept as the
        evidence came in: no context is read (flat in history)."""
        view = self._kb.view
        pairs = view.tally.pairs
        packed = {(ev.context, ev.action) for ev in view.packs.values()}
        return view.tally.answered_pairs + sum(1 for pair in packed if not pairs.get(pair))

    def has_evidence(self, context: str, action: str, operator: str = "P") -> bool:
        """True when some answer bears on this norm here (directly or by the deontic rules)."""
        self._kb.vocabulary.check_action(action)
        return (context, action, primary_of(check_operator(operator))) in self._kb.view.norms

    def votes(self, context: str, action: str, operator: str = "P") -> tuple[int, int]:
        """(yes, no): how many answers bear on this norm's primary norm each way (F read as not P)."""
        primary = primary_of(check_operator(operator))
        counts = self._kb.view.tally.votes.get((context, action, primary), {})
        return sum(y for y, _ in counts.values()), sum(n for _, n in counts.values())

    def answered_operators(self, context: str, action: str, operator: str = "P") -> set[str]:
        """The operators of the yes/no answers that bear on this norm (by the deontic rules)."""
        primary = primary_of(check_operator(operator))
        return {op for (op, answer, _, _) in self._kb.view.tally.pairs.get((context, action), {})
                if any(o == primary for o, _ in deontic.implications(op, answer))}

    def implied(self, context: str, action: str, operator: str) -> bool | None:
        """True/False when answers about the *other* operators already settle this norm.

        E.g. O(A) answered yes implies P(A) yes; P(A) answered no implies O(A) no; an answer to
        P(A) settles F(A) and the reverse. None when they do not (or there are none).
        """
        self._kb.vocabulary.check_action(action)
        return self._kb.view.implied(context, action, check_operator(operator))

    def norms(self, operator: str | None = None) -> list[Norm]:
        """Every norm with evidence of its own: contexts in first-seen order, then actions."""
        ops = OPERATORS if operator is None else (check_operator(operator),)
        vocabulary, norms = self._kb.vocabulary, self._kb.view.norms
        return [self.norm(c, a, op) for c in vocabulary.contexts for a in vocabulary.actions for op in ops
                if (c, a, primary_of(op)) in norms]

    def table(self, operator: str = "P", contexts: Sequence[str] | None = None) -> dict[str, dict[str, Interval]]:
        """{context: {action: interval}} for the norms with evidence, like the paper's Table 2;
        `contexts`: of those contexts only (the page's bounded table), else of every one."""
        primary = primary_of(check_operator(operator))
        vocabulary, norms = self._kb.vocabulary, self._kb.view.norms
        out: dict[str, dict[str, Interval]] = {}
        for c in (vocabulary.contexts if contexts is None else contexts):
            row = {a: self.interval(c, a, operator) for a in vocabulary.actions if (c, a, primary) in norms}
            if row:
                out[c] = row
        return out

    def __len__(self) -> int:
        return len(self._kb.log)


__all__ = ["KBReader", "Norm", "Parts"]
