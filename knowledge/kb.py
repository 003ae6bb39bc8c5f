"""`NormKB`: the robot's norm knowledge graph.

A graph with a node per context and per action. A norm edge context -> action, keyed by its
primary operator (P or O, see `deontic`), holds the norm's interval; `is_a` edges context ->
context form an optional hierarchy whose norms a context inherits, discounted, where it has no
evidence of its own.

A KB is three parts, each with one job (docs/knowledge.md), and one face to read them by:

- `kb.log`, the evidence log (evidence.py): every answer and pack entry, by id, in order; on
  disk an append-only file, read back only when a record itself is asked for;
- `kb.view`, the norm view (view.py): every norm's interval from the evidence's counts and
  folds, and a refitting rule's held estimates;
- the store (store.py): the snapshot of the vocabulary and the view, and the log beside it;
- `kb.read` (reader.py): every query (intervals with inheritance and the deontic rules applied,
  norms, contexts, actions, evidence, the sources' estimates); the free functions of knowledge/
  take it, never the KB.

This class holds the vocabulary (actions, contexts, hierarchy), checks each record, passes it
to the log and the view, and keeps `kb.read`'s cache current; `kb.corrections` takes back what
was told (corrections.py). The graph is kept as plain dicts, which keeps `interval` queries at a
few microseconds and `import knowledge` free of networkx (200 ms); `kb.read.graph` builds the
networkx MultiDiGraph. `operations.merge` and `operations.with_rule` make new KBs from old.
"""

from __future__ import annotations

import contextlib
import uuid
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

from normbot.errors import KnowledgeBaseError

from . import corrections as cx
from .evidence import EvidenceLog
from .names import ACTION_DESCRIPTIONS, INHERIT_RELIABILITY, MAX_NAME, PEPPER_ACTIONS, check_name, check_record, now_iso
from .operations import empty_like, load_pack, merge, verify
from .prior import Priors
from .reader import KBReader, Norm
from .rows import DEFAULT_SOURCE, Evidence
from .rules import CombinationRule, make_rule
from .view import NormView, fold
from .vocabulary import Vocabulary

RuleSpec = "str | dict[str, Any] | CombinationRule"


class NormKB:
    """Context-specific norms as Dempster-Shafer intervals, updated answer by answer.

    >>> kb = NormKB()
    >>> _ = kb.add_answer("library", "talkQuietly", "P", False, location="library-1")
    >>> _ = kb.add_answer("library", "talkQuietly", "P", True, location="library-2")
    >>> kb.read.interval("library", "talkQuietly", "P")
    Interval(bel=0.0, pl=0.5)
    """

    def __init__(self, rule: RuleSpec = "paper", *, actions: Iterable[str] = PEPPER_ACTIONS,
                 inherit_reliability: float = INHERIT_RELIABILITY, vocabulary: Vocabulary | None = None) -> None:
        if not 0.0 <= inherit_reliability <= 1.0:
            raise KnowledgeBaseError(f"inherit_reliability must be in [0, 1], got {inherit_reliability}")
        self.rule: CombinationRule = make_rule(rule)
        self.inherit_reliability = float(inherit_reliability)
        self.log = EvidenceLog()
        self.view = NormView(self.rule)
        #: store.py's record of the KB files this KB read or wrote: path -> the file's state then
        self.disk: dict[str, tuple[int, ...] | None] = {}
        #: and the snapshot it last read or wrote at each path (store.py, a save `when_due`)
        self.snapshots: dict[str, tuple[int, tuple[object, ...], object]] = {}
        #: the actions, contexts and `is_a` edges (`vocabulary`: a copy of that one's)
        self.vocabulary = vocabulary.copy() if vocabulary is not None else Vocabulary()
        #: a new context's prior from the contexts it resembles (knowledge/prior.py); None: no priors
        self.priors: Priors | None = None
        #: the read side: every query (reader.py)
        self.read = KBReader(self)
        #: taking back what was told: forget a place, rename or alias a context, undo (corrections.py)
        self.corrections = Corrections(self)
        self._corrected: bool | None = None
        for name in actions:
            self.add_action(name, ACTION_DESCRIPTIONS.get(name, ""))

    # -- vocabulary (vocabulary.py) ---------------------------------------------------------------
    def add_action(self, name: str, description: str = "") -> None:
        """Register an action the robot can do (the six Pepper actions are registered by default)."""
        self.vocabulary.add_action(name, description)
        self.read.invalidate()

    def add_context(self, name: str, is_a: str | None = None) -> None:
        """Register a context, optionally as a kind of `is_a` (whose norms it inherits): an
        `is_a` edge, given again for a context already known, makes it inherit from `is_a`
        now; cycles are refused."""
        self.vocabulary.add_context(name)
        if is_a is not None:
            self.vocabulary.set_parent(name, is_a)
            self.read.invalidate()

    def take_vocabulary(self, other: "NormKB") -> None:
        """Add `other`'s actions, contexts and `is_a` edges (a merge); refused, changing nothing,
        where the two hierarchies disagree."""
        self.vocabulary.take(other.vocabulary)
        self.read.invalidate()

    # -- evidence -------------------------------------------------------------------------------
    def add_answer(self, context: str, action: str, operator: str, answer: bool | None, *,
                   location: str | None = None, source: str = DEFAULT_SOURCE, reliability: float | None = None,
                   time: str | None = None, evidence_id: str | None = None) -> Evidence:
        """Record one yes (True) / no (False) / don't know (None) answer and update the norms."""
        if answer is not None and not isinstance(answer, bool):
            raise KnowledgeBaseError(f"answer must be True, False or None, got {answer!r}")
        ev = Evidence(evidence_id or f"ev-{uuid.uuid4().hex[:20]}", context, action, operator, answer,
                      source, location, time or now_iso(), reliability)
        self._add(ev, fresh=evidence_id is None)
        return ev

    def add_evidence(self, ev: Evidence) -> bool:
        """Add one evidence record; False (and no change) if this very record is already here."""
        return self._add(ev)

    def _add(self, ev: Evidence, *, fresh: bool = False) -> bool:
        self._check_evidence(ev)
        with self.log.writing() as others:  # a durable log: under the lock, another writer's records first
            self.take_in(others)
            if not fresh:  # an id made here and now is new; any other is looked up
                old = self.log.get(ev.id)
                if old is not None:
                    if old != ev:
                        raise KnowledgeBaseError(f"evidence id {ev.id!r} already holds a different record; "
                                                 "ids must be unique")
                    return False
            self._accept(ev)
        return True

    def take_in(self, records: Iterable[Evidence]) -> int:
        """Count records read back from the log file (a load's tail, another writer's appends),
        those this KB holds already skipped; returns how many were new."""
        added = 0
        with self.corrections.deferred():  # a correction read back: one rebuild, once all are in
            for ev in records:
                if self.log.holds(ev.id) or ev.id in self.view.packs:
                    continue
                self._check_evidence(ev)
                self._accept(ev, logged=True)
                added += 1
        return added

    def _accept(self, ev: Evidence, *, logged: bool = False) -> None:
        """Take a checked, new record: the rule first (a record it refuses changes nothing), then
        the log (on disk, for a durable log, before anything changes), then the view. A
        correction (corrections.py) is logged, then the view is recomputed from the corrected
        history."""
        if cx.is_correction(ev):
            self.log.add(ev, logged=logged)
            if self._corrected is not None:  # inside take_in: rebuilt at its end
                self._corrected = True
                return
            self._rebuild()
            return
        apply = self.view.prepare(ev)
        self.log.add(ev, logged=logged)
        self.add_context(ev.context)
        self.vocabulary.named(ev.context)  # the record gives the context back (store.head)
        apply()
        if ev.answer is not None or ev.given is not None:
            self.read.invalidate()  # inheritance: a context's change reaches its descendants

    def _check_evidence(self, ev: Evidence) -> None:
        check_record(ev)
        if not cx.is_correction(ev):  # a correction's "action" is its kind (corrections.py)
            self.vocabulary.check_action(ev.action)

    def _rebuild(self) -> None:
        """Recompute the norm view and contexts from the corrected history (the log is untouched)."""
        records = self.log.records()
        fresh = empty_like(self)
        effective = cx.effective(records)
        told = {ev.context for ev in effective}
        renames = cx.renames(records)
        fresh.vocabulary.correct(renames)  # the is_a edges of a renamed context are its new name's
        # a name corrected away (the old name of a rename or alias that holds), or one only an
        # undone correction brought in, is no context of the corrected history (unless an is_a
        # edge, or an answer of its own, names it)
        for name in {old for old, _ in renames} | (cx.undone_names(records) - told):
            if name not in fresh.vocabulary.parents and name not in fresh.vocabulary.parents.values():
                fresh.vocabulary.contexts.pop(name, None)
        for ev in effective:
            fresh.add_evidence(ev)
        fresh.refit()
        self.view, self.vocabulary = fresh.view, fresh.vocabulary
        self.read.invalidate()

    def _correct(self, kind: str, subject: str, target: str = "") -> Evidence:
        with self.log.writing() as others:  # what another writer appended first
            self.take_in(others)
            cx.check(self.read, kind, subject, target)
            ev = cx.correction(kind, subject, target)
            check_record(ev)
            self._accept(ev)
        return ev

    # -- estimates and priors ---------------------------------------------------------------------
    def refit(self) -> None:
        """Re-estimate every source's reliability and the base rates from all the answers (the
        adaptive rule's EM, warm from the last estimates) and recompute every norm under them.
        Between refits an answer is weighed with the estimates held from the last one, so one
        more "no" never raises a norm's Bel or Pl. `dialogue.ask_norms` refits after each
        location's questions; a merge, `with_rule` and save do too. Under a rule that does not
        refit (`paper`, `dempster`) only the estimates it reports are refitted, and no norm moves."""
        if self.view.refit():
            self.read.invalidate()

    def use_priors(self, priors: Priors | None) -> None:
        """Give the contexts begun as new in `priors` a prior from the contexts they resemble,
        filling only what their own answers leave open (told is told; docs/knowledge.md)."""
        self.priors = priors
        self.read.invalidate()

    # -- whole-KB operations (operations.py) ------------------------------------------------------
    def verify(self) -> list[str]:
        """Recompute the view from the evidence log, every record checked again (a refitting
        rule: under the held estimates); the disagreements (empty when consistent)."""
        return verify(self)

    def absorb(self, other: "NormKB") -> int:
        """Take `other`'s evidence into this KB in place, as `operations.merge` does (each id
        once); returns how many records were new. What a save does when another writer replaced
        the file: the merged evidence is in memory, unbound, until that save writes it to a new log."""
        merged = merge(self, other)
        added = len(merged) - len(self)
        self.vocabulary = merged.vocabulary
        durable = self.log.durable
        superseded = [f for f in (self.log.file, other.log.file) if f is not None] + self.log.superseded
        self.log, self.view = merged.log, merged.view
        self.log.durable = durable
        self.log.superseded = superseded  # their records are all in this log: a save may remove them
        self.read.invalidate()
        return added

    def load_pack(self, path: "str | Path") -> int:
        """Load a norm pack (YAML file of given norms) into this KB; returns how many were new."""
        return load_pack(self, path)

    def __len__(self) -> int:
        return len(self.log)

    def __iter__(self) -> Iterator[Norm]:
        return iter(self.read.norms())

    def __repr__(self) -> str:
        return (f"NormKB(rule={self.rule.to_dict()}, contexts={len(self.vocabulary.contexts)}, "
                f"actions={len(self.vocabulary.actions)}, evidence={len(self)})")

    # -- persistence (store.py) -------------------------------------------------------------------
    def save(self, path: "str | Path", *, when_due: bool = False) -> int:
        """Write the KB to `path` (store.py): the records not yet in its evidence log appended,
        then the snapshot, atomically, under a lock against concurrent writers. What another
        writer added meanwhile is taken in first (returns how many records came in that way).
        `when_due`: the snapshot only when due (store.SNAPSHOT_EVERY records since the last, or a
        change the records cannot give back); the records are on the log either way."""
        from .store import save_kb

        return save_kb(self, path, when_due=when_due)

    def write_ahead(self, path: "str | Path") -> None:
        """From now on, append every new evidence record to the evidence log of the KB file
        `path`, flushed and fsynced, before `add_evidence` (and so `add_answer`) returns: an
        answer the robot has taken survives a crash, SIGKILL or power cut (saved first if the
        KB is not that file's yet). `save(path)` then writes the snapshot; `load` reads the log's tail."""
        from .store import write_ahead

        write_ahead(self, path)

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


class Corrections:
    """`kb.corrections`: take back what was told (corrections.py), each a record of the log."""

    __slots__ = ("_kb",)

    def __init__(self, kb: NormKB) -> None:
        self._kb = kb

    def forget_place(self, place: str) -> Evidence:
        """Withdraw the answers given at `place` so far (a correction record; nothing deleted)."""
        return self._kb._correct("forget", place)

    def rename_context(self, old: str, new: str) -> Evidence:
        """Count every answer about `old` given so far as one about `new`."""
        return self._kb._correct("rename", old, new)

    def alias_context(self, name: str, of: str) -> Evidence:
        """`name` is another name of the context `of`: their answers join, as if always one."""
        return self._kb._correct("alias", name, of)

    def undo(self, correction_id: str) -> Evidence:
        """Take back a correction (or an undo: the correction holds again)."""
        return self._kb._correct("undo", correction_id)

    def made(self) -> list[dict[str, Any]]:
        """The corrections made, in order, each with whether it holds (reads the whole log)."""
        return cx.corrections(self._kb.log.records())

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        """Records read back inside this block (`take_in`, one call or many) that hold
        corrections rebuild the view once, at its end, when the log has taken them all in."""
        kb = self._kb
        if kb._corrected is not None:  # nested: the outer block rebuilds
            yield
            return
        kb._corrected = False
        try:
            yield
        finally:
            corrected, kb._corrected = kb._corrected, None
        if corrected:
            kb._rebuild()


__all__: Sequence[str] = ("ACTION_DESCRIPTIONS", "MAX_NAME", "PEPPER_ACTIONS", "Corrections", "Evidence", "Norm", "NormKB",
                          "check_name", "fold", "now_iso")
