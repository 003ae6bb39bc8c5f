"""`WebServer`: uvicorn serving the page's Starlette app (app.py) on a thread of its own.

The socket is bound here, before uvicorn starts, so that a port in use or an address that is
not this machine's is a DialogueError saying what to do, not a log line from another thread;
port 0 picks a free port (`port` then tells which). The agent keeps the main thread (Ctrl-C
reaches it as always); uvicorn installs no signal handlers off the main thread.
"""

from __future__ import annotations

import errno
import socket
import threading
import time
from typing import Any

from normbot.errors import DialogueError


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on (host, port); DialogueError with what to do when it cannot be had."""
    if not 0 <= port <= 65535:
        raise DialogueError(f"--web-port {port}: a port is a number from 1 to 65535 (0 picks a free one)")
    try:
        family, kind, proto, _, address = socket.getaddrinfo(host.strip("[]") or None, port, type=socket.SOCK_STREAM,
                                                             flags=socket.AI_PASSIVE)[0]
    except socket.gaierror as exc:
        raise DialogueError(f"--web-host {host}: not a known host name or address ({exc.strerror}); "
                            "give an IP address of this machine, 127.0.0.1 (this machine only) or 0.0.0.0 (all)") from exc
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(address)
        sock.listen(64)
    except OSError as exc:
        sock.close()
        where = f"{host}:{port}"
        if exc.errno == errno.EADDRINUSE:
            raise DialogueError(f"cannot serve the web page on {where}: the port is in use (another normbot "
                                "session or web server?); pass --web-port with a free port, or --web-port 0 "
                                "to pick one") from exc
        if exc.errno == errno.EADDRNOTAVAIL:
            raise DialogueError(f"cannot serve the web page on {where}: {host} is not an address of this machine; "
                                "pass --web-host with one of its addresses, or 0.0.0.0 for all") from exc
        if exc.errno == errno.EACCES:
            raise DialogueError(f"cannot serve the web page on {where}: ports below 1024 need root; "
                                "pass --web-port 8080 (or another above 1023)") from exc
        raise DialogueError(f"cannot serve the web page on {where}: {exc.strerror or exc}") from exc
    return sock


class WebServer:
    """uvicorn serving `app` on (host, port) in a daemon thread: `start()`, `stop()`."""

    def __init__(self, app: Any, host: str = "127.0.0.1", port: int = 8080, limits: Any = None) -> None:
        from .connections import Limits

        self.app, self.host, self.requested_port = app, host, port
        self.limits = limits if limits is not None else Limits()
        self._sock: socket.socket | None = None
        self._server: Any = None
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port served (the one picked, when 0 was asked)."""
        if self._sock is None:
            raise DialogueError("the web server is not started")
        return int(self._sock.getsockname()[1])

    def start(self, timeout_s: float = 10.0) -> None:
        """Bind, then serve until `stop()`; returns once the server accepts connections."""
        if self._server is not None:
            return
        try:
            import uvicorn
        except ImportError as exc:
            raise DialogueError("the web channel needs Starlette and uvicorn: pip install 'normbot[web]'") from exc
        self._sock = bind(self.host, self.requested_port)
        from .connections import protocol_class

        # the connections' caps, header timeout and log lines (connections.py); no WebSocket
        config = uvicorn.Config(self.app, log_level="warning", access_log=False, lifespan="off", ws="none",
                                http=protocol_class(self.limits), loop="asyncio", timeout_graceful_shutdown=1)
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._serve, args=(self._server, self._sock),
                                        name="normbot-web", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                self.stop()
                raise DialogueError(f"the web server on {self.host}:{self.requested_port} did not start "
                                    f"within {timeout_s:g} s")
            time.sleep(0.01)

    def _serve(self, server: Any, sock: socket.socket) -> None:
        """uvicorn's `run`, with the loop's errors as normbot lines (connections.loop_errors)."""
        import asyncio

        from .connections import loop_errors

        async def serve() -> None:
            asyncio.get_running_loop().set_exception_handler(loop_errors(self.limits))
            await server.serve(sockets=[sock])

        asyncio.run(serve())

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop serving (open event streams are cut after a second). Safe to call twice."""
        server, thread, sock = self._server, self._thread, self._sock
        self._server = self._thread = None
        if server is not None:
            server.should_exit = True
        if thread is not None:
            thread.join(timeout_s)
        if sock is not None:
            sock.close()
        self._sock = None
