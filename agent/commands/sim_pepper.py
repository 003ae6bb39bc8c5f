"""`normbot sim-pepper`: a simulated Pepper serving NAOqi services over a real libqi session."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from typing import Any, Sequence

DESCRIPTION = """\
Run a simulated Pepper in the foreground until Ctrl-C. It listens on --listen with a real
libqi session (qi.Session().listenStandalone) and serves ALMemory, ALTextToSpeech, ALVideoDevice,
ALMotion, ALSpeechRecognition, ALTabletService, ALAutonomousLife, ALBasicAwareness and ALAudioDevice
(9 services, agent/robots/naoqi_sim.py) the way NAOqi 2.5 does, plus NormbotSim (getLog, hear). Its tablet shows nothing: it prints the page it is asked to show (`normbot run --channel web`
opens its answer page there with showWebview), so you can open that address yourself.
Its top camera serves the images of --images (one per getImageRemote, cycled) or the frames of
--video (looped), resized to 320x240 RGB; without either, a test pattern. Every call it receives
(speech, volume, head motion, moveTo, camera subscriptions) is printed.

Point the agent at it from another terminal:

  normbot sim-pepper --images photos/kitchen
  normbot run --robot pepper --qi-url tcp://127.0.0.1:9559

A line typed here (e.g. "yes") is heard by its ALSpeechRecognition, for sessions that answer by
speech (a phrase off the question's words comes back as its nearest word, unsure, as with word
spotting off). A line starting with ! makes something happen to the robot: !fall, !upright
(a safeguard then ends in "solitary"), !engage and !disengage (a person engages it: Autonomous
Life "interactive", then "solitary" again), !battery PERCENT, !hot (a wheel motor), !chest (the
chest button twice: rest), !hatch open|closed, !tablet-sleep, !tablet-app (an activity takes the
screen). With --listen tcp://127.0.0.1:0 it
picks a free port and prints the URL.

It behaves as a real Pepper (NAOqi 2.5) does where a client must cope, each switched off by an
option: Autonomous Life starts "solitary" (basic awareness turns the head after each head motion
and while the camera is read; ALDialog holds the speech recogniser; --autonomous-life disabled);
a second setVocabulary without pause(True) and removeAllContext raises NuanceContext's
"modifiable_grammar" error (--lenient-speech); a camera name takes 6 subscribers at most, kept
when the client goes away (--camera-limit 0); the tablet shows a blank page for pages it cannot reach (its own
loopback, addresses off its Wi-Fi network, anything while its Wi-Fi is off), showWebview returning
True all the same, and loads the others (--tablet-any-url, --tablet-network, --tablet-wifi-off);
the speech gain starts at 1.0 under a master volume of 60 (--tts-volume, --master-volume), the
voice and the recogniser speak --tts-language and --asr-language; moveTo returns nothing, and an
obstacle 1 m ahead stops a longer one with ALMotion/MoveFailed (--obstacle M, --no-obstacle);
the battery, the charger and the power hatch are --battery, --plugged, --hatch-open (an open
hatch refuses every move); --fall-at-frame N makes the robot fall at its Nth camera frame
(ALMotion/RobotIsFalling, robotHasFallen, Autonomous Life's "safeguard"). --freeze-after N
answers N calls and then none, the socket left open: a Wi-Fi link that died.
"""


def register(subparsers: Any) -> None:
    """Add `sim-pepper` to the normbot command line."""
    parser = subparsers.add_parser(
        "sim-pepper", help="run a simulated Pepper (NAOqi services over libqi) for --robot pepper",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    parser.set_defaults(func=run)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of sim-pepper (shared with `python -m agent.commands.sim_pepper`)."""
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--images", metavar="DIR", help="folder of images the camera serves")
    source.add_argument("--video", metavar="FILE", help="video file the camera serves (looped)")
    parser.add_argument("--listen", metavar="URL", default="tcp://127.0.0.1:9559",
                        help="where to listen (default: %(default)s; port 0 picks a free one)")
    parser.add_argument("--time-scale", type=float, default=1.0, metavar="S",
                        help="how long say/angleInterpolation/moveTo block, relative to the "
                        "robot (default: %(default)s; 0 = instant)")
    parser.add_argument("--hear", action="append", default=[], metavar="WORD",
                        help="a word the speech recognizer hears at its next subscribe "
                        "(repeatable: one word per subscribe, in order)")
    parser.add_argument("--quiet", action="store_true", help="do not print each recorded call")
    robot = parser.add_argument_group("the robot's ways (on by default, as on a real Pepper)")
    robot.add_argument("--autonomous-life", choices=["solitary", "interactive", "disabled"],
                       default="solitary", help="Autonomous Life's state at start (default "
                       "%(default)s: basic awareness moves the head, ALDialog holds the recogniser; "
                       "disabled: neither)")
    robot.add_argument("--lenient-speech", action="store_true",
                       help="let setVocabulary be called again, and while the recogniser runs, "
                       "without NAOqi's errors")
    robot.add_argument("--camera-limit", type=int, default=6, metavar="N",
                       help="camera subscribers per name (default %(default)s, as NAOqi; 0: no limit)")
    robot.add_argument("--tablet-any-url", action="store_true",
                       help="the tablet shows any page (default: it refuses its loopback, addresses "
                       "off its Wi-Fi network, and all but 198.18.0.1 while its Wi-Fi is off)")
    robot.add_argument("--tablet-network", action="append", metavar="CIDR",
                       help="the tablet's Wi-Fi network (repeatable; default: this machine's "
                       "networks, each address as a /24)")
    robot.add_argument("--tablet-wifi-off", action="store_true",
                       help="the tablet's Wi-Fi is off at start (getWifiStatus: DISCONNECTED)")
    robot.add_argument("--tts-volume", type=float, default=1.0, metavar="G",
                       help="ALTextToSpeech's gain at start, 0..1 (default %(default)s, as NAOqi)")
    robot.add_argument("--master-volume", type=int, default=60, metavar="N",
                       help="ALAudioDevice's master volume, 0..100 (default %(default)s)")
    obstacle = robot.add_mutually_exclusive_group()
    obstacle.add_argument("--obstacle", type=float, default=1.0, metavar="M",
                          help="an obstacle M metres ahead of each moveTo: a longer walk stops "
                          "there; moveTo returns nothing (void, as on NAOqi 2.5) and ALMemory raises "
                          "ALMotion/MoveFailed [\"Safety\", 1, position] (default %(default)s)")
    obstacle.add_argument("--no-obstacle", action="store_true",
                          help="no obstacle: moveTo arrives (unless a fall, a safeguard, rest, hot "
                          "wheels or the open hatch refuses it)")
    robot.add_argument("--tts-language", default="English", metavar="LANG",
                       help="the voice's language at start (default %(default)s; a real robot's is "
                       "often Japanese or French)")
    robot.add_argument("--asr-language", default="English", metavar="LANG",
                       help="the recogniser's language at start (default %(default)s)")
    robot.add_argument("--battery", type=int, default=80, metavar="PERCENT",
                       help="the battery's charge at start (default %(default)s)")
    robot.add_argument("--plugged", action="store_true", help="the charger is plugged in at start")
    robot.add_argument("--hatch-open", action="store_true",
                       help="the power hatch is open at start (every move is refused)")
    robot.add_argument("--fall-at-frame", type=int, metavar="N",
                       help="the robot falls at its Nth camera frame (default: never)")
    robot.add_argument("--freeze-after", type=int, metavar="N",
                       help="answer N NAOqi calls, then none, the socket left open (a dead "
                       "Wi-Fi link); default: always answer")


def _describe(entry: dict[str, Any]) -> str:
    args = ", ".join(f"{k}={v!r}" for k, v in entry["args"].items())
    stamp = time.strftime("%H:%M:%S", time.localtime(entry["t"]))
    return f"[{stamp}] {entry['service']}.{entry['method']}({args})"


def run(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C (or end of the process); print the URL first."""
    from agent.robots.naoqi_sim import SimPepperServer

    def show(entry: dict[str, Any]) -> None:
        if not args.quiet:
            print(_describe(entry), flush=True)

    server = SimPepperServer(
        images=args.images, video=args.video, listen_url=args.listen, time_scale=args.time_scale,
        volume=args.tts_volume, master_volume=args.master_volume,
        autonomous_life=args.autonomous_life, strict_speech=not args.lenient_speech,
        camera_limit=args.camera_limit, strict_tablet=not args.tablet_any_url,
        tablet_wifi=not args.tablet_wifi_off, tablet_networks=args.tablet_network,
        obstacle_m=None if args.no_obstacle else args.obstacle, freeze_after=args.freeze_after,
        tts_language=args.tts_language, asr_language=args.asr_language, battery=args.battery,
        plugged=args.plugged, hatch_open=args.hatch_open, fall_at_frame=args.fall_at_frame,
        on_record=show)
    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, on_term)  # `kill` stops it as cleanly as Ctrl-C
    try:
        with server:
            for word in args.hear:
                server.hear(word)
            print(f"sim-pepper listening on {server.url}", flush=True)
            print(f"connect with: normbot run --robot pepper --qi-url {server.url}   "
                  "(Ctrl-C to stop)", flush=True)
            threading.Thread(target=_hear_stdin, args=(server,), daemon=True).start()
            while True:
                time.sleep(0.5)
    except KeyboardInterrupt:
        print("sim-pepper stopped", flush=True)
    return 0


def _hear_stdin(server: Any) -> None:
    """Each line typed on stdin is a word the robot hears (until end of input)."""
    from normbot.errors import RobotError

    for line in sys.stdin:
        word = line.strip()
        if word.startswith("!"):
            print(f"sim-pepper: {happen(server, word[1:])}", flush=True)
            continue
        if word:
            try:
                delivered = server.hear(word)
            except RobotError as exc:  # the server stopped meanwhile
                print(f"sim-pepper: {exc}", flush=True)
                return
            state = "heard" if delivered else "queued for the next listen"
            print(f"sim-pepper: {word!r} {state}", flush=True)


def happen(server: Any, command: str) -> str:
    """Make `command` (fall, upright, engage, disengage, battery N, hot, chest, hatch open|closed,
    tablet-sleep, tablet-app) happen to the simulated robot; what happened, in words."""
    from normbot.errors import RobotError

    name, *rest = command.split()
    try:
        if name == "fall":
            server.fall()
        elif name == "upright":
            server.upright()
        elif name in ("engage", "disengage"):
            server.engage() if name == "engage" else server.disengage()
        elif name == "battery" and len(rest) == 1 and rest[0].isdigit():
            server.set_battery(int(rest[0]))
        elif name == "hot":
            server.heat("WheelFL")
        elif name == "chest":
            server.chest_double_click()
        elif name == "hatch" and rest in (["open"], ["closed"]):
            server.set_hatch(rest == ["open"])
        elif name in ("tablet-sleep", "tablet-app"):
            server.tablet_sleep() if name == "tablet-sleep" else server.tablet_taken()
        else:
            return (f"unknown !{command}: use !fall, !upright, !engage, !disengage, !battery PERCENT, !hot, "
                    "!chest, !hatch open|closed, !tablet-sleep, !tablet-app")
    except RobotError as exc:
        return str(exc)
    return f"!{command} done"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `python -m agent.commands.sim_pepper`: sim-pepper without the rest of normbot."""
    parser = argparse.ArgumentParser(prog="python -m agent.commands.sim_pepper",
                                     description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    args = parser.parse_args(argv)
    from normbot.errors import NormbotError

    try:
        return run(args)
    except NormbotError as exc:
        print(f"sim-pepper: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # python -m agent.commands.sim_pepper [options]
    sys.exit(main())
