"""Field checks shared by the KB's file readers: clear 'file: entry: field: problem' messages."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from normbot.errors import KnowledgeBaseError, SchemaVersionError

from .deontic import OPERATORS
from .ds import Interval


class Checker:
    """Builds clear 'file: entry: field: problem' messages."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, where: str, problem: str) -> KnowledgeBaseError:
        return KnowledgeBaseError(f"{self.path}: {where}: {problem}")

    def prob(self, value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(where, f"expected a finite number, got {value!r}")
        if not 0.0 <= value <= 1.0:
            raise self.fail(where, f"must be in [0, 1], got {value!r}")
        return float(value)

    def interval(self, value: Any, where: str) -> Interval:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(where, f"expected an interval [bel, pl], got {value!r}")
        bel, pl = self.prob(value[0], where + " bel"), self.prob(value[1], where + " pl")
        if bel > pl:
            raise self.fail(where, f"interval needs bel <= pl, got [{bel}, {pl}]")
        return Interval(bel, pl)

    def text(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(where, f"expected a non-empty string, got {value!r}")
        return value

    def operator(self, value: Any, where: str) -> str:
        if value not in OPERATORS:
            raise self.fail(where, f"unknown operator {value!r}; use P, O or F")
        return value

    def schema(self, data: Any, kind: str, versions: tuple[int, ...]) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail("top level", "expected a mapping with schema_version, got "
                            f"{type(data).__name__} (empty or truncated file?)")
        version = data.get("schema_version")
        if version not in versions:
            raise SchemaVersionError(f"{self.path}: schema_version is {version!r}, this normbot reads "
                                     f"{' and '.join(map(str, versions))}; upgrade normbot or convert the file")
        if data.get("kind", kind) != kind:
            raise self.fail("kind", f"expected {kind!r}, got {data.get('kind')!r}")
        return data


def read_vocabulary(chk: Checker, data: dict[str, Any], cls: Any) -> Any:
    """A new, empty KB (an instance of `cls`) with a file's rule, actions, contexts and hierarchy."""
    reliability = chk.prob(data.get("inherit_reliability", 0.8), "inherit_reliability")
    try:
        kb = cls(data.get("rule", "paper"), actions=[], inherit_reliability=reliability)
    except KnowledgeBaseError as exc:
        raise chk.fail("rule", str(exc)) from exc
    actions = data.get("actions") or {}
    if not isinstance(actions, dict):
        raise chk.fail("actions", "expected a mapping action -> description")
    for name, desc in actions.items():
        kb.add_action(chk.text(name, f"actions[{name!r}]"), desc if isinstance(desc, str) else "")
    contexts = data.get("contexts") or []
    if not isinstance(contexts, list):
        raise chk.fail("contexts", "expected a list of context names")
    for i, name in enumerate(contexts):
        try:
            kb.add_context(chk.text(name, f"contexts[{i}]"))
        except KnowledgeBaseError as exc:
            raise chk.fail(f"contexts[{i}]", str(exc)) from exc
    is_a = data.get("is_a") or {}
    if not isinstance(is_a, dict):
        raise chk.fail("is_a", "expected a mapping child -> parent context")
    for child, parent in is_a.items():
        try:
            kb.set_parent(chk.text(child, "is_a"), chk.text(parent, f"is_a.{child}"))
        except KnowledgeBaseError as exc:
            raise chk.fail(f"is_a.{child}", str(exc)) from exc
    return kb


__all__ = ["Checker", "read_vocabulary"]
