"""What a new place's prior costs as the KB grows (knowledge/prior.py): its row, and an answer's decide.

    nice python bench/prior_cost.py [--contexts 16 160 1666]

A KB of N contexts (each with its 6 permission norms answered twice, the `paper` rule so the
build is fast), a new context begun with a first look over 5 of them. Per size: the prior row
computed afresh (after an answer, the KB's cache is cleared), and one answer in the new place
followed by the reasoner's decisions there (what the robot does per answer), median (and
minimum: on a shared machine the median catches other sessions' load) of 20; and
the first row of a fresh `Priors`, whose per-action checks (knowledge/prior_check.py) are all
computed then (at most `sample` known contexts, each against the others of the sample), and a row
after one known context's answers changed (that context's check redone).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from agent.reasoner import decide  # noqa: E402
from knowledge import NormKB  # noqa: E402
from knowledge.prior import Priors  # noqa: E402


def build(n: int) -> NormKB:
    kb = NormKB("paper")
    for i in range(n):
        for a in kb.read.actions:
            for _ in range(2):
                kb.add_answer(f"room{i}", a, "P", (i + len(a)) % 3 != 0, source="ann")
    return kb


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--contexts", type=int, nargs="+", default=[16, 160, 1666])
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    print(describe())
    print("| known contexts | answers | first row (every check) | row after a known context changed | prior row | "
          "prior row, checks off | "
          "one answer + decide (with prior) | one answer + decide (no prior) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for n in args.contexts:
        kb = build(n)
        plain = build(n)
        priors = Priors()
        priors.begin("nursery", {f"room{i}": 1.0 / (i + 1) for i in range(min(5, n))})
        kb.use_priors(priors)
        t0 = time.perf_counter()
        priors.row(kb.read, "nursery")
        first = time.perf_counter() - t0
        changed_t = []
        for k in range(5):
            kb.add_answer(f"room{n - 1 - k}", "walk", "P", k % 2 == 0, source="ann")
            t0 = time.perf_counter()
            priors.row(kb.read, "nursery")
            changed_t.append(time.perf_counter() - t0)
        off = Priors(checks=None)  # the same row without the per-action checks, on the same KB
        off.begin("nursery", priors.visual["nursery"])
        off.row(kb.read, "nursery")
        row_t, off_t, with_t, without_t = [], [], [], []
        for k in range(args.repeat):
            t0 = time.perf_counter()
            priors.row(kb.read, "nursery")
            row_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            off.row(kb.read, "nursery")
            off_t.append(time.perf_counter() - t0)
            for target, times in ((kb, with_t), (plain, without_t)):
                t0 = time.perf_counter()
                target.add_answer("nursery", target.read.actions[k % 6], "P", k % 2 == 0, source="ann")
                decide(target, {"nursery": 1.0})
                times.append(time.perf_counter() - t0)
        ms = lambda xs: f"{1000 * statistics.median(xs):.2f} ({1000 * min(xs):.2f}) ms"  # noqa: E731
        print(f"| {n} | {len(kb)} | {1000 * first:.2f} ms | {ms(changed_t)} | {ms(row_t)} | {ms(off_t)} | {ms(with_t)} | "
              f"{ms(without_t)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
