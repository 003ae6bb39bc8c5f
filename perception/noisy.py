"""A person who is sometimes wrong about a place's name, for `eval scenes --label-noise P` (issue 32).

At each place the simulated person answers the robot's scene questions as the agent asks them
(dialogue/session.py's `confirm_scene`): to "I think this is a kitchen. Am I right?" and to "What
is this place?". Each answer is wrong with probability P, independently (`seed`): a wrong "yes" to
a wrong guess, a "no" to a right one, or a wrong name, drawn from the other classes the robot
knows (the mistakes a person makes: the name of another room of the house). With `doubt`, a name
that contradicts what the robot sees (`CBCLPR.doubt`) is asked about once more ("This looks like
the bathroom I know. Is it really the kitchen?"), an answer as fallible as the others; a "no"
asks for the name once more, and that name is doubted as any name. With a `record`
(perception.corrections.LabelRecord, the robot's record of the person), a person who has taken
a label back is doubted more, as the agent does: the doubt is the agent's own loop
(perception.corrections.doubt_loop), this person only answering its questions. `Tally` counts
the extra questions and the wrong labels caught; `last` says how the last place's label came
about, and `revisit_losses` puts each revisit an honest run got right and a fallible one wrong
down to its first visit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Hashable

import numpy as np

from . import corrections
from .corrections import NAME_ROUNDS, LabelRecord
from .looking import UNKNOWN


@dataclass
class Tally:
    """What the labelling cost and caught over a run."""

    places: int = 0
    extra_questions: int = 0  # doubt questions and the names asked after a "no" to one
    doubts: int = 0
    doubts_of_right_labels: int = 0  # an honest person's time spent (false alarms)
    wrong_labels: int = 0  # labels wrong as first given
    caught_by_doubt: int = 0  # of those, set right by the doubt question
    wrong_learned: int = 0  # labels still wrong, merged into a class at once
    wrong_kept_aside: int = 0  # labels still wrong, kept aside by the gate (item 3)
    right_kept_aside: int = 0  # right labels kept aside (the gate's cost)
    guesses: int = 0  # places the robot guessed a known class at (with a guess margin)
    guesses_wrong: int = 0  # of those, the guess wrong
    near_guesses: int = 0  # guesses within the margin of unknown, whatever the person said
    near_guesses_wrong: int = 0  # of those, the guess wrong: what a doubted "yes" risks

    def figures(self) -> dict[str, Any]:
        n = max(self.places, 1)
        wrong = max(self.wrong_labels, 1)
        return {
            "places": self.places, "extra_questions": self.extra_questions,
            "extra_questions_per_place": self.extra_questions / n, "doubts": self.doubts,
            "doubts_of_right_labels": self.doubts_of_right_labels, "wrong_labels": self.wrong_labels,
            "caught_by_doubt": self.caught_by_doubt, "wrong_kept_aside": self.wrong_kept_aside,
            "wrong_learned": self.wrong_learned, "right_kept_aside": self.right_kept_aside,
            "caught_fraction": (self.caught_by_doubt + self.wrong_kept_aside) / wrong if self.wrong_labels else None,
            "guesses": self.guesses, "guesses_wrong": self.guesses_wrong, "near_guesses": self.near_guesses,
            "near_guesses_wrong": self.near_guesses_wrong,
        }


@dataclass
class FalliblePerson:
    """The person of the module docstring: each answer wrong with probability `p`."""

    p: float
    seed: int = 0
    doubt: bool = False
    doubt_factor: float | None = None  # None: CBCLPR.doubt's default (perception/corrections.py)
    doubt_rounds: int = NAME_ROUNDS  # names doubted per place at most (a name given after a "no" is one more)
    guess_margin: float | None = None  # with `doubt`, a "yes" to a near-thing guess is doubted too (CBCLPR.doubt)
    # with `doubt`: the robot's record of this person (LabelRecord), kept over every place and tour of
    # a run; once the person has taken a label back, the robot doubts more. None: never wary
    record: LabelRecord | None = None
    tally: Tally = field(default_factory=Tally)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng([abs(int(self.seed)), 32])
        self.last: dict[str, Any] = {}  # how the last place's label came about (`eval scenes` trace)

    def _slips(self) -> bool:
        return bool(self.p > 0 and self._rng.random() < self.p)

    def _name(self, truth: Hashable, known: list[Hashable], exclude: tuple[Hashable, ...] = ()) -> Hashable:
        """The name the person gives: the truth, or (a slip) another known class."""
        others = [k for k in known if k != truth and k not in exclude]
        if others and self._slips():
            return others[int(self._rng.integers(len(others)))]
        return truth

    def label(self, model: Any, X: np.ndarray, prediction: Hashable, truth: Hashable, key: tuple[int, ...] = ()) -> Hashable:
        """The label the robot learns the place under, after its scene questions. `key` (the
        tour and place) seeds this place's slips: runs that differ in what the robot asks meet
        the same slips at the same place."""
        if key:
            self._rng = np.random.default_rng([abs(int(self.seed)), 32, *key])
        record = self.record if self.record is not None else LabelRecord()  # None: a record never kept
        wary = record.wary
        known = list(getattr(model, "classes_", []))
        self.tally.places += 1
        named = True
        near = False
        margin = record.guess_margin(self.guess_margin)
        if prediction != UNKNOWN and self.doubt and margin:
            near = model.doubt(X, prediction, guess_margin=margin) is not None
            self.tally.guesses += 1
            self.tally.guesses_wrong += prediction != truth
            self.tally.near_guesses += near
            self.tally.near_guesses_wrong += near and prediction != truth
        record.answers += 1
        if prediction != UNKNOWN:  # "I think this is a P. Am I right?"
            yes = (prediction == truth) != self._slips()
            if yes:
                label, named = prediction, False
            else:
                label = self._name(truth, known, exclude=(prediction,))
        else:  # "What is this place?"
            label = self._name(truth, known)
        wrong_first = label != truth
        self.tally.wrong_labels += wrong_first
        # the first answer: "yes" / "no" to the guess (then a name), or a name for an unknown place
        self.last = {"answer": "name" if prediction == UNKNOWN else ("yes" if not named else "no"),
                     "first": label, "near": near, "doubts": [], "wary": wary}
        rounds = self.doubt_rounds if self.doubt and model.is_fitted else 0
        refused: list[Hashable] = []  # the labels the person said "no" to here

        def doubt_of(told: Hashable, m: float | None) -> Any:
            if m is not None:  # the robot's own guess (its near-thing check, as measured above)
                return model.doubt(X, told, guess_margin=m)
            return model.doubt(X, told) if self.doubt_factor is None else model.doubt(X, told, factor=self.doubt_factor)

        def ask(told: Hashable, why: Any, guess: bool) -> Hashable | None:
            # "This looks like the X I know. Is it really the L?" (once wary, asked once more)
            self.tally.doubts += 1
            self.tally.extra_questions += 1
            self.tally.doubts_of_right_labels += told == truth
            really = (told == truth) != self._slips()
            self.last["doubts"].append(("guess" if guess else "name", told, really))
            if really:
                return None
            # "Then what is this place?" (a name, doubted as any name)
            self.tally.extra_questions += 1
            refused.append(told)
            return self._name(truth, known, exclude=tuple(refused))

        # the one doubt policy, the agent's too (perception.corrections.doubt_loop)
        label = corrections.doubt_loop(label, guess=not named, record=record, doubt_of=doubt_of, ask=ask,
                                       guess_margin=self.guess_margin, rounds=rounds)
        if wrong_first and label == truth:
            self.tally.caught_by_doubt += 1
        self.last["final"] = label
        return label

    def learned(self, label: Hashable, truth: Hashable, aside: bool) -> None:
        """Count how the model took the place's final label (merged at once or kept aside)."""
        if label != truth:
            if aside:
                self.tally.wrong_kept_aside += 1
            else:
                self.tally.wrong_learned += 1
        elif aside:
            self.tally.right_kept_aside += 1


def _path(place: dict[str, Any]) -> str:
    """How a place's label came to be wrong (its trace of `FalliblePerson.last`)."""
    doubts = place.get("doubts", [])
    if place["answer"] == "yes":
        start = "a slip's yes to a wrong guess"
    else:
        start = "a wrong name" + (" after a no to the guess" if place["answer"] == "no" else " (place said unknown)")
    if not doubts:
        return start + ", not doubted"
    if all(really for _, _, really in doubts):
        return start + ", doubted, the person insisted"
    return start + ", taken back, then a wrong name again"


def revisit_losses(clean: list[dict[str, Any]], noisy: list[dict[str, Any]]) -> dict[str, int]:
    """Why revisits right with an honest person are wrong with a fallible one (and the reverse):
    the two traces (`EvalConfig.trace`) of the same tours, same seed, are paired place by place and
    each changed revisit is put down to how its category's first visit was labelled. Keys:
    "lost: ..." / "gained: ..."; values: revisits."""
    honest = {(p["tour"], p["place"]): p for p in clean}
    first = {(p["tour"], p["category"]): p for p in noisy if not p["revisit"]}
    out: dict[str, int] = {}
    for p in noisy:
        q = honest.get((p["tour"], p["place"]))
        if not p["revisit"] or q is None or q["right"] == p["right"]:
            continue
        f = first[(p["tour"], p["category"])]
        if f["final"] != f["category"]:
            why = "first visit " + ("kept aside" if f["aside"] else "learned") + " wrong: " + _path(f)
        elif f["aside"]:
            why = "first visit right but kept aside"
        else:
            why = "first visit right: other places' wrong labels"
        key = ("gained: " if p["right"] else "lost: ") + why
        out[key] = out.get(key, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))
