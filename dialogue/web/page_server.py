"""`PageServer`: the page's server lifecycle, and where the page can be opened.

It serves `app.py`'s app over a `LiveView` and an `AnswerBoard` (uvicorn on a thread of its own,
`uvicorn_server.py`). Safe by default: it serves 127.0.0.1 only; on any other address (`host`) every
request must carry a random token (`url` has it), else 403: this session's own, or the one
`token_source` gives (the state folder's, kept over a restart: agent.state.StateDir.web_token). Connected in
`start()` (or `with`), not in `__init__`; `close()` refuses further answers, ends the pages'
streams and stops the server.
"""

from __future__ import annotations

import secrets
from typing import Callable

from normbot.errors import DialogueError

from .addresses import address_towards, is_loopback, is_wildcard, local_addresses
from .board import AnswerBoard
from .forget import LastPlace
from .uvicorn_server import WebServer
from .view import LiveView


class PageServer:
    """Serves the page over `view` and `board` on (`host`, `port`; 0: a free one).

    require_token: None = on every address but the loopback; `token_source`: where the token
    comes from when one is needed (default: made for this session); `title` is the page's."""

    def __init__(self, view: LiveView, board: AnswerBoard, *, host: str = "127.0.0.1", port: int = 8080,
                 require_token: bool | None = None, title: str = "normbot",
                 token_source: Callable[[], str] | None = None) -> None:
        self.view, self.board = view, board
        self.host, self.title = host, title
        self.loopback = is_loopback(host)
        needs = (not self.loopback) if require_token is None else require_token
        make = token_source or (lambda: secrets.token_urlsafe(16))
        self.token: str | None = make() if needs else None
        self._port = port
        #: The page's "forget the last place" (forget.py), served at POST /api/forget.
        self.last_place = LastPlace(view)
        self._server: WebServer | None = None

    @property
    def serving(self) -> bool:
        """Whether the page is served now."""
        return self._server is not None

    def start(self) -> str:
        """Serve the page; returns its `url`. DialogueError when the address cannot be served."""
        if self._server is None:
            from .app import build_app

            server = WebServer(build_app(self.view, self.board, token=self.token, loopback=self.loopback,
                                         last_place=self.last_place),
                               self.host, self._port)
            server.start()
            self._server = server
            self.view.set("session", {"title": self.title, "state": "running", "token": self.token is not None,
                                      "id": self.board.session})
        return self.url

    @property
    def port(self) -> int:
        """The port served (the one picked when 0 was asked)."""
        if self._server is None:
            raise DialogueError("the web page is not served: call start() first")
        return self._server.port

    def url_for(self, address: str) -> str:
        """The page's address on `address` (with the token when one is needed)."""
        host = f"[{address}]" if ":" in address and not address.startswith("[") else address
        return f"http://{host}:{self.port}/" + (f"?token={self.token}" if self.token else "")

    @property
    def url(self) -> str:
        """The address to open: on this machine for the loopback, else the first address served."""
        return self.urls[0]

    @property
    def urls(self) -> list[str]:
        """Every address the page can be opened at (0.0.0.0: each of this machine's addresses)."""
        if is_wildcard(self.host):
            return [self.url_for(a) for a in (local_addresses() or ["127.0.0.1"])]
        return [self.url_for(self.host)]

    def url_towards(self, peer: str) -> str | None:
        """The address another device on `peer`'s network (Pepper's tablet) opens, or None when
        the page is served only where that device cannot reach it (the loopback, another address)."""
        if self.loopback:
            return self.url_for(self.host) if is_loopback(peer) else None
        if is_wildcard(self.host):
            mine = "127.0.0.1" if is_loopback(peer) else address_towards(peer)
            return None if mine is None else self.url_for(mine)
        return self.url_for(self.host)

    def close(self, reason: str = "the session ended") -> None:
        """Refuse further answers, tell every page the session ended, stop serving. Safe twice."""
        self.board.close(reason)
        if self._server is not None:
            self.view.set("session", {**(self.view.get("session") or {}), "state": "ended", "reason": reason})
            self.view.close()
            self._server.stop()
            self._server = None

    def __enter__(self) -> "PageServer":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
