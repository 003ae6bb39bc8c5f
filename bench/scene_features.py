"""Cached per-photo features of a `<category>/*.jpg` folder, for the perception benchmarks.

Each photo gives 10 views: 4 pan crops (`PanSource([photo], fps=0.2)`, the kind of frame a
location's clip is made of), the whole photo, and the same 5 mirrored left-right (or only the
first 5, `mirrored=False`). For each
view both outputs of the network are kept: the pooled vector and the square root of its
classifier head's softmax (`features="both"` of the extractor), stored float16 in one `.npz`
per (folder, network) so that reruns take seconds.

    F = photo_features(Path("../shared/data/scenes/places365_rooms"), "efficientnet_lite2", Path("/tmp/cache"))
    F.pooled [n, 10, 1280], F.posterior [n, 10, 1000], F.labels [n], F.paths [n]
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CROPS = slice(0, 4)
FULL = slice(4, 5)
FLIPPED_CROPS = slice(5, 9)
FLIPPED_FULL = slice(9, 10)


@dataclass
class PhotoFeatures:
    """Per-photo features of one network on one folder (see the module docstring)."""

    pooled: np.ndarray
    posterior: np.ndarray
    labels: np.ndarray
    paths: np.ndarray

    def features(self, kind: str) -> np.ndarray:
        """[n, 10, d] float64 features of `kind` (pooled, posterior, both)."""
        if kind == "pooled":
            return self.pooled.astype(np.float64)
        if kind == "posterior":
            return self.posterior.astype(np.float64)
        if kind == "both":
            return np.concatenate([self.pooled, self.posterior], axis=-1).astype(np.float64)
        raise ValueError(f"unknown features {kind!r}")


def photo_features(data: Path, network: str, cache_dir: Path | None, mirrored: bool = True) -> PhotoFeatures:
    """Features of every photo of `data` through `network` (cached in `cache_dir` if given);
    without `mirrored` only the first 5 views (half the time)."""
    cache = None if cache_dir is None else cache_dir / f"{data.name}_{network}{'' if mirrored else '_5v'}.npz"
    full = None if cache_dir is None else cache_dir / f"{data.name}_{network}.npz"  # a superset of the 5 views
    for path in (cache, full):
        if path is not None and path.is_file():
            with np.load(path, allow_pickle=False) as z:
                n = z["pooled"].shape[1] if mirrored else 5
                return PhotoFeatures(z["pooled"][:, :n], z["posterior"][:, :n], z["labels"], z["paths"])
    from perception.extractors import make_extractor
    from perception.sources import PanSource, list_images, read_image

    ext = make_extractor(network, features="both")
    photos = [(c.name, p) for c in sorted(data.iterdir()) if c.is_dir() for p in list_images(c)]
    feats = []
    t0 = time.perf_counter()
    for i, (_, p) in enumerate(photos):
        views = [f.image for f in PanSource([p], fps=0.2).frames()] + [read_image(p)]
        if mirrored:
            views += [np.ascontiguousarray(v[:, ::-1]) for v in views]
        feats.append(ext.embed(views).astype(np.float16))
        if i % 200 == 0:
            print(f"  {network} on {data.name}: {i}/{len(photos)} photos, {time.perf_counter() - t0:.0f} s",
                  file=sys.stderr, flush=True)
    F = np.stack(feats)
    dim = ext.pooled_dimension
    out = PhotoFeatures(F[..., :dim], F[..., dim:], np.array([c for c, _ in photos]), np.array([str(p) for _, p in photos]))
    if cache is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)  # type: ignore[union-attr]
        np.savez(cache, pooled=out.pooled, posterior=out.posterior, labels=out.labels, paths=out.paths)
    return out
