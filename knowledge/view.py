"""The norm view: what the evidence says about each norm, kept up to date record by record.

From the evidence log (evidence.py) the view keeps only what the intervals need, each part
bounded by the number of (context, action) pairs, sources and pack entries, never by the
number of answers:

- the tally (tally.py): the answers as counts;
- under a rule that folds (`paper`, `dempster`), per pair its folds: the evidence folded in
  order by the rule's `update`/`combine`, once for its answers, once for its pack entries (its
  intervals, with told is told), and once without each operator's own records (`implied`); a
  refitting rule needs none, its intervals and `implied` come from the counts;
- a refitting rule's held estimates (the last `refit`), which every new answer is weighed with;
- every primary norm's interval.

So one more answer touches one pair, and the snapshot (store.py) stores the view as it is: a
load reads no history, and a snapshot as saved fills the view one context at a time, when a
context is first asked about (shards.py); `verify` (operations.py) rebuilds one from the log to
compare.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable, Iterable, Sequence

from . import deontic
from . import reliability as rel
from .deontic import OPERATORS, PRIMARY
from .ds import VACUOUS, Interval, fill
from .incremental import MOVE, FitStats, held_stats
from .shards import Shards
from .rows import Evidence
from .rules import CombinationRule
from .tally import NormKey, PairKey, Tally

#: A pair's folds: its answers, its pack entries, and all its evidence but each operator's own.
FOLDS: tuple[str, ...] = ("answers", "packs", "-P", "-O", "-F")
Fold = dict[str, Interval]  # primary operator -> interval
_MEMO = 50_000  # the most intervals a view remembers (`_refit_interval`)
_MISSING = object()


def updates(rule: CombinationRule, ev: Evidence, own: Callable[[str], Interval | None]) -> list[tuple[str, Interval]]:
    """The new primary intervals one evidence record gives; `own(op)` reads the current ones."""
    if ev.answer is not None:
        return [(op, rule.update(own(op), pol, ev.reliability)) for op, pol in deontic.implications(ev.operator, ev.answer)]
    if ev.given is not None:
        given = ev.given if ev.reliability is None else ev.given.discount(ev.reliability)
        return [(op, rule.combine(own(op), iv)) for op, iv in deontic.given_implications(ev.operator, given)]
    return []


def fold(rule: CombinationRule, evidence: Iterable[Evidence]) -> Fold:
    """The primary intervals {P, O} (those with evidence) that `evidence`, in order, gives."""
    out: Fold = {}
    for ev in evidence:
        for op, iv in updates(rule, ev, out.get):
            out[op] = iv
    return out


def told(own: Interval | None, given: Interval | None, net: int) -> Interval | None:
    """A norm's answers with its pack entries filling what they leave open (told is told); the
    packs alone where it has no answers; None where it has neither."""
    if own is None:
        return given
    return own if given is None else fill(own, given, (net > 0) - (net < 0))


def _folds_of(ev: Evidence, refits: bool) -> tuple[str, ...]:
    """The folds one record enters under a rule that folds: its own kind's and every other
    operator's (a refitting rule keeps none: its intervals and `implied` come from the counts)."""
    if refits:
        return ()
    kind = ("answers",) if ev.answer is not None else ("packs",) if ev.given is not None else ()
    return kind + tuple(f"-{op}" for op in OPERATORS if op != ev.operator)


class NormView:
    """Every norm's interval under one rule, from the evidence's sufficient statistics."""

    def __init__(self, rule: CombinationRule) -> None:
        self.rule = rule
        self.tally = Tally()
        self.norms: dict[NormKey, Interval] = {}  # every primary norm with evidence
        self.folds: dict[PairKey, dict[str, Fold]] = {}
        # the sources' estimates, held until `refit`: a refitting rule weighs answers with them; a
        # folding rule only reports them (and the question policy reads them)
        self.held: rel.Estimates | None = None
        self.fitted = False  # whether `held` was fitted to the tally as it is (no record since)
        self.sealed = False  # loaded from a snapshot that ends with its own seal (store.check_consistent)
        self._stats: FitStats | None = None  # the last full fit's statistics (incremental.py)
        self._changed: set[PairKey] = set()  # the pairs changed since they were last folded into `_stats`
        #: how many full fits `refit` has done (the rest were incremental): bench/refit_cost.py counts them
        self.full_fits = 0
        self.local_fits = 0  # refits of one person's rate over their own pairs (incremental.FitStats.local)
        self._implied: dict[PairKey, dict[str, bool | None]] = {}
        self.packs: dict[str, Evidence] = {}  # the pack entries by id (few, and stable: a pack loaded twice adds nothing)
        self._pack_pairs: dict[PairKey, list[Evidence]] = {}
        self._memo: dict[tuple, Interval | None] = {}  # `_refit_interval`'s, for `_memo_est`
        self._memo_est: rel.Estimates | None = None
        #: a snapshot's contexts not read yet (shards.py; None: the view was filled at once)
        self.shards: Shards | None = None

    # -- evidence ---------------------------------------------------------------------------------
    def prepare(self, ev: Evidence) -> Callable[[], None]:
        """What one (checked, new) record changes, computed now (the rule may refuse it, and then
        nothing changed), applied by calling the result: the KB logs the record in between."""
        pair = (ev.context, ev.action)
        if self.rule.refits:
            self.weights()  # the held estimates exist before this answer is counted (a new KB: the prior's)
        folds = self.folds.get(pair, {})
        new = {name: updates(self.rule, ev, folds.get(name, {}).get) for name in _folds_of(ev, self.rule.refits)}

        def apply() -> None:
            for name, changes in new.items():
                if changes:
                    self.folds.setdefault(pair, {}).setdefault(name, {}).update(changes)
            self.tally.add(ev)
            if ev.given is not None:
                self._pack(ev)
            self.fitted = False
            self._changed.add(pair)
            self._implied.pop(pair, None)
            self._update(pair)
        return apply

    def _pack(self, ev: Evidence) -> None:
        self.packs[ev.id] = ev
        self._pack_pairs.setdefault((ev.context, ev.action), []).append(ev)

    def add_pack(self, ev: Evidence) -> None:
        """A pack entry read back from a snapshot (its counts are the tally's to add)."""
        self.tally.add(ev)
        self._pack(ev)

    def _update(self, pair: PairKey) -> None:
        for op in PRIMARY:
            key = (*pair, op)
            iv = self._interval(key)
            if iv is not None:
                self.norms[key] = iv

    def _interval(self, key: NormKey, extra: dict[rel.SourceKey, list[int]] | None = None,
                  answers: Interval | None = None) -> Interval | None:
        """One norm from its statistics: under the held estimates (a refitting rule), or its
        answers' fold with its packs' filling what they leave open (told is told)."""
        if self.rule.refits:
            return self._refit_interval(key, extra)
        folds = self.folds.get(key[:2], {})
        counted = getattr(self.rule, "from_votes", None)  # `dempster`: from the counts, in no order
        if counted is not None:
            votes = rel.votes_with(key, self.tally, extra)
            own = counted(votes) if votes else None
        else:
            own = answers if answers is not None else folds.get("answers", {}).get(key[2])
        net = self.tally.net(key) + sum(y - n for y, n in (extra or {}).values())
        return told(own, folds.get("packs", {}).get(key[2]), net)

    def _refit_interval(self, key: NormKey, extra: dict[rel.SourceKey, list[int]] | None) -> Interval | None:
        """A refitting rule's interval of one norm, remembered while the held estimates stay: a
        pure function of the norm's own counts, its pack entries, `extra` and the estimates, so
        the question policy's what-ifs (thousands per place, most of them the same as the last
        question's) are computed once. The counts enter the key in their order, the order `fuse`
        multiplies them in, so a remembered interval is the very float computed afresh. Bounded:
        the memo is emptied when it holds _MEMO entries."""
        est = self.weights()
        if est is not self._memo_est:
            self._memo, self._memo_est = {}, est
        votes = self.tally.votes.get(key)
        memo_key = (key, tuple((k, tuple(v)) for k, v in votes.items()) if votes else (),
                    tuple((k, tuple(v)) for k, v in extra.items()) if extra else (),
                    tuple(self.tally.given.get(key, ())))
        hit = self._memo.get(memo_key, _MISSING)
        if hit is _MISSING:
            if len(self._memo) >= _MEMO:
                self._memo.clear()
            hit = self._memo[memo_key] = self.rule.interval(key, self.tally, est, extra)
        return hit  # type: ignore[return-value]

    # -- reading ----------------------------------------------------------------------------------
    def lean(self, key: NormKey) -> int | None:
        """Which way a norm's own answers lean (+1, -1, 0 even), None when it has no answers."""
        votes = self.tally.votes.get(key)
        return None if not votes else rel.lean(votes)

    def implied(self, context: str, action: str, operator: str) -> bool | None:
        """True/False when the records about the *other* operators settle this norm (categorically)."""
        memo = self._implied.setdefault((context, action), {})
        if operator not in memo and self.rule.refits:
            memo[operator] = self._certain(context, action, operator)
        if operator not in memo:
            own = self.folds.get((context, action), {}).get(f"-{operator}")
            value = None
            if own:
                iv = deontic.read(operator, *deontic.close(own.get("P", VACUOUS), own.get("O", VACUOUS)))
                value = (iv.bel > 0.5) if iv.is_categorical else None
            memo[operator] = value
        return memo[operator]

    def _certain(self, context: str, action: str, operator: str) -> bool | None:
        """`implied` under a refitting rule (Dempster's rule over discounted evidence): only
        certain evidence (an answer recorded with reliability 1, a pack's true/false) can settle
        a norm, and it does where all of it about the other operators agrees."""
        values: dict[str, set[bool]] = {}
        for (op, answer, _, own), _ in self.tally.pairs.get((context, action), {}).items():
            if op != operator and own == 1.0:
                for prim, polarity in deontic.implications(op, answer):
                    values.setdefault(prim, set()).add(polarity)
        for ev in self._pack_pairs.get((context, action), ()):
            given = ev.given if ev.reliability is None else ev.given.discount(ev.reliability)  # type: ignore[union-attr]
            if ev.operator != operator:
                for prim, iv in deontic.given_implications(ev.operator, given):
                    if iv.is_categorical:
                        values.setdefault(prim, set()).add(iv.bel > 0.5)
        known = {prim: Interval(1.0, 1.0) if v == {True} else Interval(0.0, 0.0)
                 for prim, v in values.items() if len(v) == 1}
        if not known:
            return None
        iv = deontic.read(operator, *deontic.close(known.get("P", VACUOUS), known.get("O", VACUOUS)))
        return (iv.bel > 0.5) if iv.is_categorical else None

    def what_if(self, context: str, action: str, answers: Sequence[tuple[str, bool]],
                source: str | None) -> dict[str, tuple[Interval, int]]:
        """Per primary norm the answers touch: its interval and lean if `answers` came in too,
        from `source`, the estimates held as they are. Nothing changes."""
        extra: dict[str, dict[rel.SourceKey, list[int]]] = {}
        folded: Fold = dict(self.folds.get((context, action), {}).get("answers", {}))
        for operator, answer in answers:
            for op, polarity in deontic.implications(operator, answer):
                counts = extra.setdefault(op, {}).setdefault((source or "", None), [0, 0])
                counts[0 if polarity else 1] += 1
                if not self.rule.refits:
                    folded[op] = self.rule.update(folded.get(op), polarity, None)
        out = {}
        for op, votes in extra.items():
            key = (context, action, op)
            iv = self._interval(key, votes, folded.get(op))
            assert iv is not None  # an answer bears on it
            out[op] = (iv, self.tally.net(key) + sum(y - n for y, n in votes.values()))
        return out

    # -- estimates --------------------------------------------------------------------------------
    def weights(self) -> rel.Estimates:
        """The held estimates: those of the last refit (stored in the snapshot), a fit of all the
        evidence the first time (a KB that starts empty: the prior's). A refitting rule weighs
        answers with them; a folding rule reports them."""
        if self.held is None:
            self.held = self.rule.estimate(self.tally)
            self.fitted = True
        return self.held

    def refit(self) -> bool:
        """Re-estimate the sources and base rates, warm from the held estimates; under a refitting
        rule recompute every norm under them too (True). A folding rule's norms do not depend on
        the estimates (False): it refits only the estimates it reports and the question policy
        reads, so that reading them after an answer costs nothing (flat in history) and they are
        those of the last place's end, as under a refitting rule.

        Incremental (incremental.py): when one EM iteration from the held estimates, with only the
        pairs changed since the last full fit redone, moves no rate by more than `MOVE`, the held
        estimates stay (every norm already is what they give: a new answer's pair is recomputed
        as it comes in), so a place costs its changed pairs, not the KB."""
        refits = self.rule.refits
        if self.fitted and self.held is not None:  # a fit of these very counts is what it would give
            # every norm is what the held estimates give: computed under them as it came in, or
            # (a snapshot as a save wrote it, no record since) stored so by the save that refitted
            if self._stats is None and refits and not self.sealed:
                self.norms.update(self.rule.refit(self.tally, self.held))
            return refits
        if self._stats is None and self.held is not None:  # after a load: the held estimates' statistics
            self._stats, self._changed = held_stats(self.tally, self.held), set()
        if self._stats is not None and self.held is not None:
            moved = self._stats.step(self.tally, self._changed)
            self._changed = set()
            if moved[0] <= MOVE:
                self.held = replace(self.held, latest_source=self.tally.latest_source, log_posterior=moved[1])
                self.fitted = True
                return refits
            need = self.shards.need if self.shards is not None else None  # (stored statistics: a returning person's contexts)
            local = self._stats.local(self.tally, self.held, need)  # one person's rate moved: their pairs only
            if local is not None:
                self.held, pairs = local
                self.local_fits += 1
                self.fitted = True
                if refits:
                    for pair in pairs:
                        self._update(pair)
                return refits
        whole = self._stats.whole(self.tally) if self._stats is not None else None
        self._drop_stored()  # a full fit reads every pair: no stored part is needed on the way
        held, kept = self.rule.estimate(self.tally, start=self.held, keep=True, problem=whole)
        self.held, self._stats, self._changed = held, FitStats(kept, held), set()
        self.full_fits += 1
        self.fitted = True
        if refits:
            self.norms.update(self.rule.refit(self.tally, self.held))
        return refits

    def restore_stats(self, stats: FitStats | None) -> None:
        """The EM's sums as the snapshot stored them (snapshot_view.restore_lazy): each context's
        pairs' counts are kept as it is read, and a pair's part of the sums is computed from them
        if it changes (incremental.FitStats.seen, _take_out), until something reads every context
        (then none is kept: the next refit computes every part at once, as `held_stats`)."""
        self._stats, self._changed = stats, set()
        if stats is not None and self.shards is not None:
            self.shards.on_all = self._drop_stored

    def _drop_stored(self) -> None:
        if self._stats is not None and self._stats.is_stored:
            self._stats = None

    def fit_stats(self) -> FitStats | None:
        """The EM's statistics under the held estimates, for the snapshot's head (`fit`): the last
        fit's, the changed pairs folded in; made from the held estimates where there are none
        (`held_stats`, once); None where a source has no estimate (a full refit is due)."""
        if self.held is None or any(s not in self.held.sources or not self.held.sources[s].estimated
                                    for s in self.tally.claims):
            return None
        if self._stats is None:
            self._stats, self._changed = held_stats(self.tally, self.held), set()
        elif self._changed:
            self._stats.step(self.tally, self._changed)
            self._changed = set()
        return self._stats

    def stored_stats(self) -> FitStats | None:
        """The snapshot's stored sums while they are the held ones (a full fit replaces them)."""
        stats = self._stats
        return stats if stats is not None and stats.is_stored else None

    def estimates(self) -> rel.Estimates:
        """The held estimates (`weights`): under a folding rule reported, not used for a norm."""
        return self.weights()

    def sources(self) -> dict[str, rel.SourceEstimate]:
        """{source: its estimate}: the answer counts as they are now, the error as estimated (a
        source first heard since the last refit: the prior's, marked not estimated)."""
        est, tally = self.estimates(), self.tally
        out = {}
        for s in sorted(set(tally.answers) | set(tally.unknown)):
            known = est.sources.get(s)
            error = est.error(s)
            out[s] = rel.SourceEstimate(s, tally.answers[s], tally.unknown[s], error, est.reliability(s),
                                        known.contradicted if known is not None else 0.0, tally.fixed[s],
                                        known is not None and known.estimated)
        return out

    def recompute(self) -> int:
        """Every stored norm as this build computes it from the view's counts, folds and held
        estimates (a snapshot written by a build whose arithmetic differs: reliability.INTERVALS,
        store.load_kb); how many moved. One pass over the norms, once per upgrade."""
        moved = 0
        for key, stored in list(self.norms.items()):
            want = self._interval(key)
            if want is None:
                del self.norms[key]
            elif want != stored:
                self.norms[key] = want
            else:
                continue
            moved += 1
        return moved

    def check(self, sample: int | None = None) -> list[str]:
        """Where a stored norm is not what the view's own counts and folds give (a snapshot edited
        by hand, or damaged): one pass over the pairs, no history read; with `sample`, only that
        many norms, spread evenly over them (store.check_consistent, for a sealed snapshot), or
        where the snapshot is read one context at a time (shards.py), the norms of `sample` // 8
        contexts spread evenly over those not read yet, read now."""
        problems = []
        shards = self.shards
        if sample is not None and shards:  # contexts spread evenly over those not read yet, read now
            unread = list(shards.raw)
            picked = set(unread[:: -(-len(unread) // max(1, sample // 8))])
            for c in picked:
                shards.need(c)
            items = [(key, iv) for key, iv in self.norms.loaded() if key[0] in picked]  # type: ignore[attr-defined]
        else:
            items = list(self.norms.items())
            if sample is not None and len(items) > sample:
                items = items[:: -(-len(items) // sample)]
        for key, stored in items:
            want = self._interval(key)
            if want is None or not stored.isclose(want, 1e-6):
                c, a, op = key
                problems.append(f"norm {c}/{a}/{op}: stored {list(stored)}, its counts give {list(want) if want else 'none'}")
        return problems

    def differences(self, other: "NormView") -> list[str]:
        """Where this view's norms, counts and folds differ from `other`'s (a rebuild): `verify`."""
        problems = []
        for key in sorted(set(self.norms) | set(other.norms)):
            a, b = self.norms.get(key), other.norms.get(key)
            if (a is None) != (b is None) or (a and b and not a.isclose(b, 1e-6)):
                c, act, op = key
                problems.append(f"norm {c}/{act}/{op}: stored {list(a) if a else 'none'}, "
                                f"evidence gives {list(b) if b else 'none'}")
        if dict(self.tally.pairs) != dict(other.tally.pairs) or self.tally.unknown != other.tally.unknown:
            problems.append("the answer counts differ from what the evidence log holds")
        elif (+self.tally.answers != +other.tally.answers or +self.tally.fixed != +other.tally.fixed
              or self.tally.answered_pairs != other.tally.answered_pairs):
            # (a snapshot read one context at a time has each source's totals from its head)
            problems.append("the answer counts per source differ from what the evidence log holds")
        if self.tally.given != other.tally.given:
            problems.append("the norm-pack entries differ from what the evidence log holds")
        for pair in sorted(set(self.folds) | set(other.folds)):
            mine, theirs = self.folds.get(pair, {}), other.folds.get(pair, {})
            for name in FOLDS:
                x, y = mine.get(name, {}), theirs.get(name, {})
                if set(x) != set(y) or any(not x[op].isclose(y[op], 1e-6) for op in x):
                    problems.append(f"pair {pair[0]}/{pair[1]}: fold {name} differs from what the evidence gives")
        return problems


__all__ = ["FOLDS", "NormView", "fold", "told", "updates"]
