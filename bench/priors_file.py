"""What the new places' priors file costs as the new places grow (flat in history): its save,
which a session does at every new place (knowledge/prior.py `Priors.save`), its load at a
session's start, and its size.

    python bench/priors_file.py [--places 20 200 1000 5000]

For each size a `Priors` of that many new places is made, each first seen with the scene
model's evidence over every place before it (CBCL-PR gives every known class a probability, as
the loop hands it to `Priors.begin`), then saved whole; then three more new places come, each
saved as a session saves it (a build whose save appends a line: that line; else the whole file)
and the file loaded (wall seconds, medians of the three). `--renamed` of the places (a tenth by
default) are renamed before the whole save, as `kb rename` does it (`Priors.carry`): each is a
move line the load replays. The load is what a session's start-up pays: it does not read a
place's look until that place's prior is asked for.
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

from knowledge.prior import Priors  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--places", type=int, nargs="+", default=[20, 200, 1000, 5000])
    ap.add_argument("--renamed", type=float, default=0.1, help="share of the places renamed (default 0.1)")
    args = ap.parse_args()
    print(describe())
    print("| new places | a new place's save s | a save of the whole s | load s | file MB |")
    print("| --- | --- | --- | --- | --- |")
    for n in args.places:
        rng = random.Random(0)
        priors = Priors()
        for i in range(n):
            look = {f"place {j}": rng.random() for j in range(i)}
            total = sum(look.values()) or 1.0
            priors.begin(f"place {i}", {c: p / total for c, p in look.items()})
        for i in rng.sample(range(n), int(n * args.renamed)):
            priors.carry(f"place {i}", f"renamed place {i}")
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "kb.yaml.priors.yaml"
            t = time.perf_counter()
            priors.save(path)
            whole = time.perf_counter() - t
            saves, loads = [], []
            for k in range(3):  # one more new place each: its save (the session's, at a new place)
                look = {f"place {j}": rng.random() for j in range(n)}
                total = sum(look.values())
                priors.begin(f"new place {k}", {c: p / total for c, p in look.items()})
                t = time.perf_counter()
                priors.save(path)
                saves.append(time.perf_counter() - t)
                t = time.perf_counter()
                Priors.load(path)
                loads.append(time.perf_counter() - t)
            size = path.stat().st_size / 1e6
        print(f"| {n:,} | {statistics.median(saves):.3f} | {whole:.3f} | {statistics.median(loads):.3f} | {size:.2f} |",
              flush=True)


if __name__ == "__main__":
    main()
