"""A decision's reason, in plain words for a person and in notation for the record.

`plain(d)` says why the robot does or does not do an action the way a person would ("I was
told it is not allowed here: 2 of 2 answers", "Not learned yet: to be safe I stay quiet");
`notation(d)` keeps the numbers and the threshold that decided ("Pl(P) = 0.25 < block_pl 0.5").
Both read the same `Decision`: only the wording differs, never the verdict (told is told is the
reasoner's and the knowledge base's business, not this module's).

The answer counts are the place's own yes/no answers about the norm (`kb.read.votes`, the
deontic implications applied: an "it is forbidden" counts as a no to "allowed"); where the
interval comes from elsewhere (a norm pack, a parent context, similar places) the words say so.
"""

from __future__ import annotations

from typing import Protocol

from dialogue.questions import action_phrase
from knowledge import Interval

from .thresholds import Thresholds


class Decision(Protocol):
    """What the words read of a decision: the fields of `agent.reasoner.Decision` (declared here,
    so that this module needs nothing of the reasoner's and the reasoner imports it one way)."""

    @property
    def action(self) -> str: ...
    @property
    def permitted(self) -> bool: ...
    @property
    def rule(self) -> str: ...
    @property
    def p(self) -> Interval: ...
    @property
    def o(self) -> Interval: ...
    @property
    def weights(self) -> tuple[tuple[str, float], ...]: ...
    @property
    def vacuous(self) -> float: ...
    @property
    def default(self) -> str: ...
    @property
    def thresholds(self) -> Thresholds: ...
    @property
    def note(self) -> str: ...
    @property
    def votes_p(self) -> tuple[int, int]: ...
    @property
    def votes_o(self) -> tuple[int, int]: ...
    @property
    def prior(self) -> str: ...

#: Below this, a belief's unknown mass does not count as a mix (rounding).
_EPS = 1e-9


def _answers(n: int) -> str:
    return f"{n} answer" if n == 1 else f"{n} answers"


def _times(n: int) -> str:
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def told(yes: int, no: int) -> str:
    """What a norm's own answers said, in words: "told yes once and no once"."""
    parts = [f"yes {_times(yes)}" if yes else "", f"no {_times(no)}" if no else ""]
    return "told " + " and ".join(p for p in parts if p) if yes or no else "told nothing"


def _place(d: "Decision") -> str | None:
    """None for one known context (the words say "here"); else what the place looks like."""
    if not d.weights:
        return "I don't know this place"
    if len(d.weights) == 1 and d.vacuous < _EPS:
        return None
    parts = [f"{c.replace('_', ' ')} {w:.0%}" for c, w in d.weights]
    if d.vacuous > _EPS:
        parts.append(f"unknown {d.vacuous:.0%}")
    return "this place looks like " + ", ".join(parts)


def _own(d: "Decision") -> bool:
    """True when the words may speak of the place's own answers (one known context)."""
    return _place(d) is None


def plain(d: "Decision") -> str:
    """Why, in words a person reads without help (see the module docstring)."""
    place = _place(d)
    mixed = f" ({place})" if place else ""
    p_yes, p_no = d.votes_p
    o_yes, o_no = d.votes_o
    if d.prior and not (p_yes or p_no):  # a new place's prior alone (knowledge/prior.py)
        if d.rule == "blocked-pl":
            return f"Most likely not allowed here: this place is {d.prior}, and I was not asked here yet"
        if d.rule == "allowed-bel":
            return f"Most likely allowed here: this place is {d.prior}, and I was not asked here yet"
    if d.rule == "blocked-pl":
        if _own(d) and p_no:
            return f"I was told it is not allowed here: {p_no} of {_answers(p_yes + p_no)}"
        return f"Most likely not allowed here{mixed or ', from what I know of other places'}"
    if d.rule == "required-bel":
        if _own(d) and o_yes:
            return f"I was told I must do it here: {o_yes} of {_answers(o_yes + o_no)}"
        return f"Most likely I must do it here{mixed or ', from what I know of other places'}"
    if d.rule == "allowed-bel":
        if _own(d) and o_yes > o_no:  # told "must", its belief held short of require_bel (reliability.temper)
            return (f"I was told I must do it here ({o_yes} of {_answers(o_yes + o_no)}), which I take as allowed "
                    "until I am surer it is a must")
        if _own(d) and p_yes:
            return f"I was told it is allowed here: {p_yes} of {_answers(p_yes + p_no)}"
        return f"Most likely allowed here{mixed or ', from what I know of other places'}"
    if d.rule == "exclusive":
        return f"I must {action_phrase(d.note)} here, and I use one way of speaking at a time"
    # uncertain: what is known, then what the default makes of it
    if _own(d) and p_yes and p_no:  # answers that contradict: say what was said (issue 28)
        known = f"Not sure yet (I was {told(p_yes, p_no)})"
    elif d.p.ignorance > 1 - _EPS and not (_own(d) and (p_yes or p_no)):
        known = "Not learned yet" + mixed
    elif _own(d) and (p_yes or p_no):
        counts = ", ".join(s for s in (f"{p_yes} yes" if p_yes else "", f"{p_no} no" if p_no else "") if s)
        if p_no:
            known = f"Not sure yet (answers: {counts})"
        else:  # every answer said yes, but acting on it needs more belief (agent/thresholds.yaml)
            known = f"Not sure enough yet (answers: {counts}; this needs more certainty)"
    else:
        known = "Not sure yet" + (mixed or ", from what I know of other places")
    if d.default == "permissive":
        return f"{known}: until I am told otherwise I {action_phrase(d.action)}"
    if d.action == "beQuiet":  # the cautious default never refuses staying quiet
        return f"{known}: to be safe I stay quiet"
    return f"{known}: to be safe I don't {action_phrase(d.action)}"


def notation(d: "Decision") -> str:
    """The decision in the reasoner's notation: the intervals and the threshold that decided."""
    t, p, o, where = d.thresholds, d.p, d.o, _where(d.weights, d.vacuous)
    if d.rule == "blocked-pl":
        return (f"forbidden {where}: Pl(P) = {p.pl:.2f} < block_pl {t.block_pl:g} (F = {p.negation()})"
                + (f" (prior: {d.prior})" if d.prior else ""))
    if d.rule == "required-bel":
        return f"obligatory {where}: Bel(O) = {o.bel:.2f} >= require_bel {t.require_bel:g}"
    if d.rule == "allowed-bel":
        return f"permitted {where}: Bel(P) = {p.bel:.2f} >= allow_bel {t.allow_bel:g}" + (f" (prior: {d.prior})" if d.prior else "")
    if d.rule == "exclusive":
        return f"excluded {where}: {d.note} is required here, and speech modes exclude each other"
    p_yes, p_no = d.votes_p
    if p.ignorance > 1 - _EPS and not (p_yes or p_no):
        known = "never learned"
    elif p.ignorance > 1 - _EPS:  # answers that cancel out (as many certain on each side) or weigh
        # nothing (a source judged no better than a coin): the interval alone would read "never learned"
        known = f"answers that leave it open ({told(p_yes, p_no)}: P = {p})"
    elif p.bel >= t.allow_bel:  # at the threshold but no more belief than disbelief (knowledge.ds.acts)
        known = f"a tie ({told(p_yes, p_no)}: P = {p}, as much belief as disbelief: never acted on)"
    else:
        said = f"{told(p_yes, p_no)}: " if p_yes and p_no else ""  # answers on both sides: what was said
        known = f"not settled ({said}P = {p}, O = {o}; acting needs Bel(P) >= allow_bel {t.allow_bel:g})"
    return f"{known} {where}; {d.default} default: {'do it' if d.permitted else 'do not'}"


def _where(weights: tuple[tuple[str, float], ...], vacuous: float) -> str:
    if not weights:
        return "in an unknown place"
    if len(weights) == 1 and vacuous < _EPS:
        return f"in the {weights[0][0]}"
    parts = [f"{c} {w:.0%}" for c, w in weights] + ([f"unknown {vacuous:.0%}"] if vacuous > _EPS else [])
    return "in a place that is " + ", ".join(parts)
