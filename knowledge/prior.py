"""A new context's prior from the contexts it resembles (docs/knowledge.md, "A new place").

A place the robot has never seen starts with every norm at [0, 1]. People do not learn a room
that way: a nursery is treated like a bedroom until someone says otherwise. `Priors` holds, for
each context begun as new (`begin`), the evidence of what it resembles, and gives the KB a
*prior row*: one interval per (action, primary operator), from the known contexts' own norms.

Three kinds of evidence weigh the known contexts c (the *likeness* pi(c), summing to 1):

- what the place looked like when first seen: the scene model's probability of each known
  context (`visual`, given to `begin`);
- its name: the share of c's content words in the new name ("childs_bedroom" holds all of
  "bedroom"), and an `is_a` parent the person gave (the parent counts as a full match);
- the answers so far: each of the new context's own norms that leans one way multiplies
  pi(c) by `agree` (0.8) where c's norm leans the same way and by 1 - agree where it leans the
  other (Bayes' rule with "the new place is like c, each norm kept with probability 0.8").
  An action's own answers weigh the contexts only for the *other* actions' priors (leave one
  action out): they speak for their own norm directly, and one more answer then moves that norm
  only its own way.

A share `uniform` (0.2) of the likeness is spread over every known context (the base rate), so
no single neighbour decides alone. Per norm, the prior's masses are the likeness-weighted
masses of the contexts' own intervals (a context without the norm counts as ignorance),
discounted (Shafer) per (action, operator) by r: the share of the likeness the base rate holds
(all of it when neither the look nor the name spoke) by the norm's *measured* reliability
(prior_check.py: how often the base rate's prior would have been right on the known contexts,
leave one context out, right leans over the masses claimed; 0.7 before anything is measured, at
most 0.95; the mass on permitted, which lets the robot act, at one posterior sd below the checks'
mean accuracy, the mass on forbidden, which makes it refrain, at the mean), the share the look and the name gave by their concentration's r = floor + (cap -
floor) * concentration (one minus the likeness' normalised entropy: 0.7 for a place that
resembles nothing in particular, up to 0.9 for one that resembles one context only); never
certain. A norm known in fewer than `min_support` (2) other contexts gets no prior: one context
alone shows no agreement.

An obligation is never acted on from a prior alone: the prior's O interval keeps only its
"not required" mass ([0, Pl]); what is required comes from the place's own answers.

Told is told: the KB applies the row through `ds.fill`, after the place's own answers (and an
`is_a` parent's fill): it only fills what they leave open, on the side they lean to, so it never
carries a norm across 0.5 against them. A norm with no answers of its own (nor an ancestor's)
takes the prior row's interval.

Cost: a row is drawn from a pool of at most 65 known contexts (`pool`: the 32 most recently
first seen, the 16 the first look favours most, the 16 best name matches, the `is_a` parent; all
of them in a smaller KB), from their norms (never the answers), and cached by the KB until its
norms change; the per-action checks are kept per known context and redone only for those whose
norms moved (bench/prior_cost.py, docs/BENCHMARKS.md: flat from 16 to 1,666 contexts).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Container, Mapping, Protocol

from normbot.errors import KnowledgeBaseError

from .deontic import PRIMARY
from .ds import Interval
from .prior_check import Checks

if TYPE_CHECKING:  # a lower module, for the annotations only
    from .view import NormView


class Known(Protocol):
    """What a prior row reads of the KB: its read side, `kb.read` (reader.py)."""

    @property
    def contexts(self) -> list[str]: ...

    @property
    def actions(self) -> tuple[str, ...]: ...

    @property
    def view(self) -> "NormView": ...

    def parent(self, context: str) -> str | None: ...

KIND = "normbot-priors"
#: 2 (round 47): a YAML list, one change a line (a new context's first look, or a look moved by a
#: rename), each a JSON mapping, so a save appends its changes (flat in history: the file was
#: written whole at every new place) and a reader that takes YAML reads it too. 1: one mapping of
#: every context's look (still read; the next save writes 2).
SCHEMA_VERSION = 2
_HEADER = "# normbot: the new contexts' first look (knowledge/prior.py), one change a line\n"
EVIDENCE_KINDS = ("visual", "name", "answers")
#: words that say nothing about which room it is ("dining_room" and "living_room" share only "room")
GENERIC_WORDS = frozenset({"room", "area", "place", "space", "the", "a", "an", "of", "s", "my", "our"})


def name_words(context: str) -> frozenset[str]:
    """The content words of a context name: "childs_bedroom" -> {"childs", "bedroom"}."""
    return frozenset(w for w in re.split(r"[_\W]+", context.lower()) if w and w not in GENERIC_WORDS)


def name_match(new: str, known: str) -> float:
    """The share of `known`'s content words found in `new` (1: "bedroom" in "childs_bedroom")."""
    kw = name_words(known)
    if not kw:
        return 0.0
    return len(kw & name_words(new)) / len(kw)


@dataclass(frozen=True)
class PriorRow:
    """A new context's prior: per (action, P or O) the interval, and the contexts it comes from."""

    context: str
    intervals: Mapping[tuple[str, str], Interval]
    likeness: tuple[tuple[str, float], ...]  # the known contexts by weight, largest first
    reliability: float  # the likeness' concentration discount (the look's and the name's share)
    kinds: tuple[str, ...]  # which evidence kinds spoke ("visual", "name", "answers")
    #: per (action, op) the discount applied: the checks' r for the base rate's share, blended
    per_norm: Mapping[tuple[str, str], float] = field(default_factory=dict)
    #: the share of the likeness the checks measured (the base rate's: 1 without a look or a name)
    measured: float = 0.0
    #: per (action, op) the discount of the mass that makes the robot refrain (forbidden, not
    #: required): the checks' mean, where `per_norm` (what would let it act) takes their lower bound
    refrain: Mapping[tuple[str, str], float] = field(default_factory=dict)

    def get(self, action: str, op: str) -> Interval | None:
        return self.intervals.get((action, op))

    def like(self, n: int = 2) -> list[str]:
        """The `n` contexts it resembles most (those with at least half the top weight)."""
        if not self.likeness:
            return []
        top = self.likeness[0][1]
        return [c for c, w in self.likeness[:n] if w >= 0.5 * top]

    def origin(self) -> str:
        """Where the prior comes from, in words: "like the bedroom and the office"."""
        names = [c.replace("_", " ") for c in self.like()]
        if not names:
            return "like no known place"
        said = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
        return "like the " + said.replace(" and ", " and the ").replace(", ", ", the ")

    def to_dict(self) -> dict[str, Any]:
        return {"context": self.context, "like": self.like(), "origin": self.origin(),
                "likeness": [[c, round(w, 4)] for c, w in self.likeness[:5]], "reliability": round(self.reliability, 4),
                "kinds": list(self.kinds),
                "per_action": {a: round(r, 4) for (a, op), r in self.per_norm.items() if op == "P"}}


#: How many of the known contexts a new context's first look keeps (`Priors.begin`): the most
#: likely ones. A row's pool takes the `pool_top` (16) the look favours most; a context of the
#: pool outside the look's top (a recent one the look found unlike) counts as not alike.
LOOK_TOP = 64


@dataclass
class Priors:
    """The new contexts' resemblance evidence, and the prior rows the KB fills with (module docstring).

    Hyper-parameters only in the constructor; `begin` records a new context's first look.
    `kinds` picks the evidence used (all three by default; the evaluation measures each alone).
    """

    kinds: tuple[str, ...] = EVIDENCE_KINDS
    uniform: float = 0.2
    agree: float = 0.8
    floor: float = 0.7
    cap: float = 0.9
    min_support: int = 2
    pool_recent: int = 32
    pool_top: int = 16
    #: context -> its first look {known: probability}, in the order the contexts began; a look
    #: read from a file is kept as its line's text until something reads it (`look`): a start-up
    #: splits each line, and parses only the looks the session uses (flat in history)
    looks: dict[str, "dict[str, float] | Unread"] = field(default_factory=dict, repr=False)
    #: leave-one-context-out checks of the prior on the known contexts (prior_check.py); None: not used
    checks: Checks | None = field(default_factory=Checks)
    _names: dict[str, tuple[int, dict[str, float]]] = field(default_factory=dict, repr=False, compare=False)
    #: the changes since the file was last written or read (`save` appends them: flat in
    #: history), and that file as it was then ((path, size, mtime_ns); None: written whole next)
    _changes: list[dict[str, Any]] = field(default_factory=list, init=False, repr=False, compare=False)
    _file: tuple[str, int, int] | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        bad = [k for k in self.kinds if k not in EVIDENCE_KINDS]
        if bad:
            raise KnowledgeBaseError(f"unknown prior evidence kind(s) {bad}; use {', '.join(EVIDENCE_KINDS)}")
        for name in ("uniform", "agree", "floor", "cap"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise KnowledgeBaseError(f"prior {name} must be in [0, 1], got {getattr(self, name)}")
        if not 0.5 <= self.agree < 1.0 or self.floor > self.cap or self.cap >= 1.0:
            raise KnowledgeBaseError("prior needs 0.5 <= agree < 1 and floor <= cap < 1 (a prior is never certain)")

    # -- evidence ---------------------------------------------------------------------------------
    def begin(self, context: str, visual: Mapping[str, float] | None = None) -> None:
        """Record `context` as new, with the scene model's evidence over the known contexts when
        it was first seen ({context: probability}; other labels, "unknown" included, are ignored):
        its `LOOK_TOP` most likely contexts (the scene model gives every known one a probability:
        kept whole, the looks grew with the square of the places, and the file rewritten at each
        new place with them)."""
        clean = self._clean(context, visual or {})
        self.looks[context] = clean
        self._changes.append({"begin": context, "look": clean})

    @staticmethod
    def _clean(context: str, visual: Mapping[str, float]) -> dict[str, float]:
        """The look `begin` keeps: finite positive probabilities of other contexts, the
        `LOOK_TOP` likeliest."""
        clean: dict[str, float] = {}
        for c, p in visual.items():
            p = float(p)
            if c != context and math.isfinite(p) and p > 0.0:
                clean[str(c)] = p
        if len(clean) > LOOK_TOP:
            top = set(sorted(clean, key=lambda c: (-clean[c], c))[:LOOK_TOP])
            clean = {c: p for c, p in clean.items() if c in top}
        return clean

    def look(self, context: str) -> dict[str, float]:
        """`context`'s first look ({} for a context not begun), parsed from its file line the
        first time it is read."""
        got = self.looks.get(context)
        if got is None:
            return {}
        if isinstance(got, Unread):
            try:
                data = json.loads(got)
                if not isinstance(data, dict):
                    raise ValueError("the visual evidence must be a mapping")
                # cleaned under the name it began under, as `begin` cleaned it (a rename since
                # moves the look as it was)
                got = self._clean(got.began, data)
            except (TypeError, ValueError, RecursionError) as exc:
                raise KnowledgeBaseError(f"{got.origin}: context {context!r}: its first look is damaged ({exc}); "
                                         "restore the file from a copy, or delete it (the new places' priors are "
                                         "lost)") from exc
            self.looks[context] = got
        return got

    @property
    def visual(self) -> dict[str, dict[str, float]]:
        """Every new context's first look, in the order they began (reads every look)."""
        return {c: self.look(c) for c in self.looks}

    def __contains__(self, context: object) -> bool:
        return context in self.looks

    def union(self, other: "Priors | None") -> "Priors":
        """These priors' settings, with the new contexts of both (a context begun in both keeps
        this one's first look): what a merge of two KBs carries (knowledge.operations.merge)."""
        def copy(looks: dict[str, "dict[str, float] | Unread"]) -> dict[str, "dict[str, float] | Unread"]:
            return {c: (v if isinstance(v, Unread) else dict(v)) for c, v in looks.items()}

        out = replace(self, looks=copy(self.looks), _names={},
                      checks=replace(self.checks, _done={}) if self.checks is not None else None)
        for c, v in (copy(other.looks).items() if other is not None else ()):
            if c not in out.looks:
                out.looks[c] = v
        return out

    @property
    def contexts(self) -> list[str]:
        return list(self.looks)

    def carry(self, old: str, new: str, answered: Container[str] = ()) -> bool:
        """Move `old`'s first look (what its prior row is made from) to `new`, as a rename or an
        alias that now holds moves its answers (corrections.py); `carry(new, old)` moves it back
        when the correction is undone. True when it moved (the sidecar then needs a save).

        Only where `new` has no evidence of its own: no first look here and no answers in
        `answered` (the contexts with answers *before* the correction). A new name with nothing
        of its own is the same place renamed, so its prior follows it. A name that already has
        a look or answers of its own keeps what it has (its own evidence wins: its answers made
        it a known place, which a prior does not turn back into a new one, and a look of its own
        is its own first sight), and `old`'s look then stays under `old`: `old` is no context
        while the correction holds, so the look is used by nothing, and an undo of the
        correction finds it where it was, with nothing to move back (undo is exact).

        `old`'s look is the prior's only stored evidence: the name and the answers are read from
        the KB, so the row carried is made under `new`'s name and answers from then on."""
        if old == new or old not in self.looks or new in self.looks or new in answered:
            return False
        self._move(old, new)
        self._changes.append({"move": [old, new]})
        return True

    def _move(self, old: str, new: str) -> None:
        """`old`'s look as `new`'s, in its place, so the order the contexts began in
        (`contexts`) is kept (`carry`, and a priors file's move read back)."""
        self.looks = {new if c == old else c: v for c, v in self.looks.items()}
        self._names.pop(old, None)  # the name scores are `old`'s name's
        self._names.pop(new, None)

    # -- the row ----------------------------------------------------------------------------------
    def _name_scores(self, reader: Known, context: str) -> dict[str, float]:
        """{known context: name_match > 0}, kept per new context and extended only by the
        contexts first seen since (reader.contexts is in first-seen order): flat per answer."""
        scanned, scores = self._names.get(context, (0, {}))
        contexts = reader.contexts
        for c in contexts[scanned:]:
            if c != context:
                m = name_match(context, c)
                if m > 0.0:
                    scores[c] = m
        self._names[context] = (len(contexts), scores)
        return scores

    def pool(self, reader: Known, context: str) -> list[str]:
        """The known contexts a row is drawn from, at most `pool_recent` + 2 `pool_top` + 1 of them
        whatever the KB's size: the `pool_recent` most recently first-seen (the base rate's sample),
        the `pool_top` the first look favours most, the `pool_top` best name matches and the `is_a`
        parent. A KB of fewer contexts than that uses them all."""
        contexts = reader.contexts
        if len(contexts) <= self.pool_recent + 2 * self.pool_top + 1:
            return [c for c in contexts if c != context]
        picked = dict.fromkeys(contexts[-self.pool_recent:])
        if "visual" in self.kinds:
            look = self.look(context)
            picked.update(dict.fromkeys(sorted(look, key=lambda c: -look[c])[: self.pool_top]))
        if "name" in self.kinds:
            names = self._name_scores(reader, context)
            picked.update(dict.fromkeys(sorted(names, key=lambda c: (-names[c], c))[: self.pool_top]))
            parent = reader.parent(context)
            if parent is not None:
                picked[parent] = None
        return [c for c in picked if c != context]

    def likeness(self, reader: Known, context: str,
                 leave_out: str | None = None) -> tuple[list[tuple[str, float]], tuple[str, ...]]:
        """pi over the known contexts (those with norms of their own), and the kinds that spoke.
        `leave_out`: an action whose own answers are not used to weigh the contexts (the row's
        intervals for that action: see `row`)."""
        pi, kinds, agreement, _ = self._evidence(reader, context)
        return self._ranked(pi, agreement, leave_out), kinds

    def _evidence(self, reader: Known, context: str) -> tuple[dict[str, float], tuple[str, ...],
                                                              dict[str, dict[str, float]], float]:
        """(pi from the look and the name, the kinds that spoke, per known context the factor of
        each action's own answers here: `agree` per norm leaning c's way, 1 - agree per norm
        leaning the other, and the base rate's share of pi: what the checks measured)."""
        norms = reader.view.norms
        actions = reader.actions
        known = [c for c in self.pool(reader, context) if any((c, a, op) in norms for a in actions for op in PRIMARY)]
        if not known:
            return {}, (), {}, 1.0
        n = len(known)
        parts: list[tuple[str, dict[str, float]]] = []
        if "visual" in self.kinds:
            look = self.look(context)
            vis = {c: look.get(c, 0.0) for c in known}
            total = sum(vis.values())
            if total > 0:
                parts.append(("visual", {c: v / total for c, v in vis.items()}))
        if "name" in self.kinds:
            parent = reader.parent(context)
            names = self._name_scores(reader, context)
            score = {c: (1.0 if c == parent else names.get(c, 0.0)) for c in known}
            total = sum(score.values())
            if total > 0:
                strength = max(score.values())  # a weak match (half the words) speaks half as loud
                parts.append(("name", {c: strength * s / total for c, s in score.items()}))
        base = 1.0
        if parts:
            rest = (1.0 - self.uniform) / len(parts)
            pi = {c: self.uniform / n + rest * sum(p.get(c, 0.0) for _, p in parts) for c in known}
            base = self.uniform
            # a part whose weights sum below 1 (a weak name match) leaves the rest to the base rate
            for _, p in parts:
                short = 1.0 - sum(p.values())
                if short > 1e-12:
                    base += rest * short
                    for c in known:
                        pi[c] += rest * short / n
        else:
            pi = {c: 1.0 / n for c in known}
        kinds = [k for k, _ in parts]
        agreement: dict[str, dict[str, float]] = {}
        if "answers" in self.kinds:
            own = [(a, op, reader.view.lean((context, a, op))) for a in actions for op in PRIMARY]
            own = [(a, op, s) for a, op, s in own if s]
            if own:
                kinds.append("answers")
                for c in known:
                    per = agreement[c] = {}
                    for a, op, s in own:
                        theirs = reader.view.lean((c, a, op))
                        if theirs:
                            per[a] = per.get(a, 1.0) * (self.agree if theirs == s else 1.0 - self.agree)
        return pi, tuple(kinds), agreement, min(1.0, base)

    @staticmethod
    def _ranked(pi: dict[str, float], agreement: dict[str, dict[str, float]],
                leave_out: str | None) -> list[tuple[str, float]]:
        """pi times the answers' factors (but `leave_out`'s), normalised, largest first."""
        weighted = {}
        for c, w in pi.items():
            for a, f in agreement.get(c, {}).items():
                if a != leave_out:
                    w *= f
            weighted[c] = w
        total = sum(weighted.values())
        return sorted(((c, w / total) for c, w in weighted.items()), key=lambda cw: (-cw[1], cw[0]))

    def row(self, reader: Known, context: str) -> PriorRow:
        """The prior row of `context` from the KB's norms now (uncached; the KB caches it)."""
        pi, kinds, agreement, base = self._evidence(reader, context)
        if not pi:
            return PriorRow(context, {}, (), 0.0, ())
        ranked = self._ranked(pi, agreement, None)
        r = self._reliability(ranked)
        norms = reader.view.norms
        checked = (self.checks.bounds(reader.view, reader.contexts, reader.actions, context)
                   if self.checks is not None else None)
        intervals: dict[tuple[str, str], Interval] = {}
        per_norm: dict[tuple[str, str], float] = {}
        refrain: dict[tuple[str, str], float] = {}
        for a in reader.actions:
            # An action's own answers here do not choose the contexts its prior is drawn from (they
            # speak for themselves, told is told): one more answer about a norm then moves the
            # norm only its own way, whatever it does to the other actions' weights.
            weights, r_look = ranked, r
            if any(reader.view.lean((context, a, op)) for op in PRIMARY):
                weights = self._ranked(pi, agreement, a)
                r_look = self._reliability(weights)
            # the checks measured the base rate: their r discounts the base rate's share of the
            # likeness, the concentration's r the share the look and the name gave; the mass that
            # would let the robot act (permitted) at the checks' lower bound, the mass that makes
            # it refrain (forbidden, not required) at their mean
            for op in PRIMARY:
                r_a = r_no = r_look
                if checked is not None:
                    low, mean = checked[(a, op)]
                    r_a = base * low + (1.0 - base) * r_look
                    r_no = base * mean + (1.0 - base) * r_look
                yes = no = 0.0
                support = 0
                for c, w in weights:
                    iv = norms.get((c, a, op))
                    if iv is not None:
                        yes += w * iv[0]
                        no += w * (1.0 - iv[1])
                        support += 1
                if support < self.min_support or (yes == 0.0 and no == 0.0):
                    continue  # one context alone: no agreement to see, no prior
                if op == "O":  # never required from a prior alone: only the "not required" mass
                    yes = 0.0
                intervals[(a, op)] = Interval.from_masses(r_a * yes, r_no * no)
                per_norm[(a, op)] = r_a
                refrain[(a, op)] = r_no
        return PriorRow(context, intervals, tuple(ranked), r, kinds, per_norm,
                        base if self.checks is not None else 0.0, refrain)

    def _reliability(self, ranked: list[tuple[str, float]]) -> float:
        """r = floor + (cap - floor) x concentration of the weights (1 - normalised entropy)."""
        n = len(ranked)
        if n > 1:
            entropy = -sum(w * math.log(w) for _, w in ranked if w > 0.0)
            concentration = max(0.0, 1.0 - entropy / math.log(n))
        else:
            concentration = 1.0
        return self.floor + (self.cap - self.floor) * concentration

    # -- the sidecar file -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Every context's look as one mapping: schema 1's layout (`from_dict` reads it)."""
        return {"schema_version": 1, "kind": KIND, "kinds": list(self.kinds),
                "contexts": {c: {k: round(v, 6) for k, v in vis.items()} for c, vis in self.visual.items()}}

    @classmethod
    def from_dict(cls, data: Any, origin: str = "<memory>", **params: Any) -> "Priors":
        """Priors from a schema 1 file's data (one mapping of every context's look)."""
        if not isinstance(data, dict) or data.get("kind") != KIND:
            raise KnowledgeBaseError(f"{origin}: not a priors file (kind: {KIND})")
        if data.get("schema_version") != 1:
            raise KnowledgeBaseError(f"{origin}: schema_version {data.get('schema_version')!r}; this normbot reads "
                                     f"1 and {SCHEMA_VERSION}")
        contexts = data.get("contexts") or {}
        if not isinstance(contexts, dict):
            raise KnowledgeBaseError(f"{origin}: field 'contexts' must map context -> {{known: probability}}")
        out = cls(**params)
        for c, vis in contexts.items():
            out._begin_read(origin, c, vis)
        out._changes = []
        return out

    def _begin_read(self, origin: str, context: Any, vis: Any) -> None:
        self.begin(str(context), self._read_look(origin, str(context), vis))

    @classmethod
    def _read_look(cls, origin: str, context: str, vis: Any) -> dict[str, float]:
        """A look as a file has it, checked and kept as `begin` keeps it (an error names the file)."""
        if vis is not None and not isinstance(vis, dict):
            raise KnowledgeBaseError(f"{origin}: context {context!r}: the visual evidence must be a mapping")
        try:
            return cls._clean(context, vis or {})
        except (TypeError, ValueError) as exc:
            raise KnowledgeBaseError(f"{origin}: context {context!r}: {exc}") from exc

    @staticmethod
    def _line(change: dict[str, Any]) -> str:
        """One change as the file's line: `- {JSON}` (probabilities rounded as `to_dict` does,
        and written as a YAML reader reads a float: 1.0e-06, not JSON's 1e-06)."""
        def number(p: float) -> str:
            text = repr(round(float(p), 6))
            return text.replace("e", ".0e", 1) if "e" in text and "." not in text else text

        if "look" in change:
            look = ", ".join(f"{json.dumps(k, ensure_ascii=False)}: {number(p)}" for k, p in change["look"].items())
            return f'- {{"begin": {json.dumps(change["begin"], ensure_ascii=False)}, "look": {{{look}}}}}\n'
        return f"- {json.dumps(change, ensure_ascii=False)}\n"

    def save(self, path: "str | Path") -> None:
        """Save to the priors file (`sidecar(kb_path)` names it): where it is the file this
        object last wrote or read, untouched since, its changes are appended and fsynced (a new
        place costs its own line, not the file); else the file is written whole, atomically (a
        header line, then each context's look)."""
        import os

        from normbot.fileio import atomic_write

        path = Path(path)
        here = self._file
        try:
            st = path.stat()
            now: tuple[str, int, int] | None = (str(path.resolve()), st.st_size, st.st_mtime_ns)
        except FileNotFoundError:
            now = None
        if here is not None and now == here:
            if self._changes:
                with open(path, "a", encoding="utf-8") as fh:
                    fh.write("".join(self._line(c) for c in self._changes))
                    fh.flush()
                    os.fsync(fh.fileno())
        else:
            head = self._line({"schema_version": SCHEMA_VERSION, "kind": KIND, "kinds": list(self.kinds)})
            with atomic_write(path) as fh:
                # every look read (a damaged one is refused here, not copied), as `_line` writes it
                fh.write(_HEADER + head + "".join(self._line({"begin": c, "look": v}) for c, v in self.visual.items()))
        self._changes = []
        st = path.stat()
        self._file = (str(path.resolve()), st.st_size, st.st_mtime_ns)

    @classmethod
    def load(cls, path: "str | Path", **params: Any) -> "Priors":
        """Read a priors file (schema 2 as `save` writes it, or schema 1, JSON or YAML, as earlier
        builds did); a missing file gives no priors. A last line cut short (a save killed while
        it appended) is left out, and the next save writes the file whole."""
        from normbot.fileio import read_text, read_yaml

        path = Path(path)
        if not path.exists():
            return cls(**params)
        text = read_text(path, "priors file", KnowledgeBaseError)
        lines = [line for line in text.split("\n") if line and not line.startswith("#")]
        if not lines or not lines[0].startswith("- "):  # schema 1: one mapping
            body = "\n".join(lines)
            try:
                data = json.loads(body)
            except (ValueError, RecursionError):  # (nested too deeply: the YAML reader says so)
                data = read_yaml(path, "priors file", KnowledgeBaseError, text=text)
            return cls.from_dict(data, str(path), **params)
        torn = not text.endswith("\n")
        origin = str(path)
        head: Any = None
        entries: list[list[Any]] = []  # [context, its look or its line's text], in the order begun
        at: dict[str, int] = {}  # context -> its entry
        for i, line in enumerate(lines):
            last_torn = torn and i == len(lines) - 1
            quick = None if (i == 0 or last_torn) else _begin_line(line, origin)
            if quick is not None:  # a first look as `save` writes it: kept as text until read
                change: Any = {"begin": quick.began, "look": quick}
            else:
                try:
                    change = json.loads(line[2:]) if line.startswith("- ") else None
                except (ValueError, RecursionError):
                    change = None
            if not isinstance(change, dict):
                if last_torn:
                    break  # cut short by a kill: that change was not saved
                raise KnowledgeBaseError(f"{path}: line {text.split(chr(10)).index(line) + 1} is not a change "
                                         "(expected '- {\"begin\": ..., \"look\": {...}}' or '- {\"move\": [old, new]}'); "
                                         "restore the file from a copy, or delete it (the new places' priors are lost)")
            if i == 0:
                head = change
                if head.get("kind") != KIND or head.get("schema_version") != SCHEMA_VERSION:
                    raise KnowledgeBaseError(f"{path}: not a priors file of schema {SCHEMA_VERSION} (kind: {KIND}), "
                                             f"got {head.get('kind')!r} schema {head.get('schema_version')!r}")
            elif "begin" in change:
                context, look = str(change["begin"]), change.get("look")
                if not isinstance(look, Unread):  # a line written another way: checked now
                    look = cls._read_look(origin, context, look)
                if context in at:  # begun again: the later look, in the first one's place
                    entries[at[context]][1] = look
                else:
                    at[context] = len(entries)
                    entries.append([context, look])
            elif (isinstance(change.get("move"), list) and len(change["move"]) == 2
                  and all(isinstance(x, str) for x in change["move"])):
                old, new = change["move"]
                if old == new or old not in at:
                    continue
                if new in at:  # onto a context of its own (not what `carry` writes): as `_move` does it
                    moved = {new if c == old else c: v for c, v in entries}
                    entries = [[c, v] for c, v in moved.items()]
                    at = {c: k for k, (c, _) in enumerate(entries)}
                else:  # in its place, in constant time (a file of many renames reads in one pass)
                    k = at.pop(old)
                    entries[k][0] = new
                    at[new] = k
            else:
                raise KnowledgeBaseError(f"{path}: a change that is neither a first look nor a move: {change!r}")
        if head is None:
            raise KnowledgeBaseError(f"{path}: not a priors file of schema {SCHEMA_VERSION} (kind: {KIND}), "
                                     "got None schema None")
        out = cls(**params)
        out.looks = {c: v for c, v in entries}
        out._changes = []
        if not torn:
            st = path.stat()
            out._file = (str(path.resolve()), st.st_size, st.st_mtime_ns)
        return out


class Unread(str):
    """A first look as its file line has it, not parsed yet (`Priors.look` parses it): the JSON
    text, the context it began under (`began`: it is cleaned under that name, as `begin` cleans
    a look) and the file it came from (`origin`, for an error)."""

    began: str
    origin: str

    def __new__(cls, text: str, began: str, origin: str) -> "Unread":
        out = super().__new__(cls, text)
        out.began, out.origin = began, origin
        return out

    def __getnewargs__(self) -> tuple[str, str, str]:  # a copy or a pickle makes one again
        return str(self), self.began, self.origin


_BEGIN, _LOOK = '- {"begin": ', ', "look": '
_NAME = json.JSONDecoder().raw_decode


def _begin_line(line: str, origin: str) -> Unread | None:
    """A first look's line as `Priors._line` writes it, read without parsing the look: its text
    (an `Unread`); None for any other line (read whole then). The look's text must be one
    mapping with no braces in it but its own, closing the line: a line with a key after the
    look, or a name with a brace, is read whole."""
    if not line.startswith(_BEGIN) or not line.endswith("}}"):
        return None
    try:
        context, end = _NAME(line, len(_BEGIN))
    except ValueError:
        return None
    if not isinstance(context, str) or not line.startswith(_LOOK, end):
        return None
    text = line[end + len(_LOOK):-1]
    if not text.startswith("{") or "{" in text[1:] or "}" in text[:-1]:
        return None
    return Unread(text, context, origin)


def sidecar(kb_path: "str | Path") -> Path:
    """The priors file beside a KB file: kb.yaml -> kb.yaml.priors.yaml."""
    p = Path(kb_path)
    return p.with_name(p.name + ".priors.yaml")


__all__ = ["EVIDENCE_KINDS", "LOOK_TOP", "PriorRow", "Priors", "Unread", "name_match", "name_words", "sidecar"]
