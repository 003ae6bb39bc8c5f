"""The plug-in shapes of perception: frames, frame sources and feature extractors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Protocol, Sequence, runtime_checkable

import numpy as np

#: Seconds of a place's clip, the head sweep that takes its frames (the paper: about 20 s).
CLIP_S = 20.0


@dataclass(frozen=True)
class Frame:
    """One RGB camera frame: `image` is uint8 [height, width, 3]; `t` is seconds from the clip start."""

    image: np.ndarray
    t: float
    origin: str = ""  # where it came from (a file path, "camera", ...), for messages and logs


@runtime_checkable
class FrameSource(Protocol):
    """Yields RGB uint8 frames with timestamps (an image folder, a video, a webcam, a pan sweep)."""

    name: str

    def frames(self) -> Iterator[Frame]: ...


@runtime_checkable
class FeatureExtractor(Protocol):
    """A fixed pretrained network mapping frames to feature vectors.

    `embed` takes a batch of RGB uint8 images and returns float32 [n, dimension].
    """

    name: str
    dimension: int
    device: str

    def embed(self, frames: Sequence[np.ndarray]) -> np.ndarray: ...
