"""Issue 30 item 1 on the page: a cell of the norm table that rests on a new place's prior alone
says so ("~", and where the prior comes from, in words under the table), as `kb show` does."""

from __future__ import annotations

from typing import Any

from test_knowledge_prior import household, with_new
from test_web_browser import browser, missing, text  # noqa: F401
from run_helpers import wait_for
from test_web_states import axe_violations


def test_the_page_table_says_which_cells_rest_on_a_prior_and_where_it_comes_from() -> None:
    from dialogue.web.summary import table_view

    kb = household()
    with_new(kb, "nursery", {"bedroom": 0.6, "office": 0.4})
    kb.add_answer("nursery", "walk", "P", True, source="ann")
    table = table_view(kb)["operators"]["P"]
    column = table["contexts"].index("nursery")
    cells = {row["action"]: row["cells"][column] for row in table["rows"]}
    assert cells["listen"]["text"].endswith("~") and cells["listen"]["prior"] == "like the bedroom and the office"
    assert cells["walk"]["prior"] is None  # answered there: its own
    known = table["contexts"].index("bedroom")
    assert all(row["cells"][known]["prior"] is None for row in table["rows"])  # a known place: no prior


def test_the_page_marks_the_prior_cells_and_names_the_places_they_come_from(browser: Any) -> None:  # noqa: F811
    from dialogue.web import open_web

    kb = household()
    with_new(kb, "nursery", {"bedroom": 0.6, "office": 0.4})
    kb.add_answer("nursery", "walk", "P", True, source="ann")
    web = open_web(port=0, keyboard=False, kb=kb, write=lambda text: None)
    try:
        web.page.refresh_table()
        browser.get(web.server.url)
        cell = "#table td[data-context='nursery'][data-action='listen']"
        wait_for(lambda: browser.find_elements("css selector", cell), 20, "the norm table")
        listen = browser.find_element("css selector", cell)
        assert listen.text.endswith(" ~") and "like the bedroom and the office" in listen.get_attribute("title")
        walk = browser.find_element("css selector", "#table td[data-context='nursery'][data-action='walk']")
        assert not walk.text.endswith("~")
        legend = browser.find_element("id", "legend-prior")
        assert legend.is_displayed()
        assert "nursery: like the bedroom and the office" in text(browser, "legend-prior")
        assert axe_violations(browser) == []  # the mark and its legend are read as well as seen
    finally:
        web.close()
