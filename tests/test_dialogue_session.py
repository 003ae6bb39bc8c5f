"""A dialogue end to end against a NormKB: scene turn, norm questions, transcript and replay."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dialogue import (
    OracleChannel,
    Question,
    ScriptedChannel,
    Transcript,
    TruthTable,
    ask_norms,
    confirm_scene,
    make_policy,
    read_transcript,
    replay,
)
from dialogue.transcript import norm_answers
from knowledge import NormKB
from normbot.errors import DialogueError, SessionEnded

ROOT = Path(__file__).resolve().parents[1]


def test_scripted_session_end_to_end(tmp_path: Path) -> None:
    kb = NormKB()
    log = tmp_path / "session.jsonl"
    replies = [
        # location 1: a library the robot does not know yet
        "Library", "yes",                       # name, read-back
        "no", "not really", "blah", "yes",      # 3 questions: one re-asked after garbage
        # location 2: predicted right
        "yep",
        "no", "I don't know", "sure",
    ]
    ch = ScriptedChannel(replies)
    policy = make_policy("random", seed=4)
    with Transcript(log) as tr:
        label = confirm_scene(ch, None, kb.read.contexts, transcript=tr, location="library-1")
        first = ask_norms(ch, kb, label, policy, location="library-1", transcript=tr)
        label2 = confirm_scene(ch, "library", kb.read.contexts, transcript=tr, location="library-2")
        second = ask_norms(ch, kb, label2, policy, location="library-2", transcript=tr)
    assert label == label2 == "library" and ch.remaining == 0
    assert [a for _, a in first] == [False, False, True] and [a for _, a in second] == [False, None, True]
    assert all(q.operator == "P" for q, _ in first + second)
    # the KB holds every answer, with its location
    locations = [ev.location for ev in kb.read.evidence]
    assert locations == ["library-1"] * 3 + ["library-2"] * 3
    # the transcript has every turn, in order, and replays into the same intervals
    turns = read_transcript(log)
    assert [t["speaker"] for t in turns[:4]] == ["robot", "human", "robot", "human"]
    assert turns[0]["text"] == "I don't know this place. What is it called?"
    assert sum(t["speaker"] == "human" for t in turns) == len(replies)
    assert any(t.get("understood") is False and t["text"] == "blah" for t in turns)
    answers = norm_answers(turns)
    assert [t["answer"] for t in answers] == ["no", "no", "yes", "no", "unknown", "yes"]
    rebuilt = replay(log)
    for q, _ in first + second:
        assert rebuilt.read.interval(C := q.context, q.action, "P") == kb.read.interval(C, q.action, "P")
    assert [ev.id for ev in rebuilt.read.evidence] == [ev.id for ev in kb.read.evidence]
    # replaying into the KB that recorded the answers counts nothing twice
    before = {(q.action): kb.read.interval("library", q.action) for q, _ in first + second}
    replay(turns, kb)
    assert len(kb.read.evidence) == 6
    assert before == {q.action: kb.read.interval("library", q.action) for q, _ in first + second}


C = "kitchen"


@pytest.mark.parametrize("exc", [EOFError(), KeyboardInterrupt()])
def test_leaving_mid_session_keeps_earlier_answers(tmp_path: Path, exc: BaseException) -> None:
    kb = NormKB()
    ch = ScriptedChannel(["yes", "no", exc])
    tr = Transcript(tmp_path / "t.jsonl")
    with pytest.raises(SessionEnded):
        ask_norms(ch, kb, C, make_policy(), location="k-1", transcript=tr)
    tr.close()
    assert kb.read.interval(C, "talkLoudly") == (1.0, 1.0)
    assert kb.read.interval(C, "talkQuietly") == (0.0, 0.0)
    kb.save(tmp_path / "kb.yaml")  # what the caller does on SessionEnded
    assert NormKB.load(tmp_path / "kb.yaml").read.interval(C, "talkQuietly") == (0.0, 0.0)
    # the transcript on disk is whole, and replays the two answers
    assert len(norm_answers(read_transcript(tmp_path / "t.jsonl"))) == 2
    assert replay(tmp_path / "t.jsonl").read.interval(C, "talkQuietly") == (0.0, 0.0)


def test_each_answer_informs_the_next_question() -> None:
    policy = make_policy("uncertainty", planned_weight=6.0)
    # "yes" to P(walk): O(walk) is open and planned (worth about 0.15 x 6 > a fresh norm's 0.7)
    out = ask_norms(ScriptedChannel(["yes", "no"]), NormKB("adaptive"), C, policy, budget=2, planned=("walk",))
    assert [q for q, _ in out] == [Question(C, "walk", "P"), Question(C, "walk", "O")]
    # "no" to P(walk) settles O(walk) as no, so it is not asked
    out = ask_norms(ScriptedChannel(["no", "no"]), NormKB("adaptive"), C, policy, budget=2, planned=("walk",))
    assert [q for q, _ in out] == [Question(C, "walk", "P"), Question(C, "talkLoudly", "P")]


def test_garbage_three_times_counts_as_unknown_and_uses_the_budget() -> None:
    kb = NormKB()
    ch = ScriptedChannel(["hmm", "hmm", "hmm", "yes"])
    out = ask_norms(ch, kb, C, make_policy(), budget=2)
    assert [a for _, a in out] == [None, True]
    assert [ev.answer for ev in kb.read.evidence] == [None, True]


def test_bad_budget_and_misbehaving_policy() -> None:
    with pytest.raises(DialogueError, match="budget"):
        ask_norms(ScriptedChannel([]), NormKB(), C, make_policy(), budget=-1)

    class Stuck:
        name = "stuck"

        def next_question(self, kb, context, *, asked, planned=()):  # type: ignore[no-untyped-def]
            return Question(context, "walk", "P")

    with pytest.raises(DialogueError, match="repeated"):
        ask_norms(ScriptedChannel(["yes", "yes"]), NormKB(), C, Stuck())


def test_oracle_tour_learns_the_truth() -> None:
    truth = TruthTable.load(ROOT / "scenarios" / "truth" / "paper_contexts.yaml")
    oracle = OracleChannel(truth, error_rate=0.0)
    kb = NormKB()
    tr = Transcript()
    policy = make_policy("uncertainty")
    for visit in range(4):
        for context in truth.contexts:
            oracle.set_scene(context)
            prediction = context if context in kb.read.contexts else None
            label = confirm_scene(oracle, prediction, kb.read.contexts, transcript=tr, location=f"{context}-{visit}")
            assert label == context
            ask_norms(oracle, kb, label, policy, location=f"{context}-{visit}", transcript=tr)
    for context in truth.contexts:  # 12 questions per context cover every permission
        for action in kb.read.actions:
            truth_p = truth.answer(context, action, "P")
            assert kb.read.interval(context, action, "P") == ((1.0, 1.0) if truth_p else (0.0, 0.0))
    assert replay(tr.turns).read.table() == kb.read.table()


def test_transcript_lines_are_flushed_as_they_happen(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    tr = Transcript(path, clock=lambda: "2026-01-01T00:00:00.000+00:00")
    tr.robot("Hello.", location="x")
    line = json.loads(path.read_text().splitlines()[0])  # readable before close
    assert line == {"t": "2026-01-01T00:00:00.000+00:00", "location": "x", "speaker": "robot", "text": "Hello."}
    tr.close()
    tr.close()


def test_read_transcript_errors_and_truncated_tail(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    path.write_text('{"t": "x", "speaker": "robot", "text": "hi"}\n{"t": "x", "spea')
    with pytest.warns(UserWarning, match="truncated"):
        assert len(read_transcript(path)) == 1
    with pytest.raises(DialogueError, match=r"t.jsonl:2"):
        read_transcript(path, strict=True)
    path.write_text('not json\n{"t": "x", "speaker": "robot", "text": "hi"}\n')
    with pytest.raises(DialogueError, match=r"t.jsonl:1: not a JSON line"):
        read_transcript(path)
    path.write_text('{"t": "x", "text": "hi"}\n')
    with pytest.raises(DialogueError, match="without 'speaker'"):
        read_transcript(path)
    with pytest.raises(DialogueError, match="is a directory"):
        Transcript(tmp_path)
    with pytest.raises(DialogueError, match="speaker"):
        Transcript().record("dog", "woof")


def test_a_resumed_transcript_annotates_the_right_turns(tmp_path) -> None:
    from dialogue import ScriptedChannel, Transcript, ask_norms, make_policy, read_transcript, replay
    from knowledge import NormKB

    path = tmp_path / "t.jsonl"
    kb = NormKB()
    first = Transcript(path)
    ask_norms(ScriptedChannel(["yes"]), kb, "library", make_policy("random", seed=1), budget=1,
              location="library-1", transcript=first)
    first.close()
    second = Transcript(path)  # a restarted session appends to the same file
    ask_norms(ScriptedChannel(["no"]), kb, "office", make_policy("random", seed=2), budget=1,
              location="office-1", transcript=second)
    second.close()
    turns = read_transcript(path)
    ids = [t["evidence_id"] for t in turns if t.get("speaker") == "human"]
    assert ids == [ev.id for ev in kb.read.evidence]  # each answer carries its own evidence id
    assert len(replay(path, kb)) == len(kb)  # replaying into the same KB adds nothing


def test_an_unfinished_naming_is_given_back_to_a_resumed_session_twice_over(tmp_path: Path) -> None:
    """A "no" to the guess and a name given, each then cut off by a crash: the next session gets
    them back (dialogue.Replaying), the person is asked only what was never answered, and a
    second resume is given back the first resume's live answers too (the replayed copies are
    left out of `naming_so_far`)."""
    from dialogue.session import Replaying
    from dialogue.transcript import naming_so_far

    path = tmp_path / "transcript.jsonl"
    with Transcript(path) as tr:  # the first run: "no" to the guess, then killed at the name
        with pytest.raises(SessionEnded):
            confirm_scene(ScriptedChannel(["no"]), "kitchen", ["kitchen"], transcript=tr, location="02-b")
    location, taken = naming_so_far(path)
    assert location == "02-b" and taken == [("I think this is a kitchen. Am I right?", "no")]
    person = ScriptedChannel(["Pantry"])  # the second run: the name given, killed at its read-back
    with Transcript(path) as tr, pytest.raises(SessionEnded):
        confirm_scene(Replaying(person, taken, tr), "kitchen", ["kitchen"], transcript=tr, location="02-b")
    assert person.asked == ["What is this place called?", "So this is a pantry, right?"]
    location, taken = naming_so_far(path)
    assert taken == [("I think this is a kitchen. Am I right?", "no"), ("What is this place called?", "Pantry")]
    person = ScriptedChannel(["yes"])  # the third: only the read-back is asked
    with Transcript(path) as tr:
        assert confirm_scene(Replaying(person, taken, tr), "kitchen", ["kitchen"], transcript=tr,
                             location="02-b") == "pantry"
    assert person.asked == ["So this is a pantry, right?"]
    assert naming_so_far(path) is None  # it ends confirmed: settled_label's
    replayed = [t for t in read_transcript(path) if t.get("replayed")]
    assert [t["text"] for t in replayed] == ["I think this is a kitchen. Am I right?", "no"] * 2 + [
        "What is this place called?", "Pantry"]


def test_a_replay_that_meets_another_question_asks_the_person() -> None:
    """The robot looks again on resuming and may guess otherwise: from the first question that is
    not the one answered then, the person is asked (nothing is given back out of place)."""
    from dialogue.session import Replaying

    person = ScriptedChannel(["no", "hall", "yes"])
    channel = Replaying(person, [("I think this is a kitchen. Am I right?", "no")])
    assert confirm_scene(channel, "bedroom", ["kitchen", "bedroom"]) == "hall"
    assert person.asked[0] == "I think this is a bedroom. Am I right?" and channel.replayed == 0


def test_a_doubt_asked_and_not_answered_is_asked_again_on_resuming(tmp_path: Path) -> None:
    """Found in review: the name confirmed, then "Is it really the kitchen?" (a doubt) cut off by
    the end of input: the resumed session took the confirmed name (`settled_label`), never asked
    the doubt, and learned the place under a name the person had not stood by. The doubt is
    asked again; the name's turns are given back."""
    from dialogue.session import Replaying, ask_doubt
    from dialogue.transcript import naming_so_far, settled_label

    path = tmp_path / "transcript.jsonl"
    with Transcript(path) as tr:
        assert confirm_scene(ScriptedChannel(["kitchen", "yes"]), None, [], transcript=tr, location="02-b") == "kitchen"
        assert settled_label(path) == ("02-b", "kitchen")
        with pytest.raises(SessionEnded):
            ask_doubt(ScriptedChannel([]), "kitchen", "bathroom", ["kitchen", "bathroom"], transcript=tr, location="02-b")
    assert settled_label(path) is None
    location, taken = naming_so_far(path)
    assert location == "02-b" and [reply for _, reply in taken] == ["kitchen", "yes"]
    person = ScriptedChannel(["no", "bathroom", "yes"])
    with Transcript(path) as tr:
        channel = Replaying(person, taken, tr)
        assert confirm_scene(channel, None, [], transcript=tr, location="02-b") == "kitchen"
        assert ask_doubt(channel, "kitchen", "bathroom", ["kitchen", "bathroom"], transcript=tr,
                         location="02-b") == "bathroom"
    assert person.asked[0] == "This looks like the bathroom I know. Is it really the kitchen?"
