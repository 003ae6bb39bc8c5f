"""One E-step (knowledge/problem.py) against the model written out: each pair's state posteriors,
its log likelihood and each source's expected wrong answers, computed answer kind by answer kind
in plain Python (reliability.py's docstring), and bit for bit against the same formula taken
entry by entry over arrays (the E-step reads its logs from a table instead: `Problem.codes`)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from knowledge.problem import TRUE_IN, Problem, e_step, whole_problem
from knowledge.tally import Tally

ACTIONS = ("talkLoudly", "beQuiet", "walk")


def random_tally(seed: int) -> Tally:
    """Answers of three people (and some of a reliability of their own) on random pairs."""
    rng = random.Random(seed)
    tally = Tally()
    for _ in range(rng.choice((30, 300, 3000))):
        pair = (f"c{rng.randrange(rng.choice((3, 40)))}", rng.choice(ACTIONS))
        own = rng.choice((None,) * 6 + (0.9, 0.6, 1.0))
        tally.count(pair, (rng.choice("PFO"), rng.random() < 0.6, rng.choice(("ann", "bob", "cat")), own),
                    rng.choice((1, 1, 2, 7)))
    return tally


def by_hand(tally: Tally, sources: list[str], pairs: list, error: list[float], rp: float, ro: float):
    """Each pair's three posteriors and log likelihood, each source's expected wrong answers."""
    prior = (math.log(1 - rp), math.log(rp) + math.log(1 - ro), math.log(rp) + math.log(ro))
    pis, logz, wrong = [], [], [0.0] * len(sources)
    for pair in pairs:
        x = list(prior)
        for (op, answer, source, own), count in tally.pairs[pair].items():
            e = error[sources.index(source)] if own is None else min(max((1 - own) / 2, 1e-12), 1 - 1e-12)
            for k, holds in enumerate(TRUE_IN[op]):
                x[k] += count * math.log(1 - e if holds == answer else e)
        top = max(x)
        z = sum(math.exp(v - top) for v in x)
        pis.append([math.exp(v - top) / z for v in x])
        logz.append(top + math.log(z))
        for (op, answer, source, own), count in tally.pairs[pair].items():
            if own is None:
                wrong[sources.index(source)] += count * sum(p for p, holds in zip(pis[-1], TRUE_IN[op]) if holds != answer)
    return np.array(pis), np.array(logz), np.array(wrong)


def entry_by_entry(problem: Problem, error, rp: float, ro: float):
    """The E-step's formula per entry over arrays: the floats `e_step` must give exactly."""
    e = np.clip(error, 1e-12, 1 - 1e-12)
    est, src = problem.estimated, np.where(problem.estimated, problem.src, 0)
    right_own, bad_own = problem.fixed_logs
    right = np.where(est, np.log(1 - e)[src] if len(e) else 0.0, right_own)
    bad = np.where(est, np.log(e)[src] if len(e) else 0.0, bad_own)
    lp = (math.log(1.0 - rp), math.log(rp) + math.log(1.0 - ro), math.log(rp) + math.log(ro))
    x = [lp[k] + np.bincount(problem.pair_of, weights=problem.n * np.where(problem.match[:, k], right, bad),
                             minlength=problem.pairs) for k in range(3)]
    top = np.maximum(np.maximum(x[0], x[1]), x[2])
    w = [np.exp(xk - top) for xk in x]
    z = w[0] + w[1] + w[2]
    pi = [wk / z for wk in w]
    at, wrong_in = problem.pair_of, (~problem.match).T.astype(float)
    miss = (pi[0][at] * wrong_in[0] + pi[1][at] * wrong_in[1] + pi[2][at] * wrong_in[2]) * problem.n
    return np.stack(pi, axis=1), miss, top + np.log(z)


@pytest.mark.parametrize("seed", range(10))
def test_the_e_step_is_the_model_s(seed):
    tally = random_tally(seed)
    problem, sources, pairs = whole_problem(tally)
    rng = random.Random(seed)
    error = np.array([rng.uniform(0.02, 0.6) for _ in sources])
    rp, ro = rng.uniform(0.2, 0.9), rng.uniform(0.1, 0.5)
    got = e_step(problem, error, rp, ro)
    for x, y in zip(got, entry_by_entry(problem, error, rp, ro)):
        assert np.array_equal(x, y)  # the very floats
    pi, miss, logz = got
    want_pi, want_logz, want_wrong = by_hand(tally, sources, pairs, list(error), rp, ro)
    assert np.allclose(pi, want_pi, rtol=0, atol=1e-12)
    assert np.allclose(logz, want_logz, rtol=1e-12, atol=1e-9)
    est = problem.estimated
    wrong = np.bincount(problem.src[est], weights=miss[est], minlength=len(sources))
    assert np.array_equal(problem.wrong_per_source(miss), wrong)  # the sum over each source's entries, in order
    assert np.allclose(wrong, want_wrong, rtol=1e-12, atol=1e-9)


def test_a_problem_of_answers_of_their_own_reliability_only():
    """No source to estimate: the posteriors come from the answers of their own reliability."""
    tally = Tally()
    tally.count(("c", "walk"), ("P", True, "sign", 0.9))
    tally.count(("c", "walk"), ("O", False, "sign", 0.9))
    tally.count(("d", "walk"), ("F", True, "sign", 0.6), 3)
    pairs = [("c", "walk"), ("d", "walk")]
    problem = Problem(tally, [], pairs)
    got = e_step(problem, np.zeros(0), 0.5, 0.25)
    for x, y in zip(got, entry_by_entry(problem, np.zeros(0), 0.5, 0.25)):
        assert np.array_equal(x, y)
    want_pi, want_logz, _ = by_hand(tally, [], pairs, [], 0.5, 0.25)
    assert np.allclose(got[0], want_pi, atol=1e-12) and np.allclose(got[2], want_logz, atol=1e-12)
