"""The exact Bayes reference of issue 28: what a learner that knows the error rate could reach.

    python bench/bayes_reference.py [--truth paper_contexts ...] [--noise 0.1 0.2 0.3] [--visits 4 8 16]
                                    [--tours 30] [--seeds 0 1000 2000] [--known-rates]

Each (context, action) pair is blocked / allowed / required. The prior (neutral): P ~
Bernoulli(0.5) and O | P ~ Bernoulli(0.25), the means of the adaptive rule's own Beta priors;
`--known-rates`: the table's own shares instead (the share of permitted pairs, of obligatory ones
among them). The error rate is known exactly (the oracle's `--noise`), and every answer is right
or wrong about what it claims (estimator.TRUE_IN, the model the adaptive rule's EM fits), so the
posterior of each pair is exact. The tours are those of `eval questions` (agent/evaluate.py: the
same order of locations from the seed, the same oracle seed, three questions per location, no
norm family asked twice at one location). The questions are chosen greedily by the expected
decrease of the decision error, 1 - max_state posterior, summed over the pairs: one question at a
time, the answer heard before the next is chosen, with the lookahead of the robot's own policy
(the better of one answer's decrease and two answers' halved, so that a norm one answer cannot
turn but two can is still worth asking). Decisions are MAP; the accuracy is the share of every
pair of the table decided as the table says, after every location, as `eval questions` counts it.

Prints the machine and one Markdown row per table, noise and visits: the final accuracy (mean
over the tours of all seeds, sd) and the mean accuracy curve's largest fall from one location to
the next.
"""

from __future__ import annotations

import argparse
import itertools
import math
import random
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from agent.scenario import SCENARIOS  # noqa: E402
from dialogue import OracleChannel, Question, TruthTable  # noqa: E402

STATES = ("blocked", "allowed", "required")
TRUE_IN = {"P": (False, True, True), "O": (False, False, True)}
NEUTRAL = (0.5, 0.25)  # P(permitted), P(obligatory | permitted)


def state_of(truth: TruthTable, context: str, action: str) -> int:
    if not truth.answer(context, action, "P"):
        return 0
    return 2 if truth.answer(context, action, "O") else 1


def table_rates(truth: TruthTable) -> tuple[float, float]:
    """The table's own shares: permitted pairs, and obligatory ones among them."""
    states = [state_of(truth, c, a) for c in truth.contexts for a in truth.actions(c)]
    permitted = sum(s > 0 for s in states)
    return permitted / len(states), (sum(s == 2 for s in states) / permitted if permitted else 0.0)


def posterior(logp: list[float]) -> list[float]:
    top = max(logp)
    w = [math.exp(x - top) for x in logp]
    z = sum(w)
    return [x / z for x in w]


def updated(logp: list[float], family: str, answer: bool, error: float) -> list[float]:
    right, wrong = math.log(1.0 - error), math.log(error)
    return [x + (right if holds == answer else wrong) for x, holds in zip(logp, TRUE_IN[family])]


def value(logp: list[float], family: str, error: float) -> float:
    """The expected decrease of this pair's decision error from asking `family`: the better of one
    answer's and two answers' (halved)."""
    post = posterior(logp)
    now = 1.0 - max(post)
    best = -math.inf
    for depth in (1, 2):
        expected = 0.0
        for answers in itertools.product((True, False), repeat=depth):
            joint = list(post)
            for x in answers:
                joint = [j * ((1.0 - error) if holds == x else error) for j, holds in zip(joint, TRUE_IN[family])]
            expected += sum(joint) - max(joint)  # P(answers) (1 - the MAP's posterior given them)
        best = max(best, (now - expected) / depth)
    return best


def tour(truth: TruthTable, *, seed: int, noise: float, visits: int, budget: int = 3,
         rates: tuple[float, float] = NEUTRAL) -> list[float]:
    """One tour of `eval questions` (same order, same oracle seed): the MAP accuracy after each location."""
    rng = random.Random(seed)
    order = [c for c in truth.contexts for _ in range(visits)]
    rng.shuffle(order)
    human = OracleChannel(truth, error_rate=noise, seed=seed + 7919)
    error = min(max(noise, 1e-9), 1 - 1e-9)
    rp, ro = (min(max(r, 1e-9), 1 - 1e-9) for r in rates)
    prior = [math.log(1 - rp), math.log(rp) + math.log(1 - ro), math.log(rp) + math.log(ro)]
    logp = {(c, a): list(prior) for c in truth.contexts for a in truth.actions(c)}
    want = {pair: state_of(truth, *pair) for pair in logp}
    curve = []
    for context in order:
        human.set_scene(context)
        done: set[tuple[str, str]] = set()
        for _ in range(budget):
            scored = [(value(logp[(context, a)], f, error), i, j, a, f)
                      for i, a in enumerate(truth.actions(context)) for j, f in enumerate(("P", "O"))
                      if (a, f) not in done]
            if not scored:
                break
            _, _, _, action, family = max(scored, key=lambda s: (s[0], -s[1], -s[2]))
            done.add((action, family))
            said = human.answer_question(Question(context, action, family)) == "yes"
            logp[(context, action)] = updated(logp[(context, action)], family, said, error)
        right = sum(max(range(3), key=lambda k: logp[pair][k]) == want[pair] for pair in logp)
        curve.append(right / len(logp))
    return curve


def reference(truth: TruthTable, *, noise: float, visits: int, tours: int, seeds: list[int],
              known_rates: bool = False) -> dict[str, object]:
    rates = table_rates(truth) if known_rates else NEUTRAL
    curves = [tour(truth, seed=s + t, noise=noise, visits=visits, rates=rates) for s in seeds for t in range(tours)]
    finals = [c[-1] for c in curves]
    mean = [statistics.fmean(c[i] for c in curves) for i in range(len(curves[0]))]
    fall = max((mean[i] - mean[i + 1] for i in range(len(mean) - 1)), default=0.0)
    return {"final_accuracy": statistics.fmean(finals), "sd": statistics.pstdev(finals), "curve": mean,
            "largest_fall": fall, "final_accuracy_per_tour": finals, "curves": curves}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--truth", nargs="+", default=sorted(p.stem for p in (SCENARIOS / "truth").glob("*.yaml")),
                    help="table names under scenarios/truth, or paths to truth tables")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.1, 0.2, 0.3])
    ap.add_argument("--visits", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--tours", type=int, default=30)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--known-rates", action="store_true", help="the table's own base rates as the prior")
    args = ap.parse_args()
    print(describe())
    prior = "the table's base rates" if args.known_rates else "neutral prior (P 0.5, O|P 0.25)"
    print(f"Bayes reference, {prior}, error rate known; {args.tours} tours x seeds {args.seeds}")
    print("| truth | noise | visits | final accuracy: mean (sd) | largest fall of the mean curve |")
    print("| --- | --- | --- | --- | --- |")
    for name in args.truth:
        path = Path(name) if name.endswith(".yaml") else SCENARIOS / "truth" / f"{name}.yaml"
        truth = TruthTable.load(path)
        for noise in args.noise:
            for visits in args.visits:
                r = reference(truth, noise=noise, visits=visits, tours=args.tours, seeds=args.seeds,
                              known_rates=args.known_rates)
                print(f"| {path.stem} | {noise:g} | {visits} | {r['final_accuracy']:.3f} ({r['sd']:.3f}) | "
                      f"{r['largest_fall']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
