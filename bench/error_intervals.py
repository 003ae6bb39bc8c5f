"""Do the error rates' intervals say how unsure the estimates are? (issue 28, item 4)

    python bench/error_intervals.py [--seeds 10] [--answers 300]

Three people wrong 5%, 10% and 30% of the time each give `--answers` yes/no answers (a P or F
question and the O question about each norm they are asked), in two worlds (the world of
tests/test_knowledge_estimator.py: 80% of norms permitted, 15% of those obligatory):
`shared`, every person asked about the same answers/2 norms; `sparse`, each asked about
answers/2 norms drawn from 1,200 (200 contexts), so most answers are checked by no one else.
Prints, per world and person: how often the estimate is within 0.03 of the truth, and how often
the 95% interval covers the truth and how wide it is, for the interval that counts every answer
(`sources.error_interval`) and the one `kb show --sources` gives (`sources.error_intervals`,
Laplace's approximation of the EM's posterior).
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402
from knowledge.sources import error_interval, error_intervals  # noqa: E402

PEOPLE = {"careful": 0.05, "usual": 0.10, "careless": 0.30}


def tour(world: str, answers: int, seed: int) -> NormKB:
    rng = random.Random(seed)
    n_contexts = answers // 2 // len(PEPPER_ACTIONS) if world == "shared" else 200
    truth = {}
    for c in range(n_contexts):
        for a in PEPPER_ACTIONS:
            p = rng.random() < 0.8
            truth[(f"c{c}", a)] = (p, p and rng.random() < 0.15)
    pairs = sorted(truth)
    kb = NormKB("adaptive")
    asked = {name: pairs if world == "shared" else rng.sample(pairs, answers // 2) for name in PEOPLE}
    for name, error in PEOPLE.items():
        for c, a in asked[name]:
            p, o = truth[(c, a)]
            for op in (rng.choice(("P", "F")), "O"):
                right = {"P": p, "F": not p, "O": o}[op]
                kb.add_answer(c, a, op, (not right) if rng.random() < error else right, source=name)
    kb.refit()
    return kb


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--answers", type=int, default=300)
    args = ap.parse_args()
    print(describe())
    print(f"{args.answers} answers per person, seeds 0-{args.seeds - 1}")
    print("| world | person | error | estimate: mean (sd) | within 0.03 | count interval: covers (mean width) | "
          "kb show interval: covers (mean width) | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for world in ("shared", "sparse"):
        t0 = time.perf_counter()
        rows: dict[str, list[tuple[float, tuple[float, float], tuple[float, float]]]] = {p: [] for p in PEOPLE}
        for seed in range(args.seeds):
            kb = tour(world, args.answers, seed)
            spans = error_intervals(kb.read)
            for name, s in kb.read.sources().items():
                rows[name].append((s.error, error_interval(s, kb.read.estimates().prior.strength), spans[name]))
        took = time.perf_counter() - t0
        for name, error in PEOPLE.items():
            es = [e for e, _, _ in rows[name]]
            near = sum(abs(e - error) <= 0.03 for e in es)

            def cover(k: int) -> str:
                spans = [r[k] for r in rows[name]]
                n = sum(lo <= error <= hi for lo, hi in spans)
                return f"{n} of {len(spans)} ({statistics.fmean(hi - lo for lo, hi in spans):.3f})"

            print(f"| {world} | {name} | {error:g} | {statistics.fmean(es):.3f} ({statistics.pstdev(es):.3f}) | "
                  f"{near} of {len(es)} | {cover(1)} | {cover(2)} | {took:.0f} |", flush=True)


if __name__ == "__main__":
    main()
