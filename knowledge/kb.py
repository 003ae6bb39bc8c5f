"""`NormKB`: the robot's norm knowledge graph.

A graph with a node per context and per action. A norm edge context -> action, keyed by its
primary operator (P or O, see `deontic`), holds the norm's interval; `is_a` edges context ->
context form an optional hierarchy whose norms a context inherits, discounted, where it has no
evidence of its own. Every answer is kept as an evidence row (see rows.py), so the intervals can
be recomputed under another rule (`with_rule`) and two knowledge bases merged without counting
the same evidence twice.

The graph is kept as plain dicts, which keeps `interval` queries at a few microseconds and
`import knowledge` free of networkx (200 ms); `NormKB.graph` gives it as a networkx
MultiDiGraph, built on demand, for graph algorithms and `node_link_data` export.
"""

from __future__ import annotations

import contextlib
import unicodedata
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

from normbot.errors import KnowledgeBaseError

from . import deontic
from .deontic import OPERATORS, PRIMARY, check_operator, primary_of
from .ds import VACUOUS, Interval, fill
from .rows import SEP, Evidence, Row, from_row, to_row, unescape
from .rules import CombinationRule, make_rule

from . import reliability as rel  # the adaptive rule's estimates (it imports nothing of kb)

PEPPER_ACTIONS: tuple[str, ...] = ("talkLoudly", "talkQuietly", "beQuiet", "listen", "watch", "walk")
ACTION_DESCRIPTIONS: dict[str, str] = {
    "talkLoudly": "speak at a higher volume",
    "talkQuietly": "lower volume when speaking",
    "beQuiet": "do not speak",
    "listen": "process incoming audio",
    "watch": "capture images for processing",
    "walk": "move around",
}
RuleSpec = "str | dict[str, Any] | CombinationRule"


#: The longest name (context, action, source, location, evidence id) a KB takes.
MAX_NAME = 200


def check_name(kind: str, name: object) -> str:
    """A name in the KB: a non-empty string of at most MAX_NAME characters that can be written
    as UTF-8, without control or invisible formatting characters (line breaks, tabs, bidi
    controls, zero-width characters), which would make two names look the same."""
    if not isinstance(name, str) or not name.strip():
        raise KnowledgeBaseError(f"{kind} must be a non-empty string, got {name!r}")
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise KnowledgeBaseError(f"{kind} {name!r} is not valid text (bytes that are not UTF-8?)") from None
    if len(name) > MAX_NAME:
        raise KnowledgeBaseError(f"{kind} is {len(name)} characters long; at most {MAX_NAME} are allowed")
    if not name.isprintable():  # fast path: most names are printable (a space is, a tab is not)
        bad = next(c for c in name if not c.isprintable() and c != " ")
        if unicodedata.category(bad) in ("Cc", "Cf", "Zl", "Zp", "Cs", "Co", "Cn"):
            what = unicodedata.name(bad, "") or "a control character"
            raise KnowledgeBaseError(f"{kind} {name!r} holds the invisible or control character U+{ord(bad):04X} "
                                     f"({what}); use letters, digits, '_' and spaces")
    return name


def now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="microseconds")


@dataclass(frozen=True)
class Norm:
    """A norm D_C^[bel,pl] A as seen at query time (deontic rules and inheritance applied)."""

    context: str
    action: str
    operator: str
    interval: Interval
    evidence: tuple[Evidence, ...]
    inherited_from: str | None = None


def fold(rule: CombinationRule, evidence: Iterable[Evidence]) -> dict[str, Interval]:
    """The primary intervals {P, O} (those with evidence) that `evidence`, in order, gives."""
    out: dict[str, Interval] = {}
    for ev in evidence:
        for op, iv in updates(rule, ev, out.get):
            out[op] = iv
    return out


def updates(rule: CombinationRule, ev: Evidence, own: Any) -> list[tuple[str, Interval]]:
    """The new primary intervals one evidence record gives; `own(op)` reads the current ones."""
    if ev.answer is not None:
        return [(op, rule.update(own(op), pol, ev.reliability)) for op, pol in deontic.implications(ev.operator, ev.answer)]
    if ev.given is not None:
        given = ev.given if ev.reliability is None else ev.given.discount(ev.reliability)
        return [(op, rule.combine(own(op), iv)) for op, iv in deontic.given_implications(ev.operator, given)]
    return []


def _sign(net: int) -> int:
    return (net > 0) - (net < 0)


def layers(rule: CombinationRule, records: Sequence[Evidence]) -> tuple[dict[str, Interval], dict[str, Interval], dict[str, int]]:
    """One pair's layers under a rule that does not refit: its answers folded alone, its pack
    entries folded alone, and per primary norm how many more answers said yes than no."""
    answers = [ev for ev in records if ev.answer is not None]
    net = {op: sum((1 if pol else -1) for ev in answers for o, pol in deontic.implications(ev.operator, ev.answer)
                   if o == op) for op in PRIMARY}
    return fold(rule, answers), fold(rule, (ev for ev in records if ev.given is not None)), net


def told(own: Interval | None, given: Interval | None, net: int) -> Interval | None:
    """A norm's answers with its pack entries filling what they leave open (told is told); the
    packs alone where it has no answers; None where it has neither."""
    if own is None:
        return given
    return own if given is None else fill(own, given, _sign(net))


def _bears_on(ev: Evidence, primary: str) -> bool:
    if ev.answer is not None:
        return any(op == primary for op, _ in deontic.implications(ev.operator, ev.answer))
    if ev.given is not None:
        return any(op == primary for op, _ in deontic.given_implications(ev.operator, ev.given))
    return primary_of(ev.operator) == primary  # a don't-know is logged with the norm it was about


class NormKB:
    """Context-specific norms as Dempster-Shafer intervals, updated answer by answer.

    >>> kb = NormKB()
    >>> _ = kb.add_answer("library", "talkQuietly", "P", False, location="library-1")
    >>> _ = kb.add_answer("library", "talkQuietly", "P", True, location="library-2")
    >>> kb.interval("library", "talkQuietly", "P")
    Interval(bel=0.0, pl=0.5)
    """

    def __init__(self, rule: RuleSpec = "paper", *, actions: Iterable[str] = PEPPER_ACTIONS,
                 inherit_reliability: float = 0.8) -> None:
        if not 0.0 <= inherit_reliability <= 1.0:
            raise KnowledgeBaseError(f"inherit_reliability must be in [0, 1], got {inherit_reliability}")
        self.rule: CombinationRule = make_rule(rule)
        self.inherit_reliability = float(inherit_reliability)
        self._actions: dict[str, str] = {}
        self._contexts: dict[str, None] = {}
        self._parents: dict[str, str] = {}
        self._norms: dict[tuple[str, str, str], Interval] = {}  # every norm with evidence: its interval
        # The layers of a norm under a rule that does not refit: its answers folded alone, its pack
        # entries folded alone, and which way its answers lean (yes - no); `_layered` says which
        # pairs have them (a loaded KB builds a pair's the first time new evidence comes for it).
        self._answered: dict[tuple[str, str, str], Interval] = {}
        self._packs: dict[tuple[str, str, str], Interval] = {}
        self._net: dict[tuple[str, str, str], int] = {}
        self._layered: set[tuple[str, str]] = set()
        self._tally: rel.Tally | None = None  # the answers as counts (reliability.py), built on first use
        self._held: rel.Estimates | None = None  # a refitting rule's estimates, held until `refit`
        self._reported: rel.Estimates | None = None  # a non-refitting rule's (reported only), until new evidence
        self._rows: dict[str, Row] = {}
        self._by_pair: dict[tuple[str, str], list[str]] | None = {}  # None: to be rebuilt from _rows
        self._closed: dict[str, tuple[tuple[Interval, Interval], ...]] = {}  # closed_intervals' cache
        self._implied: dict[tuple[str, str], dict[str, bool | None]] = {}  # implied's, per pair
        self._on_disk: dict[str, tuple[int, ...] | None] = {}  # file -> its state when last read or written (store.py)
        self._journal: Any = None  # journal.Journal: every new record made durable before add_evidence returns
        for name in actions:
            self.add_action(name, ACTION_DESCRIPTIONS.get(name, ""))

    # -- vocabulary -----------------------------------------------------------------------------
    @property
    def actions(self) -> tuple[str, ...]:
        return tuple(self._actions)

    @property
    def contexts(self) -> list[str]:
        """Contexts in the order they were first seen."""
        return list(self._contexts)

    def action_description(self, action: str) -> str:
        return self._actions[self._check_action(action)]

    def add_action(self, name: str, description: str = "") -> None:
        """Register an action the robot can do (the six Pepper actions are registered by default)."""
        check_name("an action name", name)
        self._actions[name] = description or self._actions.get(name, "")
        self._closed.clear()

    def add_context(self, name: str, is_a: str | None = None) -> None:
        """Register a context, optionally as a kind of `is_a` (whose norms it inherits)."""
        check_name("a context name", name)
        self._contexts.setdefault(name, None)
        if is_a is not None:
            self.set_parent(name, is_a)

    def set_parent(self, context: str, parent: str) -> None:
        """Make `context` inherit the norms of `parent` (an `is_a` edge); cycles are refused."""
        self.add_context(context)
        self.add_context(parent)
        node: str | None = parent
        while node is not None:
            if node == context:
                raise KnowledgeBaseError(f"{context} is_a {parent} would make a cycle in the hierarchy")
            node = self._parents.get(node)
        self._parents[context] = parent
        self._closed.clear()

    def parent(self, context: str) -> str | None:
        return self._parents.get(context)

    def _check_action(self, action: str) -> str:
        if action not in self._actions:
            raise KnowledgeBaseError(f"unknown action {action!r}; known actions: {', '.join(self._actions)}")
        return action

    @property
    def graph(self) -> Any:
        """The knowledge graph as a networkx MultiDiGraph (a fresh snapshot on every call).

        Nodes "context:NAME" (kind=context) and "action:NAME" (kind=action, description); norm
        edges context -> action keyed P or O with `interval`; `is_a` edges child -> parent.
        """
        import networkx as nx

        g = nx.MultiDiGraph()
        for name, desc in self._actions.items():
            g.add_node(f"action:{name}", kind="action", name=name, description=desc)
        for name in self._contexts:
            g.add_node(f"context:{name}", kind="context", name=name)
        for child, parent in self._parents.items():
            g.add_edge(f"context:{child}", f"context:{parent}", key="is_a")
        for (c, a, op), iv in self._norms.items():
            g.add_edge(f"context:{c}", f"action:{a}", key=op, interval=tuple(iv))
        return g

    # -- evidence -------------------------------------------------------------------------------
    def add_answer(self, context: str, action: str, operator: str, answer: bool | None, *,
                   location: str | None = None, source: str = "human", reliability: float | None = None,
                   time: str | None = None, evidence_id: str | None = None) -> Evidence:
        """Record one yes (True) / no (False) / don't know (None) answer and update the norms."""
        if answer is not None and not isinstance(answer, bool):
            raise KnowledgeBaseError(f"answer must be True, False or None, got {answer!r}")
        ev = Evidence(evidence_id or f"ev-{uuid.uuid4().hex[:20]}", context, action, operator, answer,
                      source, location, time or now_iso(), reliability)
        self.add_evidence(ev)
        return ev

    def add_evidence(self, ev: Evidence, *, journal: bool = True) -> bool:
        """Add one evidence record; False (and no change) if this very record is already here.
        `journal=False`: a record read back from disk (the journal's replay) is not written again."""
        old = self._rows.get(ev.id)
        if old is not None:
            if from_row(old) != ev:
                raise KnowledgeBaseError(f"evidence id {ev.id!r} already holds a different record; ids must be unique")
            return False
        self._check_evidence(ev)
        pair = (ev.context, ev.action)
        refits = getattr(self.rule, "refits", False)
        if refits:
            self._weights()  # the held estimates exist before this answer is counted (a new KB: the prior's)
        else:
            self._layer(pair)
            new = updates(self.rule, ev, lambda op: (self._answered if ev.answer is not None else self._packs).get(
                (ev.context, ev.action, op)))
        if journal and self._journal is not None:  # on disk before anything changes: a failed write takes nothing
            self._journal.append(ev)
        self.add_context(ev.context)  # only after the rule succeeded: a failure changes nothing
        self._rows[ev.id] = to_row(ev)
        self._pairs().setdefault(pair, []).append(ev.id)
        self._implied.pop(pair, None)  # it reads this pair's evidence only
        if self._tally is not None:
            self._tally.add(ev)
        self._reported = None
        if refits:
            self._refit_pair(pair)
        else:
            layer = self._answered if ev.answer is not None else self._packs
            for op, iv in new:
                layer[(ev.context, ev.action, op)] = iv
            if ev.answer is not None:
                for op, polarity in deontic.implications(ev.operator, ev.answer):
                    self._net[(ev.context, ev.action, op)] = self._net.get((ev.context, ev.action, op), 0) + (
                        1 if polarity else -1)
            for op in PRIMARY:
                self._compose((ev.context, ev.action, op))
        if ev.answer is not None or ev.given is not None:
            self._closed.clear()  # inheritance: a context's change reaches its descendants
        return True

    # -- how the evidence becomes intervals (told is told: docs/knowledge.md) ---------------------
    def _layer(self, pair: tuple[str, str]) -> None:
        """Build a pair's layers (own answers, pack entries, lean) from its evidence, once."""
        if pair in self._layered:
            return
        self._layered.add(pair)
        own, given, net = layers(self.rule, self._pair_evidence(*pair))
        for op in PRIMARY:
            key = (*pair, op)
            for layer, values in ((self._answered, own), (self._packs, given)):
                if op in values:
                    layer[key] = values[op]
            if net[op]:
                self._net[key] = net[op]

    def _compose(self, key: tuple[str, str, str]) -> None:
        """A non-refitting rule's interval of one norm: its answers, the packs filling what they leave open."""
        iv = told(self._answered.get(key), self._packs.get(key), self._net.get(key, 0))
        if iv is not None:
            self._norms[key] = iv

    def _refit_pair(self, pair: tuple[str, str]) -> None:
        """A refitting rule's intervals of one pair under the held estimates."""
        tally, est = self.tally(), self._weights()
        for op in PRIMARY:
            iv = rel.norm_interval((*pair, op), tally, est, base_rate=getattr(self.rule, "base_rate", True))
            if iv is not None:
                self._norms[(*pair, op)] = iv

    def _weights(self) -> rel.Estimates:
        """A refitting rule's held estimates: from all the evidence on first use (a loaded KB: what
        its last save refit), the prior's for a KB that starts empty."""
        if self._held is None:
            self._held = self.rule.estimate(self.tally())  # type: ignore[attr-defined]
        return self._held

    def refit(self) -> None:
        """Re-estimate every source's reliability and the base rates from all the answers (the
        adaptive rule's EM, reliability.py) and recompute every norm under them. Between refits
        an answer is weighed with the estimates held from the last one, so one more "no" never
        raises a norm's Bel or Pl; a source found less reliable counts less everywhere at the
        next refit. `dialogue.ask_norms` refits after each location's questions; a load, merge,
        `with_rule` and save do too. Does nothing under a rule that does not refit."""
        if not getattr(self.rule, "refits", False):
            return
        self._held = None
        est = self._weights()
        self._norms.update(self.rule.refit(self.tally(), est))  # type: ignore[attr-defined]
        self._closed.clear()

    def tally(self) -> rel.Tally:
        """The answers as counts per norm, source and pair (reliability.Tally), kept up to date."""
        if self._tally is None:
            self._tally = rel.Tally.of(self.evidence)
        return self._tally

    def estimates(self) -> rel.Estimates:
        """Every source's estimated error rate and reliability, and the base rates, from the
        answers (reliability.py): under `adaptive`, the estimates held since the last `refit`
        (what the answers are weighed with); under a rule that does not estimate (`paper`,
        `dempster`: reported, not used), the documented default prior's fit of all answers."""
        if getattr(self.rule, "refits", False):
            return self._weights()
        if self._reported is None:
            self._reported = rel.estimate(self.tally())
        return self._reported

    def sources(self) -> dict[str, rel.SourceEstimate]:
        """{source: its estimate} for every source that answered (`kb show` prints them): the
        answer counts as they are now, the error rate as estimated (held since the last refit,
        under `adaptive`; a source first heard since then has the prior's)."""
        est, tally = self.estimates(), self.tally()
        out = {}
        for s in sorted(set(tally.answers) | set(tally.unknown)):
            known = est.sources.get(s)
            error = est.error(s)
            out[s] = rel.SourceEstimate(s, tally.answers[s], tally.unknown[s], error, max(0.0, 1.0 - 2.0 * error),
                                        known.contradicted if known is not None else 0.0, tally.fixed[s],
                                        known is not None and known.estimated)
        return out

    def what_if(self, context: str, action: str, answers: Sequence[tuple[str, bool]], *,
                source: str | None = None) -> tuple[Interval, Interval]:
        """The closed (P, O) of `action` in `context` if `answers` [(operator, yes/no), ...] came
        in too, from `source`, the sources' reliabilities held as they are: what a question
        policy weighs before it asks. Nothing in the KB changes."""
        refits = getattr(self.rule, "refits", False)
        if not refits:
            self._layer((context, action))
        own: dict[str, Interval | None] = {op: self._norms.get((context, action, op)) for op in PRIMARY}
        extra: dict[str, dict[rel.SourceKey, list[int]]] = {}
        answered: dict[str, Interval | None] = {op: self._answered.get((context, action, op)) for op in PRIMARY}
        net = {op: self._net.get((context, action, op), 0) for op in PRIMARY}
        for operator, answer in answers:
            for op, polarity in deontic.implications(operator, answer):
                if refits:
                    counts = extra.setdefault(op, {}).setdefault((source or "", None), [0, 0])
                    counts[0 if polarity else 1] += 1
                else:
                    answered[op] = self.rule.update(answered[op], polarity, None)
                    net[op] += 1 if polarity else -1
                    own[op] = told(answered[op], self._packs.get((context, action, op)), net[op])
        if refits:
            est = self._weights()
            for op, votes in extra.items():
                own[op] = rel.norm_interval((context, action, op), self.tally(), est, extra=votes,
                                            base_rate=getattr(self.rule, "base_rate", True))
                net[op] = sum(y - n for y, n in self.tally().votes.get((context, action, op), {}).values()) + sum(
                    y - n for y, n in votes.values())
        touched = {op for operator, answer in answers for op, _ in deontic.implications(operator, answer)}
        out = []
        for op in PRIMARY:
            if op not in touched:  # as queried now (inheritance and all)
                out.append(self._primary(context, action, op)[0])
                continue
            iv = own[op]
            assert iv is not None  # an answer bears on it
            if context in self._parents and iv.ignorance > 0.0:  # as _primary: the parent fills what is open
                inherited, origin = self._primary(self._parents[context], action, op)
                if origin is not None:
                    iv = fill(iv, inherited.discount(self.inherit_reliability), _sign(net[op]))
            out.append(iv)
        return deontic.close(out[0], out[1])

    def _check_evidence(self, ev: Evidence) -> None:
        for name in ("id", "context", "source", "time"):
            check_name(f"evidence {name}", getattr(ev, name))
        if ev.location is not None:
            check_name("evidence location", ev.location)
        self._check_action(ev.action)
        check_operator(ev.operator)
        if ev.reliability is not None and not (0.0 <= ev.reliability <= 1.0):
            raise KnowledgeBaseError(f"reliability must be in [0, 1], got {ev.reliability!r}")

    def _pairs(self) -> dict[tuple[str, str], list[str]]:
        """Evidence ids by (context, action); rebuilt on first use after a load."""
        if self._by_pair is None:
            index: dict[tuple[str, str], list[str]] = {}
            for eid, row in self._rows.items():
                _, context, action, _ = row.split(SEP, 3)
                index.setdefault((unescape(context), unescape(action)), []).append(eid)
            self._by_pair = index
        return self._by_pair

    @property
    def evidence(self) -> list[Evidence]:
        """Every evidence record, in the order it was added."""
        return [from_row(r) for r in self._rows.values()]

    def _pair_evidence(self, context: str, action: str) -> list[Evidence]:
        return [from_row(self._rows[i]) for i in self._pairs().get((context, action), ())]

    def evidence_for(self, context: str, action: str, operator: str = "P") -> list[Evidence]:
        """The records that bear on this norm (by the deontic rules), don't-knows included."""
        primary = primary_of(check_operator(operator))
        return [ev for ev in self._pair_evidence(context, action) if _bears_on(ev, primary)]

    # -- queries --------------------------------------------------------------------------------
    def _own(self, context: str, action: str, op: str) -> Interval | None:
        return self._norms.get((context, action, op))

    def _answer_lean(self, key: tuple[str, str, str]) -> int | None:
        """Which way a norm's own answers lean (+1, -1, 0 even), None when it has no answers."""
        if getattr(self.rule, "refits", False):
            votes = self.tally().votes.get(key)
            return None if not votes else rel.lean(votes)
        self._layer(key[:2])
        if key not in self._answered:
            return None
        return _sign(self._net.get(key, 0))

    def _primary(self, context: str, action: str, op: str) -> tuple[Interval, str | None]:
        """The primary interval and the context it came from (itself, an ancestor, or None).

        A norm with nothing of its own inherits its nearest ancestor's, discounted by
        `inherit_reliability` per level; one with answers of its own keeps them, the ancestor's
        filling only what they leave open (told is told, ds.fill)."""
        ctx: str | None = context
        discount = 1.0
        while ctx is not None:
            iv = self._norms.get((ctx, action, op))
            if iv is not None:
                if ctx == context and context in self._parents and iv.ignorance > 0.0:
                    side = self._answer_lean((context, action, op))
                    if side is not None:
                        inherited, origin = self._primary(self._parents[context], action, op)
                        if origin is not None:
                            iv = fill(iv, inherited.discount(self.inherit_reliability), side)
                return (iv if discount == 1.0 else iv.discount(discount)), ctx
            ctx = self._parents.get(ctx)
            discount *= self.inherit_reliability
        return VACUOUS, None

    def interval(self, context: str, action: str, operator: str = "P") -> Interval:
        """The norm's interval [Bel, Pl]; vacuous [0, 1] if nothing is known (nor inherited)."""
        if action not in self._actions:
            self._check_action(action)
        if operator not in OPERATORS:
            check_operator(operator)
        return deontic.read(operator, *self.primary_intervals(context, action))

    def primary_intervals(self, context: str, action: str) -> tuple[Interval, Interval]:
        """(P, O) for one context and action, deontic rules and inheritance applied: one call
        where the reasoner would otherwise make two `interval` queries (no argument checks)."""
        if context in self._parents:
            return deontic.close(self._primary(context, action, "P")[0], self._primary(context, action, "O")[0])
        norms = self._norms
        return deontic.close(norms.get((context, action, "P")) or VACUOUS, norms.get((context, action, "O")) or VACUOUS)

    def closed_intervals(self, context: str) -> tuple[tuple[Interval, Interval], ...]:
        """(P, O) of every action (in `actions` order) in `context`, cached until the KB changes:
        the reasoner's hot path."""
        row = self._closed.get(context)
        if row is None:
            row = self._closed[context] = tuple(self.primary_intervals(context, a) for a in self._actions)
        return row

    def norm(self, context: str, action: str, operator: str = "P") -> Norm:
        interval = self.interval(context, action, operator)
        _, origin = self._primary(context, action, primary_of(operator))
        return Norm(context, action, operator, interval, tuple(self.evidence_for(context, action, operator)),
                    inherited_from=origin if origin not in (None, context) else None)

    def has_evidence(self, context: str, action: str, operator: str = "P") -> bool:
        """True when some answer bears on this norm here (directly or by the deontic rules)."""
        self._check_action(action)
        return (context, action, primary_of(check_operator(operator))) in self._norms

    def implied(self, context: str, action: str, operator: str) -> bool | None:
        """True/False when answers about the *other* operators already settle this norm.

        E.g. O(A) answered yes implies P(A) yes; P(A) answered no implies O(A) no; an answer to
        P(A) settles F(A) and the reverse. None when they do not (or there are none).
        """
        self._check_action(action)
        check_operator(operator)
        memo = self._implied.setdefault((context, action), {})
        if operator not in memo:  # question policies ask this for every candidate, every turn
            own = fold(self.rule, [ev for ev in self._pair_evidence(context, action) if ev.operator != operator])
            value = None
            if own:
                iv = deontic.read(operator, *deontic.close(own.get("P", VACUOUS), own.get("O", VACUOUS)))
                value = (iv.bel > 0.5) if iv.is_categorical else None
            memo[operator] = value
        return memo[operator]

    def norms(self, operator: str | None = None) -> list[Norm]:
        """Every norm with evidence of its own: contexts in first-seen order, then actions."""
        ops = OPERATORS if operator is None else (check_operator(operator),)
        return [self.norm(c, a, op) for c in self._contexts for a in self._actions for op in ops
                if (c, a, primary_of(op)) in self._norms]

    def table(self, operator: str = "P") -> dict[str, dict[str, Interval]]:
        """{context: {action: interval}} for the norms with evidence, like the paper's Table 2."""
        primary = primary_of(check_operator(operator))
        out: dict[str, dict[str, Interval]] = {}
        for c in self._contexts:
            row = {a: self.interval(c, a, operator) for a in self._actions if (c, a, primary) in self._norms}
            if row:
                out[c] = row
        return out

    def verify(self) -> list[str]:
        """Recompute every norm from the evidence; the disagreements (empty when consistent)."""
        problems = []
        refit = None
        if getattr(self.rule, "refits", False):  # its norms come from all the evidence, under the held estimates
            refit = self.rule.refit(rel.Tally.of(self.evidence), self._weights())  # type: ignore[attr-defined]
        for (c, a), ids in self._pairs().items():
            if refit is None:
                own, given, net = layers(self.rule, [from_row(self._rows[i]) for i in ids])
                fresh = {op: iv for op in PRIMARY if (iv := told(own.get(op), given.get(op), net[op])) is not None}
            else:
                fresh = {op: refit[(c, a, op)] for op in PRIMARY if (c, a, op) in refit}
            for op in PRIMARY:
                stored, want = self._norms.get((c, a, op)), fresh.get(op)
                if (stored is None) != (want is None) or (stored and want and not stored.isclose(want)):
                    problems.append(f"norm {c}/{a}/{op}: stored {list(stored) if stored else 'none'}, "
                                    f"evidence gives {list(want) if want else 'none'}")
        stray = {k[:2] for k in self._norms} - set(self._pairs())
        problems += [f"norm {c}/{a}: has an interval but no evidence" for c, a in sorted(stray)]
        return problems

    # -- whole-KB operations ----------------------------------------------------------------------
    def _empty_like(self, rule: RuleSpec | None = None) -> "NormKB":
        kb = NormKB(rule if rule is not None else self.rule, actions=[], inherit_reliability=self.inherit_reliability)
        kb._actions = dict(self._actions)
        for c in self._contexts:
            kb.add_context(c)
        for c, p in self._parents.items():
            kb.set_parent(c, p)
        return kb

    def with_rule(self, rule: RuleSpec) -> "NormKB":
        """A copy whose intervals are recomputed from the same evidence under another rule."""
        kb = self._empty_like(rule)
        for ev in self.evidence:
            kb.add_evidence(ev)
        kb.refit()
        return kb

    def merge(self, other: "NormKB") -> "NormKB":
        """A new KB with both KBs' evidence, each evidence id counted once.

        Each KB's evidence keeps the order it was added in (the order an order-dependent rule,
        like the paper's, replays), and the two are interleaved by time: so merging a KB with
        itself changes none of its norms, even where a norm pack (dated 1970) was loaded after
        the answers. The rule and inheritance discount are this KB's; actions, contexts and
        hierarchy are the union.
        """
        kb = self._empty_like()
        for name in other.actions:
            kb.add_action(name, other.action_description(name))
        for c in other.contexts:
            kb.add_context(c)
        for c, p in other._parents.items():
            if kb._parents.get(c, p) != p:
                raise KnowledgeBaseError(f"cannot merge: {c} is_a {kb._parents[c]} in one KB and is_a {p} in the other")
            kb.set_parent(c, p)
        mine, theirs = self.evidence, other.evidence
        ids = {ev.id: ev for ev in mine}
        for ev in theirs:
            if ids.setdefault(ev.id, ev) != ev:
                raise KnowledgeBaseError(f"cannot merge: evidence id {ev.id!r} differs between the two KBs")
        i = j = 0
        while i < len(mine) or j < len(theirs):  # merge two ordered lists by time; ties: this KB's first
            if j == len(theirs) or (i < len(mine) and mine[i].time <= theirs[j].time):
                kb.add_evidence(mine[i])  # no change when it came in from `other` already
                i += 1
            else:
                kb.add_evidence(theirs[j])
                j += 1
        kb.refit()
        return kb

    def absorb(self, other: "NormKB") -> int:
        """Take `other`'s evidence into this KB in place, as `merge` does (each id once); returns
        how many records were new. What a save does when another writer changed the file."""
        merged = self.merge(other)
        added = len(merged) - len(self)
        on_disk, journal = self._on_disk, self._journal
        self.__dict__.update(merged.__dict__)
        self._on_disk, self._journal = on_disk, journal
        return added

    def load_pack(self, path: "str | Path") -> int:
        """Load a norm pack (YAML file of given norms) into this KB; returns how many were new."""
        from .store import read_pack  # store does not import kb: the imports run one way

        added = 0
        for i, ev in enumerate(read_pack(path)):
            try:
                added += self.add_evidence(ev)
            except KnowledgeBaseError as exc:
                hint = (" (the pack changed since it was loaded: its norms keep their ids, so load the new "
                        "pack into a KB without the old one, or give it a new name)") if "already holds" in str(exc) else ""
                raise KnowledgeBaseError(f"{path}: norms[{i}]: {exc}{hint}") from exc
        return added

    def __len__(self) -> int:
        return len(self._rows)

    def __iter__(self) -> Iterator[Norm]:
        return iter(self.norms())

    def __repr__(self) -> str:
        return (f"NormKB(rule={self.rule.to_dict()}, contexts={len(self._contexts)}, "
                f"actions={len(self._actions)}, evidence={len(self._rows)})")

    # -- persistence (see store.py) ---------------------------------------------------------------
    def save(self, path: "str | Path") -> int:
        """Write the KB to a YAML file atomically, under a lock against concurrent writers. If the
        file was changed by another writer since this KB read or wrote it, its evidence is taken
        in first (returns how many records came in), or the save is refused."""
        from .store import save_kb

        return save_kb(self, path)

    def write_ahead(self, path: "str | Path") -> None:
        """From now on, append every new evidence record to the journal of the KB file `path`
        (journal.py), flushed and fsynced, before `add_evidence` (and so `add_answer`) returns: an
        answer the robot has taken survives a crash, SIGKILL or power cut. `save(path)` compacts
        the journal into the snapshot; `load(path)` replays it."""
        from .journal import Journal

        self._journal = Journal(path)

    @classmethod
    def load(cls, path: "str | Path") -> "NormKB":
        """Read a KB saved by `save`; malformed files raise KnowledgeBaseError naming the problem."""
        from .store import load_kb

        return load_kb(path, cls)

    @classmethod
    @contextlib.contextmanager
    def edit(cls, path: "str | Path", *, create: bool = True, rule: str = "paper") -> Iterator["NormKB"]:
        """Load (or create) the KB at `path`, yield it and save it, holding its lock throughout
        (safe for concurrent writers); a KB that `verify` finds inconsistent is refused."""
        from .store import edit_kb

        with edit_kb(path, cls, create=create, rule=rule) as kb:
            yield kb


__all__: Sequence[str] = ("ACTION_DESCRIPTIONS", "PEPPER_ACTIONS", "Evidence", "Norm", "NormKB", "fold", "now_iso")
