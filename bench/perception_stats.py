"""Compute the fixed feature statistics shipped in perception/data/<extractor>_stats.npz.

Uses scene15_indoor only (greyscale photos made RGB; a dataset disjoint from places365_rooms,
which the evaluation uses), so that nothing about the evaluation's scenes tunes the model.
Each photo gives 4 pan crops (PanSource at 0.2 frames/s). Written:

- `mean`: the mean feature (the centre of every normalisation);
- `pca_components` [64, dim]: the top principal directions of the centred features, for the
  `pca_l2` normalisation (centre, project, L2), the default when present;
- per normalisation kind K in (center_l2, pca_l2):
  - `spread_K`: the mean distance of a 3-photo clip's frames to its pooled vector;
  - `D_K`: the equal-error point between distances of pooled 3-photo clips of the same
    category and of different categories (2000 random pairs each);
  - `beta_K`: the `calibration_beta` of CBCL-PR that maximises min(new-, known-category
    accuracy) in simulated scene15 tours (5 categories x 2 locations of 3 photos), run with
    the real `CBCLPR` class.

Run: python bench/perception_stats.py [--data DIR] [--cache FILE.npz] [--out-dir DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import describe  # noqa: E402

from perception import normalize  # noqa: E402
from perception.normalize import l2_normalize  # noqa: E402
from perception.cbclpr import CBCLPR, UNKNOWN  # noqa: E402

PCA_COMPONENTS = 64
BETAS = np.round(np.arange(0.70, 0.961, 0.02), 2)


def photo_features(data: Path, extractor: str, cache: Path | None) -> tuple[np.ndarray, np.ndarray]:
    """[n_photos, 4, dim] features of 4 pan crops per photo, and the photos' categories."""
    if cache is not None and cache.is_file():
        with np.load(cache, allow_pickle=False) as z:
            return z["F"].astype(np.float64), z["labels"]
    from perception.extractors import make_extractor
    from perception.sources import PanSource, list_images

    ext = make_extractor(extractor)
    labels, feats = [], []
    for cat in sorted(p.name for p in data.iterdir() if p.is_dir()):
        for photo in list_images(data / cat):
            feats.append(ext.embed([f.image for f in PanSource([photo], fps=0.2).frames()]))
            labels.append(cat)
    F, y = np.stack(feats).astype(np.float64), np.array(labels)
    if cache is not None:
        np.savez(cache, F=F.astype(np.float32), labels=y)
    return F, y


def tour_accuracy(F: np.ndarray, y: np.ndarray, kind: str, beta: float, tours: int, seed: int, extractor: str) -> tuple[float, float]:
    """New- and known-category accuracy of CBCLPR(normalization=kind, calibration_beta=beta)
    over simulated tours of 5 categories x 2 locations of 3 photos (12 frames each)."""
    rng = np.random.default_rng(seed)
    cats = sorted(set(y))
    by = {c: np.where(y == c)[0] for c in cats}
    new, known = [], []
    for t in range(tours):
        chosen = rng.choice(cats, min(5, len(cats)), replace=False)
        locs = []
        for c in chosen:
            ph = rng.choice(by[c], 6, replace=False)
            locs += [(c, ph[:3]), (c, ph[3:])]
        model = CBCLPR(extractor=extractor, normalization=kind, calibration_beta=beta, seed=t)
        seen: set[str] = set()
        for i in rng.permutation(len(locs)):
            c, ph = locs[i]
            X = F[ph].reshape(-1, F.shape[-1])
            pred = model.predict(X)
            (known if c in seen else new).append(pred == (c if c in seen else UNKNOWN))
            model.learn_many(X, c)
            seen.add(c)
    return float(np.mean(new)), float(np.mean(known))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "shared/data/scenes/scene15_indoor"))
    ap.add_argument("--extractor", default="efficientnet_lite0")
    ap.add_argument("--cache", default=None, help="features cache (.npz), written if absent")
    ap.add_argument("--out-dir", default=str(normalize.DATA_DIR), help="where <extractor>_stats.npz goes")
    ap.add_argument("--tours", type=int, default=60, help="simulated tours per beta")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(describe())
    t0 = time.perf_counter()
    F, y = photo_features(Path(args.data), args.extractor, Path(args.cache) if args.cache else None)
    print(f"{args.extractor}: {len(y)} photos of {args.data} ({F.shape[1]} crops each), {time.perf_counter() - t0:.1f} s")
    dim = F.shape[-1]
    mean = F.reshape(-1, dim).mean(axis=0)
    _, _, vt = np.linalg.svd(F.reshape(-1, dim) - mean, full_matrices=False)
    stats: dict[str, np.ndarray] = {
        "mean": mean.astype(np.float32),
        "pca_components": vt[:PCA_COMPONENTS].astype(np.float32),
        "n_photos": np.int64(len(y)),
    }
    out = Path(args.out_dir) / f"{args.extractor}_stats.npz"
    normalize.DATA_DIR = Path(args.out_dir)  # the CBCLPR runs below read the file written here
    rng = np.random.default_rng(args.seed)
    cats = sorted(set(y))
    by = {c: np.where(y == c)[0] for c in cats}
    for kind in ("center_l2", "pca_l2"):
        transform = normalize.FeatureTransform(
            mean, vt[:PCA_COMPONENTS] if kind == "pca_l2" else None, None, kind
        )

        def clip(c: str) -> tuple[np.ndarray, np.ndarray]:
            Z = transform(F[rng.choice(by[c], 3, replace=False)].reshape(-1, dim))
            return Z, l2_normalize(Z.mean(axis=0))

        spread = float(np.mean([np.linalg.norm(Z - m, axis=1).mean() for Z, m in (clip(str(rng.choice(cats))) for _ in range(500))]))
        same, diff = [], []
        for _ in range(2000):
            a, b = rng.choice(cats, 2, replace=False)
            same.append(np.linalg.norm(clip(a)[1] - clip(a)[1]))
            diff.append(np.linalg.norm(clip(a)[1] - clip(b)[1]))
        same_a, diff_a = np.array(same), np.array(diff)
        grid = np.linspace(0.0, 2.0, 2001)
        D = float(grid[int(np.argmin([abs((same_a >= g).mean() - (diff_a < g).mean()) for g in grid]))])
        stats[f"spread_{kind}"], stats[f"D_{kind}"] = np.float64(spread), np.float64(D)
        np.savez(out, **stats)  # what the tours below calibrate from
        print(f"\n{kind}: same-category clip distance median {np.median(same_a):.3f}, other {np.median(diff_a):.3f}")
        print(f"  D (equal-error) {D:.3f} (errors {(same_a >= D).mean():.3f} / {(diff_a < D).mean():.3f}); "
              f"spread {spread:.3f}; D / spread {D / spread:.3f}")
        rows = []
        for beta in BETAS:
            acc = tour_accuracy(F, y, kind, float(beta), args.tours, args.seed, args.extractor)
            rows.append((min(acc), float(beta), acc))
            print(f"  beta {beta:.2f}: new {acc[0]:.3f}  known {acc[1]:.3f}", flush=True)
        best = max(rows)
        stats[f"beta_{kind}"] = np.float64(best[1])
        print(f"  chosen beta {best[1]:.2f} (new {best[2][0]:.3f}, known {best[2][1]:.3f})")
    np.savez(out, **stats)
    print(f"\nwrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
