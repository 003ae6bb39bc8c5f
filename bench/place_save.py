"""What a session's save after a place costs as the KB grows (flat in history), with the snapshot
written every time and written only when due (knowledge/store.py `when_due`).

    python bench/place_save.py [--answers 1000 10000 100000] [--contexts 5000] [--places 30]

For each size: the KB of `bench/answer_cost.py`'s `build` (three people, `--contexts` contexts,
the adaptive rule), saved and opened as a session opens it (`write_ahead`). Then `--places`
places, each three answers about a known context and the refit the session runs, and the save:

- full: `kb.save(path)`, the snapshot written every time (a session's save before this change,
  three times a place);
- when due: `kb.save(path, when_due=True)`, as agent/loop.py now saves after each step of a
  place: median and largest over the places, and how many of them wrote the snapshot (a place
  whose refit re-estimated the people writes it: in a small KB, nearly every place);
- the load of the KB whose log holds `SNAPSHOT_EVERY - 1` records past the snapshot's mark (the
  longest tail a save when due leaves, written ahead with no save after them), against the same
  load with no tail (median of 3 each).

CPU seconds are not the point here (a save is mostly its fsyncs): the figures are wall seconds,
`time.perf_counter`. Prints one Markdown row per size and the machine.
"""

from __future__ import annotations

import argparse
import gc
import os
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from answer_cost import PEOPLE, build  # noqa: E402
from machine import describe, header  # noqa: E402

from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402
from knowledge.store import SNAPSHOT_EVERY  # noqa: E402


def place(kb: NormKB, rng: random.Random, contexts: list[str]) -> None:
    """Three answers about a known context, and the session's refit after them."""
    c = rng.choice(contexts)
    for a in rng.sample(PEPPER_ACTIONS, 3):
        kb.add_answer(c, a, "P", rng.random() < 0.8, source=rng.choice(list(PEOPLE)), location=f"{c}-x")
    kb.refit()


def timed_saves(kb: NormKB, path: Path, rng: random.Random, contexts: list[str], places: int, when_due: bool
                ) -> tuple[list[float], int]:
    times, writes = [], 0
    for _ in range(places):
        place(kb, rng, contexts)
        before = path.stat().st_mtime_ns
        t0 = time.perf_counter()
        kb.save(path, when_due=when_due)
        times.append(time.perf_counter() - t0)
        writes += path.stat().st_mtime_ns != before
    return times, writes


def timed_load(path: Path, runs: int = 3) -> float:
    """The median of `runs` loads, each after a full collection (so that it does not pay for
    freeing the KBs before it: when a collection falls inside a load moves it by a third)."""
    times = []
    for _ in range(runs):
        gc.collect()
        t0 = time.perf_counter()
        NormKB.load(path)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--answers", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--contexts", type=int, default=5000)
    ap.add_argument("--places", type=int, default=30)
    args = ap.parse_args()
    print(describe())
    print(f"{args.places} places of three answers about known contexts; SNAPSHOT_EVERY = {SNAPSHOT_EVERY}")
    print(header("answers", "place save, full: median s", "place save, when due: median s (largest)",
                 "snapshots written when due", "load s, no tail", "load s, tail of SNAPSHOT_EVERY - 1 records"))
    for n in args.answers:
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "kb.yaml"
            print(f"building {n:,} answers ...", file=sys.stderr, flush=True)
            build(n, args.contexts).save(path)
            kb = NormKB.load(path)
            kb.write_ahead(path)  # as a session opens it
            rng = random.Random(1)
            known = list(kb.read.contexts)
            full, _ = timed_saves(kb, path, rng, known, args.places, when_due=False)
            due, writes = timed_saves(kb, path, rng, known, args.places, when_due=True)
            kb.save(path)
            plain = timed_load(path)
            for _ in range(SNAPSHOT_EVERY - 1):  # the longest tail a save when due leaves
                c, a = rng.choice(known), rng.choice(PEPPER_ACTIONS)
                kb.add_answer(c, a, "P", rng.random() < 0.8, source=rng.choice(list(PEOPLE)))
            # written ahead, they are on the log past the snapshot's mark (as a session killed then leaves them)
            assert len(NormKB.load(path)) == len(kb) and kb.snapshots[os.path.abspath(path)][0] < len(kb)
            tail = timed_load(path)
            print(f"| {n:,} | {statistics.median(full):.3f} | {statistics.median(due):.4f} ({max(due):.4f}) | "
                  f"{writes} of {args.places} | {plain:.2f} | {tail:.2f} |", flush=True)


if __name__ == "__main__":
    main()
