"""Perception benchmarks: per-location compute, training time vs classes, memory per class.

1. Per-location compute for a 20 s clip at the default sampling (PanSource: 2 frames/s, 40
   frames of 320x240, over 3 photos of ../shared/data/scenes/places365_rooms; random photos
   when that folder is absent): extraction, prediction, Agg-Var clustering, pseudo-rehearsal +
   training, on a model that already knows 4 categories. Median of --repeats clips.
2. learn_many time vs the number of learned classes (synthetic 1280-d features, 40 frames per
   location, one location per class), up to --max-classes; twice: with the default
   normalisation of efficientnet_lite0 (projection onto 64 principal directions, so the model
   works in 64-d) and with plain L2 (the model works in all 1280-d: the worst case).
3. Memory per learned class: bytes of the learned arrays (in memory and saved) per class.

Run: python bench/perception_bench.py [--repeats 5] [--max-classes 100]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from machine import describe  # noqa: E402

from perception.cbclpr import CBCLPR  # noqa: E402
from perception.sources import PanSource, list_images  # noqa: E402


def machine() -> str:
    """The machine line every bench prints, plus what torch runs with."""
    import torch

    from perception.extractors import cpu_threads

    return f"{describe()}\ncores usable: {cpu_threads()}; torch {torch.__version__} ({torch.get_num_threads()} threads)"


def model_bytes(m: CBCLPR) -> int:
    arrays = [m.coef_, m.intercept_]
    for c in m.clusters_ + m.prototypes_:
        arrays += [c.centroids, c.counts, c.m2]
    return int(sum(a.nbytes for a in arrays))


def compute_per_location(repeats: int, extractor: str) -> None:
    from perception.extractors import make_extractor

    data = ROOT.parent / "shared/data/scenes/places365_rooms"
    rng = np.random.default_rng(0)
    if data.is_dir():
        cats = {p.name: list_images(p) for p in sorted(data.iterdir()) if p.is_dir()}
        names = sorted(cats)
        def photos(k: int) -> list:  # noqa: E306
            c = names[k % len(names)]
            return [cats[c][i] for i in rng.choice(len(cats[c]), 3, replace=False)]
        where = str(data)
    else:
        def photos(k: int) -> list:  # noqa: E306
            return [rng.integers(0, 255, (256, 256, 3), dtype=np.uint8) for _ in range(3)]
        where = "random photos (places365_rooms not found)"
    t = time.perf_counter()
    ext = make_extractor(extractor)
    print(f"{ext.name} built in {time.perf_counter() - t:.2f} s; clips over 3 photos of {where}")
    ext.embed([np.zeros((240, 320, 3), np.uint8)] * 8)  # warm-up (TorchScript's first runs)
    model = CBCLPR(extractor=ext.name, seed=0)
    for k in range(4):
        model.learn_many(ext.embed([f.image for f in PanSource(photos(k)).frames()]), f"cat{k}")
    rows = {"capture": [], "extract": [], "predict": [], "cluster": [], "train": [], "total": []}
    for r in range(repeats):
        t0 = time.perf_counter()
        frames = [f.image for f in PanSource(photos(4 + r), seed=r).frames()]
        t1 = time.perf_counter()
        X = ext.embed(frames)
        t2 = time.perf_counter()
        model.predict(X)
        t3 = time.perf_counter()
        model.learn_many(X, f"cat{(4 + r) % 6}")
        rows["capture"].append(t1 - t0)
        rows["extract"].append(t2 - t1)
        rows["predict"].append(t3 - t2)
        rows["cluster"].append(model.last_timing_["cluster"])
        rows["train"].append(model.last_timing_["train"])
        rows["total"].append(rows["extract"][-1] + rows["predict"][-1] + rows["cluster"][-1] + rows["train"][-1])
    print(f"per-location compute, {len(frames)} frames ({repeats} clips, median s; capture = the simulated camera's crops, not compute):")
    for k, v in rows.items():
        print(f"  {k:8s} {statistics.median(v):.3f}  (min {min(v):.3f}, max {max(v):.3f})")


def scaling(max_classes: int, normalization: str) -> None:
    rng = np.random.default_rng(1)
    dim = 1280
    centres = rng.normal(size=(max_classes, dim))
    extractor = "efficientnet_lite0" if normalization != "l2" else "synthetic"
    model = CBCLPR(extractor=extractor, normalization=normalization, distance_threshold=1.0, seed=0)
    print(f"\nlearn_many time vs learned classes (synthetic 1280-d, normalization {normalization!r}; "
          "40 frames per location; cluster / train s):")
    marks = sorted({1, 2, 5, 10, 20, 50, max_classes} & set(range(1, max_classes + 1)))
    per_class = []
    for k in range(max_classes):
        X = centres[k] + 0.3 * rng.normal(size=(40, dim))
        t = time.perf_counter()
        model.learn_many(X, f"c{k}")
        total = time.perf_counter() - t
        if k + 1 in marks:
            per_class.append((k + 1, total))
            print(f"  {k + 1:4d} classes: {total:.3f} s (cluster {model.last_timing_['cluster']:.3f}, train {model.last_timing_['train']:.3f}), centroids {len(model.counts_)}")
    (k1, t1), (k2, t2) = per_class[-2], per_class[-1]
    print(f"  growth {k1}->{k2} classes: x{t2 / max(t1, 1e-9):.2f} time for x{k2 / k1:.2f} classes (linear would be x{k2 / k1:.2f})")
    print(f"  the model works in {model.zdim_}-d")
    mem = model_bytes(model)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.npz"
        model.save(str(path))
        size = path.stat().st_size
    n = len(model.classes_)
    print(f"memory: {mem / n / 1024:.1f} KiB per class in memory ({mem / 1e6:.2f} MB for {n} classes, "
          f"{len(model.counts_) / n:.1f} centroids per class, diagonal covariances); saved file {size / n / 1024:.1f} KiB per class")


from perception.extractors import DEFAULT_SPACE  # noqa: E402  (light: no torch until one is built)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--max-classes", type=int, default=100)
    ap.add_argument("--skip-extract", action="store_true", help="only the synthetic scaling and memory parts")
    ap.add_argument("--extractors", nargs="*", default=[DEFAULT_SPACE, "efficientnet_lite0"],
                    help="feature spaces whose per-location compute is measured")
    args = ap.parse_args()
    print(machine())
    if not args.skip_extract:
        for name in args.extractors:
            compute_per_location(args.repeats, name)
    scaling(args.max_classes, "auto")
    scaling(args.max_classes, "l2")
    return 0


if __name__ == "__main__":
    sys.exit(main())
