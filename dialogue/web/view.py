"""The live view: what the page shows, as named parts of plain JSON data, and who is watching.

Parts: "session", "question", "status", "location", "frame", "decisions", "table", "curve",
"log", "summary" (the session's end: how it ended, places, questions, norms learned), "rooms"
(the room types a name question offers: set once, not sent again with every question). The agent's thread sets a part (`set`); every page's event stream is woken with the
part's name and sends its current value, so a page that reloads, or a second page, gets the
whole view at once and then every change. Several changes in a burst reach a slow page once
each (the stream sends what is current, not every step on the way).

The camera frame is kept as the latest RGB array only; it is encoded (JPEG with OpenCV when it
is installed, else PNG) when a page asks for it, at most once per frame.
"""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import zlib
from typing import TYPE_CHECKING, Any

from .schema import PART_TYPES

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

#: The parts, in the order a page receives them at once (what each holds: schema.PART_TYPES).
PARTS = tuple(PART_TYPES)
#: Dialogue lines kept for the page.
LOG_LINES = 40
#: Frames wider than this are shrunk before they are sent (the page shows them at most this wide).
FRAME_WIDTH = 480


class Subscriber:
    """One page's event stream: part names noted from any thread, read on the server's loop.

    What is pending is a set of part names, not a queue of every change: a page that stops
    reading (a phone whose screen locked) holds at most one entry per part, however long the
    session runs."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self._pending: dict[str, None] = {}  # changed parts, in the order they first changed
        self._closed = False
        self._wake = asyncio.Event()

    def notify(self, part: str | None) -> None:
        """Note that `part` changed (None: the view closed), from any thread."""
        try:
            self.loop.call_soon_threadsafe(self._note, part)
        except RuntimeError:  # the server's loop is gone: nobody to tell
            pass

    def _note(self, part: str | None) -> None:  # on the loop
        if part is None:
            self._closed = True
        else:
            self._pending[part] = None
        self._wake.set()

    async def changed(self) -> list[str] | None:
        """The parts changed since the last call, in order and each once; None once closed
        (after the parts that changed before it closed)."""
        while not self._pending and not self._closed:
            self._wake.clear()
            await self._wake.wait()
        if not self._pending:
            return None
        names = list(self._pending)
        self._pending.clear()
        return names


class LiveView:
    """The parts the page shows (see the module docstring); thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._parts: dict[str, Any] = {name: None for name in PARTS}
        self._parts["log"] = []
        self._versions: dict[str, int] = {name: 0 for name in PARTS}
        self._messages: dict[str, tuple[int, str]] = {}  # part -> (version, its event's JSON): encoded once
        self._subscribers: set[Subscriber] = set()
        self._frame: "np.ndarray | None" = None
        self._frame_version = 0
        self._encoded: tuple[int, bytes, str] | None = None
        self.closed = False
        #: time.monotonic() when a device last loaded the page (the tablet's page reporting in).
        self.page_loaded_at: float | None = None

    # -- parts ---------------------------------------------------------------------------
    def set(self, part: str, data: Any) -> None:
        """Replace `part` and wake every page."""
        if part not in self._parts:
            raise KeyError(f"unknown view part {part!r}; parts: {', '.join(PARTS)}")
        with self._lock:
            self._parts[part] = data
            self._versions[part] += 1
            subscribers = list(self._subscribers)
        for s in subscribers:
            s.notify(part)

    def get(self, part: str) -> Any:
        """The current value of `part`."""
        with self._lock:
            return self._parts[part]

    def message(self, part: str) -> str:
        """`part`'s event for the pages, {"part", "data"} as JSON text: encoded once per change,
        however many pages are open (the norm table of a KB with many contexts is large)."""
        with self._lock:
            version, data = self._versions[part], self._parts[part]
            cached = self._messages.get(part)
        if cached is not None and cached[0] == version:
            return cached[1]
        text = json.dumps({"part": part, "data": data})
        with self._lock:
            if self._versions[part] == version:
                self._messages[part] = (version, text)
        return text

    def snapshot(self) -> dict[str, Any]:
        """Every part, as one JSON-able dict."""
        with self._lock:
            return dict(self._parts)

    def log(self, who: str, text: str, **fields: Any) -> None:
        """Append a dialogue line ({who, text, ...}), keeping the last LOG_LINES (atomic: two
        threads logging at once lose neither line)."""
        with self._lock:
            self._parts["log"] = [*self._parts["log"], {"who": who, "text": text, **fields}][-LOG_LINES:]
            self._versions["log"] += 1
            subscribers = list(self._subscribers)
        for s in subscribers:
            s.notify("log")

    # -- the camera frame ----------------------------------------------------------------
    def set_frame(self, image: "np.ndarray", place: str | None = None) -> None:
        """The robot's latest camera frame (H x W x 3 RGB, uint8), seen at `place`; the page is told
        its version and place (it shows no frame of the last place as this one's)."""
        import numpy as np  # here, not at import: `import dialogue` stays fast

        image = np.asarray(image)
        if image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(f"a camera frame must be H x W x 3 RGB, got shape {image.shape}")
        with self._lock:
            self._frame = image
            self._frame_version += 1
            version = self._frame_version
        self.set("frame", {"version": version, "width": int(image.shape[1]), "height": int(image.shape[0]),
                           "place": place})

    def frame(self) -> tuple[int, bytes, str] | None:
        """(version, encoded bytes, media type) of the latest frame, or None before the first."""
        with self._lock:
            image, version, cached = self._frame, self._frame_version, self._encoded
        if image is None:
            return None
        if cached is not None and cached[0] == version:
            return cached
        data, media = encode_image(shrink(image, FRAME_WIDTH))
        with self._lock:
            self._encoded = (version, data, media)
        return version, data, media

    # -- pages ---------------------------------------------------------------------------
    def subscribe(self, loop: asyncio.AbstractEventLoop) -> Subscriber:
        """A new page's stream, woken on `loop` by every change (at once closed, after `close`)."""
        subscriber = Subscriber(loop)
        with self._lock:
            self._subscribers.add(subscriber)
            closed = self.closed
        if closed:
            subscriber.notify(None)
        return subscriber

    def unsubscribe(self, subscriber: Subscriber) -> None:
        """Forget a page's stream (it ended or its page went)."""
        with self._lock:
            self._subscribers.discard(subscriber)

    @property
    def watchers(self) -> int:
        """How many pages are connected now."""
        with self._lock:
            return len(self._subscribers)

    def close(self) -> None:
        """End every page's stream (the session is over)."""
        with self._lock:
            self.closed = True
            subscribers = list(self._subscribers)
        for s in subscribers:
            s.notify(None)


def shrink(image: "np.ndarray", width: int) -> "np.ndarray":
    """`image` at most `width` pixels wide (every k-th pixel: fast, and enough for a preview)."""
    import numpy as np

    step = -(-image.shape[1] // width)
    return image if step <= 1 else np.ascontiguousarray(image[::step, ::step])


def encode_image(rgb: "np.ndarray") -> tuple[bytes, str]:
    """An RGB uint8 image as JPEG (OpenCV, when installed) or PNG (standard library); with its
    media type."""
    import numpy as np

    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    try:
        import cv2
    except ImportError:
        return png_bytes(rgb), "image/png"
    ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [int(cv2.IMWRITE_JPEG_QUALITY), 80])
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 RGB image
        return png_bytes(rgb), "image/png"
    return buf.tobytes(), "image/jpeg"


def png_bytes(rgb: "np.ndarray") -> bytes:
    """A minimal PNG (8-bit RGB, no filter) of `rgb`, without any imaging library."""
    height, width = rgb.shape[:2]

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    rows = b"".join(b"\x00" + rgb[y].tobytes() for y in range(height))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows, 6)) + chunk(b"IEND", b"")
