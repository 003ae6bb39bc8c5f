"""Learning norms from fallible answers (issue 9): what `normbot eval questions` measures, on every
truth table, for the default rule and policy against the alternatives.

    python bench/fallible.py [--tours 30] [--seeds 0] [--visits 4 8 16] [--noise 0.1 0]
                             [--runs adaptive/uncertainty dempster/uncertainty paper/uncertainty paper/random
                                     '{"name": "adaptive", "base_rate": false}/uncertainty']

Prints one Markdown row per truth table, noise, visits and rule/policy: the final decision
accuracy (mean over the tours, sd, lowest tour), the median questions to all-correct decisions
(and the share of tours reaching it), the prohibitions told "no" / then done anyway against the
person's answers (issue 21: the target is 0) / turned by the person's own later answers, and the
machine. The reasoner and the policy use the per-action thresholds of agent/thresholds.yaml. Targets (issue 9), defaults, --tours 30:
at noise 0.1, final accuracy >= 0.87 at 4 visits per context, >= 0.95 at 8, >= 0.985 at 16; at
noise 0, all-correct in every tour with no more questions than before (paper_contexts median 51).

    python bench/fallible.py --two-sources 0.05 0.3 [--visits 4 8]
    python bench/fallible.py --two-sources 0 1 --tours 100 --runs adaptive/uncertainty   # a liar
    python bench/fallible.py --two-sources 0 1 --truth random8 random12 --seeds 0 1000 --why

Two people take turns (one location each), wrong 5% and 30% of the time (or never and always:
a liar): the adaptive rule against the fixed-reliability dempster rule, each person's estimated
error rate, and in how many tours the second ends up trusted over the first. `randomK` is
bench/careless.py's seeded random table of K contexts. `--why`: for every tour where the second
is trusted over the first, the pairs both answered, each one's answers, and the log posterior
of the fits that trust one or the other (EM started from each; issue 28, item 4).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from agent.evaluate import eval_questions  # noqa: E402
from agent.scenario import SCENARIOS  # noqa: E402
from dialogue import TruthTable  # noqa: E402

TABLES = sorted(p.stem for p in (SCENARIOS / "truth").glob("*.yaml"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tours", type=int, default=30)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="first seed of each set of tours")
    ap.add_argument("--truth", nargs="+", default=TABLES)
    ap.add_argument("--visits", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.1, 0.0])
    ap.add_argument("--runs", nargs="+", default=["adaptive/uncertainty"], metavar="RULE/POLICY")
    args = ap.parse_args()
    print(describe())
    print("| truth | noise | visits | rule / policy | seed | final accuracy: mean (sd, lowest) | "
          "questions to all-correct: median (tours reaching) | prohibitions told no / broken / turned | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in args.truth:
        truth = TruthTable.load(SCENARIOS / "truth" / f"{name}.yaml")
        for noise in args.noise:
            for visits in args.visits:
                for run in args.runs:
                    rule, policy = run.rsplit("/", 1)
                    spec = json.loads(rule) if rule.startswith("{") else rule  # e.g. {"name": "adaptive", "base_rate": false}
                    for seed in args.seeds:
                        t0 = time.perf_counter()
                        r = eval_questions(truth, policy=policy, rule=spec, tours=args.tours, noise=noise,
                                           visits=visits, seed=seed)
                        s, q = r["final_accuracy_spread"], r["questions_to_all_correct"]
                        reach = "never" if q["median"] is None else f"{q['median']:g} ({q['reached']:.0%})"
                        told = (f"{r['prohibitions_told_no']} / {r['prohibitions_broken']} / "
                                f"{r['prohibitions_turned']}")
                        print(f"| {name} | {noise:g} | {visits} | {rule} / {policy} | {seed} | {s['mean']:.3f} "
                              f"({s['sd']:.3f}, {s['min']:.3f}) | {reach} | {told} | {time.perf_counter() - t0:.0f} |",
                              flush=True)


def two_sources(truth: TruthTable, rule: object, *, errors: tuple[float, float], tours: int, visits: int,
                seed: int, why: bool = False) -> list[tuple[float, list[float]]]:
    """Tours where two people take turns (one location each): per tour, the final decision
    accuracy and each person's estimated error rate (`why`: print the tours the second wins)."""
    import random

    from agent.evaluate import score_decisions
    from agent.thresholds import default_thresholds
    from dialogue import OracleChannel, ask_norms, make_policy
    from knowledge import NormKB

    out = []
    for t in range(tours):
        rng = random.Random(seed + t)
        order = [c for c in truth.contexts for _ in range(visits)]
        rng.shuffle(order)
        kb = NormKB(rule)
        policy = make_policy("uncertainty", thresholds=default_thresholds().policy_thresholds())
        people = [(f"person{i}", OracleChannel(truth, error_rate=e, seed=seed + t + 7919 * (i + 1)))
                  for i, e in enumerate(errors)]
        for k, context in enumerate(order):
            name, human = people[k % 2]
            human.set_scene(context)
            kb.add_context(context)
            policy.source = name  # the one who answers here
            ask_norms(human, kb, context, policy, budget=3, location=f"{context}-{k}", source=name)
        est = kb.read.estimates()
        out.append((score_decisions(kb, truth, "cautious")[0], [est.error(name) for name, _ in people]))
        if why and est.error("person1") < est.error("person0"):
            explain(kb, t, out[-1][0])
    return out


def explain(kb: object, tour: int, accuracy: float) -> None:
    """Why the second person is trusted in this tour: the pairs both answered (each one's
    answers: P+ is "yes, permitted", O- "no, not obligatory"), the answers that contradict the
    same person's other answers on a pair, and EM from a start that trusts each person."""
    from knowledge.estimator import _em
    from knowledge.problem import Problem

    tally = kb.read.tally()  # type: ignore[attr-defined]
    prior = kb.rule.prior  # type: ignore[attr-defined]
    sources = sorted(tally.claims)
    pairs = sorted(p for p, c in tally.pairs.items() if c)
    said: dict = {}
    for pair in pairs:
        for (op, answer, source, _own), n in sorted(tally.pairs[pair].items(), key=str):
            said.setdefault(pair, {}).setdefault(source, []).append(f"{op}{'+' if answer else '-'}" + (f"x{n}" if n > 1 else ""))
    shared = [p for p in pairs if len(said[p]) == 2]
    own = {s: sum(1 for p in pairs if {w[:2] for w in said[p].get(s, [])} & {"P-", "F+"}
                  and {w[:2] for w in said[p].get(s, [])} & {"O+", "P+", "F-"}) for s in sources}
    problem = Problem(tally, sources, pairs)
    est = kb.read.estimates()  # type: ignore[attr-defined]
    print(f"  tour {tour}: accuracy {accuracy:.3f}, kept fit: " + ", ".join(f"{s} {est.error(s):.3f}" for s in sources)
          + f", log posterior {est.log_posterior:.2f}; {len(shared)} pairs both answered; "
          f"pairs where one person contradicts themself: {own}")
    for trusted in sources:
        start = {s: (prior.error if s == trusted else 0.45) for s in sources}
        err, rp, ro, _pi, logpost, it, _w = _em(problem, sources, prior, start, 200, 1e-7)
        print(f"    EM trusting {trusted} first: " + ", ".join(f"{s} {e:.3f}" for s, e in err.items())
              + f", rho_P {rp:.2f}, rho_O {ro:.2f}, log posterior {logpost:.2f} ({it} iterations)")
    print("    both answered: " + "; ".join(f"{c}.{a}: " + " | ".join(f"{s}: {','.join(w)}" for s, w in sorted(said[(c, a)].items()))
                                    for c, a in shared))


def main_two_sources(args: argparse.Namespace) -> None:
    import statistics

    print(describe())
    print(f"two people take turns, wrong {args.two_sources[0]:g} and {args.two_sources[1]:g} of the time; "
          f"{args.tours} tours, seed {args.seeds[0]}")
    from careless import load  # the shipped tables and the seeded random ones (randomK)

    print("| truth | visits | rule | seed | final accuracy: mean (sd) | estimated error rates (mean over tours) | "
          "tours where the second is trusted over the first | lowest tour accuracy | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in args.truth:
        truth = load(name)
        for visits in args.visits:
            for run in args.runs:
                rule = run.rsplit("/", 1)[0]
                spec = json.loads(rule) if rule.startswith("{") else rule
                for seed in args.seeds:
                    t0 = time.perf_counter()
                    runs = two_sources(truth, spec, errors=tuple(args.two_sources), tours=args.tours, visits=visits,
                                       seed=seed, why=args.why)
                    accs = [a for a, _ in runs]
                    errs = " / ".join(f"{statistics.fmean(e[i] for _, e in runs):.3f}" for i in range(2))
                    flipped = sum(e[1] < e[0] for _, e in runs)
                    print(f"| {name} | {visits} | {rule} | {seed} | {statistics.fmean(accs):.3f} "
                          f"({statistics.pstdev(accs):.3f}) | {errs} | {flipped} of {len(runs)} | {min(accs):.3f} | "
                          f"{time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    if "--two-sources" in sys.argv:
        ap = argparse.ArgumentParser()
        ap.add_argument("--two-sources", type=float, nargs=2, required=True, metavar=("E1", "E2"))
        ap.add_argument("--tours", type=int, default=30)
        ap.add_argument("--seeds", type=int, nargs="+", default=[0])
        ap.add_argument("--truth", nargs="+", default=TABLES)
        ap.add_argument("--visits", type=int, nargs="+", default=[4, 8])
        ap.add_argument("--runs", nargs="+", default=["adaptive/uncertainty", "dempster/uncertainty"])
        ap.add_argument("--why", action="store_true", help="explain every tour where the second is trusted")
        main_two_sources(ap.parse_args())
    else:
        main()
