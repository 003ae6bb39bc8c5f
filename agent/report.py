"""What a person sees: the dialogue as it happens, and each location's decisions with reasons.

Each function prints to `out`, by default (None) standard output as it is when it prints."""

from __future__ import annotations

import sys
from typing import Any, TextIO

from dialogue.channels import ask_via
from knowledge import NormKB
from knowledge.table import render_text

from .loop import VisitReport
from .reasoner import Decision, Status
from .session import Place, SessionListener

_MARK = {s: (s.value.upper() if s in (Status.BLOCKED, Status.REQUIRED) else s.value).ljust(9) for s in Status}


class EchoChannel:
    """Wraps a dialogue channel and prints every turn (for scripted and simulated humans)."""

    def __init__(self, inner: Any, out: TextIO | None = None) -> None:
        self.inner, self.out = inner, out
        self.name = getattr(inner, "name", "echo")

    def __getattr__(self, name: str) -> Any:  # set_scene, flips, ... of the inner channel
        return getattr(self.inner, name)

    def say(self, text: str) -> None:
        print(f"  robot: {text}", file=self.out)
        self.inner.say(text)

    def ask(self, text: str) -> str:
        return self.ask_about(text, None)

    def ask_about(self, text: str, about: Any) -> str:
        print(f"  robot: {text}", file=self.out)
        reply = ask_via(self.inner, text, about)
        print(f"  human: {reply}", file=self.out)
        return reply


def print_location_header(visit_id: str, out: TextIO | None = None) -> None:
    print(f"\n=== location {visit_id} ===", file=out)


def print_perception(report: VisitReport, out: TextIO | None = None) -> None:
    """What the scene model made of the clip."""
    if report.prediction is None:
        return
    if report.distance is None:
        dist = ""
    elif report.distance == float("inf"):
        dist = " (nothing learned yet)"
    else:
        dist = f" (distance to the nearest learned scene {report.distance:.3f})"
    looked = f"; unsure, it looked {report.looks} times" if report.looks > 1 else ""  # the second look
    print(f"  perception: {report.prediction}{dist}{looked}", file=out)


def interval_detail(d: Decision) -> str:
    """A decision's intervals, the detail behind its words: "P [0,0.25]", with O when it is known."""
    return f"P {d.p}" + (f", O {d.o}" if d.o.ignorance < 1 - 1e-9 else "")


def print_decisions(report: VisitReport, out: TextIO | None = None) -> None:
    """The context and the six decisions with their reasons, in words, each with its intervals
    as a detail (the full notation, with the threshold that decided, is in the event log)."""
    if report.label:
        print(f"  context: {report.label}{' (new category)' if report.new_category else ''}", file=out)
    print("  decisions:", file=out)
    for action, d in report.decisions.items():
        does = "do   " if d.permitted else "don't"
        print(f"    {action:<12} {_MARK[d.status]}  {does}  {d.reason}  ({interval_detail(d)})", file=out)


def print_outcomes(report: VisitReport, out: TextIO | None = None) -> None:
    """What the planned behaviour became."""
    for o in report.outcomes:
        verb = "did" if o.executed else "did NOT"
        extra = f" \"{o.step.text}\"" if o.step.text and o.action not in ("beQuiet",) else ""
        silenced = f" (kept \"{o.step.text}\" to itself)" if o.action == "beQuiet" and o.step.text else ""
        print(f"  behaviour: {o.step.kind} -> {verb} {o.action}{extra}{silenced}", file=out)


def print_table(kb: NormKB, out: TextIO | None = None) -> None:
    for op, name in (("P", "permitted"), ("O", "obligatory")):
        if kb.read.table(op):
            print(f"\nlearned norms, {op} ({name}), [Bel,Pl]:", file=out)
            print(render_text(kb.read, op), file=out)
    from knowledge.sources import disagreements

    for d in disagreements(kb.read):  # people who contradict each other: said plainly, for a researcher to check
        print(f"\nsources: {d.words()}", file=out)


class TerminalPrinter(SessionListener):
    """A session as a person at the terminal follows it (a session listener): each place's header,
    what perception made of it, its decisions with reasons, what the behaviour became. `where`:
    the header names the folder or video the place was shown from (`normbot run`); `stops`: say
    on stderr why the session stops, before it is saved (Ctrl-C, SIGTERM, end of input, ended)."""

    def __init__(self, out: TextIO | None = None, *, where: bool = False, stops: bool = False) -> None:
        self.out, self.where, self.stops = out, where, stops

    def place_started(self, place: Place) -> None:
        if self.where:
            print(f"\n=== location {place.id}{(' (' + place.where + ')') if place.where else ''} ===", file=self.out)
        else:
            print_location_header(place.id, self.out)

    def perceived(self, report: VisitReport) -> None:
        print_perception(report, self.out)

    def decided(self, report: VisitReport) -> None:
        print_decisions(report, self.out)

    def place_done(self, place: Place, report: VisitReport) -> None:
        print_outcomes(report, self.out)

    def stopping(self, outcome: str, error: BaseException | None) -> None:
        if not self.stops or error is None:
            return
        from dialogue import SessionEnded
        from normbot.errors import Terminated

        if outcome == "interrupted":
            why = "terminated (SIGTERM)" if Terminated.received else "interrupted (Ctrl-C)"
            print(f"\nnormbot: {why}; saving.", file=sys.stderr)
        elif isinstance(error, EOFError):
            print("\nnormbot: end of input; saving.", file=sys.stderr)
        elif isinstance(error, SessionEnded):
            why = str(error) if "session ended" in str(error) else f"{error}: the session ended"
            print(f"\nnormbot: {why}; saving.", file=sys.stderr)
