"""A fixed feature normalisation per extractor, from generic data (never the scenes the robot
will see): x -> L2-normalise(((x - mean) @ components.T) * scale), parts optional.

Raw CNN features are all positive and dominated by a few high-variance directions, so raw
Euclidean distances separate room types poorly. The default for `efficientnet_lite0` is
"pca_l2": subtract the mean feature of scene15_indoor (a dataset disjoint from
places365_rooms; `perception/data/efficientnet_lite0_stats.npz`, made by
`bench/perception_stats.py`), project onto its top 64 principal directions (the rest is mostly
noise for telling rooms apart) and L2-normalise, which makes the threshold D scale-free.
"center_l2" is the same without the projection. PCA whitening ("whiten", `fit_whitening`) is
supported but measured worse (docs/perception.md), so no whitening statistics ship. An extractor
without statistics gets plain L2 normalisation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from normbot.errors import PerceptionError

DATA_DIR = Path(__file__).with_name("data")


def l2_normalize(Z: np.ndarray) -> np.ndarray:
    """Rows of Z (or the vector Z) scaled to unit Euclidean length; all-zero rows stay zero."""
    return Z / np.maximum(np.linalg.norm(Z, axis=-1, keepdims=True), 1e-12)


@dataclass
class FeatureTransform:
    """x -> L2-normalise(((x - mean) @ components.T) * scale); identity parts where None."""

    mean: np.ndarray | None = None
    components: np.ndarray | None = None  # [k, d]
    scale: np.ndarray | None = None  # [k]
    kind: str = "l2"

    @property
    def out_dim(self) -> int | None:
        """Output dimension, or None when it equals the input's."""
        return None if self.components is None else int(self.components.shape[0])

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Transform rows of X [n, d] (float64 out)."""
        Z = np.asarray(X, dtype=np.float64)
        if self.mean is not None:
            if Z.shape[-1] != self.mean.shape[0]:
                raise PerceptionError(
                    f"features have {Z.shape[-1]} dimensions but the model expects {self.mean.shape[0]}; "
                    "were they made by another extractor?"
                )
            Z = Z - self.mean
        if self.components is not None:
            Z = Z @ self.components.T
        if self.scale is not None:
            Z = Z * self.scale
        return l2_normalize(Z)

    def arrays(self) -> dict[str, np.ndarray]:
        """The transform's arrays, for saving (absent parts omitted)."""
        out = {}
        for key in ("mean", "components", "scale"):
            v = getattr(self, key)
            if v is not None:
                out[f"transform_{key}"] = v
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], kind: str) -> "FeatureTransform":
        """Inverse of `arrays`."""
        get = lambda k: arrays.get(f"transform_{k}")  # noqa: E731
        return cls(get("mean"), get("components"), get("scale"), kind)


def fit_whitening(F: np.ndarray, n_components: int = 128, shrinkage: float = 0.1) -> FeatureTransform:
    """PCA whitening of features F [n, d]: the top `n_components` directions, each scaled by
    1 / sqrt(eigenvalue + shrinkage * mean eigenvalue of those kept)."""
    F = np.asarray(F, dtype=np.float64)
    mean = F.mean(axis=0)
    _, sv, vt = np.linalg.svd(F - mean, full_matrices=False)
    k = min(n_components, len(sv))
    ev = sv[:k] ** 2 / len(F)
    scale = 1.0 / np.sqrt(ev + shrinkage * ev.mean())
    return FeatureTransform(mean, vt[:k], scale, "whiten")


def shipped_stats(extractor: str) -> dict[str, np.ndarray] | None:
    """The statistics file shipped for `extractor`, or None (read once per file version)."""
    path = DATA_DIR / f"{extractor}_stats.npz"
    if not path.is_file():
        return None
    return _read_stats(str(path), path.stat().st_mtime_ns)


@lru_cache(maxsize=8)
def _read_stats(path: str, mtime_ns: int) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def transform_for(extractor: str, kind: str = "auto") -> FeatureTransform:
    """The normalisation to use for an extractor's features.

    kind: "auto" (the first whose statistics ship for the extractor of: "pca_l2", "whiten",
    "center_l2"; else "l2"), "pca_l2" (subtract the shipped mean, project onto the shipped
    principal directions, L2), "whiten", "center_l2" (subtract the shipped mean, L2), "l2".
    """
    if kind == "l2":
        return FeatureTransform(kind="l2")
    stats = shipped_stats(extractor)
    if stats is None:
        if kind == "auto":
            return FeatureTransform(kind="l2")
        raise PerceptionError(
            f"normalisation {kind!r} needs statistics for {extractor!r} "
            f"({DATA_DIR / (extractor + '_stats.npz')}); use 'l2' or make them with bench/perception_stats.py"
        )
    if kind == "auto":
        kind = "pca_l2" if "pca_components" in stats else "whiten" if "components" in stats else "center_l2"
    if kind == "pca_l2":
        if "pca_components" not in stats:
            raise PerceptionError(f"no principal directions ship for {extractor!r}; use center_l2 or l2")
        return FeatureTransform(
            stats["mean"].astype(np.float64), stats["pca_components"].astype(np.float64), None, "pca_l2"
        )
    if kind == "whiten":
        if "components" not in stats:
            raise PerceptionError(f"no whitening statistics ship for {extractor!r}; use center_l2 or l2")
        return FeatureTransform(
            stats["mean"].astype(np.float64),
            stats["components"].astype(np.float64),
            stats["scale"].astype(np.float64),
            "whiten",
        )
    if kind == "center_l2":
        return FeatureTransform(stats["mean"].astype(np.float64), kind="center_l2")
    raise PerceptionError(f"unknown normalisation {kind!r}; use auto, pca_l2, whiten, center_l2 or l2")
