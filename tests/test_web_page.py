"""What the page is given for each state a person meets, over HTTP against the real server: the
names to tap for a place, the next place while the robot looks around, the session's summary
(a reload sees it too, and no answer is taken after it), and the page that tells an old address
from a new session's. The page itself, in a browser: tests/test_web_browser.py."""

from __future__ import annotations

from typing import Iterator

import json
import pytest

pytest.importorskip("starlette")
httpx = pytest.importorskip("httpx")

from agent.loop import VisitReport  # noqa: E402
from agent.webview import WebView  # noqa: E402
from dialogue import Question, ScriptedChannel  # noqa: E402
from dialogue.questions import SceneTurn  # noqa: E402
from dialogue.web import WebParts, open_web  # noqa: E402
from dialogue.web.summary import COMMON_ROOMS, room_types  # noqa: E402
from knowledge import NormKB  # noqa: E402
from test_web_channel import Asking, Events, base, open_question, post  # noqa: E402
from run_helpers import wait_for  # noqa: E402


@pytest.fixture()
def web() -> Iterator[WebParts]:
    channel = open_web(ScriptedChannel(), port=0, keyboard=False, kb=NormKB(), write=lambda text: None)
    yield channel
    channel.close()


def test_the_room_types_are_the_packaged_vocabulary() -> None:
    from importlib.resources import files

    rooms = room_types()
    lines = files("dialogue").joinpath("room_types.txt").read_text(encoding="utf-8").splitlines()
    assert len(rooms) == 161 == sum(1 for line in lines if line.strip() and not line.startswith("#"))
    assert not any(r.startswith("#") for r in rooms) and len(set(rooms)) == len(rooms)
    assert {"bathroom", "living room", "arena (hockey)"} <= set(rooms)
    assert set(COMMON_ROOMS) <= set(rooms)  # the first taps offered are words of the vocabulary


def test_a_name_question_offers_the_known_places_and_the_room_types(web: WebParts) -> None:
    assert web.page.kb is not None
    web.page.kb.add_context("bathroom")
    web.page.begin_place("02-upstairs")
    asking = Asking(web.ask_about, "What is this place called?", SceneTurn("name"))
    q = open_question(web)
    assert q["labels"] == ["bathroom"] and "rooms" not in q and q["common"] == list(COMMON_ROOMS)
    assert httpx.get(base(web) + "/api/state").json()["rooms"] == {"rooms": list(room_types())}  # sent once
    assert len(json.dumps(q)) < 1000  # a name question is small: the 161 room types are not in it
    assert q["place"] == "02-upstairs"  # the page tells this question from the next place's
    assert post(web, q["id"], "living room").status_code == 200  # a tapped room type is a reply like a typed one
    assert asking.join() == "living room"
    asking = Asking(web.ask_about, "Am I allowed to walk around here?", Question("living_room", "walk"))
    q = open_question(web, not_id=q["id"])
    assert "rooms" not in q and q["place"] == "02-upstairs"  # a yes/no question carries no vocabulary
    assert post(web, q["id"], "yes").status_code == 200
    asking.join()


def test_the_next_place_replaces_the_last_ones_place_and_keeps_its_decisions_named(web: WebParts) -> None:
    import numpy as np

    web.page.show_location({"id": "01-kitchen", "prediction": "unknown", "distance": None, "label": "kitchen", "new": True})
    web.page.show_frame(np.zeros((4, 4, 3), np.uint8))
    web.page.show_decisions({"location": "01-kitchen", "context": "kitchen", "items": [{"action": "walk"}]})
    web.page.begin_place("02-office")
    state = httpx.get(base(web) + "/api/state").json()
    assert state["location"]["id"] == "02-office" and state["location"]["label"] is None
    # the last place's reasons stay readable, named as its own; its frame is named as its own too
    assert state["decisions"] == {"location": "01-kitchen", "context": "kitchen", "items": [{"action": "walk"}]}
    assert state["frame"]["place"] == "01-kitchen"
    assert state["status"]["text"] == "Looking around the next place"


def test_the_summary_counts_the_session_and_ends_the_answers(web: WebParts) -> None:
    kb = web.page.kb
    assert kb is not None
    kb.add_answer("attic", "walk", "P", True)  # known before the session
    view = WebView(web.page, kb, questions=lambda: web.channel.answered)
    kb.add_context("kitchen")
    for action, answer in (("talkLoudly", False), ("walk", True)):
        kb.add_answer("kitchen", action, "P", answer, location="01")
    first = VisitReport("01", prediction="unknown", label="kitchen", new_category=True,
                        questions=[(Question("kitchen", "talkLoudly"), False), (Question("kitchen", "walk"), True),
                                   (Question("kitchen", "watch"), None)])
    second = VisitReport("02", prediction="office", label="kitchen", questions=[])
    view.reported(first)
    view.reported(second)
    page = Events(web)
    for reply in ("no", "yes", "I don't know"):  # the person's answers (the channel counts them)
        asking = Asking(web.ask_about, "Am I allowed to talk loudly here?", Question("kitchen", "talkLoudly"))
        q = open_question(web, not_id=None if reply == "no" else q["id"])
        assert post(web, q["id"], reply).status_code == 200
        asking.join()
    asking = Asking(web.ask_about, "Am I allowed to watch what is going on here?", Question("kitchen", "watch"))
    q = open_question(web, not_id=q["id"])
    view.finish("interrupted")
    summary = httpx.get(base(web) + "/api/state").json()["summary"]  # what a reload shows
    assert summary["outcome"] == "interrupted"
    assert (summary["places"], summary["questions"], summary["norms_new"], summary["norms"]) == (2, 3, 2, 3)
    assert (summary["recognised"], summary["guessed"]) == (1, 2)  # new and said so; a kitchen taken for an office
    assert [v["right"] for v in summary["visits"]] == [True, False]
    late = post(web, q["id"], "yes")
    assert late.status_code == 409 and late.json()["status"] == "closed"  # over: no answer is taken
    with pytest.raises(Exception):
        asking.join()
    web.close()
    wait_for(lambda: page.parts and page.parts[-1][0] == "end", 5, "the end of the page's stream")
    names = [part for part, _ in page.parts]
    assert names.index("summary", names.index("session") + 1) < names.index("end")  # the summary, then the end
    with pytest.raises(ValueError):
        view.summary("exploded")


def test_an_old_address_gets_a_page_that_says_to_open_the_new_one() -> None:
    channel = open_web(ScriptedChannel(), host="127.0.0.1", require_token=True, port=0, keyboard=False,
                         write=lambda text: None)
    with channel:
        url = f"http://127.0.0.1:{channel.server.port}"
        page = httpx.get(url + "/", params={"token": "an-earlier-sessions-token"})
        assert page.status_code == 403 and page.headers["content-type"].startswith("text/html")
        assert "Ask the robot's operator for the new address" in page.text
        import base64
        import hashlib
        import re

        style = re.search(r"<style>(.*?)</style>", page.text, re.S).group(1)  # type: ignore[union-attr]
        allowed = "'sha256-" + base64.b64encode(hashlib.sha256(style.encode()).digest()).decode() + "'"
        assert allowed in page.headers["content-security-policy"]  # its own CSP lets its style in
        api = httpx.get(url + "/api/state", params={"token": "an-earlier-sessions-token"})
        assert api.status_code == 403 and api.headers["content-type"].startswith("text/plain")
        assert httpx.get(url + "/", params={"token": channel.server.token}).status_code == 200


def test_a_long_session_sends_a_bounded_curve_and_summary_but_counts_every_place() -> None:
    from agent.webview import CURVE_POINTS, SUMMARY_VISITS

    kb = NormKB()
    shown: dict[str, object] = {}

    class Page:  # what the agent shows, kept as the page would last see it
        def refresh_table(self) -> None:
            pass

        def show_curve(self, points: list) -> None:
            shown["curve"] = points

        def show_status(self, text: str) -> None:
            pass

        def show_summary(self, summary: dict) -> None:
            shown["summary"] = summary

    view = WebView(Page(), kb)
    n = CURVE_POINTS + 50
    for i in range(n):
        view.reported(VisitReport(f"{i:04d}", prediction="kitchen" if i % 2 else "office", label="kitchen"))
    assert len(shown["curve"]) == CURVE_POINTS and shown["curve"][-1]["location"] == f"{n - 1:04d}"  # type: ignore[index]
    view.finish("finished")
    summary = shown["summary"]
    assert isinstance(summary, dict)
    assert (summary["places"], summary["guessed"], summary["recognised"]) == (n, n, n // 2)
    assert len(summary["visits"]) == SUMMARY_VISITS and summary["earlier"] == n - SUMMARY_VISITS


def test_each_change_is_encoded_once_for_every_page() -> None:
    import json

    from dialogue.web.view import LiveView

    view = LiveView()
    view.set("table", {"operators": {"P": {"contexts": ["kitchen"]}}})
    first = view.message("table")
    assert view.message("table") is first  # a second page gets the same text, not a second encoding
    assert json.loads(first) == {"part": "table", "data": {"operators": {"P": {"contexts": ["kitchen"]}}}}
    view.set("table", {"operators": {}})
    assert json.loads(view.message("table"))["data"] == {"operators": {}}  # a change is sent as it is now
    view.log("robot", "hello")
    view.log("human", "yes")
    assert [line["text"] for line in json.loads(view.message("log"))["data"]] == ["hello", "yes"]


def test_the_summary_stays_served_until_enter_or_close_while_a_page_shows_it() -> None:
    import asyncio
    import threading
    import time

    from agent.commands.run import linger_on_page
    from dialogue.web.board import AnswerBoard
    from dialogue.web.view import LiveView

    class Keyboard:
        def __init__(self, hold: bool, lines: list[str | None]) -> None:
            self.hold, self.lines, self.prompts = hold, lines, []  # hold: lines from a pipe

        def read_line(self, prompt: str, stop: threading.Event | None = None) -> str:
            self.prompts.append(prompt)
            line = self.lines.pop(0)
            if line is None:
                raise EOFError("end of input at the keyboard")
            return line

    class Page:
        def __init__(self) -> None:
            self.view = LiveView()

    class Web:  # the parts of the web channel that linger_on_page uses
        def __init__(self, keyboard: Keyboard | None) -> None:
            self.keyboard, self.board, self.page = keyboard, AnswerBoard(), Page()

    for outcome in ("finished", "ended", "lost", "failed"):  # at a terminal: until Enter (or Close)
        web = Web(Keyboard(False, [""]))
        linger_on_page(web, outcome)
        assert web.keyboard.prompts == ["normbot: the page shows the session's summary; press Enter (or Close on "
                                        "the page) to end. "]
    web = Web(Keyboard(False, [""]))
    linger_on_page(web, "interrupted")  # Ctrl-C: the operator asked to stop now
    assert web.keyboard.prompts == []
    web = Web(Keyboard(False, [None]))  # end of input ends the wait
    linger_on_page(web, "finished")
    for keyboard in (None, Keyboard(True, [])):  # no terminal, no page: nothing to wait for
        began = time.monotonic()
        linger_on_page(Web(keyboard), "finished", linger_s=5)
        assert time.monotonic() - began < 0.5
    loop = asyncio.new_event_loop()
    try:
        web = Web(None)  # no terminal, a page watching: until the page's Close ...
        web.page.view.subscribe(loop)
        threading.Timer(0.4, web.board.dismissed.set).start()
        began = time.monotonic()
        linger_on_page(web, "finished", linger_s=10)
        assert 0.35 < time.monotonic() - began < 3
        web = Web(Keyboard(True, []))  # ... or at most linger_s
        web.page.view.subscribe(loop)
        began = time.monotonic()
        linger_on_page(web, "ended", linger_s=0.5)
        assert 0.45 < time.monotonic() - began < 3
    finally:
        loop.close()
