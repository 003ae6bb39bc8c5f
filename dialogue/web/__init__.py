"""dialogue.web: the `web` channel, a page where the human partner answers (Pepper's tablet, a
phone, a laptop) and the operator watches what the robot sees, decides and learns.

`WebChannel` (channel.py) is the Channel; it serves `app.py`'s Starlette app with uvicorn
(`server.py`) on a thread of its own, keeps the open question on an `AnswerBoard` (board.py: ids,
first answer wins) and what the page shows in a `LiveView` (view.py). The page, its script and
its style sheet are package data (static/). Starlette, uvicorn and sse-starlette are imported
only when the channel starts (`pip install 'normbot[web]'`). See docs/web.md.
"""

from .board import AnswerBoard, OpenQuestion, Submission
from .channel import WebChannel
from .view import LiveView

__all__ = ["AnswerBoard", "LiveView", "OpenQuestion", "Submission", "WebChannel"]
