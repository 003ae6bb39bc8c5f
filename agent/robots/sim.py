"""`SimRobot`: a robot that sees through frame sources and records what it would have done.

Deterministic and instant: it never sleeps. A simulated clock (`clock_s`) advances by what each
action would have taken, and every entry of `actions_log` carries it as `t`. The camera replays a
`FrameSource` (a photo folder, a video, a webcam, a pan sweep), sub-sampled or cycled to the asked
fps and duration; a mapping location -> source switches the scene on `arrive`.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

from normbot.errors import RobotError
from perception.types import Frame, FrameSource

from .config import SimOptions
from .motion import LOOK_TURN, SPEECH_S_PER_CHAR, SWEEP_ANGLES, SWEEP_FRACTIONS, SWEEP_YAW, TURN_SPEED, move_s, sweep_keyframes

__all__ = ["SimRobot", "SWEEP_ANGLES", "SWEEP_FRACTIONS", "LOOK_TURN", "SPEECH_S_PER_CHAR", "sweep_keyframes"]


class SimRobot:
    """A simulated robot: frames from `FrameSource`s, every action recorded in `actions_log`.

    `source` is one FrameSource for every location, or a mapping location -> FrameSource chosen
    on `arrive` (an unknown location keeps no source, and capturing there raises RobotError).
    A location may map to a sequence of FrameSources, its looks: `capture` sees the first,
    each `look_again` the next one, its frames as the source gives them (a photo tour's place:
    a sweep over its first photos, then one more photo per look; see --max-photos).
    `heard` is a script of utterances that `listen` returns one by one (then None).
    """

    name = "sim"

    def __init__(
        self,
        source: FrameSource | Mapping[str, FrameSource] | None = None,
        *,
        heard: Iterable[str] = (),
        volume: float = 0.7,
        sweep_yaw: float = SWEEP_YAW,
    ) -> None:
        self.actions_log: list[dict[str, Any]] = []
        self.clock_s = 0.0
        self.volume = float(volume)
        self.location: str | None = None
        self.sweep_yaw = float(sweep_yaw)
        self._sources: Mapping[str, FrameSource | Sequence[FrameSource]] | None = None
        self._source: FrameSource | None = None
        self._looks: list[FrameSource] = []  # the current location's further looks
        if isinstance(source, Mapping):
            self._sources = dict(source)
        else:
            self._source = source
        self._heard = list(heard)
        self._closed = False

    @classmethod
    def from_options(cls, options: SimOptions) -> "SimRobot":
        """The simulated robot `options` (ROBOT_OPTIONS["sim"]) describe."""
        return cls(options.source, heard=options.heard, volume=options.volume, sweep_yaw=options.sweep_yaw)

    # -- protocol -------------------------------------------------------------------------

    def setup(self) -> None:
        """Nothing to connect; recorded so a log shows the session start."""
        self._record("setup")

    def arrive(self, location: str) -> None:
        """Switch to `location`'s frame source when a mapping was given."""
        self.location = location
        if self._sources is not None:
            given = self._sources.get(location)
            looks = list(given) if isinstance(given, (list, tuple)) else [given] if given is not None else []
            self._source, self._looks = (looks[0] if looks else None), looks[1:]
        self._record("arrive", location=location)

    def show(self, source: FrameSource | Sequence[FrameSource] | None) -> None:
        """Put the robot in front of `source` (or a place's looks) from now on (an interactive sim tour)."""
        looks = list(source) if isinstance(source, (list, tuple)) else [source] if source is not None else []
        self._sources = None
        self._source, self._looks = (looks[0] if looks else None), looks[1:]
        self._record("show", source=getattr(self._source, "name", None))

    def capture(self, duration_s: float, fps: float, sweep: bool = True,
                on_frame: Callable[[Frame], None] | None = None) -> list[Frame]:
        """Frames for `duration_s` at `fps` from the current source, with the head sweep recorded;
        each is given to `on_frame` as it is taken."""
        if sweep:
            angles, times = sweep_keyframes(duration_s, self.sweep_yaw)
            self._record("motion", method="angleInterpolation", joint="HeadYaw",
                         angles=angles, times=times)
        frames = self._frames(duration_s, fps, on_frame)
        self._record("capture", duration_s=float(duration_s), fps=float(fps), sweep=bool(sweep),
                     frames=len(frames))
        self.clock_s += float(duration_s)
        return frames

    def look_again(self, duration_s: float, fps: float, on_frame: Callable[[Frame], None] | None = None,
                   turn: bool = True) -> list[Frame]:
        """The location's next look (the body turns in place to more of the place, if `turn`,
        and the head sweeps), its frames as its source gives them; [] when the location has
        nothing more to show."""
        if not self._looks:
            return []
        source = self._looks.pop(0)
        if turn:
            self._record("motion", method="moveTo", x=0.0, y=0.0, theta=LOOK_TURN)
            self.clock_s += abs(LOOK_TURN) / TURN_SPEED
        angles, times = sweep_keyframes(duration_s, self.sweep_yaw)
        self._record("motion", method="angleInterpolation", joint="HeadYaw", angles=angles, times=times)
        frames = []
        for frame in source.frames():
            frames.append(frame)
            if on_frame is not None:
                on_frame(frame)
        self._record("look_again", source=getattr(source, "name", None), frames=len(frames))
        self.clock_s += len(frames) / fps
        return frames

    def say(self, text: str, volume: float | None = None) -> None:
        """Record `text` at `volume` (None keeps the current volume)."""
        if volume is not None:
            if not 0.0 <= float(volume) <= 1.0:
                raise RobotError(f"volume must lie in [0, 1], got {volume}")
            self.volume = float(volume)
        self._record("say", text=text, volume=self.volume)
        self.clock_s += SPEECH_S_PER_CHAR * len(text)

    def listen(self, duration_s: float) -> str | None:
        """Return the next scripted utterance (or None), recording the listening time."""
        heard = self._heard.pop(0) if self._heard else None
        self._record("listen", duration_s=float(duration_s), heard=heard)
        self.clock_s += float(duration_s)
        return heard

    def watch(self, duration_s: float, fps: float = 2.0) -> list[Frame]:
        """Capture frames without sweeping the head (none when the sim has no camera source:
        watching is still an action the reasoner filters, even with nothing to see)."""
        frames = self._frames(duration_s, fps) if self._source is not None else []
        self._record("watch", duration_s=float(duration_s), fps=float(fps), frames=len(frames))
        self.clock_s += float(duration_s)
        return frames

    def walk(self, x: float, y: float, theta: float = 0.0) -> None:
        """Record a moveTo(x, y, theta) in the robot frame."""
        self._record("walk", x=float(x), y=float(y), theta=float(theta))
        self.clock_s += move_s(x, y, theta)

    def close(self) -> None:
        """Record the end of the session once."""
        if not self._closed:
            self._closed = True
            self._record("close")

    # -- internals ------------------------------------------------------------------------

    def _record(self, action: str, **fields: Any) -> None:
        entry: dict[str, Any] = {"action": action, "t": round(self.clock_s, 6)}
        if self.location is not None:
            entry["location"] = self.location
        entry.update(fields)
        self.actions_log.append(entry)

    def _frames(self, duration_s: float, fps: float, on_frame: Callable[[Frame], None] | None = None) -> list[Frame]:
        if fps <= 0 or duration_s < 0:
            raise RobotError(f"capture needs fps > 0 and duration_s >= 0, got fps={fps}, "
                             f"duration_s={duration_s}")
        if self._source is None:
            where = f" at location {self.location!r}" if self.location is not None else ""
            raise RobotError(f"the simulated robot has no frame source{where}: give SimRobot a "
                             "FrameSource, or a mapping location -> FrameSource that names it")
        count = max(1, int(round(duration_s * fps)))
        frames = []
        for frame in _resample(self._source, count, fps):
            frames.append(frame)
            if on_frame is not None:
                on_frame(frame)
        return frames


def _resample(source: FrameSource, count: int, fps: float) -> Iterator[Frame]:
    """`count` frames at times k / fps: the source sub-sampled by its timestamps, cycled if short.

    Within one pass over the source, a frame is taken when its time (from the pass's first frame)
    has reached the next target time; frames without increasing timestamps are taken in order.
    When the source runs out, it is read again from the start.
    """
    step = 1.0 / fps
    produced = 0
    while produced < count:
        first_t: float | None = None
        prev_t: float | None = None
        pass_start = produced
        for frame in source.frames():
            t = float(frame.t)
            if first_t is None:
                first_t = t
            timed = prev_t is None or t > prev_t
            prev_t = t
            if timed and (t - first_t) + 1e-9 < (produced - pass_start) * step:
                continue
            yield Frame(image=frame.image, t=round(produced * step, 6), origin=frame.origin)
            produced += 1
            if produced >= count:
                return
        if first_t is None:
            name = getattr(source, "name", type(source).__name__)
            raise RobotError(f"frame source {name!r} yielded no frames")
