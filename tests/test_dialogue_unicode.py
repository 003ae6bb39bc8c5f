"""Replies and place names in any script (issue 10, item 1): letters are letters, so "Küche" is
neither "k" (yes) nor a refused name, and a reply that is not understood is asked again."""

from __future__ import annotations

import pytest

from dialogue import Question, ScriptedChannel, ScriptedPolicy, Transcript, ask_norms, confirm_scene, parse_reply
from knowledge import NormKB


@pytest.mark.parametrize("text", ["Küche", "Nähzimmer", "Bücherei", "Ku\u0308che", "кухня", "रसोई", "Yatak odası"])
def test_a_word_in_any_script_is_not_yes_or_no(text):
    assert parse_reply(text) is None  # "Küche" was YES ("k"), "Nähzimmer" NO ("n")


def test_unicode_place_names_are_names_and_an_unknown_reply_is_asked_again_not_counted():
    channel = ScriptedChannel(["Küche", "yes", "Nähzimmer", "yes"])
    transcript = Transcript()
    assert confirm_scene(channel, None, [], transcript=transcript) == "küche"  # was refused as a "yes"
    kb = NormKB()
    out = ask_norms(channel, kb, "küche", ScriptedPolicy([("walk", "P")]), budget=1, transcript=transcript)
    assert out == [(Question("küche", "walk", "P"), True)]  # "Nähzimmer" was taken as "no"
    turn = next(t for t in transcript.turns if t["text"] == "Nähzimmer")
    assert turn["answer"] is None and turn["understood"] is False
    assert [e.answer for e in kb.read.evidence] == [True] and channel.remaining == 0
    assert "Please answer yes, no" in channel.asked[-1]
    assert confirm_scene(ScriptedChannel(["Ku\u0308che", "yes"]), None, []) == "küche"  # one form, NFC or not

