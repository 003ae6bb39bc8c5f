"""The answers as arrays (the EM's problem, estimator.py) and one E-step over them.

A `Problem` holds one entry per (pair, kind of answer): which pair, which source (or a reliability
of its own), how many, and in which of the three states (estimator.STATES) the answer holds. It
is built once per full fit from the tally's counts (`whole_problem`), or put together from the last
full fit's and the changed pairs' (`Problem.joined`, incremental.FitStats.whole). `e_step` is a
few array operations over the entries: no Python loop over the pairs.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

from .tally import Tally

#: Which states each answer claims true, in estimator.STATES' order: "yes" to P claims allowed or required.
TRUE_IN = {"P": (False, True, True), "F": (True, False, False), "O": (False, False, True)}
#: In which states an answer (operator, yes or no) holds: TRUE_IN read for the answer given.
_MATCH = {(op, answer): tuple(holds == answer for holds in states) for op, states in TRUE_IN.items()
          for answer in (True, False)}


def _fixed_error(reliability: float) -> float:
    return (1.0 - reliability) / 2.0


def _numpy() -> Any:
    import numpy  # imported when first used: `import knowledge` stays light

    return numpy


class Problem:
    """The answers as arrays, built once per `estimate`: one entry per (pair, kind of answer)."""

    #: numpy, imported when first used (a property, not a field, so that a KB holding a Problem
    #: in its refit statistics can still be copied: copy.deepcopy cannot copy a module)
    np = property(lambda self: _numpy())

    def __init__(self, tally: Tally, sources: list[str], pairs: list[tuple[str, str]]) -> None:
        import numpy as np  # imported here: `import knowledge` stays light

        index = {s: i for i, s in enumerate(sources)}
        pair_of, src, fixed, n, match = [], [], [], [], []
        counts_of = tally.pairs
        for p, pair in enumerate(pairs):
            items = counts_of[pair].items()
            for (op, answer, source, own), count in sorted(items, key=_kind_order) if len(items) > 1 else items:
                pair_of.append(p)
                if own is None:
                    src.append(index[source])
                    fixed.append(0.5)
                else:
                    src.append(-1)
                    fixed.append(_fixed_error(own))
                n.append(count)
                match.append(_MATCH[op, answer])
        self._finish(len(pairs), np.array(pair_of, dtype=np.int64), np.array(src, dtype=np.int64),
                     np.array(fixed, dtype=float), np.array(n, dtype=float), np.array(match, dtype=bool).reshape(-1, 3),
                     np.array([(c, a, "O") in tally.obligations_asked for c, a in pairs], dtype=bool), tally, sources)

    def _finish(self, pairs: int, pair_of: Any, src: Any, fixed: Any, n: Any, match: Any, asked_o: Any,
                tally: Tally, sources: list[str]) -> None:
        np = self.np
        self.pairs, self.pair_of, self.src, self.fixed, self.n, self.match = pairs, pair_of, src, fixed, n, match
        self.estimated = self.src >= 0
        self.asked_o = asked_o
        self.answers = np.array([tally.answers[s] - tally.fixed[s] for s in sources], dtype=float)

    @classmethod
    def joined(cls, parts: list[tuple["Problem", int, int]], tally: Tally, sources: list[str]) -> "Problem":
        """The problem whose pairs are those of `parts` in order, each part (problem, first pair,
        end pair) a run of another problem's pairs over the same `sources`: the very arrays a
        `Problem` of those pairs built afresh holds (each pair's entries are its own), at the
        cost of copying arrays, not of reading the tally's counts (incremental.FitStats.whole)."""
        np = _numpy()
        out = cls.__new__(cls)
        cuts = []
        for problem, first, end in parts:
            bounds = problem.bounds
            cuts.append((problem, int(bounds[first]), int(bounds[end]), first, end))
        sizes = np.array([end - first for *_, first, end in cuts], dtype=np.int64)
        offsets = np.concatenate(([0], np.cumsum(sizes)[:-1])) if cuts else np.zeros(0, dtype=np.int64)
        pair_of = np.concatenate([p.pair_of[lo:hi] - first + off for (p, lo, hi, first, _), off in zip(cuts, offsets)]
                                 or [np.zeros(0, dtype=np.int64)])

        def cat(field: str, empty: Any) -> Any:
            return np.concatenate([getattr(p, field)[lo:hi] for p, lo, hi, _, _ in cuts] or [empty])

        asked_o = np.concatenate([p.asked_o[first:end] for p, _, _, first, end in cuts] or [np.zeros(0, dtype=bool)])
        out._finish(int(sizes.sum()), pair_of, cat("src", np.zeros(0, dtype=np.int64)), cat("fixed", np.zeros(0)),
                    cat("n", np.zeros(0)), cat("match", np.zeros((0, 3), dtype=bool)), asked_o, tally, sources)
        return out

    @cached_property
    def fixed_logs(self) -> tuple[Any, Any]:
        """Each entry's log(1 - e) and log(e) for its own error rate (0.5 for an estimated source's
        entry): the plain formula's (tests), which `codes` reads per distinct rate instead."""
        e = self.np.clip(self.fixed, 1e-12, 1 - 1e-12)
        return self.np.log(1 - e), self.np.log(e)

    @cached_property
    def codes(self) -> tuple[Any, tuple[Any, Any], list[tuple[float, float, float]], Any, int]:
        """What `e_step` reads, made once per problem. Its floats are those of the plain formula,
        n (log(1 - e) if the answer holds in the state, else log(e)) per entry and state, and an
        entry's expected wrongness, the sum of pi over the states where it is wrong, but each is
        read from a small table instead of computed entry by entry:

        code: (3, entries), each entry's place per state in the E-step's table of logs, 2 slot + 1
          where its answer holds in the state, 2 slot where not (slot: its source's index, or
          after the sources its own error rate's among the distinct ones);
        own_logs: (log(1 - e), log(e)) of each distinct own error rate, in slot order;
        wrong: each distinct pattern of the states where an entry's answer is wrong (1.0 where
          wrong, 0.0 where right), one row each of the E-step's table of wrongness;
        at: each entry's place in that (patterns, pairs) table, flattened: its pattern's row times
          the pairs, plus its pair;
        sources: how many sources have a slot."""
        np = self.np
        sources = len(self.answers)
        own_errors, own_slot = np.unique(np.clip(self.fixed[~self.estimated], 1e-12, 1 - 1e-12), return_inverse=True)
        slot = self.src.copy()
        slot[~self.estimated] = sources + own_slot.reshape(-1)
        code = np.ascontiguousarray((2 * slot[:, None] + self.match).T)
        patterns, pattern = np.unique((~self.match) @ np.array([1, 2, 4]), return_inverse=True)
        wrong = [tuple(float(bits >> k & 1) for k in range(3)) for bits in patterns.tolist()]
        at = pattern.reshape(-1) * self.pairs + self.pair_of
        return code, (np.log(1 - own_errors), np.log(own_errors)), wrong, at, sources  # type: ignore[return-value]

    def wrong_per_source(self, miss: Any, entries: slice = slice(None)) -> Any:
        """Each source's expected wrong answers from an E-step's `miss`, over `entries` (all, or
        one pair's: `bounds`): the sum over its own entries, in their order (one bincount, the
        answers of their own reliability in a last bin)."""
        np = self.np
        sources = len(self.answers)
        return np.bincount(self.source_bins[entries], weights=miss[entries], minlength=sources + 1)[:sources]

    @cached_property
    def source_bins(self) -> Any:
        """Each entry's source index, or past the sources for an answer of its own reliability."""
        return self.np.where(self.estimated, self.src, len(self.answers))

    @cached_property
    def bounds(self) -> Any:
        """Where each pair's entries start (and the last ends): pair i's are [bounds[i], bounds[i + 1])."""
        return self.np.searchsorted(self.pair_of, self.np.arange(self.pairs + 1))


def whole_problem(tally: Tally) -> tuple[Problem, list[str], list[tuple[str, str]]]:
    """Every answered pair's answers as one problem: (the problem, its sources, its pairs), each
    in sorted order (what `estimate` fits and incremental.FitStats keeps)."""
    sources = sorted(tally.claims)
    pairs = sorted(pair for pair, counts in tally.pairs.items() if counts)
    return Problem(tally, sources, pairs), sources, pairs


def _kind_order(item: tuple) -> tuple:
    (op, answer, source, own), _ = item
    return (op, answer, source, -1.0 if own is None else own)


def e_step(problem: Problem, error: "Any", rp: float, ro: float) -> tuple:
    """One E-step under error rates `error` (an array, in the problem's source order) and the
    base rates: (pi, each pair's three state posteriors; each entry's expected wrong answers;
    each pair's log likelihood, its states summed out). A few array operations over the entries
    (`Problem.codes`): no Python loop over the pairs."""
    np = problem.np
    code, (right_own, bad_own), wrong, at, sources = problem.codes
    n, n_pairs = problem.n, problem.pairs
    e = np.clip(error, 1e-12, 1 - 1e-12)
    logs = np.empty(2 * (sources + len(right_own)))  # per slot: log(e), log(1 - e)
    logs[0:2 * sources:2], logs[1:2 * sources:2] = np.log(e), np.log(1 - e)
    logs[2 * sources::2], logs[2 * sources + 1::2] = bad_own, right_own
    lp = (math.log(1.0 - rp), math.log(rp) + math.log(1.0 - ro), math.log(rp) + math.log(ro))
    # per state a contiguous column (each sum and maximum over the three states taken left to
    # right, as a reduction over them would: the same floats, in half the time)
    x = [lp[k] + np.bincount(problem.pair_of, weights=n * logs[code[k]], minlength=n_pairs) for k in range(3)]
    top = np.maximum(np.maximum(x[0], x[1]), x[2])
    w = [np.exp(xk - top) for xk in x]
    z = w[0] + w[1] + w[2]
    pi = [wk / z for wk in w]
    # an entry's expected wrongness, sum over the states where it is wrong of pi, per pattern of
    # those states as pi0 w0 + pi1 w1 + pi2 w2 (w 0 or 1) was summed, then read per entry
    table = np.stack([pi[0] * w0 + pi[1] * w1 + pi[2] * w2 for w0, w1, w2 in wrong]) if wrong else np.zeros((0, n_pairs))
    miss = table.reshape(-1)[at] * n
    return np.stack(pi, axis=1), miss, top + np.log(z)


__all__ = ["TRUE_IN", "Problem", "e_step", "whole_problem"]
