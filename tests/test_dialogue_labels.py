"""Label normalisation, near-duplicate detection, question phrasing and the scene turn."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dialogue.channels import ScriptedChannel
from dialogue.labels import (edit_distance, find_near_duplicate, normalise_label, singular, typo_cost,
                             typo_cost_within)
from dialogue.questions import (
    ACTION_PHRASES,
    Question,
    SceneTurn,
    action_phrase,
    confirm_text,
    read_back_text,
)
from dialogue.session import confirm_scene
from dialogue.transcript import Transcript
from normbot.errors import DialogueError, SessionEnded

PEPPER = ("talkLoudly", "talkQuietly", "beQuiet", "listen", "watch", "walk")


@pytest.mark.parametrize(
    "raw, canonical",
    [
        ("kitchen", "kitchen"), ("Kitchen", "kitchen"), ("  KITCHEN  ", "kitchen"),
        ("Bathrooms", "bathroom"), ("bathroom ", "bathroom"), ("Dining Room", "dining_room"),
        ("dining-room", "dining_room"), ("dining_room", "dining_room"), (" Dining_Rooms ", "dining_room"),
        ("dining   room", "dining_room"), ("Living rooms", "living_room"), ("libraries", "library"),
        ("Offices", "office"), ("classes", "class"), ("class", "class"), ("glass", "glass"),
        ("the library", "library"), ("It's a kitchen", "kitchen"), ("this is an office", "office"),
        ("entrance hall.", "entrance_hall"), ("Children's room", "childrens_room"), ("office 2", "office_2"),
        ("benches", "bench"), ("boxes", "box"), ("bus", "bus"),
    ],
)
def test_normalise_label(raw: str, canonical: str) -> None:
    assert normalise_label(raw) == canonical


@pytest.mark.parametrize("raw", ["", "   ", "!!!", "-_-", "'"])
def test_normalise_label_rejects_empty(raw: str) -> None:
    with pytest.raises(DialogueError, match="no letters"):
        normalise_label(raw)


@given(st.text(alphabet=st.characters(categories=["Ll", "Lu", "Nd", "Zs", "Pd", "Pc"]), max_size=30))
def test_normalise_label_is_idempotent(text: str) -> None:
    try:
        once = normalise_label(text)
    except DialogueError:
        return
    assert normalise_label(once) == once
    assert once == once.casefold() and " " not in once


def test_a_lone_filler_word_is_no_name() -> None:
    """Fillers are dropped where a word remains ("the kitchen"); alone they are no name (found
    in review: "The" became a context, read back as "So this is a the, right?"). A lone letter is
    a name (rooms A, B and C of a building; the tests' rooms "a" and "b")."""
    for text in ("the", "The", "an", "it is", "It's"):
        with pytest.raises(DialogueError, match="is no name"):
            normalise_label(text)
    assert normalise_label("the kitchen") == "kitchen" and normalise_label("Room A") == "room_a"
    assert normalise_label("A") == "a" and normalise_label("a b") == "b"


def test_singular_rules() -> None:
    assert [singular(w) for w in ["rooms", "libraries", "stores", "news", "is"]] == [
        "room", "library", "store", "news", "is"]


def test_edit_distance() -> None:
    assert edit_distance("kitchen", "kitchen") == 0
    assert edit_distance("kitchen", "kitchne") == 1  # adjacent swap
    assert edit_distance("bathrom", "bathroom") == 1
    assert edit_distance("", "abc") == 3


@pytest.mark.parametrize(
    "label, expected",
    [("bath_room", "bathroom"), ("bathrom", "bathroom"), ("kitchne", "kitchen"), ("livingroom", "living_room"),
     ("bathroom", None), ("bedroom", None), ("garage", None), ("classroom", None)],
)
def test_find_near_duplicate(label: str, expected: str | None) -> None:
    known = ["bathroom", "kitchen", "living_room", "bedroom"]
    assert find_near_duplicate(label, known) == expected


def test_near_duplicate_prefers_fewest_edits_then_order() -> None:
    assert find_near_duplicate("stoe", ["stove", "store"]) == "stove"  # both 1 edit: first known wins
    assert find_near_duplicate("store_room", ["storeroom", "store_rooms"]) == "storeroom"


#: Places365's 161 indoor categories, as words ("dining room", "arena (hockey)").
ROOM_TYPES = [line.strip() for line in
              (Path(__file__).resolve().parents[1] / "dialogue" / "room_types.txt").read_text().splitlines()
              if line.strip() and not line.startswith("#")]


def test_no_two_places365_indoor_categories_are_taken_for_each_other() -> None:
    """ "dining room" is not a typo of "living room", nor "ballroom" of "bathroom"."""
    labels = [normalise_label(name) for name in ROOM_TYPES]
    assert len(labels) == len(set(labels)) == 161
    flagged = [(a, b) for a in labels for b in labels if a != b and find_near_duplicate(a, [b]) is not None]
    assert flagged == []
    assert all(find_near_duplicate(a, [b for b in labels if b != a]) is None for a in labels)


def one_letter_typos(name: str) -> list[str]:
    """`name` with one letter left out, doubled, swapped with the next, or wrong."""
    out = []
    for i, c in enumerate(name):
        if not c.isalpha():
            continue
        out += [name[:i] + name[i + 1:], name[:i] + c + name[i:],
                name[:i] + ("a" if c != "a" else "e") + name[i + 1:]]
        if i + 1 < len(name) and name[i + 1].isalpha() and name[i + 1] != c:
            out.append(name[:i] + name[i + 1] + c + name[i + 2:])
    return out


def spacing_and_case_variants(name: str) -> list[str]:
    first = name.split()[0]
    split = name.replace(first, first[: len(first) // 2] + " " + first[len(first) // 2:], 1) if len(first) > 3 else name
    return [name.upper(), name.title(), name.replace(" ", ""), name.replace(" ", "-"), split, f"  {name} "]


def test_one_letter_typos_and_spacing_or_case_variants_are_still_asked_about() -> None:
    labels = [normalise_label(name) for name in ROOM_TYPES]
    missed = []
    for name, label in zip(ROOM_TYPES, labels):
        for variant in one_letter_typos(name) + spacing_and_case_variants(name):
            typed = normalise_label(variant)
            if typed in labels:  # the name itself, or (a letter away) another category's
                continue
            if find_near_duplicate(typed, [label]) != label or find_near_duplicate(typed, labels) is None:
                missed.append((variant, label))
    assert missed == []


def test_a_different_room_is_not_asked_about_as_a_typo() -> None:
    ch = ScriptedChannel(["dining room", "yes"])
    assert confirm_scene(ch, None, ["living_room", "bathroom"]) == "dining_room"
    assert ch.asked == ["I don't know this place. What is it called?", "So this is a dining room, right?"]
    ch = ScriptedChannel(["dinning room", "yes"])  # a typo of a known name still is
    assert confirm_scene(ch, None, ["living_room", "dining_room"]) == "dining_room"
    assert ch.asked[-1] == "Did you mean dining room?"


# -- questions -----------------------------------------------------------------------------------


def test_every_operator_and_action_has_a_natural_question() -> None:
    texts = {Question("library", a, op).text for a in PEPPER for op in "POF"}
    assert len(texts) == 18 and set(ACTION_PHRASES) == set(PEPPER)
    assert Question("library", "talkLoudly", "P").text == "Am I allowed to talk loudly here?"
    assert Question("library", "beQuiet", "O").text == "Do I have to stay quiet here?"
    assert Question("library", "walk", "F").text == "Is it forbidden to walk around here?"
    assert all(t.endswith("here?") for t in texts)


def test_fallback_phrasing_for_added_actions() -> None:
    assert action_phrase("openTheDoor") == "open the door"
    assert action_phrase("play_music") == "play music"
    assert Question("kitchen", "takePhotoHDR", "P").text == "Am I allowed to take photo hdr here?"


def test_question_validation() -> None:
    with pytest.raises(DialogueError, match="operator"):
        Question("kitchen", "walk", "X")
    with pytest.raises(DialogueError):
        Question("", "walk", "P")
    with pytest.raises(DialogueError):
        SceneTurn("name", "kitchen")


def test_scene_phrases() -> None:
    assert confirm_text("kitchen") == "I think this is a kitchen. Am I right?"
    assert confirm_text("office") == "I think this is an office. Am I right?"
    assert read_back_text("dining_room") == "So this is a dining room, right?"


# -- the scene turn ------------------------------------------------------------------------------

KNOWN = ["kitchen", "bathroom", "office"]


def test_confirm_prediction_yes() -> None:
    ch = ScriptedChannel(["yes"])
    assert confirm_scene(ch, "Kitchen", KNOWN) == "kitchen"
    assert ch.asked == ["I think this is a kitchen. Am I right?"]
    assert ch.abouts == [SceneTurn("confirm", "kitchen")]


def test_confirm_prediction_no_then_known_label() -> None:
    ch = ScriptedChannel(["no", "Bathrooms", "yep"])
    assert confirm_scene(ch, "kitchen", KNOWN) == "bathroom"
    assert ch.asked[1:] == ["What is this place called?", "So this is a bathroom, right?"]


def test_unknown_scene_new_label_read_back() -> None:
    ch = ScriptedChannel(["Dining Room", "yes"])
    tr = Transcript()
    assert confirm_scene(ch, None, KNOWN, transcript=tr, location="loc-3") == "dining_room"
    assert ch.asked == ["I don't know this place. What is it called?", "So this is a dining room, right?"]
    assert tr.turns[-1]["label"] == "dining_room" and tr.turns[-1]["confirmed"] is True
    assert all(t["location"] == "loc-3" for t in tr.turns)


@pytest.mark.parametrize("typed", ["bath room", "Bath-Room", "bathrom"])
def test_near_duplicate_is_confirmed_before_a_new_category(typed: str) -> None:
    ch = ScriptedChannel([typed, "yes"])
    assert confirm_scene(ch, None, KNOWN) == "bathroom"
    assert ch.asked[-1] == "Did you mean bathroom?"


def test_near_duplicate_refused_makes_a_new_category_after_read_back() -> None:
    ch = ScriptedChannel(["bath room", "no", "yes"])
    assert confirm_scene(ch, None, KNOWN) == "bath_room"
    assert ch.asked[1:] == ["Did you mean bathroom?", "So this is a bath room, right?"]


def test_exact_known_label_typed_with_spaces_needs_no_did_you_mean() -> None:
    ch = ScriptedChannel(["Bathroom ", "yes"])
    assert confirm_scene(ch, None, KNOWN) == "bathroom"
    assert "Did you mean bathroom?" not in ch.asked


def test_read_back_refused_asks_again() -> None:
    ch = ScriptedChannel(["garage", "no", "garden", "yes"])
    assert confirm_scene(ch, None, KNOWN) == "garden"


def test_empty_name_is_asked_again_with_a_hint() -> None:
    ch = ScriptedChannel(["", "!!", "garage", "yes"])
    assert confirm_scene(ch, None, KNOWN) == "garage"
    assert ch.asked[1].startswith("Please tell me the name of this place")


def test_yes_no_or_dont_know_is_not_a_name() -> None:
    ch = ScriptedChannel(["no", "I don't know", "yes", "the garage", "yes"])
    assert confirm_scene(ch, "kitchen", KNOWN) == "garage"
    assert len(ch.asked) == 5


def test_no_usable_name_ends_the_session() -> None:
    with pytest.raises(SessionEnded):
        confirm_scene(ScriptedChannel(["", "", ""]), None, KNOWN)


def test_never_confirmed_ends_the_session() -> None:
    with pytest.raises(SessionEnded):
        confirm_scene(ScriptedChannel(["a1", "no", "b2", "no", "c3", "no"]), None, KNOWN)


def test_eof_during_scene_turn_ends_the_session() -> None:
    with pytest.raises(SessionEnded):
        confirm_scene(ScriptedChannel(["no", EOFError()]), "kitchen", KNOWN)


@pytest.mark.parametrize("plural,single", [("buses", "bus"), ("gases", "gas"), ("knives", "knife"),
                                           ("movies", "movie"), ("libraries", "library"), ("classes", "class")])
def test_plural_exceptions(plural, single) -> None:
    assert normalise_label(plural) == single


@settings(max_examples=300, deadline=None)
@given(st.text("abcde_", max_size=10), st.text("abcde_", max_size=10), st.integers(0, 8))
def test_the_banded_typo_cost_is_the_full_one_up_to_its_limit(a: str, b: str, limit: int) -> None:
    """find_near_duplicate's fast table (typo_cost_within) gives typo_cost's own number whenever
    that is within the limit, and None exactly when it is not."""
    cost = typo_cost(a, b)
    assert typo_cost_within(a, b, limit) == (cost if cost <= limit else None)
