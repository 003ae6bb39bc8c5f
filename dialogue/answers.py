"""Answer parsing: yes, no or "don't know" in their common forms, and asking until understood.

`parse_reply` maps a reply to YES, NO or UNKNOWN, or None when it is not understood. A reply is
understood when, lower-cased with punctuation removed, it is one of the phrases below, or starts
with one and the rest holds no phrase of another kind ("yes it is" is yes; "yes and no" is not
understood). The longest phrase wins, so "of course not" is no and "not sure" is unknown.

`ask_yes_no` asks again with a hint when a reply is not understood, up to `max_tries` times in all
(default 3); then, by default, it treats the answer as unknown (logged, no evidence) so that one
confused exchange does not end a tour; `on_exhausted="end"` raises SessionEnded instead.
"""

from __future__ import annotations

import enum
from typing import Literal

from normbot.errors import DialogueError, SessionEnded

from .channels import Channel, ask_via
from .labels import words
from .questions import ANSWER_OF, Topic
from .transcript import Transcript


class Reply(str, enum.Enum):
    """A parsed yes/no reply; `value` is what transcripts store."""

    YES = "yes"
    NO = "no"
    UNKNOWN = "unknown"

    @property
    def answer(self) -> bool | None:
        """True, False, or None for "don't know" (as `NormKB.add_answer` takes it)."""
        return ANSWER_OF[self.value]


YES_PHRASES = frozenset(
    "y yes yeah yea yep yup ya sure ok okay k correct right definitely absolutely certainly "
    "indeed affirmative true exactly".split()
) | {
    "of course", "you are right", "youre right", "thats right", "that is right", "thats correct",
    "that is correct", "it is", "for sure", "sure thing", "you bet", "yes you can", "go ahead",
    "yes you are", "yes you do", "yes it is", "i think so", "i guess so", "uh huh", "why not",
    "yes please", "no problem", "not a problem", "no problem at all", "sure no problem", "no worries",
}
NO_PHRASES = frozenset("n no nope nah nay never negative false wrong incorrect not".split()) | {
    "not really", "no way", "definitely not", "absolutely not", "certainly not", "of course not",
    "not at all", "no it is not", "no it isnt", "it is not", "it isnt", "no you cant",
    "you cant", "you may not", "no you are not", "no youre not", "thats wrong", "that is wrong",
    "by no means", "i dont think so", "not allowed", "please dont", "dont",
}
UNKNOWN_PHRASES = frozenset("dunno idk skip pass unsure maybe unknown".split()) | {
    "i dont know", "dont know", "i do not know", "do not know", "not sure", "im not sure",
    "i am not sure", "no idea", "i have no idea", "no clue", "i cant say", "cant say",
    "it depends", "depends", "skip it", "next", "next question", "i dont care", "no comment",
    "never mind", "nevermind",
}
_PHRASES: list[tuple[tuple[str, ...], Reply]] = sorted(
    (
        (tuple(p.split()), kind)
        for kind, group in ((Reply.YES, YES_PHRASES), (Reply.NO, NO_PHRASES), (Reply.UNKNOWN, UNKNOWN_PHRASES))
        for p in group
    ),
    key=lambda item: (-len(item[0]), item[0]),
)

HINT = "Please answer yes, no, or I don't know."


def _match_prefix(words: list[str]) -> tuple[int, Reply] | None:
    for phrase, kind in _PHRASES:  # longest first
        if tuple(words[: len(phrase)]) == phrase:
            return len(phrase), kind
    return None


def parse_reply(text: str) -> Reply | None:
    """YES, NO or UNKNOWN for a reply in a common form, None when it is not understood."""
    if not isinstance(text, str):
        raise DialogueError(f"a reply must be text, got {type(text).__name__}")
    stripped = text.strip()
    if stripped and set(stripped) <= {"?"}:
        return Reply.UNKNOWN
    parts = words(stripped)  # letters of any script are letters: "Küche" is not "k" + "che"
    if not parts:
        return None
    head = _match_prefix(parts)
    if head is None:
        return None
    length, kind = head
    rest = parts[length:]
    start = 0
    while start < len(rest):  # the remainder must not say something else ("yes and no")
        other = _match_prefix(rest[start:])
        if other is None:
            start += 1
            continue
        if other[1] is not kind:
            return None
        start += other[0]
    return kind


def ask_yes_no(
    channel: Channel,
    text: str,
    *,
    about: Topic | None = None,
    transcript: Transcript | None = None,
    location: str | None = None,
    max_tries: int = 3,
    on_exhausted: Literal["unknown", "end"] = "unknown",
) -> Reply:
    """Ask `text` until the reply is understood, at most `max_tries` times; record every turn.

    Re-asks carry the hint ("Please answer yes, no, or I don't know."). When no reply was
    understood: UNKNOWN (on_exhausted="unknown") or SessionEnded (on_exhausted="end"). End of
    input and Ctrl-C raise SessionEnded (see `channels.ask_via`).
    """
    if max_tries < 1:
        raise DialogueError(f"max_tries must be at least 1, got {max_tries}")
    prompt = text
    for attempt in range(1, max_tries + 1):
        if transcript is not None:
            transcript.robot(prompt, about=about, location=location)
        reply_text = ask_via(channel, prompt, about)
        reply = parse_reply(reply_text)
        last = attempt == max_tries
        if reply is not None or last:
            used = reply if reply is not None else Reply.UNKNOWN
            if transcript is not None:
                transcript.human(
                    reply_text, about=about, location=location, answer=used.value,
                    understood=reply is not None,
                )
            if reply is None and on_exhausted == "end":
                raise SessionEnded(f"no understandable answer to {text!r} after {max_tries} tries")
            return used
        if transcript is not None:
            transcript.human(reply_text, about=about, location=location, answer=None, understood=False)
        prompt = f"{HINT} {text}"
    raise AssertionError("unreachable")  # pragma: no cover
