"""The action reasoner: may the robot do each of its actions here, given what it believes?

Pure and fast: `decide(kb, belief)` returns one `Decision` per action. The rules, in order:

1. Mixing. The belief is a probability over contexts (from perception, or 1.0 on the label the
   human confirmed); its `unknown` mass, and the mass of contexts below `min_weight`, stand for
   a context about which nothing is known, i.e. the vacuous interval [0, 1]. The mixed interval
   of an operator is the belief-weighted average of the per-context bounds (a mixture of mass
   functions is linear in the masses): Bel = sum w_c Bel_c, Pl = sum w_c Pl_c.
2. Blocked: Pl(P) < `block_pl` (equivalently Bel(F) > 1 - block_pl): it is forbidden, or not
   plausibly permitted.
3. Required: Bel(O) >= `require_bel` and Bel(P) >= `allow_bel`: an obligation is acted on only
   when believed, and only where the action is believed permitted as surely as an allowed one
   must be, so a required action is never done where an allowed one would not be (what
   "required" adds is rule 6's: the speech modes it excludes are blocked).
4. Allowed: Bel(P) >= `allow_bel`.
   Both need more belief than disbelief as well (`knowledge.ds.acts`: Bel > 1 - Pl): a yes-no tie whose
   masses round to exactly [0.5, 0.5] (one person's yes, yes, no, no at a weight of
   0.999999999, or 24 yes and 24 no at 0.8, where 1 - q^k rounds to 1) is never acted on, even
   with a threshold of 0.5 (found by a fuzzer, round 45); the paper's [0.5, 1] (half belief, no
   disbelief) still is, at 0.5.
   The thresholds are per action (agent/thresholds.yaml, agent/thresholds.py): acting where the
   action may be forbidden needs more belief than refraining, and more for the actions whose
   wrong use costs more (talkLoudly and watch need Bel(P) >= 0.75, walk 0.55). Each Decision
   carries its action's thresholds; its `reason` says why in plain words, with the place's own
   answer counts, and its `detail` in notation, naming the threshold that decided (agent/reasons.py).
5. Otherwise uncertain: never learned ([0,1]), or contested ([0,0.5]). The agent then asks, while
   the location's question budget lasts, and else applies the default: `cautious` does not do
   the action, `permissive` does. Staying quiet (beQuiet) is doing nothing, so the cautious
   default never refuses it.
   A new context's prior (knowledge/prior.py) is read like any interval, so it allows an action
   only where its Bel(P) clears that action's `allow_bel`; an obligation is never acted on from a
   prior alone (the prior gives O no belief, and a Bel(O) resting on priors alone is not
   required here either). `Decision.prior` names where a decision on a prior alone comes from.
6. Speech exclusivity: the robot uses one speech mode at a time. A required beQuiet blocks both
   kinds of speech; a required talkQuietly ("if I speak, it must be quietly") blocks talkLoudly;
   a required talkLoudly blocks talkQuietly and beQuiet; when required modes contradict, the
   quietest wins. A wish to speak becomes the loudest speech known to be permitted, else the
   loudest the default permits, else beQuiet (`speech_choice`).

Worked example (paper thresholds 0.5): library with P(talkLoudly) = [0,0], P(talkQuietly) =
[0,0.5], P(beQuiet) = [0.5,1]: talkLoudly blocked (Pl 0 < 0.5), talkQuietly uncertain, beQuiet
allowed; under `cautious`, a wish to speak becomes beQuiet.
"""

from __future__ import annotations

from enum import Enum
from typing import Iterable, Mapping, NamedTuple, Sequence

from knowledge import Interval, NormKB
from knowledge.ds import acts
from perception.looking import UNKNOWN

from . import reasons
from .thresholds import Thresholds, ThresholdTable, default_thresholds

SPEECH = ("talkLoudly", "talkQuietly", "beQuiet")  # loudest first
DEFAULTS = ("cautious", "permissive")


class Status(str, Enum):
    ALLOWED = "allowed"
    BLOCKED = "blocked"
    REQUIRED = "required"
    UNCERTAIN = "uncertain"


class Decision(NamedTuple):
    """The verdict on one action, with what decided it (`reason` says it in words)."""

    action: str
    status: Status
    permitted: bool  # what the robot will do: allowed/required, or uncertain under `permissive`
    rule: str  # which rule decided: blocked-pl, required-bel, allowed-bel, uncertain, exclusive
    p: Interval
    o: Interval
    weights: tuple[tuple[str, float], ...] = ()  # the believed contexts and their weights
    vacuous: float = 0.0  # the belief's unknown mass
    default: str = "cautious"
    thresholds: Thresholds = Thresholds()
    note: str = ""  # for `exclusive`: which required action excluded this one

    votes_p: tuple[int, int] = (0, 0)  # (yes, no): the place's own answers about P (kb.read.votes)
    votes_o: tuple[int, int] = (0, 0)  # and about O; one known context only, else (0, 0)
    #: where P comes from when it rests on a new context's prior alone ("like the bedroom"), else ""
    prior: str = ""

    @property
    def reason(self) -> str:
        """Why, in plain words ("I was told it is not allowed here: 2 of 2 answers"; agent/reasons.py)."""
        return reasons.plain(self)

    @property
    def detail(self) -> str:
        """Why, in notation: the intervals and the threshold that decided ("Pl(P) = 0.25 < block_pl 0.5")."""
        return reasons.notation(self)

    def to_dict(self) -> dict[str, object]:
        return {"action": self.action, "status": self.status.value, "permitted": self.permitted,
                "rule": self.rule, "P": list(self.p), "O": list(self.o), "reason": self.reason,
                "detail": self.detail, "prior": self.prior}


def _weights(belief: Mapping[str, float], min_weight: float) -> tuple[list[tuple[str, float]], float]:
    """Normalised (context, weight) pairs above min_weight, and the vacuous rest."""
    total = sum(w for w in belief.values() if w > 0)
    if total <= 0:
        return [], 1.0
    kept = [(c, w / total) for c, w in belief.items() if c != UNKNOWN and w / total >= min_weight]
    return kept, max(0.0, 1.0 - sum(w for _, w in kept))  # rounding can push the sum past 1


def mixed(kb: NormKB, weights: Sequence[tuple[str, float]], vacuous: float) -> list[tuple[Interval, Interval]]:
    """Belief-weighted (P, O) of every action, in kb.read.actions order (rule 1)."""
    rows = [(kb.read.closed_intervals(c), w) for c, w in weights]
    if len(rows) == 1 and vacuous == 0.0:
        return list(rows[0][0])
    out = []
    for i in range(len(kb.read.actions)):
        pb = pp = ob = op = 0.0
        for row, w in rows:
            p, o = row[i]
            pb += w * p[0]
            pp += w * p[1]
            ob += w * o[0]
            op += w * o[1]
        # convex combinations of valid intervals (plus the vacuous share) are valid up to rounding:
        # clamp into 0 <= bel <= pl <= 1 rather than re-check
        pp, op = min(pp + vacuous, 1.0), min(op + vacuous, 1.0)
        out.append((Interval.trusted(min(max(pb, 0.0), pp), pp), Interval.trusted(min(max(ob, 0.0), op), op)))
    return out


def decide(kb: NormKB, belief: Mapping[str, float], *, thresholds: Thresholds | ThresholdTable | None = None,
           default: str = "cautious", actions: Iterable[str] | None = None) -> dict[str, Decision]:
    """One Decision per action (the KB's actions by default) in the believed context.

    `thresholds`: one `Thresholds` for every action, a per-action `ThresholdTable`
    (agent/thresholds.py), or None for the documented per-action defaults (agent/thresholds.yaml).
    """
    if default not in DEFAULTS:
        raise ValueError(f"default must be one of {DEFAULTS}, got {default!r}")
    if thresholds is None:
        thresholds = default_thresholds()
    uniform = thresholds if isinstance(thresholds, Thresholds) else None
    weights, vacuous = _weights(belief, thresholds.min_weight)
    believed = tuple(weights)
    # the answer counts the words quote: a place of one known context only (a mix quotes none)
    own = weights[0][0] if len(weights) == 1 and vacuous < 1e-9 else None
    priors = kb.priors if kb.priors is not None else ()
    out: dict[str, Decision] = {}
    for action, (p, o) in zip(kb.read.actions, mixed(kb, weights, vacuous)):
        t = uniform or thresholds.for_action(action)  # type: ignore[union-attr]
        if p[1] < t.block_pl:
            status, rule = Status.BLOCKED, "blocked-pl"
        elif (acts(o, t.require_bel) and acts(p, t.allow_bel)
              and not all(kb.read.rests_on_prior(c, action, "O") for c, _ in weights)):
            status, rule = Status.REQUIRED, "required-bel"
        elif acts(p, t.allow_bel):
            status, rule = Status.ALLOWED, "allowed-bel"
        else:
            status, rule = Status.UNCERTAIN, "uncertain"
        # staying quiet is doing nothing: the cautious default never forbids it
        permitted = rule != "blocked-pl" and (rule != "uncertain" or default == "permissive" or action == "beQuiet")
        votes = ((kb.read.votes(own, action, "P"), kb.read.votes(own, action, "O")) if own is not None
                 else ((0, 0), (0, 0)))
        prior = ""
        if own is not None and own in priors and kb.read.rests_on_prior(own, action, "P"):
            row = kb.read.prior_row(own)
            prior = row.origin() if row is not None else ""
        out[action] = Decision(action, status, permitted, rule, p, o, believed, vacuous, default, t,
                               votes_p=votes[0], votes_o=votes[1], prior=prior)
    _exclusive(out)
    if actions is not None:  # computed for all: exclusivity needs every speech mode
        out = {a: out[a] for a in actions}
    return out


def _exclusive(out: dict[str, Decision]) -> None:
    """Rule 6: the robot uses one speech mode at a time; a required mode blocks the others.

    A required beQuiet blocks both kinds of speech; a required talkQuietly ("if I speak, quietly")
    blocks talkLoudly; a required talkLoudly blocks talkQuietly and beQuiet. When required modes
    contradict each other, the quietest required one wins (it is the one that harms least).
    """
    if not all(a in out for a in SPEECH):
        return
    excludes = {"beQuiet": ("talkLoudly", "talkQuietly"), "talkQuietly": ("talkLoudly",),
                "talkLoudly": ("talkQuietly", "beQuiet")}
    required = [a for a in reversed(SPEECH) if out[a].status is Status.REQUIRED]  # quietest first
    if not required:
        return
    winner = required[0]
    for other in excludes[winner]:
        d = out[other]
        if d.status is not Status.BLOCKED:
            out[other] = d._replace(status=Status.BLOCKED, permitted=False, rule="exclusive", note=winner)


def speech_choice(decisions: Mapping[str, Decision]) -> str:
    """A wish to speak becomes the loudest speech known to be permitted, else the loudest the
    default permits, else beQuiet."""
    for known in (True, False):
        for action in SPEECH[:2]:
            d = decisions[action]
            if d.permitted and (d.status is not Status.UNCERTAIN or not known):
                return action
    return "beQuiet"


def truth_status(p: bool, o: bool) -> Status:
    """The decision a truth table's cell calls for (for evaluations): F/not P blocks, O requires."""
    if not p:
        return Status.BLOCKED
    return Status.REQUIRED if o else Status.ALLOWED


__all__ = ["DEFAULTS", "SPEECH", "UNKNOWN", "Decision", "Status", "Thresholds", "decide", "mixed",
           "speech_choice", "truth_status"]
