"""The agent's side of the web channel: what the page shows besides the question, and the tablet.

`WebView` turns the loop's reports into the page's parts (the place, its six decisions with
reasons, the learning curve, the summary): a session listener (agent.session) beside the terminal's;
`FrameTap` wraps a robot so that every camera frame it captures reaches the page;
`show_on_tablet` / `hide_from_tablet` open the page on Pepper's chest tablet
(ALTabletService.showWebview) at the address the tablet can reach. The page itself lives in
`dialogue.web`; this module only hands it plain data.
"""

from __future__ import annotations

import sys
from typing import Any, Callable, Protocol, Sequence, runtime_checkable
from urllib.parse import urlparse

from dialogue.questions import action_phrase
from dialogue.web.schema import CurvePoint, LocationPart, SummaryPart, location_part
from knowledge import NormKB
from knowledge.sources import disagreements
from normbot.errors import RobotConnectionError, RobotError

from .evaluate import prediction_right
from .loop import VisitReport
from .robots.base import ShowsWebview, StreamsFrames
from .reasoner import Status, decide
from .session import OUTCOMES, Place, SessionListener, SessionResult


#: Over how many places the learning curve's settled share is taken: the latest first seen (a
#: share over every place the robot knows would decide every one of them after each place, 0.4 s
#: at 5,000 places: flat in history). A tour of up to this many places is measured whole.
SETTLED_PLACES = 50


def settled_share(kb: NormKB) -> float:
    """The share of (context, action) decisions, over the `SETTLED_PLACES` places the KB first saw
    last (every one in a KB of no more), that are settled: allowed, required or blocked, not
    uncertain (0.0 before any context is known)."""
    contexts = kb.read.contexts[-SETTLED_PLACES:]
    if not contexts or not kb.read.actions:
        return 0.0
    settled = sum(d.status is not Status.UNCERTAIN for c in contexts for d in decide(kb, {c: 1.0}).values())
    return settled / (len(contexts) * len(kb.read.actions))


def curve_point(report: VisitReport, kb: NormKB) -> CurvePoint:
    """One point of the learning curve, after a place: how much is settled now, and whether the
    scene guess was right (a new place should have been "unknown"; None when nothing was guessed)."""
    right = prediction_right(report.prediction, report.label, report.new_category)
    return {"location": report.id, "label": report.label, "new": report.new_category,
            "prediction": report.prediction, "prediction_right": right, "settled": round(settled_share(kb), 4),
            "questions": len(report.questions)}


def location_view(report: VisitReport) -> LocationPart:
    """The place as the page's header shows it."""
    distance = report.distance if report.distance is not None and report.distance != float("inf") else None
    return location_part(report.id, report.prediction, distance, report.label, report.new_category)


#: The learning curve's points the page is sent (the latest): a long session's page stays small.
CURVE_POINTS = 300
#: The places the summary lists one by one (the latest); the figures count every place.
SUMMARY_VISITS = 30


def norms_known(kb: NormKB) -> int:
    """How many norms the robot has answers about: (context, action) pairs with an answer of
    their own (or a pack entry), whichever operator it was about (a "no" to "allowed" is one
    norm, not two). From the counts kept as answers came in (KBReader.known_pairs): a web
    session's start and end read no place."""
    return kb.read.known_pairs()


class WebView(SessionListener):
    """Feeds the page (a `dialogue.web.PagePublisher`) from the session's events (a session
    listener); `questions()`: how many questions the person answered (the web channel's count)."""

    def __init__(self, page: Any, kb: NormKB, *, questions: Callable[[], int] | None = None) -> None:
        self.page, self.kb, self._questions = page, kb, questions
        self.curve: list[CurvePoint] = []  # the latest CURVE_POINTS places
        self.places = self.guessed = self.recognised = 0  # every place of the session
        self._norms_before = norms_known(kb)
        page.refresh_table()

    def summary(self, outcome: str) -> SummaryPart:
        """The session in a few figures, for the page's last word: how it ended, the places
        visited in this session, the questions the person answered (the channel's count: names
        and norms, on the page, at the keyboard or aloud), the norms learned (new in this
        session, and known in all), and at how many places the scene guess was right."""
        if outcome not in OUTCOMES:
            raise ValueError(f"outcome must be one of {OUTCOMES}, got {outcome!r}")
        known = norms_known(self.kb)
        visits = [{"location": p["location"], "label": p["label"], "new": p["new"], "prediction": p["prediction"],
                   "right": p["prediction_right"]} for p in self.curve[-SUMMARY_VISITS:]]
        return {"outcome": outcome, "places": self.places,
                "questions": int(self._questions()) if self._questions is not None else 0,
                "norms_new": known - self._norms_before, "norms": known,
                "recognised": self.recognised, "guessed": self.guessed,
                "visits": visits, "earlier": self.places - len(visits),
                "disagreements": [d.words() for d in disagreements(self.kb.read)]}

    def finish(self, outcome: str) -> None:
        """The session is over (`outcome`: finished, ended, interrupted, lost, failed): every
        page shows its summary and takes no more answers."""
        self.page.show_summary(self.summary(outcome))

    def perceived(self, report: VisitReport) -> None:
        """The place as perceived (before its label is confirmed)."""
        self.page.show_location(location_view(report))

    def decided(self, report: VisitReport) -> None:
        """The place's six decisions with their reasons (the norm table refreshes with them)."""
        self.page.show_location(location_view(report))
        items = [{"action": a, **d.to_dict(), "phrase": action_phrase(a)} for a, d in report.decisions.items()]
        self.page.show_decisions({"location": report.id, "context": report.label, "items": items})

    def reported(self, report: VisitReport) -> None:
        """The place is done: one more point of the learning curve (the page gets the latest
        CURVE_POINTS; the summary's figures count them all)."""
        point = curve_point(report, self.kb)
        self.curve = [*self.curve[-(CURVE_POINTS - 1):], point]
        self.places += 1
        if point["prediction_right"] is not None:
            self.guessed += 1
            self.recognised += bool(point["prediction_right"])
        self.page.show_curve(self.curve)
        self.page.show_status("done at this place")

    # -- the session's events ----------------------------------------------------------------
    def place_started(self, place: Place) -> None:
        self.page.begin_place(place.id)

    def place_done(self, place: Place, report: VisitReport) -> None:
        self.reported(report)

    def ended(self, result: SessionResult) -> None:
        self.finish(result.outcome)  # the session is saved by then: the summary counts what is on disk


class FrameTap:
    """A robot whose camera frames also go to `show(image)` (the page's live camera).

    Every other attribute is the robot's own. A robot that `StreamsFrames` (Pepper) shows each
    frame as it comes during the head sweep; any other shows the last frame of each capture."""

    def __init__(self, robot: Any, show: Callable[[Any], None], status: Callable[[str], None] | None = None) -> None:
        self._robot, self._show, self._status = robot, show, status
        self._streams = isinstance(robot, StreamsFrames)  # resolved once: it shows each frame itself
        if isinstance(robot, StreamsFrames):
            robot.on_frame = lambda frame: show(frame.image)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)

    def capture(self, duration_s: float, fps: float, sweep: bool = True, on_frame: Any = None) -> list:
        """The robot's capture; the page says the robot is looking and shows what it saw."""
        if self._status is not None:
            self._status(f"looking around ({duration_s:g} s{' head sweep' if sweep else ''})")
        return self._shown(self._robot.capture(duration_s, fps, sweep=sweep, on_frame=on_frame))

    def look_again(self, duration_s: float, fps: float, on_frame: Any = None, turn: bool = True) -> list:
        """The robot's second look, shown on the page as a capture is."""
        if self._status is not None:
            self._status("not sure yet: taking a second look")
        return self._shown(self._robot.look_again(duration_s, fps, on_frame=on_frame, turn=turn))

    def watch(self, duration_s: float, *args: Any, **kwargs: Any) -> list:
        """The robot's watch (a capture without the sweep), shown on the page as capture is."""
        return self._shown(self._robot.watch(duration_s, *args, **kwargs))

    def _shown(self, frames: Sequence[Any]) -> list:
        if frames and not self._streams:
            self._show(frames[-1].image)
        return list(frames)


def _warn(text: str) -> None:
    print(f"normbot: {text}", file=sys.stderr)


def show_on_tablet(robot: Any, server: Any, qi_url: str, warn: Callable[[str], None] = _warn) -> str | None:
    """Open the page on Pepper's tablet; returns the address shown, or None (and says why).

    The tablet is another device on the robot's network: the page must be served where it can
    reach it (`--web-host` on that network, or 0.0.0.0), not on this machine's loopback."""
    if not isinstance(robot, ShowsWebview):
        return None
    robot_host = urlparse(qi_url).hostname or "127.0.0.1"
    url = server.url_towards(robot_host)
    if url is None:
        warn(f"the page is served on {server.host}, which Pepper's tablet at {robot_host} cannot reach; "
             "pass --web-host with this machine's address on the robot's network (or 0.0.0.0) to show it there")
        return None
    view = getattr(server, "view", None)
    if view is not None and hasattr(robot, "tablet_loaded_at"):  # the page reports in (naoqi_tablet)
        robot.tablet_loaded_at = lambda: view.page_loaded_at
    try:
        if not robot.show_webview(url):
            warn(f"Pepper's tablet refused to show {url}; open it on a phone or a laptop instead")
            return None
    except RobotConnectionError:
        raise
    except RobotError as exc:  # a robot without ALTabletService (NAO, a tablet-less Pepper)
        warn(f"could not show the page on Pepper's tablet ({exc}); open {url} on a phone or a laptop instead")
        return None
    return url


def hide_from_tablet(robot: Any, warn: Callable[[str], None] = _warn) -> None:
    """Close the page on the tablet (at the end of a session). A robot whose connection is gone
    is let be: the session has said so already."""
    try:
        robot.hide_webview()
    except RobotConnectionError:
        pass
    except RobotError as exc:
        warn(f"could not close the page on Pepper's tablet: {exc}")


def serve_web_page(host: str, port: int, out: Callable[[str], None] = print,
                   token_source: Callable[[], str] | None = None) -> Any:
    """Serve the answer page on (host, port) now, with the keyboard read beside it (a port in use
    fails here, before the robot moves), and say where to open it; `dialogue.web.answer_on_page`
    then gives it its channel, once the robot that says the words and the KB it shows are there.
    `token_source`: the state folder's kept token (StateDir.web_token), so that a restarted
    session keeps the page a phone has open; None: a token of this session's own."""
    from dialogue.web import serve_page

    served = serve_page(host=host, port=port, token_source=token_source)
    server = served.server
    server.view.set("status", {"text": "getting ready (loading the scene model)"})
    urls = server.urls
    out(f"normbot: answer on the web page: {urls[0]}" + "".join(f"\n         or: {u}" for u in urls[1:]))
    if server.token is not None:
        kept = ("; it is kept in the state folder, so a session started again on it keeps the page working"
                if token_source is not None else "")
        out("         (served beyond this machine: the token in the address is the key, a request without it is "
            "refused" + kept + ")")
    else:
        out("         (this machine only; --web-host 0.0.0.0 serves phones and Pepper's tablet, with a token)")
    return served


@runtime_checkable
class ForgetsPlaces(Protocol):
    """A scene model that can take one place's increment back out, exactly (CBCL-PR, issue 32)."""

    def forget(self, place: str, *, ref: str | None = None) -> int: ...

    def save(self, path: str) -> None: ...


def forget_handler(agent: Any) -> Callable[[str], str]:
    """The page's "forget the last place" (POST /api/forget, dialogue.web.forget.LastPlace): what
    `normbot forget PLACE` does (agent/commands/correct.py), on this session's own KB and scene
    model: the place's answers withdrawn in the evidence log (one correction record, appended and
    fsynced, nothing deleted), its increment taken out of the model under the same correction id,
    both saved to the state folder before it returns (durable before the page's 200); the
    correction's id (`normbot kb undo ID` takes it back). Called only while the robot is idle."""
    def forget(place: str) -> str:
        from knowledge import KnowledgeBaseError
        from knowledge.corrections import correction
        from normbot.errors import NormbotError, PerceptionError

        kb, model, state = agent.kb, agent.model, agent.state
        ref: str | None = None
        refusals = []
        try:
            ref = kb.corrections.forget_place(place).id
            if state is not None:
                kb.save(state.kb)
        except KnowledgeBaseError as exc:
            refusals.append(f"the norms: {exc}")
        if isinstance(model, ForgetsPlaces):
            mine = ref or correction("forget", "-", "-").id  # an id of its own, as `normbot forget` gives
            try:
                model.forget(place, ref=mine)
                if state is not None:
                    model.save(str(state.model))
                ref = mine
            except PerceptionError as exc:
                refusals.append(f"the scene model: {exc}")
        if ref is None:
            raise NormbotError(f"nothing to forget at {place}: " + "; ".join(refusals or ["no KB nor scene model"]))
        return ref

    return forget
