"""dialogue.web: the `web` channel, a page where the human partner answers (Pepper's tablet, a
phone, a laptop) and the operator watches what the robot sees, decides and learns.

Four parts, one job each, assembled once (`parts.py`: `open_web`, or `serve_page` then
`answer_on_page` as `agent.factory` does): `PageServer` (page_server.py) serves `app.py`'s Starlette
app, behind `guard.py`'s checks, with uvicorn (`uvicorn_server.py`) on a thread of its own and knows
the page's address (addresses.py) and token;
`PagePublisher` (publisher.py) puts what the page shows in a `LiveView` (view.py); `Keyboard`
(keyboard.py) reads the lines typed beside it; `WebChannel` (channel.py) is the Channel, keeping
the open question on an `AnswerBoard` (board.py: ids, first answer wins). The page, its script
and its style sheet are package data (static/). Starlette, uvicorn and sse-starlette are
imported only when the page is served (`pip install 'normbot[web]'`). See docs/web.md.
"""

from .board import AnswerBoard, OpenQuestion, Submission
from .channel import HearsAnswers, WebChannel
from .keyboard import Keyboard
from .parts import Served, WebParts, answer_on_page, open_web, serve_page
from .publisher import PagePublisher
from .page_server import PageServer
from .view import LiveView

__all__ = ["AnswerBoard", "HearsAnswers", "Keyboard", "LiveView", "OpenQuestion", "PagePublisher", "PageServer",
           "Served", "Submission", "WebChannel", "WebParts", "answer_on_page", "open_web", "serve_page"]
