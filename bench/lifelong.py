"""A robot's long use, simulated (issue 16, item 5): does anything it pays grow with what it was told?

    python bench/lifelong.py [--locations 50000] [--contexts 200] [--checkpoints 1000 10000 50000]
                             [--window 40] [--dim 128] [--learn-every 25] [--plot FILE.png] [--json FILE]

The history. Each location shows one of `--contexts` contexts (the commoner ones more often:
Zipf, exponent 1), and one of three people (wrong 5%, 10%, 20% of the time, on a random table
of true norms) answers the robot's 3 norm questions there, chosen by the default policy. The
session state lives in a real state folder: the KB writes ahead (every answer fsynced to its
evidence log), the transcript and the event log are appended to, the scene model (CBCL-PR on
synthetic features: one Gaussian per context in `--dim` dimensions, 3 frames a clip) predicts
and learns each clip. Between checkpoints the scene model learns one location in
`--learn-every` once every context has been seen twice (its state is capped, max_centroids and
replay_budget, so what it costs stops growing; learning all 50,000 would take 90 minutes).

At each checkpoint the session is saved and closed, then

- start-up: the state folder opened again (its lock, the KB, the scene model, the progress,
  the transcript and the event log), as `normbot run --state` does;
- `--window` locations run in full: predict, learn, 3 questions (each answer durable), the
  refit, the decisions, the saves of the KB, the model and the progress: the per-location
  compute (median), and the per-answer cost (`add_answer`, durable, then the norm read);
- resident memory, the state folder's files, and the decision accuracy over every context.

Prints a Markdown table and the machine; `--plot` draws the costs against the history.
"""

from __future__ import annotations

import argparse
import json
import random
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

import numpy as np  # noqa: E402

from agent.evaluate import score_decisions  # noqa: E402
from agent.state import EventLog, StateDir  # noqa: E402
from agent.thresholds import default_thresholds, policy_thresholds  # noqa: E402
from dialogue import OracleChannel, Transcript, TruthTable, ask_norms, make_policy  # noqa: E402
from knowledge import PEPPER_ACTIONS  # noqa: E402
from knowledge.store import files  # noqa: E402

PEOPLE = {"ann": 0.05, "bob": 0.10, "cat": 0.20}
EXTRACTOR = "synthetic"


def truth_table(n: int, rng: random.Random) -> TruthTable:
    norms = {}
    for c in range(n):
        row = {}
        for a in PEPPER_ACTIONS:
            p = rng.random() < 0.6
            o = p and rng.random() < 0.25
            row[a] = {"P": p, "O": o, "F": not p}
        norms[f"ctx{c:03d}"] = row
    return TruthTable(norms)


class World:
    """The places, the people and the camera: what the robot meets, seeded."""

    def __init__(self, n_contexts: int, dim: int, seed: int) -> None:
        self.rng = random.Random(seed)
        self.np_rng = np.random.default_rng(seed)
        self.truth = truth_table(n_contexts, self.rng)
        self.contexts = self.truth.contexts
        self.means = self.np_rng.normal(size=(n_contexts, dim))
        weights = [1.0 / (k + 1) for k in range(n_contexts)]
        self.cum = np.cumsum(weights) / sum(weights)
        self.people = {name: OracleChannel(self.truth, error_rate=e, seed=seed + i) for i, (name, e) in
                       enumerate(PEOPLE.items())}

    def place(self) -> tuple[int, str, np.ndarray]:
        k = int(np.searchsorted(self.cum, self.rng.random()))
        clip = self.means[k] + 0.4 * self.np_rng.normal(size=(3, self.means.shape[1]))
        return k, self.contexts[k], clip


class Session:
    """One run of the robot on a state folder: what `normbot run --state` keeps open."""

    def __init__(self, folder: Path) -> None:
        t0 = time.perf_counter()
        self.state = StateDir(folder)
        self.kb = self.state.load_kb("adaptive")
        self.model = self.state.load_model(EXTRACTOR)
        progress = self.state.read_progress()
        self.done, self.places = progress.done, progress.places
        self.transcript = Transcript(self.state.transcript)
        self.events = EventLog(self.state.events)
        self.startup_s = time.perf_counter() - t0
        self.policy = make_policy("uncertainty", seed=0, thresholds=policy_thresholds(default_thresholds()))

    def location(self, world: World, i: int, learn: bool) -> dict[str, float]:
        """One place, start to end; the seconds each part took."""
        from agent.reasoner import decide

        t = {"perceive": time.perf_counter()}
        k, context, clip = world.place()
        self.events.emit("location", id=f"{i:06d}")
        if self.model.is_fitted:
            self.model.predict_proba(clip)
        if learn:
            self.model.learn_many(clip, context)
        t["ask"] = time.perf_counter()
        who = list(PEOPLE)[i % 3]
        human = world.people[who]
        human.set_scene(context)
        self.kb.add_context(context)
        ask_norms(human, self.kb, context, self.policy, budget=3, location=f"{context}-{i:06d}", source=who,
                  transcript=self.transcript)
        t["decide"] = time.perf_counter()
        decide(self.kb, {context: 1.0})
        self.events.emit("decided", id=f"{i:06d}")
        self.places += 1  # a live wander: session.json keeps the count, not the places (as `normbot run`)
        t["end"] = time.perf_counter()
        return {"perceive": t["ask"] - t["perceive"], "ask": t["decide"] - t["ask"], "decide": t["end"] - t["decide"]}

    def save(self) -> dict[str, float]:
        """Save the KB, the model and the progress, as the loop does after a place; the seconds each took."""
        t0 = time.perf_counter()
        self.kb.save(self.state.kb)
        t1 = time.perf_counter()
        self.model.save(self.state.model)
        t2 = time.perf_counter()
        self.state.mark_done([], places=self.places)
        return {"save kb": t1 - t0, "save model": t2 - t1, "save progress": time.perf_counter() - t2}

    def close(self) -> None:
        self.save()
        self.transcript.close()
        self.events.close()
        self.state.close()


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--locations", type=int, default=50000)
    ap.add_argument("--contexts", type=int, default=200)
    ap.add_argument("--checkpoints", type=int, nargs="+", default=[1000, 10000, 50000])
    ap.add_argument("--window", type=int, default=40, help="locations measured in full at each checkpoint")
    ap.add_argument("--dim", type=int, default=128)
    ap.add_argument("--learn-every", type=int, default=25)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--state", type=Path, help="the state folder (default: a temporary one)")
    ap.add_argument("--plot", type=Path)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    checkpoints = sorted(c for c in args.checkpoints if c <= args.locations)
    print(describe(), flush=True)
    world = World(args.contexts, args.dim, args.seed)
    tmp = tempfile.TemporaryDirectory()
    folder = args.state or Path(tmp.name) / "state"
    session = Session(folder)
    rows = []
    i = 0
    t_run = time.perf_counter()
    for checkpoint in checkpoints:
        while i < checkpoint - args.window:
            session.location(world, i, learn=i < 2 * args.contexts or i % args.learn_every == 0)
            i += 1
            if i % 1000 == 0:
                session.save()
                print(f"  {i:,} locations, {len(session.kb):,} answers, {time.perf_counter() - t_run:.0f} s",
                      file=sys.stderr, flush=True)
        session.close()
        session = Session(folder)  # start-up: everything the next run opens
        startup = session.startup_s
        per_location, per_answer = [], []
        kb = session.kb
        plain = kb.add_answer

        def timed(*a, **k):
            t0 = time.perf_counter()
            ev = plain(*a, **k)
            kb.read.interval(ev.context, ev.action, ev.operator)
            per_answer.append(time.perf_counter() - t0)
            return ev

        kb.add_answer = timed  # type: ignore[method-assign]
        parts: dict[str, list[float]] = {}
        for _ in range(args.window):
            t0 = time.perf_counter()
            took = session.location(world, i, learn=True)
            took.update(session.save())
            per_location.append(time.perf_counter() - t0)
            for name, seconds in took.items():
                parts.setdefault(name, []).append(seconds)
            i += 1
        kb.add_answer = plain  # type: ignore[method-assign]
        accuracy, _ = score_decisions(kb, world.truth, "cautious", default_thresholds())
        sizes = {"kb.yaml": session.state.kb.stat().st_size,
                 "evidence log": sum(p.stat().st_size for p in files(session.state.kb)[1:]),
                 "model.npz": session.state.model.stat().st_size,
                 "events.jsonl": session.state.events.stat().st_size,
                 "transcript.jsonl": session.state.transcript.stat().st_size,
                 "session.json": session.state.session.stat().st_size}
        row = {"locations": i, "answers": len(kb), "startup_s": startup,
               "per_location_ms": statistics.median(per_location) * 1e3,
               "per_answer_ms": statistics.median(per_answer) * 1e3, "rss_mb": rss_mb(),
               "parts_ms": {name: round(statistics.median(v) * 1e3, 1) for name, v in parts.items()},
               "centroids": len(session.model.centroid_classes_) if session.model.is_fitted else 0,
               "sizes_mb": {k: v / 1e6 for k, v in sizes.items()}, "accuracy": accuracy,
               "estimated_error": {s: round(e.error, 3) for s, e in kb.read.sources().items()}}
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    session.close()
    print("| locations | answers | start-up s | per location ms (median) | per answer ms (median) | RSS MB | "
          "kb.yaml MB | evidence log MB | model.npz MB | events.jsonl MB | transcript.jsonl MB | session.json MB | "
          "decision accuracy | estimated error ann/bob/cat |")
    print("|" + " --- |" * 14)
    for r in rows:
        s = r["sizes_mb"]
        errors = "/".join(f"{r['estimated_error'].get(p, float('nan')):.3f}" for p in PEOPLE)
        print(f"| {r['locations']:,} | {r['answers']:,} | {r['startup_s']:.2f} | {r['per_location_ms']:.0f} | "
              f"{r['per_answer_ms']:.2f} | {r['rss_mb']:.0f} | {s['kb.yaml']:.2f} | {s['evidence log']:.1f} | "
              f"{s['model.npz']:.2f} | {s['events.jsonl']:.1f} | {s['transcript.jsonl']:.1f} | {s['session.json']:.2f} | "
              f"{r['accuracy']:.3f} | {errors} |")
    print("\nper location, median ms of each part (perceive: predict + learn; ask: 3 questions and the refit):")
    for r in rows:
        print(f"  {r['locations']:>7,} locations ({r['centroids']} centroids): "
              + ", ".join(f"{k} {v:.1f}" for k, v in r["parts_ms"].items()))
    print(f"\n(wall time {time.perf_counter() - t_run:.0f} s)")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    if args.plot:
        plot(rows, args.plot)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["locations"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for ax, key, label in ((axes[0], "per_location_ms", "per location (ms)"), (axes[0], "per_answer_ms", "per answer (ms)"),
                           (axes[1], "startup_s", "start-up (s)")):
        ax.plot(x, [r[key] for r in rows], marker="o", label=label)
    axes[0].set_title("cost of one more location / answer")
    axes[1].set_title("start-up (state folder opened)")
    for name in ("kb.yaml", "evidence log", "model.npz", "events.jsonl", "transcript.jsonl"):
        axes[2].plot(x, [r["sizes_mb"][name] for r in rows], marker="o", label=name)
    axes[2].set_title("state folder (MB)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("locations visited")
        ax.legend(fontsize=7)
    axes[0].set_yscale("log")
    axes[1].set_ylim(bottom=0)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"plot: {path}")


if __name__ == "__main__":
    main()
