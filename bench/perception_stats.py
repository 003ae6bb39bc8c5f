"""Compute the fixed feature statistics shipped in perception/data/<feature space>_stats.npz.

Uses scene15_indoor only (greyscale photos made RGB; a dataset disjoint from places365_rooms,
which the evaluation uses), so that nothing about the evaluation's scenes tunes the model.
Each photo gives 4 pan crops (PanSource at 0.2 frames/s; bench/scene_features.py caches them).
For one network and one kind of features (pooled, posterior, both: a feature space such as
`efficientnet_lite2_both`), written:

- `mean`: the mean feature (the centre of every normalisation);
- `pca_components` [k, dim]: the top principal directions of the centred features (k = 64, 128
  for `both`), for the `pca_l2` normalisation (centre, project, L2), the default when present.
  For `both`, the two blocks (pooled, posterior) are first scaled to the same mean energy, so
  neither drowns the other; the scales are folded into the components. With `--wccn` (not
  in the shipped statistics: no gain in `eval scenes`, docs/perception.md), within-category
  whitening (WCCN, `within_category_whitening`) is folded in too: (S_w + lambda I)^(-1/2), S_w
  the within-category scatter of the projected, L2-normalised photos (scene15's labels only);
  D, spread and the betas below are then measured on the half of each category's photos the
  whitening was not fitted on, so that they see the metric as unseen photos will;
- per normalisation kind K in (center_l2, pca_l2):
  - `spread_K`: the mean distance of a 3-photo clip's frames to its pooled vector;
  - `D_K`: the equal-error point between distances of pooled 3-photo clips of the same
    category and of different categories (2000 random pairs each);
  - `half_K`: the median split-half distance of 3-photo 40-frame pan clips; D_K / half_K is
    CBCL-PR's r_h, its threshold while one category is learned (geometric calibration);
- `beta_R_pca_l2`, per calibration rule R (geometric, median): the `calibration_beta` of
  CBCL-PR that maximises min(new-, known-category accuracy), averaged over simulated scene15
  tours of 3- and of 5-photo locations (5 categories x 2 locations, 40-frame pan clips made of
  the cached crops), run with the real `CBCLPR` class.

Run: python bench/perception_stats.py [--extractor efficientnet_lite2] [--features both|all]
     [--cache-dir DIR] [--data DIR] [--out-dir DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import describe  # noqa: E402
from scene_features import CROPS, photo_features  # noqa: E402

from perception import normalize  # noqa: E402
from perception.cbclpr import CBCLPR, UNKNOWN, split_half_distance  # noqa: E402
from perception.sources import pan_plan  # noqa: E402
from perception.extractors import FEATURES, feature_space  # noqa: E402
from perception.normalize import l2_normalize  # noqa: E402

PCA_COMPONENTS = {"pooled": 64, "posterior": 64, "both": 128}
TOUR_PHOTOS = (3, 5)
WCCN_SHRINKAGE = 3.0  # lambda of --wccn, in units of the mean within-category variance (1-5 measure alike)


def fit_pca(F: np.ndarray, block: int | None, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(mean, components [k, d]) of feature rows F; with `block` (the pooled part's width of a
    `both` feature), each block is scaled to unit mean squared norm before the PCA and the
    scales are folded into the components, so (x - mean) @ components.T is the projection of
    the balanced features."""
    mean = F.mean(axis=0)
    C = F - mean
    scale = np.ones(F.shape[1])
    if block is not None:
        scale[:block] = 1.0 / np.sqrt((C[:, :block] ** 2).sum(axis=1).mean())
        scale[block:] = 1.0 / np.sqrt((C[:, block:] ** 2).sum(axis=1).mean())
    _, _, vt = np.linalg.svd(C * scale, full_matrices=False)
    return mean, vt[:k] * scale


def within_category_whitening(Z: np.ndarray, y: np.ndarray, shrinkage: float) -> np.ndarray:
    """W [k, k] = (S_w + shrinkage * mean(diag S_w) * I)^(-1/2), S_w the within-category scatter
    of the photos' L2-normalised mean crops Z [n, views, k] (labels y): the directions along
    which photos of one room type differ are shrunk, those that tell room types apart kept
    (within-class covariance normalisation, WCCN). It only uses labels of the statistics'
    own photos (scene15_indoor), never the evaluation's."""
    M = l2_normalize(Z.mean(axis=1))
    S = np.zeros((M.shape[1], M.shape[1]))
    for c in sorted(set(y)):
        D = M[y == c] - M[y == c].mean(axis=0)
        S += D.T @ D
    S /= len(M)
    w, V = np.linalg.eigh(S + shrinkage * np.trace(S) / len(S) * np.eye(len(S)))
    return (V / np.sqrt(w)) @ V.T


def pan_order(photos: int) -> np.ndarray:
    """Which photo each frame of a default 40-frame PanSource clip over `photos` photos shows."""
    return np.array([v.photo for v in pan_plan([(256, 256)] * photos, duration_s=20.0, fps=2.0, aspect=4 / 3, seed=0)])


def pan_clip(F: np.ndarray, ph: np.ndarray, order: np.ndarray) -> np.ndarray:
    """A clip's frames [len(order), d] from the cached crops F [n, 4, d] of photos `ph`, in the
    order a pan shows them (the k-th frame on a photo takes its crop k mod 4), so that the
    clip's split halves see the photos as a real sweep's do."""
    seen = np.zeros(len(ph), dtype=np.int64)
    rows = []
    for j in order:
        rows.append(F[ph[j], seen[j] % F.shape[1]])
        seen[j] += 1
    return np.array(rows)


def tour_accuracy(F: np.ndarray, y: np.ndarray, kind: str, beta: float, tours: int, seed: int, extractor: str,
                  photos: int = 3, calibration: str = "geometric") -> tuple[float, float]:
    """New- and known-category accuracy of CBCLPR(normalization=kind, calibration_beta=beta)
    over simulated tours of 5 categories x 2 locations, each a 40-frame pan over `photos`
    photos (their cached crops). The linear layer is not trained (epochs=0): it plays no part
    in the unknown test or the prototype labels, and this keeps the search fast."""
    rng = np.random.default_rng(seed)
    order = pan_order(photos)
    cats = sorted(set(y))
    by = {c: np.where(y == c)[0] for c in cats}
    new, known = [], []
    for t in range(tours):
        chosen = rng.choice(cats, min(5, len(cats)), replace=False)
        locs = []
        for c in chosen:
            ph = rng.choice(by[c], 2 * photos, replace=False)
            locs += [(c, ph[:photos]), (c, ph[photos:])]
        model = CBCLPR(extractor=extractor, normalization=kind, calibration_beta=beta, calibration=calibration,
                       epochs=0, seed=t)
        seen: set[str] = set()
        for i in rng.permutation(len(locs)):
            c, ph = locs[i]
            X = pan_clip(F, ph, order)
            pred = model.predict(X)
            (known if c in seen else new).append(pred == (c if c in seen else UNKNOWN))
            model.learn_many(X, c)
            seen.add(c)
    return float(np.mean(new)), float(np.mean(known))


def search_beta(F: np.ndarray, y: np.ndarray, kind: str, name: str, calibration: str, tours: int, seed: int) -> float:
    """The beta maximising min(new, known) averaged over tours of 3- and 5-photo locations: a
    coarse grid, then steps of 0.01 around its best."""
    lo, hi = (0.5, 1.3) if calibration == "geometric" else (0.5, 1.0)
    scores: dict[float, tuple[float, list[tuple[float, float]]]] = {}

    def score(beta: float) -> float:
        beta = round(beta, 2)
        if beta not in scores:
            accs = [tour_accuracy(F, y, kind, beta, tours, seed, name, photos, calibration) for photos in TOUR_PHOTOS]
            scores[beta] = (float(np.mean([min(a) for a in accs])), accs)
            print(f"  {calibration} beta {beta:.2f}: " + "  ".join(
                f"{p} photos new {a[0]:.3f} known {a[1]:.3f}" for p, a in zip(TOUR_PHOTOS, accs)), flush=True)
        return scores[beta][0]

    coarse = max(np.arange(lo, hi + 1e-9, 0.05), key=score)
    best = max(np.arange(coarse - 0.04, coarse + 0.041, 0.01), key=score)
    print(f"  chosen {calibration} beta {best:.2f} (mean min(new, known) over {TOUR_PHOTOS} photos: {scores[round(best, 2)][0]:.3f})")
    return round(float(best), 2)


def make_stats(F: np.ndarray, y: np.ndarray, name: str, features: str, block: int | None, out: Path,
               tours: int, seed: int, calibrations: tuple[str, ...] = ("geometric", "median"),
               shrinkage: float | None = None) -> dict[str, np.ndarray]:
    """Compute, print and write the statistics of one feature space (see the module docstring)."""
    dim = F.shape[-1]
    rows = F.reshape(-1, dim)
    mean, components = fit_pca(rows, block, PCA_COMPONENTS[features])
    stats: dict[str, np.ndarray] = {
        "mean": mean.astype(np.float32),
        "pca_components": components.astype(np.float32),
        "n_photos": np.int64(len(y)),
    }
    # With WCCN, the whitening is fitted on one half of each category's photos and D, spread and
    # beta are measured on the other half, so that they see the metric as unseen photos will;
    # the shipped whitening is then fitted on all the photos.
    search = np.ones(len(y), dtype=bool)
    search_components = shipped_components = components
    if shrinkage:
        project = lambda G, C: l2_normalize((G.reshape(-1, dim) - mean) @ C.T).reshape(len(G), G.shape[1], -1)  # noqa: E731
        rank = np.zeros(len(y), dtype=np.int64)
        for c in sorted(set(y)):
            rank[y == c] = np.arange((y == c).sum())
        search = rank % 2 == 1
        W_fit = within_category_whitening(project(F[~search], components), y[~search], shrinkage)
        search_components = W_fit @ components
        shipped_components = within_category_whitening(project(F, components), y, shrinkage) @ components
        stats["wccn_shrinkage"] = np.float64(shrinkage)
        print(f"\n{name}: within-category whitening (lambda {shrinkage}) fitted on {int((~search).sum())} photos; "
              f"D, spread and beta measured on the other {int(search.sum())}")
    Fs, ys = F[search], y[search]
    rng = np.random.default_rng(seed)
    cats = sorted(set(ys))
    by = {c: np.where(ys == c)[0] for c in cats}
    stats["pca_components"] = search_components.astype(np.float32)  # what the tours below read
    order = pan_order(3)
    for kind in ("center_l2", "pca_l2"):
        transform = normalize.FeatureTransform(mean, search_components if kind == "pca_l2" else None, None, kind)

        def clip(c: str) -> tuple[np.ndarray, np.ndarray]:
            Z = transform(Fs[rng.choice(by[c], 3, replace=False)].reshape(-1, dim))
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
        half = float(np.median([split_half_distance(transform(pan_clip(Fs, rng.choice(by[str(rng.choice(cats))], 3, replace=False), order)))
                                for _ in range(500)]))
        stats[f"spread_{kind}"], stats[f"D_{kind}"], stats[f"half_{kind}"] = np.float64(spread), np.float64(D), np.float64(half)
        np.savez(out, **stats)  # what the tours below calibrate from
        print(f"\n{name}, {kind}: same-category clip distance median {np.median(same_a):.3f}, other {np.median(diff_a):.3f}")
        print(f"  D (equal-error) {D:.3f} (errors {(same_a >= D).mean():.3f} / {(diff_a < D).mean():.3f}); "
              f"spread {spread:.3f}; D / spread {D / spread:.3f}; split-half {half:.3f}; D / split-half {D / half:.3f}")
        for calibration in calibrations if kind == "pca_l2" else ():
            beta = search_beta(Fs, ys, kind, name, calibration, tours, seed)
            stats[f"beta_{calibration}_{kind}"] = np.float64(beta)
    stats["pca_components"] = shipped_components.astype(np.float32)
    np.savez(out, **stats)
    return stats


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "shared/data/scenes/scene15_indoor"))
    ap.add_argument("--extractor", default="efficientnet_lite0", help="the network (efficientnet_lite0, _lite1, _lite2)")
    ap.add_argument("--features", default="all", choices=(*FEATURES, "all"), help="which feature space(s)")
    ap.add_argument("--cache-dir", default=None, help="folder for the features cache (.npz), written if absent")
    ap.add_argument("--out-dir", default=str(normalize.DATA_DIR), help="where <feature space>_stats.npz goes")
    ap.add_argument("--tours", type=int, default=40, help="simulated tours per beta and photo count")
    ap.add_argument("--calibrations", nargs="*", default=["geometric", "median"], help="rules to find beta for")
    ap.add_argument("--wccn", type=float, default=0.0, metavar="LAMBDA", nargs="?", const=WCCN_SHRINKAGE,
                    help=f"add within-category whitening after the PCA, shrinkage LAMBDA (default {WCCN_SHRINKAGE}); "
                         "measured no better in eval scenes, so the shipped statistics have none")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(describe())
    t0 = time.perf_counter()
    PF = photo_features(Path(args.data), args.extractor, Path(args.cache_dir) if args.cache_dir else None, mirrored=False)
    print(f"{args.extractor}: {len(PF.labels)} photos of {args.data}, {time.perf_counter() - t0:.1f} s")
    normalize.DATA_DIR = Path(args.out_dir)  # the CBCLPR runs read the files written here
    for features in FEATURES if args.features == "all" else (args.features,):
        name = feature_space(args.extractor, features)
        F = PF.features(features)[:, CROPS]
        block = PF.pooled.shape[-1] if features == "both" else None
        out = Path(args.out_dir) / f"{name}_stats.npz"
        make_stats(F, PF.labels, name, features, block, out, args.tours, args.seed, tuple(args.calibrations),
                   args.wccn or None)
        print(f"wrote {out} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
