"""The simulated Pepper's camera: `CameraFeed` (the frames it serves) and `ALVideoDevice`."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np

from normbot.errors import PerceptionError, RobotError
from perception.types import Frame

from .naoqi_serving import ALIMAGE, CallRecorder, qi, served
from .pepper_codec import K_BGR, K_RGB, K_YUV, RESOLUTIONS

if TYPE_CHECKING:
    from .naoqi_life import Body


class CameraFeed:
    """Frames from an image folder or a video (perception's frame sources, cycled), or a moving
    test pattern; RGB uint8."""

    def __init__(self, images: Path | None, video: Path | None) -> None:
        from perception.sources import ImageFolderSource, VideoSource, list_images

        self.source: Any = None
        self.index = 0
        self._frames: Iterator[Frame] | None = None
        if images is not None:
            if not list_images(images):  # PerceptionError when not a folder
                raise RobotError(f"{images}: no image files in this folder")
            self.source = ImageFolderSource(images)
        elif video is not None:
            if not video.is_file():
                raise RobotError(f"{video}: video file not found")
            self.source = VideoSource(video)
        if self.source is not None:  # read one frame now: a file that is not a video fails at start
            try:
                self.next_frame()
            except PerceptionError as exc:
                self.close()
                raise RobotError(f"{exc}; give sim-pepper a readable --video or --images") from exc
            self.close()  # and start again at the first frame
            self.index = 0

    def next_frame(self) -> np.ndarray:
        """The next RGB frame of the source (it starts again at its end)."""
        k = self.index
        self.index += 1
        if self.source is None:
            y, x = np.mgrid[0:240, 0:320]
            pattern = np.stack([(x + 8 * k) % 256, y % 256, np.full_like(x, (40 * k) % 256)], 2)
            return pattern.astype(np.uint8)
        for _ in range(2):
            if self._frames is None:
                self._frames = iter(self.source.frames())
            frame = next(self._frames, None)
            if frame is not None:
                return frame.image
            self._frames = None
        raise RobotError(f"{self.source.name}: gives no frames")

    def close(self) -> None:
        """Release the video (closing its frame generator)."""
        frames, self._frames = self._frames, None
        close = getattr(frames, "close", None)
        if close is not None:
            close()



@served
class ALVideoDevice:
    """The cameras. As on the robot, a name may be subscribed at most `limit` times (6): past
    that subscribeCamera returns "" (0: no limit), and subscriptions outlive the client that made
    them (a killed session's stay until someone unsubscribes them)."""

    def __init__(self, rec: CallRecorder, camera: CameraFeed, body: Body, limit: int = 6) -> None:
        self._rec, self._camera, self._body, self._limit = rec, camera, body, int(limit)
        self._handles: dict[str, dict[str, Any]] = {}
        self._lock = threading.Lock()

    @qi.bind(qi.String, (qi.String, qi.Int32, qi.Int32, qi.Int32, qi.Int32))
    def subscribeCamera(self, name: str, camera: int, resolution: int, colorspace: int,
                        fps: int) -> str:
        if resolution not in RESOLUTIONS:
            raise ValueError(f"unsupported resolution {resolution} (0..3)")
        if colorspace not in (K_RGB, K_BGR, K_YUV):
            raise ValueError(f"unsupported colorspace {colorspace} (0, 11 or 13)")
        with self._lock:
            taken = {h for h, sub in self._handles.items() if sub["name"] == name}
            handle = ""
            if not self._limit or len(taken) < self._limit:
                handle = next(f"{name}_{k}" for k in range(len(taken) + 1) if f"{name}_{k}" not in taken)
                self._handles[handle] = {"name": name, "camera": camera, "resolution": resolution,
                                         "colorspace": colorspace, "fps": fps, "frames": 0}
        self._rec.add("ALVideoDevice", "subscribeCamera", name=name, camera=camera,
                      resolution=resolution, colorspace=colorspace, fps=fps, handle=handle)
        if not handle:
            self._rec.add("ALVideoDevice", "refused", name=name,
                          why=f"{name!r} is subscribed {len(taken)} times already (at most {self._limit})")
        return handle

    @qi.bind(ALIMAGE, (qi.String,))
    def getImageRemote(self, handle: str) -> tuple:
        import cv2

        sub = self._handles.get(handle)
        if sub is None:
            raise ValueError(f"no camera subscriber {handle!r}")
        width, height = RESOLUTIONS[sub["resolution"]]
        rgb = cv2.resize(self._camera.next_frame(), (width, height), interpolation=cv2.INTER_AREA)
        if sub["colorspace"] == K_BGR:
            rgb = rgb[:, :, ::-1]
        elif sub["colorspace"] == K_YUV:
            rgb = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)[:, :, None]
        sub["frames"] += 1
        self._body.frame_taken()
        now = time.time()
        return (width, height, rgb.shape[2], sub["colorspace"], int(now), int((now % 1) * 1e6),
                np.ascontiguousarray(rgb).tobytes(), sub["camera"], 0.49, 0.38, -0.49, -0.38)

    def releaseImage(self, handle: str) -> None:
        return None

    @qi.bind(qi.Bool, (qi.String,))
    def unsubscribe(self, handle: str) -> bool:
        with self._lock:
            sub = self._handles.pop(handle, None)
        self._rec.add("ALVideoDevice", "unsubscribe", handle=handle,
                      frames=sub["frames"] if sub else 0)
        return sub is not None

    @qi.bind(qi.List(qi.String), ())
    def getSubscribers(self) -> list:
        with self._lock:
            return sorted(self._handles)
