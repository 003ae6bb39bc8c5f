"""What one answer costs as the KB grows (issue 16, item 2), under the default `adaptive` rule.

    python bench/answer_cost.py [--answers 1000 300000] [--contexts 5000] [--repeat 50]

For each size: a KB of N answers from 3 sources (wrong 5%, 10%, 20% of the time) over
`--contexts` contexts is built, refit and saved; then it reports

- load: `NormKB.load` of the file (snapshot + journal) and the first answer after it (which
  needs the held estimates: a refit's EM over every answer when the file holds none);
- one answer: `add_answer` (made durable in the journal: one fsync), then reading the norm it
  changed, median and 90th percentile over `--repeat` answers;
- refit: `kb.refit()`, which a session runs once per place (the EM over every answer);
- save: the snapshot written atomically (a session's end of place);
- `kb validate`: load and recompute every norm.

Prints one Markdown row per size and the machine.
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

PEOPLE = {"ann": 0.05, "bob": 0.10, "cat": 0.20}


def build(n_answers: int, n_contexts: int, seed: int = 0) -> NormKB:
    rng = random.Random(seed)
    truth = {}
    kb = NormKB("adaptive")
    names = list(PEOPLE)
    for i in range(n_answers):
        c, a = f"ctx{rng.randrange(n_contexts)}", rng.choice(PEPPER_ACTIONS)
        p = truth.setdefault((c, a), rng.random() < 0.8)
        who = names[i % 3]
        said = p if rng.random() >= PEOPLE[who] else not p
        kb.add_answer(c, a, "P", said, source=who, evidence_id=f"e{i}", location=f"{c}-{i // 3}",
                      time=f"2026-01-01T00:00:00.{i % 1000000:06d}+00:00")
    return kb


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--answers", type=int, nargs="+", default=[1000, 300000])
    ap.add_argument("--contexts", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    print(describe())
    print("| answers | build s | load s | first answer after load s | one answer ms: median (p90) | refit s | "
          "save s | kb validate s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for n in args.answers:
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "kb.yaml"
            t0 = time.perf_counter()
            kb = build(n, args.contexts)
            kb.save(path)  # refits
            built = time.perf_counter() - t0
            t0 = time.perf_counter()
            kb = NormKB.load(path)
            load = time.perf_counter() - t0
            kb.write_ahead(path)
            t0 = time.perf_counter()
            kb.add_answer("ctx0", "walk", "P", True, source="ann")
            kb.interval("ctx0", "walk", "P")
            first = time.perf_counter() - t0
            rng = random.Random(1)
            times = []
            for k in range(args.repeat):
                c, a = f"ctx{rng.randrange(args.contexts)}", rng.choice(PEPPER_ACTIONS)
                t0 = time.perf_counter()
                kb.add_answer(c, a, "P", rng.random() < 0.8, source=rng.choice(list(PEOPLE)))
                kb.interval(c, a, "P")
                times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            kb.refit()
            refit = time.perf_counter() - t0
            t0 = time.perf_counter()
            kb.save(path)
            save = time.perf_counter() - t0
            t0 = time.perf_counter()
            again = NormKB.load(path)
            assert again.verify() == []
            validate = time.perf_counter() - t0
            times.sort()
            p90 = times[int(0.9 * (len(times) - 1))]
            print(f"| {n:,} | {built:.1f} | {load:.2f} | {first:.2f} | {statistics.median(times) * 1e3:.1f} "
                  f"({p90 * 1e3:.1f}) | {refit:.2f} | {save:.2f} | {validate:.2f} |", flush=True)


if __name__ == "__main__":
    main()
