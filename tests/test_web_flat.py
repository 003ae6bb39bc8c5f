"""The page's costs per place do not grow with the places the robot knows (flat in history): its
norm table shows the latest places and the one the robot is at, and says how many more there are;
the learning curve's settled share is taken over the latest SETTLED_PLACES places; the count of
the norms known (a web session's start and end) comes from counts kept as answers came in."""

from __future__ import annotations

import random
from typing import Any

from knowledge import NormKB, PEPPER_ACTIONS
from test_web_browser import browser, text  # noqa: F401
from run_helpers import wait_for


def many(n: int) -> NormKB:
    kb = NormKB("adaptive")
    rng = random.Random(n)
    for i in range(n):
        for a in rng.sample(PEPPER_ACTIONS, 2):
            kb.add_answer(f"room {i}", a, "P", rng.random() < 0.8, source="ann")
    return kb


def test_the_table_shows_the_latest_places_and_the_one_the_robot_is_at() -> None:
    from dialogue.web.summary import TABLE_PLACES, table_view

    kb = many(40)
    table = table_view(kb)["operators"]["P"]
    assert table["contexts"] == [f"room {i}" for i in range(40 - TABLE_PLACES, 40)]
    assert table["more"] == 40 - TABLE_PLACES and all(len(r["cells"]) == TABLE_PLACES for r in table["rows"])
    here = table_view(kb, "room 3")["operators"]["P"]  # back at an old place: it is shown, first
    assert here["contexts"][0] == "room 3" and len(here["contexts"]) == TABLE_PLACES
    assert here["contexts"][1:] == [f"room {i}" for i in range(40 - TABLE_PLACES + 1, 40)]
    small = table_view(many(5))["operators"]["P"]  # a short tour: every place, nothing more
    assert len(small["contexts"]) == 5 and small["more"] == 0


def test_the_settled_share_is_the_latest_places_share() -> None:
    from agent.reasoner import Status, decide
    from agent.webview import SETTLED_PLACES, settled_share

    kb = many(SETTLED_PLACES + 30)
    latest = kb.read.contexts[-SETTLED_PLACES:]
    want = sum(d.status is not Status.UNCERTAIN for c in latest for d in decide(kb, {c: 1.0}).values())
    assert settled_share(kb) == want / (SETTLED_PLACES * len(kb.read.actions))


def test_a_place_on_the_page_reads_as_many_places_whatever_the_kb_holds(tmp_path) -> None:
    """The table and the curve of one place read the same number of places of a KB read one
    context at a time (knowledge/shards.py) at 100 places as at 600."""
    from agent.webview import SETTLED_PLACES, norms_known, settled_share
    from dialogue.web.summary import TABLE_PLACES, table_view

    for n in (100, 600):
        path = tmp_path / f"kb{n}.yaml"
        many(n).save(path)
        kb = NormKB.load(path)
        unread = len(kb.read.view.shards.raw)
        assert norms_known(kb) == 2 * n  # a web session's start and end: no place read
        assert len(kb.read.view.shards.raw) == unread
        table_view(kb, "room 7")
        settled_share(kb)
        read = unread - len(kb.read.view.shards.raw)
        assert read <= max(SETTLED_PLACES, TABLE_PLACES) + 1


def test_the_page_says_how_many_more_places_there_are(browser: Any) -> None:  # noqa: F811
    from dialogue.web import open_web
    from dialogue.web.summary import TABLE_PLACES

    kb = many(20)
    web = open_web(port=0, keyboard=False, kb=kb, write=lambda words: None)
    try:
        web.page.refresh_table()
        browser.get(web.server.url)
        wait_for(lambda: browser.find_elements("css selector", "#table td[data-context='room 19']"), 20, "the norm table")
        assert not browser.find_elements("css selector", "#table td[data-context='room 0']")
        assert browser.find_element("id", "legend-more").is_displayed()
        assert f"I know {20 - TABLE_PLACES} more (normbot kb show lists them all)" in text(browser, "legend-more")
    finally:
        web.close()


def test_the_first_question_at_an_old_place_shows_that_place_in_the_table() -> None:
    """Review of 1bf9c5c: the publisher refreshed the table before it settled the place's name
    from the question, so the first norm question at a place outside the latest ones showed a
    table without the place it asks about (until the next question)."""
    from dialogue.questions import Question
    from dialogue.web import AnswerBoard, LiveView, PagePublisher
    from dialogue.web.summary import TABLE_PLACES

    kb = many(TABLE_PLACES + 8)
    view, board = LiveView(), AnswerBoard()
    page = PagePublisher(view, board, kb)
    page.begin_place("back-at-room-3")  # the place's name is not known yet
    page.question("May I walk here?", Question("room 3", "walk", "P"))
    assert view.get("location")["label"] == "room 3"
    assert view.get("table")["operators"]["P"]["contexts"][0] == "room 3"


def test_the_page_says_how_many_more_places_there_are_when_the_latest_have_no_norm(browser: Any) -> None:  # noqa: F811
    """Review of 1bf9c5c: where none of the latest places has a norm yet (no answer there, a
    don't-know), the page said "Nothing learned yet." and hid how many more places it knows,
    though it knows norms of them."""
    from dialogue.web import open_web
    from dialogue.web.summary import TABLE_PLACES

    kb = many(20)
    for i in range(TABLE_PLACES):
        kb.add_context(f"bare {i}")
    web = open_web(port=0, keyboard=False, kb=kb, write=lambda words: None)
    try:
        web.page.refresh_table()
        browser.get(web.server.url)
        wait_for(lambda: browser.find_element("id", "legend-more").is_displayed(), 20, "the count of the other places")
        assert "I know 20 more (normbot kb show lists them all)" in text(browser, "legend-more")
        assert "Nothing learned yet." not in text(browser, "table")
    finally:
        web.close()
