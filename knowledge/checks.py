"""Field checks shared by the KB's file readers (the snapshot, schema 1, norm packs): the data-file
layer's `Fields` (normbot/datafile.py) in the KB's error family, plus the KB's own fields."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from normbot.datafile import Fields
from normbot.errors import KnowledgeBaseError, KnowledgeBaseFileError

from .deontic import OPERATORS
from .ds import Interval
from .names import INHERIT_RELIABILITY
from .vocabulary import Vocabulary


class Checker(Fields):
    """Field checks for one KB file or norm pack (normbot/datafile.py): every failure is a
    `KnowledgeBaseFileError`, its message 'file: field: problem (line N)'."""

    def __init__(self, path: Path) -> None:
        super().__init__(path, KnowledgeBaseFileError)

    def fail(self, where: str, problem: str) -> KnowledgeBaseError:
        exc = super().fail(where, problem)
        assert isinstance(exc, KnowledgeBaseError)
        return exc

    def interval(self, value: Any, where: str) -> Interval:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(where, f"expected an interval [bel, pl], got {value!r}")
        bel, pl = self.prob(value[0], where + " bel"), self.prob(value[1], where + " pl")
        if bel > pl:
            raise self.fail(where, f"interval needs bel <= pl, got [{bel}, {pl}]")
        return Interval(bel, pl)

    def operator(self, value: Any, where: str) -> str:
        if value not in OPERATORS:
            raise self.fail(where, f"unknown operator {value!r}; use P, O or F")
        return value

    def schema(self, data: Any, kind: str, versions: tuple[int, ...]) -> dict[str, Any]:  # type: ignore[override]
        """`data` when it is a KB-family mapping of `kind` whose schema_version is in `versions`."""
        return super().schema(data, versions, kind)


def read_vocabulary(chk: Checker, data: dict[str, Any], cls: Any) -> Any:
    """A new, empty KB (an instance of `cls`) with a file's rule, actions, contexts and hierarchy."""
    reliability = chk.prob(data.get("inherit_reliability", INHERIT_RELIABILITY), "inherit_reliability")
    vocabulary = Vocabulary()
    actions = data.get("actions") or {}
    if not isinstance(actions, dict):
        raise chk.fail("actions", "expected a mapping action -> description")
    for name, desc in actions.items():
        try:
            vocabulary.add_action(chk.text(name, f"actions[{name!r}]"), desc if isinstance(desc, str) else "")
        except KnowledgeBaseError as exc:
            raise chk.fail(f"actions[{name!r}]", str(exc)) from exc
    contexts = data.get("contexts") or []
    if not isinstance(contexts, list):
        raise chk.fail("contexts", "expected a list of context names")
    for i, name in enumerate(contexts):
        try:
            vocabulary.add_context(chk.text(name, f"contexts[{i}]"))
        except KnowledgeBaseError as exc:
            raise chk.fail(f"contexts[{i}]", str(exc)) from exc
    is_a = data.get("is_a") or {}
    if not isinstance(is_a, dict):
        raise chk.fail("is_a", "expected a mapping child -> parent context")
    for child, parent in is_a.items():
        try:
            vocabulary.set_parent(chk.text(child, "is_a"), chk.text(parent, f"is_a.{child}"))
        except KnowledgeBaseError as exc:
            raise chk.fail(f"is_a.{child}", str(exc)) from exc
    told = data.get("is_a_told")
    if told is not None:  # the edges as told, where a rename moved some (Vocabulary.correct)
        if not isinstance(told, dict):
            raise chk.fail("is_a_told", "expected a mapping child -> parent context")
        vocabulary.told = {chk.text(c, "is_a_told"): chk.text(p, f"is_a_told.{c}") for c, p in told.items()}
    try:
        return cls(data.get("rule", "paper"), actions=[], inherit_reliability=reliability, vocabulary=vocabulary)
    except KnowledgeBaseError as exc:
        raise chk.fail("rule", str(exc)) from exc


__all__ = ["Checker", "read_vocabulary"]
