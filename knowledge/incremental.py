"""The refit after a place, without refitting the whole KB (issue 30, item 6).

A full refit (estimator.estimate) runs EM over every (context, action) pair and then recomputes
every norm's interval: 2.7 s at 100,000 answers over 1,666 contexts, for a place that changed at
most 18 pairs. Yet the estimates it gives differ from the held ones by almost nothing when the KB
is large. So the refit keeps the EM's sufficient statistics of the last full fit (`FitStats`): per
pair, its E-step under the held estimates (the three state posteriors, each source's expected
wrong answers, the pair's log likelihood), and their sums per source and overall. After a place:

1. the changed pairs' E-steps are redone under the held estimates and their sums replaced
   (`step`): the result is exactly the first EM iteration from the held estimates over all the
   answers, at the cost of the changed pairs;
2. if that iteration moves no error rate, base rate nor answer weight (the cautious error rate's,
   which moves with the number of answers too) by more than `MOVE` (1e-4), the held
   estimates stay: the held ones are the EM's fixed point to within that, and every norm whose
   pair did not change keeps its interval, exactly the interval the held estimates give (the
   changed pairs' were recomputed as their answers came in, under the same estimates);
3. otherwise, where what moved is one person's error rate and nothing else (a new person's
   first places: their rate moves with every answer), that rate is fitted by EM over their
   own pairs only, the others' and the base rates held (`local`, since round 48): a
   pair without an answer of theirs has the same E-step under the new rates, so the sums stay
   exact, and the result is kept only where one M-step over every pair then moves nothing by
   more than `MOVE`, as in 2 (a newcomer's place at 100,000 answers: 1.1-1.9 s -> 0.26-0.40 s,
   bench/kb_session.py). After a load, the pairs of a person who returns lie in contexts not
   read yet: the statistics list the contexts of each person with at most `LOCAL_PAIRS`
   answers in at most `LOCAL_CONTEXTS` contexts (`places`, saved with the sums), and `local`
   reads those (round 49);
4. otherwise a full refit (from the
   prior, its restarts and the held estimates, as before) and new statistics. Its problem, the
   answers as arrays, is put together from the last full fit's and the changed pairs' (`whole`:
   the same arrays, without reading every pair's counts again), and every norm's interval is
   computed over arrays (reliability.intervals): 0.26 s at 100,000 answers (0.29-0.34 s in a
   slower hour), against 1.47 s one pair and one norm at a time (docs/BENCHMARKS.md, rounds 41
   and 42).

So the drift is bounded: the held estimates are never further than one EM step of `MOVE` from a
fixed point of all the answers, and a KB small enough for one place to move them (every test
size) refits fully as before. The sums are saved in the snapshot's head (`to_dict`); after a
load they come back without any pair's part (`stored`), and a pair's part is computed when its
context is first read, before anything changes it (`seen`, shards.py): the first refit after a
load costs its changed pairs too, and the load reads no pair it does not meet. Where the head has
none (a snapshot read whole), they are rebuilt from the held estimates (`held_stats`, one E-step
over every pair). Restarts (estimator.estimate) run with the full refits only.
"""

from __future__ import annotations

import heapq
from typing import Any, Callable, Iterable

from dataclasses import replace

from .estimator import (_RESTART_ERROR, _TIE, Estimates, Prior, SourceEstimate, _log_error_prior, cautious, judged,
                        log_prior, weight, m_error)
from .problem import Problem, e_step, whole_problem
from .shards import LazyMap
from .tally import PairKey, Tally

#: The largest move of an error rate or base rate, in one EM iteration from the held estimates,
#: that keeps them (above it: a full refit). An interval moves by at most about twice a rate's
#: move (d weight / d e = -1 / (1 - e)^2, d base support / d rho = 2), so 1e-4 keeps every
#: interval within about 2e-4 to 1e-3 (a norm whose answers are split) of a full refit's (tests/test_knowledge_incremental.py asks 1e-3).
MOVE = 1e-4
#: The most pairs a `local` refit redoes (and at most a twentieth of all: in a small KB a few
#: people's rates are the KB's, and a full refit, its restarts included, is cheap): a person
#: with more answers than that moves rarely, and is refitted with everyone.
LOCAL_PAIRS = 2000
#: The most contexts `places` lists for one person (`_places`): a person who answered in more is
#: not listed, and their first place after a load is a full refit, as before round 49. It keeps
#: the snapshot's head to at most this many names per person, a size that grows with the people,
#: not their answers, and a returning person's reads well under shards.ONE_BY_ONE (past which a
#: load reads every context, and these statistics are dropped).
LOCAL_CONTEXTS = 32


class FitStats:
    """The last full fit's E-step per pair and its sums, updated pair by pair (module docstring)."""

    np = Problem.np  # numpy, imported when first used (a property: a KB holding these still copies)

    def __init__(self, kept: tuple[Problem, list[str], list[PairKey]], est: Estimates) -> None:
        problem, sources, pairs = kept
        np = self.np
        self._hold(est, sources)
        self.error, self.weights = np.array(self.error, dtype=float), np.array(self.weights, dtype=float)
        pi, miss, logz = e_step(problem, self.error, *self.rates)
        self._base = (problem, pi, miss, logz)
        self._pairs = pairs
        self._index = {pair: i for i, pair in enumerate(pairs)}
        self._fresh: dict[PairKey, tuple[Problem, int]] = {}  # a changed pair's entries as `step` last built them
        self._kinds: dict[PairKey, tuple] = {}  # stored statistics only (`seen`)
        self._since: set[str] = set()  # people first heard since these statistics were made (`_extend`)
        self._unfitted: set[str] = set()  # people the held estimates have no estimate of (`step` keeps nothing)
        self._overlay: dict[PairKey, tuple[Any, float, float, float, float]] = {}
        self.wrong = problem.wrong_per_source(miss) if sources else np.zeros(0)
        self.places = self._places(problem, pairs)
        asked = problem.asked_o
        self.permitted = float((pi[:, 1] + pi[:, 2]).sum())
        self.pairs = len(pairs)
        self.required_asked = float(pi[asked, 2].sum())
        self.permitted_asked = float((pi[asked, 1] + pi[asked, 2]).sum())
        self.loglik = float(logz.sum())

    def _hold(self, est: Estimates, sources: list[str]) -> None:
        """The held estimates these statistics are under, per source (lists: `_arrays`)."""
        self.prior: Prior = est.prior
        self.sources = list(sources)
        self.error = [est.error(s) for s in self.sources]
        self.rates = (est.permitted_rate, est.obligation_rate)
        # the weight each source's answers get (its cautious error rate's: it also moves with the
        # number of answers, not only with the rate)
        self.weights = [est.reliability(s) for s in self.sources]

    def _places(self, problem: Problem, pairs: list[PairKey]) -> dict[str, set[str]]:
        """{person: the contexts of their answers} for each person with at most `LOCAL_PAIRS`
        answers weighed by their estimate, in at most `LOCAL_CONTEXTS` contexts: what `local`
        reads of a returning person's pairs after a load (the snapshot's head keeps it:
        `to_dict`). One pass over those people's entries."""
        np = self.np
        few = [i for i in range(len(self.sources)) if i < len(problem.answers) and problem.answers[i] <= LOCAL_PAIRS]
        out: dict[str, set[str]] = {self.sources[i]: set() for i in few}
        if few:
            hit = np.isin(problem.src, np.array(few, dtype=np.int64))
            for i, j in set(zip(problem.src[hit].tolist(), problem.pair_of[hit].tolist())):
                out[self.sources[i]].add(pairs[j][0])
        return {p: c for p, c in out.items() if len(c) <= LOCAL_CONTEXTS}

    def _place(self, tally: Tally, pairs: list[PairKey]) -> None:
        """`places` kept whole as `pairs` change: each context joins its people's, and a person past
        `LOCAL_PAIRS` answers or `LOCAL_CONTEXTS` contexts leaves them for good (a context whose
        answers were moved away stays listed: a context too many costs `local` one read, one too
        few would be a pair missed)."""
        places, heard = self.places, set()
        for pair in pairs:
            for kind in tally.pairs.get(pair, ()):
                if kind[3] is None and kind[2] in places:
                    places[kind[2]].add(pair[0])
                    heard.add(kind[2])
        for person in heard:
            if tally.answers[person] - tally.fixed[person] > LOCAL_PAIRS or len(places[person]) > LOCAL_CONTEXTS:
                del places[person]

    @classmethod
    def stored(cls, data: dict[str, Any], est: Estimates) -> "FitStats":
        """The statistics as a snapshot stored them (`to_dict`) under its held estimates `est`:
        the sums, and no pair's part. A pair's counts are kept as its context is first read
        (`seen`, shards.py), and its part computed from them only if it changes (`_take_out`):
        a start-up reads no pair it does not meet (flat in history). `whole` then gives None (a
        full refit reads every pair)."""
        self = cls.__new__(cls)
        sources = [str(s) for s in data["sources"]]
        if sources != sorted(sources) or any(s not in est.sources for s in sources):
            raise ValueError(f"sources {sources!r} not sorted or not all estimated")
        self._hold(est, sources)  # lists until first used (`_arrays`): a start-up that refits nothing imports no numpy
        self._base = None
        self._pairs, self._index = [], {}
        self._fresh, self._overlay = {}, {}
        self._kinds: dict[PairKey, tuple] = {}  # pairs' counts as their context was read (`seen`)
        self._since, self._unfitted = set(), set()
        self.wrong = [float(x) for x in data["wrong"]]  # type: ignore[assignment]
        if len(self.wrong) != len(self.sources):
            raise ValueError(f"{len(self.wrong)} wrong-answer sums for {len(self.sources)} sources")
        self.permitted, self.required_asked = float(data["permitted"]), float(data["required_asked"])
        self.permitted_asked, self.loglik = float(data["permitted_asked"]), float(data["loglik"])
        self.pairs = int(data["pairs"])
        places = data.get("places", {})  # (a file of round 48 has none: their first place is a full refit, as then)
        known = set(sources)
        if not isinstance(places, dict) or any(str(p) not in known or not isinstance(c, list) for p, c in places.items()):
            raise ValueError("places: expected {person: [context, ...]} for estimated people")
        self.places = {str(p): {str(x) for x in c} for p, c in places.items() if len(c) <= LOCAL_CONTEXTS}
        return self

    def seen(self, tally: Tally, pairs: list[PairKey]) -> None:
        """Stored statistics (`stored`): `pairs`' counts as the snapshot has them (their context
        just read), kept so that a later `step` can take their parts out of the sums; the parts
        themselves are computed then, for the pairs that changed (most pairs a place reads, its
        prior's pool, the load's check, never do: no E-step and no numpy for them)."""
        if self._base is None:
            counts = tally.pairs
            for p in pairs:
                if p not in self._overlay and p not in self._kinds:
                    self._kinds[p] = tuple(dict.__getitem__(counts, p).items())

    def _take_out(self, pairs: list[PairKey]) -> None:
        """The parts of `pairs` (changed since their context was read) from their counts as read
        (`seen`): one E-step over them, under the held estimates, as the fit that stored the sums
        computed them."""
        old = {p: self._kinds.pop(p) for p in pairs if p not in self._overlay and p in self._kinds}
        if not old:
            return
        as_read = _AsRead(old)
        problem = Problem(as_read, self.sources, list(old))  # type: ignore[arg-type]
        pi, miss, logz = e_step(problem, self.error, *self.rates)
        for i, pair in enumerate(old):
            self._overlay[pair] = self._part(problem, pi, miss, logz, i)

    def _arrays(self) -> None:
        """The stored statistics' lists as arrays (numpy imported when first needed)."""
        if isinstance(self.wrong, list):
            np = self.np
            self.error, self.weights, self.wrong = (np.array(x, dtype=float) for x in (self.error, self.weights, self.wrong))

    @property
    def is_stored(self) -> bool:
        """Whether these are a snapshot's stored statistics (`stored`), not a fit's."""
        return self._base is None

    def to_dict(self) -> dict[str, Any]:
        """The sums, for the snapshot's head (`stored` reads them back, every float exact)."""
        order = sorted(range(len(self.sources)), key=lambda i: self.sources[i])  # (a person first heard since: after the others)
        return {"sources": [self.sources[i] for i in order], "wrong": [float(self.wrong[i]) for i in order],
                "permitted": self.permitted,
                "pairs": self.pairs, "required_asked": self.required_asked, "permitted_asked": self.permitted_asked,
                "loglik": self.loglik,
                "places": {p: sorted(self.places[p]) for p in sorted(self.places)}}

    def _old(self, pair: PairKey) -> tuple[Any, float, float, float, float] | None:
        """A pair's part of the sums: (wrong per source, P(permitted), P(required) if its
        obligation was asked, P(permitted) if so, log likelihood); None for a pair not counted."""
        if pair in self._overlay:
            return self._overlay[pair]
        i = self._index.get(pair)
        if i is None or self._base is None:
            return None
        return self._part(*self._base, i)

    def _part(self, problem: Problem, pi: Any, miss: Any, logz: Any, i: int) -> tuple[Any, float, float, float, float]:
        """Pair i of `problem`'s part of the sums (`_old`), from its E-step (pi, miss, logz)."""
        bounds = problem.bounds
        wrong = problem.wrong_per_source(miss, slice(int(bounds[i]), int(bounds[i + 1])))
        asked = bool(problem.asked_o[i])
        perm = float(pi[i, 1] + pi[i, 2])
        return wrong, perm, float(pi[i, 2]) if asked else 0.0, perm if asked else 0.0, float(logz[i])

    def step(self, tally: Tally, changed: Iterable[PairKey]) -> tuple[float, float]:
        """Redo the changed pairs' E-step under the held estimates and fold them into the sums;
        then one M-step: (the largest move of a rate, the log posterior of all the answers at the
        held estimates). A person first heard since (no statistics yet) is added at the prior's
        error rate (`_extend`), and the move is then infinite: the held estimates have none of
        theirs, so they never stay (`local` may fit them)."""
        self._arrays()
        new = sorted(set(tally.claims) - set(self.sources))
        if new:
            self._extend(new)
        todo = sorted(p for p in set(changed) if tally.pairs.get(p))
        self._place(tally, todo)
        if self._kinds:
            self._take_out(todo)
        if todo:
            problem = Problem(tally, self.sources, todo)
            self._put(problem, todo, *e_step(problem, self.error, *self.rates))
        move = self._mstep(tally)[-1]
        return (float("inf") if self._unfitted else move), self.loglik + log_prior(self.prior, self.error, *self.rates)

    def _put(self, problem: Problem, pairs: list[PairKey], pi: Any, miss: Any, logz: Any) -> None:
        """`pairs` (`problem`'s, in order) with their parts from its E-step (pi, miss, logz) in
        the sums, in place of the parts they had."""
        for i, pair in enumerate(pairs):
            self._fresh[pair] = (problem, i)
            old = self._old(pair)
            if old is not None:
                self._add(old, -1.0)
            else:
                self.pairs += 1
            part = self._part(problem, pi, miss, logz, i)
            self._overlay[pair] = part
            self._add(part, 1.0)

    def _mstep(self, tally: Tally) -> tuple[Any, float, float, Any, float]:
        """One M-step from the sums: (the error rates, rho_P, rho_O, the answers' weights, the
        largest move of any of them from the held ones)."""
        np, prior = self.np, self.prior
        answers = np.array([tally.answers[s] - tally.fixed[s] for s in self.sources], dtype=float)
        error = m_error(prior, self.wrong, answers, self.error) if self.sources else self.error
        rp = (prior.permitted[0] + self.permitted) / (sum(prior.permitted) + self.pairs)
        ro = (prior.obligatory[0] + self.required_asked) / (sum(prior.obligatory) + self.permitted_asked)
        weights = np.array([weight(cautious(float(e), float(n), prior.strength)) for e, n in zip(error, answers)])
        move = max(abs(rp - self.rates[0]), abs(ro - self.rates[1]),
                   float(np.abs(error - self.error).max()) if self.sources else 0.0,
                   float(np.abs(weights - self.weights).max()) if self.sources else 0.0)
        return error, rp, ro, weights, move

    def _extend(self, new: list[str]) -> None:
        """People first heard since these statistics were made, after the others (the sums'
        per-source arrays grow; a part made before has no answer of theirs: zeros, `_add`)."""
        np, prior = self.np, self.prior
        self.sources = self.sources + new
        self.error = np.concatenate([self.error, np.full(len(new), prior.error)])
        self.weights = np.concatenate([self.weights, np.full(len(new), weight(cautious(prior.error, 0.0, prior.strength)))])
        self.wrong = np.concatenate([self.wrong, np.zeros(len(new))])
        self._since = self._since | set(new)
        self._unfitted = self._unfitted | set(new)
        for person in new:
            self.places.setdefault(person, set())

    def local(self, tally: Tally, est: Estimates,
              need: Callable[[str], None] | None = None) -> tuple[Estimates, list[PairKey]] | None:
        """The estimates refitted where only one person's error rate moves, after a `step`
        whose move kept nothing (a new person's first places, whose rate moves with every
        answer): (the new estimates, the pairs whose intervals they change), or None when a full
        refit is needed (more than one person moved, among others).

        Where a statistic is changed and None is returned after all, a full refit follows
        (NormView.refit), which replaces these statistics.

        The one person whose rate or weight the step moves by more than `MOVE` (M) is fitted by EM
        over their own pairs only, the others' rates and both base rates held: a pair without an
        answer of theirs has the same E-step under the new rate as under the held one, so the
        sums stay exact. EM runs from their held rate, from the prior's, from "nearly worthless"
        and from the prior's mirror (a contrary person), and the start of the highest posterior
        is kept. Taken only where M's pairs are known to these statistics (those of a full fit,
        or people first heard since the statistics were stored), are at most `LOCAL_PAIRS` and a
        twentieth of all, the base rates do not move, two starts that trust M differently are
        not as well supported (the answers then cannot tell: a full refit decides), and the
        M-step over every pair then moves no rate and no weight by more than `MOVE`: the held
        estimates a full refit warm-started from them would keep. `need` reads a context not
        read yet (shards.Shards.need): after a load, M's pairs are in the contexts `places`
        lists for them, and without it stored statistics take no local refit."""
        np, prior = self.np, self.prior
        error, rp, ro, weights, _ = self._mstep(tally)
        if max(abs(rp - self.rates[0]), abs(ro - self.rates[1])) > MOVE:
            return None
        moving = [i for i, s in enumerate(self.sources)
                  if abs(error[i] - self.error[i]) > MOVE or abs(weights[i] - self.weights[i]) > MOVE]
        if len(moving) != 1:
            # one person: the starts below reach every basin of their rate. Two or more (two
            # newcomers who answer as mirrors) have fits that trust one and not the other, which
            # starts giving them one rate never reach: the full refit's restarts do (review)
            return None
        names = {self.sources[i] for i in moving}
        if self._base is None and not names <= self._since | self.places.keys():
            return None  # stored statistics: their pairs outside the changed ones are not known
        pairs = self._pairs_of(tally, names, need)
        if pairs is None or len(pairs) > self._most_local():
            return None
        self._take_out(pairs)  # (stored statistics: the parts of pairs read but not changed, under the held estimates)
        problem = Problem(tally, self.sources, pairs)
        at = np.array(moving, dtype=np.int64)
        answers = np.array([tally.answers[self.sources[i]] - tally.fixed[self.sources[i]] for i in moving], dtype=float)
        fits = []
        for start in (self.error[at], np.full(len(at), prior.error), np.full(len(at), _RESTART_ERROR),
                      np.full(len(at), 1.0 - prior.error)):
            e = self.error.copy()
            e[at] = start
            for _ in range(200):
                pi, miss, logz = e_step(problem, e, *self.rates)
                step = m_error(prior, problem.wrong_per_source(miss)[at], answers, e[at])
                delta = float(np.abs(step - e[at]).max())
                e[at] = step
                if delta < 1e-9:
                    break
            pi, miss, logz = e_step(problem, e, *self.rates)
            fits.append((float(logz.sum()) + float(_log_error_prior(prior, e[at]).sum()), e, pi, miss, logz))
        best = max(fits, key=lambda f: f[0])
        if any(abs(f[0] - best[0]) <= _TIE and ((f[1][at] < 0.5) != (best[1][at] < 0.5)).any() for f in fits):
            return None  # the answers cannot tell whether to trust them: the full refit's `untold` decides
        _, e, pi, miss, logz = best
        self._put(problem, pairs, pi, miss, logz)  # their parts under the new rates, in the sums
        self.error = e
        contradicted = {self.sources[i]: float(self.wrong[i]) for i in moving}
        for i in moving:
            s = self.sources[i]
            self.weights[i] = weight(cautious(float(e[i]), judged(float(e[i]), contradicted[s], prior), prior.strength))
        if self._mstep(tally)[-1] > MOVE:
            return None  # not a fixed point of every answer: a full refit (it replaces these statistics)
        sources = dict(est.sources)
        for i in moving:
            s = self.sources[i]
            sources[s] = SourceEstimate(s, tally.answers[s], tally.unknown[s], float(e[i]), float(self.weights[i]),
                                        contradicted[s], tally.fixed[s], True)
        self._unfitted -= names
        if self._unfitted:
            return None  # (someone first heard since, with no answer of their own to fit: a full refit)
        out = replace(est, sources=dict(sorted(sources.items())), latest_source=tally.latest_source,
                      log_posterior=self.loglik + log_prior(prior, self.error, *self.rates))
        return out, pairs

    def _most_local(self) -> int:
        """The most pairs a `local` refit redoes: `LOCAL_PAIRS`, and a twentieth of all."""
        return min(LOCAL_PAIRS, self.pairs // 20)

    def _pairs_of(self, tally: Tally, names: set[str], need: Callable[[str], None] | None) -> list[PairKey] | None:
        """Every pair with an answer of `names`, sorted: from the last full fit's problem (those
        of its pairs not changed since) and the pairs changed since, or for stored statistics
        from the contexts `places` lists, each read with `need` (shards.Shards.need); None where
        a part of them is not known here."""
        np = self.np
        out = {p for p in self._overlay if any(k[2] in names and k[3] is None for k in tally.pairs.get(p, {}))}
        if self._base is not None:
            base = self._base[0]
            known = [i for i, s in enumerate(self.sources) if s in names and i < len(base.answers)]
            if known:
                hit = np.isin(base.src, np.array(known, dtype=np.int64))
                for i in np.unique(base.pair_of[hit]).tolist():
                    pair = self._pairs[i]
                    if pair not in self._overlay:
                        out.add(pair)
        elif names <= self.places.keys():
            # stored statistics: every context of theirs read (their pairs' counts as read are
            # kept, `seen`); none where they are more than `local` takes (each context holds one
            # pair of theirs at least), or where nothing can read them
            contexts = set().union(*(self.places[n] for n in names))
            if need is None or len(contexts) > self._most_local():
                return None
            for context in sorted(contexts):
                need(context)
            if not isinstance(tally.pairs, LazyMap):
                return None  # so many contexts that all were read: these statistics are dropped (NormView._drop_stored)
            out |= {p for p, kinds in self._kinds.items() if any(k[0][2] in names and k[0][3] is None for k in kinds)}
        elif self._kinds and any(k[0][2] in names for kinds in self._kinds.values() for k in kinds):
            return None
        return sorted(out)

    def whole(self, tally: Tally) -> tuple[Problem, list[str], list[PairKey]] | None:
        """`tally`'s whole problem (problem.whole_problem), the very arrays, put together from the
        last full fit's and the changed pairs' as `step` built them: a full refit after a place
        then reads no counts but the changed pairs'. None where the sources changed (a new
        person). Call it right after a `step` over every pair changed since the last one (as
        NormView.refit does): a pair changed since that step is not seen (its entries are the
        step's)."""
        if sorted(tally.claims) != self.sources or self._base is None:
            return None  # (people first heard since the last full fit come after the others: in order only by chance)
        new = sorted(p for p in self._fresh if p not in self._index)
        pairs = list(heapq.merge(self._pairs, new))
        if len(pairs) != sum(1 for counts in tally.pairs.values() if counts):
            return None
        base = self._base[0]
        parts: list[tuple[Problem, int, int]] = []
        for pair in pairs:
            fresh = self._fresh.get(pair)
            part = (fresh[0], fresh[1], fresh[1] + 1) if fresh is not None else (base, self._index[pair], self._index[pair] + 1)
            last = parts[-1] if parts else None
            if last is not None and last[0] is part[0] and last[2] == part[1]:
                parts[-1] = (last[0], last[1], part[2])  # a run of one problem's pairs: one slice
            else:
                parts.append(part)
        return Problem.joined(parts, tally, self.sources), list(self.sources), pairs

    def _add(self, part: tuple[Any, float, float, float, float], sign: float) -> None:
        wrong, perm, req_asked, perm_asked, logz = part
        if len(self.sources):
            if len(wrong) < len(self.wrong):  # a part made before a person was first heard (`_extend`)
                wrong = self.np.concatenate([wrong, self.np.zeros(len(self.wrong) - len(wrong))])
            self.wrong = self.wrong + sign * wrong
        self.permitted += sign * perm
        self.required_asked += sign * req_asked
        self.permitted_asked += sign * perm_asked
        self.loglik += sign * logz


class _AsRead:
    """What `Problem` reads of a tally, for some pairs' counts as a snapshot had them
    (FitStats._take_out): their answer kinds, and whether their obligation was asked."""

    def __init__(self, kinds: dict[PairKey, tuple]) -> None:
        self.pairs = {p: dict(k) for p, k in kinds.items()}
        self.obligations_asked = {(c, a, "O") for (c, a), k in kinds.items() if any(kind[0] == "O" for kind, _ in k)}
        self.answers = self.fixed = _Zero()  # the M-step's per-source counts: not read for a part


class _Zero(dict):
    def __missing__(self, key: Any) -> int:
        return 0


def held_stats(tally: Tally, est: Estimates) -> "FitStats":
    """The statistics a full fit ending at `est` would have kept, from the held estimates alone
    (after a load): every pair's E-step under them. A person with no estimate in `est` (first
    heard since) is taken at the prior's error rate, as `FitStats._extend` takes them, and the
    next `step` keeps nothing (`local` may fit them)."""
    out = FitStats(whole_problem(tally), est)
    out._unfitted = {s for s in out.sources if s not in est.sources or not est.sources[s].estimated}
    out._since = set(out._unfitted)
    return out


__all__ = ["LOCAL_CONTEXTS", "LOCAL_PAIRS", "MOVE", "FitStats", "held_stats"]
