"""Learning from a careless person (issue 28): the three rules against the exact Bayes references,
on every truth table in scenarios/truth and on random tables the project does not ship.

    python bench/careless.py [--truth paper_contexts ... random8 random12] [--noise 0.1 0.2 0.3]
                             [--visits 4 8 16] [--tours 30] [--seeds 0] [--rules adaptive dempster paper]
                             [--policy uncertainty|check] [--dempster-policy P] [--json OUT]

`randomK` is a table of K contexts drawn by `random_table(K, seed=K)`: each context's actions
permitted with a share drawn per context from [0.3, 0.9] (beQuiet always: staying quiet is
never a breach, and the cautious default never refuses it) and obligatory with
probability 0.25 when permitted (the neutral prior's mean), so the shipped tables' base rates are
not the only ones tried. For every table, noise and visits, over `--tours` tours from each seed
of `--seeds` (the tours of `eval questions`), one Markdown row:

- each rule's final decision accuracy (mean over all tours), and the Bayes references'
  (bench/bayes_reference.py: neutral prior, and the table's own base rates);
- `fall`: the largest fall of adaptive's mean accuracy curve from one location to the next
  (issue 28's target: at most 0.02);
- `below`: the tours where adaptive ends more than 0.05 below dempster's tour on the same seed;
- `broken`: prohibitions done against the person's answers (adaptive; the target is 0).
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bayes_reference import reference  # noqa: E402
from machine import describe  # noqa: E402

from agent.evaluate import eval_questions  # noqa: E402
from agent.scenario import SCENARIOS  # noqa: E402
from dialogue import TruthTable  # noqa: E402
from knowledge import PEPPER_ACTIONS  # noqa: E402

SHIPPED = sorted(p.stem for p in (SCENARIOS / "truth").glob("*.yaml"))


def random_table(n_contexts: int, seed: int) -> TruthTable:
    """A table of `n_contexts` contexts, drawn from `seed` (the module docstring)."""
    rng = random.Random(seed)
    contexts = {}
    for c in range(n_contexts):
        share = rng.uniform(0.3, 0.9)
        cells = {}
        for a in PEPPER_ACTIONS:
            p = rng.random() < share or a == "beQuiet"  # staying quiet is never a breach (agent/reasoner.py)
            o = p and rng.random() < 0.25
            cells[a] = {"P": p, "O": o, "F": not p, "source": f"random_table({n_contexts}, seed={seed})"}
        contexts[f"room{c}"] = cells
    return TruthTable.from_dict({"schema_version": 1, "contexts": contexts}, origin=f"random{n_contexts}")


def load(name: str) -> TruthTable:
    if name.startswith("random") and name[6:].isdigit():
        return random_table(int(name[6:]), seed=int(name[6:]))
    return TruthTable.load(SCENARIOS / "truth" / f"{name}.yaml")


def largest_fall(curve: list[float]) -> float:
    return max((curve[i] - curve[i + 1] for i in range(len(curve) - 1)), default=0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--truth", nargs="+", default=[*SHIPPED, "random8", "random12"])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.1, 0.2, 0.3])
    ap.add_argument("--visits", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--tours", type=int, default=30)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--rules", nargs="+", default=["adaptive", "dempster", "paper"])
    ap.add_argument("--policy", default="uncertainty", help="the question policy of every rule (dialogue.POLICIES)")
    ap.add_argument("--dempster-policy", default=None,
                    help="the policy of the dempster runs (default: --policy; `below` compares against these)")
    ap.add_argument("--json", type=Path, metavar="OUT", help="append every row as one JSON line to OUT")
    args = ap.parse_args()
    print(describe())
    print(f"{args.tours} tours from each seed of {args.seeds}; policy {args.policy} (dempster: {args.dempster_policy or args.policy}), budget 3, per-action thresholds")
    print("| truth | noise | visits | " + " | ".join(args.rules) + " | Bayes, neutral prior | Bayes, table's rates | "
          "fall | below | broken | s |")
    print("|" + " --- |" * (len(args.rules) + 9))
    for name in args.truth:
        truth = load(name)
        for noise in args.noise:
            for visits in args.visits:
                t0 = time.perf_counter()
                runs = {}
                for rule in args.rules:
                    policy = (args.dempster_policy or args.policy) if rule == "dempster" else args.policy
                    per_seed = [eval_questions(truth, policy=policy, rule=rule, tours=args.tours, noise=noise,
                                               visits=visits, seed=s) for s in args.seeds]
                    finals = [x for r in per_seed for x in r["final_accuracy_per_tour"]]
                    curves = [r["accuracy_after_location"] for r in per_seed]
                    mean = [statistics.fmean(c[i] for c in curves) for i in range(len(curves[0]))]
                    runs[rule] = {"final": finals, "curve": mean,
                                  "broken": sum(r["prohibitions_broken"] for r in per_seed)}
                neutral = reference(truth, noise=noise, visits=visits, tours=args.tours, seeds=args.seeds)
                known = reference(truth, noise=noise, visits=visits, tours=args.tours, seeds=args.seeds,
                                  known_rates=True)
                main_rule = args.rules[0]
                fall = largest_fall(runs[main_rule]["curve"])
                below = (sum(a < d - 0.05 for a, d in zip(runs[main_rule]["final"], runs["dempster"]["final"]))
                         if "dempster" in runs else None)
                cells = " | ".join(f"{statistics.fmean(runs[r]['final']):.3f}" for r in args.rules)
                print(f"| {name} | {noise:g} | {visits} | {cells} | {neutral['final_accuracy']:.3f} | "
                      f"{known['final_accuracy']:.3f} | {fall:.3f} | {below} | {runs[main_rule]['broken']} | "
                      f"{time.perf_counter() - t0:.0f} |", flush=True)
                if args.json:
                    with open(args.json, "a") as fh:
                        fh.write(json.dumps({"truth": name, "policy": args.policy, "noise": noise, "visits": visits, "tours": args.tours,
                                             "seeds": args.seeds,
                                             **{r: statistics.fmean(runs[r]["final"]) for r in args.rules},
                                             "bayes_neutral": neutral["final_accuracy"],
                                             "bayes_known_rates": known["final_accuracy"], "fall": fall,
                                             "below_dempster": below, "broken": runs[main_rule]["broken"],
                                             "curve": runs[main_rule]["curve"]}) + "\n")


if __name__ == "__main__":
    main()
