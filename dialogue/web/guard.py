"""`Guard`, the ASGI middleware in front of the page's app, and the parsing it needs.

A WebSocket or any other upgrade is refused (the app has none); on a loopback address the Host
header must name the loopback (a DNS-rebinding page cannot reach the app); with a token every
request must carry it, once (query `token`, header `X-Normbot-Token`, or the cookie the page
sets, read by name whatever else the Cookie header holds: `cookie_values`), else 403; a POST
must be JSON from the page's own origin, scheme included (`same_origin`: no cross-site form can
answer). Every HTML response may not be framed by another site (no click-jacking of the Yes
button) and sends no Referer (the token stays here).

A refused request is one line on the `dialogue.web` logger (the operator's terminal), never a
traceback (`refused`): hostile input is expected on a network; a kind of refusal that repeats
is one line per minute (connections.Refusals). So is anything the app did not foresee (a 500,
one line with where it happened; the traceback at DEBUG level only). Plain ASGI: no Starlette.
"""

from __future__ import annotations

import base64
import hashlib
import json
import logging
import re
import secrets
from importlib.resources import files
from typing import TYPE_CHECKING, Any, Awaitable, Callable
from urllib.parse import parse_qs, urlsplit

from .addresses import is_loopback

if TYPE_CHECKING:  # pragma: no cover
    from .connections import Refusals

TOKEN_HEADER = "x-normbot-token"
#: One line per refused request (what, from where, why), on the operator's terminal.
log = logging.getLogger("dialogue.web")
#: Sent with the page: no other site may frame it, it loads nothing from elsewhere, no Referer.
PAGE_HEADERS = {
    "Cache-Control": "no-store",
    "Content-Security-Policy": ("default-src 'self'; img-src 'self' data:; frame-ancestors 'none'; "
                                "base-uri 'none'; form-action 'none'"),
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "X-Content-Type-Options": "nosniff",
}

ASGIApp = Callable[[dict, Callable[[], Awaitable[dict]], Callable[[dict], Awaitable[None]]], Awaitable[None]]

FORBIDDEN = ("This page needs the session's token: open the address that `normbot run` "
             "printed, with its ?token=... part (a session on the same --state folder keeps it)")

#: For a person: the page's address without the session's token (an old address after the
#: robot's program restarted on another state folder, or one typed without its ?token= part).
#: The page is static/forbidden.html; its one inline style is allowed by its hash in its CSP
#: (the page's CSP allows no inline style: without the hash the browser drops it).
FORBIDDEN_PAGE = files("dialogue.web").joinpath("static", "forbidden.html").read_text(encoding="utf-8")
FORBIDDEN_STYLE = FORBIDDEN_PAGE.split("<style>", 1)[1].split("</style>", 1)[0]

#: The 403 page's CSP: the page's own, with its style allowed by its hash.
FORBIDDEN_HEADERS = {**PAGE_HEADERS, "Content-Security-Policy": PAGE_HEADERS["Content-Security-Policy"] +
                     "; style-src 'sha256-" + base64.b64encode(hashlib.sha256(FORBIDDEN_STYLE.encode()).digest()).decode()
                     + "'"}


def cookie_name(port: int) -> str:
    """The token's cookie, one per port (cookies do not tell ports apart; sessions may run side by side)."""
    return f"normbot_token_{port}"


def refused(scope: dict, status: int, why: str, refusals: Refusals | None = None) -> None:
    """The one line a refused request leaves in the operator's terminal (never the token: the
    query is not shown; control characters in the path are escaped). With `refusals`, a kind
    of refusal (its status and reason, quoted values aside) is one line per minute, saying how
    many more there were: a flood of refused requests does not fill the terminal."""
    client = (scope.get("client") or ("?", 0))[0]
    path = json.dumps(str(scope.get("path", "")))[1:-1][:120]
    text = f"refused {scope.get('method', '?')} {path} from {client} ({status}): {why}"
    if refusals is None:
        log.warning("normbot: web page: %s", text)
        return
    refusals.note(f"{status}:{_QUOTED.sub('...', why)}", text)


#: What a refusal's reason quotes (a Host, an Origin): not part of its kind.
_QUOTED = re.compile(r"'[^']*'|\"[^\"]*\"")


class Guard:
    """Upgrade, Host, token and origin checks in front of the app, the page's headers on every
    HTML response, and a last resort for errors (see the module docstring)."""

    def __init__(self, app: ASGIApp, *, token: str | None, loopback: bool, refusals: Refusals | None = None) -> None:
        self.app, self.token, self.loopback = app, token, loopback
        self.refusals = refusals

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] == "websocket":  # none is served: refused before any check could be missed
            await send({"type": "websocket.close", "code": 1008})
            return
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        why = self._check(scope)
        if why is not None:
            status, text = why
            refused(scope, status, text, self.refusals)
            if status == 403 and self.token is not None and scope["path"] == "/":
                await plain_response(send, 403, FORBIDDEN_PAGE, "text/html")  # a person opening the page: words
                return
            advice = f". {FORBIDDEN}" if status == 403 and self.token is not None else ""
            await plain_response(send, status, f"{status} {_REASONS[status]}: {text}{advice}\n")
            return
        started = False

        async def send_with_headers(message: dict) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
                headers = list(message.get("headers", []))
                given = {k.decode("latin-1").lower(): v for k, v in headers}
                if given.get("content-type", b"").startswith(b"text/html"):  # every page, not only "/"
                    headers += [(k.lower().encode(), v.encode()) for k, v in PAGE_HEADERS.items()
                                if k.lower() not in given]
                    message = {**message, "headers": headers}
            await send(message)

        try:
            await self.app(scope, receive, send_with_headers)
        except Exception as exc:  # a bug, not a hostile request: one line, the traceback at DEBUG level
            frame = exc.__traceback__
            while frame is not None and frame.tb_next is not None:
                frame = frame.tb_next
            where = "" if frame is None else f" at {frame.tb_frame.f_code.co_filename}:{frame.tb_lineno}"
            log.error("normbot: web page: %s %s failed (500): %s: %s%s", scope.get("method"), scope.get("path"),
                      type(exc).__name__, exc, where)
            log.debug("the traceback", exc_info=True)
            if not started:
                await plain_response(send, 500, "500 Internal Server Error: see the robot's terminal\n")

    def _check(self, scope: dict) -> tuple[int, str] | None:
        """Why the request is refused (status, reason), or None to let it in."""
        headers: dict[str, list[str]] = {}
        for k, v in scope["headers"]:
            headers.setdefault(k.decode("latin-1").lower(), []).append(v.decode("latin-1"))
        if "upgrade" in headers:  # ws="none": uvicorn would hand a WebSocket handshake on as a GET
            return 400, "no upgrade (WebSocket or other) is served here; the page uses plain HTTP"
        host = (headers.get("host") or [""])[0].lower()
        if self.loopback and not is_loopback(host_name(host)):
            return 400, f"host {host!r} is not this machine's loopback address"
        if self.token is not None:
            why = self._token_refused(scope, headers)
            if why is not None:
                return 403, why
        if scope["method"] == "POST":
            if (headers.get("content-type") or [""])[0].split(";")[0].strip().lower() != "application/json":
                return 415, "send JSON"
            for origin in headers.get("origin", []):
                if not same_origin(origin, scope.get("scheme", "http"), host):
                    return 403, f"a page from {origin!r} may not answer here"
        return None

    def _token_refused(self, scope: dict, headers: dict[str, list[str]]) -> str | None:
        """Why the request's token does not let it in, or None. Exactly one value in the address
        and at most one header; when either is given, each must be the token (a cookie left by an
        older session on this port is not asked then); else the cookie the page set."""
        assert self.token is not None
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"), keep_blank_values=True)
        in_query, in_header = query.get("token", []), headers.get(TOKEN_HEADER, [])
        if len(in_query) > 1 or len(in_header) > 1:
            return "more than one token was given"
        given = in_query + in_header
        if not given:
            given = cookie_values(headers.get("cookie", []), cookie_name((scope.get("server") or ("", 0))[1]))[:1]
            if not given:
                return "no token"
        if all(secrets.compare_digest(g.encode(), self.token.encode()) for g in given):
            return None
        return "that is not this session's token"


_REASONS = {400: "Bad Request", 403: "Forbidden", 408: "Request Timeout", 413: "Content Too Large",
            415: "Unsupported Media Type"}


def cookie_values(headers: list[str], name: str) -> list[str]:
    """The values of cookie `name` in Cookie headers, read by name whatever else they hold.

    `http.cookies.SimpleCookie.load` gives up at the first cookie it finds malformed (another app
    on this host may set `prefs={"theme":"dark"}`; cookies are shared across ports) and drops all
    that follow it, ours included: so each `name=value` pair is split off on its own."""
    found = []
    for header in headers:
        for pair in header.split(";"):
            key, sep, value = pair.partition("=")
            if sep and key.strip() == name:
                value = value.strip()
                if len(value) >= 2 and value[0] == value[-1] == '"':
                    value = value[1:-1]
                found.append(value)
    return found


def same_origin(origin: str, scheme: str, host: str) -> bool:
    """True when the Origin header names this server: the same scheme, host and port as the
    request's own (`host` its Host header; a missing port is the scheme's default)."""
    try:
        parts = urlsplit(origin.strip().lower())
        port = parts.port
    except ValueError:
        return False
    if parts.scheme != scheme or parts.path or parts.query or parts.fragment or parts.username is not None:
        return False
    default = {"http": 80, "https": 443}.get(scheme)
    name = host_name(host).strip("[]")
    mine = host[len(host_name(host)):].lstrip(":")
    return parts.hostname == name and (port or default) == (int(mine) if mine.isdigit() else default)


def host_name(host: str) -> str:
    """The host of a Host header, without its port ("[::1]:8080" -> "[::1]")."""
    if host.startswith("["):
        return host.split("]", 1)[0] + "]"
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


async def plain_response(send: Any, status: int, text: str, media: str = "text/plain") -> None:
    body = text.encode()
    headers = [(b"content-type", f"{media}; charset=utf-8".encode()), (b"content-length", str(len(body)).encode())]
    if media == "text/html":  # the same headers on every HTML response (the 403 page's allow its style)
        page = FORBIDDEN_HEADERS if text is FORBIDDEN_PAGE else PAGE_HEADERS
        headers += [(k.lower().encode(), v.encode()) for k, v in page.items()]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
