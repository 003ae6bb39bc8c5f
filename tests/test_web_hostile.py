"""Hostile and odd requests against the web channel's real server (uvicorn on a free port): each
gets a 4xx and at most one log line, never a traceback in the operator's terminal; the token,
the Origin, upgrades and the page's headers are checked as docs/web.md says."""

from __future__ import annotations

import logging
import os
import re
import socket
from pathlib import Path
from typing import Iterator

import pytest

pytest.importorskip("starlette")
httpx = pytest.importorskip("httpx")

from dialogue import ScriptedChannel  # noqa: E402
from dialogue.web import WebParts, open_web  # noqa: E402
from dialogue.web.guard import cookie_name  # noqa: E402
from run_helpers import wait_for  # noqa: E402
from test_web_channel import WALK, Asking, base, open_question, post  # noqa: E402


#: The web channel's logger: one line per refused request.
LOGGER = "dialogue.web"


@pytest.fixture()
def web() -> Iterator[WebParts]:
    channel = open_web(ScriptedChannel(), port=0, keyboard=False, write=lambda text: None)
    yield channel
    channel.close()


def no_traceback(logs: pytest.LogCaptureFixture) -> None:
    assert not [r for r in logs.records if r.exc_info or r.levelno >= logging.ERROR], logs.text
    assert "Traceback" not in logs.text


def refusals(logs: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in logs.records if r.name == LOGGER and r.levelno == logging.WARNING]


def raw(port: int, request: bytes) -> bytes:
    """Send `request` on a socket of its own; the server's answer: its head and as many bytes of
    body as its content-length says, or everything until it closes (without waiting for a kept-alive
    connection's idle timeout, 5 s a request)."""
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        sock.sendall(request)
        got = b""
        while chunk := sock.recv(65536):
            got += chunk
            head, sep, body = got.partition(b"\r\n\r\n")
            length = re.search(rb"(?im)^content-length:\s*(\d+)\s*$", head) if sep else None
            if length is not None and len(body) >= int(length.group(1)):
                break
        return got


def test_a_deeply_nested_body_is_a_400_and_one_line(web: WebParts, logs: pytest.LogCaptureFixture) -> None:
    asking = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
    q = open_question(web)
    for body in ("[" * 4000, "{\"a\":" * 4000, "[" * 100_000):  # RecursionError in json.loads, or too big
        r = httpx.post(base(web) + "/api/answer", content=body, headers={"content-type": "application/json"})
        assert r.status_code in (400, 413) and r.json()["status"] == "invalid", r.text
    assert web.board.current is not None and web.board.current.by is None  # the question is still open
    no_traceback(logs)
    # two kinds (nested too deeply, twice; over 4 KiB): one line per kind per minute
    assert len(refusals(logs)) == 2 and all("\n" not in line for line in refusals(logs))
    assert post(web, q["id"], "yes").status_code == 200
    assert asking.join() == "yes"


def answer_head(port: int, length: int = 200) -> bytes:
    return (f"POST /api/answer HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {length}\r\n\r\n").encode()


def test_a_client_gone_mid_body_is_quiet(web: WebParts, logs: pytest.LogCaptureFixture) -> None:
    asking = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
    q = open_question(web)
    for _ in range(3):
        with socket.create_connection(("127.0.0.1", web.server.port), timeout=30) as sock:  # part of a body, then gone
            sock.sendall(answer_head(web.server.port) + f'{{"id": "{q["id"]}", '.encode())
    wait_for(lambda: sum("before its body" in r.getMessage() for r in logs.records) == 3, 10, "the three requests")
    assert web.board.current is not None and web.board.current.by is None
    assert post(web, q["id"], "yes").status_code == 200  # still serving
    assert asking.join() == "yes"
    no_traceback(logs)
    assert refusals(logs) == []  # quiet: nothing at the warning level either


def test_a_stalled_body_times_out_with_a_408_and_one_line(logs: pytest.LogCaptureFixture) -> None:
    from dialogue.web.app import build_app
    from dialogue.web.uvicorn_server import WebServer

    from dialogue.web import AnswerBoard, LiveView

    server = WebServer(build_app(LiveView(), AnswerBoard(), body_timeout_s=0.5), "127.0.0.1", 0)
    server.start()
    try:
        stalled = raw(server.port, answer_head(server.port) + b'{"id": "x", ')  # part of a body, then nothing
        assert stalled.startswith(b"HTTP/1.1 408 "), stalled
        assert httpx.get(f"http://127.0.0.1:{server.port}/api/state").status_code == 200  # still serving
    finally:
        server.stop()
    no_traceback(logs)
    assert len(refusals(logs)) == 1 and "within 0.5 s" in refusals(logs)[0]


def test_a_cookie_python_rejects_does_not_hide_ours() -> None:
    """Another app on this host set `prefs={"theme":"dark"}` (cookies are shared across ports)."""
    with open_web(ScriptedChannel(), host="0.0.0.0", port=0, keyboard=False, write=lambda text: None) as web:
        url = f"http://127.0.0.1:{web.server.port}"
        ours = f"{cookie_name(web.server.port)}={web.server.token}"
        for header in (f'prefs={{"theme":"dark"}}; {ours}', f'{ours}; prefs={{"theme":"dark"}}',
                       f'a=1; prefs="x\\"; {ours}; b'):
            for asset in ("/static/style.css", "/static/app.js", "/api/state"):
                assert httpx.get(url + asset, headers={"cookie": header}).status_code == 200, (header, asset)
        wrong = f'prefs={{"theme":"dark"}}; {cookie_name(web.server.port)}=not-the-token'
        assert httpx.get(url + "/static/app.js", headers={"cookie": wrong}).status_code == 403
        page = httpx.get(url + "/", params={"token": web.server.token})  # and the page's assets carry the token too
        assert page.status_code == 200
        for asset in ("static/style.css", "static/app.js"):
            assert f'"{asset}?token={web.server.token}"' in page.text
            assert httpx.get(f"{url}/{asset}", params={"token": web.server.token}).status_code == 200


def test_exactly_one_token_value(logs: pytest.LogCaptureFixture) -> None:
    with open_web(ScriptedChannel(), host="0.0.0.0", port=0, keyboard=False, write=lambda text: None) as web:
        url = f"http://127.0.0.1:{web.server.port}/api/state"
        assert httpx.get(url + f"?token={web.server.token}").status_code == 200
        for query in (f"?token=wrong&token={web.server.token}", f"?token={web.server.token}&token=wrong",
                      f"?token={web.server.token}&token={web.server.token}"):
            assert httpx.get(url + query).status_code == 403, query
        # the address and the header both say it: both must be the token
        assert httpx.get(url + "?token=wrong", headers={"X-Normbot-Token": web.server.token}).status_code == 403
        assert httpx.get(url + f"?token={web.server.token}", headers={"X-Normbot-Token": "wrong"}).status_code == 403
        # an old session's cookie on this port does not stand in the way of the new address
        old = {"cookie": f"{cookie_name(web.server.port)}=an-older-sessions-token"}
        assert httpx.get(url + f"?token={web.server.token}", headers=old).status_code == 200
    no_traceback(logs)


def test_upgrades_are_refused(web: WebParts, logs: pytest.LogCaptureFixture) -> None:
    for path in ("/", "/api/state", "/api/events"):
        got = raw(web.server.port, (f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{web.server.port}\r\nConnection: Upgrade\r\n"
                        "Upgrade: websocket\r\nSec-WebSocket-Version: 13\r\n"
                        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n").encode())
        assert got.startswith(b"HTTP/1.1 400 ") and b"upgrade" in got.lower(), got[:200]
    h2c = httpx.get(base(web) + "/api/state", headers={"connection": "Upgrade, HTTP2-Settings", "upgrade": "h2c"})
    assert h2c.status_code == 400
    no_traceback(logs)


def test_the_origin_is_compared_with_its_scheme(web: WebParts) -> None:
    asking = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
    q = open_question(web)
    host = f"127.0.0.1:{web.server.port}"
    for origin in (f"https://{host}", f"ws://{host}", f"file://{host}", "null", f"http://{host}.evil.example"):
        r = httpx.post(base(web) + "/api/answer", json={"id": q["id"], "reply": "yes"}, headers={"origin": origin})
        assert r.status_code == 403, origin
    assert web.board.current is not None and web.board.current.by is None
    same = httpx.post(base(web) + "/api/answer", json={"id": q["id"], "reply": "no"},
                      headers={"origin": f"http://{host}"})
    assert same.status_code == 200
    assert asking.join() == "no"


def test_every_html_response_has_the_pages_headers(web: WebParts) -> None:
    for path in ("/", "/static/index.html"):
        r = httpx.get(base(web) + path)
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/html"), path
        assert "frame-ancestors 'none'" in r.headers["content-security-policy"], path
        assert r.headers["x-frame-options"] == "DENY" and r.headers["referrer-policy"] == "no-referrer", path
        assert r.headers["cache-control"] == "no-store", path


# -- the keyboard beside the page ------------------------------------------------------------------


def test_a_pipe_on_stdin_is_read_as_lines_in_order() -> None:
    """`printf 'no\\n\\nyes\\n' | normbot run --channel web`: lines written ahead answer the next
    question or prompt, as input() would read them, and the pipe's end ends the session."""
    from dialogue.questions import Question

    read_fd, write_fd = os.pipe()
    written: list[str] = []
    with os.fdopen(read_fd) as piped, os.fdopen(write_fd, "w") as feed:
        feed.write("no\n\nyes\n")  # the first question, a prompt (Enter), the second question
        feed.flush()
        with open_web(ScriptedChannel(), port=0, stdin=piped, write=written.append) as web:
            assert web.keyboard is not None and web.keyboard.hold
            assert Asking(web.ask_about, "Am I allowed to walk around here?", WALK).join() == "no"
            assert web.read_line("Take me to the next place and press Enter (q to stop): ") == ""
            quiet = Question("kitchen", "beQuiet", "O")
            assert Asking(web.ask_about, "Do I have to stay quiet here?", quiet).join() == "yes"
            assert web.board.current is not None and web.board.current.by == "keyboard"
            feed.close()
            with pytest.raises(EOFError):
                watch = Question("kitchen", "watch")
                Asking(web.ask_about, "Am I allowed to watch what is going on here?", watch).join()
    assert not [line for line in written if "not used" in line]
    with open(os.devnull) as nothing, open_web(ScriptedChannel(), port=0, stdin=nothing, write=written.append) as web:
        assert web.keyboard is None  # /dev/null: nothing to read (prompts go to input())


def test_a_terminal_closed_under_the_keyboard_ends_input_cleanly(monkeypatch: pytest.MonkeyPatch) -> None:
    import errno
    import threading

    from dialogue.questions import Question
    from dialogue.web import AnswerBoard, Keyboard, Served, answer_on_page, serve_page

    died: list[BaseException | None] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: died.append(args.exc_value))
    master, slave = os.openpty()
    terminal = os.fdopen(slave, "r")
    written: list[str] = []
    served = serve_page(port=0, keyboard=False, write=lambda text: None)
    keyboard = Keyboard(served.server.board, terminal, written.append)
    keyboard.start()
    with answer_on_page(Served(served.server, keyboard, served.write), ScriptedChannel()) as web:
        asking = Asking(web.ask_about, "Am I allowed to walk around here?", WALK)
        open_question(web)
        os.write(master, b"yes\n")
        assert asking.join() == "yes"
        os.close(master)  # the terminal window is closed: the reader's next read fails with EIO
        with pytest.raises(EOFError):
            Asking(web.ask_about, "Do I have to stay quiet here?", Question("kitchen", "beQuiet", "O")).join()
        assert died == [] and len([line for line in written if "keyboard input ended" in line]) <= 1
        with pytest.raises(EOFError):
            web.read_line("Take me to the next place and press Enter (q to stop): ")
    terminal.close()

    class Hungup:  # what a closed terminal's reads give, every time (the pty above: nearly always)
        def readline(self) -> str:
            raise OSError(errno.EIO, "Input/output error")

    board, notes = AnswerBoard(), []
    Keyboard(board, Hungup(), notes.append).start()  # type: ignore[arg-type]
    question = board.open("Am I allowed to walk around here?")
    with pytest.raises(EOFError, match="Input/output error"):
        board.wait(question.id, timeout_s=10)
    assert died == [] and notes == ["(keyboard input ended: Input/output error; the session ends as at the "
                                    "end of input)\n"]


def test_the_operators_terminal_gets_one_line_per_hostile_request(tmp_path: Path) -> None:
    """`normbot run --channel web` as a process: what the operator sees is one line per refused
    request, no traceback, and the session goes on."""
    pytest.importorskip("cv2")
    from run_helpers import WebRun, tour

    run = WebRun("--robot", "sim", "--images", str(tour(tmp_path / "tour")), "--state", str(tmp_path / "s"),
                 "--clip", "2")
    port = int(run.base.rsplit(":", 1)[1])
    try:
        def first() -> dict | None:
            q = httpx.get(run.base + "/api/state").json()["question"]
            return q if q and q["open"] else None
        q = wait_for(first, 60, "the first question")
        nested = httpx.post(run.base + "/api/answer", content="[" * 4000, headers={"content-type": "application/json"})
        assert nested.status_code == 400
        with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:  # part of a body, then gone
            sock.sendall(answer_head(port) + b'{"id": ')
        upgrade = raw(port, (f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: Upgrade\r\n"
                             "Upgrade: websocket\r\n\r\n").encode())
        assert upgrade.startswith(b"HTTP/1.1 400 ")
        run.expect("refused GET / from 127.0.0.1 (400): no upgrade", 30)
        assert httpx.post(run.base + "/api/answer", json={"id": q["id"], "reply": "kitchen"}).status_code == 200
        run.expect("So this is a kitchen, right?", 60)  # the session went on
        assert run.interrupt() == 130
    finally:
        run.stop()
    out = run.output
    assert not [line for line in out if "Traceback" in line or "Exception in ASGI" in line], "\n".join(out)
    assert len([line for line in out if "refused" in line]) == 2, "\n".join(out)


def test_an_unforeseen_error_is_a_500_and_one_line(logs: pytest.LogCaptureFixture) -> None:
    import asyncio

    from dialogue.web.guard import Guard, same_origin

    async def broken(scope: dict, receive: object, send: object) -> None:
        raise KeyError("a bug")

    sent: list[dict] = []

    async def send(message: dict) -> None:
        sent.append(message)

    scope = {"type": "http", "method": "GET", "path": "/api/state", "headers": [(b"host", b"127.0.0.1:8080")],
             "query_string": b"", "client": ("127.0.0.1", 5), "server": ("127.0.0.1", 8080)}
    asyncio.run(Guard(broken, token=None, loopback=True)(scope, None, send))
    assert sent[0]["status"] == 500
    errors = [r for r in logs.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1 and errors[0].exc_info is None and "KeyError" in errors[0].getMessage()
    assert same_origin("http://localhost", "http", "localhost:80")
    assert same_origin("HTTP://[::1]:8080", "http", "[::1]:8080")
    assert not same_origin("http://[::1]:8081", "http", "[::1]:8080") and not same_origin("http://a/b", "http", "a")
