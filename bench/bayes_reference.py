"""The exact Bayes reference of issue 28: what a learner that knows the error rate could reach.

    python bench/bayes_reference.py [--truth paper_contexts ...] [--noise 0.1 0.2 0.3] [--visits 4 8 16]
                                    [--tours 30] [--seeds 0 1000 2000] [--known-rates] [--learn-error]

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

`--learn-error` (`learned_tour`): the error rate is not known but learned, from the adaptive
rule's own prior on it, exactly (on a grid of e): what a learner in the robot's place, deciding
by MAP, could reach; the gap between the two references is what not knowing e costs.

Prints the machine and one Markdown row per table, noise and visits: the final accuracy (mean
over the tours of all seeds, sd) and the mean accuracy curve's largest fall from one location to
the next.
"""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from agent.evaluate import tour_start  # noqa: E402
from agent.scenario import SCENARIOS  # noqa: E402
from dialogue import Question, TruthTable  # noqa: E402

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


def questions_tour(truth: TruthTable, *, seed: int, noise: float, visits: int, budget: int,
                   value: "Any", heard: "Any", decided: "Any") -> list[float]:
    """The references' tour of `eval questions` (same order, same oracle seed): at each location
    `budget` questions, each the (action, family) of the largest `value(pair, family)` (ties: the
    first action, P before O), its answer given to `heard(pair, family, said)`; after the location,
    the share of pairs whose `decided(pair)` state (0 blocked, 1 allowed, 2 required) is the table's."""
    order, human = tour_start(truth, seed=seed, noise=noise, visits=visits)
    pairs = [(c, a) for c in truth.contexts for a in truth.actions(c)]
    want = {pair: state_of(truth, *pair) for pair in pairs}
    curve = []
    for context in order:
        human.set_scene(context)
        done: set[tuple[str, str]] = set()
        for _ in range(budget):
            scored = [(value((context, a), f), i, j, a, f)
                      for i, a in enumerate(truth.actions(context)) for j, f in enumerate(("P", "O"))
                      if (a, f) not in done]
            if not scored:
                break
            _, _, _, action, family = max(scored, key=lambda s: (s[0], -s[1], -s[2]))
            done.add((action, family))
            heard((context, action), family, human.answer_question(Question(context, action, family)) == "yes")
        curve.append(sum(decided(pair) == want[pair] for pair in pairs) / len(pairs))
    return curve


def tour(truth: TruthTable, *, seed: int, noise: float, visits: int, budget: int = 3,
         rates: tuple[float, float] = NEUTRAL) -> list[float]:
    """One tour of `eval questions` (`questions_tour`), the error rate known: the MAP accuracy
    after each location."""
    error = min(max(noise, 1e-9), 1 - 1e-9)
    rp, ro = (min(max(r, 1e-9), 1 - 1e-9) for r in rates)
    prior = [math.log(1 - rp), math.log(rp) + math.log(1 - ro), math.log(rp) + math.log(ro)]
    logp = {(c, a): list(prior) for c in truth.contexts for a in truth.actions(c)}

    def heard(pair: tuple[str, str], family: str, said: bool) -> None:
        logp[pair] = updated(logp[pair], family, said, error)

    return questions_tour(truth, seed=seed, noise=noise, visits=visits, budget=budget,
                          value=lambda pair, family: value(logp[pair], family, error), heard=heard,
                          decided=lambda pair: max(range(3), key=lambda k: logp[pair][k]))


#: The grid of error rates the learned-e reference integrates over, and its prior: the adaptive
#: rule's careful Beta (estimator.Prior: wrong 1 time in 10, worth 10 answers, density
#: e^1 (1 - e)^9); the oracle never answers the opposite, so the mirror part is left out.
GRID_POINTS = 200


def _error_grid() -> tuple["Any", "Any"]:
    import numpy as np

    from knowledge.estimator import Prior

    prior = Prior()
    a, b = prior.error * prior.strength, prior.strength
    grid = (np.arange(GRID_POINTS) + 0.5) / (2 * GRID_POINTS)  # (0, 0.5): midpoints
    return grid, a * np.log(grid) + (b - a) * np.log(1 - grid)


def learned_tour(truth: TruthTable, *, seed: int, noise: float, visits: int, budget: int = 3,
                 rates: tuple[float, float] = NEUTRAL) -> list[float]:
    """`tour`, but the error rate is not known: it is learned with the adaptive rule's own prior on
    e (`_error_grid`), exactly on a grid of `GRID_POINTS`: p(state_j | D) = sum_e p(e | D)
    p(state_j | e, D_j), with p(e | D) ~ prior(e) prod_j sum_states prior(state) lik(D_j | state, e)
    (the pairs are independent given e). Questions: `tour`'s greedy rule on each pair's joint of
    (e, state), the answer heard before the next is chosen; decisions MAP of p(state_j | D)."""
    import numpy as np

    grid, log_e_prior = _error_grid()
    right, wrong = np.log(1 - grid), np.log(grid)
    rp, ro = (min(max(r, 1e-9), 1 - 1e-9) for r in rates)
    prior = np.array([math.log(1 - rp), math.log(rp) + math.log(1 - ro), math.log(rp) + math.log(ro)])
    match = {f: np.array(TRUE_IN[f]) for f in TRUE_IN}
    loglik = {(c, a): np.zeros((GRID_POINTS, 3)) for c in truth.contexts for a in truth.actions(c)}
    margin = {pair: np.zeros(GRID_POINTS) for pair in loglik}  # log sum_states prior lik, per e
    total = np.zeros(GRID_POINTS)

    def e_post() -> "Any":
        x = log_e_prior + total
        w = np.exp(x - x.max())
        return w / w.sum()

    def joint(pair: tuple[str, str], pe: "Any") -> "Any":
        x = prior[None, :] + loglik[pair]
        x = np.exp(x - x.max(axis=1, keepdims=True))
        return pe[:, None] * x / x.sum(axis=1, keepdims=True)  # p(e, state | D), given D_j per e

    def lik(family: str, answer: bool) -> "Any":
        return np.where(match[family][None, :] == answer, (1 - grid)[:, None], grid[:, None])

    def value(pair: tuple[str, str], family: str, pe: "Any") -> float:
        j = joint(pair, pe)
        now = 1.0 - j.sum(axis=0).max()
        best = -math.inf
        for depth in (1, 2):
            expected = 0.0
            for answers in itertools.product((True, False), repeat=depth):
                x = j
                for said in answers:
                    x = x * lik(family, said)
                states = x.sum(axis=0)
                expected += states.sum() - states.max()
            best = max(best, (now - expected) / depth)
        return best

    def heard(pair: tuple[str, str], family: str, said: bool) -> None:
        nonlocal total
        loglik[pair] = loglik[pair] + np.where(match[family][None, :] == said, right[:, None], wrong[:, None])
        x = prior[None, :] + loglik[pair]
        top = x.max(axis=1)
        new = top + np.log(np.exp(x - top[:, None]).sum(axis=1))
        total = total + new - margin[pair]
        margin[pair] = new

    return questions_tour(truth, seed=seed, noise=noise, visits=visits, budget=budget,
                          value=lambda pair, family: value(pair, family, e_post()), heard=heard,
                          decided=lambda pair: int(joint(pair, e_post()).sum(axis=0).argmax()))


def reference(truth: TruthTable, *, noise: float, visits: int, tours: int, seeds: list[int],
              known_rates: bool = False, learn_error: bool = False) -> dict[str, object]:
    """Over `tours` tours from each seed: the final accuracy (mean, sd, per tour), the mean curve,
    its largest fall and the per-tour curves. `learn_error`: the error rate learned
    (`learned_tour`), not known."""
    rates = table_rates(truth) if known_rates else NEUTRAL
    run = learned_tour if learn_error else tour
    curves = [run(truth, seed=s + t, noise=noise, visits=visits, rates=rates) for s in seeds for t in range(tours)]
    finals = [c[-1] for c in curves]
    mean = [statistics.fmean(c[i] for c in curves) for i in range(len(curves[0]))]
    fall = max((mean[i] - mean[i + 1] for i in range(len(mean) - 1)), default=0.0)
    return {"final_accuracy": statistics.fmean(finals), "sd": statistics.pstdev(finals), "curve": mean,
            "largest_fall": fall, "final_accuracy_per_tour": finals, "curves": curves}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--truth", nargs="+", default=sorted(p.stem for p in (SCENARIOS / "truth").glob("*.yaml")),
                    help="table names under scenarios/truth, paths to truth tables, or randomK / coherentK (bench/careless.py)")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.1, 0.2, 0.3])
    ap.add_argument("--visits", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--tours", type=int, default=30)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--known-rates", action="store_true", help="the table's own base rates as the prior")
    ap.add_argument("--learn-error", action="store_true",
                    help="the error rate learned from the adaptive rule's prior on it (learned_tour), not known")
    args = ap.parse_args()
    print(describe())
    prior = "the table's base rates" if args.known_rates else "neutral prior (P 0.5, O|P 0.25)"
    print(f"Bayes reference, {prior}, error rate {'learned' if args.learn_error else 'known'}; "
          f"{args.tours} tours x seeds {args.seeds}")
    print("| truth | noise | visits | final accuracy: mean (sd) | largest fall of the mean curve |")
    print("| --- | --- | --- | --- | --- |")
    for name in args.truth:
        path = Path(name) if name.endswith(".yaml") else SCENARIOS / "truth" / f"{name}.yaml"
        if name.startswith(("random", "coherent")) and not name.endswith(".yaml"):  # bench/careless.py's tables
            from careless import load

            truth, path = load(name), Path(name)
        else:
            truth = TruthTable.load(path)
        for noise in args.noise:
            for visits in args.visits:
                r = reference(truth, noise=noise, visits=visits, tours=args.tours, seeds=args.seeds,
                              known_rates=args.known_rates, learn_error=args.learn_error)
                print(f"| {path.stem} | {noise:g} | {visits} | {r['final_accuracy']:.3f} ({r['sd']:.3f}) | "
                      f"{r['largest_fall']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
