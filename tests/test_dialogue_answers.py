"""Answer parsing and the re-ask loop: every listed form, garbage, the limit, leaving the session."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dialogue.answers import HINT, Reply, ask_yes_no, parse_reply
from dialogue.channels import ScriptedChannel, ask_via
from dialogue.questions import Question
from dialogue.transcript import Transcript
from normbot.errors import DialogueError, SessionEnded

YES = ["y", "Y", "yes", "Yes!", "YES.", "yeah", "yep", "yup", "sure", "Sure.", "of course", "Of course!",
       "correct", "right", "ok", "OK", "okay", "definitely", "absolutely", "certainly", "yes it is",
       "Yes, you can.", "that's right", "you're right", "yes please", "  yes  ", "Yeah, sure", "uh huh",
       "I think so", "why not"]
NO = ["n", "N", "no", "No.", "nope", "nah", "not really", "no way", "never", "definitely not",
      "absolutely not", "of course not", "Not at all", "no, it isn't", "No it is not", "wrong",
      "I don't think so", "no you can't", "certainly not", "nope, not allowed", "NO!"]
UNKNOWN = ["I don't know", "i dont know", "I do not know", "don't know", "dunno", "not sure",
           "I'm not sure", "skip", "?", "??", "idk", "no idea", "I have no idea", "pass", "maybe",
           "It depends", "I don’t know"]
GARBAGE = ["", "   ", "banana", "yes and no", "no, yes", "the kitchen", "42", "!!!", "maybe yes",
           "sure not sure", "yes I don't know", "what?", "please repeat", "definitely maybe"]


@pytest.mark.parametrize("text", YES)
def test_yes_forms(text: str) -> None:
    assert parse_reply(text) is Reply.YES


@pytest.mark.parametrize("text", NO)
def test_no_forms(text: str) -> None:
    assert parse_reply(text) is Reply.NO


@pytest.mark.parametrize("text", UNKNOWN)
def test_unknown_forms(text: str) -> None:
    assert parse_reply(text) is Reply.UNKNOWN


@pytest.mark.parametrize("text", GARBAGE)
def test_garbage_is_not_understood(text: str) -> None:
    assert parse_reply(text) is None


def test_reply_answers_map_to_kb_values() -> None:
    assert (Reply.YES.answer, Reply.NO.answer, Reply.UNKNOWN.answer) == (True, False, None)


def test_non_text_reply_is_an_error() -> None:
    with pytest.raises(DialogueError):
        parse_reply(None)  # type: ignore[arg-type]


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=40))
def test_parse_never_crashes(text: str) -> None:
    assert parse_reply(text) in (Reply.YES, Reply.NO, Reply.UNKNOWN, None)


def test_reask_with_hint_then_understood() -> None:
    ch = ScriptedChannel(["banana", "yes"])
    assert ask_yes_no(ch, "Am I allowed to walk around here?") is Reply.YES
    assert ch.asked == ["Am I allowed to walk around here?", f"{HINT} Am I allowed to walk around here?"]


def test_reask_limit_three_then_unknown() -> None:
    ch = ScriptedChannel(["banana", "cherry", "durian", "yes"])
    tr = Transcript()
    assert ask_yes_no(ch, "Q?", transcript=tr) is Reply.UNKNOWN
    assert len(ch.asked) == 3 and ch.remaining == 1  # the fourth reply is never read
    human = [t for t in tr.turns if t["speaker"] == "human"]
    assert [t["answer"] for t in human] == [None, None, "unknown"]
    assert human[-1]["understood"] is False


def test_reask_limit_can_end_the_session() -> None:
    ch = ScriptedChannel(["xx", "zz top", "ww"])
    with pytest.raises(SessionEnded):
        ask_yes_no(ch, "Q?", on_exhausted="end")


def test_max_tries_is_configurable_and_checked() -> None:
    assert ask_yes_no(ScriptedChannel(["x"]), "Q?", max_tries=1) is Reply.UNKNOWN
    with pytest.raises(DialogueError):
        ask_yes_no(ScriptedChannel(["yes"]), "Q?", max_tries=0)


@pytest.mark.parametrize("exc", [EOFError(), KeyboardInterrupt()])
def test_eof_and_ctrl_c_end_the_session(exc: BaseException) -> None:
    ch = ScriptedChannel([exc])
    with pytest.raises(SessionEnded):
        ask_yes_no(ch, "Q?")


def test_scripted_channel_running_out_ends_the_session() -> None:
    with pytest.raises(SessionEnded):
        ask_yes_no(ScriptedChannel([]), "Q?")


class PlainChannel:
    """A channel with only say/ask, as the Pepper channel in agent/ is."""

    def __init__(self, replies: list[str]) -> None:
        self.replies = replies
        self.asked: list[str] = []

    def say(self, text: str) -> None:
        pass

    def ask(self, text: str) -> str:
        self.asked.append(text)
        return self.replies.pop(0)


def test_plain_say_ask_channel_works() -> None:
    ch = PlainChannel(["nope"])
    assert ask_yes_no(ch, "Q?", about=Question("kitchen", "walk", "P")) is Reply.NO
    assert ch.asked == ["Q?"]


def test_channel_returning_non_text_is_an_error() -> None:
    class Bad(PlainChannel):
        def ask(self, text: str) -> str:
            return 3  # type: ignore[return-value]

    with pytest.raises(DialogueError, match="not text"):
        ask_via(Bad([]), "Q?")


@pytest.mark.parametrize("text,reply", [("no problem", "yes"), ("Not a problem!", "yes"),
                                        ("sure, no problem", "yes"), ("never mind", "unknown")])
def test_polite_phrases_that_start_with_no(text, reply) -> None:
    from dialogue import parse_reply

    assert parse_reply(text).value == reply


FORBIDDEN = Question("kitchen", "talkLoudly", "F")
REQUIRED = Question("kitchen", "beQuiet", "O")
ALLOWED = Question("kitchen", "walk", "P")


@pytest.mark.parametrize("text, p, f, o", [
    ("not allowed", "no", "yes", "no"),
    ("you can't", "no", "yes", "no"),
    ("Please don't.", "no", "yes", "no"),
    ("go ahead", "yes", "no", None),  # says nothing of having to
    ("No problem", "yes", "no", None),
    ("why not", "yes", "no", None),
    ("yes you can", "yes", None, None),  # "yes" (forbidden) and "you can" (allowed): asked again
    ("no, you can't", "no", None, "no"),
    ("nope, not allowed", "no", None, "no"),
    ("yes", "yes", "yes", "yes"),
    ("no", "no", "no", "no"),
])
def test_a_reply_about_permission_is_read_against_the_question(text, p, f, o) -> None:
    """Found in review: "not allowed" to "Is it forbidden to talk loudly here?" was stored as
    "no" (not forbidden: permitted), and "go ahead" to "Do I have to ...?" as an obligation."""
    got = [parse_reply(text, q) for q in (ALLOWED, FORBIDDEN, REQUIRED)]
    assert [r.value if r is not None else None for r in got] == [p, f, o]
    assert parse_reply(text) is parse_reply(text, ALLOWED)  # a scene turn reads them as about permission


def test_not_allowed_to_a_forbidden_question_is_stored_as_forbidden(tmp_path) -> None:
    from dialogue.session import ask_norms
    from dialogue.policies import ScriptedPolicy
    from knowledge import NormKB

    kb = NormKB()
    asked = ask_norms(ScriptedChannel(["not allowed"]), kb, "kitchen", ScriptedPolicy([FORBIDDEN]), budget=1)
    assert asked == [(FORBIDDEN, True)]
    assert kb.read.interval("kitchen", "talkLoudly", "P").pl < 0.5


@pytest.mark.parametrize("text", ["N/A", "n/a", "no one cares", "Nobody minds"])
def test_a_reply_that_is_no_answer_is_not_taken_as_no(text) -> None:
    assert parse_reply(text) in (None, Reply.UNKNOWN)


def test_a_long_reply_is_read_in_one_pass() -> None:
    import time

    t0 = time.perf_counter()
    assert parse_reply("yes " + "a " * 100_000) is None  # more than MAX_WORDS words: no answer
    assert parse_reply("yes " + "a " * 50) is Reply.YES
    assert time.perf_counter() - t0 < 1.0  # was 18 s: every word copied the rest of the reply


def test_a_name_that_begins_with_an_answer_word_is_a_name() -> None:
    """Found in review: "No-smoking room", "Next room", "Right wing" could never be given."""
    from dialogue.session import confirm_scene

    for name, label in [("No-smoking room", "no_smoking_room"), ("Next room", "next_room"), ("Right wing", "right_wing"),
                        ("K room", "k_room")]:
        assert confirm_scene(ScriptedChannel([name, "yes"]), None, []) == label
    channel = ScriptedChannel(["no", "Kitchen", "yes"])  # a lone "no" is still no name
    assert confirm_scene(channel, None, []) == "kitchen"
