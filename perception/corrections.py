"""Taking back a wrong name: `forget`, `rename`, `alias`, `undo` and `rebuild` of CBCL-PR, and the
doubt a label raises when it contradicts what the robot sees (issue 32): `doubt_loop`, the one
policy the agent and the simulated person of `eval scenes --label-noise` both run (issue 39).

A mixin of `CBCLPR` (perception/cbclpr.py), kept apart so the corrections read in one place. Each
correction appends a record to the model's ledger (perception/increments.py) and rebuilds the
learned state from the increments of the corrected history: the model is then what learning that
history from the start would have made (tests/test_perception_corrections.py compares both to
1e-9), and the correction itself can be undone (`undo`), the ledger keeping everything told.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Hashable

import numpy as np

from normbot.errors import PerceptionError

from .increments import Increment, active, append_ledger, effective, read_ledger, relabel, renames
from .normalize import l2_normalize
from .rehearsal import init_linear, train_softmax

DOUBT_FACTOR = 1.0  # a label is doubted when its class lies farther than D from the clip (measured: docs/BENCHMARKS.md)
ASIDE_GATE = 1.3  # `eval scenes --label-noise` and the agent: a place farther than this x D from its class waits
# Once the person has taken a label back (LabelRecord.wary), a "yes" to the robot's guess is doubted
# within this x D of unknown (not GUESS_MARGIN's 0.15): the guesses between 0.7 and 0.85 D are wrong
# 17 % to 32 % of the time, those nearer than 0.7 D 6 % (docs/BENCHMARKS.md, issue 32 round 38)
WARY_MARGIN = 0.3
WARY_ASKS = 2  # once wary, a doubted label the person insists on is asked about once more ("Are you sure?")
NAME_ROUNDS = 3  # names doubted per place at most: a name given after a "no" to a doubt is doubted as any name


@dataclass
class LabelRecord:
    """The robot's record of its person's scene answers (issue 32, round 38): how many it heard
    and how many labels the person took back (a "no" to a doubt question). An honest person never
    takes one back (a doubt is only raised about a label they gave, and they confirm it), so the
    record of an honest person stays clean and the robot asks them what it always asked; once a
    label has been taken back the person is known to slip (`wary`), and the robot doubts more: a
    "yes" to a guess within WARY_MARGIN x D of unknown, and a label insisted on, once more
    (WARY_ASKS). The record outlives a place and a tour: it is what the robot knows of the person."""

    answers: int = 0
    taken_back: int = 0

    @property
    def wary(self) -> bool:
        """Whether the person has been seen to slip (the estimate of their slip rate is not 0)."""
        return self.taken_back > 0

    def guess_margin(self, margin: float | None) -> float | None:
        """The guess margin to doubt a "yes" with: `margin` (None: never), widened once wary."""
        return max(margin, WARY_MARGIN) if (margin and self.wary) else margin

    def asks(self) -> int:
        """How many times a doubted label is asked about at most (the person insisting): once,
        or WARY_ASKS once wary, until the person says "no" or has said "yes" that often."""
        return WARY_ASKS if self.wary else 1


def doubt_loop(label: Hashable, *, guess: bool, record: LabelRecord,
               doubt_of: Callable[[Hashable, float | None], "LabelDoubt | None"],
               ask: Callable[[Hashable, "LabelDoubt", bool], Hashable | None],
               guess_margin: float | None, rounds: int = NAME_ROUNDS,
               on_doubted: Callable[[Hashable, "LabelDoubt"], None] | None = None) -> Hashable:
    """The label-doubt policy (issue 32), the one loop the agent (`Agent._doubt`, a person asked
    through `dialogue.ask_doubt`) and the simulated person of `eval scenes --label-noise`
    (`FalliblePerson.label`) both run: the label to learn.

    `label` is what the person's scene answer gave; `guess`: it was a "yes" to the robot's own
    guess, doubted only when a near thing (within `record.guess_margin(guess_margin)` x D of
    unknown; None or 0: a "yes" stands); a name is doubted when it contradicts the clip.
    `doubt_of(label, margin)` is the model's verdict (`CBCLPR.doubt`: margin None for a name);
    `ask(label, why, guess)` asks the doubt question once: None when the person stands by the
    label ("yes", or "I don't know": told is told), else the name they give after their "no"
    (perhaps the same one). A doubted label is asked about `record.asks()` times at most (twice
    once wary); a "no" is a label taken back (`record.taken_back`), and the name then given is
    doubted as any name, `rounds` doubts (NAME_ROUNDS) a place in all, the guess's counted.
    `record.answers` counts each doubt question; `on_doubted(label, why)` is told each doubt
    before it is asked (the agent's "doubted" event)."""
    for _ in range(rounds):
        margin = record.guess_margin(guess_margin or None) if guess else None
        if guess and margin is None:
            return label
        why = doubt_of(label, margin)
        if why is None:
            return label
        if on_doubted is not None:
            on_doubted(label, why)
        told: Hashable | None = None
        for _ in range(record.asks()):
            record.answers += 1
            told = ask(label, why, guess)
            if told is not None:
                break
        if told is None:  # insisted on, every time asked
            return label
        record.taken_back += 1
        label, guess = told, False
    return label


@dataclass(frozen=True)
class LabelDoubt:
    """Why a told label is doubted: the clip lies `distance` from the class `label`'s nearest
    prototype, more than DOUBT_FACTOR x the clip's threshold D (`threshold`); `looks_like` is the
    known class the clip is within D of, if any (else None: it looks like none the robot knows)."""

    label: Hashable
    looks_like: Hashable | None
    distance: float
    threshold: float


class Corrections:
    """The corrections of `CBCLPR` (see the module docstring); the state is the model's."""

    classes_: list[Any]
    ledger_: list[dict[str, Any]]
    renames_: list[tuple[Hashable, Hashable]]
    _ledger_file: Path | None
    _ledger_size: int

    # ---------------------------------------------------------------- the ledger
    def ledger(self) -> list[dict[str, Any]]:
        """Every record of the model's history, on disk and not yet saved, in order."""
        if not hasattr(self, "ledger_"):
            return []
        on_disk = read_ledger(self._ledger_file, self._ledger_size) if self._ledger_file is not None else []
        return on_disk + self.ledger_

    def flush_ledger(self, file: Path) -> int:
        """Write to the ledger file `file` what it lacks (the records not yet saved; the whole
        history when the model's ledger was another file), appended and fsynced, a tail no saved
        model took in cut off first; the bytes the file then holds (the saved model's mark)."""
        same = self._ledger_file is not None and Path(self._ledger_file).resolve() == file.resolve()
        pending = self.ledger_ if same else self.ledger()
        size = append_ledger(file, self._ledger_size if same else 0, pending)
        self._ledger_file, self._ledger_size, self.ledger_ = file, size, []
        return size

    def attach_ledger(self, file: Path, size: int) -> None:
        """The ledger of a model read back: the first `size` bytes of `file` are what it took in."""
        self._ledger_file, self._ledger_size, self.ledger_ = file, size, []

    def places(self) -> list[tuple[str, Hashable]]:
        """The places of the corrected history, in order: (place id, label as corrected)."""
        records = self.ledger()
        names = renames(records, active(records))
        return [(r["place"], relabel(r["label"], names)) for _, r in effective(records)]

    def corrections(self) -> list[dict[str, Any]]:
        """The corrections made, each with its number `n` (for `undo`) and whether it `holds`."""
        records = self.ledger()
        held = active(records)
        return [dict(r, n=i, holds=h) for i, (r, h) in enumerate(zip(records, held)) if r["kind"] != "place"]

    # ---------------------------------------------------------------- corrections
    def forget(self, place: str, *, ref: str | None = None) -> int:
        """Withdraw every increment of the place id `place` learned so far (a wrong name there, or
        a place that should not have been learned); how many. The model is rebuilt without them."""
        n = sum(1 for p, _ in self.places() if p == place)
        if n == 0:
            known = ", ".join(sorted({p for p, _ in self.places()})[:10]) or "none"
            raise PerceptionError(f"no place {place!r} in the scene model's history (places: {known})")
        self._correct({"kind": "forget", "place": place}, ref)
        return n

    def rename(self, old: Hashable, new: Hashable, *, alias: bool = False, ref: str | None = None) -> None:
        """Count every place told `old` (before and after) as `new`: a new name for a class, or,
        when `new` is a class too, one class of two (their statistics merged as if always one)."""
        labels = {lab for _, lab in self.places()}
        if old not in labels:
            raise PerceptionError(f"the scene model has no class {old!r} (classes: {', '.join(map(str, sorted(labels, key=str)))})")
        if old == new:
            raise PerceptionError(f"{old!r} is already called {new!r}")
        if alias and new not in labels:
            raise PerceptionError(f"the scene model has no class {new!r} to make {old!r} another name of")
        self._correct({"kind": "rename", "old": old, "new": new, "alias": alias}, ref)

    def alias(self, a: Hashable, b: Hashable) -> None:
        """`a` and `b` are two names of one kind of room: class `a` joins class `b`."""
        self.rename(a, b, alias=True)

    def undo(self, n: int, *, ref: str | None = None) -> None:
        """Take back correction number `n` (see `corrections`; an undo can be undone too)."""
        records = self.ledger()
        if not (0 <= n < len(records)) or records[n]["kind"] == "place":
            raise PerceptionError(f"no correction number {n} in the scene model's history "
                                  f"(corrections: {[c['n'] for c in self.corrections()]})")
        if not active(records)[n]:
            ref = records[n].get("ref")  # the id the person knows it by, where it has one
            raise PerceptionError(f"correction {ref or n} is already undone")
        self._correct({"kind": "undo", "of": n}, ref)

    def _correct(self, record: dict[str, Any], ref: str | None) -> None:
        """Append a correction (`ref`: the id of the same correction in the norms) and rebuild."""
        self.ledger_.append(record if ref is None else dict(record, ref=ref))
        self.rebuild()

    def rebuild(self) -> None:
        """Recompute the learned state from the increments of the corrected history (no frame is
        needed), then train the softmax layer once on the rebuilt clusters' pseudo-exemplars."""
        records = self.ledger()
        self.renames_ = renames(records, active(records))
        full = self.covariance == "full"  # type: ignore[attr-defined]
        self._reset(keep=True)  # type: ignore[attr-defined]
        for _, r in effective(records):
            inc = Increment.from_record(r, self.zdim_, full)  # type: ignore[attr-defined]
            self._take(inc, relabel(inc.label, self.renames_))  # type: ignore[attr-defined]
        if self.classes_:
            X, y = self._replay()  # type: ignore[attr-defined]
            coef, icpt = init_linear(len(self.classes_), self.zdim_, self._rng)  # type: ignore[attr-defined]
            self.coef_, self.intercept_ = train_softmax(  # type: ignore[attr-defined]
                X, y, coef, icpt, lr=self.lr, momentum=self.momentum,  # type: ignore[attr-defined]
                weight_decay=self.weight_decay, epochs=self.epochs,  # type: ignore[attr-defined]
                batch_size=self.batch_size, rng=self._rng)  # type: ignore[attr-defined]

    def canonical(self, label: Hashable) -> Hashable:
        """The name a told label is learned under, the corrections of names applied (an alias
        or an old name gives the class it was joined to)."""
        return relabel(label, getattr(self, "renames_", []))

    # ---------------------------------------------------------------- doubt
    def doubt(self, X: Any, label: Hashable, *, factor: float = DOUBT_FACTOR,
              guess_margin: float | None = None) -> LabelDoubt | None:
        """Whether the told `label` contradicts strong visual evidence: its class (a known one)
        lies farther than `factor` x D from the clip. None when it does not, or when the class is
        new to the model (nothing to contradict).

        `guess_margin` m: `label` is the robot's own guess, which the person said "yes" to; it is
        doubted when the guess was a near thing, its class farther than (1 - m) x D from the clip
        (a guess is within D: the clip was nearly called new). At noise 0 such a doubt costs an
        honest person a question and changes nothing; a slip's "yes" to a wrong guess at a new
        category's first visit is otherwise never caught (docs/BENCHMARKS.md, issue 32)."""
        label = relabel(label, getattr(self, "renames_", []))
        if not getattr(self, "classes_", None) or label not in self.classes_:
            return None
        Z = self.transform(self._check(X))  # type: ignore[attr-defined]
        D = self.unknown_.for_clip(Z)  # type: ignore[attr-defined]
        d = self._class_distances(l2_normalize(Z.mean(axis=0)))  # type: ignore[attr-defined]
        k = self.classes_.index(label)
        if not d[k] > (factor if guess_margin is None else 1.0 - guess_margin) * D:
            return None
        j = int(np.argmin(d))
        return LabelDoubt(label, self.classes_[j] if j != k and d[j] < D else None, float(d[k]), float(D))
