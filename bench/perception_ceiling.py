"""How separable are room types with a feature extractor? Threshold-free ceilings of the
unknown-scene test, on photos of `<category>/*.jpg` (default: places365_rooms).

Simulates the `eval scenes` protocol on cached features: tours of 5 categories x 2 locations,
a location pooled over P photos (4 pan crops each, or the whole photo), labelled by its nearest
earlier location. For each prediction after the first of a tour it keeps the distance to the
nearest earlier location and whether that location's category is right, and prints:

- `nearest`: revisits whose nearest earlier location has the right category: the most that
  known-category accuracy can reach with a nearest-prototype labeller, whatever D is;
- `balanced`: max over one global D of min(new-, known-category accuracy), D chosen with the
  test labels (an oracle: no calibration can beat it with this test);
- `auc`: P(a first visit's nearest distance > a revisit's).

These are `open_set_diagnostics` of `eval scenes`, computed on the simulated trials.

Part 1 (`--models`, default all three Lite models): for each EfficientNet-Lite model and each
kind of extractor output (pooled, posterior = sqrt of the head's softmax, both), normalised
with the shipped scene15_indoor statistics of that feature space (centre + PCA, legitimate),
at P = 3 and 5 photos, with the 4 pan crops of each photo; and, for the models named by
--flips (Lite0), the same with the crops mirrored as well (test-time flips, twice the
extraction). Part 2 (`--variants`, Lite0 only, slow to
extract): other poolings of the last layer and earlier stages, normalised on the evaluation
data's own mean (peeking at the test set: a reference, not a method). Features are cached
(--cache-dir) so that reruns take seconds.

Run: python bench/perception_ceiling.py [--data DIR] [--cache-dir DIR] [--tours 100] [--models ...] [--variants]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import describe  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from scene_features import CROPS, FLIPPED_CROPS, photo_features  # noqa: E402

from perception.diagnostics import open_set_diagnostics  # noqa: E402
from perception.extractors import FEATURES, feature_space  # noqa: E402
from perception.normalize import l2_normalize, shipped_stats, transform_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[2] / "shared/data/scenes"


def lite0_variants(net: Any, x: Any) -> dict[str, Any]:
    """Pooled features of one normalised batch through EfficientNet-Lite0, several ways."""
    import torch.nn.functional as F

    from perception.arch import LITE0_STAGES

    ends = list(np.cumsum([s[0] for s in LITE0_STAGES]) - 1)
    out = {}
    maps, a = net.activations(x)
    for i in ends[4:6]:
        out[f"stage{ends.index(i) + 1}_gap"] = maps[i].mean((2, 3))
    out["gap"] = a.mean((2, 3))  # what the extractor gives
    out["gem3"] = (a.clamp(min=1e-6) ** 3).mean((2, 3)) ** (1 / 3)
    out["max"] = a.amax((2, 3))
    out["grid2x2"] = F.adaptive_avg_pool2d(a, 2).flatten(1)
    return out


def extract(data: Path, cache: Path | None) -> dict[str, np.ndarray]:
    """Lite0 variants per photo: 4 pan crops + the whole photo, [n, 5, d] per variant (cached)."""
    if cache is not None and cache.is_file():
        with np.load(cache, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    import torch

    from perception.extractors import make_extractor
    from perception.sources import PanSource, list_images, read_image

    ext = make_extractor("efficientnet_lite0", cache=False)  # the network's parts are needed
    net = ext.net
    photos = [(c.name, p) for c in sorted(data.iterdir()) if c.is_dir() for p in list_images(c)]
    feats: dict[str, list[np.ndarray]] = {}
    t0 = time.perf_counter()
    for i, (_, p) in enumerate(photos):
        frames = [f.image for f in PanSource([p], fps=0.2).frames()] + [read_image(p)]
        batch = np.stack([ext.prepare(f) for f in frames])
        x = (torch.from_numpy(batch).permute(0, 3, 1, 2).float() - ext.pixel_mean) / ext.pixel_std  # the extractor's own
        with torch.inference_mode():
            for k, v in lite0_variants(net, x).items():
                feats.setdefault(k, []).append(v.numpy().astype(np.float16))
        if i % 100 == 0:
            print(f"  features: {i}/{len(photos)} photos, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    out = {k: np.stack(v) for k, v in feats.items()}
    out["labels"] = np.array([c for c, _ in photos])
    if cache is not None:
        np.savez(cache, **out)
    return out


def trials(Z: np.ndarray, labels: np.ndarray, views: Any, photos: int, tours: int, seed: int) -> list[tuple[bool, float, bool]]:
    """(revisit, nearest distance, nearest right) of every prediction but a tour's first."""
    rng = np.random.default_rng(seed)
    cats = sorted(set(labels))
    by = {c: np.where(labels == c)[0] for c in cats}
    rows = []
    for _ in range(tours):
        locs = []
        for c in rng.choice(cats, min(5, len(cats)), replace=False):
            ph = rng.choice(by[c], 2 * photos, replace=False)
            locs += [(c, ph[:photos]), (c, ph[photos:])]
        protos: list[np.ndarray] = []
        names: list[str] = []
        for i in rng.permutation(len(locs)):
            c, ph = locs[i]
            m = l2_normalize(Z[ph][:, views].reshape(-1, Z.shape[-1]).mean(axis=0))
            if protos:
                d = np.linalg.norm(np.array(protos) - m, axis=1)
                j = int(d.argmin())
                rows.append((c in names, float(d[j]), names[j] == c))
            protos.append(m)
            names.append(c)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT / "places365_rooms"))
    ap.add_argument("--cache-dir", default=None, help="folder for the features caches (.npz), written if absent")
    ap.add_argument("--tours", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--models", nargs="*", default=["efficientnet_lite0", "efficientnet_lite1", "efficientnet_lite2"])
    ap.add_argument("--flips", nargs="*", default=["efficientnet_lite0"], metavar="MODEL",
                    help="models whose crops are also measured mirrored (test-time flips; twice the extraction)")
    ap.add_argument("--variants", action="store_true", help="also part 2: Lite0 poolings and stages (peeking)")
    args = ap.parse_args()
    print(describe())
    cache_dir = Path(args.cache_dir) if args.cache_dir else None
    data = Path(args.data)
    print(f"{args.data}; {args.tours} tours of 5 categories x 2 locations\n")
    print(f"{'features':<30} {'normalisation':<26} {'views':<12} {'P':>2}  {'nearest':>7} {'balanced':>8} {'auc':>6}")

    def row(name: str, norm: str, Z: np.ndarray, labels: np.ndarray, views: Any, vname: str, photos: int) -> None:
        diag = open_set_diagnostics(trials(Z, labels, views, photos, args.tours, args.seed))
        n, a = diag["nearest_location_accuracy"], diag["distance_auc"]
        b = min(diag["oracle_balanced"]["new_category_accuracy"], diag["oracle_balanced"]["known_category_accuracy"])
        print(f"{name:<30} {norm:<26} {vname:<12} {photos:>2}  {n:7.3f} {b:8.3f} {a:6.3f}", flush=True)

    for network in args.models:
        flips = network in args.flips
        PF = photo_features(data, network, cache_dir, mirrored=flips)
        for features in FEATURES:
            space = feature_space(network, features)
            stats = shipped_stats(space)
            if stats is None:
                print(f"{space:<30} (no shipped statistics: run bench/perception_stats.py --extractor {network})")
                continue
            transform = transform_for(space, "pca_l2")
            Z = transform(PF.features(features).reshape(-1, PF.features(features).shape[-1])).reshape(
                len(PF.labels), PF.pooled.shape[1], -1)
            k = transform.out_dim
            for photos in (3, 5):
                row(space, f"scene15 centre + PCA-{k}", Z, PF.labels, CROPS, "crops", photos)
                if flips:
                    row(space, f"scene15 centre + PCA-{k}", Z, PF.labels, np.r_[CROPS, FLIPPED_CROPS],
                        "crops+flips", photos)
    if not args.variants:
        return 0
    feats = extract(data, cache_dir / f"{data.name}_lite0_variants.npz" if cache_dir else None)
    labels = feats.pop("labels")
    for name, F in feats.items():
        F = F.astype(np.float64)
        row(name, "own mean (peeking)", l2_normalize(F - F.reshape(-1, F.shape[-1]).mean(axis=0)), labels,
            slice(0, 4), "crops", 3)
    own_c = {k: l2_normalize(v.astype(np.float64) - v.astype(np.float64).reshape(-1, v.shape[-1]).mean(axis=0)) for k, v in feats.items()}
    row("stage6+gap", "own mean (peeking)", l2_normalize(np.concatenate([own_c["stage6_gap"], own_c["gap"]], -1)),
        labels, slice(0, 4), "crops", 3)
    return 0


if __name__ == "__main__":
    sys.exit(main())
