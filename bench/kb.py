"""Benchmark the knowledge base: big save/load, interval query latency, answer + atomic save.

    python bench/kb.py [--contexts 10000] [--answers 5]

Targets (issue 2): a KB of 10,000 contexts x 6 actions x 5 answers saves and loads in under 2 s
each; `interval` median under 20 us; one answer plus an atomic save of a 100-context KB under 20 ms.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402


def build(n_contexts: int, n_answers: int, seed: int = 0) -> NormKB:
    rng = random.Random(seed)
    kb = NormKB()
    for c in range(n_contexts):
        for a in PEPPER_ACTIONS:
            for k in range(n_answers):
                kb.add_answer(f"ctx{c}", a, rng.choice("PPPOF"), rng.random() < 0.7,
                              location=f"ctx{c}-{k}", evidence_id=f"e{c}-{a}-{k}",
                              time=f"2026-01-01T00:00:{k:02d}.000000+00:00")
    return kb


def timed(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--contexts", type=int, default=10_000)
    ap.add_argument("--answers", type=int, default=5)
    args = ap.parse_args()
    print(describe())
    tmp = Path(tempfile.mkdtemp())
    t0 = time.perf_counter()
    big = build(args.contexts, args.answers)
    print(f"built KB: {args.contexts} contexts x 6 actions x {args.answers} answers = {len(big)} evidence "
          f"records in {time.perf_counter() - t0:.2f} s")
    path = tmp / "big.yaml"
    save_s = timed(lambda: big.save(path))
    load_s = timed(lambda: NormKB.load(path))
    print(f"save: {save_s:.2f} s  (target < 2 s)   file {path.stat().st_size / 1e6:.1f} MB")
    print(f"load: {load_s:.2f} s  (target < 2 s)")

    rng = random.Random(1)
    queries = [(f"ctx{rng.randrange(args.contexts)}", rng.choice(PEPPER_ACTIONS), rng.choice("POF"))
               for _ in range(20_000)]
    samples = []
    for c, a, op in queries:
        t0 = time.perf_counter_ns()
        big.read.interval(c, a, op)
        samples.append(time.perf_counter_ns() - t0)
    print(f"interval query: median {statistics.median(samples) / 1000:.1f} us, "
          f"p99 {sorted(samples)[int(0.99 * len(samples))] / 1000:.1f} us  (target median < 20 us)")

    small = build(100, args.answers)
    spath = tmp / "small.yaml"
    small.save(spath)
    lat = []
    for i in range(50):
        t0 = time.perf_counter()
        small.add_answer("ctx7", "walk", "P", i % 2 == 0, location="bench")
        small.save(spath)
        lat.append(time.perf_counter() - t0)
    print(f"one answer + atomic save, 100-context KB ({len(small)} records): median "
          f"{statistics.median(lat) * 1000:.1f} ms, max {max(lat) * 1000:.1f} ms  (target < 20 ms)")


if __name__ == "__main__":
    main()
