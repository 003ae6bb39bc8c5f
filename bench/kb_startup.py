"""What a session's start-up pays for its KB as the KB grows (flat in history): the open (load and
consistency check) and the first save (`write_ahead`: from then on every answer is appended and
fsynced first), each timed inside a fresh process, as `normbot run` starts.

    python bench/kb_startup.py [--answers 1000 100000] [--contexts 5000] [--people 3] [--runs 7]

For each size a KB of N answers from `--people` people in turns (bench/answer_cost.py's
`build`; many people with few answers each are what the head's `fit.places` lists) is built and
saved once; then `--runs` fresh processes each copy it aside, open it and save it, and the medians
are printed (seconds, wall time). To compare two versions, run it in both checkouts; on a shared
machine, in turns (the machine's speed moves from one hour to the next).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
from answer_cost import build  # noqa: E402
from machine import describe  # noqa: E402

#: One start-up, in a fresh process: the KB copied aside (the save writes), opened, saved.
_START = """
import shutil, sys, tempfile, time
from pathlib import Path
from knowledge import NormKB
from knowledge.store import check_consistent, files
src = Path(sys.argv[1])
with tempfile.TemporaryDirectory() as d:
    for f in files(src):
        shutil.copy2(f, Path(d) / f.name)
    path = Path(d) / src.name
    t0 = time.perf_counter()
    kb = NormKB.load(path)
    check_consistent(kb, path)
    t1 = time.perf_counter()
    kb.write_ahead(path)
    t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--answers", type=int, nargs="+", default=[1000, 100000])
    ap.add_argument("--contexts", type=int, default=5000)
    ap.add_argument("--people", type=int, default=3)
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    print(describe())
    print("| answers | open s | first save s | start-up s | snapshot MB |")
    print("| --- | --- | --- | --- | --- |")
    for n in args.answers:
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "kb.yaml"
            build(n, args.contexts, people=args.people).save(path)
            runs = []
            for _ in range(args.runs):
                out = subprocess.run([sys.executable, "-c", _START, str(path)], check=True, capture_output=True,
                                     text=True, cwd=ROOT)
                opened, saved = map(float, out.stdout.split())
                runs.append((opened, saved))
            open_s = statistics.median(r[0] for r in runs)
            save_s = statistics.median(r[1] for r in runs)
            total = statistics.median(r[0] + r[1] for r in runs)
            print(f"| {n:,} | {open_s:.2f} | {save_s:.2f} | {total:.2f} | {path.stat().st_size / 1e6:.1f} |", flush=True)


if __name__ == "__main__":
    main()
