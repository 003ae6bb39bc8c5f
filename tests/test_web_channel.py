"""The web channel over HTTP, against its real server (uvicorn on a free port): the token, the
Host and origin checks, question ids (stale answers refused, a double tap counted once), the
keyboard and the page racing, two pages, a reload, a page closed mid-question, and the same
parsing as the terminal."""

from __future__ import annotations

import json
import os
import socket
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Iterator

import pytest

pytest.importorskip("starlette")
httpx = pytest.importorskip("httpx")

from dialogue import HINT, Question, ScriptedChannel, ask_norms, ask_yes_no  # noqa: E402
from dialogue.policies import ScriptedPolicy  # noqa: E402
from dialogue.web import WebParts, open_web  # noqa: E402
from knowledge import NormKB  # noqa: E402
from normbot.errors import DialogueError, SessionEnded  # noqa: E402
from run_helpers import wait_for  # noqa: E402

WALK = Question("kitchen", "walk", "P")


@pytest.fixture()
def web() -> Iterator[WebParts]:
    channel = open_web(ScriptedChannel(), port=0, keyboard=False, kb=NormKB(), write=lambda text: None)
    yield channel
    channel.close()


class Asking:
    """`channel.ask_about(text, about)` on a thread, as the agent's loop asks on its own."""

    def __init__(self, fn: Any, *args: Any, **kwargs: Any) -> None:
        self.result: Any = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, args=(fn, args, kwargs), daemon=True)
        self.thread.start()

    def _run(self, fn: Any, args: Any, kwargs: Any) -> None:
        try:
            self.result = fn(*args, **kwargs)
        except BaseException as exc:  # handed to the test
            self.error = exc
            return
        # the dialogue records the answer (ask_norms: in the KB's journal), then the page gets its 200
        for channel in (getattr(fn, "__self__", None), *args):
            if isinstance(channel, WebParts):
                channel.recorded()
                break

    def join(self) -> Any:
        self.thread.join(10)
        assert not self.thread.is_alive(), "the question was not answered"
        if self.error is not None:
            raise self.error
        return self.result


def base(channel: WebParts) -> str:
    return f"http://127.0.0.1:{channel.server.port}"


def open_question(channel: WebParts, not_id: str | None = None) -> dict[str, Any]:
    def check() -> dict[str, Any] | None:
        q = httpx.get(base(channel) + "/api/state", params={"token": channel.server.token} if channel.server.token else None).json()
        q = q["question"]
        return q if q and q["open"] and q["id"] != not_id else None
    return wait_for(check, 10, "an open question")


def post(channel: WebParts, qid: str, reply: str, **extra: Any) -> httpx.Response:
    return httpx.post(base(channel) + "/api/answer", json={"id": qid, "reply": reply, **extra},
                      headers={"X-Normbot-Token": channel.server.token} if channel.server.token else None)


class Events:
    """One page's event stream (GET /api/events) over a plain socket, read on a thread: `parts`
    in order. `close` shuts the socket, as a browser does when its tab closes."""

    def __init__(self, channel: WebParts) -> None:
        self.parts: list[tuple[str, Any]] = []
        self._sock = socket.create_connection(("127.0.0.1", channel.server.port), timeout=30)
        self._sock.sendall(f"GET /api/events HTTP/1.0\r\nHost: 127.0.0.1:{channel.server.port}\r\n\r\n".encode())
        self._file = self._sock.makefile("rb")
        status = self._file.readline()
        assert b" 200 " in status, status
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        try:
            for raw in self._file:
                line = raw.decode().strip()
                if line.startswith("data:"):
                    message = json.loads(line[5:])
                    self.parts.append((message["part"], message["data"]))
        except (OSError, ValueError):
            pass

    def questions(self) -> list[dict[str, Any]]:
        return [data for part, data in list(self.parts) if part == "question" and data]

    def close(self) -> None:
        try:
            self._sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._sock.close()


def test_an_answer_on_the_page_is_the_reply_and_a_double_tap_counts_once(web: WebParts) -> None:
    kb = web.page.kb
    assert kb is not None
    asking = Asking(ask_norms, web, kb, "kitchen", ScriptedPolicy([WALK]), budget=1, source="human")
    q = open_question(web)
    assert (q["text"], q["kind"], q["about"]["action"]) == ("Am I allowed to walk around here?", "yesno", "walk")
    with ThreadPoolExecutor(4) as pool:  # four taps at once: one counts
        replies = list(pool.map(lambda r: post(web, q["id"], r), ["yes", "yes", "no", "yes"]))
    assert sorted(r.status_code for r in replies) == [200, 409, 409, 409]
    assert {r.json()["status"] for r in replies if r.status_code == 409} == {"already-answered"}
    winner = next(r for r in replies if r.status_code == 200)
    answers = asking.join()
    assert len(kb.read.evidence) == 1 and answers == [(WALK, winner.json()["question"]["answered"]["reply"] == "yes")]
    again = post(web, q["id"], "no")  # a replayed request, later
    assert again.status_code == 409 and len(kb.read.evidence) == 1


def test_a_stale_answer_to_an_earlier_question_is_refused(web: WebParts) -> None:
    first = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
    q1 = open_question(web)
    assert post(web, q1["id"], "yes").status_code == 200
    assert first.join() == "yes"
    second = Asking(web.ask_about, "Do I have to stay quiet here?", Question("kitchen", "beQuiet", "O"))
    q2 = open_question(web, not_id=q1["id"])
    stale = post(web, q1["id"], "no")
    assert stale.status_code == 409 and stale.json()["status"] == "stale"
    assert stale.json()["question"]["id"] == q2["id"] and stale.json()["question"]["open"]
    unknown = post(web, "someone-else.1", "no")
    assert unknown.status_code == 409 and unknown.json()["status"] == "stale"
    assert post(web, q2["id"], "no").status_code == 200
    assert second.join() == "no"


def test_replies_go_through_the_terminals_parsing(web: WebParts) -> None:
    asking = Asking(ask_yes_no, web, "Am I allowed to walk around here?", about=WALK)
    q1 = open_question(web)
    first = post(web, q1["id"], "purple")  # taken, then not understood: asked again, so never on disk
    assert first.status_code == 202 and first.json()["recorded"] is False
    q2 = open_question(web, not_id=q1["id"])
    assert q2["text"] == f"{HINT} Am I allowed to walk around here?"
    assert post(web, q2["id"], "of course not").status_code == 200
    assert asking.join().value == "no"
    for bad in ("", "a\nb", "x" * 201):
        r = post(web, "whatever.1", bad)
        assert r.status_code == 422 and r.json()["status"] == "invalid"
    assert httpx.post(base(web) + "/api/answer", content="not json",
                      headers={"content-type": "application/json"}).status_code == 400


def with_keyboard(stream: Any, write: Any, **options: Any) -> WebParts:
    """The page's parts with a keyboard reader of our own on `stream` (a pipe read as a terminal)."""
    from dialogue.web import Keyboard, Served, answer_on_page, serve_page

    served = serve_page(port=0, keyboard=False, write=lambda text: None)
    keyboard = Keyboard(served.server.board, stream, write)
    keyboard.start()
    return answer_on_page(Served(served.server, keyboard, served.write), ScriptedChannel(), **options)


def test_the_keyboard_and_the_page_race_and_the_page_says_who_answered() -> None:
    read_fd, write_fd = os.pipe()
    typed, keys = os.fdopen(read_fd), os.fdopen(write_fd, "w")
    written: list[str] = []
    with with_keyboard(typed, written.append, kb=NormKB()) as web:
        _race(web, typed, keys, written)


def _race(web: WebParts, typed: Any, keys: Any, written: list[str]) -> None:
    asking = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
    q = open_question(web)
    keys.write("no\n")
    keys.flush()
    assert asking.join() == "no"
    late = post(web, q["id"], "yes")  # the page was a moment too late
    assert late.status_code == 409
    assert late.json()["question"]["answered"] == {"by": "keyboard", "reply": "no", "client": None}
    shown = httpx.get(base(web) + "/api/state").json()["question"]
    assert shown["open"] is False and shown["answered"]["by"] == "keyboard"  # "Answered at the keyboard"
    # the page first, then a line typed late is not used for the next question
    asking = Asking(web.ask_about, "Am I allowed to talk loudly here?", Question("kitchen", "talkLoudly"))
    q = open_question(web, not_id=q["id"])
    assert post(web, q["id"], "yes", client="page-1").status_code == 200
    assert asking.join() == "yes"
    keys.write("no\n")
    keys.flush()
    wait_for(lambda: "(already answered on the page: yes)\n" in written, 5, "the keyboard's note")
    keys.close()  # end of input at the keyboard ends the session, as at the terminal
    with pytest.raises(EOFError):
        web.ask_about("Am I allowed to watch what is going on here?", Question("kitchen", "watch"))
    typed.close()


def test_two_pages_a_reload_and_a_page_closed_mid_question(web: WebParts) -> None:
    first, second = Events(web), Events(web)
    wait_for(lambda: web.view.watchers == 2, 5, "two pages")
    asking = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
    q = open_question(web)
    for page in (first, second):  # both pages see the question
        wait_for(lambda: any(x["id"] == q["id"] and x["open"] for x in page.questions()), 5, "the question")
    first.close()  # the browser closes mid-question: the question stays open
    wait_for(lambda: web.view.watchers == 1, 5, "the closed page to go")
    assert web.board.current is not None and web.board.current.by is None
    reloaded = Events(web)  # a reload: the whole view at once, the same open question
    wait_for(lambda: len({p for p, _ in reloaded.parts}) >= 9, 5, "the reloaded page's snapshot")
    assert reloaded.questions()[0]["id"] == q["id"] and reloaded.questions()[0]["open"]
    assert post(web, q["id"], "yes", client="reloaded").status_code == 200
    assert asking.join() == "yes"
    for page in (second, reloaded):  # every open page sees who answered
        wait_for(lambda: any(x["id"] == q["id"] and x["answered"] and x["answered"]["client"] == "reloaded"
                             for x in page.questions()), 5, "the answer")
    web.close()  # the session ends: every stream is told, then ends
    for page in (second, reloaded):
        wait_for(lambda: page.parts and page.parts[-1][0] == "end", 5, "the end of the stream")
        page.close()


def test_loopback_needs_no_token_but_refuses_other_host_names_and_cross_site_posts(web: WebParts) -> None:
    assert web.server.token is None and web.server.url == f"http://127.0.0.1:{web.server.port}/"
    page = httpx.get(base(web) + "/")
    assert page.status_code == 200 and "normbot" in page.text
    for asset in ("/static/app.js", "/static/style.css"):  # from the package: no CDN
        assert httpx.get(base(web) + asset).status_code == 200
    assert "http" not in page.text.replace("http://www.w3.org", "")  # no outside address in the page
    rebinding = httpx.get(base(web) + "/api/state", headers={"host": "attacker.example:80"})
    assert rebinding.status_code == 400  # a DNS-rebinding page cannot read the view
    form = httpx.post(base(web) + "/api/answer", content="id=x&reply=yes",
                      headers={"content-type": "application/x-www-form-urlencoded"})
    assert form.status_code == 415
    cross = httpx.post(base(web) + "/api/answer", json={"id": "x", "reply": "yes"},
                       headers={"origin": "http://attacker.example"})
    assert cross.status_code == 403


def test_any_other_address_needs_the_sessions_token() -> None:
    channel = open_web(ScriptedChannel(), host="0.0.0.0", port=0, keyboard=False, write=lambda text: None)
    other = open_web(ScriptedChannel(), host="0.0.0.0", port=0, keyboard=False, write=lambda text: None)
    assert channel.server.token and other.server.token and channel.server.token != other.server.token  # random, per session
    with channel:
        url = f"http://127.0.0.1:{channel.server.port}"
        assert all(f"?token={channel.server.token}" in u for u in channel.server.urls)
        for path in ("/", "/static/app.js", "/api/state", "/api/events", "/api/frame", "/api/label?text=a"):
            refused = httpx.get(url + path)
            assert refused.status_code == 403 and "token" in refused.text
            assert httpx.get(url + path, params={"token": other.server.token}).status_code == 403
        assert httpx.post(url + "/api/answer", json={"id": "x", "reply": "yes"}).status_code == 403
        with httpx.Client() as browser:  # the page with its token sets the cookie its assets then carry
            assert browser.get(url + "/", params={"token": channel.server.token}).status_code == 200
            assert browser.get(url + "/static/app.js").status_code == 200
        assert httpx.get(url + "/api/state", headers={"X-Normbot-Token": channel.server.token}).status_code == 200
        asking = Asking(channel.ask_about, "Am I allowed to walk around here?", WALK)
        q = open_question(channel)
        assert post(channel, q["id"], "yes").status_code == 200
        assert asking.join() == "yes"


def test_the_place_name_check_and_the_camera_frame(web: WebParts) -> None:
    import numpy as np

    from dialogue.questions import SceneTurn

    kb = web.page.kb
    assert kb is not None
    kb.add_context("bathroom")
    asking = Asking(web.ask_about, "What is this place called?", SceneTurn("name"))
    q = open_question(web)
    assert q["kind"] == "name" and q["labels"] == ["bathroom"]
    check = httpx.get(base(web) + "/api/label", params={"text": "Bath Rooms"}).json()
    assert check == {"label": "bath_room", "known": False, "near": "bathroom", "error": None}
    assert httpx.get(base(web) + "/api/label", params={"text": "!!!"}).json()["error"]
    assert post(web, q["id"], "Bath Rooms").status_code == 200
    assert asking.join() == "Bath Rooms"  # as typed: confirm_scene normalises it, then asks "Did you mean"
    assert httpx.get(base(web) + "/api/frame").status_code == 404
    web.page.show_frame(np.full((240, 320, 3), 200, np.uint8))
    frame = httpx.get(base(web) + "/api/frame")
    assert frame.status_code == 200 and frame.headers["content-type"] in ("image/jpeg", "image/png")
    assert frame.headers["x-frame-version"] == "1"
    assert frame.headers["cache-control"] == "no-store"  # the next session's frame 1 is another picture


def test_a_port_in_use_is_a_clear_error() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        with pytest.raises(DialogueError, match="in use.*--web-port"):
            open_web(ScriptedChannel(), port=taken.getsockname()[1], keyboard=False)
    with pytest.raises(DialogueError, match="not an address of this machine"):
        open_web(ScriptedChannel(), host="192.0.2.1", port=0)


def test_ctrl_c_while_waiting_reaches_the_caller(web: WebParts) -> None:
    """Ctrl-C arrives as KeyboardInterrupt in the waiting thread; ask_via makes it SessionInterrupted."""
    from dialogue import ask_via
    from normbot.errors import SessionInterrupted

    def interrupt_soon() -> None:
        open_question(web)
        web.board.end_input(KeyboardInterrupt())

    threading.Thread(target=interrupt_soon, daemon=True).start()
    with pytest.raises(SessionInterrupted):
        ask_via(web, "Am I allowed to walk around here?", WALK)
    assert issubclass(SessionInterrupted, SessionEnded)


def test_the_channel_is_registered_and_imports_its_server_only_when_it_starts() -> None:
    import subprocess
    import sys

    code = ("import sys; from dialogue import Channel, make_channel; ch = make_channel('web', port=0);"
            "print(isinstance(ch, Channel), sorted({m.split('.')[0] for m in sys.modules} & "
            "{'starlette', 'uvicorn', 'sse_starlette', 'numpy'}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.split("\n")[0] == "True []", done.stderr


def test_the_page_ships_with_the_package() -> None:
    """Every file of the page is package data (no CDN), and the web extra pins what it installs."""
    import fnmatch
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    meta = tomllib.loads((root / "pyproject.toml").read_text())
    setuptools = meta["tool"]["setuptools"]
    assert "dialogue.web.static" in setuptools["packages"]
    globs = setuptools["package-data"]["dialogue.web.static"]
    files = sorted(p.name for p in (root / "dialogue" / "web" / "static").iterdir())
    assert files == ["app.js", "forbidden.html", "index.html", "style.css"]
    assert all(any(fnmatch.fnmatch(f, g) for g in globs) for f in files)
    assert all("==" in r for r in meta["project"]["optional-dependencies"]["web"])


def test_a_stream_that_never_starts_leaves_no_page_behind(web: WebParts) -> None:
    """HEAD /api/events (a link checker, a proxy) opens no stream: nothing stays subscribed."""
    for _ in range(3):
        assert httpx.head(base(web) + "/api/events").status_code == 200
    page = Events(web)
    wait_for(lambda: web.view.watchers == 1, 5, "the one real page")
    page.close()
    wait_for(lambda: web.view.watchers == 0, 5, "no page")


def test_a_page_that_stops_reading_holds_one_entry_per_part() -> None:
    """A phone whose screen locked keeps its stream open but reads nothing: what waits for it
    is the set of parts changed, not every change, and the parts changed before the end still
    come before the end."""
    import asyncio

    from dialogue.web.view import LiveView

    async def scenario() -> tuple[int, list[str] | None, list[str] | None]:
        view = LiveView()
        page = view.subscribe(asyncio.get_running_loop())
        for k in range(1000):
            view.set("status", {"text": f"step {k}"})
            view.log("robot", f"line {k}")
        view.set("session", {"state": "ended"})
        view.close()
        await asyncio.sleep(0)  # the notes land on the loop
        pending = len(page._pending)
        return pending, await page.changed(), await page.changed()

    pending, first, last = asyncio.run(scenario())
    assert pending == 3 and first == ["status", "log", "session"] and last is None


def test_the_newest_question_stays_on_the_page_whichever_thread_publishes_last(web: WebParts) -> None:
    """The answer's thread may publish the answered question after the agent opened the next one:
    the page keeps the open one."""
    q1 = web.board.open("Am I allowed to walk around here?")
    assert web.board.submit(q1.id, "yes", "page").accepted
    q2 = web.board.open("Do I have to stay quiet here?")
    web.page._show_question(q1)  # the late publication of q1's answer
    shown = httpx.get(base(web) + "/api/state").json()["question"]
    assert shown["id"] == q2.id and shown["open"]


def test_any_loopback_host_name_is_let_in_and_the_page_may_not_be_framed(web: WebParts) -> None:
    for host in (f"localhost:{web.server.port}", f"127.0.0.2:{web.server.port}", f"LOCALHOST:{web.server.port}"):
        assert httpx.get(base(web) + "/api/state", headers={"host": host}).status_code == 200, host
    page = httpx.get(base(web) + "/")
    assert page.headers["x-frame-options"] == "DENY"
    assert "frame-ancestors 'none'" in page.headers["content-security-policy"]
    assert page.headers["referrer-policy"] == "no-referrer"  # the token is not handed on


def test_an_oversized_answer_is_refused_unread(web: WebParts) -> None:
    from dialogue.web.app import MAX_BODY

    asking = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
    q = open_question(web)
    big = httpx.post(base(web) + "/api/answer", json={"id": q["id"], "reply": "yes", "pad": "x" * MAX_BODY})
    assert big.status_code == 413
    assert web.board.current is not None and web.board.current.by is None  # still open
    assert post(web, q["id"], "no").status_code == 200
    assert asking.join() == "no"


def test_a_websocket_is_refused_before_the_app() -> None:
    import asyncio

    from dialogue.web.guard import Guard

    reached: list[dict[str, Any]] = []
    sent: list[dict[str, Any]] = []

    async def app(scope: Any, receive: Any, send: Any) -> None:
        reached.append(scope)

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    async def receive() -> dict[str, Any]:
        return {"type": "websocket.connect"}

    scope = {"type": "websocket", "path": "/api/events", "headers": [], "query_string": b""}
    asyncio.run(Guard(app, token="t", loopback=False)(scope, receive, send))
    assert not reached and sent == [{"type": "websocket.close", "code": 1008}]


def test_served_on_every_address_the_printed_one_is_on_the_default_route(monkeypatch: pytest.MonkeyPatch) -> None:
    """Debian resolves the host name to 127.0.1.1: the address a phone opens comes from the route."""
    from dialogue.web import addresses as server

    monkeypatch.setattr(server, "address_towards", lambda peer: "192.168.1.5")
    monkeypatch.setattr(server.socket, "getaddrinfo", lambda *a, **k: [(2, 1, 6, "", ("127.0.1.1", 0))])
    assert server.local_addresses() == ["192.168.1.5"]
    monkeypatch.setattr(server, "address_towards", lambda peer: None)  # no network at all
    assert server.local_addresses() == []


def test_the_question_is_on_the_page_while_the_robot_still_says_it() -> None:
    """Pepper takes seconds to say a question: the tablet shows it from the start, and a tap
    meanwhile is the answer."""
    class Slow:
        def __init__(self) -> None:
            self.speaking, self.done = threading.Event(), threading.Event()

        def say(self, text: str) -> None:
            self.speaking.set()
            assert self.done.wait(10)

    voice = Slow()
    with open_web(voice, port=0, keyboard=False, write=lambda text: None) as web:
        asking = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
        assert voice.speaking.wait(10)
        q = open_question(web)  # still speaking
        assert q["text"] == "Am I allowed to walk around here?"
        tap = Asking(post, web, q["id"], "yes")  # taken now; its 200 comes once the robot has it recorded
        voice.done.set()
        assert asking.join() == "yes" and tap.join().status_code == 200


def test_a_listener_answers_yes_no_questions_only_and_a_lost_robot_ends_the_wait() -> None:
    from dialogue.questions import SceneTurn
    from normbot.errors import RobotConnectionError

    calls: list[bool] = []

    def listen(stop: threading.Event) -> str | None:
        calls.append(stop.is_set())
        return "yes"

    with open_web(ScriptedChannel(), port=0, keyboard=False, listen=listen, write=lambda text: None) as web:
        assert web.ask_about("Am I allowed to walk around here?", WALK) == "yes"
        first = web.board.current
        assert first is not None and first.by == "speech"
        asking = Asking(web.ask_about, "What is this place called?", SceneTurn("name"))
        q = open_question(web, not_id=first.id)
        assert post(web, q["id"], "kitchen").status_code == 200
        assert asking.join() == "kitchen" and calls == [False]  # a name is never listened for

    def lost(stop: threading.Event) -> str | None:
        raise RobotConnectionError("lost the connection to Pepper while listening")

    with open_web(ScriptedChannel(), port=0, keyboard=False, listen=lost, write=lambda text: None) as web:
        with pytest.raises(RobotConnectionError):
            web.ask_about("Am I allowed to walk around here?", WALK)


def test_recorded_is_sent_only_for_what_is_on_disk_and_a_name_is_on_disk_when_given(web: WebParts, tmp_path) -> None:
    """Issue 27 item 10: a reply the robot moved past without writing (a name that is not one,
    asked again) got "recorded": true; a place's name reached the disk only at its confirmation."""
    from dialogue import Transcript
    from dialogue.session import confirm_scene

    transcript = Transcript(tmp_path / "transcript.jsonl")
    asking = Asking(confirm_scene, web, None, [], transcript=transcript, location="01-hall")
    q1 = open_question(web)
    first = post(web, q1["id"], "yes")  # not a name: asked again, never on disk as one
    assert first.status_code == 202 and first.json()["recorded"] is False
    q2 = open_question(web, not_id=q1["id"])
    named = post(web, q2["id"], "Hall")
    assert named.status_code == 200 and named.json()["recorded"] is True
    on_disk = [json.loads(line) for line in (tmp_path / "transcript.jsonl").read_text().splitlines()]
    assert any(t.get("label") == "hall" and t.get("speaker") == "human" for t in on_disk)  # before its read-back
    q3 = open_question(web, not_id=q2["id"])
    assert post(web, q3["id"], "yes").status_code == 200  # the read-back's yes: its confirmation on disk too
    assert asking.join() == "hall"


def test_a_no_in_a_places_naming_is_on_disk_before_the_next_question(web: WebParts, tmp_path) -> None:
    """Durable before acknowledged: the "no" to the robot's guess (and to a read-back) got a 202
    and reached the disk unsynced, yet the robot went on to ask for the name, which acknowledges
    it; a resumed session replays it (dialogue.Replaying), so it must be on disk first."""
    from dialogue import Transcript
    from dialogue.session import confirm_scene

    transcript = Transcript(tmp_path / "transcript.jsonl")
    asking = Asking(confirm_scene, web, "kitchen", [], transcript=transcript, location="01-hall")
    q1 = open_question(web)
    assert q1["text"] == "I think this is a kitchen. Am I right?"
    no = post(web, q1["id"], "no")
    assert no.status_code == 200 and no.json()["recorded"] is True, no.text
    on_disk = [json.loads(line) for line in (tmp_path / "transcript.jsonl").read_text().splitlines()]
    assert any(t.get("speaker") == "human" and t.get("answer") == "no" for t in on_disk)
    q2 = open_question(web, not_id=q1["id"])
    assert post(web, q2["id"], "hall").status_code == 200
    q3 = open_question(web, not_id=q2["id"])
    back = post(web, q3["id"], "no")  # the read-back: misheard
    assert back.status_code == 200 and back.json()["recorded"] is True, back.text
    q4 = open_question(web, not_id=q3["id"])
    assert post(web, q4["id"], "lobby").status_code == 200
    q5 = open_question(web, not_id=q4["id"])
    assert post(web, q5["id"], "yes").status_code == 200
    assert asking.join() == "lobby"
