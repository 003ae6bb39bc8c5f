"""`eval questions`: the oracle tours, the curves, and the policies' measured difference."""

from agent.evaluate import eval_questions, run_tour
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
    kw = dict(tours=20, visits=4, budget=3, seed=0)
    u0, r0 = eval_questions(TRUTH, policy="uncertainty", **kw), eval_questions(TRUTH, policy="random", **kw)
    assert u0["questions_to_all_correct"]["reached"] == 1.0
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
