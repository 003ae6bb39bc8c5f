"""The agent's side of the web channel: camera frames to the page, the learning curve, and
Pepper's tablet (ALTabletService on the simulated Pepper, over a real qi connection)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from agent.loop import Visit, VisitReport
from agent.session import Place
from agent.webview import FrameTap, WebView, curve_point, hide_from_tablet, settled_share, show_on_tablet
from knowledge import NormKB
from normbot.errors import RobotError
from perception.types import Frame


class Page:
    """Stands in for the page's publisher and server: records what the agent shows."""

    def __init__(self, url: str | None = "http://10.0.0.5:8080/?token=t") -> None:
        self.frames: list[np.ndarray] = []
        self.shown: list[tuple[str, Any]] = []
        self.host, self._url = "0.0.0.0", url
        self.asked_towards: list[str] = []

    def show_frame(self, image: np.ndarray) -> None:
        self.frames.append(image)

    def url_towards(self, peer: str) -> str | None:
        self.asked_towards.append(peer)
        return self._url

    def __getattr__(self, name: str) -> Any:  # watch_kb, show_location, show_decisions, ...
        return lambda *args: self.shown.append((name, args[0] if args else None))


class Source:
    name = "colours"

    def frames(self) -> Any:
        for k in range(3):
            yield Frame(image=np.full((4, 6, 3), 80 * k, np.uint8), t=float(k), origin="test")


def test_the_page_sees_the_last_frame_of_each_capture() -> None:
    from agent.robots.sim import SimRobot

    page, statuses = Page(), []
    robot = FrameTap(SimRobot(Source()), page.show_frame, statuses.append)
    frames = robot.capture(1.5, 2.0)
    assert len(frames) == 3 and len(page.frames) == 1 and page.frames[0] is frames[-1].image
    assert statuses == ["looking around (1.5 s head sweep)"]
    robot.watch(1.0)
    assert len(page.frames) == 2
    robot.say("hello")  # everything else is the robot's own
    assert robot.actions_log[-1]["action"] == "say"


def test_a_robot_with_a_frame_hook_streams_every_frame() -> None:
    class Camera:
        on_frame = None

        def capture(self, duration_s: float, fps: float, sweep: bool = True, on_frame=None) -> list[Frame]:
            frames = [Frame(image=np.zeros((2, 2, 3), np.uint8), t=0.0, origin="x") for _ in range(4)]
            for f in frames:
                self.on_frame(f)  # type: ignore[misc]
            return frames

    page = Page()
    FrameTap(Camera(), page.show_frame).capture(2.0, 2.0)
    assert len(page.frames) == 4


def test_the_learning_curve_after_each_place() -> None:
    kb = NormKB(rule="paper")
    assert settled_share(kb) == 0.0
    kb.add_context("kitchen")
    for action in ("talkLoudly", "walk", "watch"):
        kb.add_answer("kitchen", action, "P", action != "watch", location="l1")
    first = VisitReport("l1", prediction="unknown", label="kitchen", new_category=True)
    point = curve_point(first, kb)
    assert point["prediction_right"] is True and point["settled"] == pytest.approx(3 / 6)
    again = VisitReport("l2", prediction="office", label="kitchen")
    assert curve_point(again, kb)["prediction_right"] is False
    resumed = VisitReport("l3", label="kitchen")  # nothing was guessed
    assert curve_point(resumed, kb)["prediction_right"] is None
    page = Page()
    view = WebView(page, kb)
    view.place_done(Place(Visit("l1")), first)  # a session listener: the place is done
    assert view.curve[0]["location"] == "l1"
    assert ("show_curve", view.curve) in page.shown


def test_the_page_goes_to_the_tablet_where_the_tablet_can_reach_it() -> None:
    class Robot:
        def __init__(self, fail: bool = False) -> None:
            self.fail, self.shown = fail, []

        def show_webview(self, url: str) -> bool:
            if self.fail:
                raise RobotError("ALTabletService: no such service")
            self.shown.append(url)
            return True

        def hide_webview(self) -> None:  # a robot that shows a page closes it too (ShowsWebview)
            self.shown.clear()

    warnings: list[str] = []
    robot = Robot()
    assert show_on_tablet(robot, Page(), "tcp://10.0.0.9:9559", warnings.append) == "http://10.0.0.5:8080/?token=t"
    assert robot.shown == ["http://10.0.0.5:8080/?token=t"] and not warnings
    unreachable = Page(url=None)
    assert show_on_tablet(Robot(), unreachable, "tcp://10.0.0.9:9559", warnings.append) is None
    assert unreachable.asked_towards == ["10.0.0.9"] and "--web-host" in warnings[-1]
    assert show_on_tablet(Robot(fail=True), Page(), "tcp://10.0.0.9:9559", warnings.append) is None
    assert "open http://10.0.0.5:8080/?token=t on a phone" in warnings[-1]
    assert show_on_tablet(object(), Page(), "tcp://10.0.0.9:9559", warnings.append) is None  # no tablet


def test_a_loopback_page_is_not_offered_to_a_remote_tablet() -> None:
    pytest.importorskip("starlette")
    from dialogue import ScriptedChannel
    from dialogue.web import open_web

    with open_web(ScriptedChannel(), port=0, keyboard=False) as web:
        assert web.server.url_towards("127.0.0.1") == web.server.url  # sim-pepper on this machine: its tablet is here too
        assert web.server.url_towards("10.0.0.9") is None  # no probe is made for it


def test_sim_pepper_records_what_its_tablet_shows(tmp_path: Any) -> None:
    pytest.importorskip("qi")
    from agent.robots.naoqi_sim import SimPepperServer
    from agent.robots.pepper import PepperRobot

    # strict_tablet=False: this tablet shows the loopback page a real one refuses (test_pepper_robot_ways)
    with SimPepperServer(listen_url="tcp://127.0.0.1:0", time_scale=0.0, strict_tablet=False) as server:
        robot = PepperRobot(server.url, connect_timeout_s=5.0)
        robot.setup()
        try:
            assert robot.show_webview("http://127.0.0.1:8080/?token=abc") is True
            assert robot.call("ALTabletService", "getCurrentUrl") == "http://127.0.0.1:8080/?token=abc"
            hide_from_tablet(robot)
            assert robot.call("ALTabletService", "getCurrentUrl") == ""
            log = json.loads(robot.call("NormbotSim", "getLog"))
        finally:
            robot.close()
    tablet = [(e["method"], e["args"]) for e in log if e["service"] == "ALTabletService"]
    assert tablet == [("showWebview", {"url": "http://127.0.0.1:8080/?token=abc"}), ("hideWebview", {})]
    assert [e["method"] for e in robot.actions_log if e["action"] == "tablet"] == ["showWebview", "hideWebview"]


def test_on_pepper_a_spoken_answer_races_the_page_and_the_keyboard() -> None:
    """`normbot run --robot pepper --speech --channel web`: Pepper listens after each yes/no
    question while the page is open; whichever is first counts, and an answer on the page stops
    the listening at once (the robot does not hear its next question as an answer)."""
    import threading
    import time

    pytest.importorskip("qi")
    pytest.importorskip("starlette")
    httpx = pytest.importorskip("httpx")
    from agent.robots.naoqi_sim import SimPepperServer
    from agent.robots.pepper import PepperRobot
    from agent.robots.pepper_channel import PepperChannel
    from dialogue import Question
    from dialogue.web import open_web

    walk, watch = Question("kitchen", "walk", "P"), Question("kitchen", "watch", "P")
    written: list[str] = []
    with SimPepperServer(listen_url="tcp://127.0.0.1:0", time_scale=0.0) as server:
        robot = PepperRobot(server.url, connect_timeout_s=5.0)
        robot.setup()
        try:
            pepper = PepperChannel(robot, speech=True, timeout_s=60.0, print_fn=lambda text: None)
            with open_web(pepper, port=0, keyboard=False, listen=pepper.listen, write=written.append) as web:
                state = f"http://127.0.0.1:{web.server.port}/api/state"
                server.hear("no")  # kept until the robot listens
                assert web.ask_about(walk.text, walk) == "no"
                assert httpx.get(state).json()["question"]["answered"]["by"] == "speech"
                assert "(answered aloud: no)\n" in written
                replies: list[str] = []
                asking = threading.Thread(target=lambda: replies.append(web.ask_about(watch.text, watch)))
                asking.start()
                q = None
                deadline = time.monotonic() + 10
                while q is None and time.monotonic() < deadline:
                    shown = httpx.get(state).json()["question"]
                    q = shown if shown["open"] and shown["text"] == watch.text else None
                assert q is not None

                def asr() -> list[str]:
                    return [e["method"] for e in server.log if e["service"] == "ALSpeechRecognition"
                            and e["method"] in ("subscribe", "unsubscribe")]

                deadline = time.monotonic() + 10  # the robot listens for this question: the tap interrupts it
                while asr() != ["subscribe", "unsubscribe", "subscribe"] and time.monotonic() < deadline:
                    time.sleep(0.01)
                assert asr() == ["subscribe", "unsubscribe", "subscribe"]
                sent: list[int] = []
                tap = threading.Thread(target=lambda: sent.append(httpx.post(
                    f"http://127.0.0.1:{web.server.port}/api/answer", json={"id": q["id"], "reply": "yes"}).status_code))
                tap.start()
                asking.join(10)  # well before the robot's 60 s listening timeout: the tap ended the listening
                assert replies == ["yes"]
                assert httpx.get(state).json()["question"]["answered"]["by"] == "page"
                web.recorded()  # as the dialogue does once the answer is in the KB: the page gets its 200
                tap.join(10)
                assert sent == [200]
            assert asr() == ["subscribe", "unsubscribe"] * 2  # each question listened once, never left listening
        finally:
            robot.close()
