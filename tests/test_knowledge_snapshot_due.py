"""A save `when_due` (knowledge/store.py): a session's save after each step of a place appends its
records to the evidence log and writes the snapshot only when it is due, so a place's save does
not grow with the KB; nothing is lost, for a load reads the records past the snapshot's mark.

Most tests here hold the held estimates still (`kept`: the incremental refit keeps every fit, as
in a large KB, where a place's answers move no rate by `incremental.MOVE`): a refit that
re-estimates makes the snapshot due (`test_a_refit_that_re_estimates_writes_the_snapshot`)."""

import os

import pytest

from agent.behaviour import parse_behaviour
from agent.loop import Agent, AgentConfig, Visit
from agent.robots.sim import SimRobot
from agent.state import StateDir
from dialogue import ScriptedChannel, ScriptedPolicy
from knowledge import NormKB, store
from knowledge.store import check_consistent


def stamp(path):
    st = os.stat(path)
    return st.st_ino, st.st_size, st.st_mtime_ns


def records(kb):
    return sorted((e.id, e.context, e.action, e.operator, e.answer, e.source) for e in kb.read.evidence)


@pytest.fixture
def kept(monkeypatch):
    """Every refit keeps the held estimates (knowledge/view.py reads `MOVE` at each refit)."""
    import knowledge.view

    monkeypatch.setattr(knowledge.view, "MOVE", 1.0)


def written_ahead(tmp_path, rule="adaptive", contexts=("library", "office")):
    """A KB saved at `path` and writing ahead, with ann's first answer (a source first heard
    always re-estimates: a refit keeps the estimates only of sources it has fitted)."""
    path = tmp_path / "kb.yaml"
    kb = NormKB(rule)
    for c in contexts:
        kb.add_context(c)
    kb.add_answer(contexts[0], "beQuiet", "P", True, source="ann", location=f"{contexts[0]}-0")
    kb.write_ahead(path)
    return kb, path


@pytest.mark.parametrize("rule", ["adaptive", "dempster", "paper"])
def test_a_save_when_due_keeps_the_snapshot_and_a_load_has_every_answer(tmp_path, rule, kept):
    kb, path = written_ahead(tmp_path, rule)
    before = stamp(path)
    for i, (c, a, x) in enumerate([("library", "talkLoudly", False), ("library", "walk", True),
                                   ("office", "watch", True), ("office", "watch", False)]):
        kb.add_answer(c, a, "P", x, source="ann", location=f"{c}-{i}")
        kb.save(path, when_due=True)
    assert stamp(path) == before  # the snapshot was not written again
    back = NormKB.load(path)  # its records come from the log's tail
    check_consistent(back, path, full=True)
    assert records(back) == records(kb) and len(back) == 5
    for c, a in [("library", "talkLoudly"), ("library", "walk"), ("office", "watch")]:
        assert back.read.votes(c, a, "P") == kb.read.votes(c, a, "P")
    assert back.read.table() == kb.read.table()  # the tail weighed with the estimates the robot holds
    kb.save(path)  # a save without `when_due` writes it
    assert stamp(path) != before
    assert NormKB.load(path).read.table() == kb.read.table()


def test_the_snapshot_is_written_once_the_log_holds_enough_past_its_mark(tmp_path, monkeypatch, kept):
    monkeypatch.setattr(store, "SNAPSHOT_EVERY", 5)
    kb, path = written_ahead(tmp_path)
    writes, last = 0, stamp(path)
    for i in range(12):
        kb.add_answer("library", "walk", "P", i % 3 != 0, source="ann", location=f"library-{i}")
        kb.save(path, when_due=True)
        if stamp(path) != last:
            writes, last = writes + 1, stamp(path)
            assert kb.snapshots[os.path.abspath(path)][0] == len(kb) == i + 2
    assert writes == 2  # at the 5th and the 10th record past the mark
    back = NormKB.load(path)
    assert records(back) == records(kb)


@pytest.mark.parametrize("change", ["a new context", "an is_a edge", "an action"])
def test_a_change_the_log_cannot_give_back_is_written_at_once(tmp_path, change, kept):
    kb, path = written_ahead(tmp_path)
    kb.add_answer("library", "walk", "P", True, source="ann")
    kb.save(path, when_due=True)
    before = stamp(path)
    if change == "a new context":
        kb.add_context("kitchen")  # no answer names it yet
    elif change == "an is_a edge":
        kb.add_context("reading_room", is_a="library")
    else:
        kb.add_action("dance", "move to music")
    kb.save(path, when_due=True)
    assert stamp(path) != before
    back = NormKB.load(path)
    assert back.read.contexts == kb.read.contexts and back.read.hierarchy == kb.read.hierarchy
    assert back.read.actions == kb.read.actions
    after = stamp(path)
    kb.save(path, when_due=True)  # nothing new since: not written again
    assert stamp(path) == after


def test_a_known_context_added_again_is_no_change(tmp_path, kept):
    kb, path = written_ahead(tmp_path)
    before = stamp(path)
    kb.add_context("library")
    kb.add_action("walk", kb.read.action_description("walk"))
    kb.save(path, when_due=True)
    assert stamp(path) == before


def test_another_writers_answers_are_taken_in_and_a_replaced_snapshot_is_merged(tmp_path, kept):
    kb, path = written_ahead(tmp_path)
    kb.add_answer("library", "walk", "P", True, source="ann")
    kb.save(path, when_due=True)
    with NormKB.edit(path) as other:  # another writer: appends to the log and saves the snapshot
        other.add_answer("office", "listen", "P", False, source="bob")
    theirs = stamp(path)
    kb.add_answer("library", "watch", "P", True, source="ann")  # bob's answer comes in first, from the log
    assert kb.read.votes("office", "listen", "P") == (0, 1)
    kb.save(path, when_due=True)
    assert stamp(path) != theirs  # their snapshot was taken in, then this one written over it
    assert kb.disk[os.path.abspath(path)] == store._stamp(path)
    back = NormKB.load(path)
    assert records(back) == records(kb) and len(back) == 4 and "office" in back.read.contexts


def test_a_session_writes_the_snapshot_only_for_a_new_place_and_at_its_end(tmp_path, kept):
    """The loop's saves after each step: a place in a known context, or a new one its answers
    name, writes no snapshot; after every place a load has every answer; the session's stop
    writes it whole."""
    state = StateDir(tmp_path / "state")
    kb = state.load_kb("adaptive")  # as a session opens it: saved at once, then writing ahead
    steps = [("library", "talkQuietly"), ("library", "walk"), ("office", "listen"), ("library", "watch"),
             ("office", "walk"), ("library", "listen")]
    agent = Agent(SimRobot(), ScriptedChannel(["yes", "no"] * len(steps)), kb,
                  ScriptedPolicy([(a, "P") for _, a in steps]), config=AgentConfig(budget=1, ask_uncertain=False),
                  state=state)
    stamps = [stamp(state.kb)]
    for i, (context, _) in enumerate(steps):
        report = agent.visit(Visit(f"{context}-{i}", label=context, behaviour=parse_behaviour([{"listen": 1}])))
        assert len(report.questions) == 1
        stamps.append(stamp(state.kb))
        back = NormKB.load(state.kb)
        assert records(back) == records(agent.kb)  # nothing the robot took is only in memory
        assert back.read.table() == agent.kb.read.table()  # and the norms are the robot's
    rewritten = [i for i in range(len(steps)) if stamps[i + 1] != stamps[i]]
    # the first place (ann first heard: a source new to the fit re-estimates); the office's first
    # visit is a new context, but its answer's record names it: nothing the log cannot give back
    assert rewritten == [0]
    assert NormKB.load(state.kb).read.contexts == agent.kb.read.contexts
    agent.stop()
    assert stamp(state.kb) != stamps[-1]
    back = NormKB.load(state.kb)
    check_consistent(back, state.kb, full=True)
    assert back.read.table() == agent.kb.read.table()


def test_a_start_up_writes_no_snapshot_unless_it_was_edited(tmp_path, kept):
    """`write_ahead` on a KB just loaded from its file (a session's start-up) is a save when due:
    a snapshot as saved stays as it is; one edited since (its seal gone) is written, sealed."""
    kb, path = written_ahead(tmp_path)
    kb.add_answer("library", "walk", "P", True, source="ann")
    kb.save(path)
    before = stamp(path)
    again = NormKB.load(path)
    again.write_ahead(path)
    assert stamp(path) == before
    again.add_answer("office", "walk", "P", False, source="ann")  # written ahead: on the log at once
    assert records(NormKB.load(path)) == records(again)
    text = path.read_text()
    path.write_text(text[:text.rindex("# sha256 ")])  # as if edited by hand: no seal
    edited = stamp(path)
    NormKB.load(path).write_ahead(path)
    assert stamp(path) != edited and "# sha256 " in path.read_text()


def test_a_refit_that_re_estimates_writes_the_snapshot(tmp_path):
    """A small KB re-estimates its sources at each refit (the rates move by more than MOVE): its
    snapshot is then due, so a load weighs the tail with the estimates the robot holds, and
    `kb show` shows the norms the robot acts on."""
    kb, path = written_ahead(tmp_path)
    for i in range(6):
        before, held = stamp(path), kb.view.held
        kb.add_answer("library", "walk", "P", i % 2 == 0, source="ann", location=f"library-{i}")
        kb.add_answer("library", "walk", "P", True, source="bob", location=f"library-{i}")
        kb.save(path, when_due=True)  # refits
        assert (stamp(path) != before) == (not store._same_estimates(held, kb.view.held))
        back = NormKB.load(path)
        assert back.read.table() == kb.read.table()
        assert back.read.sources() == kb.read.sources()


def test_a_kb_renamed_without_its_log_keeps_every_answer(tmp_path, kept):
    """Renamed alone, the snapshot still finds its old log; the start-up writes a log of its own
    and a snapshot that names it, so later saves when due lose nothing (a crash after them)."""
    old = tmp_path / "office.yaml"
    kb = NormKB("adaptive")
    kb.add_context("library")
    kb.add_answer("library", "walk", "P", True, source="ann")
    kb.save(old)
    path = tmp_path / "kb.yaml"
    os.rename(old, path)  # office.yaml.<id>.log stays as it is
    with pytest.warns(Warning, match="has one of its own now"):
        s = NormKB.load(path)
        s.write_ahead(path)
    s.add_answer("library", "walk", "P", False, source="ann")
    s.add_answer("library", "listen", "P", True, source="ann")
    s.save(path, when_due=True)
    back = NormKB.load(path)  # a crash now: no save at the end
    assert back.log.file == s.log.file and records(back) == records(s) and len(back) == 3


def test_a_correction_in_the_logs_tail_makes_the_start_up_write_the_snapshot(tmp_path, kept):
    """A correction read back from the tail rebuilds the view from the whole log: the start-up
    writes the snapshot then, so that later loads do not rebuild again."""
    kb, path = written_ahead(tmp_path)
    kb.add_answer("library", "walk", "P", True, source="ann", location="library-1")
    kb.add_answer("office", "walk", "P", False, source="ann", location="office-1")
    kb.save(path, when_due=True)
    kb.corrections.forget_place("office-1")  # on the log at once; then a crash: no save
    before = stamp(path)
    again = NormKB.load(path)
    assert again.read.votes("office", "walk", "P") == (0, 0)
    again.write_ahead(path)
    assert stamp(path) != before
    assert NormKB.load(path).snapshots[os.path.abspath(path)][0] == len(again)


def norms_recomputed(monkeypatch, kb) -> list:
    """A list that gets an entry each time `kb`'s rule recomputes every norm (`rule.refit`)."""
    calls: list = []
    cls = type(kb.read.view.rule)
    shipped = cls.refit
    monkeypatch.setattr(cls, "refit", lambda self, *a, **k: calls.append(1) or shipped(self, *a, **k))
    return calls


def test_a_start_up_recomputes_no_norm_of_a_snapshot_as_saved(tmp_path, monkeypatch):
    """A session's start-up (a load, then `write_ahead`) on a snapshot as a save wrote it, with no
    record past its mark, recomputes none of its norms: the save that wrote them refitted, so
    every norm is what the held estimates give (store.check_consistent samples them). It used to
    recompute every one (0.3 s at 100,000 answers, bench/kb_startup.py). The first place after
    it still gives every norm the KB that never stopped has."""
    kb = NormKB("adaptive")
    for i, c in enumerate(("library", "office", "hall")):
        for j, a in enumerate(("talkLoudly", "walk", "watch")):
            kb.add_answer(c, a, "P", (i + j) % 3 != 0, source="ann", location=f"{c}-0")
            kb.add_answer(c, a, "O", (i + j) % 4 == 0, source="bob", location=f"{c}-0")
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    check_consistent(back, path)
    assert back.read.view.sealed
    with monkeypatch.context() as patch:
        calls = norms_recomputed(patch, back)
        back.write_ahead(path)
    assert calls == [] and back.read.view.norms == kb.read.view.norms
    for k in (kb, back):
        k.add_answer("hall", "listen", "O", True, source="ann", location="hall-1")
        k.refit()
    assert back.read.view.norms == kb.read.view.norms


def test_a_snapshot_sealed_under_other_intervals_is_checked_and_recomputed_whole(tmp_path, monkeypatch):
    """A snapshot sealed by a build whose norms' arithmetic was another version
    (reliability.INTERVALS, the line above the seal) is not taken as saved: its load computes every
    norm again and checks every one, not a sample that might miss the few a change moved, and its
    start-up writes the snapshot again, sealed under this build's version."""
    import hashlib

    from knowledge import snapshot
    from knowledge.view import NormView

    kb = NormKB("adaptive")
    for i, c in enumerate(("library", "office")):
        for a in ("talkLoudly", "walk", "watch"):
            kb.add_answer(c, a, "P", i == 0, source="ann", location=f"{c}-0")
    path = tmp_path / "kb.yaml"
    kb.save(path)
    text = path.read_text()
    assert text.splitlines()[-2] == snapshot.INTERVALS_LINE.strip()
    body = text[: text.rindex(snapshot.SEAL)].replace(snapshot.INTERVALS_LINE, "# normbot intervals 0\n")
    path.write_text(f"{body}{snapshot.SEAL}{hashlib.sha256(body.encode('utf-8')).hexdigest()}\n")
    calls = []
    original = NormView._interval
    monkeypatch.setattr(NormView, "_interval", lambda self, key, *a, **k: calls.append(key) or original(self, key, *a, **k))
    back = NormKB.load(path)
    check_consistent(back, path)
    # every norm computed again at the load (store._upgrade: the older build's norms are not damage) and checked
    assert not back.read.view.sealed and len(calls) == 2 * len(kb.read.view.norms)
    assert set(calls) == set(kb.read.view.norms)
    recomputed = norms_recomputed(monkeypatch, back)
    back.write_ahead(path)
    assert recomputed and snapshot.sealed(path.read_text())  # recomputed, and written again under this version
    assert back.read.view.norms == kb.read.view.norms



def test_a_new_context_its_records_name_writes_no_snapshot_one_they_do_not_does(tmp_path, kept):
    """Flat in history: a new place whose answers' records name it (in the order they came) is
    given back by the log's tail, so its save when due writes no snapshot (5 MB at 100,000
    answers); a new context no record names yet, or contexts named out of the order they came
    in, are written."""
    kb, path = written_ahead(tmp_path)
    kb.add_answer("office", "walk", "P", True, source="ann", location="office-1")
    kb.save(path, when_due=True)
    before = stamp(path)
    kb.add_context("kitchen")
    kb.add_answer("kitchen", "walk", "P", True, source="ann", location="kitchen-1")
    kb.save(path, when_due=True)
    assert stamp(path) == before
    assert NormKB.load(path).read.contexts == kb.read.contexts == ["library", "office", "kitchen"]
    kb.add_context("hall")  # no answer yet: only the snapshot has it
    kb.save(path, when_due=True)
    assert stamp(path) != before and "hall" in NormKB.load(path).read.contexts
    before = stamp(path)
    kb.add_context("attic")
    kb.add_context("cellar")
    kb.add_answer("cellar", "walk", "P", True, source="ann", location="cellar-1")
    kb.add_answer("attic", "walk", "P", True, source="ann", location="attic-1")
    kb.save(path, when_due=True)  # a tail would put the cellar first
    assert stamp(path) != before
    assert NormKB.load(path).read.contexts == kb.read.contexts


def test_a_new_place_of_records_not_on_the_log_yet_and_another_writers_new_place_keep_their_order(tmp_path, kept):
    """Review of 3639d1e: a KB that does not write ahead holds its records until its save, which
    first takes in what another writer appended: the log then has the other writer's new place
    before this KB's, which this KB saw first. A save when due wrote no snapshot (each new place
    was named by its records), and a load gave the two places the other way round."""
    kb, path = written_ahead(tmp_path)
    kb.save(path)
    mine = NormKB.load(path)  # not writing ahead: its records go to the log at its save
    other = NormKB.load(path)
    other.write_ahead(path)
    mine.add_answer("kitchen", "walk", "P", True, source="ann", location="kitchen-1")
    other.add_answer("hall", "walk", "P", True, source="ann", location="hall-1")
    mine.save(path, when_due=True)
    assert mine.read.contexts == ["library", "office", "kitchen", "hall"]
    back = NormKB.load(path)
    assert back.read.contexts == mine.read.contexts and back.read.table() == mine.read.table()
    assert records(back) == records(mine)
