"""Learning from a careless person (issue 28): the three rules against the exact Bayes references,
on every truth table in scenarios/truth and on random tables the project does not ship.

    python bench/careless.py [--truth paper_contexts ... random8 random12] [--noise 0.1 0.2 0.3]
                             [--visits 4 8 16] [--tours 30] [--seeds 0] [--rules adaptive dempster paper]
                             [--policy uncertainty|check] [--dempster-policy P] [--json OUT] [--trace]

`randomK` is a table of K contexts drawn by `random_table(K, seed=K)`: each context's actions
permitted with a share drawn per context from [0.3, 0.9] (beQuiet always: staying quiet is
never a breach, and the cautious default never refuses it) and obligatory with
probability 0.25 when permitted (the neutral prior's mean), so the shipped tables' base rates are
not the only ones tried. For every table, noise and visits, over `--tours` tours from each seed
of `--seeds` (the tours of `eval questions`: seed s runs tours s, s + 1, ..., so seeds closer
than `--tours` share tours; `--seeds 0 1000 2000` are three seeds' worth), one Markdown row:

- each rule's final decision accuracy (mean over all tours), and the Bayes references'
  (bench/bayes_reference.py: neutral prior, and the table's own base rates, the error rate known;
  `e learned`: neutral prior, the error rate learned from the adaptive rule's own prior on it,
  exactly on a grid, what a learner in the robot's place could reach);
- `fall (se)`: the largest fall of adaptive's mean accuracy curve from one location to the next
  (issue 28's target: at most 0.02), with its standard error by the bootstrap over the tours
  (`bootstrap_fall`);
- the controls: `dempster fall`, dempster's own mean curve's largest fall, and `Bayes fall`, the
  neutral-prior reference's (with its bootstrap se), on the same tours: where the exact
  posterior with the error rate known falls as far, the fall is the sample's, not the rule's;
- `below`: the tours where adaptive ends more than 0.05 below dempster's tour on the same seed;
  `Bayes below`: the same for the neutral-prior reference against dempster;
- `broken`: prohibitions done against the person's answers (adaptive; the target is 0);
- `ceiling`: the share of the table's cells the reasoner decides as the table says when told the
  whole table with certainty (`ceiling`): no rule can pass it, while the references score each
  pair alone. The random tables break the reasoner's rule 6 (one speech mode at a time: a
  required beQuiet forbids talking), random8 in 7 of 48 cells (ceiling 0.854); `coherentK`
  (`coherent_table`) is `randomK` with rule 6 applied, ceiling 1.

`--trace` prints, instead of the table, where adaptive's mean curve falls most and by what
(bench/careless_trace.py).
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bayes_reference import reference  # noqa: E402
from careless_trace import bootstrap_fall, largest_fall, trace, traced_tour  # noqa: E402
from machine import describe  # noqa: E402

from agent.evaluate import run_tour  # noqa: E402
from agent.reasoner import decide, truth_status  # noqa: E402
from agent.scenario import SCENARIOS  # noqa: E402
from agent.thresholds import default_thresholds  # noqa: E402
from dialogue import TruthTable  # noqa: E402
from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402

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


#: Rule 6 of the reasoner (agent/reasoner.py `_exclusive`): one speech mode at a time, the
#: quietest required one wins and the modes it excludes are blocked.
SPEECH = ("talkLoudly", "talkQuietly", "beQuiet")  # loudest first, as agent.reasoner.SPEECH
EXCLUDES = {"beQuiet": ("talkLoudly", "talkQuietly"), "talkQuietly": ("talkLoudly",),
            "talkLoudly": ("talkQuietly", "beQuiet")}


def coherent_table(n_contexts: int, seed: int) -> TruthTable:
    """`random_table(n_contexts, seed)` made coherent with the reasoner's rule 6 (`EXCLUDES`):
    where a speech mode is required, the quietest required one is kept and the modes it excludes
    are forbidden (a place where one must be quiet forbids talking). beQuiet stays permitted, as
    in `random_table` (staying quiet is never a breach: the reasoner never refuses it), so a
    required talkLoudly, which would forbid it, is only permitted. The random tables break rule 6
    (random8: 7 of its 48 cells can be decided as the table says by no rule, `ceiling`)."""
    base = random_table(n_contexts, seed)
    contexts = {}
    for c in base.contexts:
        cells = {a: {"P": base.answer(c, a, "P"), "O": base.answer(c, a, "O")} for a in base.actions(c)}
        cells["talkLoudly"]["O"] = False
        required = [a for a in reversed(SPEECH) if cells[a]["O"]]  # quietest first
        if required:
            for other in EXCLUDES[required[0]]:
                cells[other] = {"P": False, "O": False}
        contexts[c] = {a: {**x, "F": not x["P"], "source": f"coherent_table({n_contexts}, seed={seed})"}
                       for a, x in cells.items()}
    return TruthTable.from_dict({"schema_version": 1, "contexts": contexts}, origin=f"coherent{n_contexts}")


def ceiling(truth: TruthTable) -> float:
    """The share of the table's cells that the reasoner decides as the table says when it is told
    the whole table with certainty (every P and O answer at reliability 1): what any rule can
    reach; below 1 where the table breaks the reasoner's rules (rule 6, `coherent_table`)."""
    kb = NormKB("dempster")
    for c in truth.contexts:
        kb.add_context(c)
        for a in truth.actions(c):
            for op in ("P", "O"):
                kb.add_answer(c, a, op, truth.answer(c, a, op), source="table", reliability=1.0)
    right = total = 0
    for c in truth.contexts:
        d = decide(kb, {c: 1.0}, default="cautious", thresholds=default_thresholds())
        for a in truth.actions(c):
            right += d[a].status is truth_status(truth.answer(c, a, "P"), truth.answer(c, a, "O"))
            total += 1
    return right / total


def load(name: str) -> TruthTable:
    """A table by name: under scenarios/truth, `randomK` (`random_table`) or `coherentK` (`coherent_table`)."""
    if name.startswith("random") and name[6:].isdigit():
        return random_table(int(name[6:]), seed=int(name[6:]))
    if name.startswith("coherent") and name[8:].isdigit():
        return coherent_table(int(name[8:]), seed=int(name[8:]))
    return TruthTable.load(SCENARIOS / "truth" / f"{name}.yaml")


def _runs(truth: TruthTable, rule: str, policy: str, *, noise: float, visits: int, tours: int,
          seeds: list[int]) -> dict[str, Any]:
    """`tours` tours from each seed (eval questions' tours, agent/evaluate.py run_tour): the
    per-tour curves, final accuracies, the mean curve and the prohibitions broken."""
    per = [run_tour(truth, policy, seed=s + t, noise=noise, visits=visits, budget=3, rule=rule)
           for s in seeds for t in range(tours)]
    curves = [r["accuracy"] for r in per]
    return {"curves": curves, "final": [c[-1] for c in curves],
            "curve": [statistics.fmean(c[i] for c in curves) for i in range(len(curves[0]))],
            "broken": sum(r["prohibitions_broken"] for r in per)}


def below(xs: list[float], ys: list[float], margin: float = 0.05) -> int:
    """Tours (paired by seed) where `xs` ends more than `margin` below `ys`."""
    return sum(x < y - margin for x, y in zip(xs, ys))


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
    ap.add_argument("--trace", action="store_true",
                    help="instead of the table: where adaptive's mean curve falls most, and by what (per tour)")
    ap.add_argument("--map", action="store_true",
                    help="one more column: the first rule's KBs decided by the MAP of their own pair posterior "
                         "(traced tours, a second run of that rule)")
    ap.add_argument("--json", type=Path, metavar="OUT", help="append every row as one JSON line to OUT")
    args = ap.parse_args()
    print(describe())
    print(f"{args.tours} tours from each seed of {args.seeds}; policy {args.policy} (dempster: {args.dempster_policy or args.policy}), budget 3, per-action thresholds")
    if args.trace:
        for name in args.truth:
            for noise in args.noise:
                for visits in args.visits:
                    trace(load(name), name, noise=noise, visits=visits, tours=args.tours, seeds=args.seeds,
                          policy=args.policy)
        return
    print("| truth | noise | visits | " + " | ".join(args.rules) + " | Bayes, neutral prior | Bayes, table's rates | "
          "Bayes, e learned | " + ("MAP of its posterior | " if args.map else "")
          + "fall (se) | dempster fall | Bayes fall | below | Bayes below | broken | ceiling | s |")
    print("|" + " --- |" * (len(args.rules) + 14 + args.map))
    for name in args.truth:
        truth = load(name)
        top = ceiling(truth)
        for noise in args.noise:
            for visits in args.visits:
                t0 = time.perf_counter()
                runs = {}
                for rule in args.rules:
                    policy = (args.dempster_policy or args.policy) if rule == "dempster" else args.policy
                    runs[rule] = _runs(truth, rule, policy, noise=noise, visits=visits, tours=args.tours,
                                       seeds=args.seeds)
                neutral = reference(truth, noise=noise, visits=visits, tours=args.tours, seeds=args.seeds)
                known = reference(truth, noise=noise, visits=visits, tours=args.tours, seeds=args.seeds,
                                  known_rates=True)
                learned = reference(truth, noise=noise, visits=visits, tours=args.tours, seeds=args.seeds,
                                    learn_error=True)
                main_rule = args.rules[0]
                map_final = None
                if args.map:  # the same tours again, traced: each KB decided by its posterior's MAP
                    map_final = statistics.fmean(
                        traced_tour(truth, rule=main_rule, seed=s + i, noise=noise, visits=visits,
                                    policy=args.policy)[-1]["map"] for s in args.seeds for i in range(args.tours))
                spread = bootstrap_fall(runs[main_rule]["curves"])
                fall = spread["fall"]
                dem = runs.get("dempster")
                dem_fall = largest_fall(dem["curve"]) if dem else None
                ref_spread = bootstrap_fall(neutral["curves"])
                worse = below(runs[main_rule]["final"], dem["final"]) if dem else None
                ref_worse = below(neutral["final_accuracy_per_tour"], dem["final"]) if dem else None
                cells = " | ".join(f"{statistics.fmean(runs[r]['final']):.3f}" for r in args.rules)
                print(f"| {name} | {noise:g} | {visits} | {cells} | {neutral['final_accuracy']:.3f} | "
                      f"{known['final_accuracy']:.3f} | {learned['final_accuracy']:.3f} | "
                      + (f"{map_final:.3f} | " if map_final is not None else "") +
                      f"{fall:.3f} ({spread['fall_se']:.3f}) | "
                      f"{'-' if dem_fall is None else f'{dem_fall:.3f}'} | {ref_spread['fall']:.3f} "
                      f"({ref_spread['fall_se']:.3f}) | {worse} | {ref_worse} | {runs[main_rule]['broken']} | "
                      f"{top:.3f} | {time.perf_counter() - t0:.0f} |", flush=True)
                if args.json:
                    with open(args.json, "a") as fh:
                        fh.write(json.dumps({"truth": name, "policy": args.policy, "noise": noise, "visits": visits, "tours": args.tours,
                                             "seeds": args.seeds,
                                             **{r: statistics.fmean(runs[r]["final"]) for r in args.rules},
                                             "bayes_neutral": neutral["final_accuracy"],
                                             "bayes_known_rates": known["final_accuracy"],
                                             "bayes_learned_error": learned["final_accuracy"],
                                             "map_of_its_posterior": map_final, "fall": fall,
                                             "fall_se": spread["fall_se"], "dempster_fall": dem_fall,
                                             "bayes_fall": ref_spread["fall"], "bayes_fall_se": ref_spread["fall_se"],
                                             "below_dempster": worse, "bayes_below_dempster": ref_worse,
                                             "broken": runs[main_rule]["broken"], "ceiling": top,
                                             "curve": runs[main_rule]["curve"],
                                             "final_per_tour": {r: runs[r]["final"] for r in args.rules},
                                             "bayes_neutral_per_tour": neutral["final_accuracy_per_tour"],
                                             "bayes_learned_error_per_tour": learned["final_accuracy_per_tour"]})
                             + "\n")


if __name__ == "__main__":
    main()
