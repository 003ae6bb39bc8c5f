"""What the robot asks: norm questions and the scene turn, phrased naturally.

A `Question` names one norm, (context, action, operator); its `text` is what the robot says. The
scene turn is described by a `SceneTurn` (which step, which label), so that a channel that can
answer by itself (the oracle) knows what is being asked without parsing the words.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal, Union

from knowledge.deontic import OPERATORS  # permitted, obligatory, forbidden: the knowledge base's own
from knowledge.rows import ANSWERS
from normbot.errors import DialogueError

#: A stored reply ("yes", "no", "unknown": a `Reply`'s value) -> the answer NormKB takes (the
#: knowledge base's own mapping, knowledge/rows.py).
ANSWER_OF: dict[str, bool | None] = ANSWERS

#: How each of the six Pepper actions reads after "Am I allowed to ...".
ACTION_PHRASES: dict[str, str] = {
    "talkLoudly": "talk loudly",
    "talkQuietly": "talk quietly",
    "beQuiet": "stay quiet",
    "listen": "listen to what people say",
    "watch": "watch what is going on",
    "walk": "walk around",
}

#: Question templates per operator; {verb} is the action phrase.
OPERATOR_TEMPLATES: dict[str, str] = {
    "P": "Am I allowed to {verb} here?",
    "O": "Do I have to {verb} here?",
    "F": "Is it forbidden to {verb} here?",
}

_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])")


def action_phrase(action: str) -> str:
    """The words for `action`: the table above, else camelCase / snake_case split into words.

    >>> action_phrase("openDoor")
    'open door'
    """
    if action in ACTION_PHRASES:
        return ACTION_PHRASES[action]
    words = _CAMEL.sub(" ", action).replace("_", " ").replace("-", " ")
    phrase = " ".join(words.lower().split())
    if not phrase:
        raise DialogueError(f"action {action!r} has no words to phrase a question with")
    return phrase


@dataclass(frozen=True)
class Question:
    """One yes/no question about one norm: is `action` `operator` in `context`?"""

    context: str
    action: str
    operator: str = "P"

    def __post_init__(self) -> None:
        if self.operator not in OPERATORS:
            raise DialogueError(
                f"question about {self.action!r} in {self.context!r}: operator {self.operator!r} "
                f"is not one of {', '.join(OPERATORS)}"
            )
        if not self.context or not self.action:
            raise DialogueError(f"a question needs a context and an action, got {self!r}")

    @property
    def text(self) -> str:
        """The question as the robot says it."""
        return OPERATOR_TEMPLATES[self.operator].format(verb=action_phrase(self.action))

    @property
    def norm(self) -> tuple[str, str, str]:
        """(context, action, operator): the key of the norm this question asks about."""
        return (self.context, self.action, self.operator)

    def as_dict(self) -> dict[str, str]:
        """Plain dict, for transcripts."""
        return {"context": self.context, "action": self.action, "operator": self.operator}


SceneStep = Literal["confirm", "name", "read_back", "did_you_mean", "doubt"]


@dataclass(frozen=True)
class SceneTurn:
    """One question of the scene turn.

    step: "confirm" (is the prediction `label` right?), "name" (what is this place called?),
    "read_back" (so this is `label`, right?), "did_you_mean" (did you mean the known `label`?),
    "doubt" (is it really `label`? asked once when the name contradicts what the robot sees).
    """

    step: SceneStep
    label: str | None = None

    def __post_init__(self) -> None:
        if self.step not in ("confirm", "name", "read_back", "did_you_mean", "doubt"):
            raise DialogueError(f"unknown scene-turn step {self.step!r}")
        if (self.step == "name") != (self.label is None):
            raise DialogueError(f"scene-turn step {self.step!r} with label {self.label!r}")


#: What a channel may be told about the question it is asked (None: free talk).
Topic = Union[Question, SceneTurn]


def spoken_label(label: str) -> str:
    """A canonical label as words: "dining_room" -> "dining room"."""
    return label.replace("_", " ")


def with_article(label: str) -> str:
    """ "an office", "a kitchen": the label spoken with its indefinite article."""
    words = spoken_label(label)
    return ("an " if words[:1].lower() in "aeiou" and words else "a ") + words


def confirm_text(prediction: str) -> str:
    """ "I think this is a kitchen. Am I right?" """
    return f"I think this is {with_article(prediction)}. Am I right?"


NAME_AFTER_NO = "What is this place called?"
NAME_UNKNOWN = "I don't know this place. What is it called?"


def read_back_text(label: str) -> str:
    """ "So this is a kitchen, right?" """
    return f"So this is {with_article(label)}, right?"


def did_you_mean_text(known: str) -> str:
    """ "Did you mean bathroom?" """
    return f"Did you mean {spoken_label(known)}?"
