"""What one answer costs as the KB grows (issue 16, item 2), under the default `adaptive` rule.

    python bench/answer_cost.py [--answers 1000 300000] [--contexts 5000] [--repeat 50]

For each size: a KB of N answers from 3 sources (wrong 5%, 10%, 20% of the time) over
`--contexts` contexts is built, refit and saved; then it reports

- load: `NormKB.load` of the snapshot (and its evidence log's tail), and the first answer after
  it (the held estimates come from the snapshot: no EM at start-up);
- one answer: `add_answer` (appended to the evidence log and fsynced), then reading the norm it
  changed, median and 90th percentile over `--repeat` answers;
- refit: `kb.refit()`, which a session runs once per place (EM over the pairs' counts, from the
  prior and from the held estimates);
- save: after the `--repeat` answers and the refit, the new records' log already on disk, the
  snapshot written atomically (the KB was saved once since its load, by `write_ahead`);
- place save: the save after the next place's three answers and its refit, as a session saves
  after each place (the lines of the pairs the place left as they were are the last save's:
  snapshot.kb_to_dict), median of 5 places;
- `kb show`: load and render the norm table and the sources, as the command prints them;
- `kb validate`: load, read the whole evidence log and recompute every norm from it;
- open: what a session's start-up and every `normbot kb` edit do, the load and its consistency
  check (store.check_consistent): of the snapshot as saved (its seal holds: a sample of its
  norms recomputed) and of the same snapshot with its seal line removed (as if edited by hand:
  every norm recomputed, as every load did before the seal);
- `kb answer`: `normbot kb answer` in a fresh process (Python's start-up included), median of 3;
- fresh open: the open (load and consistency check) in a fresh process, timed inside it (what a
  session's start-up pays for its KB), median of 3.

Prints one Markdown row per size and the machine.
"""

from __future__ import annotations

import argparse
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
from machine import describe  # noqa: E402

from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402
from knowledge.sources import render_sources  # noqa: E402
from knowledge.store import check_consistent, files  # noqa: E402
from knowledge.table import render_text  # noqa: E402

PEOPLE = {"ann": 0.05, "bob": 0.10, "cat": 0.20}
#: A fresh process's open of a KB (load and consistency check), timed inside it.
_FRESH_OPEN = ("import sys, time\nfrom knowledge import NormKB\nfrom knowledge.store import check_consistent\n"
               "t = time.perf_counter()\ncheck_consistent(NormKB.load(sys.argv[1]), sys.argv[1])\n"
               "print(time.perf_counter() - t)")


def build(n_answers: int, n_contexts: int, seed: int = 0, people: int = 3) -> NormKB:
    """N answers over the contexts, in turns from `people` people (the three of PEOPLE; more
    take their error rates in turn, named p3, p4, ...)."""
    rng = random.Random(seed)
    truth = {}
    kb = NormKB("adaptive")
    names = list(PEOPLE) + [f"p{i}" for i in range(3, people)]
    error = {n: PEOPLE.get(n, list(PEOPLE.values())[i % 3]) for i, n in enumerate(names)}
    for i in range(n_answers):
        c, a = f"ctx{rng.randrange(n_contexts)}", rng.choice(PEPPER_ACTIONS)
        p = truth.setdefault((c, a), rng.random() < 0.8)
        who = names[i % len(names)]
        said = p if rng.random() >= error[who] else not p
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
    print("| answers | build s | load s | first answer after load ms | one answer ms: median (p90) | refit s | "
          "save s | place save s | kb show s | kb validate s | open s: as saved (edited) | kb answer s | snapshot MB | log MB |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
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
            kb.read.interval("ctx0", "walk", "P")
            first = time.perf_counter() - t0
            rng = random.Random(1)
            times = []
            for k in range(args.repeat):
                c, a = f"ctx{rng.randrange(args.contexts)}", rng.choice(PEPPER_ACTIONS)
                t0 = time.perf_counter()
                kb.add_answer(c, a, "P", rng.random() < 0.8, source=rng.choice(list(PEOPLE)))
                kb.read.interval(c, a, "P")
                times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            kb.refit()
            refit = time.perf_counter() - t0
            t0 = time.perf_counter()
            kb.save(path)
            save = time.perf_counter() - t0
            places = []
            for place in range(5):
                c = f"ctx{rng.randrange(args.contexts)}"
                for a in rng.sample(PEPPER_ACTIONS, 3):
                    kb.add_answer(c, a, "P", rng.random() < 0.8, source=rng.choice(list(PEOPLE)))
                kb.refit()
                t0 = time.perf_counter()
                kb.save(path)
                places.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            shown = NormKB.load(path)
            text = render_text(shown.read, "P") + render_sources(shown.read)
            show = time.perf_counter() - t0
            t0 = time.perf_counter()
            again = NormKB.load(path)
            check_consistent(again, path, full=True)
            validate = time.perf_counter() - t0
            opened = []
            for edited in (False, True):
                if edited:  # the seal line removed: a snapshot changed since its save
                    text_of = path.read_text()
                    path.write_text(text_of[:text_of.rindex("# sha256 ")])
                t0 = time.perf_counter()
                check_consistent(NormKB.load(path), path)
                opened.append(time.perf_counter() - t0)
            NormKB.load(path).save(path)  # sealed again
            cli = []
            for k in range(3):
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "agent.cli", "kb", "answer", str(path), "ctx1", "walk", "yes",
                                "--source", "ann"], check=True, capture_output=True, cwd=ROOT)
                cli.append(time.perf_counter() - t0)
            fresh = []
            for k in range(3):
                out = subprocess.run([sys.executable, "-c", _FRESH_OPEN, str(path)], check=True, capture_output=True,
                                     text=True, cwd=ROOT)
                fresh.append(float(out.stdout))
            sizes = [p.stat().st_size / 1e6 for p in files(path)]
            times.sort()
            p90 = times[int(0.9 * (len(times) - 1))]
            print(f"| {n:,} | {built:.1f} | {load:.2f} | {first * 1e3:.1f} | {statistics.median(times) * 1e3:.1f} "
                  f"({p90 * 1e3:.1f}) | {refit:.2f} | {save:.2f} | {statistics.median(places):.2f} | {show:.2f} | {validate:.2f} | {opened[0]:.2f} ({opened[1]:.2f}) | "
                  f"{statistics.median(cli):.2f} | {statistics.median(fresh):.2f} | {sizes[0]:.1f} | "
                  f"{sum(sizes[1:]):.1f} |", flush=True)
            assert text


if __name__ == "__main__":
    main()
