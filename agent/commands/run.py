"""`normbot run`: an interactive session, the human answering at the keyboard (as in the paper) or,
with `--channel web`, on a web page beside it (a phone, a laptop, Pepper's tablet)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

from agent.commands import DEFAULT_HELP, POLICY_HELP, plural
from agent.robots.qi_link import QI_TIMEOUT_S
from perception.model import GUESS_MARGIN
from perception.types import CLIP_S


#: Where --channel web serves the page unless told otherwise: this machine only.
WEB_HOST, WEB_PORT = "127.0.0.1", 8080
#: Where --robot pepper connects unless told otherwise: NAOqi 2.5 on this machine (a sim-pepper).
QI_URL = "tcp://127.0.0.1:9559"
#: The documented per-action decision thresholds (agent/thresholds.py reads them).
DEFAULT_THRESHOLDS = Path(__file__).resolve().parent.parent / "thresholds.yaml"
DEFAULT_BEHAVIOUR = [{"speak": "Hello! I am Pepper."}, {"listen": 3}, {"watch": 2}, {"walk": [0.5, 0.0, 0.0]}]


def _behaviour(path: Path | None) -> list:
    from agent.behaviour import parse_behaviour
    from normbot.errors import ScenarioError
    from normbot.fileio import read_yaml

    if path is None:
        return parse_behaviour(DEFAULT_BEHAVIOUR)
    return parse_behaviour(read_yaml(path, "behaviour", ScenarioError), str(path))


def _place_id(k: int, name: str, done: "set[str]") -> str:
    """A photo tour's place id: its number and name (`01-kitchen` for a folder `kitchen`), or
    the folder's own name where it is numbered already (`01-kitchen`, not `01-01-kitchen`). A
    session begun before that rule resumes under the ids it has (`done`, from session.json)."""
    import re

    old = f"{k + 1:02d}-{name}"
    return name if re.match(r"\d+[-_ ]", name) and old not in done else old


def _done_before(state: Any) -> "set[str]":
    """The places a --state folder's session has done (empty: none, or no folder); reads only."""
    from agent.state import StateDir

    if not Path(state).is_dir():
        return set()
    with StateDir(state, lock=False) as peek:
        return set(peek.read_progress().done)


def _sim_source(where: str, fps: float, photos: int | None = None, max_photos: int | None = None, clip_s: float = CLIP_S):
    """The frame source for one place (a folder of photos or a video), checked now: its first
    frame is read, so a file that is not a video fails here, not at the place. A folder with
    `max_photos` gives its looks: a sweep over its first `photos` (3 unless given), then one more
    photo per second look (a sweep of clip_s / photos seconds each), up to `max_photos`."""
    from perception.sources import SOURCES, list_images
    from normbot.errors import PerceptionError

    PanSource, VideoSource = SOURCES["pan"], SOURCES["video"]

    path = Path(where).expanduser()
    looks = None
    if path.is_dir():
        images = list_images(path)
        if not images:
            raise PerceptionError(f"{path}: no images in this folder")
        if max_photos is not None:
            first = min(photos or 3, len(images))
            looks = [PanSource(images[:first], fps=fps, duration_s=clip_s)]
            looks += [PanSource([p], fps=fps, duration_s=clip_s / first) for p in images[first:max(first, max_photos)]]
            source = looks[0]
        else:
            source = PanSource(images[:photos] if photos else images, fps=fps, duration_s=clip_s)
    elif path.is_file():
        source = VideoSource(path, fps=fps)
    else:
        raise PerceptionError(f"{path}: no such folder of photos or video file")
    frames = source.frames()
    try:
        next(iter(frames), None)
    finally:
        getattr(frames, "close", lambda: None)()
    return looks if looks is not None and len(looks) > 1 else source


def _pepper_options(args: argparse.Namespace) -> Any:
    """PepperRobot's options from the command line: the link's timeout, Autonomous Life (asked at a
    terminal when --autonomous-life is not given), NAOqi 2.9's user and password, notices."""
    password = None
    if args.qi_user:
        password = os.environ.get("NORMBOT_QI_PASSWORD")
        if password is None:
            import getpass

            password = getpass.getpass(f"NAOqi password for {args.qi_user} at {args.qi_url}: ")
    def at_the_terminal(question: str) -> bool:
        return input(f"normbot: {question} [y/N] ").strip().lower() in ("y", "yes")

    ask = at_the_terminal if args.autonomous_life is None and sys.stdin.isatty() else None
    from agent.robots import PepperOptions

    return PepperOptions(qi_url=args.qi_url, call_timeout_s=args.qi_timeout, autonomous_life=args.autonomous_life,
                         ask=ask, qi_user=args.qi_user, qi_password=password,
                         notify=lambda text: print(f"normbot: {text}", flush=True),
                         # what the robot had before the session, in the state folder: put back by
                         # the next session if this one dies (agent.state.RobotKeep)
                         keep=Path(args.state) / "robot.json")


#: The options only a real Pepper uses, each with its default: one given (not left at its default)
#: with another robot is refused, so that nobody believes it did something (found in review:
#: `--robot sim --speech` silently took typed answers). --check's refusal is the same.
PEPPER_ONLY = {"--check": False, "--qi-url": QI_URL, "--qi-user": None, "--qi-timeout": QI_TIMEOUT_S,
               "--autonomous-life": None, "--speech": False}


def _pepper_only_given(args: argparse.Namespace) -> list[str]:
    """The Pepper-only options set on this command line (to a value other than its default)."""
    return [flag for flag, default in PEPPER_ONLY.items() if getattr(args, flag[2:].replace("-", "_")) != default]


def _listed(items: list[str]) -> str:
    """"a", "a and b", "a, b and c"."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _check(args: argparse.Namespace) -> int:
    """`normbot run --robot pepper --check`: connect, read what a session needs, report, exit."""
    from agent.robots.pepper import PepperRobot
    from agent.robots.pepper_check import preflight

    robot = PepperRobot(options=_pepper_options(args))
    robot.connect()  # a robot that is not there: RobotConnectionError, exit 2
    try:
        rows = preflight(robot, tablet=args.channel == "web")  # the tablet only when it is used
    finally:
        robot.close()
    for item, ok, detail in rows:
        print(f"  {'ok ' if ok else 'NO '} {item:<16} {detail}")
    bad = [item for item, ok, _ in rows if not ok]
    print(f"normbot: Pepper at {args.qi_url} is ready for a session" if not bad else
          f"normbot: Pepper at {args.qi_url} needs attention: {', '.join(bad)} (see above)")
    return 1 if bad else 0


def _run(args: argparse.Namespace) -> int:
    from agent.thresholds import ThresholdTable, ThresholdsError
    from agent.report import print_table
    from agent.state import StateDir
    from knowledge.names import clean_name
    from normbot.errors import PerceptionError

    if args.robot != "pepper":
        given = _pepper_only_given(args)
        if given:  # the simulated robot has no NAOqi link and no speech recogniser: they would change nothing
            one = len(given) == 1
            print(f"normbot: error: {_listed(given)} {'is' if one else 'are'} for a real Pepper only (the simulated "
                  "robot has no NAOqi link and no speech recogniser): add --robot pepper, or leave "
                  f"{'it' if one else 'them'} out", file=sys.stderr)
            return 2
    if args.guess_margin is not None and not 0.0 <= args.guess_margin < 1.0:
        print(f"normbot: error: --guess-margin must be within [0, 1) (0: never), got {args.guess_margin:g}",
              file=sys.stderr)
        return 2
    if args.qi_timeout <= 0:
        print("normbot: error: --qi-timeout must be > 0 seconds", file=sys.stderr)
        return 2
    if args.check:
        return _check(args)
    if args.channel != "web" and (args.web_host != WEB_HOST or args.web_port != WEB_PORT):
        print("normbot: error: --web-host and --web-port are for the web page: add --channel web", file=sys.stderr)
        return 2
    if args.budget < 0 or args.clip <= 0 or args.fps <= 0:
        print("normbot: error: --budget must be >= 0, --clip and --fps > 0", file=sys.stderr)
        return 2
    if (args.photos is not None and args.photos < 1) or (args.max_photos is not None and args.max_photos < (args.photos or 3)):
        print("normbot: error: --photos must be >= 1 and --max-photos at least --photos (3 when not given)", file=sys.stderr)
        return 2
    try:  # per action, from --thresholds (default agent/thresholds.yaml); --allow-bel etc. set one for all
        thresholds = ThresholdTable.load(args.thresholds).overridden(
            block_pl=args.block_pl, allow_bel=args.allow_bel, require_bel=args.require_bel)
    except ThresholdsError as exc:
        print(f"normbot: error: {exc}", file=sys.stderr)
        return 2
    # everything that can be checked is checked before the state folder is made or the robot moves
    behaviour = _behaviour(args.behaviour)
    tours = sources = None
    if args.robot in SHOWN_SCENES:  # --images and --video: a photo tour, for a robot shown its places' frames
        if args.images:
            if not args.images.is_dir():
                raise PerceptionError(f"{args.images}: {'not a folder' if args.images.exists() else 'no such folder'} "
                                      "(--images takes a folder of place folders, or of photos)")
            folders = sorted(p for p in args.images.iterdir() if p.is_dir()) or [args.images]
            # a folder's name may hold a line break or bytes that are not UTF-8: the place's id is
            # made a name the KB takes now, before anything is asked (the same id on a resume)
            before = _done_before(args.state) if any(f.name[:1].isdigit() for f in folders) else set()
            tours = [(_place_id(k, clean_name(f.name), before), str(f)) for k, f in enumerate(folders)]
        elif args.video:
            tours = [("01-" + clean_name(args.video.stem), str(args.video))]
    if tours is not None:
        with StateDir(args.state, lock=False) as peek:  # a finished session: no robot, no network
            done = peek.read_progress().done
            if all(vid in done for vid, _ in tours) and peek.kb.exists():
                print(f"normbot: every place of this tour was done in an earlier run with --state {args.state} "
                      "(delete that folder to start over); the norms learned:")
                from knowledge import NormKB
                from knowledge.prior import Priors, sidecar

                done_kb = NormKB.load(peek.kb)
                done_kb.use_priors(Priors.load(sidecar(peek.kb)))  # as `kb show` and the session show it
                print_table(done_kb, sys.stdout)  # read only: a peek writes nothing
                return 0
        args.tour_ids = {vid for vid, _ in tours}  # the whole tour, done places included (session.json)
        tours = [t for t in tours if t[0] not in done]  # resume: the places done are not revisited
        sources = {vid: _sim_source(where, args.fps, args.photos, args.max_photos, args.clip) for vid, where in tours}
    from agent.factory import AgentOptions, WebOptions, build_agent
    from knowledge.rules import DEFAULT_RULE
    from agent.loop import AgentConfig

    config = AgentConfig(budget=args.budget, default=args.default, clip_s=args.clip, fps=args.fps,
                         thresholds=thresholds)
    if args.guess_margin is not None:  # else AgentConfig's default (perception.model.GUESS_MARGIN)
        config.guess_margin = args.guess_margin
    if args.max_photos is not None:  # a photo tour's looks: one more photo each
        config.max_looks = args.max_photos - (args.photos or 3)
    options = AgentOptions(
        robot=args.robot, robot_options=lambda: ROBOT_OPTIONS[args.robot](args), speech=args.speech,
        channel=args.channel, web=WebOptions(args.web_host, args.web_port), policy=args.policy, seed=args.seed,
        rule=args.rule or DEFAULT_RULE, prior=not args.no_prior, extractor=args.extractor, features=args.features, weights=args.weights, device=args.device,
        background=True, state=args.state, config=config,
        # session.json keeps this tour's places done (a live tour's are numbered, not listed): it does not grow
        tour=set(args.tour_ids) if tours is not None else set())
    with build_agent(options) as built:  # the extractor checked, the page served, the robot connected, the state held
        if args.rule and built.agent.kb.rule.name != args.rule:
            print(f"normbot: note: the session's KB keeps its own rule, {built.agent.kb.rule.name}: --rule {args.rule} "
                  "is for a new KB", file=sys.stderr)
        return _session(args, built, behaviour, tours, sources)


#: Each robot's options from the command line (asked for when the robot is made).
ROBOT_OPTIONS: dict[str, Any] = {"sim": lambda args: {}, "pepper": _pepper_options}
#: The robots that are put in front of a place's frames (agent.session.ShowsScenes) rather than
#: taken there: --images and --video make their tours.
SHOWN_SCENES = {"sim"}


def _session(args: argparse.Namespace, built: Any, behaviour: list, tours: list | None, sources: dict | None) -> int:
    """Run the session (agent.session.Session) on its places: the photo tour's, or asked for one
    by one (a folder for a robot that is shown its scenes, the simulated one; Enter where the
    robot is taken to each place); the terminal, the page and its last word follow it."""
    from agent.report import TerminalPrinter, print_table
    from agent.session import Session, live_places, photo_tour

    agent, state = built.agent, built.state
    shown = args.robot in SHOWN_SCENES  # the simulated robot: put in front of each place's frames
    piped = args.channel != "web" and not _keyboard_is_terminal()
    stops = ("Ctrl-C stops" if tours is not None else "Ctrl-C or an empty answer stops" if shown
             else "Ctrl-C or q (at any prompt) stops")
    if tours is None and not shown and piped:
        stops += ("; input is not a terminal: the first place is where Pepper stands, and each later "
                  "place takes an empty line first")
    print(f"normbot: session in {state.path} ({plural(agent.places, 'location')} done before); "
          f"{stops}; everything is saved.")
    if tours is not None:
        places, end = photo_tour(tours, sources or {}, behaviour), "finished"
    else:
        source = (lambda where: _sim_source(where, args.fps, args.photos, args.max_photos, args.clip)) if shown else None
        places, end = live_places(built.read_line, agent.places, behaviour, source=source, piped=piped), "ended"
    listeners = [TerminalPrinter(where=True, stops=True)]
    if built.webview is not None:
        listeners += [built.webview, _page_end(built)]
    result = Session(agent, listeners).run(places, end=end, keep_reports=False)  # the listeners printed them
    if result.outcome == "lost":
        print(f"normbot: error: {str(result.error).rstrip('.')}; everything learned so far is saved in {state.path}",
              file=sys.stderr)
        return 3
    print_table(agent.kb, sys.stdout)
    written = ", ".join(str(p) for p in (state.kb, state.model) if p.exists())  # only what is on disk
    print(f"\nsaved: {written or 'nothing (no place was done)'}, events in {state.events}")
    return 130 if result.outcome == "interrupted" else 0


def _page_end(built: Any) -> Any:
    """A session listener for the session's end on the page, after `WebView` showed its summary:
    keep it served a while (`linger_on_page`), then close the page on Pepper's tablet, unless the
    robot's link is gone."""
    from agent.session import SessionListener, SessionResult

    class PageEnd(SessionListener):
        def ended(self, result: SessionResult) -> None:
            try:
                linger_on_page(built.web.channel, result.outcome)
            finally:
                if built.tablet is not None and result.outcome != "lost":
                    from agent.webview import hide_from_tablet

                    hide_from_tablet(built.robot)

    return PageEnd()


def _keyboard_is_terminal() -> bool:
    """True when the answers are typed at a terminal (not piped in by a script)."""
    try:
        return sys.stdin.isatty()
    except (AttributeError, ValueError, OSError):
        return False


#: How long the page's summary stays served after the session with nobody at a terminal to press
#: Enter, while a page shows it (it ends sooner once the page is closed, or no page has watched it
#: for LINGER_GONE_S).
LINGER_S = 120.0
LINGER_GONE_S = 5.0


def linger_on_page(web: Any, outcome: str, linger_s: float = LINGER_S) -> None:
    """Keep the page's summary served after the session, so that a phone that reloads it sees
    the summary, not "This site can't be reached": at a terminal until Enter or the page's
    Close button; without one (no keyboard, a pipe), while a page watches, until Close or
    `linger_s`. Not after Ctrl-C: the operator asked to stop now."""
    if outcome == "interrupted":
        return
    board, view, keyboard = web.board, web.page.view, web.keyboard
    terminal = keyboard is not None and not keyboard.hold
    try:
        if terminal:
            keyboard.read_line("normbot: the page shows the session's summary; press Enter (or Close on the page) "
                               "to end. ", stop=board.dismissed)
            return
        if view.watchers == 0:
            return
        print(f"normbot: the page shows the session's summary for up to {linger_s:g} s, until it is closed there "
              "(Ctrl-C ends it now)", file=sys.stderr)
        deadline, seen = time.monotonic() + linger_s, time.monotonic()
        while not board.dismissed.wait(0.2):
            now = time.monotonic()
            if view.watchers:
                seen = now
            if now > deadline or now - seen > LINGER_GONE_S:
                return
    except (EOFError, KeyboardInterrupt):
        pass


def register(sub: argparse._SubParsersAction) -> None:
    from agent.robots import ROBOTS
    from dialogue import CHANNELS, DEFAULT_POLICY, PERSON_CHANNELS, POLICIES
    from knowledge.rules import RULES
    from perception.extractors import DEFAULT_EXTRACTOR, DEFAULT_FEATURES, EXTRACTORS, FEATURES

    p = sub.add_parser("run", help="an interactive session: you answer at the keyboard (as in the paper) or on a web page",
                       description="At each place the robot looks around (a 20 s head sweep), says what it thinks "
                       "the place is, asks you to confirm or name it, learns it, asks up to --budget yes/no norm "
                       "questions, then does its planned behaviour, filtered through the learned norms. With --channel web "
                       "you answer on a page too (a phone, a laptop or Pepper's tablet, which it opens there). The KB, "
                       "the scene model, the events and the transcript are saved in --state after every place; "
                       "running again with the same --state resumes. One session at a time per --state folder. "
                       "Exit status: 0 done (or ended at the keyboard), 2 a bad option or file, 3 the robot's "
                       "connection was lost or stopped answering, or Pepper could not go on (it fell, a safeguard, "
                       "rest, a low battery, a hot motor; everything is saved; run again to resume), "
                       "130 Ctrl-C (saved too). On a real Pepper run --check first (docs/pepper.md).")
    p.add_argument("--robot", choices=list(ROBOTS), default="sim", help="sim (photos/video) or pepper (NAOqi)")
    p.add_argument("--qi-url", default=QI_URL,
                   help="Pepper's NAOqi URL (default %(default)s): tcp://IP:9559 for NAOqi 2.5, which normbot "
                   "is tested on; NAOqi 2.9 (the Android tablet) refuses that and takes tcps://IP:9503 with "
                   "--qi-user")
    p.add_argument("--qi-user", metavar="USER",
                   help="pepper, NAOqi 2.9: the user for tcps:// (nao on most robots); the password is asked, "
                   "or read from NORMBOT_QI_PASSWORD")
    p.add_argument("--qi-timeout", type=float, default=QI_TIMEOUT_S, metavar="S",
                   help="pepper: seconds a NAOqi call may take beyond its own work (speech, a walk) before the "
                   "link counts as dead: the session ends with everything saved, exit 3 (default %(default)s)")
    p.add_argument("--autonomous-life", choices=["keep", "disable"], default=None,
                   help="pepper: what to do when Autonomous Life is on (its basic awareness turns the head "
                   "towards people, its dialog holds the speech recognizer): keep it (basic awareness is "
                   "paused while the robot looks around) or disable it for the session (put back at the "
                   "end). Default: asked at the terminal, kept when input is not a terminal")
    p.add_argument("--check", action="store_true",
                   help="pepper: the pre-flight check: connect, read Autonomous Life's state (safeguard), a "
                   "fall, the wake state, the battery and the charger, the power hatch, the temperatures, the "
                   "master volume, the camera, the voice's and the recognizer's languages, what an earlier "
                   "session left changed, and the tablet's Wi-Fi (with --channel web); report and exit "
                   "(0 ready, 1 something needs attention, 2 cannot connect); nothing is changed")
    p.add_argument("--speech", action="store_true", help="pepper: take answers by speech recognition (yes/no)")
    p.add_argument("--channel", choices=[c for c in CHANNELS if c in PERSON_CHANNELS], default="terminal",
                   help="where you answer: terminal (the keyboard) or web (a page on a phone, a laptop or "
                   "Pepper's tablet, beside the keyboard: the first answer counts; the page also shows the camera, "
                   "the decisions, the norm table and the learning curve). Default %(default)s; docs/web.md")
    p.add_argument("--web-host", default=WEB_HOST, metavar="ADDR",
                   help="web: the address to serve the page on (default %(default)s: this machine only; 0.0.0.0 "
                   "or this machine's address on the robot's network for a phone or Pepper's tablet; any address "
                   "but the loopback needs the session's token, printed in the page's address)")
    p.add_argument("--web-port", type=int, default=WEB_PORT, metavar="PORT",
                   help="web: the port (default %(default)s; 0 picks a free one)")
    tour = p.add_mutually_exclusive_group()  # one tour: both given is refused (exit 2), not one silently dropped
    tour.add_argument("--images", type=Path, metavar="DIR",
                      help="sim: a folder whose sub-folders are the places to visit, in order (else you are asked); "
                      "not with --video")
    tour.add_argument("--video", type=Path, metavar="FILE",
                      help="sim: one video file as the only place; not with --images")
    p.add_argument("--state", type=Path, default=Path("normbot-session"), metavar="DIR",
                   help="where the session is saved and resumed from (default %(default)s)")
    p.add_argument("--behaviour", type=Path, metavar="FILE", help="a YAML list of steps to do at each place")
    p.add_argument("--policy", choices=list(POLICIES), default=DEFAULT_POLICY, help=POLICY_HELP)
    p.add_argument("--budget", type=int, default=3, help="questions per place (default 3)")
    p.add_argument("--default", choices=["cautious", "permissive"], default="cautious", help=DEFAULT_HELP)
    p.add_argument("--guess-margin", type=float, default=None, metavar="M",
                   help="ask once more after a 'yes' to the robot's own guess when the guess was a near thing (its "
                   f"class farther than (1 - M) x the unknown-place threshold): catches a slip's 'yes' at a new kind "
                   f"of place (issue 32; default {GUESS_MARGIN:g}, perception.model.GUESS_MARGIN, measured in "
                   "docs/BENCHMARKS.md; 0: never)")
    p.add_argument("--no-prior", action="store_true",
                   help="start a new place with every norm unknown, not from the places it resembles "
                   "(knowledge/prior.py; default: a prior, kept in KB.priors.yaml)")
    p.add_argument("--rule", choices=list(RULES), default=None,
                   help="answer-update rule of a new KB (default adaptive: each answer discounted by its source's "
                   "estimated reliability; paper: the paper's rule); a resumed KB keeps its own")
    p.add_argument("--thresholds", type=Path, default=DEFAULT_THRESHOLDS, metavar="FILE",
                   help="per-action decision thresholds, a YAML file like the default agent/thresholds.yaml "
                        "(acting needs more belief where a wrong act costs more: talkLoudly and watch 0.75, walk 0.6)")
    p.add_argument("--block-pl", type=float, default=None, metavar="X",
                   help="block every action when Pl(P) < X (default: the thresholds file's, 0.5)")
    p.add_argument("--allow-bel", type=float, default=None, metavar="X",
                   help="allow every action only when Bel(P) >= X, X >= 0.5 (default: per action, from the file)")
    p.add_argument("--require-bel", type=float, default=None, metavar="X",
                   help="act on an obligation only when Bel(O) >= X, X >= 0.5 (default: per action, from the file)")
    p.add_argument("--extractor", default=DEFAULT_EXTRACTOR,
                   help=f"feature extractor: {', '.join(EXTRACTORS)} (default %(default)s)")
    p.add_argument("--features", default=DEFAULT_FEATURES, choices=FEATURES,
                   help="what a frame becomes: the pooled vector, the sqrt of the classifier head's class "
                        "posteriors, or both (default %(default)s; docs/perception.md)")
    p.add_argument("--weights", metavar="FILE", help="weights file for the places365 extractors")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--clip", type=float, default=CLIP_S, help=f"seconds of head sweep per place (default {CLIP_S:g})")
    p.add_argument("--fps", type=float, default=2.0, help="frames per second kept from the sweep (default 2)")
    p.add_argument("--photos", type=int, default=None, metavar="P",
                   help="photo tours: the photos of a place's folder the sweep passes over (default: all; "
                        "3 with --max-photos)")
    p.add_argument("--max-photos", type=int, default=None, metavar="M",
                   help="photo tours: a second look when unsure; while the clip's evidence is ambiguous the "
                        "robot looks at one more of the place's photos, up to M (docs/perception.md)")
    p.add_argument("--seed", type=int, default=0,
                   help="random seed of the random policy's picks and of the scene model: the same seed, photos "
                   "and answers give the same session (default %(default)s)")
    p.set_defaults(func=_run)
