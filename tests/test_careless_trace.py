"""Issue 28, item 2 (round 39): the trace of a fall (bench/careless_trace.py) measures the tours that
`eval questions` runs, and the fall's controls and standard error are what they say."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import careless  # noqa: E402
import careless_trace  # noqa: E402

from agent.evaluate import run_tour  # noqa: E402


def test_the_traced_tour_is_the_tour_eval_questions_runs():
    truth = careless.load("paper_contexts")
    traced = careless_trace.traced_tour(truth, rule="adaptive", seed=3, noise=0.3, visits=2)
    plain = run_tour(truth, "uncertainty", seed=3, noise=0.3, visits=2, budget=3, rule="adaptive")
    assert [r["accuracy"] for r in traced] == plain["accuracy"]
    assert sum(len(r["answers"]) for r in traced) == plain["questions"][-1]
    # the split: what the answers did under the held estimates, then the refit, adds up to the step
    for prev, rec in zip(traced, traced[1:]):
        assert rec["before"] == prev["after"]
    wrong = sum(a["wrong"] for r in traced for a in r["answers"])
    assert 0 < wrong < plain["questions"][-1]  # at noise 0.3 some answers were wrong, not all


def test_the_fall_and_its_standard_error():
    same = [[0.5, 0.6, 0.55, 0.7]] * 20
    s = careless_trace.bootstrap_fall(same)
    assert abs(s["fall"] - 0.05) < 1e-12 and s["at"] == 2
    assert s["fall_se"] < 1e-12 and s["step_se"] < 1e-12  # every tour the same: no sampling noise
    # half the tours fall by 0.2 at location 2, half rise by 0.2: the mean is flat there
    mixed = [[0.5, 0.6, 0.4, 0.7]] * 10 + [[0.5, 0.6, 0.8, 0.9]] * 10
    m = careless_trace.bootstrap_fall(mixed)
    assert m["fall"] == 0.0 or m["fall"] < 1e-12
    assert m["fall_se"] > 0.02  # the resampled means do fall: the se says how far by chance


def test_below_counts_tours_paired_by_seed():
    assert careless.below([0.5, 0.9, 0.7], [0.6, 0.8, 0.74]) == 1  # only the first ends > 0.05 below


def test_the_learned_error_reference_learns_and_is_the_known_one_where_e_is_pinned(monkeypatch):
    import bayes_reference as br
    import numpy as np

    truth = careless.load("paper_contexts")
    # a careful person: all correct by the end, as the known-e reference
    assert br.learned_tour(truth, seed=0, noise=0.0, visits=4)[-1] == 1.0
    # the prior on e pinned at the truth (every grid point but one ruled out): the same tour,
    # questions and decisions as the reference that knows e
    grid, _ = br._error_grid()
    at = int(np.argmin(np.abs(grid - 0.2)))
    pinned = np.full(len(grid), -1e9)
    pinned[at] = 0.0
    monkeypatch.setattr(br, "_error_grid", lambda: (grid, pinned))
    e = float(grid[at])
    assert br.learned_tour(truth, seed=5, noise=e, visits=2) == br.tour(truth, seed=5, noise=e, visits=2)


def test_the_traced_tour_also_scores_the_kb_by_its_own_posterior():
    truth = careless.load("paper_contexts")
    careful = careless_trace.traced_tour(truth, rule="adaptive", seed=0, noise=0.0, visits=4)
    assert careful[-1]["accuracy"] == 1.0 and careful[-1]["map"] == 1.0
    assert careful[0]["map"] < 1.0  # after one location most pairs are unasked: the MAP is the base rates'


def test_refraining_by_the_posterior_changes_only_uncertain_pairs_that_lean_no():
    """The re-scored lead for item 2's cliff: equal to the thresholds' accuracy at noise 0 (a lone
    "no" is blocked there already), and at noise 0.3 it differs only where the thresholds left a
    pair uncertain whose own answers lean "no" (so it can be no worse than blocking those)."""
    truth = careless.load("paper_contexts")
    careful = careless_trace.traced_tour(truth, rule="adaptive", seed=0, noise=0.0, visits=2)
    assert [r["refrain_by_posterior"] for r in careful] == [r["accuracy"] for r in careful]
    noisy = careless_trace.traced_tour(truth, rule="adaptive", seed=4, noise=0.3, visits=3)
    n = len(noisy[0]["want"])
    for rec in noisy:
        uncertain = sum(rec["after"][p] is careless_trace.Status.UNCERTAIN for p in rec["want"])
        assert abs(rec["refrain_by_posterior"] - rec["accuracy"]) * n <= uncertain + 1e-9


def test_the_random_tables_break_rule_6_and_the_coherent_ones_do_not():
    random8, coherent8 = careless.load("random8"), careless.load("coherent8")
    # random8: a required beQuiet beside a permitted talkQuietly (and the like) in 7 of 48 cells,
    # which the reasoner's one-speech-mode rule can never decide as the table says
    assert careless.ceiling(random8) == 41 / 48
    assert careless.ceiling(coherent8) == 1.0 and careless.ceiling(careless.load("paper_contexts")) == 1.0
    changed = [(c, a) for c in random8.contexts for a in random8.actions(c)
               if (random8.answer(c, a, "P"), random8.answer(c, a, "O"))
               != (coherent8.answer(c, a, "P"), coherent8.answer(c, a, "O"))]
    assert changed and all(a in careless.SPEECH for c, a in changed)
    # what changed: a mode excluded by a quieter required one is forbidden, a required talkLoudly
    # only permitted; beQuiet is never forbidden (the reasoner never refuses it)
    assert all(not coherent8.answer(c, a, "P") or (a == "talkLoudly" and not coherent8.answer(c, a, "O"))
               for c, a in changed)
    assert all(coherent8.answer(c, "beQuiet", "P") for c in coherent8.contexts)
