"""What the refit after a place costs as the KB grows (issue 30, item 6), under the default `adaptive` rule.

    python bench/refit_cost.py [--answers 1000 10000 100000 300000] [--contexts 1666] [--places 40] [--plot FILE.png]

For each size: a KB of N answers from three people (wrong 5%, 10%, 20% of the time) over
`--contexts` contexts (their six actions, P, F and O questions; 80% of the norms permitted, 20% of
those obligatory) is built and fully refit; then `--places` places follow, each three answers
about one context (mostly ones already known, one in five new) from one of the three, each
followed by `kb.refit()` as `ask_norms` runs it. Prints, per size, the full refit's CPU seconds (process time: the machine is shared, so wall time says more about the neighbours) and
the place refits' median, 90th percentile and largest, with how many of them were full refits
(incremental.py: when one EM step from the held estimates moves a rate by more than MOVE), and
the largest distance of any interval from a full batch fit of the same answers at the end. Then
the KB is saved and loaded again and one more place follows: its refit's CPU seconds (after a
load the statistics' sums come from the snapshot's head and a changed pair's part from its counts
as read, incremental.FitStats.stored; a full refit first reads every context of the snapshot,
shards.py), and whether it was a full refit. And what Python's cyclic garbage collector took of the place refits: its
full (generation 2) passes that ran inside one, and their CPU seconds (a pass walks every object
the process holds, so it lands in whichever call happens to allocate when it is due). `--plot`: the curve of those CPU seconds against the answers (log-log).
"""

from __future__ import annotations

import argparse
import gc
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402
from knowledge.reliability import estimate, intervals  # noqa: E402

PEOPLE = {"ann": 0.05, "bob": 0.10, "cat": 0.20}


def truth_of(rng: random.Random, truth: dict, c: str, a: str) -> tuple[bool, bool]:
    if (c, a) not in truth:
        p = rng.random() < 0.8
        truth[(c, a)] = (p, p and rng.random() < 0.2)
    return truth[(c, a)]


def ask(kb: NormKB, rng: random.Random, truth: dict, c: str, a: str, who: str, i: int) -> None:
    p, o = truth_of(rng, truth, c, a)
    op = rng.choice("PPFO")
    right = {"P": p, "F": not p, "O": o}[op]
    said = right if rng.random() >= PEOPLE[who] else not right
    kb.add_answer(c, a, op, said, source=who, evidence_id=f"e{i}", location=f"{c}-{i // 3}",
                  time="2026-01-01T00:00:00+00:00")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--answers", type=int, nargs="+", default=[1000, 10000, 100000, 300000])
    ap.add_argument("--contexts", type=int, default=1666)
    ap.add_argument("--places", type=int, default=40)
    ap.add_argument("--plot", metavar="FILE.png", help="plot the refit's cost against the answers")
    args = ap.parse_args()
    rows = []
    print(describe())
    print("| answers | pairs | full refit CPU s | place refit CPU s: median (p90, max) | full refits among the places | "
          "largest interval distance from a batch fit | first place refit after a load CPU s | "
          "collector passes in the place refits (CPU s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    collector = Collector()
    gc.callbacks.append(collector)
    names = list(PEOPLE)
    for n in args.answers:
        rng, truth = random.Random(n), {}
        kb = NormKB("adaptive")
        contexts = min(args.contexts, max(1, n // 18))
        for i in range(n):
            ask(kb, rng, truth, f"ctx{rng.randrange(contexts)}", rng.choice(PEPPER_ACTIONS), names[i % 3], i)
        t0 = time.process_time()
        kb.refit()
        full = time.process_time() - t0
        times, fulls, i = [], 0, n
        for place in range(args.places):
            c = f"ctx{rng.randrange(contexts)}" if rng.random() < 0.8 else f"new{place}"
            who = names[place % 3]
            for a in rng.sample(PEPPER_ACTIONS, 3):
                ask(kb, rng, truth, c, a, who, i)
                i += 1
            before = kb.view.full_fits
            t0 = time.process_time()
            with collector:
                kb.refit()
            times.append(time.process_time() - t0)
            fulls += kb.view.full_fits > before
        ref = estimate(kb.read.tally(), kb.rule.prior)
        want = intervals(kb.read.tally(), ref, base_rate=kb.rule.base_rate)
        dist = max(max(abs(kb.view.norms[k].bel - iv.bel), abs(kb.view.norms[k].pl - iv.pl)) for k, iv in want.items())
        with tempfile.TemporaryDirectory() as tmp:
            kb.save(Path(tmp) / "kb.yaml")
            back = NormKB.load(Path(tmp) / "kb.yaml")
            back.write_ahead(Path(tmp) / "kb.yaml")
            c = f"ctx{rng.randrange(contexts)}"
            for a in rng.sample(PEPPER_ACTIONS, 3):
                ask(back, rng, truth, c, a, names[0], i)
                i += 1
            t0 = time.process_time()
            back.refit()
            loaded = time.process_time() - t0
            kind = "full" if back.view.full_fits else "incremental"
        q = sorted(times)
        print(f"| {n:,} | {len(kb.read.tally().pairs):,} | {full:.2f} | {statistics.median(q):.3f} "
              f"({q[int(0.9 * (len(q) - 1))]:.3f}, {q[-1]:.3f}) | {fulls} of {len(q)} | {dist:.1e} | "
              f"{loaded:.3f} ({kind}) | {collector.passes} ({collector.seconds:.3f}) |", flush=True)
        collector.passes, collector.seconds = 0, 0.0
        rows.append((n, full, statistics.median(q), q[int(0.9 * (len(q) - 1))], q[-1], loaded))
    if args.plot:
        plot(rows, args.plot)


class Collector:
    """Counts the collector's full passes (generation 2) that run inside a `with` block, and their
    CPU seconds (a gc.callbacks hook)."""

    def __init__(self) -> None:
        self.passes, self.seconds, self.inside, self.started = 0, 0.0, False, 0.0

    def __enter__(self) -> None:
        self.inside = True

    def __exit__(self, *exc: object) -> None:
        self.inside = False

    def __call__(self, phase: str, info: dict) -> None:
        if not self.inside or info["generation"] != 2:
            return
        if phase == "start":
            self.started = time.process_time()
        else:
            self.passes += 1
            self.seconds += time.process_time() - self.started


def plot(rows: list[tuple[int, float, float, float, float, float]], out: str) -> None:
    """The refit's CPU seconds against the answers: a full refit, a place's (median, 90th
    percentile, largest) and the first place's after a load, with issue 30's 0.3 s."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r[0] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for i, (label, style) in enumerate((("full refit", "o-"), ("a place's refit, median", "s-"),
                                         ("a place's refit, 90th percentile", "^--"), ("a place's refit, largest", "v:"),
                                         ("first place after a load", "d-.")), start=1):
        ax.plot(n, [max(r[i], 1e-4) for r in rows], style, label=label)
    ax.axhline(0.3, color="grey", lw=0.8)
    ax.text(n[-1], 0.27, "issue 30: at most 0.3 s per place", fontsize=8, color="grey", ha="right", va="top")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("answers in the KB")
    ax.set_ylabel("CPU seconds")
    ax.set_title("The refit after a place as the KB grows (bench/refit_cost.py)")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"plot: {out}")


if __name__ == "__main__":
    main()
