"""Ways to calibrate the adaptive rule's weights, measured side by side (issue 28, items 1-3).

    python bench/calibration_ways.py [--ways now 2sd weak4 weak4-0.75sd prior0.2 upper fewer]
                                     [--truth paper_contexts random8] [--noise 0 0.1 0.2 0.3]
                                     [--tours 10] [--seed 0] [--rule adaptive] [--policy check]

Each way replaces, for the run only, the adaptive rule's prior or `estimator.cautious` (the
error rate the weight of an answer is taken at); nothing is changed in the shipped code:

- now: e one posterior sd above its estimate, prior 1 in 10 worth 10 answers (shipped);
- 2sd: two sd above;  weak4: the prior worth 4 answers;  weak4-0.75sd: worth 4, 0.75 sd (one
  answer of a new person weighs 0.75, as now 0.765);  prior0.2: the prior 1 in 5 worth 10;
- upper: one sd plus (e - 0.1) once e passes the prior's 0.1 (the prior's pull added back);
- fewer: the sd over n (0.1 / e)^2 answers once e passes 0.1 (fewer answers judged the person);
- mean: the weight at e's estimate itself (no sd);  half: half an sd above it.

`--policy check` asks with the check policy (dialogue/checks.py) instead of `uncertainty`: a
person found careless early, so the way the weights offset a lagging estimate can be less wide.

Over the tours of `eval questions` (agent/evaluate.py: the same order, oracle and policy) one
line per table and noise: the final accuracy (an uncertain decision is wrong), the largest fall
of the mean accuracy curve, the largest shortfall of the reliability diagram over the bins
holding 5% of the beliefs or more (bench/norm_calibration.py's beliefs, both sides), the tours
all correct and their median questions to all correct, and the bins.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from careless import load  # noqa: E402
from machine import describe  # noqa: E402
from norm_calibration import diagram, shortfall  # noqa: E402

import knowledge.estimator as estimator  # noqa: E402
import knowledge.incremental as incremental  # noqa: E402
import knowledge.rules as rules  # noqa: E402
from agent.evaluate import score_decisions  # noqa: E402
from agent.thresholds import default_thresholds, policy_thresholds  # noqa: E402
from dialogue import ask_norms, make_channel, make_policy  # noqa: E402
from knowledge import NormKB  # noqa: E402


def _cautious(k: float = 1.0, upper: float = 0.0, fewer: float = 0.0, prior_error: float = 0.1):
    def cautious(error: float, answers: float, strength: float) -> float:
        n = answers * min(1.0, prior_error / max(error, 1e-12)) ** fewer
        e = error + k * (error * (1.0 - error) / (strength + n + 1.0)) ** 0.5 + upper * max(0.0, error - prior_error)
        return min(0.5, e)
    return cautious


#: way -> (error prior, prior strength, cautious)
WAYS = {"now": (0.1, 10.0, None), "2sd": (0.1, 10.0, _cautious(k=2.0)), "weak4": (0.1, 4.0, None),
        "weak4-0.75sd": (0.1, 4.0, _cautious(k=0.75)), "prior0.2": (0.2, 10.0, None),
        "upper": (0.1, 10.0, _cautious(upper=1.0)), "fewer": (0.1, 10.0, _cautious(fewer=2.0)),
        "mean": (0.1, 10.0, _cautious(k=0.0)), "half": (0.1, 10.0, _cautious(k=0.5))}


def use(way: str) -> None:
    """Put `way` in place for this process (WAYS)."""
    error, strength, cautious = WAYS[way]
    rules.AdaptiveRule.__init__.__defaults__ = (error, strength, True)
    estimator.cautious = cautious or _SHIPPED
    incremental.cautious = estimator.cautious  # the incremental refit imports it by name


_SHIPPED = estimator.cautious


def tour(truth, *, seed: int, noise: float, visits: int, rule: str,
         policy_name: str = "uncertainty") -> tuple[list, list[float], int | None]:
    """(beliefs as bench/norm_calibration.py takes them, the accuracy after each location, the
    questions to all correct or None) of one tour of `eval questions`."""
    rng = random.Random(seed)
    order = [c for c in truth.contexts for _ in range(visits)]
    rng.shuffle(order)
    kb = NormKB(rule)
    table = default_thresholds()
    policy = make_policy(policy_name, seed=seed, thresholds=policy_thresholds(table))
    human = make_channel("oracle", truth, error_rate=noise, seed=seed + 7919)
    points, acc, asked, total = [], [], [], 0
    for k, context in enumerate(order):
        human.set_scene(context)
        kb.add_context(context)
        total += len(ask_norms(human, kb, context, policy, budget=3, location=f"{context}-{k}", source="oracle"))
        acc.append(score_decisions(kb, truth, "cautious", table)[0])
        asked.append(total)
        for action in truth.actions(context):
            p, o = kb.read.primary_intervals(context, action)
            tp, to = truth.answer(context, action, "P"), truth.answer(context, action, "O")
            points += [(b, r) for b, r in ((p.bel, tp), (1 - p.pl, not tp), (o.bel, to), (1 - o.pl, not to)) if b >= 0.5]
    return points, acc, next((asked[i] for i, x in enumerate(acc) if x >= 1 - 1e-12), None)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ways", nargs="+", default=list(WAYS), choices=list(WAYS))
    ap.add_argument("--truth", nargs="+", default=["paper_contexts", "random8"])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.1, 0.2, 0.3])
    ap.add_argument("--visits", type=int, default=4)
    ap.add_argument("--tours", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rule", default="adaptive")
    ap.add_argument("--policy", default="uncertainty", help="the question policy: uncertainty or check")
    args = ap.parse_args()
    print(describe())
    print(f"{args.tours} tours from seed {args.seed}, {args.visits} visits; rule {args.rule}, policy {args.policy}")
    print("| way | truth | noise | accuracy | fall | big | all correct | median questions | bins | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for way in args.ways:
        use(way)
        for name in args.truth:
            truth = load(name)
            for noise in args.noise:
                t0 = time.perf_counter()
                runs = [tour(truth, seed=args.seed + t, noise=noise, visits=args.visits, rule=args.rule,
                             policy_name=args.policy)
                        for t in range(args.tours)]
                points = [x for r in runs for x in r[0]]
                curve = [statistics.fmean(r[1][i] for r in runs) for i in range(len(runs[0][1]))]
                fall = max((curve[i] - curve[i + 1] for i in range(len(curve) - 1)), default=0.0)
                reached = [r[2] for r in runs if r[2] is not None]
                rows = diagram(points)
                cells = "; ".join(f"{r['belief']:.2f} -> {r['right']:.3f} ({r['n']})" for r in rows)
                median = statistics.median(reached) if reached else "-"
                print(f"| {way} | {name} | {noise:g} | {statistics.fmean(r[1][-1] for r in runs):.3f} | {fall:.3f} | "
                      f"{shortfall(rows, share=0.05):.3f} | {len(reached)}/{len(runs)} | {median} | {cells} | "
                      f"{time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
