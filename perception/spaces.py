"""Feature spaces: what a frame becomes (`FEATURES`), how a space is named, and the frame as a
network takes it (`prepare_frame`, for every runtime).

A feature space is a network and the features it gives: `efficientnet_lite0` for pooled
features (what earlier models were made with), `efficientnet_lite0_posterior`,
`efficientnet_lite0_both`. A saved model names the space it was learned in (extractors.py).
"""

from __future__ import annotations

from typing import Any, Iterator, Sequence

import numpy as np

from normbot.errors import PerceptionError

DEFAULT_EXTRACTOR = "efficientnet_lite2"  # the network; with DEFAULT_FEATURES, what measured best (docs/perception.md)
FEATURES = ("pooled", "posterior", "both")
DEFAULT_FEATURES = "both"
DEFAULT_SPACE = f"{DEFAULT_EXTRACTOR}_{DEFAULT_FEATURES}"  # what make_extractor() and CBCLPR() use
INPUT_SIZE = 224  # of the Places365 networks and EfficientNet-Lite0; Lite1 240, Lite2 260


def feature_space(network: str, features: str = "pooled") -> str:
    """The name of a network's feature space: `network` for pooled features, else
    `network_features` (`efficientnet_lite0_posterior`)."""
    if features not in FEATURES:
        raise PerceptionError(f"unknown features {features!r}; choose one of {', '.join(FEATURES)}")
    return network if features == "pooled" else f"{network}_{features}"


def split_feature_space(name: str) -> tuple[str, str]:
    """Inverse of `feature_space`: (network, features)."""
    for features in FEATURES[1:]:
        if name.endswith(f"_{features}"):
            return name[: -len(features) - 1], features
    return name, "pooled"


def prepare_frame(image: Any, size: int, name: str) -> np.ndarray:
    """Check one RGB uint8 frame and resize it to the network's square input of `size` pixels
    (the whole field of view); `name` (the extractor's) goes into the error."""
    import cv2

    if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3:
        shape = getattr(image, "shape", None)
        raise PerceptionError(f"{name}: expected an RGB image [h, w, 3], got shape {shape}")
    if image.dtype != np.uint8:
        raise PerceptionError(f"{name}: expected uint8 pixels, got {image.dtype}")
    if image.shape[:2] != (size, size):
        shrinking = image.shape[0] > size or image.shape[1] > size
        image = cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR)
    return image


def frame_batches(frames: Sequence[Any], size: int, name: str, batch_size: int) -> Iterator[np.ndarray]:
    """The frames checked and resized (`prepare_frame`), stacked `batch_size` at a time: uint8
    batches [b, size, size, 3], what every runtime's `embed` feeds its network."""
    for i in range(0, len(frames), batch_size):
        yield np.stack([prepare_frame(f, size, name) for f in frames[i : i + batch_size]])
