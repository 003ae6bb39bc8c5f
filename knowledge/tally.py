"""The answers as counts: the sufficient statistics of the estimator and the intervals.

A `Tally` holds, per (context, action) pair, how many answers of each kind (operator, yes or no,
source, own reliability) came in, per source its "I don't know"s, and the norm-pack entries per
norm. Its size is bounded by the pairs, sources and packs, not by the number of answers: the
snapshot stores it (store.py), so a KB of a million answers loads without reading them.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, Iterator

from . import deontic
from .ds import Interval

if TYPE_CHECKING:  # pragma: no cover
    from .rows import Evidence

NormKey = tuple[str, str, str]  # (context, action, primary operator P or O)
SourceKey = tuple[str, "float | None"]  # (source, the answer's own reliability or None: estimated)
PairKey = tuple[str, str]
Kind = tuple[str, bool, str, "float | None"]  # (operator, answer, source, own reliability)


@dataclass
class Tally:
    """The answers as counts (what the EM and the intervals need), kept up to date answer by answer.

    votes: norm -> (source, own reliability) -> [yes, no], the deontic implications applied;
    pairs: (context, action) -> (operator, answer, source, own reliability) -> count.
    """

    votes: dict[NormKey, dict[SourceKey, list[int]]] = field(default_factory=dict)
    pairs: dict[tuple[str, str], Counter] = field(default_factory=dict)
    given: dict[NormKey, list[Interval]] = field(default_factory=dict)
    obligations_asked: set[NormKey] = field(default_factory=set)
    answers: Counter = field(default_factory=Counter)
    unknown: Counter = field(default_factory=Counter)
    fixed: Counter = field(default_factory=Counter)
    latest_source: str | None = None
    #: how many pairs have a yes/no answer (`pairs`' entries): a snapshot read one context at a
    #: time has it from its head, so the page's count of the norms known reads no context
    answered_pairs: int = field(default=0, compare=False)
    #: each norm's votes as one flat tuple (source id, yes, no, source id, yes, no, ...) in the
    #: votes' order, made when first read (`vote_row`) and dropped when the norm's votes change
    #: (`count`): what reliability.intervals reads at a full refit, instead of walking every
    #: norm's votes again; `source_ids` numbers the (source, own reliability) keys
    rows: dict[NormKey, tuple[int, ...]] = field(default_factory=dict, compare=False, repr=False)
    source_ids: dict[SourceKey, int] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def of(cls, evidence: Iterable["Evidence"]) -> "Tally":
        tally = cls()
        for ev in evidence:
            tally.add(ev)
        return tally

    def add(self, ev: "Evidence") -> None:
        c, a = ev.context, ev.action
        if ev.given is not None:
            given = ev.given if ev.reliability is None else ev.given.discount(ev.reliability)
            for op, iv in deontic.given_implications(ev.operator, given):
                self.given.setdefault((c, a, op), []).append(iv)
            return
        self.latest_source = ev.source
        if ev.answer is None:
            self.unknown[ev.source] += 1
            return
        self.count((c, a), (ev.operator, ev.answer, ev.source, ev.reliability))

    @property
    def claims(self) -> set[str]:
        """The sources with answers the EM estimates (of no reliability of their own): the
        sources it fits."""
        fixed = self.fixed
        return {s for s, n in self.answers.items() if n > fixed.get(s, 0)}

    def count(self, pair: PairKey, kind: Kind, n: int = 1, *, per_source: bool = True) -> None:
        """Count `n` yes/no answers of one kind (operator, answer, source, own reliability) on a
        pair. `per_source=False`: not into the sources' totals (`answers`, `fixed`) nor the count
        of pairs answered, which a snapshot read one context at a time has from its head
        (snapshot_view.restore_lazy)."""
        # (each count as `get(key, 0) + n`: a Counter's `+=` on a new key goes through a Python
        # `__missing__`, and a load counts every kind anew)
        c, a = pair
        operator, answer, source, own = kind
        key: SourceKey = (source, own)
        votes, rows = self.votes, self.rows
        for op, polarity in deontic.implications(operator, answer):
            if rows:
                rows.pop((c, a, op), None)
            per = votes.get((c, a, op))
            if per is None:
                per = votes[(c, a, op)] = {}
            counts = per.get(key)
            if counts is None:
                counts = per[key] = [0, 0]
            counts[0 if polarity else 1] += n
        kinds = self.pairs.get(pair)
        if kinds is None:
            kinds = self.pairs[pair] = Counter()
            if per_source:  # (a context read from a snapshot: its pairs are in the head's count)
                self.answered_pairs += 1
        kinds[kind] = kinds.get(kind, 0) + n
        if operator == "O":
            self.obligations_asked.add((c, a, "O"))
        if per_source:
            self.answers[source] = self.answers.get(source, 0) + n
            if own is not None:
                self.fixed[source] = self.fixed.get(source, 0) + n

    def vote_row(self, key: NormKey) -> tuple[int, ...]:
        """One norm's votes as a flat tuple (source id, yes, no, ...), in the votes' order (`rows`)."""
        row = self.rows.get(key)
        if row is None:
            ids, row = self.source_ids, ()
            for skey, (y, n) in self.votes[key].items():
                i = ids.get(skey)
                if i is None:
                    i = ids[skey] = len(ids)
                row += (i, y, n)
            self.rows[key] = row
        return row

    def net(self, key: NormKey) -> int:
        """How many more answers said yes than no about one primary norm (deontic rules applied)."""
        return sum(y - n for y, n in self.votes.get(key, {}).values())

    def kinds(self) -> Iterator[tuple[PairKey, Kind, int]]:
        """Every pair's counts: what the snapshot stores to rebuild the tally (`count`)."""
        for pair, counts in self.pairs.items():
            for kind, n in counts.items():
                yield pair, kind, n
