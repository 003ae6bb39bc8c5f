"""Issue 32, norms side: `forget` a place, `rename` and `alias` a context, `undo` any of them; each
leaves the KB exactly as if the corrected history had been answered, and nothing is deleted."""

from __future__ import annotations

import pytest

from knowledge import KnowledgeBaseError, NormKB
from knowledge.corrections import effective, is_correction
from knowledge.rows import Evidence

ACTIONS = ("talkLoudly", "walk", "listen")

# (place, context told, action, operator, answer, source)
HISTORY = [
    ("01-kitchen", "kitchen", "talkLoudly", "P", True, "human"),
    ("01-kitchen", "kitchen", "walk", "P", True, "human"),
    ("02-bathroom", "kitchen", "talkLoudly", "P", False, "human"),  # a bathroom called kitchen
    ("02-bathroom", "kitchen", "walk", "F", True, "human"),
    ("03-living", "living_room", "talkLoudly", "P", True, "human"),
    ("04-living", "lounge", "talkLoudly", "P", True, "visitor"),
    ("04-living", "lounge", "listen", "O", False, "visitor"),
    ("05-kitchen", "kitchen", "talkLoudly", "P", True, "visitor"),
    ("06-living", "living_room", "walk", "P", False, "human"),
]


def answer(kb: NormKB, rows) -> None:
    for i, (place, context, action, op, ans, source) in enumerate(rows):
        kb.add_evidence(Evidence(f"ev-{i:03d}-{place}", context, action, op, ans, source, place, f"2026-12-23T00:00:{i:02d}"))
    kb.refit()


def same(a: NormKB, b: NormKB, tol: float = 1e-9) -> None:
    assert sorted(a.read.contexts) == sorted(b.read.contexts)
    for context in b.read.contexts:
        for action in ACTIONS:
            for op in ("P", "O", "F"):
                x, y = a.read.interval(context, action, op), b.read.interval(context, action, op)
                assert abs(x.bel - y.bel) <= tol and abs(x.pl - y.pl) <= tol, (context, action, op, x, y)


@pytest.fixture(params=["paper", "dempster", "adaptive"])
def rule(request) -> str:
    return request.param


def test_forgetting_a_place_is_as_if_its_answers_were_never_given(rule) -> None:
    kb = NormKB(rule)
    answer(kb, HISTORY)
    kb.corrections.forget_place("02-bathroom")
    fixed = NormKB(rule)
    answer(fixed, [h for h in HISTORY if h[0] != "02-bathroom"])
    same(kb, fixed)
    assert len(kb.log.records()) == len(HISTORY) + 1  # withdrawn, not deleted


def test_rename_and_alias_are_as_if_the_context_had_always_been_named_so(rule) -> None:
    kb = NormKB(rule)
    answer(kb, HISTORY)
    kb.corrections.alias_context("lounge", "living_room")
    kb.corrections.rename_context("living_room", "living")
    fixed = NormKB(rule)
    answer(fixed, [(p, "living" if c in ("lounge", "living_room") else c, a, o, x, s) for p, c, a, o, x, s in HISTORY])
    same(kb, fixed)
    assert "lounge" not in kb.read.contexts and "living_room" not in kb.read.contexts


def test_every_correction_can_be_undone_and_so_can_an_undo(rule) -> None:
    kb = NormKB(rule)
    answer(kb, HISTORY)
    original = NormKB(rule)
    answer(original, HISTORY)
    forget = kb.corrections.forget_place("02-bathroom")
    alias = kb.corrections.alias_context("lounge", "living_room")
    kb.corrections.undo(alias.id)
    undo = kb.corrections.undo(forget.id)
    same(kb, original)
    kb.corrections.undo(undo.id)  # the forget holds again
    fixed = NormKB(rule)
    answer(fixed, [h for h in HISTORY if h[0] != "02-bathroom"])
    same(kb, fixed)
    assert [c["kind"] for c in kb.corrections.made()] == ["forget", "alias", "undo", "undo", "undo"]
    assert [c["holds"] for c in kb.corrections.made()] == [True, False, True, False, True]
    with pytest.raises(KnowledgeBaseError, match="already undone"):
        kb.corrections.undo(alias.id)


def test_a_correction_survives_save_and_load_and_answers_after_it_are_kept(tmp_path, rule) -> None:
    path = tmp_path / "kb.yaml"
    kb = NormKB(rule)
    kb.write_ahead(path)
    answer(kb, HISTORY[:4])
    kb.corrections.forget_place("02-bathroom")  # appended and fsynced before it returns, like an answer
    answer_more = HISTORY[4:] + [("02-bathroom", "bathroom", "walk", "P", False, "human")]  # the place, named rightly
    for i, (place, context, action, op, ans, source) in enumerate(answer_more):
        kb.add_evidence(Evidence(f"ev-{i + 4:03d}-{place}", context, action, op, ans, source, place,
                                 f"2026-12-23T00:00:{i + 4:02d}"))
    kb.refit()
    back = NormKB.load(path)  # the snapshot never saved: the whole log is its tail, correction included
    fixed = NormKB(rule)
    answer(fixed, [h for h in HISTORY[:4] if h[0] != "02-bathroom"] + answer_more)
    same(back, fixed)
    back.save(path)
    same(NormKB.load(path), fixed)
    assert any(is_correction(ev) for ev in NormKB.load(path).log.records())


def test_corrections_are_refused_when_they_would_change_nothing() -> None:
    kb = NormKB()
    answer(kb, HISTORY)
    with pytest.raises(KnowledgeBaseError, match="no answers at place '99-garage'"):
        kb.corrections.forget_place("99-garage")
    with pytest.raises(KnowledgeBaseError, match="no context 'garage'"):
        kb.corrections.rename_context("garage", "kitchen")
    with pytest.raises(KnowledgeBaseError, match="no context 'garage' to make"):
        kb.corrections.alias_context("kitchen", "garage")
    with pytest.raises(KnowledgeBaseError, match="no correction 'cx-nope'"):
        kb.corrections.undo("cx-nope")
    assert not kb.corrections.made()


def test_the_corrected_history_keeps_the_order_and_renames_only_what_came_before() -> None:
    kb = NormKB()
    answer(kb, HISTORY[:5])
    kb.corrections.rename_context("living_room", "living")
    answer(kb, [("07-x", "living_room", "walk", "P", True, "human")])  # told after: not renamed
    eff = effective(kb.log.records())
    assert [ev.context for ev in eff][-2:] == ["living", "living_room"]


def test_a_snapshot_repaired_from_the_log_keeps_the_corrections(tmp_path) -> None:
    from knowledge.repair import repair_kb

    path = tmp_path / "kb.yaml"
    kb = NormKB()
    kb.write_ahead(path)
    answer(kb, HISTORY)
    kb.corrections.forget_place("02-bathroom")
    kb.corrections.alias_context("lounge", "living_room")
    kb.save(path)
    path.unlink()  # the snapshot lost: rebuilt from the evidence log
    repair_kb(path, NormKB, rule=kb.rule.name)  # the rule went with the snapshot: given back
    fixed = NormKB()
    answer(fixed, [(p, "living_room" if c == "lounge" else c, *rest) for p, c, *rest in HISTORY if p != "02-bathroom"])
    same(NormKB.load(path), fixed)


def test_a_kb_with_corrections_passes_its_full_check(tmp_path, rule) -> None:
    """`normbot kb validate` (check_consistent full=True: every record checked and counted again)
    counts the corrected history, as the view does; a correction record's kind is no action."""
    from knowledge.store import check_consistent

    path = tmp_path / "kb.yaml"
    kb = NormKB(rule)
    answer(kb, HISTORY)
    kb.corrections.forget_place("02-bathroom")
    made = kb.corrections.alias_context("lounge", "living_room")
    kb.corrections.rename_context("kitchen", "kitchenette")
    kb.corrections.undo(made.id)
    kb.save(path)
    back = NormKB.load(path)
    check_consistent(back, path, full=True)
    assert back.verify() == []
    back.add_answer("kitchenette", "walk", "P", True, source="human", location="07-kitchen")  # answers after them
    back.save(path)
    check_consistent(NormKB.load(path), path, full=True)


def test_a_renamed_context_keeps_its_is_a_edge_and_the_old_name_goes(tmp_path, rule) -> None:
    """Found in review: after `kb rename kitchen cookroom` a kitchen told "is_a room" stayed a
    context under its old name, inheriting the room's walk ([0.8, 1]: `kb show` said the robot may
    walk there, where the person had said no), and cookroom lost the edge. The edges as told are
    kept, the corrected ones used; an undo gives the edge back to kitchen; both survive a save."""
    path = tmp_path / "kb.yaml"
    kb = NormKB(rule)
    kb.write_ahead(path)
    kb.add_context("kitchen", is_a="room")
    answer(kb, [("01-k", "kitchen", "walk", "P", False, "human"), ("02-r", "room", "walk", "P", True, "human"),
                ("02-r", "room", "listen", "P", True, "human")])
    rename = kb.corrections.rename_context("kitchen", "cookroom")
    assert "kitchen" not in kb.read.contexts and kb.read.hierarchy == {"cookroom": "room"}
    assert kb.read.interval("cookroom", "walk").pl < 0.5  # the person's no, under its new name
    assert kb.read.norm("cookroom", "listen").inherited_from == "room"
    kb.save(path)
    back = NormKB.load(path)
    assert back.read.hierarchy == {"cookroom": "room"} and "kitchen" not in back.read.contexts
    back.corrections.undo(rename.id)
    assert back.read.hierarchy == {"kitchen": "room"} and "cookroom" not in back.read.contexts
    assert back.read.interval("kitchen", "walk").pl < 0.5
    back.save(path)
    assert "is_a_told" not in path.read_text()  # nothing moved: the edges are as told again


def test_an_alias_keeps_the_edge_of_the_name_kept_and_never_joins_a_name_to_itself() -> None:
    kb = NormKB()
    kb.add_context("lounge", is_a="home")
    kb.add_context("living_room", is_a="house")
    kb.add_context("den", is_a="living_room")
    answer(kb, [("01", "lounge", "walk", "P", True, "human"), ("02", "living_room", "walk", "P", True, "human"),
                ("03", "den", "walk", "P", False, "human")])
    kb.corrections.alias_context("lounge", "living_room")
    assert kb.read.hierarchy == {"living_room": "house", "den": "living_room"}
    kb.corrections.alias_context("den", "living_room")  # a child joined to its own parent: no self-edge
    assert kb.read.hierarchy == {"living_room": "house"}
    assert "den" not in kb.read.contexts and "lounge" not in kb.read.contexts
