"""What choosing the next question costs as the KB grows, under each combination rule.

    python bench/question_cost.py [--contexts 10 100 1000] [--rules adaptive dempster paper] [--repeat 5]

For each rule and size: a KB of `--contexts` contexts, three answered norms each (two people,
70 % yes), refit as at a place's end; then, `--repeat` times, the default question policy
(`uncertainty`) picks the next question in one context and the answer is added, as in a
session. Prints the median CPU time of one pick-and-answer.

Every rule holds the sources' estimates since the last refit (a place's end): a refitting rule
(`adaptive`, the default) weighs the policy's what-ifs with them, a folding rule (`paper`,
`dempster`) only reports them, and the policy reads them for the person's error rate. So the pick
costs the same at any size. (Until the round of 2026-12-24, a folding rule refitted them on
every reading after an answer, and its pick grew with the contexts: docs/BENCHMARKS.md.)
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

from dialogue.policies import make_policy  # noqa: E402
from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402


def build(rule: str, contexts: int, seed: int = 0) -> NormKB:
    rng = random.Random(seed)
    kb = NormKB(rule)
    for c in range(contexts):
        for action in PEPPER_ACTIONS[:3]:
            kb.add_answer(f"ctx{c}", action, "P", rng.random() < 0.7, source=rng.choice(("ann", "bob")))
    kb.refit()
    return kb


def pick_and_answer(kb: NormKB, repeat: int) -> list[float]:
    policy = make_policy("uncertainty")
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        q = policy.next_question(kb, "ctx0", asked=[])
        if q is None:
            break
        kb.add_answer("ctx0", q.action, q.operator, True, source="ann")
        times.append(time.process_time() - t0)
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--contexts", type=int, nargs="+", default=[10, 100, 1000])
    ap.add_argument("--rules", nargs="+", default=["adaptive", "dempster", "paper"])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(describe())
    print("| rule | " + " | ".join(f"{n:,} contexts" for n in args.contexts) + " |")
    print("| --- |" + " --- |" * len(args.contexts))
    for rule in args.rules:
        cells = []
        for n in args.contexts:
            times = pick_and_answer(build(rule, n), args.repeat)
            cells.append(f"{statistics.median(times) * 1e3:.1f} ms" if times else "-")
        print(f"| {rule} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
