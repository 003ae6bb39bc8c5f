"""Benchmark the action reasoner: six decisions for a 100-context KB (target: within 50 us).

    python bench/reasoner.py [--contexts 100]

Beliefs measured: a confirmed label (the usual case after the human's answer), a perception
mixture of two contexts plus unknown mass, and a flat belief over every context (worst case).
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

from agent.reasoner import decide  # noqa: E402
from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--contexts", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=20_000)
    args = ap.parse_args()
    print(describe())
    rng = random.Random(0)
    kb = NormKB()
    for c in range(args.contexts):
        for a in PEPPER_ACTIONS:
            for _ in range(3):
                kb.add_answer(f"ctx{c}", a, rng.choice("POF"), rng.random() < 0.6, evidence_id=None)
    beliefs = {
        "confirmed label": {"ctx42": 1.0},
        "mixture of 2 + unknown": {"ctx42": 0.6, "ctx7": 0.3, "unknown": 0.1},
        "flat over 10 contexts": {f"ctx{c}": 0.1 for c in range(10)},
    }
    for name, belief in beliefs.items():
        samples = []
        for _ in range(args.repeat ):
            t0 = time.perf_counter_ns()
            decide(kb, belief)
            samples.append(time.perf_counter_ns() - t0)
        print(f"six decisions, {name}: median {statistics.median(samples) / 1000:.1f} us, "
              f"p99 {sorted(samples)[int(0.99 * len(samples))] / 1000:.1f} us  (target 50 us)")


if __name__ == "__main__":
    main()
