"""The agent's small seams: one-way imports and domain errors raised where the check is (issue 33)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from agent.thresholds import Thresholds, ThresholdsError, ThresholdTable

AGENT = Path(__file__).resolve().parent.parent / "agent"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            out.add("." * node.level + (node.module or ""))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_the_reasons_need_nothing_of_the_reasoner():
    # reasoner.py imports reasons.py; the way back (even under TYPE_CHECKING) is a cycle
    assert not {".reasoner", "agent.reasoner"} & _imports(AGENT / "reasons.py")
    assert ".reasons" in _imports(AGENT / "reasoner.py") or "." in _imports(AGENT / "reasoner.py")


@pytest.mark.parametrize("unsafe", [{"allow_bel": 0.4}, {"require_bel": 0.3}, {"block_pl": 0.7, "allow_bel": 0.6},
                                    {"block_pl": 1.5}])
def test_thresholds_refuse_a_bad_value_with_their_own_error(unsafe):
    with pytest.raises(ThresholdsError):
        Thresholds(**unsafe)


def test_an_override_that_thresholds_refuse_says_why_unwrapped():
    with pytest.raises(ThresholdsError, match="at least 0.5"):
        ThresholdTable().overridden(allow_bel=0.3)


def test_prediction_right_has_one_home_that_the_page_and_the_demo_ask():
    from agent.evaluate import prediction_right
    from agent.reasoner import UNKNOWN

    assert prediction_right(UNKNOWN, "kitchen", new=True) is True  # a new place should be unknown
    assert prediction_right("office", "kitchen", new=True) is False
    assert prediction_right("kitchen", "kitchen", new=False) is True
    assert prediction_right(UNKNOWN, "kitchen", new=False) is False
    assert prediction_right(None, "kitchen", new=False) is None  # nothing guessed
    for path in ("webview.py", "commands/demo.py"):  # neither computes it on its own any more
        text = (AGENT / path).read_text(encoding="utf-8")
        assert "prediction_right(" in text and "== UNKNOWN" not in text and "UNKNOWN if" not in text


def test_the_session_runner_imports_one_way():
    # session.py drives the loop; the loop knows only a small listener Protocol of its own
    assert ".loop" in _imports(AGENT / "session.py")
    assert not {".session", "agent.session"} & _imports(AGENT / "loop.py")
    assert "TYPE_CHECKING" not in (AGENT / "session.py").read_text(encoding="utf-8")
