"""The page's "forget the last place" (issue 32 item 2): pressed on the page, after its
confirmation, it does what `normbot forget PLACE` does to the session's own KB and scene model
(the place's answers withdrawn in the evidence log, its increment out of the model, exactly),
both on disk before the 200; refused while the robot works, for another place, twice, without
the confirmation, and from another site's page."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterator

import numpy as np
import pytest

httpx = pytest.importorskip("httpx")
pytest.importorskip("starlette")

from agent.webview import forget_handler  # noqa: E402
from dialogue.web import WebParts, open_web  # noqa: E402
from knowledge import NormKB  # noqa: E402
from perception.cbclpr import CBCLPR  # noqa: E402
from run_helpers import wait_for  # noqa: E402
from test_web_browser import browser  # noqa: E402,F401  (the headless Chromium fixture)
from tests.test_knowledge_corrections import HISTORY, answer, same  # noqa: E402
from tests.test_perception_corrections import assert_same_state, learn, make  # noqa: E402

DIM = 16
LAST = "06-living"


@pytest.fixture
def tour() -> list[tuple[str, str, np.ndarray]]:
    """The places of HISTORY, each with a clip of the room it really is (as tests/test_cli_corrections.py)."""
    rng = np.random.default_rng(7)
    centres = {room: rng.normal(size=DIM) * 4.0 for room in ("kitchen", "bathroom", "living")}
    rooms = {"01-kitchen": "kitchen", "02-bathroom": "bathroom", "03-living": "living", "04-living": "living",
             "05-kitchen": "kitchen", "06-living": "living"}
    told: dict[str, str] = {}
    for place, context, *_ in HISTORY:
        told.setdefault(place, context)
    return [(p, told[p], centres[rooms[p]] + 0.4 * rng.normal(size=(12, DIM))) for p in rooms]


@pytest.fixture
def session(tmp_path: Path, tour: list) -> Iterator[tuple[WebParts, Any, Any]]:
    """A session's page after its six places: the KB (written ahead to the state folder) and the
    scene model it learned, the page offering to forget the last place."""
    folder = tmp_path / "state"
    folder.mkdir()
    state = SimpleNamespace(kb=folder / "kb.yaml", model=folder / "model.npz")
    kb = NormKB()
    kb.write_ahead(state.kb)
    answer(kb, HISTORY)
    kb.save(state.kb)
    model = learn(make(), tour)
    model.save(str(state.model))
    agent = SimpleNamespace(kb=kb, model=model, state=state)
    handler = forget_handler(agent)
    with open_web(kb=kb, port=0, keyboard=False, write=lambda text: None) as web:
        web.page.last_place.offer(handler)
        web.page.show_curve([{"location": p, "label": label, "new": None, "prediction": None,
                              "prediction_right": None, "settled": 0.0, "questions": 1} for p, label, _ in tour])
        yield web, state, handler


def post(web: WebParts, body: Any, **headers: str) -> httpx.Response:
    return httpx.post(f"http://127.0.0.1:{web.server.port}/api/forget", json=body, headers=headers)


def unchanged(state: Any, tour: list) -> None:
    original = NormKB()
    answer(original, HISTORY)
    same(NormKB.load(state.kb), original)
    assert NormKB.load(state.kb).corrections.made() == []
    assert_same_state(CBCLPR.load(str(state.model)), learn(make(), tour))


def forgotten(state: Any, tour: list, correction: str) -> None:
    """The folder as `normbot forget LAST` leaves it: as if the place had never been visited,
    its answers still in the log, withdrawn by one correction record."""
    fixed = NormKB()
    answer(fixed, [h for h in HISTORY if h[0] != LAST])
    kb = NormKB.load(state.kb)
    same(kb, fixed)
    assert len(kb.log.records()) == len(HISTORY) + 1  # withdrawn, not deleted
    assert [(c["id"], c["kind"], c["subject"], c["holds"]) for c in kb.corrections.made()] == [(correction, "forget", LAST, True)]
    model = CBCLPR.load(str(state.model))
    assert_same_state(model, learn(make(), [t for t in tour if t[0] != LAST]))
    assert [(c["kind"], c["place"], c["ref"]) for c in model.corrections()] == [("forget", LAST, correction)]


def test_the_last_place_is_forgotten_from_the_page_as_normbot_forget_does(session: Any, tour: list) -> None:
    web, state, _ = session
    assert web.view.get("forget") == {"place": LAST, "label": "living_room", "offered": True, "ready": False,
                                      "forgotten": None}
    busy = post(web, {"place": LAST, "confirm": True})  # the robot is at work: nothing changes under it
    assert busy.status_code == 409 and busy.json()["status"] == "busy"
    web.page.show_prompt("Take me to the next place and press Enter:")  # it waits at its keyboard now
    assert web.view.get("forget")["ready"] is True
    assert post(web, {"place": LAST}).status_code == 400  # no confirmation
    assert post(web, {"place": "05-kitchen", "confirm": True}).json()["status"] == "stale"  # not the last place
    assert post(web, {"place": LAST, "confirm": True}, origin="http://evil.example").status_code == 403
    form = httpx.post(f"http://127.0.0.1:{web.server.port}/api/forget", data={"place": LAST, "confirm": "true"})
    assert form.status_code == 415  # a cross-site form cannot send JSON
    unchanged(state, tour)
    done = post(web, {"place": LAST, "confirm": True})
    assert done.status_code == 200 and done.json()["status"] == "forgotten"
    forgotten(state, tour, done.json()["correction"])  # on disk before the 200
    assert web.view.get("forget")["forgotten"] == done.json()["correction"]
    assert web.view.get("forget")["ready"] is False
    again = post(web, {"place": LAST, "confirm": True})
    assert again.status_code == 409 and again.json()["status"] == "already-forgotten"
    forgotten(state, tour, done.json()["correction"])  # once


def test_the_robot_goes_back_to_work_only_after_a_forget_in_flight(session: Any) -> None:
    """The Enter that ends the robot's wait waits for a forget being written: the KB and the
    model never change under the robot's feet."""
    import threading

    web, _, real = session
    last = web.page.last_place
    web.page.show_summary({"outcome": "finished"})  # type: ignore[typeddict-item]
    started, release = threading.Event(), threading.Event()

    def slow(place: str) -> str:
        started.set()
        assert release.wait(10)
        return real(place)

    last.offer(slow)
    replies: list[httpx.Response] = []
    sender = threading.Thread(target=lambda: replies.append(post(web, {"place": LAST, "confirm": True})))
    sender.start()
    assert started.wait(10)
    back = threading.Thread(target=web.page.show_prompt, args=(None,))  # the robot goes back to work
    back.start()
    back.join(0.3)
    assert back.is_alive()  # it waits for the forget
    release.set()
    back.join(10)
    sender.join(10)
    assert not back.is_alive() and replies[0].status_code == 200


def test_the_page_asks_before_it_forgets_and_stays_accessible(session: Any, tour: list, browser: Any) -> None:
    """In a browser: the button, its confirmation (Keep it, then Forget it), the note, no
    serious or critical axe violation at either size."""
    from test_web_states import axe_violations, size

    web, state, _ = session
    driver = browser
    try:
        web.page.show_summary({"outcome": "finished", "places": 6, "questions": 9, "norms_new": 7, "norms": 7,
                               "recognised": 0, "guessed": 0, "visits": [], "earlier": 6, "disagreements": []})
        driver.get(web.server.url)

        def shown(element_id: str) -> bool:
            return "hidden" not in (driver.find_element("id", element_id).get_attribute("class") or "")

        wait_for(lambda: shown("forget"), 20, "the forget button")
        button = driver.find_element("id", "forget")
        assert button.text == "Forget place 6 (living)"
        button.click()
        wait_for(lambda: shown("forgetask"), 5, "the confirmation")
        assert "Forget place 6 (living) (told: living room)?" in driver.find_element("id", "forgetq").text
        for which in ("phone", "tablet"):
            size(driver, which)
            assert axe_violations(driver) == [], which
        driver.find_element("id", "forgetno").click()  # kept: nothing sent
        wait_for(lambda: shown("forget") and not shown("forgetask"), 5, "the button again")
        unchanged(state, tour)
        driver.find_element("id", "forget").click()
        driver.find_element("id", "forgetyes").click()
        wait_for(lambda: shown("forgetnote") and "Forgotten" in driver.find_element("id", "forgetnote").text, 20,
                 "the note")
        correction = web.view.get("forget")["forgotten"]
        assert correction and correction in driver.find_element("id", "forgetnote").text
        forgotten(state, tour, correction)
        assert not shown("forget")
        for which in ("phone", "tablet"):
            size(driver, which)
            assert axe_violations(driver) == [], which
    finally:
        driver.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})


def test_a_session_built_for_the_web_offers_it_on_its_own_kb(tmp_path: Path) -> None:
    """build_agent wires the page's forgetting to the session's own KB (here without a scene
    model: its norms alone are corrected), written to the state folder before the 200."""
    from agent.factory import AgentOptions, WebOptions, build_agent

    folder = tmp_path / "state"
    options = AgentOptions(channel="web", web=WebOptions("127.0.0.1", 0), say=lambda text: None, state=folder)
    with build_agent(options) as built:
        web, kb = built.web, built.agent.kb
        assert web.view.get("forget")["offered"] is True
        kb.add_context("kitchen")
        kb.add_answer("kitchen", "walk", "P", True, location="01-kitchen")
        kb.add_answer("kitchen", "talkLoudly", "P", False, location="01-kitchen")
        web.page.show_curve([{"location": "01-kitchen", "label": "kitchen", "new": True, "prediction": "unknown",
                              "prediction_right": True, "settled": 0.33, "questions": 2}])
        web.page.show_summary({"outcome": "finished"})  # type: ignore[typeddict-item]
        done = post(web, {"place": "01-kitchen", "confirm": True})
        assert done.status_code == 200, done.text
        on_disk = NormKB.load(folder / "kb.yaml")
        assert [(c["kind"], c["subject"]) for c in on_disk.corrections.made()] == [("forget", "01-kitchen")]
        assert not on_disk.read.has_evidence("kitchen", "walk", "P")  # withdrawn, as if never answered
        assert len(on_disk.log.records()) == 3  # nothing deleted
