"""The NAOqi services of the simulated Pepper (see naoqi_sim.SimPepperServer).

NAOqi 2.5's method names and argument shapes, enough of each for `PepperRobot`: ALMemory,
ALTextToSpeech, ALVideoDevice, ALMotion, ALSpeechRecognition; and NormbotSim, the simulator's own
service (the recorded calls, scripted speech). Every public method of these classes is served
over qi (qi binds them all), so helpers are module functions or marked `qi.nobind`.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from normbot.errors import PerceptionError, RobotError
from perception.types import Frame

from .pepper import K_BGR, K_RGB, K_YUV, RESOLUTIONS, import_qi
from .sim import SPEECH_S_PER_CHAR, TURN_SPEED, WALK_SPEED

qi = import_qi()  # the service classes below need qi.bind at definition time

class _Sig:
    """A raw qi signature for qi.bind (qi.Struct cannot build one in this qi version)."""

    def __init__(self, signature: str) -> None:
        self.signature = signature

    def __str__(self) -> str:
        return self.signature


#: width, height, layers, colorspace, ts_sec, ts_usec, pixels, camera, left, top, right, bottom
ALIMAGE = _Sig("(iiiiiiriffff)")


class CallRecorder:
    """What the simulated robot was asked to do, thread-safe, with an optional listener."""

    def __init__(self, on_record: Callable[[dict[str, Any]], None] | None) -> None:
        self.entries: list[dict[str, Any]] = []
        self.on_record = on_record
        self.lock = threading.Lock()

    def add(self, service: str, method: str, **args: Any) -> None:
        entry = {"t": time.time(), "service": service, "method": method, "args": _plain(args)}
        with self.lock:
            self.entries.append(entry)
        if self.on_record is not None:
            self.on_record(entry)


def _plain(value: Any) -> Any:
    """Arguments as JSON-able values (qi gives lists, tuples, numbers and strings)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float):
        return round(value, 6)  # qi sends float32: 0.3 arrives as 0.30000001192...
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    return repr(value)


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


class _Subscriber:
    """What ALMemory.subscriber(key) returns: an object with a `signal`."""

    def __init__(self) -> None:
        self.signal = qi.Signal("(m)")


class ALMemory:
    def __init__(self, rec: CallRecorder) -> None:
        self._rec, self._data, self._subs = rec, {}, {}
        self._lock = threading.Lock()
        self._session: Any = None  # set by SimPepperServer.start

    @qi.bind(qi.Object, (qi.String,))
    def subscriber(self, key: str) -> Any:
        # Each key's subscriber is a service of its own, returned as the session's proxy: a
        # plain Python object returned here would be leaked by qi and abort Python at exit.
        name = "NormbotSimEvent_" + "".join(c if c.isalnum() else "_" for c in key)
        with self._lock:
            if key not in self._subs:
                self._subs[key] = _Subscriber()
                self._session.registerService(name, self._subs[key])
        return self._session.service(name)

    @qi.bind(qi.Void, (qi.String, qi.Dynamic))
    def raiseEvent(self, key: str, value: Any) -> None:
        self._rec.add("ALMemory", "raiseEvent", key=key, value=value)
        self.insertData(key, value)
        with self._lock:
            sub = self._subs.get(key)
        if sub is not None:
            sub.signal(value)

    @qi.bind(qi.Void, (qi.String, qi.Dynamic))
    def insertData(self, key: str, value: Any) -> None:
        with self._lock:
            self._data[key] = value

    @qi.bind(qi.Dynamic, (qi.String,))
    def getData(self, key: str) -> Any:
        with self._lock:
            if key not in self._data:
                raise KeyError(f"ALMemory has no data for key {key!r}")
            return self._data[key]


class ALTextToSpeech:
    def __init__(self, rec: CallRecorder, time_scale: float, volume: float) -> None:
        self._rec, self._scale, self._volume, self._language = rec, time_scale, volume, "English"

    def say(self, text: str) -> None:
        self._rec.add("ALTextToSpeech", "say", text=text, volume=self._volume)
        time.sleep(self._scale * SPEECH_S_PER_CHAR * len(text))

    def setVolume(self, volume: float) -> None:
        if not 0.0 <= float(volume) <= 1.0:
            raise ValueError(f"volume must lie in [0, 1], got {volume}")
        self._volume = float(volume)
        self._rec.add("ALTextToSpeech", "setVolume", volume=self._volume)

    @qi.bind(qi.Float, ())
    def getVolume(self) -> float:
        return self._volume

    def setLanguage(self, language: str) -> None:
        self._language = language
        self._rec.add("ALTextToSpeech", "setLanguage", language=language)

    @qi.bind(qi.String, ())
    def getLanguage(self) -> str:
        return self._language

    def stopAll(self) -> None:
        self._rec.add("ALTextToSpeech", "stopAll")


class ALVideoDevice:
    def __init__(self, rec: CallRecorder, camera: CameraFeed) -> None:
        self._rec, self._camera, self._handles, self._count = rec, camera, {}, 0

    @qi.bind(qi.String, (qi.String, qi.Int32, qi.Int32, qi.Int32, qi.Int32))
    def subscribeCamera(self, name: str, camera: int, resolution: int, colorspace: int,
                        fps: int) -> str:
        if resolution not in RESOLUTIONS:
            raise ValueError(f"unsupported resolution {resolution} (0..3)")
        if colorspace not in (K_RGB, K_BGR, K_YUV):
            raise ValueError(f"unsupported colorspace {colorspace} (0, 11 or 13)")
        handle = f"{name}_{self._count}"
        self._count += 1
        self._handles[handle] = {"camera": camera, "resolution": resolution,
                                 "colorspace": colorspace, "fps": fps, "frames": 0}
        self._rec.add("ALVideoDevice", "subscribeCamera", name=name, camera=camera,
                      resolution=resolution, colorspace=colorspace, fps=fps, handle=handle)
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
        now = time.time()
        return (width, height, rgb.shape[2], sub["colorspace"], int(now), int((now % 1) * 1e6),
                np.ascontiguousarray(rgb).tobytes(), sub["camera"], 0.49, 0.38, -0.49, -0.38)

    def releaseImage(self, handle: str) -> None:
        return None

    @qi.bind(qi.Bool, (qi.String,))
    def unsubscribe(self, handle: str) -> bool:
        sub = self._handles.pop(handle, None)
        self._rec.add("ALVideoDevice", "unsubscribe", handle=handle,
                      frames=sub["frames"] if sub else 0)
        return sub is not None

    @qi.bind(qi.List(qi.String), ())
    def getSubscribers(self) -> list:
        return sorted(self._handles)


def _flat(values: Any) -> list[float]:
    if isinstance(values, (list, tuple)):
        return [x for v in values for x in _flat(v)]
    return [float(values)]


class ALMotion:
    def __init__(self, rec: CallRecorder, time_scale: float) -> None:
        self._rec, self._scale, self._awake, self._angles = rec, time_scale, False, {}

    def wakeUp(self) -> None:
        self._awake = True
        self._rec.add("ALMotion", "wakeUp")

    def rest(self) -> None:
        self._awake = False
        self._rec.add("ALMotion", "rest")

    @qi.bind(qi.Bool, ())
    def robotIsWakeUp(self) -> bool:
        return self._awake

    @qi.bind(qi.Void, (qi.Dynamic, qi.Dynamic, qi.Dynamic, qi.Bool))
    def angleInterpolation(self, names: Any, angles: Any, times: Any, isAbsolute: bool) -> None:
        self._rec.add("ALMotion", "angleInterpolation", names=names, angles=angles, times=times,
                      isAbsolute=isAbsolute)
        time.sleep(self._scale * max(_flat(times) or [0.0]))
        self._set(names, angles)

    @qi.bind(qi.Void, (qi.Dynamic, qi.Dynamic, qi.Float))
    def setAngles(self, names: Any, angles: Any, fractionMaxSpeed: float) -> None:
        self._rec.add("ALMotion", "setAngles", names=names, angles=angles,
                      fractionMaxSpeed=fractionMaxSpeed)
        self._set(names, angles)

    @qi.bind(qi.List(qi.Float), (qi.Dynamic, qi.Bool))
    def getAngles(self, names: Any, useSensors: bool) -> list:
        names = [names] if isinstance(names, str) else list(names)
        return [float(self._angles.get(n, 0.0)) for n in names]

    @qi.bind(qi.Void, (qi.Float, qi.Float, qi.Float))
    def moveTo(self, x: float, y: float, theta: float) -> None:
        self._rec.add("ALMotion", "moveTo", x=x, y=y, theta=theta)
        time.sleep(self._scale * ((x * x + y * y) ** 0.5 / WALK_SPEED + abs(theta) / TURN_SPEED))

    def stopMove(self) -> None:
        self._rec.add("ALMotion", "stopMove")

    def _set(self, names: Any, angles: Any) -> None:
        names = [names] if isinstance(names, str) else list(names)
        finals = [_flat(a)[-1] for a in (angles if isinstance(angles, (list, tuple)) else [angles])]
        self._angles.update(zip(names, finals))


class ALSpeechRecognition:
    def __init__(self, rec: CallRecorder, memory: ALMemory) -> None:
        self._rec, self._memory = rec, memory
        self._language, self._vocabulary, self._paused = "English", [], False
        self._subscribers: set[str] = set()
        self._pending: list[tuple[str, float]] = []
        self._lock = threading.Lock()

    def setLanguage(self, language: str) -> None:
        self._language = language
        self._rec.add("ALSpeechRecognition", "setLanguage", language=language)

    @qi.bind(qi.String, ())
    def getLanguage(self) -> str:
        return self._language

    @qi.bind(qi.Void, (qi.List(qi.String), qi.Bool))
    def setVocabulary(self, vocabulary: list, wordSpotting: bool) -> None:
        if self._subscribers and not self._paused:
            raise RuntimeError("ALSpeechRecognition: pause(True) before setVocabulary while running")
        self._vocabulary = list(vocabulary)
        self._rec.add("ALSpeechRecognition", "setVocabulary", vocabulary=self._vocabulary,
                      wordSpotting=wordSpotting)

    @qi.bind(qi.Void, (qi.Bool,))
    def pause(self, paused: bool) -> None:
        self._paused = bool(paused)

    def subscribe(self, name: str) -> None:
        with self._lock:
            self._subscribers.add(name)
            pending, self._pending = self._pending, []
        self._rec.add("ALSpeechRecognition", "subscribe", name=name)
        for word, confidence in pending:  # scripted words wait for a listener
            threading.Timer(0.05, self._deliver, (word, confidence)).start()

    def unsubscribe(self, name: str) -> None:
        with self._lock:
            self._subscribers.discard(name)
        self._rec.add("ALSpeechRecognition", "unsubscribe", name=name)

    @qi.nobind
    def hear(self, word: str, confidence: float) -> bool:
        """Deliver `word` now if someone listens (True), else keep it for the next subscribe."""
        with self._lock:
            if not self._subscribers:
                self._pending.append((word, confidence))
                return False
        self._deliver(word, confidence)
        return True

    @qi.nobind
    def _deliver(self, word: str, confidence: float) -> None:
        self._rec.add("ALSpeechRecognition", "heard", word=word, confidence=confidence,
                      inVocabulary=word in self._vocabulary)
        self._memory.raiseEvent("WordRecognized", [word, float(confidence)])


class NormbotSim:
    """The simulator's own service: the recorded calls, and scripted speech."""

    def __init__(self, rec: CallRecorder, asr: ALSpeechRecognition) -> None:
        self._rec, self._asr = rec, asr

    @qi.bind(qi.String, ())
    def getLog(self) -> str:
        """Every recorded call as a JSON list of {t, service, method, args}."""
        with self._rec.lock:
            return json.dumps(self._rec.entries)

    def clearLog(self) -> None:
        with self._rec.lock:
            self._rec.entries.clear()

    @qi.bind(qi.Bool, (qi.String, qi.Float))
    def hear(self, word: str, confidence: float) -> bool:
        """Make the robot hear `word` (now, or at the next ALSpeechRecognition.subscribe)."""
        return self._asr.hear(word, confidence)
