"""Frame sources: RGB uint8 frames with timestamps (the `FrameSource` protocol).

- `ImageFolderSource(folder)`: every image in a folder, in name order, one per second.
- `VideoSource(path, fps=...)` and `WebcamSource(index, fps=..., duration_s=...)`: OpenCV
  `VideoCapture`, sub-sampled to `fps` frames per second of video time.
- `PanSource(photos, ...)`: simulates Pepper's head sweep at a location (centre -> left -> right,
  about 20 s, camera 320x240) over still photos, with sliding and zooming crops (a few fixed
  views per photo, met again where the sweep passes twice).

Unreadable files raise `PerceptionError` naming the file, or are skipped with a warning when
`skip_unreadable=True`. Greyscale images become RGB. cv2 is imported only when frames are read.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from normbot.errors import PerceptionError

from .types import CLIP_S, Frame

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".ppm", ".pgm", ".tif", ".tiff", ".webp")


def _to_rgb(image: np.ndarray) -> np.ndarray:
    """OpenCV's BGR, BGRA or greyscale image as RGB uint8 [h, w, 3]."""
    import cv2

    if image.dtype != np.uint8:
        scale = 255.0 / max(float(np.iinfo(image.dtype).max), 1.0) if image.dtype.kind in "ui" else 255.0
        image = np.clip(image.astype(np.float64) * scale, 0, 255).astype(np.uint8)
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
    if image.shape[2] == 1:
        return cv2.cvtColor(image[:, :, 0], cv2.COLOR_GRAY2RGB)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2RGB)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """Read one image file as RGB uint8 [h, w, 3]; PerceptionError naming it when unreadable."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise PerceptionError(f"{p}: image file not found")
    data = np.fromfile(str(p), dtype=np.uint8)  # works for non-ASCII names, unlike cv2.imread
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if image is None:
        raise PerceptionError(f"{p}: cannot decode this file as an image (corrupt or not an image)")
    return _to_rgb(image)


def list_images(folder: str | os.PathLike[str]) -> list[Path]:
    """Image files in `folder` (by suffix), sorted by name."""
    d = Path(folder)
    if not d.is_dir():
        raise PerceptionError(f"{d}: not a folder of images")
    return sorted(p for p in d.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)


class ImageFolderSource:
    """Every image of a folder in name order, timestamped one second apart."""

    def __init__(self, folder: str | os.PathLike[str], *, skip_unreadable: bool = False) -> None:
        self.folder = Path(folder)
        self.skip_unreadable = skip_unreadable
        self.name = f"folder:{self.folder}"

    def frames(self) -> Iterator[Frame]:
        """Yield each readable image as a Frame (t = 0, 1, 2, ... s)."""
        t = 0.0
        for path in list_images(self.folder):
            try:
                image = read_image(path)
            except PerceptionError as exc:
                if not self.skip_unreadable:
                    raise
                warnings.warn(f"skipping {exc}", stacklevel=2)
                continue
            yield Frame(image=image, t=t, origin=str(path))
            t += 1.0


def _capture_frames(cap: Any, origin: str, fps: float | None, duration_s: float | None, live: bool) -> Iterator[Frame]:
    """Read `cap` and keep about `fps` frames per second (all when None), up to `duration_s`."""
    native = float(cap.get(5) or 0.0)  # cv2.CAP_PROP_FPS
    if not live and (native <= 0 or math.isnan(native)):
        native = 30.0
    start = time.monotonic()
    next_t = 0.0
    index = 0
    try:
        while True:
            ok, image = cap.read()
            if not ok or image is None:
                return
            t = (time.monotonic() - start) if live else index / native
            index += 1
            if duration_s is not None and t > duration_s:
                return
            if fps is not None and fps > 0:
                if t + 1e-9 < next_t:
                    continue
                next_t += 1.0 / fps
                while next_t <= t:  # a slow reader skips ahead rather than bursting
                    next_t += 1.0 / fps
            yield Frame(image=_to_rgb(image), t=float(t), origin=origin)
    finally:
        cap.release()


class VideoSource:
    """The frames of a video file, sub-sampled to `fps` frames per second of video time."""

    def __init__(self, path: str | os.PathLike[str], *, fps: float | None = None) -> None:
        self.path = Path(path)
        self.fps = fps
        self.name = f"video:{self.path}"

    def frames(self) -> Iterator[Frame]:
        """Yield frames (t from the video's own frame rate); PerceptionError if unreadable."""
        import cv2

        if not self.path.is_file():
            raise PerceptionError(f"{self.path}: video file not found")
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            cap.release()
            raise PerceptionError(f"{self.path}: OpenCV cannot open this video (unknown codec or corrupt)")
        yielded = False
        for frame in _capture_frames(cap, str(self.path), self.fps, None, live=False):
            yielded = True
            yield frame
        if not yielded:
            raise PerceptionError(f"{self.path}: no frame could be decoded from this video")


class WebcamSource:
    """A live camera through OpenCV, `fps` frames per second for `duration_s` seconds."""

    def __init__(self, index: int = 0, *, fps: float = 2.0, duration_s: float = CLIP_S) -> None:
        self.index = index
        self.fps = fps
        self.duration_s = duration_s
        self.name = f"webcam:{index}"

    def frames(self) -> Iterator[Frame]:
        """Yield frames timestamped by wall-clock time since the first read."""
        import cv2

        cap = cv2.VideoCapture(self.index)
        if not cap.isOpened():
            cap.release()
            raise PerceptionError(f"camera {self.index}: cannot be opened (is one connected? try another index)")
        yield from _capture_frames(cap, f"camera:{self.index}", self.fps, self.duration_s, live=True)


@dataclass(frozen=True)
class PanView:
    """Where one pan frame looks: photo `photo` (index), crop box (x, y, w, h) in its pixels."""

    t: float
    photo: int
    box: tuple[int, int, int, int]


def head_yaw(u: float) -> float:
    """Pepper's head yaw over a sweep, u in [0, 1] -> yaw in [-1 (left), 1 (right)]:
    centre -> left for the first quarter, then left -> right for the rest."""
    if u < 0.25:
        return -u / 0.25
    return -1.0 + 2.0 * (u - 0.25) / 0.75


def sweep_frames(duration_s: float, fps: float) -> int:
    """Frames in a sweep of `duration_s` seconds sampled at `fps` (at least one)."""
    return max(1, int(round(duration_s * fps)))


VIEWS_PER_PHOTO = 6  # the distinct views a sweep takes of one photo (see pan_plan)


def pan_view(size: tuple[int, int], g: int, *, aspect: float, seed: int) -> tuple[int, int, int, int]:
    """Crop box (x, y, w, h) of view `g` (0 .. VIEWS_PER_PHOTO - 1, left to right) of a photo of
    `size` (width, height): the head's direction slides the centre across the photo and the
    distance to the wall zooms it (55 % to 90 % of the photo's height), with a small jitter
    seeded by (seed, g). It depends on nothing else (not on the photo's place in the sweep), so
    a photo always shows the same views, and a view met twice is the same frame."""
    w_img, h_img = size
    local = g / (VIEWS_PER_PHOTO - 1)
    rng = np.random.default_rng([seed, g])
    zoom = 0.725 + 0.175 * math.sin(2 * math.pi * (local * 1.5 + 0.1)) + rng.uniform(-0.03, 0.03)
    h = max(8, min(h_img, int(round(h_img * zoom))))
    w = max(8, min(w_img, int(round(h * aspect))))
    h = min(h, int(round(w / aspect))) if w == w_img else h
    x = int(round(local * (w_img - w)))
    y = int(round((h_img - h) * (0.5 + rng.uniform(-0.15, 0.15))))
    return x, max(0, min(y, h_img - h)), w, h


def pan_plan(
    sizes: Sequence[tuple[int, int]], *, duration_s: float, fps: float, aspect: float, seed: int
) -> list[PanView]:
    """The views of a pan sweep over photos of the given (width, height) sizes.

    The photos stand side by side, left to right, as a panorama of equal-width panels. The head
    yaw maps to a point on it; the frame is the view (`pan_view`) of the photo under that point
    nearest the head's direction: VIEWS_PER_PHOTO views per photo, so where the sweep passes a
    place twice (centre -> left, then back across to the right) it sees the same view twice, as
    a robot standing still would. Frames that repeat a view are extracted once (perception/clips.py).
    """
    if not sizes:
        raise PerceptionError("pan: needs at least one photo")
    n_frames = sweep_frames(duration_s, fps)
    views = []
    for i in range(n_frames):
        u = i / max(n_frames - 1, 1)
        pos = (head_yaw(u) + 1.0) / 2.0 * len(sizes)  # 0 .. len(sizes) along the panorama
        k = min(int(pos), len(sizes) - 1)
        g = int(round((pos - k) * (VIEWS_PER_PHOTO - 1)))  # the nearest view of photo k
        views.append(PanView(t=i / fps, photo=k, box=pan_view(sizes[k], g, aspect=aspect, seed=seed)))
    return views


class PanSource:
    """Simulated Pepper head sweep (centre -> left -> right) across still photos.

    Each frame is a crop of one photo (see `pan_plan`) resized to `size` (width, height),
    at `fps` frames per second for `duration_s` seconds: 40 frames of 320x240 by default.
    """

    def __init__(
        self,
        photos: Sequence[str | os.PathLike[str] | np.ndarray],
        *,
        duration_s: float = CLIP_S,
        fps: float = 2.0,
        size: tuple[int, int] = (320, 240),
        seed: int = 0,
    ) -> None:
        self.photos = list(photos)
        self.duration_s = duration_s
        self.fps = fps
        self.size = size
        self.seed = seed
        self.name = f"pan:{len(self.photos)} photos"

    @property
    def n_frames(self) -> int:
        """Frames the sweep gives."""
        return sweep_frames(self.duration_s, self.fps)

    def _images(self) -> list[np.ndarray]:
        if not self.photos:
            raise PerceptionError("pan: needs at least one photo")
        return [p if isinstance(p, np.ndarray) else read_image(p) for p in self.photos]

    def _origin(self, k: int) -> str:
        p = self.photos[k]
        return f"array:{k}" if isinstance(p, np.ndarray) else str(p)

    def plan(self, images: Sequence[np.ndarray] | None = None) -> list[PanView]:
        """The sweep's views (photo index and crop box per frame), without cropping."""
        imgs = self._images() if images is None else images
        sizes = [(im.shape[1], im.shape[0]) for im in imgs]
        return pan_plan(sizes, duration_s=self.duration_s, fps=self.fps, aspect=self.size[0] / self.size[1], seed=self.seed)

    def frames(self) -> Iterator[Frame]:
        """Yield the sweep's frames, RGB uint8 [size[1], size[0], 3]."""
        import cv2

        images = [_to_rgb_array(im) for im in self._images()]
        for view in self.plan(images):
            x, y, w, h = view.box
            crop = images[view.photo][y : y + h, x : x + w]
            interp = cv2.INTER_AREA if w > self.size[0] else cv2.INTER_LINEAR
            frame = cv2.resize(crop, self.size, interpolation=interp)
            yield Frame(image=frame, t=view.t, origin=f"{self._origin(view.photo)}#{x},{y},{w},{h}")


def _to_rgb_array(image: np.ndarray) -> np.ndarray:
    """An in-memory photo as RGB uint8 (greyscale is replicated to three channels)."""
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    elif image.ndim == 3 and image.shape[2] == 1:
        image = np.repeat(image, 3, axis=2)
    if image.ndim != 3 or image.shape[2] != 3:
        raise PerceptionError(f"pan: a photo array must be [h, w] or [h, w, 3], got {image.shape}")
    return image.astype(np.uint8, copy=False)


SOURCES: dict[str, type] = {
    "folder": ImageFolderSource,
    "video": VideoSource,
    "webcam": WebcamSource,
    "pan": PanSource,
}
