"""`PepperRobot`: SoftBank Pepper (NAOqi 2.5) through libqi's Python bindings (`pip install qi`).

Its settings are one `PepperOptions` (agent/robots/config.py), kept as `robot.options`. Every
NAOqi call goes through its `QiLink` (qi_link.py, `robot.link`): each answer is waited for at
most a timeout, and qi's RuntimeError, or no answer, becomes a RobotConnectionError when the link
is gone (the behaviour loop then saves everything and says so), or a RobotError naming the
service and method otherwise. `qi` is imported in `setup()`, so this module imports without it.
Works the same against `normbot sim-pepper`. What the robot itself does around normbot
(Autonomous Life, the master volume, the camera's subscribers) is met in `pepper_naoqi.py`; what
stops it during a session (a void moveTo's MoveFailed, a fall, a safeguard, rest, the battery,
heat) in `pepper_safety.py`; leaving it as it was found, even after a killed session, in
`pepper_keep.py`; spoken answers in `pepper_speech.py`; the pre-flight check in `pepper_check.py`;
the tablet's page in `pepper_tablet.TabletWatch`. Those helpers take the robot as a
`PepperClient` (pepper_client.py) and share what the session found and changed in the open,
`robot.changes` (a `SessionChanges`).
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any, Callable, Sequence
from urllib.parse import urlparse

from normbot.errors import RobotError
from perception.types import Frame

from . import pepper_naoqi as naoqi
from . import pepper_keep as keeping
from . import pepper_safety as safety
from . import pepper_speech as speech
from .config import PepperOptions
from .motion import LOOK_PITCH, LOOK_TURN, MOVE_WAIT_FACTOR, SAY_WAIT_S_PER_CHAR, move_s, sweep_keyframes
from .pepper_client import SessionChanges
from .pepper_codec import (CAMERA_NAME, DEFAULT_QI_URL, K_BGR, K_QVGA, K_RGB, K_YUV, MIN_CONFIDENCE,
                           RESOLUTIONS, TOP_CAMERA, best_word, decode_alimage, import_qi, is_loopback)
from .pepper_tablet import TabletWatch
from .qi_link import QiLink

__all__ = ["PepperRobot", "PepperOptions", "decode_alimage", "best_word", "import_qi", "DEFAULT_QI_URL",
           "CAMERA_NAME", "TOP_CAMERA", "K_QVGA", "K_RGB", "K_BGR", "K_YUV", "RESOLUTIONS", "MIN_CONFIDENCE"]


class PepperRobot:
    """Pepper over NAOqi: camera, speech, head sweep, walking and speech recognition.

    Nothing is contacted until `setup()`. Made from a `PepperOptions` (`options=`), or from the
    qi URL and PepperOptions' fields as keywords: `PepperRobot("tcp://10.0.0.5:9559",
    call_timeout_s=5)`. `qi_url` is the robot's NAOqi address (`tcp://<robot IP>:9559`) or a
    `normbot sim-pepper` URL.
    """

    name = "pepper"

    def __init__(self, qi_url: str | None = None, *, options: PepperOptions | None = None,
                 **settings: Any) -> None:
        if options is None:
            options = PepperOptions(**({"qi_url": qi_url} if qi_url is not None else {}), **settings)
        elif qi_url is not None or settings:
            raise TypeError("PepperRobot takes options= or the qi URL and settings, not both")
        self.options = options
        self.link = QiLink(options.qi_url, connect_timeout_s=options.connect_timeout_s,
                           call_timeout_s=options.call_timeout_s, user=options.qi_user,
                           password=options.qi_password)
        #: One-line notices for the person at the computer (master volume, Autonomous Life, ...).
        self.notify: Callable[[str], None] = options.notify or (lambda text: None)
        #: Where what the robot had before this session is recorded (an agent.state.RobotKeep, from
        #: the options' path; None: not recorded, put back at close only): see pepper_keep.
        keep = options.keep
        if keep is not None and not hasattr(keep, "read"):
            from agent.state import RobotKeep

            keep = RobotKeep(keep)
        self.keep = keep
        #: What this session found on the robot and changed (the helpers read and write it).
        self.changes = SessionChanges()
        #: Read at setup: Autonomous Life's state, the master volume (0..100).
        self.life_state: str | None = None
        self.master_volume: int | None = None
        self.actions_log: list[dict[str, Any]] = []
        self.location: str | None = None
        #: The session's watch over falls, safeguards, rest, battery and heat (from setup).
        self.safety: safety.SafetyWatch | None = None
        #: What the last `recognize` heard and did not take (outside the vocabulary, unsure), or None.
        self.rejected: str | None = None
        #: When a device last loaded the page shown on the tablet (the web app's view sets it; see
        #: pepper_tablet.TabletWatch), and how long a shown page may take to report in.
        self.tablet_loaded_at: Callable[[], float | None] | None = None
        self.tablet_load_s = 8.0
        #: The page kept on the tablet (show_webview), or None.
        self.tablet: TabletWatch | None = None
        self._lock = threading.Lock()
        #: Called with each camera frame as it comes (the web page's live camera), if set.
        self.on_frame: Callable[[Frame], None] | None = None

    @property
    def qi_url(self) -> str:
        """The robot's NAOqi address (the options')."""
        return self.options.qi_url

    # -- connection ------------------------------------------------------------------------

    def setup(self) -> None:
        """Connect to NAOqi at `qi_url`, then make the robot ready: camera subscriptions an
        earlier session left are released, Autonomous Life is read (and disabled if so chosen),
        the master volume and speech gain are read and told, the robot is woken up.
        RobotConnectionError when the robot cannot be reached."""
        self.connect()
        try:
            before = keeping.begin(self)  # what a dead session left is put back, the rest recorded
            gain = before.get("gain")
            self.changes.initial_gain = self.changes.gain = (
                float(gain) if gain is not None else float(self.call("ALTextToSpeech", "getVolume")))
            naoqi.release_stale_cameras(self)
            naoqi.settle_autonomous_life(self)
            safety.refuse_if_stopped(self)  # fallen, or in safeguard: no session
            naoqi.read_master_volume(self)
            naoqi.set_voice_language(self)
            if self.options.wake_up and not self.call("ALMotion", "robotIsWakeUp"):
                self.call("ALMotion", "wakeUp")
            self.safety = safety.SafetyWatch(self)  # a fall, a safeguard, rest, battery, heat
            self.safety.start()
        except BaseException:
            self.close()
            raise
        self.record("setup", url=self.qi_url)

    def connect(self) -> None:
        """Only connect (tcp:// for NAOqi 2.5; tcps:// with a user and password for 2.9)."""
        self.link.open()

    @property
    def connected(self) -> bool:
        """True while the qi session is up."""
        return self.link.connected

    def call(self, service: str, method: str, *args: Any, async_: bool = False,
             timeout_s: float | None = None) -> Any:
        """`service.method(*args)` over qi (a qi.Future when `async_`), errors converted: the one
        way the robot talks to NAOqi (QiLink.call); usable for services it does not wrap."""
        return self.link.call(service, method, *args, async_=async_, timeout_s=timeout_s)

    def record(self, action: str, **fields: Any) -> None:
        """Add `action` with `fields` (and the place, and the time) to `actions_log`."""
        entry: dict[str, Any] = {"action": action, "t": time.time()}
        if self.location is not None:
            entry["location"] = self.location
        entry.update(fields)
        with self._lock:
            self.actions_log.append(entry)

    # -- the Robot protocol ---------------------------------------------------------------

    def arrive(self, location: str) -> None:
        """Note the location (a human brings Pepper there; NAOqi is not told)."""
        self.location = location
        self.record("arrive", location=location)
        if self.tablet is not None:  # the page gone while the robot was brought here: shown again
            self.tablet.keep()

    def capture(self, duration_s: float, fps: float, sweep: bool = True,
                on_frame: Callable[[Frame], None] | None = None) -> list[Frame]:
        """Top-camera frames (320x240 RGB) for `duration_s` at `fps`, sweeping the head if asked;
        each frame goes to `on_frame` (the features are computed while the head still turns)."""
        if fps <= 0 or duration_s < 0:
            raise RobotError(f"capture needs fps > 0 and duration_s >= 0, got fps={fps}, "
                             f"duration_s={duration_s}")
        safety.check_safety(self)
        count = max(1, int(round(duration_s * fps)))
        cam_fps = min(30, max(1, int(math.ceil(fps))))
        paused = naoqi.pause_awareness(self)  # or basic awareness turns the head while we look
        try:
            return self._capture(duration_s, fps, count, cam_fps, sweep, on_frame)
        finally:
            if paused:
                naoqi.resume_awareness(self)

    def _capture(self, duration_s: float, fps: float, count: int, cam_fps: int,
                 sweep: bool, on_frame: Callable[[Frame], None] | None) -> list[Frame]:
        handle = self.call("ALVideoDevice", "subscribeCamera", CAMERA_NAME, TOP_CAMERA, K_QVGA,
                            K_RGB, cam_fps)
        if not handle:
            raise RobotError(naoqi.no_camera_handle(self))
        self.changes.camera_handle = str(handle)
        motion = None
        frames: list[Frame] = []
        try:
            if sweep:
                naoqi.level_head(self)  # basic awareness may have left it looking up at a face
                angles, times = sweep_keyframes(duration_s, self.options.sweep_yaw)
                # HeadPitch is held level all along: HeadYaw alone would keep any pitch it had
                motion = self.call("ALMotion", "angleInterpolation", ["HeadYaw", "HeadPitch"],
                                   [angles, [LOOK_PITCH] * len(times)], [times, times], True,
                                   async_=True)
                self.record("motion", method="angleInterpolation", joint="HeadYaw",
                             angles=angles, times=times, pitch=LOOK_PITCH)
            start = time.monotonic()
            # the frames spread over the whole sweep, the last one as the head reaches its end:
            # no wait between the last view and the robot's first words
            step = duration_s / (count - 1) if count > 1 else 0.0
            for k in range(count):
                delay = start + k * step - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                safety.check_safety(self)  # a fall mid-sweep: no more frames, nothing said about them
                image = self.call("ALVideoDevice", "getImageRemote", handle)
                if image is None:  # NAOqi gives None when no new image is ready yet
                    continue
                frames.append(Frame(image=decode_alimage(image), t=time.monotonic() - start,
                                    origin=f"pepper:{self.qi_url}:camera{TOP_CAMERA}"))
                if on_frame is not None:
                    on_frame(frames[-1])
                if self.on_frame is not None:  # a live view follows the sweep
                    self.on_frame(frames[-1])
            if motion is not None:
                self.link.wait(motion, "ALMotion.angleInterpolation (head sweep)",
                               duration_s + self.options.call_timeout_s)
        finally:
            self._unsubscribe_camera(handle)
        if not frames:
            raise RobotError(f"the camera of Pepper at {self.qi_url} gave no image in "
                             f"{duration_s} s")
        self.record("capture", duration_s=float(duration_s), fps=float(fps), sweep=bool(sweep),
                     frames=len(frames))
        return frames

    def _unsubscribe_camera(self, handle: str) -> None:
        """Release the camera (a link that is gone cannot: the next session's setup does it)."""
        if self.connected:
            self.call("ALVideoDevice", "unsubscribe", handle)
            self.changes.camera_handle = None

    def say(self, text: str, volume: float | None = None) -> None:
        """ALTextToSpeech.say(text), after setVolume(volume) when a volume is given.

        The volume is the synthesiser's gain, a fraction of the robot's master volume (which is
        read at setup and never changed): quiet speech stays quiet, relative to what the robot's
        owner set. The log keeps the resulting level, gain x master / 100."""
        safety.check_safety(self)
        if volume is not None:
            if not 0.0 <= float(volume) <= 1.0:
                raise RobotError(f"volume must lie in [0, 1], got {volume}")
            self.call("ALTextToSpeech", "setVolume", float(volume))
            self.changes.gain = float(volume)
        self.call("ALTextToSpeech", "say", str(text),
                  timeout_s=self.options.call_timeout_s + SAY_WAIT_S_PER_CHAR * len(str(text)))
        level = (None if self.changes.gain is None or self.master_volume is None
                 else round(self.changes.gain * self.master_volume / 100.0, 6))
        self.record("say", text=text, volume=volume, level=level)

    def listen(self, duration_s: float) -> str | None:
        """Word spotted by ALSpeechRecognition (`listen_vocabulary`) within `duration_s`, or None."""
        heard = self.recognize(self.options.listen_vocabulary, duration_s)
        self.record("listen", duration_s=float(duration_s), heard=heard)
        return heard

    def watch(self, duration_s: float, fps: float | None = None) -> list[Frame]:
        """Camera capture without the head sweep."""
        return self.capture(duration_s, fps or self.options.watch_fps, sweep=False)

    def look_again(self, duration_s: float, fps: float, on_frame: Callable[[Frame], None] | None = None,
                   turn: bool = True) -> list[Frame]:
        """A second look: turn in place by LOOK_TURN (if `turn`) to face more of the room, then
        sweep the head again (a turn cut short still looks, at what it faces)."""
        if turn:
            self.walk(0.0, 0.0, LOOK_TURN)
        return self.capture(duration_s, fps, sweep=True, on_frame=on_frame)

    def walk(self, x: float, y: float, theta: float = 0.0) -> bool:
        """ALMotion.moveTo(x, y, theta): metres and radians in the robot frame (blocks).

        moveTo returns nothing (void) on a robot, whether the move was done or not: what says
        it was not is ALMemory's "ALMotion/MoveFailed" ([cause, status, position]: an obstacle,
        a fall or safeguard, the power hatch open, hot wheels), raised before moveTo returns,
        and the odometry (getRobotPosition) short of the goal. Either one: False, and the log
        says done=False with the cause."""
        safety.check_safety(self)
        walk_s = MOVE_WAIT_FACTOR * move_s(x, y, theta)
        failed: list[Any] = []
        got = threading.Event()

        def on_failed(value: Any) -> None:
            failed.append(value)
            got.set()

        with safety.watching(self, "ALMotion/MoveFailed", on_failed):
            start = safety.robot_position(self)
            self.call("ALMotion", "moveTo", float(x), float(y), float(theta),
                      timeout_s=self.options.call_timeout_s + walk_s)
            end = safety.robot_position(self)
            short = safety.stopped_short(start, end, x, y, theta)
            if short and not failed:  # the event may trail moveTo's answer over the network
                got.wait(safety.MOVE_EVENT_GRACE_S)
        done = not failed and not short
        cause = safety.move_failure(failed[0]) if failed else ("short of the goal" if short else None)
        self.record("walk", x=float(x), y=float(y), theta=float(theta), done=done,
                     **({"why": cause} if cause else {}))
        if not done:
            self.notify(f"the walk ({x:g} m, {y:g} m, {theta:g} rad) was not done: {cause}")
        safety.check_safety(self)
        return done

    def close(self) -> None:
        """Put back what setup changed (the speech gain, Autonomous Life, a camera subscription
        still open), each within the call timeout, and close the session. Safe to call twice;
        a dead link is closed without asking the robot anything."""
        if not self.link.is_open:
            return
        try:
            if self.tablet is not None:
                self.tablet.cancel()
            if self.safety is not None:
                self.safety.stop()
            if self.connected:
                naoqi.restore(self)
        finally:
            self.link.close()
            self.record("close")

    # -- the tablet ----------------------------------------------------------------------

    def show_webview(self, url: str) -> bool:
        """Open `url` on Pepper's chest tablet (ALTabletService.showWebview): True when shown.

        The tablet is a device of its own on its own Wi-Fi: a page it cannot reach (this
        computer's loopback, an address off its network, its Wi-Fi off) is not shown, and the
        RobotError says why and what to do."""
        host = urlparse(url).hostname or ""
        sent = time.monotonic()
        shown = bool(self.call("ALTabletService", "showWebview", str(url)))
        self.record("tablet", method="showWebview", url=url, shown=shown)
        if not shown:
            raise RobotError(naoqi.why_not_shown(self, url, host, is_loopback(host)))
        # True may still be a blank page: watched
        if self.tablet is not None:
            self.tablet.cancel()
        self.tablet = TabletWatch(self, str(url), self.tablet_loaded_at, self.tablet_load_s, shown_at=sent)
        return shown

    def hide_webview(self) -> None:
        """Close the page on the tablet (ALTabletService.hideWebview)."""
        if self.tablet is not None:
            self.tablet.cancel()
            self.tablet = None
        self.call("ALTabletService", "hideWebview")
        self.record("tablet", method="hideWebview")

    # -- speech recognition ---------------------------------------------------------------

    def recognize(self, vocabulary: Sequence[str], timeout_s: float,
                  min_confidence: float | None = None, stop: threading.Event | None = None) -> str | None:
        """The word of `vocabulary` ALSpeechRecognition hears within `timeout_s`, or None.

        The vocabulary is set once per session (paused; a grammar left by someone else is
        removed first), then ALMemory "WordRecognized" subscriber, subscribe, wait, then always
        unsubscribe and disconnect. A hearing is taken only when its best phrase is a word of
        `vocabulary` at confidence >= `min_confidence` (MIN_CONFIDENCE, 0.5); anything else
        ("I don't know" returned as its nearest word, "hello" from ALDialog's grammar, a word
        said too unclearly) ends the wait with None and `rejected` says what it was, so the
        question is asked again. Setting `stop` (from another thread: the question was
        answered on the web page) ends the wait within 50 ms, with None.
        """
        return speech.recognize(self, vocabulary, timeout_s, min_confidence, stop)
