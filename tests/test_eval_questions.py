"""`eval questions`: the oracle tours, the curves, and the policies' measured difference."""

import pytest

from agent.evaluate import eval_questions, run_tour
from agent.reasoner import Thresholds
from agent.scenario import SCENARIOS
from dialogue import TruthTable

TRUTH = TruthTable.load(SCENARIOS / "truth" / "paper_contexts.yaml")


def test_a_tour_has_one_point_per_location_and_accuracy_grows():
    tour = run_tour(TRUTH, "uncertainty", seed=3, noise=0.0, visits=4, budget=3)
    n = len(TRUTH.contexts) * 4
    assert len(tour["accuracy"]) == len(tour["questions"]) == n
    assert tour["questions"] == sorted(tour["questions"]) and tour["questions"][-1] <= 3 * n
    assert tour["accuracy"][-1] == 1.0 and tour["to_all_correct"] is not None
    assert all(b >= a - 1e-12 for a, b in zip(tour["accuracy"], tour["accuracy"][1:]))  # noise 0: no regress


def test_uncertainty_beats_random_at_noise_0_and_0_1():
    kw = dict(tours=10, visits=4, budget=3, seed=0)  # seeds 0-2: uncertainty 0.87-0.89 vs random 0.74-0.76 at noise 0.1
    u0, r0 = eval_questions(TRUTH, policy="uncertainty", **kw), eval_questions(TRUTH, policy="random", **kw)
    # 9 of 10 tours all correct within 4 visits (10 of 10 before round 46: a lone "yes, you must"
    # is now held to what it is worth where obligations are rare, and waits for a second "yes")
    assert u0["questions_to_all_correct"]["reached"] >= 0.9 and u0["final_accuracy"] >= 0.99
    assert r0["questions_to_all_correct"]["reached"] == 0.0  # random asks only P: it cannot learn O
    assert u0["final_accuracy"] > r0["final_accuracy"]
    u1 = eval_questions(TRUTH, policy="uncertainty", noise=0.1, **kw)
    r1 = eval_questions(TRUTH, policy="random", noise=0.1, **kw)
    assert u1["final_accuracy"] > r1["final_accuracy"]


def test_noise_flips_answers():
    clean = run_tour(TRUTH, "random", seed=1, noise=0.0, visits=2, budget=3)
    noisy = run_tour(TRUTH, "random", seed=1, noise=0.5, visits=2, budget=3)
    assert clean["wrong_answers"] == 0 and noisy["wrong_answers"] > 0


def test_cli_refuses_an_unwritable_json_before_the_tours(tmp_path):
    import subprocess
    import sys

    truth = SCENARIOS / "truth" / "paper_contexts.yaml"
    for out, message in ((tmp_path, "is a directory"), (tmp_path / "no" / "x.json", "does not exist")):
        r = subprocess.run([sys.executable, "-m", "agent.cli", "eval", "questions", "--truth", str(truth),
                            "--tours", "1", "--json", str(out)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr
        assert r.stdout == ""  # nothing ran


def test_random_with_the_paper_rule_is_the_papers_baseline_as_before():
    """`--policy random --rule paper` gives the paper's baseline figures (docs/BENCHMARKS.md), pinned."""
    r = eval_questions(TRUTH, policy="random", rule="paper", tours=5, noise=0.1, visits=4, seed=3,
                       thresholds=Thresholds())  # the paper's 0.5 for every action
    # accuracies are shares of the 150 norms of 5 tours (k / 150): a tolerance far below 1 / 150
    assert r["final_accuracy"] == pytest.approx(0.76, abs=1e-9)
    assert r["accuracy_after_location"][-3:] == pytest.approx([113 / 150, 113 / 150, 114 / 150], abs=1e-9)


def test_the_adaptive_rule_learns_from_a_fallible_human():
    kw = dict(policy="uncertainty", tours=10, visits=8, noise=0.1, seed=0)  # 0.95 against 0.88 over 30 tours
    adaptive, paper = eval_questions(TRUTH, rule="adaptive", **kw), eval_questions(TRUTH, rule="paper", **kw)
    assert adaptive["rule"] == "adaptive" and adaptive["final_accuracy"] > paper["final_accuracy"] + 0.02
    spread = adaptive["final_accuracy_spread"]
    assert spread["min"] <= spread["p10"] <= spread["median"] <= spread["max"] and spread["sd"] > 0
    assert spread["mean"] == adaptive["final_accuracy"] and len(adaptive["final_accuracy_per_tour"]) == 10
    assert all(lo <= m <= hi for lo, m, hi in zip(adaptive["accuracy_p10_after_location"],
                                                  adaptive["accuracy_after_location"],
                                                  adaptive["accuracy_p90_after_location"]))


def test_cli_rule_plot_json_and_spread(tmp_path):
    import json
    import subprocess
    import sys

    truth = SCENARIOS / "truth" / "paper_contexts.yaml"
    png, out = tmp_path / "curves.png", tmp_path / "out.json"
    r = subprocess.run([sys.executable, "-m", "agent.cli", "eval", "questions", "--truth", str(truth), "--tours", "3",
                        "--visits", "2", "--noise", "0.1", "--rule", "dempster", "--plot", str(png), "--json", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "rule dempster" in r.stdout and "sd " in r.stdout and "lowest" in r.stdout and f"wrote {png}" in r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    data = json.loads(out.read_text())
    assert data["rule"] == "dempster" and set(data["final_accuracy_spread"]) >= {"mean", "sd", "min", "p10"}
    bad = subprocess.run([sys.executable, "-m", "agent.cli", "eval", "questions", "--truth", str(truth), "--tours", "1",
                          "--plot", str(tmp_path / "no" / "x.png")], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "does not exist" in bad.stderr and bad.stdout == ""  # checked before the tours
