"""Answer parsing: yes, no or "don't know" in their common forms, and asking until understood.

`parse_reply` maps a reply to YES, NO or UNKNOWN, or None when it is not understood. A reply is
understood when, lower-cased with punctuation removed, it is one of the phrases below, or starts
with one and the rest holds no phrase of another kind ("yes it is" is yes; "yes and no" is not
understood). The longest phrase wins, so "of course not" is no and "not sure" is unknown. A
phrase about permission ("not allowed", "go ahead") is read against the question it answers:
yes to "Is it forbidden to ...?" for "not allowed" (ALLOWED_PHRASES). One pass over the words
(the phrases are indexed by their first word); a reply of more than MAX_WORDS words is none.

`ask_yes_no` asks again with a hint when a reply is not understood, up to `max_tries` times in all
(default 3); then, by default, it treats the answer as unknown (logged, no evidence) so that one
confused exchange does not end a tour; `on_exhausted="end"` raises SessionEnded instead.
"""

from __future__ import annotations

import enum
from typing import Any, Literal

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
    "that is correct", "it is", "for sure", "sure thing", "you bet",
    "yes you are", "yes you do", "yes it is", "i think so", "i guess so", "uh huh",
    "yes please",
}
NO_PHRASES = frozenset("n no nope nah nay never negative false wrong incorrect not".split()) | {
    "not really", "no way", "definitely not", "absolutely not", "certainly not", "of course not",
    "not at all", "no it is not", "no it isnt", "it is not", "it isnt",
    "no you are not", "no youre not", "thats wrong", "that is wrong",
    "by no means", "i dont think so",
}
#: Replies that say whether the action is *allowed*, not whether what was asked holds: "not
#: allowed" to "Is it forbidden to talk loudly here?" means yes, it is forbidden (found in
#: review: it was taken as "no", not forbidden, so permitted). To a question about permission
#: (P, or a scene turn) they are yes and no; to one about a prohibition (F) the other way round;
#: to one about an obligation (O) "go ahead" says nothing of having to, and is not understood,
#: while "you can't" says it is forbidden, so not obligatory: no.
#: ("Yes, you can" is "yes" and "you can": to a question about a prohibition, not understood.)
ALLOWED_PHRASES = frozenset({
    "you can", "go ahead", "why not", "no problem", "not a problem", "no problem at all", "no worries",
    "you may", "feel free",
})
NOT_ALLOWED_PHRASES = frozenset({
    "not allowed", "you cant", "you may not", "please dont", "dont", "you cannot", "you must not", "you mustnt",
})
UNKNOWN_PHRASES = frozenset("dunno idk skip pass unsure maybe unknown".split()) | {
    "i dont know", "dont know", "i do not know", "do not know", "not sure", "im not sure",
    "i am not sure", "no idea", "i have no idea", "no clue", "i cant say", "cant say",
    "it depends", "depends", "skip it", "next", "next question", "i dont care", "no comment",
    "never mind", "nevermind", "n a", "na", "not applicable", "does not apply", "doesnt apply",
}
#: Words that begin a phrase of no answer: "no one cares", "nobody minds" say neither yes nor no
#: to what was asked, and a reply that holds one is not understood (found in review: "no one
#: cares" was "no").
NOT_AN_ANSWER_PHRASES = frozenset({"no one", "nobody", "no matter", "no difference"})

#: The phrases by their first word, longest first: a reply is read in one pass over its words.
_ALLOWED, _NOT_ALLOWED, _NOT_AN_ANSWER = "allowed", "not allowed", "not an answer"
_BY_FIRST: dict[str, list[tuple[tuple[str, ...], Any]]] = {}
for _kind, _group in ((Reply.YES, YES_PHRASES), (Reply.NO, NO_PHRASES), (Reply.UNKNOWN, UNKNOWN_PHRASES),
                      (_ALLOWED, ALLOWED_PHRASES), (_NOT_ALLOWED, NOT_ALLOWED_PHRASES),
                      (_NOT_AN_ANSWER, NOT_AN_ANSWER_PHRASES)):
    for _p in _group:
        _words = tuple(_p.split())
        _BY_FIRST.setdefault(_words[0], []).append((_words, _kind))
for _list in _BY_FIRST.values():
    _list.sort(key=lambda item: (-len(item[0]), item[0]))

HINT = "Please answer yes, no, or I don't know."
#: A reply of more words than this is not read as an answer (a paste, not a reply).
MAX_WORDS = 60


def _match_at(words: list[str], i: int) -> tuple[int, Any] | None:
    """The longest phrase that starts at word `i`, (its length, its kind), or None."""
    for phrase, kind in _BY_FIRST.get(words[i], ()):
        if tuple(words[i:i + len(phrase)]) == phrase:
            return len(phrase), kind
    return None


def _as_answer(kind: Any, operator: str | None) -> Reply | None:
    """A phrase's kind as the answer to a question about `operator` (None: a scene turn or a
    free question, read as about permission); None: no answer to that question."""
    if isinstance(kind, Reply):
        return kind
    if kind == _ALLOWED:
        return {"F": Reply.NO, "O": None}.get(operator or "P", Reply.YES)
    if kind == _NOT_ALLOWED:
        return {"F": Reply.YES}.get(operator or "P", Reply.NO)
    return None  # a phrase of no answer


def parse_reply(text: str, about: Topic | None = None) -> Reply | None:
    """YES, NO or UNKNOWN for a reply in a common form, None when it is not understood; `about`:
    the question (a `Question`'s operator turns "not allowed" into yes to "Is it forbidden ...?",
    see ALLOWED_PHRASES)."""
    if not isinstance(text, str):
        raise DialogueError(f"a reply must be text, got {type(text).__name__}")
    stripped = text.strip()
    if stripped and set(stripped) <= {"?"}:
        return Reply.UNKNOWN
    parts = words(stripped)  # letters of any script are letters: "Küche" is not "k" + "che"
    if not parts or len(parts) > MAX_WORDS:
        return None
    operator = getattr(about, "operator", None)
    head = _match_at(parts, 0)
    if head is None:
        return None
    answer = _as_answer(head[1], operator)
    if answer is None:
        return None
    i = head[0]
    while i < len(parts):  # the remainder must not say something else ("yes and no")
        other = _match_at(parts, i)
        if other is None:
            i += 1
            continue
        if _as_answer(other[1], operator) is not answer:
            return None
        i += other[0]
    return answer


def is_an_answer(text: str) -> bool:
    """Whether the whole of `text` is one yes / no / don't-know phrase ("no", "not sure", "of
    course"), not a name that begins with one ("No-smoking room", "Next room", "K room"): what
    a place's name may not be (found in review: those names could never be given)."""
    stripped = text.strip()
    if stripped and set(stripped) <= {"?"}:
        return True
    parts = words(stripped)
    if not parts:
        return False
    head = _match_at(parts, 0)
    return head is not None and head[0] == len(parts)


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
        reply = parse_reply(reply_text, about)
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
