"""The web channel's ASGI app (Starlette): the page, its assets, the live event stream, answers.

    GET  /               the page (dialogue/web/static/index.html)
    GET  /static/...     its script and style sheet, from the package (no CDN: robots are often offline)
    GET  /api/state      every part of the live view as one JSON object
    GET  /api/events     server-sent events: {"part", "data"} for every part at once, then each change;
                         {"part": "end"} when the session is over
    GET  /api/frame      the latest camera frame (JPEG, or PNG without OpenCV)
    GET  /api/label      ?text=...: the place name as the robot would file it, and a known one it is
                         close to ("bath room" -> bathroom), the terminal's near-duplicate check
    POST /api/close      {}: the person is done with the summary (only once the session is over, else 409):
                         the robot's program may stop serving the page
    POST /api/forget     {"place", "confirm": true}: forget the last place the robot finished (forget.py), 200 once
                         the KB and the scene model are on disk; 409 when it is not the last one or the robot works
    POST /api/answer     {"id", "reply", "client"}: an answer to the open question (JSON only, MAX_BODY bytes at most);
                         200 once the robot has it on disk (or has moved on), 202 when it has taken it
                         but not yet recorded it within SETTLE_S seconds, 409 when it was not the one taken

The endpoints are module-level functions over the app's state (`request.app.state.page`, a
`PageState`: the view, the board, the token, the timeouts), declared once in `ROUTES`;
`build_app` puts them behind `Guard` (guard.py: upgrades, Host, token, origin, the page's
headers, one line per refusal or error), after encode/starlette's own examples: no globals.
The answer route reads at most MAX_BODY bytes within BODY_TIMEOUT_S seconds. This module
imports Starlette: it is imported only when the page is served (page_server.py).
"""

from __future__ import annotations

import asyncio
import json
import re
import secrets
import time
from dataclasses import dataclass, field
from importlib.resources import files
from typing import Any

import anyio
from sse_starlette.sse import EventSourceResponse
from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.requests import ClientDisconnect, Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from normbot.errors import DialogueError

from ..labels import find_near_duplicate, normalise_label
from .board import ACCEPTED, AnswerBoard, check_reply
from .connections import Refusals
from .forget import LastPlace
from .guard import PAGE_HEADERS, ASGIApp, Guard, cookie_name, log, refused
from .view import LiveView

#: How long an answer's response waits for the robot to record it (a norm answer: milliseconds).
SETTLE_S = 10.0
#: The largest answer body taken (an answer is a few dozen bytes; MAX_REPLY characters at most).
MAX_BODY = 4096
#: How long an answer's body may take to arrive (a few dozen bytes: well under a second).
BODY_TIMEOUT_S = 10.0

#: The page's own assets in index.html (href="static/style.css", src="static/app.js").
ASSET = re.compile(r'\b(href|src)="(static/[^"?#]+)"')
STATIC = files("dialogue.web").joinpath("static")
NO_STORE = {"Cache-Control": "no-store"}


@dataclass
class PageState:
    """What the endpoints serve, on the app (`app.state.page`): the live view, the answer board,
    the session's token (None: none needed), how long an answer waits to be recorded and how long
    its body may take, and the refusals logged (one line per kind per minute)."""

    view: LiveView
    board: AnswerBoard
    token: str | None = None
    settle_s: float = SETTLE_S
    body_timeout_s: float = BODY_TIMEOUT_S
    refusals: Refusals = field(default_factory=Refusals)
    last_place: LastPlace | None = None


def served(request: Request) -> PageState:
    """The state of the app that `request` came to."""
    state: PageState = request.app.state.page
    return state


async def page(request: Request) -> Response:
    """GET /: the page, with the token in its assets' addresses and in a cookie when it was given."""
    s = served(request)
    s.view.page_loaded_at = time.monotonic()  # a page reported in (Pepper's tablet is told it loaded)
    html = STATIC.joinpath("index.html").read_text(encoding="utf-8")
    token = s.token
    if token is not None:  # the assets carry the token in their address too, not only in the cookie
        html = ASSET.sub(lambda m: f'{m.group(1)}="{m.group(2)}?token={token}"', html)
    response = HTMLResponse(html, headers=PAGE_HEADERS)
    given = request.query_params.get("token")
    if token is not None and given and secrets.compare_digest(given.encode(), token.encode()):
        response.set_cookie(cookie_name(request.scope["server"][1]), token, httponly=True, samesite="strict")
    return response


async def state(request: Request) -> Response:
    """GET /api/state: every part of the view."""
    return JSONResponse(served(request).view.snapshot(), headers=NO_STORE)


async def events(request: Request) -> Response:
    """GET /api/events: every part at once, then each change, then {"part": "end"}."""
    view = served(request).view

    async def stream() -> Any:
        # subscribed here, not in the handler: a stream that never starts (HEAD, a client gone
        # at once) leaves nothing behind; and before the snapshot, so nothing is missed
        subscriber = view.subscribe(asyncio.get_running_loop())
        try:
            for part in view.snapshot():
                yield {"data": view.message(part)}
            while True:
                parts = await subscriber.changed()
                if parts is None:
                    yield {"data": json.dumps({"part": "end", "data": None})}
                    return
                for part in parts:
                    yield {"data": view.message(part)}  # encoded once for every page
        finally:
            view.unsubscribe(subscriber)

    return EventSourceResponse(stream(), ping=10, headers={**NO_STORE, "X-Accel-Buffering": "no"})


async def frame(request: Request) -> Response:
    """GET /api/frame: the latest camera frame, 404 before the first."""
    latest = await asyncio.to_thread(served(request).view.frame)  # encoding takes a few ms: not on the loop
    if latest is None:
        return Response(status_code=404, headers=NO_STORE)
    version, data, media = latest
    # not cached: versions count from 1 again in the next session on the same port, and the
    # page asks only when the version changes anyway
    return Response(data, media_type=media, headers={**NO_STORE, "X-Frame-Version": str(version)})


async def label(request: Request) -> Response:
    """GET /api/label?text=...: the name as the robot files it, and a known name it is close to."""
    text = request.query_params.get("text", "")
    try:
        name = normalise_label(check_reply(text))
    except DialogueError as exc:
        return JSONResponse({"label": None, "near": None, "known": False, "error": str(exc)})
    known = list((served(request).view.get("question") or {}).get("labels") or [])
    return JSONResponse({"label": name, "known": name in known, "near": find_near_duplicate(name, known),
                         "error": None})


async def read_json(request: Request, s: PageState) -> Any:
    """A POST's body as JSON, at most MAX_BODY bytes within `body_timeout_s`; or the Response
    that refuses it (one line in the operator's terminal)."""
    def invalid(status: int, error: str) -> Response:
        refused(request.scope, status, error, s.refusals)
        return JSONResponse({"status": "invalid", "error": error}, status_code=status,
                            headers={"Connection": "close"} if status in (408, 413) else None)

    raw = b""
    try:
        with anyio.fail_after(s.body_timeout_s):  # a body sent in part, then nothing, holds no handler
            async for chunk in request.stream():  # read up to MAX_BODY, whatever Content-Length says
                raw += chunk
                if len(raw) > MAX_BODY:
                    return invalid(413, f"the body is over {MAX_BODY} bytes")
    except TimeoutError:
        return invalid(408, f"the body did not arrive within {s.body_timeout_s:g} s")
    except ClientDisconnect:  # the client went away: nobody to answer, nothing to tell the operator
        client = (request.scope.get("client") or ("?", 0))[0]
        log.info("normbot: web page: a client (%s) went away before its body was read", client)
        return Response(status_code=400)
    try:
        return json.loads(raw)
    except RecursionError:
        return invalid(400, "the body is not JSON that can be read (nested too deeply)")
    except ValueError:
        return invalid(400, "the body is not JSON")


async def answer(request: Request) -> Response:
    """POST /api/answer: the first answer to the open question wins; 200 once it is on disk."""
    s = served(request)
    body = await read_json(request, s)
    if isinstance(body, Response):
        return body
    if not isinstance(body, dict) or not isinstance(body.get("id"), str):
        refused(request.scope, 400, "send {\"id\": QUESTION_ID, \"reply\": TEXT}", s.refusals)
        return JSONResponse({"status": "invalid", "error": "send {\"id\": QUESTION_ID, \"reply\": TEXT}"},
                            status_code=400)
    client = body.get("client")
    try:
        result = s.board.submit(body["id"], body.get("reply"), "page",
                                client=client[:64] if isinstance(client, str) else None)
    except DialogueError as exc:
        return JSONResponse({"status": "invalid", "error": str(exc)}, status_code=422)
    question = None if result.question is None else result.question.as_dict()
    if result.status != ACCEPTED:
        return JSONResponse({"status": result.status, "question": question}, status_code=409)
    # durable before acknowledged: the 200 waits until the robot has the answer on disk (it
    # records a norm answer in the KB's evidence log, fsynced) or has moved on to its next question
    recorded = await anyio.to_thread.run_sync(s.board.wait_settled, body["id"], s.settle_s)
    return JSONResponse({"status": result.status, "question": question, "recorded": recorded},
                        status_code=200 if recorded else 202)


async def forget(request: Request) -> Response:
    """POST /api/forget {"place", "confirm": true}: forget the last place the robot finished, as
    `normbot forget PLACE` does (forget.LastPlace); 200 once the KB and the model are on disk."""
    s = served(request)
    body = await read_json(request, s)
    if isinstance(body, Response):
        return body
    if not isinstance(body, dict) or not isinstance(body.get("place"), str) or body.get("confirm") is not True:
        error = "send {\"place\": PLACE_ID, \"confirm\": true}"
        refused(request.scope, 400, error, s.refusals)
        return JSONResponse({"status": "invalid", "error": error}, status_code=400)
    if s.last_place is None:
        return JSONResponse({"status": "refused", "error": "this session cannot forget a place from the page"},
                            status_code=409, headers=NO_STORE)
    status, reply = await anyio.to_thread.run_sync(s.last_place.forget, body["place"])
    return JSONResponse(reply, status_code=status, headers=NO_STORE)


async def close(request: Request) -> Response:
    """POST /api/close: the person is done with the summary (409 while the session runs)."""
    board = served(request).board
    if not board.closed:
        return JSONResponse({"status": "open", "error": "the session is not over"}, status_code=409)
    board.dismissed.set()
    return JSONResponse({"status": "closed"}, headers=NO_STORE)


ROUTES = [
    Route("/", page), Route("/api/state", state), Route("/api/events", events), Route("/api/frame", frame),
    Route("/api/label", label), Route("/api/answer", answer, methods=["POST"]),
    Route("/api/close", close, methods=["POST"]), Route("/api/forget", forget, methods=["POST"]),
    Mount("/static", StaticFiles(packages=[("dialogue.web", "static")]), name="static"),
]


def build_app(view: LiveView, board: AnswerBoard, *, token: str | None = None, loopback: bool = True,
              settle_s: float = SETTLE_S, body_timeout_s: float = BODY_TIMEOUT_S,
              last_place: LastPlace | None = None) -> ASGIApp:
    """The page's ASGI app over `view` and `board`; `token` (None: none needed) and `loopback`
    (the Host check) as `Guard` describes; an answer's body must arrive within `body_timeout_s`;
    `last_place`: what POST /api/forget forgets (None: nothing)."""
    page_state = PageState(view, board, token, settle_s, body_timeout_s, last_place=last_place)
    app = Starlette(routes=ROUTES, middleware=[Middleware(Guard, token=token, loopback=loopback,
                                                          refusals=page_state.refusals)])
    app.state.page = page_state
    return app
