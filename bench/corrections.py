"""Issue 32: what the place ledger costs as history grows (flat per place and at start-up), and
what a correction costs (a replay of the stored increments, linear in places).

    python bench/corrections.py [--places 1000] [--answers 30000]

Scene model: synthetic 64-d clips of 12 frames over 20 rooms, learned one place at a time and
saved after each (as the agent does); the learn + save time of the first and last 50 places, the
load time, and a forget of the first place. Norms: a KB of N answers over 1000 places, the time of
one more answer, of a load, and of forgetting one place.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.machine import describe  # noqa: E402
from knowledge import NormKB  # noqa: E402
from knowledge.rows import Evidence  # noqa: E402
from perception.cbclpr import CBCLPR  # noqa: E402


def scene_model(places: int, folder: Path) -> None:
    rng = np.random.default_rng(0)
    centres = rng.normal(size=(20, 64)) * 4.0
    model = CBCLPR(extractor="synthetic", normalization="l2", seed=0, epochs=2)
    path = str(folder / "model.npz")
    times = []
    for i in range(places):
        room = int(rng.integers(20))
        X = centres[room] + 0.6 * rng.normal(size=(12, 64))
        t0 = time.perf_counter()
        model.learn_many(X, f"room{room}", place=f"{i:05d}")
        model.save(path)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    back = CBCLPR.load(path)
    load = time.perf_counter() - t0
    t0 = time.perf_counter()
    back.forget("00000")
    back.save(path)
    forget = time.perf_counter() - t0
    ledger = (folder / "model.npz.places").stat().st_size
    print(f"scene model, {places} places: learn+save median first 50 {statistics.median(times[:50]) * 1e3:.1f} ms, "
          f"last 50 {statistics.median(times[-50:]) * 1e3:.1f} ms; load {load * 1e3:.1f} ms "
          f"(model {Path(path).stat().st_size / 1e3:.0f} kB; ledger {ledger / 1e6:.1f} MB, not read); "
          f"forget one place (replay + save) {forget:.2f} s")


def norms(answers: int, folder: Path) -> None:
    path = folder / "kb.yaml"
    kb = NormKB()
    kb.write_ahead(path)
    actions = kb.read.actions
    rng = np.random.default_rng(0)
    for i in range(answers):
        kb.add_evidence(Evidence(f"ev-{i:07d}", f"room{i % 20}", actions[i % 6], "P", bool(rng.random() < 0.7),
                                 "human", f"{i // 30:05d}", "2026-12-23T00:00:00"))
    kb.save(path)
    t0 = time.perf_counter()
    back = NormKB.load(path)
    load = time.perf_counter() - t0
    back.write_ahead(path)
    t0 = time.perf_counter()
    back.add_answer("room1", "walk", "P", True, location="new")
    one = time.perf_counter() - t0
    t0 = time.perf_counter()
    back.corrections.forget_place("00000")
    back.save(path)
    forget = time.perf_counter() - t0
    print(f"norms, {answers} answers: one more answer {one * 1e3:.2f} ms, load {load * 1e3:.1f} ms, "
          f"forget one place (replay + save) {forget:.2f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--places", type=int, default=1000, help="0: the norms only")
    ap.add_argument("--answers", type=int, default=30000)
    args = ap.parse_args()
    print(describe())
    with tempfile.TemporaryDirectory() as tmp:
        if args.places:
            scene_model(args.places, Path(tmp))
        norms(args.answers, Path(tmp))


if __name__ == "__main__":
    main()
