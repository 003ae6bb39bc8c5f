"""A simulated Pepper that serves NAOqi services over a real libqi session.

`SimPepperServer` runs `qi.Session().listenStandalone(url)` and registers ALMemory, ALTextToSpeech,
ALVideoDevice, ALMotion, ALSpeechRecognition and ALTabletService with NAOqi 2.5's method names and
argument shapes (enough of each for `PepperRobot`; the tablet records the pages it is asked to
show), plus `NormbotSim`, which tests and the console use to read
what was recorded (`getLog()`) and to make the robot hear a word (`hear(word)`). The camera serves
the images of a folder or the frames of a video (the next one on each getImageRemote, cycled),
resized to the asked resolution, as NAOqi ALImage tuples; without either, a test pattern.

Its command line is `normbot sim-pepper` (agent/commands/sim_pepper.py, also runnable as
`python -m agent.commands.sim_pepper`); this module does not import it: commands use robots.
"""

from __future__ import annotations

import time
import warnings
import weakref
from pathlib import Path
from typing import Any, Callable

from normbot.errors import RobotConnectionError, RobotError

from .naoqi_services import (ALMemory, ALMotion, ALSpeechRecognition, ALTextToSpeech,
                             ALVideoDevice, NormbotSim, CameraFeed, CallRecorder, qi)
from .naoqi_tablet import ALTabletService

__all__ = ["SimPepperServer"]


class SimPepperServer:
    """Serve the simulated Pepper's NAOqi services on `listen_url` (port 0: a free port).

    `time_scale` scales how long say, angleInterpolation and moveTo block (1.0: about as long
    as on the robot; 0.0: instant, for tests). `on_record` is called with every recorded call.
    """

    SERVICES = ("ALMemory", "ALTextToSpeech", "ALVideoDevice", "ALMotion", "ALSpeechRecognition",
                "ALTabletService", "NormbotSim")

    def __init__(self, images: str | Path | None = None, video: str | Path | None = None,
                 listen_url: str = "tcp://127.0.0.1:9559", *, time_scale: float = 1.0,
                 volume: float = 0.7,
                 on_record: Callable[[dict[str, Any]], None] | None = None) -> None:
        if images is not None and video is not None:
            raise RobotError("give the simulated Pepper images or a video, not both")
        import math
        from urllib.parse import urlparse

        if not (math.isfinite(float(time_scale)) and float(time_scale) >= 0):
            raise RobotError(f"time_scale must be a number >= 0 (0: no waiting), got {time_scale!r}")
        try:
            port = urlparse(listen_url).port
        except ValueError as exc:
            raise RobotError(f"bad listen URL {listen_url!r}: {exc}; use tcp://HOST:PORT") from exc
        if not listen_url.startswith("tcp://") or port is None:
            raise RobotError(f"bad listen URL {listen_url!r}; use tcp://HOST:PORT (port 0 picks a free one)")
        self.listen_url = listen_url
        self.time_scale = float(time_scale)
        self.volume = float(volume)
        self._recorder = CallRecorder(on_record)
        self._camera = CameraFeed(Path(images) if images else None, Path(video) if video else None)
        self._session: Any = None
        self._asr: ALSpeechRecognition | None = None
        self._memory: ALMemory | None = None
        self._served: list[Any] = []

    def start(self) -> str:
        """Listen and register the services; returns the URL clients connect to."""
        if self._session is not None:
            return self.url
        session = qi.Session()
        try:
            session.listenStandalone(self.listen_url)
        except RuntimeError as exc:
            session.close()
            raise RobotConnectionError(f"sim-pepper cannot listen on {self.listen_url}: {exc} "
                                       "(is another NAOqi or sim-pepper using that port? "
                                       "try --listen tcp://127.0.0.1:0)") from exc
        memory = ALMemory(self._recorder)
        self._asr = ALSpeechRecognition(self._recorder, memory)
        services = (memory, ALTextToSpeech(self._recorder, self.time_scale, self.volume),
                    ALVideoDevice(self._recorder, self._camera),
                    ALMotion(self._recorder, self.time_scale), self._asr, ALTabletService(self._recorder),
                    NormbotSim(self._recorder, self._asr))
        for name, obj in zip(self.SERVICES, services):
            session.registerService(name, obj)
        memory._session = session
        self._session = session
        self._memory = memory
        self._served = list(services)
        return self.url

    @property
    def endpoints(self) -> list[str]:
        """Every URL the server listens on."""
        if self._session is None:
            raise RobotError("the simulated Pepper is not started")
        return list(self._session.endpoints())

    @property
    def url(self) -> str:
        """The URL to give PepperRobot (the loopback one when several)."""
        eps = self.endpoints
        return next((e for e in eps if "127.0.0.1" in e), eps[0])

    @property
    def log(self) -> list[dict[str, Any]]:
        """A copy of the recorded calls (what NormbotSim.getLog serves)."""
        with self._recorder.lock:
            return [dict(e) for e in self._recorder.entries]

    def hear(self, word: str, confidence: float = 0.9) -> bool:
        """Make the simulated robot hear `word` (see NormbotSim.hear)."""
        if self._asr is None:
            raise RobotError("the simulated Pepper is not started")
        return self._asr.hear(word, confidence)

    def stop(self) -> None:
        """Close the session (clients see the connection drop). Safe to call twice."""
        session, self._session = self._session, None
        if session is not None:
            session.close()
            del session  # destroying the qi.Session releases its bound objects (on qi threads)
            self._release()
        self._camera.close()

    def _release(self, timeout_s: float = 2.0) -> None:
        """Wait until qi has dropped the served Python objects.

        Closing a session releases them later on qi's threads, which need the GIL; if that
        happens while Python exits, the process aborts. So wait here, while Python still runs.
        """
        objects = list(self._served)
        if self._memory is not None:
            objects += list(self._memory._subs.values())
            self._memory._subs.clear()
            self._memory._session = None
        refs = [weakref.ref(o) for o in objects]
        del objects
        self._served, self._memory, self._asr = [], None, None
        deadline = time.monotonic() + timeout_s
        while any(r() is not None for r in refs):
            if time.monotonic() >= deadline:
                warnings.warn("sim-pepper: qi still holds some simulated services after "
                              f"{timeout_s:g} s; Python may abort at exit", RuntimeWarning,
                              stacklevel=3)
                return
            time.sleep(0.01)

    def __enter__(self) -> "SimPepperServer":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
