"""The page's parts as declared (dialogue/web/schema.py) against what static/app.js draws (its
`draw` table, parsed) and against what the robot's side really sends: a key renamed on one side
only, or a part the page cannot draw, fails here instead of leaving a blank on the page."""

from __future__ import annotations

import re
import typing
from pathlib import Path
from typing import Any

import numpy as np

from agent.loop import VisitReport
from agent.reasoner import decide
from agent.webview import WebView, curve_point, location_view
from dialogue.questions import Question
from dialogue.web import AnswerBoard, LiveView, PagePublisher, schema
from dialogue.web.view import PARTS
from knowledge import NormKB

APP_JS = Path(__file__).resolve().parents[1] / "dialogue" / "web" / "static" / "app.js"

#: Keys the robot sends that the page does not draw: for scripts reading /api/state (docs/web.md).
NOT_DRAWN = {
    "SessionPart": {"title", "token", "reason"}, "QuestionPart": {"about"}, "LocationPart": {"distance"},
    "FramePart": {"width", "height"}, "DecisionItem": {"rule", "P", "O", "prior"}, "OperatorTable": {"name"},
    "CurvePoint": {"location", "label", "new", "prediction", "questions"},
}
#: Keys the page still reads that no robot of this version sends (an older robot sent the room
#: types with every question; app.js keeps reading them).
OLDER_ROBOTS = {"QuestionPart": {"rooms"}}


def without_strings_and_comments(js: str) -> str:
    """The script with its string literals emptied and its comments removed (braces in neither)."""
    out, i, n = [], 0, len(js)
    while i < n:
        c = js[i]
        if c in "\"'":
            j = i + 1
            while js[j] != c:
                j += 2 if js[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
        elif js.startswith("/*", i):
            i = js.index("*/", i) + 2
        elif js.startswith("//", i) and (i == 0 or js[i - 1] != ":"):
            i = js.index("\n", i)
        else:
            out.append(c)
            i += 1
    return "".join(out)


JS = without_strings_and_comments(APP_JS.read_text(encoding="utf-8"))


def block(start: int) -> str:
    """The text from the brace at or after `start` to its matching brace."""
    open_at = JS.index("{", start)
    depth = 0
    for k in range(open_at, len(JS)):
        depth += {"{": 1, "}": -1}.get(JS[k], 0)
        if depth == 0:
            return JS[open_at:k + 1]
    raise AssertionError("unbalanced braces in app.js")


def function(name: str) -> tuple[list[str], str]:
    """A named function's parameters and body."""
    m = re.search(rf"\bfunction {name}\s*\(([^)]*)\)", JS)
    assert m, f"app.js has no function {name}"
    return [p.strip() for p in m.group(1).split(",") if p.strip()], block(m.end())


def draw_table() -> dict[str, tuple[list[str], str]]:
    """app.js's `draw` table: part name -> (the drawer's parameters, its body)."""
    m = re.search(r"\bvar draw = ", JS)
    assert m, "app.js has no draw table"
    table = block(m.end())[1:-1]
    entries: dict[str, tuple[list[str], str]] = {}
    at = 0
    for entry in re.finditer(r"(\w+)\s*:\s*(function\s*\(([^)]*)\)|\w+)", table):
        if entry.start() < at:
            continue  # inside an inline drawer's body
        if entry.group(2).startswith("function"):
            start = JS.index("{", m.end() + 1 + entry.end())  # in the script: the table starts after its "{"
            body = block(start)
            entries[entry.group(1)] = ([p.strip() for p in entry.group(3).split(",") if p.strip()], body)
            at = start - (m.end() + 1) + len(body)
        else:
            entries[entry.group(1)] = function(entry.group(2))
            at = entry.end()
    return entries


def reads(body: str, name: str) -> set[str]:
    """The keys read from the variable (or expression) `name` in `body`: `name.key`."""
    return set(re.findall(rf"(?<![\w.]){name}\s*\.\s*(\w+)", body))


def innermost_function(at: int) -> str:
    """The body of the innermost function around the offset `at` of the script."""
    spans = []
    for m in re.finditer(r"\bfunction\s*\w*\s*\([^)]*\)", JS):
        start = JS.index("{", m.end())
        body = block(start)
        if start <= at < start + len(body):
            spans.append(body)
    return min(spans, key=len)


def part_reads(params: list[str], body: str) -> set[str]:
    """Every key of a part the page reads: from the drawer's parameter, from the state field it
    keeps the part in (`state.X = param`) anywhere, and from plain aliases of that field
    (`var q = state.X;`) in the function that makes them."""
    if not params:
        return set()
    keys = reads(body, params[0])
    for kept in re.findall(rf"\bstate\.(\w+)\s*=\s*{params[0]}\s*;", body):
        keys |= reads(JS, rf"state\.{kept}")
        for alias in re.finditer(rf"(?:\bvar\s+|,\s*)(\w+)\s*=\s*state\.{kept}\s*[;,]", JS):
            keys |= reads(innermost_function(alias.start()), alias.group(1))
    return keys


def declared(td: Any) -> set[str]:
    return set(typing.get_type_hints(td))


def check(td: Any, read: set[str]) -> None:
    name = td.__name__
    expected = (declared(td) - NOT_DRAWN.get(name, set())) | OLDER_ROBOTS.get(name, set())
    assert read == expected, (f"{name}: app.js reads {sorted(read - expected)} not declared, "
                              f"and does not read {sorted(expected - read)}")


def test_every_part_the_page_draws_is_declared_and_every_declared_part_is_drawn() -> None:
    drawn = draw_table()
    assert set(drawn) == set(schema.PART_TYPES) == set(PARTS)
    assert tuple(schema.PART_TYPES) == PARTS  # the order the page receives them in at once


def test_the_keys_app_js_reads_are_the_declared_ones() -> None:
    drawn = draw_table()
    for part, td in schema.PART_TYPES.items():
        params, body = drawn[part]
        if typing.get_origin(td) is list:  # the log: a list of lines, read as lines[i].key
            (item,) = typing.get_args(td)
            check(item, reads(body, rf"{params[0]}\[\w+\]"))
            continue
        check(td, part_reads(params, body))
    # the parts' nested items, where app.js walks into them
    _, decisions = function("drawDecisions")
    _, action_words = function("actionWords")
    check(schema.DecisionItem, reads(decisions, "it") | reads(action_words, "it"))
    _, table = function("drawTable")
    _, cell_words = function("cellWords")
    check(schema.OperatorTable, reads(table, "t"))
    check(schema.TableRow, reads(table, r"t\.rows\[r\]") | reads(action_words, "it"))
    check(schema.TableCell, reads(table, "cell") | reads(cell_words, "cell"))
    _, curve = function("drawCurve")
    check(schema.CurvePoint, reads(curve, "p"))
    _, summary = function("drawSummary")
    _, seen = function("seen")
    check(schema.Visit, reads(summary, "v") | reads(seen, "v"))
    _, who = function("who")
    check(schema.Answered, reads(who, "answered") | reads(JS, r"q\.answered"))


def keys_fit(td: Any, data: dict[str, Any]) -> None:
    assert td.__required_keys__ <= set(data) <= declared(td), (td.__name__, sorted(data))


def test_what_the_robot_sends_has_the_declared_keys() -> None:
    """A session's parts as the publisher and the agent's side build them, at a place, after its
    questions and decisions, and at the end."""
    kb = NormKB(rule="paper")
    kb.add_context("kitchen")
    kb.add_answer("kitchen", "walk", "P", True, location="01-kitchen")
    view, board = LiveView(), AnswerBoard()
    page = PagePublisher(view, board, kb)
    web = WebView(page, kb)
    view.set("session", {"title": "normbot", "state": "running", "token": False, "id": board.session})
    page.begin_place("01-kitchen")
    keys_fit(schema.LocationPart, view.get("location"))
    page.show_frame(np.zeros((4, 6, 3), np.uint8))
    page.show_prompt("Take me to the next place and press Enter")
    keys_fit(schema.StatusPart, view.get("status"))
    question = page.question("May I walk here?", Question("kitchen", "walk", "P"))
    board.submit(question.id, "yes", "page", client="p1")
    page.answered("yes", "page")
    report = VisitReport("01-kitchen", prediction="kitchen", distance=0.4, label="kitchen",
                         decisions=decide(kb, {"kitchen": 1.0}))
    web.perceived(report)
    web.decided(report)
    web.reported(report)
    web.finish("finished")
    for part, td in schema.PART_TYPES.items():
        data = view.get(part)
        assert data is not None, part
        if typing.get_origin(td) is list:
            for line in data:
                keys_fit(typing.get_args(td)[0], line)
        else:
            keys_fit(td, data)
    assert view.get("question")["answered"].keys() == declared(schema.Answered)
    for item in view.get("decisions")["items"]:
        keys_fit(schema.DecisionItem, item)
    for table in view.get("table")["operators"].values():
        keys_fit(schema.OperatorTable, table)
        for row in table["rows"]:
            keys_fit(schema.TableRow, row)
            for cell in row["cells"]:
                keys_fit(schema.TableCell, cell)
    for point in view.get("curve")["points"]:
        keys_fit(schema.CurvePoint, point)
    for visit in view.get("summary")["visits"]:
        keys_fit(schema.Visit, visit)
    assert location_view(report) == schema.location_part("01-kitchen", "kitchen", 0.4, "kitchen", False)
    assert curve_point(report, kb)["location"] == "01-kitchen"
