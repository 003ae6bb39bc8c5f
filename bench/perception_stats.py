"""Compute the fixed feature statistics shipped in perception/data/<extractor>_stats.npz.

Uses scene15_indoor only (greyscale photos made RGB; a dataset disjoint from places365_rooms,
which the evaluation uses), so that nothing about the evaluation's scenes tunes the model:

- mean: the mean feature of the photos (the centre for `center_l2` normalisation);
- spread_center_l2: the mean distance of a 3-photo clip's frames to its pooled vector;
- D_center_l2: the threshold D, the equal-error point between distances of pooled 3-photo
  clips of the same category and of different categories (2000 random pairs each), after
  centring + L2 normalisation; the distance test of CBCL-PR uses the same pooling.

Run: python bench/perception_stats.py [--data ../shared/data/scenes/scene15_indoor]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from perception.extractors import make_extractor  # noqa: E402
from perception.sources import PanSource, list_images  # noqa: E402


def l2(Z: np.ndarray) -> np.ndarray:
    return Z / np.linalg.norm(Z, axis=-1, keepdims=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "shared/data/scenes/scene15_indoor"))
    ap.add_argument("--extractor", default="efficientnet_lite0")
    ap.add_argument("--out", default=None)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    data = Path(args.data)
    ext = make_extractor(args.extractor)
    labels, feats = [], []
    t0 = time.perf_counter()
    for cat in sorted(p.name for p in data.iterdir() if p.is_dir()):
        for photo in list_images(data / cat):
            frames = [f.image for f in PanSource([photo], fps=0.2).frames()]  # 4 pan crops per photo
            feats.append(ext.embed(frames))
            labels.append(cat)
    F = np.stack(feats).astype(np.float64)  # [n_photos, 4, dim]
    y = np.array(labels)
    mean = F.reshape(-1, F.shape[-1]).mean(axis=0)
    rng = np.random.default_rng(args.seed)
    cats = sorted(set(labels))
    by = {c: np.where(y == c)[0] for c in cats}

    def clip(c: str) -> np.ndarray:
        ph = rng.choice(by[c], 3, replace=False)
        return l2(l2(F[ph].reshape(-1, F.shape[-1]) - mean).mean(axis=0))

    spreads = []
    for _ in range(500):
        c = cats[int(rng.integers(len(cats)))]
        ph = rng.choice(by[c], 3, replace=False)
        Z = l2(F[ph].reshape(-1, F.shape[-1]) - mean)
        spreads.append(np.linalg.norm(Z - l2(Z.mean(axis=0)), axis=1).mean())
    spread = float(np.mean(spreads))
    same, diff = [], []
    for _ in range(2000):
        a, b = rng.choice(cats, 2, replace=False)
        same.append(np.linalg.norm(clip(a) - clip(a)))
        diff.append(np.linalg.norm(clip(a) - clip(b)))
    same_a, diff_a = np.array(same), np.array(diff)
    grid = np.linspace(0.0, 2.0, 2001)
    err = [abs((same_a >= g).mean() - (diff_a < g).mean()) for g in grid]
    D = float(grid[int(np.argmin(err))])
    out = Path(args.out or Path(__file__).resolve().parents[1] / f"perception/data/{args.extractor}_stats.npz")
    np.savez(out, mean=mean.astype(np.float32), D_center_l2=np.float64(D), spread_center_l2=np.float64(spread), n_photos=np.int64(len(y)))
    print(f"{args.extractor}: {len(y)} photos of {data} in {time.perf_counter() - t0:.1f} s")
    print(f"same-category clip distance median {np.median(same_a):.3f}, other-category {np.median(diff_a):.3f}")
    print(f"D (equal-error) = {D:.3f}; errors there: {(same_a >= D).mean():.3f} / {(diff_a < D).mean():.3f}")
    print(f"mean frame distance to the pooled clip (spread) = {spread:.3f}; D / spread = {D / spread:.3f}")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
