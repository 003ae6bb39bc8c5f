"""The dialogue at one location, as the agent's loop calls it: confirm the scene, then ask norms.

`confirm_scene` returns the confirmed canonical label; `ask_norms` asks up to `budget` questions
chosen one at a time by a policy and adds each answer to the knowledge base as soon as it is
given, so when the human leaves (SessionEnded) everything answered so far is already in the KB
and the caller only has to save it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable, Protocol, Sequence, runtime_checkable

from normbot.errors import DialogueError, SessionEnded

from .answers import Reply, ask_yes_no, is_an_answer
from .channels import Channel, ask_via
from .labels import doubt_text, find_near_duplicate, normalise_label
from .policies import QuestionPolicy
from .questions import (
    NAME_AFTER_NO,
    NAME_UNKNOWN,
    Question,
    SceneTurn,
    Topic,
    confirm_text,
    did_you_mean_text,
    read_back_text,
)
from .transcript import Transcript

if TYPE_CHECKING:  # pragma: no cover
    from knowledge import NormKB

NAME_HINT = "Please tell me the name of this place, for example: kitchen."


def _ask_label(channel: Channel, text: str, *, transcript: Transcript | None, location: str | None,
               max_tries: int) -> str:
    """Ask for a place's name until a usable label comes back; canonical form.

    Empty replies, punctuation and yes/no/don't-know replies are not names: asked again with a hint.
    """
    prompt = text
    about = SceneTurn("name")
    for _ in range(max_tries):
        if transcript is not None:
            transcript.robot(prompt, about=about, location=location)
        reply = ask_via(channel, prompt, about)
        label: str | None = None
        if not is_an_answer(reply):  # "yes", "no", "I don't know" are not names; "No-smoking room" is one
            try:
                label = normalise_label(reply)
            except DialogueError:
                label = None
        if transcript is not None:
            transcript.human(reply, about=about, location=location, label=label)
        if label is not None:
            _durable(channel, transcript)  # the name is on disk when it is given, not at its confirmation
            return label
        prompt = f"{NAME_HINT} {text}"
    _gave_up(transcript)
    raise SessionEnded(f"no usable place name after {max_tries} tries")


def confirm_scene(
    channel: Channel,
    prediction: str | None,
    known_labels: Iterable[str],
    *,
    transcript: Transcript | None = None,
    location: str | None = None,
    max_tries: int = 3,
) -> str:
    """Agree on the scene's label with the human; return it in canonical form.

    prediction: the scene model's label, or None for an unknown scene. For a prediction the robot
    asks "I think this is a kitchen. Am I right?"; yes ends the turn. Otherwise (no, don't know,
    or an unknown scene) it asks for the name, reads it back ("So this is a kitchen, right?"),
    and, for a new label close to a known one, first asks "Did you mean bathroom?". A "no" to the
    read-back asks for the name again, `max_tries` rounds in all; then SessionEnded.
    """
    return confirm_scene_answer(channel, prediction, known_labels, transcript=transcript, location=location,
                                max_tries=max_tries)[0]


def confirm_scene_answer(
    channel: Channel,
    prediction: str | None,
    known_labels: Iterable[str],
    *,
    transcript: Transcript | None = None,
    location: str | None = None,
    max_tries: int = 3,
) -> tuple[str, bool]:
    """`confirm_scene`, and whether the label is a "yes" to the prediction (not a name, even one
    equal to the prediction given after a "no"): the doubt policy doubts a "yes" to its own guess
    otherwise than a name (perception.corrections.doubt_loop)."""
    known = [normalise_label(k) for k in known_labels]
    if prediction is not None:
        predicted = normalise_label(prediction)
        reply = ask_yes_no(channel, confirm_text(predicted), about=SceneTurn("confirm", predicted),
                           transcript=transcript, location=location, max_tries=max_tries)
        if reply is Reply.YES:
            _confirmed(transcript, predicted, channel)
            return predicted, True
        _durable(channel, transcript)  # the "no" is on disk before the robot asks for the name
        first = NAME_AFTER_NO
    else:
        first = NAME_UNKNOWN
    return _name(channel, first, known, transcript=transcript, location=location, max_tries=max_tries), False


def ask_doubt(
    channel: Channel,
    label: str,
    looks_like: str | None,
    known_labels: Iterable[str],
    *,
    transcript: Transcript | None = None,
    location: str | None = None,
    max_tries: int = 3,
    guess: bool = False,
) -> str | None:
    """Ask once more about a label that contradicts what the robot sees (`doubt_text`; `guess`: a
    "yes" to the robot's own near-thing guess): None when the person stands by `label` ("yes", or
    "I don't know": the person's word stands), else the name they give after their "no" (asked,
    read back and "did you mean", as after a "no" to a guess), which may be `label` again: a label
    taken back all the same. One question, two or more when the person takes the label back; the
    policy around it (how often, which labels) is perception.corrections.doubt_loop's."""
    reply = ask_yes_no(channel, doubt_text(label, looks_like, guess=guess), about=SceneTurn("doubt", label),
                       transcript=transcript, location=location, max_tries=max_tries)
    if reply is not Reply.NO:
        _confirmed(transcript, label, channel)  # on disk before the page is told "recorded"
        return None
    _durable(channel, transcript)
    known = [normalise_label(k) for k in known_labels]
    return _name(channel, NAME_AFTER_NO, known, transcript=transcript, location=location, max_tries=max_tries)


def _name(channel: Channel, first: str, known: list[str], *, transcript: Transcript | None,
          location: str | None, max_tries: int) -> str:
    """Ask for the place's name (then "did you mean", read back) until one is confirmed."""
    question = first
    for _ in range(max_tries):
        label = _ask_label(channel, question, transcript=transcript, location=location, max_tries=max_tries)
        question = NAME_AFTER_NO
        near = find_near_duplicate(label, known)
        if near is not None:
            reply = ask_yes_no(channel, did_you_mean_text(near), about=SceneTurn("did_you_mean", near),
                               transcript=transcript, location=location, max_tries=max_tries)
            if reply is Reply.YES:
                _confirmed(transcript, near, channel)
                return near
            _durable(channel, transcript)
        reply = ask_yes_no(channel, read_back_text(label), about=SceneTurn("read_back", label),
                           transcript=transcript, location=location, max_tries=max_tries)
        if reply is Reply.YES:
            _confirmed(transcript, label, channel)
            return label
        _durable(channel, transcript)
    _gave_up(transcript)
    raise SessionEnded(f"the place's name was not confirmed after {max_tries} rounds")


def _gave_up(transcript: Transcript | None) -> None:
    """Mark the naming's last answer as the one the robot gave up on: a resumed session asks
    for the place's name afresh instead of replaying the naming (`naming_so_far`), which would
    give up again at once, every run (found in review, round 46)."""
    if transcript is not None and transcript.turns:
        transcript.annotate_last(gave_up=True)
        transcript.sync()


def _confirmed(transcript: Transcript | None, label: str, channel: Channel | None = None) -> None:
    if transcript is not None:
        transcript.annotate_last(label=label, confirmed=True)
        if channel is not None:
            _durable(channel, transcript)


def _durable(channel: Channel, transcript: Transcript | None) -> None:
    """fsync the transcript's last turn; where it is now on disk, tell a channel that records
    answers (the page then gets "recorded" for that reply, and only then). Every answer of a
    place's naming is, before the robot asks its next question: a resumed session replays them
    (`Replaying`)."""
    if transcript is not None and transcript.sync() and isinstance(channel, RecordsAnswers):
        channel.recorded()


@runtime_checkable
class RecordsAnswers(Protocol):
    """A channel that tells its human when an answer is on disk (the web page's 200 waits for it)."""

    def recorded(self) -> None:
        """The last answer taken is recorded."""


class Replaying:
    """A channel that gives back the replies a stopped session had taken in a place's unfinished
    naming (`transcript.naming_so_far`: its guess answered "no", a name, a read-back), in order,
    while the robot asks the very questions it asked then; from the first question that differs
    (or once they are used up) it asks the person, through `inner`. So a session killed after a
    "no" to its guess asks for the name, not about the guess again (durable before
    acknowledged). A replayed turn goes into the transcript again, marked `"replayed": true`."""

    def __init__(self, inner: Channel, taken: Sequence[tuple[str, str]], transcript: Transcript | None = None) -> None:
        self.inner, self.transcript = inner, transcript
        self.taken = list(taken)
        self.replayed = 0  # the replies given back
        self._live = False  # the last reply was the person's, not a replayed one

    def say(self, text: str) -> None:
        self.inner.say(text)

    def ask(self, text: str) -> str:
        return self.ask_about(text, None)

    def ask_about(self, text: str, about: Topic | None) -> str:
        if self.taken and self.taken[0][0] == text:
            reply = self.taken.pop(0)[1]
            self.replayed += 1
            self._live = False
            if self.transcript is not None:
                self.transcript.replaying()
            return reply
        self.taken.clear()  # the dialogue went another way: the person answers from here on
        self._live = True
        return ask_via(self.inner, text, about)

    def recorded(self) -> None:
        if self._live and isinstance(self.inner, RecordsAnswers):
            self.inner.recorded()


def ask_norms(
    channel: Channel,
    kb: "NormKB",
    context: str,
    policy: QuestionPolicy,
    *,
    budget: int = 3,
    planned: Sequence[str] = (),
    location: str | None = None,
    source: str = "human",
    reliability: float | None = None,
    transcript: Transcript | None = None,
    max_tries: int = 3,
) -> list[tuple[Question, bool | None]]:
    """Ask up to `budget` norm questions about `context`, updating `kb` after each answer.

    Each question is picked by `policy` after the previous answer is in the KB. Returns the
    (question, answer) pairs, answer None for "don't know" (logged in the KB, no evidence).
    SessionEnded propagates; the answers before it are already in `kb`. At the end (or on the
    way out) the KB is refit: each answer was weighed with the sources' reliabilities held from
    before the location, and now they are re-estimated from all the answers (`NormKB.refit`).
    """
    if budget < 0:
        raise DialogueError(f"budget must be >= 0, got {budget}")
    try:
        return _ask(channel, kb, context, policy, budget=budget, planned=planned, location=location, source=source,
                    reliability=reliability, transcript=transcript, max_tries=max_tries)
    finally:
        kb.refit()  # the location's answers re-weigh every source (adaptive rule; a no-op under the others)


def _ask(channel: Channel, kb: "NormKB", context: str, policy: QuestionPolicy, *, budget: int,
         planned: Sequence[str], location: str | None, source: str, reliability: float | None,
         transcript: Transcript | None, max_tries: int) -> list[tuple[Question, bool | None]]:
    asked: list[Question] = []
    out: list[tuple[Question, bool | None]] = []
    recorded = channel.recorded if isinstance(channel, RecordsAnswers) else None
    for _ in range(budget):
        question = policy.next_question(kb, context, asked=asked, planned=planned)
        if question is None:
            break
        if question.context != context:
            raise DialogueError(f"policy {policy.name!r} asked about {question.context!r}, not {context!r}")
        if question in asked:
            raise DialogueError(f"policy {policy.name!r} repeated {question} at one location")
        asked.append(question)
        reply = ask_yes_no(channel, question.text, about=question, transcript=transcript,
                           location=location, max_tries=max_tries)
        evidence = kb.add_answer(context, question.action, question.operator, reply.answer,
                                 location=location, source=source, reliability=reliability)
        if transcript is not None:
            transcript.annotate_last(source=source, evidence_id=getattr(evidence, "id", None),
                                     evidence_time=getattr(evidence, "time", None), reliability=reliability)
        if recorded is not None:  # in the KB (and its evidence log, fsynced, when it writes ahead): the page may be told
            recorded()
        out.append((question, reply.answer))
    return out
