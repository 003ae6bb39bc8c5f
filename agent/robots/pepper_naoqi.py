"""What a real Pepper does around normbot, and how `PepperRobot` meets it (NAOqi 2.5, and 2.9's port).

- Connecting (NAOqi 2.5's tcp://IP:9559, 2.9's tcps://IP:9503 with a user and password): qi_link.py.
- Camera: a subscriber name is taken at most six times, and a session that was killed leaves its
  subscriptions behind; setup releases normbot's leftovers, an empty handle is a clear error.
- Autonomous Life: read at setup; disabled only when the user says so (and put back at close);
  otherwise basic awareness is paused while the robot looks, so the head stays where it is sent.
- Volume: ALTextToSpeech's gain applies on top of ALAudioDevice's master volume, which is read,
  told and left alone.
- Speech recognition: the vocabulary is set once per session, paused; a grammar someone else left
  ("modifiable_grammar" already exists) is removed first.
- Tablet: why showWebview said no (its Wi-Fi, its network), and what to do.

Each function takes the robot (a `PepperClient`: PepperRobot) and talks to NAOqi only through
`robot.call`; what it finds and changes is kept in `robot.changes`.
"""

from __future__ import annotations

import re

from normbot.errors import RobotConnectionError, RobotError

from . import pepper_keep as keeping
from .base import LOUD_VOLUME, QUIET_VOLUME
from .motion import LOOK_PITCH
from .pepper_client import PepperClient
from .pepper_codec import CAMERA_NAME, ROBOT_FROM_TABLET

#: Below this master volume (0..100) quiet speech is hard to hear.
LOW_MASTER_VOLUME = 30
_GRAMMAR_EXISTS = "already exists"


# -- camera ----------------------------------------------------------------------------------------

def is_ours(handle: str) -> bool:
    """`handle` is a camera subscription normbot made (NAME or NAME_k)."""
    return re.fullmatch(re.escape(CAMERA_NAME) + r"(_\d+)?", handle) is not None


def release_stale_cameras(robot: PepperClient) -> list[str]:
    """Unsubscribe the camera handles an earlier normbot session left (killed, or its link lost)."""
    stale = [str(h) for h in robot.call("ALVideoDevice", "getSubscribers") if is_ours(str(h))]
    for handle in stale:
        robot.call("ALVideoDevice", "unsubscribe", handle)
    if stale:
        robot.notify(f"released {len(stale)} camera subscription(s) an earlier session left on Pepper "
                     f"({', '.join(stale)})")
    robot.record("camera_cleanup", handles=stale)
    return stale


def no_camera_handle(robot: PepperClient) -> str:
    return (f"ALVideoDevice.subscribeCamera gave no camera handle for {CAMERA_NAME!r} on Pepper at "
            f"{robot.qi_url}: NAOqi takes a name 6 times at most, and they are taken (another client, "
            "or a session killed since this one started); run again (setup releases normbot's), or "
            "restart NAOqi")


# -- Autonomous Life and basic awareness -----------------------------------------------------------

def settle_autonomous_life(robot: PepperClient) -> None:
    """Read Autonomous Life's state; disable it if the user chose so (asked when not told)."""
    try:
        state = str(robot.call("ALAutonomousLife", "getState"))
    except RobotConnectionError:
        raise
    except RobotError as exc:  # a NAOqi without it (a bare qi peer, a NAO simulator)
        robot.life_state = None
        robot.notify(f"could not read Autonomous Life ({exc}); its head tracking may move the camera")
        return
    robot.life_state = state
    robot.record("autonomous_life", state=state)
    if state in ("disabled", "safeguard"):  # safeguard: setup refuses the session, nothing changed
        return
    choice = robot.options.autonomous_life
    if choice is None:
        question = (f"Autonomous Life is '{state}' on Pepper: it turns the head towards people and "
                    "holds the speech recogniser. Disable it for this session (it is put back at the "
                    "end)?")
        choice = "disable" if robot.options.ask is not None and robot.options.ask(question) else "keep"
    if choice == "disable":
        robot.call("ALAutonomousLife", "setState", "disabled")
        robot.changes.restore_life = "solitary" if state == "interactive" else state
        robot.changes.pause_awareness = False
        robot.notify(f"Autonomous Life disabled for this session (it was '{state}'; put back at the end)")
        return
    try:
        robot.changes.pause_awareness = bool(robot.call("ALBasicAwareness", "isEnabled"))
    except RobotConnectionError:
        raise
    except RobotError:
        robot.changes.pause_awareness = False
    robot.notify(f"Autonomous Life stays '{state}'; basic awareness is paused while the robot looks "
                 "around (--autonomous-life disable switches it off for the session)")


def pause_awareness(robot: PepperClient) -> bool:
    """Pause basic awareness for a capture, if it runs; True when it was paused here."""
    if not robot.changes.pause_awareness or robot.call("ALBasicAwareness", "isAwarenessPaused"):
        return False
    robot.call("ALBasicAwareness", "pauseAwareness")
    return True


def level_head(robot: PepperClient, tolerance: float = 0.05) -> None:
    """Bring HeadPitch to the look's pitch before a sweep, when it is off (basic awareness
    pitches the head up to the face it tracks; a sweep that drives HeadYaw alone keeps that)."""
    pitch = float(robot.call("ALMotion", "getAngles", ["HeadPitch"], True)[0])
    if abs(pitch - LOOK_PITCH) > tolerance:
        robot.call("ALMotion", "angleInterpolation", ["HeadPitch"], [[LOOK_PITCH]], [[0.4]], True)
        robot.record("motion", method="angleInterpolation", joint="HeadPitch", angles=[LOOK_PITCH],
                      was=round(pitch, 3))


def resume_awareness(robot: PepperClient) -> None:
    if robot.connected:
        robot.call("ALBasicAwareness", "resumeAwareness")


# -- volume ----------------------------------------------------------------------------------------

def read_master_volume(robot: PepperClient) -> None:
    """Read ALAudioDevice's master volume (0..100) and say it, with the speech gain."""
    try:
        robot.master_volume = int(robot.call("ALAudioDevice", "getOutputVolume"))
    except RobotConnectionError:
        raise
    except RobotError as exc:
        robot.notify(f"could not read Pepper's master volume ({exc})")
        return
    gain = robot.changes.initial_gain
    robot.record("volume", master=robot.master_volume, gain=gain)
    note = (f"Pepper's master volume is {robot.master_volume} of 100 (speech gain {gain:g}); normbot "
            f"speaks at {LOUD_VOLUME:g} (loud) or {QUIET_VOLUME:g} (quiet) of it and leaves it as it is")
    if robot.master_volume < LOW_MASTER_VOLUME:
        note += "; quiet speech will be hard to hear: raise the volume on the robot first"
    robot.notify(note)


# -- speech recognition ----------------------------------------------------------------------------

def set_vocabulary(robot: PepperClient, words: list[str]) -> None:
    """Give ALSpeechRecognition `words` once per session: paused, the language set, and a grammar
    already there (NAOqi keeps one "modifiable_grammar" per vocabulary) removed first."""
    key = (robot.options.language, tuple(words))
    if robot.changes.vocabulary == key:
        return
    robot.call("ALSpeechRecognition", "pause", True)
    try:
        robot.call("ALSpeechRecognition", "setLanguage", robot.options.language)
        try:
            robot.call("ALSpeechRecognition", "setVocabulary", words, False)
        except RobotConnectionError:
            raise
        except RobotError as exc:
            if _GRAMMAR_EXISTS not in str(exc):
                raise
            robot.call("ALSpeechRecognition", "removeAllContext")
            keeping.changed(robot, grammar_removed=True)
            robot.call("ALSpeechRecognition", "setVocabulary", words, False)
        keeping.changed(robot, vocabulary_set=True)  # removed again at close
    finally:
        if robot.connected:
            robot.call("ALSpeechRecognition", "pause", False)
    robot.changes.vocabulary = key


# -- the tablet ------------------------------------------------------------------------------------

def why_not_shown(robot: PepperClient, url: str, host: str, loopback: bool) -> str:
    """Why the tablet did not show `url`, and what to do, in one line."""
    try:
        wifi = str(robot.call("ALTabletService", "getWifiStatus"))
    except RobotConnectionError:
        raise
    except RobotError:
        wifi = "unknown"
    reasons = []
    if wifi != "CONNECTED" and host != ROBOT_FROM_TABLET:
        reasons.append(f"its Wi-Fi is {wifi}: connect the tablet to this computer's network (its "
                       "settings, or ALTabletService.enableWifi)")
    if loopback:
        reasons.append(f"{host} is the tablet's own loopback, not this computer: serve the page with "
                       "--web-host set to this computer's address on the robot's network (or 0.0.0.0)")
    elif not reasons:
        reasons.append(f"it cannot reach {host} from its Wi-Fi network: serve the page (--web-host) on "
                       "this computer's address on the network the tablet is on")
    return f"Pepper's tablet did not show {url}: " + "; and ".join(reasons)


# -- the end ---------------------------------------------------------------------------------------

def restore(robot: PepperClient) -> None:
    """Put back what the session changed (a camera subscription still open, then everything
    pepper_keep recorded); each failure is logged, the rest still done; all put back: the
    record in the state folder goes."""
    if robot.changes.camera_handle is not None and robot.connected:
        try:
            robot.call("ALVideoDevice", "unsubscribe", robot.changes.camera_handle)
        except RobotError as exc:
            robot.record("close_error", call="ALVideoDevice.unsubscribe", error=str(exc))
    robot.changes.camera_handle = None
    robot.changes.restore_life = None
    if robot.changes.before is None:
        return
    done, failed = keeping.put_back(robot, robot.changes.before)
    robot.record("restored", restored=done, failed=failed)
    if not failed and robot.connected and robot.keep is not None:
        robot.keep.clear()


def set_voice_language(robot: PepperClient) -> None:
    """Speak `robot.options.language`: ALTextToSpeech keeps the robot's own language (often Japanese
    or French) until told; it is set for the session and put back at close."""
    try:
        voice = str(robot.call("ALTextToSpeech", "getLanguage"))
    except RobotConnectionError:
        raise
    except RobotError:
        return  # a NAOqi without it: the check says so
    if voice == robot.options.language:
        return
    try:
        available = [str(x) for x in robot.call("ALTextToSpeech", "getAvailableLanguages")]
    except RobotConnectionError:
        raise
    except RobotError:
        available = [robot.options.language]
    if robot.options.language not in available:
        robot.notify(f"Pepper's voice speaks {voice} and has no {robot.options.language} "
                     f"({', '.join(available)}): "
                     "the questions will be said in a voice that does not know the words")
        return
    robot.call("ALTextToSpeech", "setLanguage", robot.options.language)
    robot.record("voice", language=robot.options.language, was=voice)
    robot.notify(f"Pepper's voice was set from {voice} to {robot.options.language} for this session "
                 "(put back at the end)")
