"""The page's connections against the real server: half-sent headers are timed out, one address
cannot hold every connection, and what a network does anyway leaves one normbot line, never
uvicorn's advice or a traceback (dialogue/web/connections.py)."""

from __future__ import annotations

import logging
import os
import resource
import socket
import subprocess
import sys
import time

import pytest

pytest.importorskip("starlette")

from dialogue import ScriptedChannel  # noqa: E402
from dialogue.web import open_web  # noqa: E402
from dialogue.web.connections import Limits, Refusals  # noqa: E402
from run_helpers import ROOT, Lines  # noqa: E402

HALF = b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-a: "


def serve(limits: Limits):  # type: ignore[no-untyped-def]
    web = open_web(ScriptedChannel(), port=0, keyboard=False, write=lambda text: None, start=False)
    from dialogue.web import app as web_app
    from dialogue.web.uvicorn_server import WebServer

    server = WebServer(web_app.build_app(web.view, web.board), "127.0.0.1", 0, limits=limits)
    server.start()
    return web, server


def get_state(port: int, source: str = "127.0.0.2", timeout_s: float = 5.0) -> tuple[bytes, float]:
    """GET /api/state from `source` (another loopback address: another person), and how long it took."""
    began = time.monotonic()
    with socket.create_connection(("127.0.0.1", port), timeout=timeout_s, source_address=(source, 0)) as sock:
        sock.sendall(b"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        data = b""
        while chunk := sock.recv(65536):
            data += chunk
    return data, time.monotonic() - began


def closed_within(sock: socket.socket, timeout_s: float) -> bytes | None:
    """What the server sent before it closed `sock`, or None if it was still open after `timeout_s`."""
    sock.settimeout(timeout_s)
    data = b""
    try:
        while chunk := sock.recv(4096):
            data += chunk
    except socket.timeout:
        return None
    except ConnectionResetError:
        pass
    return data


def test_half_sent_headers_are_timed_out_with_408(logs: pytest.LogCaptureFixture) -> None:
    web, server = serve(Limits(header_timeout_s=0.5))
    try:
        with socket.create_connection(("127.0.0.1", server.port)) as sock:
            sock.sendall(HALF)
            got = closed_within(sock, 5.0)
        assert got is not None, "a connection with half-sent headers was still open after 5 s"
        assert got.startswith(b"HTTP/1.1 408")
        # a second request on a kept-alive connection is timed out the same way
        with socket.create_connection(("127.0.0.1", server.port)) as sock:
            sock.sendall(b"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            time.sleep(0.3)
            sock.sendall(HALF)
            got = closed_within(sock, 5.0)
        assert got is not None and b"408 Request Timeout" in got
        lines = [r.getMessage() for r in logs.records if r.name == "dialogue.web"]
        assert len(lines) == 1 and "did not arrive within 0.5 s" in lines[0], lines
        assert "Traceback" not in logs.text
    finally:
        server.stop()
        web.close()


def test_one_address_cannot_hold_every_connection(logs: pytest.LogCaptureFixture) -> None:
    web, server = serve(Limits(per_client=8, total=64, header_timeout_s=30))
    socks = []
    try:
        for _ in range(8):
            socks.append(socket.create_connection(("127.0.0.1", server.port)))
            socks[-1].sendall(HALF)
        time.sleep(0.2)
        over = [socket.create_connection(("127.0.0.1", server.port)) for _ in range(20)]
        socks += over
        for sock in over:  # closed at once, unread
            assert closed_within(sock, 2.0) is not None
        data, took = get_state(server.port)  # another address still gets in, at once
        assert data.startswith(b"HTTP/1.1 200") and took < 1.0
        lines = [r.getMessage() for r in logs.records if r.name == "dialogue.web"]
        assert len(lines) == 1 and "holds 8 connections" in lines[0] and "19 more" not in lines[0], lines
    finally:
        for sock in socks:
            sock.close()
        server.stop()
        web.close()


def test_refusals_are_one_line_per_kind_per_minute(caplog: pytest.LogCaptureFixture) -> None:
    now = [0.0]
    refusals = Refusals(clock=lambda: now[0])
    caplog.set_level(logging.INFO, logger="dialogue.web")
    for _ in range(1000):
        refusals.note("slow", "slow headers")
    refusals.note("many", "too many")
    now[0] = 61.0
    refusals.note("slow", "slow headers")
    lines = [r.getMessage() for r in caplog.records]
    assert lines == ["normbot: web page: slow headers", "normbot: web page: too many",
                     "normbot: web page: slow headers (and 999 more like it in the last 60 s)"]


def test_a_websocket_and_bytes_that_are_not_http_leave_one_normbot_line_each(logs: pytest.LogCaptureFixture) -> None:
    web, server = serve(Limits())
    try:
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as sock:
            sock.sendall(b"GET /api/events HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: Upgrade\r\nUpgrade: websocket\r\n"
                         b"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n")
            assert sock.recv(100).startswith(b"HTTP/1.1 400")
        upgrade = [r.getMessage() for r in logs.records]
        assert len(upgrade) == 1 and upgrade[0].startswith("normbot: web page: refused GET /api/events"), upgrade
        assert "pip install" not in logs.text
        logs.clear()
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as sock:
            sock.sendall(b"GET /\xff\xfe\x80 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            assert (closed_within(sock, 5) or b"").startswith(b"HTTP/1.1 400")
        lines = [r.getMessage() for r in logs.records]
        assert len(lines) == 1 and "127.0.0.1" in lines[0] and lines[0].startswith("normbot: web page:"), lines
    finally:
        server.stop()
        web.close()


def test_a_slow_header_flood_under_1024_open_files_leaves_the_page_answering(tmp_path: object) -> None:
    """The issue's attack: the server may open 1024 files; 1100 connections from one address
    each send half a header. Another person still gets the page's state within 1 s, and the
    server's output holds a few lines, no traceback."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (1024, 1024))

    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    proc = subprocess.Popen([sys.executable, str(ROOT / "tests" / "page_session.py"), "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.PIPE, text=True, env=env, preexec_fn=limit)
    socks: list[socket.socket] = []
    try:
        url = Lines(proc, "page_session.py").expect("http://", 30)
        port = int(url.rsplit(":", 1)[1].strip("/"))
        for _ in range(1100):
            try:
                sock = socket.create_connection(("127.0.0.1", port), timeout=2)
                sock.sendall(HALF)
                socks.append(sock)
            except OSError:
                pass
        time.sleep(0.5)
        data, took = get_state(port, timeout_s=5.0)
        assert data.startswith(b"HTTP/1.1 200") and took < 1.0, (data[:80], took)
    finally:
        for sock in socks:
            sock.close()
        proc.kill()
        _, err = proc.communicate(timeout=10)
    # never a traceback; running out of file descriptors for a moment (the burst's sockets are
    # accepted before the cap closes them) is at most normbot's own one line, not a flood of them
    assert "Traceback" not in err, err[-2000:]
    assert all(line.startswith("normbot: ") for line in err.splitlines() if line.strip()), err[-2000:]
    assert sum("Too many open files" in line for line in err.splitlines()) <= 1, err[-2000:]
    assert len(err.splitlines()) <= 5, err[-2000:]


def test_a_stream_cut_mid_burst_leaves_no_asyncio_lines(logs: pytest.LogCaptureFixture) -> None:
    """A page's event stream reset by its client (a phone that lost the network) while the robot
    sends a burst of changes: asyncio would log `socket.send() raised exception.` for each write
    after the fifth; the connection's writes stop once it is closing, and at most one normbot
    line says the page went away."""
    import struct

    logging.getLogger("asyncio").addHandler(logs.handler)
    web, server = serve(Limits())
    try:
        for attempt in range(2):
            sock = socket.create_connection(("127.0.0.1", server.port), timeout=5)
            sock.sendall(b"GET /api/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            assert sock.recv(4096).startswith(b"HTTP/1.1 200")
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            sock.close()  # a reset, not an orderly close
            for i in range(100):  # the burst: every part changes, each a write to the gone page
                web.view.set("status", {"text": "x" * 2000 + str(i)})
                web.view.log("robot", "y" * 500)
                if i % 20 == 0:
                    time.sleep(0.01)
            time.sleep(0.3)
        assert "socket.send() raised exception" not in logs.text
        assert not [r for r in logs.records if r.name.startswith(("asyncio", "uvicorn"))], logs.text
        assert len([r for r in logs.records if r.name == "dialogue.web"]) <= 1
    finally:
        logging.getLogger("asyncio").removeHandler(logs.handler)
        server.stop()
        web.close()


def test_a_flood_of_refused_requests_is_one_line_per_kind(logs: pytest.LogCaptureFixture) -> None:
    import httpx

    web = open_web(ScriptedChannel(), port=0, keyboard=False, require_token=True, write=lambda text: None)
    try:
        base = f"http://127.0.0.1:{web.server.port}"
        with httpx.Client() as client:
            for i in range(40):  # no token, then a wrong one: two kinds
                assert client.get(base + "/api/state").status_code == 403
                assert client.get(base + "/api/state", params={"token": f"wrong{i}"}).status_code == 403
        lines = [r.getMessage() for r in logs.records if r.name == "dialogue.web"]
        assert len(lines) == 2, lines
        assert "(403): no token" in lines[0] and "not this session's token" in lines[1]
    finally:
        web.close()
