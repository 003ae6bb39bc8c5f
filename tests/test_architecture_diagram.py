"""docs/architecture_diagram.py draws the picture from the code: its import graph is the one the
architecture allows, it finds the Protocols the docs name, and it writes the picture."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ALLOWED = {("agent", "dialogue"), ("agent", "perception"), ("agent", "knowledge"), ("dialogue", "knowledge"),
           ("agent", "normbot"), ("dialogue", "normbot"), ("perception", "normbot"), ("knowledge", "normbot")}


def diagram():
    spec = importlib.util.spec_from_file_location("architecture_diagram", ROOT / "docs" / "architecture_diagram.py")
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def test_the_import_graph_is_the_allowed_one_and_each_edge_is_counted() -> None:
    edges = diagram().import_graph()
    assert set(edges) <= ALLOWED  # imports run one way: no edge up or sideways
    assert {("agent", "knowledge"), ("agent", "perception"), ("knowledge", "normbot")} <= set(edges)
    assert all(n >= 1 for n in edges.values())


def test_it_finds_the_protocols_between_the_packages() -> None:
    found = diagram().protocols()
    assert {"Channel", "QuestionPolicy"} <= set(found["dialogue"])
    assert {"FeatureExtractor", "FrameSource", "SceneModel"} <= set(found["perception"])
    assert "Robot" in found["agent"] and "CombinationRule" in found["knowledge"]


def test_it_writes_the_picture(tmp_path) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "architecture.png"
    diagram().draw(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_it_finds_the_registries_a_plug_in_is_added_to() -> None:
    """The tables docs/architecture.md's "How to add ..." names, and no data table (phrases,
    answers) taken for one."""
    found = diagram().registries()
    assert {"ROBOTS", "ROBOT_CHANNELS"} <= set(found["agent"])
    assert {"CHANNELS", "POLICIES"} <= set(found["dialogue"]) and "ACTION_PHRASES" not in found["dialogue"]
    assert found["knowledge"] == ["RULES"] and {"EXTRACTORS", "SOURCES"} <= set(found["perception"])
