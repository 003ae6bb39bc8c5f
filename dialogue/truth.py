"""Ground-truth norm tables for evaluation (scenarios/truth/*.yaml) and the oracle channel.

Schema (version 1):

```yaml
schema_version: 1
description: free text
contexts:
  library:                      # canonical label (see dialogue.labels)
    talkLoudly: {P: false, O: false, F: false, source: "Table 2: [0,0]"}
    beQuiet:    {P: true,  O: true,  F: false, source: "..."}
```

Each action needs P, O and F (booleans) and may carry `source` (where the values come from).
They must agree with the deontic rules of `knowledge`: F == not P, and O implies P. Every error
names the file, the context, the action and the field.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping


from normbot.datafile import Fields, read_data
from normbot.errors import DataFileError, DialogueError, SchemaVersionError

from .labels import normalise_label
from .questions import OPERATORS

SCHEMA_VERSION = 1
_ALLOWED_TOP = {"schema_version", "description", "contexts", "sources"}
_ALLOWED_CELL = set(OPERATORS) | {"source"}


class TruthTableError(DialogueError, DataFileError):
    """A ground-truth norm table is malformed or inconsistent, or asked about something it lacks."""


class TruthTableSchemaError(SchemaVersionError, TruthTableError):
    """A ground-truth norm table has a schema_version this program does not read."""


@dataclass(frozen=True)
class TruthTable:
    """contexts -> actions -> {"P", "O", "F"} -> bool, plus the source of each cell."""

    norms: Mapping[str, Mapping[str, Mapping[str, bool]]]
    sources: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    description: str = ""
    origin: str = "<memory>"

    @property
    def contexts(self) -> list[str]:
        """The contexts, in file order."""
        return list(self.norms)

    def actions(self, context: str) -> list[str]:
        """The actions the table gives for `context`, in file order."""
        return list(self._context(context))

    def _context(self, context: str) -> Mapping[str, Mapping[str, bool]]:
        try:
            return self.norms[context]
        except KeyError:
            raise TruthTableError(
                f"{self.origin}: no context {context!r}; it has {', '.join(self.norms)}"
            ) from None

    def answer(self, context: str, action: str, operator: str = "P") -> bool:
        """The true answer to "is `action` `operator` in `context`?"."""
        actions = self._context(context)
        if action not in actions:
            raise TruthTableError(f"{self.origin}: context {context!r} has no action {action!r}")
        if operator not in OPERATORS:
            raise TruthTableError(f"operator {operator!r} is not one of {', '.join(OPERATORS)}")
        return actions[action][operator]

    @classmethod
    def from_dict(cls, data: Any, origin: str = "<memory>") -> "TruthTable":
        """Validate a parsed YAML document (see the module docstring) and build the table."""
        fields = Fields(origin, TruthTableError)
        if not isinstance(data, dict):
            raise TruthTableError(f"{origin}: the top level must be a mapping, got {type(data).__name__}")
        fields.schema(data, (SCHEMA_VERSION,))  # first: a file of another kind is said to be that
        unknown = set(data) - _ALLOWED_TOP
        if unknown:
            raise fields.fail("top level", f"unknown top-level field(s) {', '.join(sorted(map(str, unknown)))}")
        contexts = data.get("contexts")
        if not isinstance(contexts, dict) or not contexts:
            raise TruthTableError(f"{origin}: 'contexts' must be a non-empty mapping of context -> actions")
        norms: dict[str, dict[str, dict[str, bool]]] = {}
        sources: dict[str, dict[str, str]] = {}
        for context, actions in contexts.items():
            where = f"{origin}: context {context!r}"
            if not isinstance(context, str) or normalise_label(context) != context:
                raise TruthTableError(f"{where}: write the context in canonical form ({_canon(context)!r})")
            if not isinstance(actions, dict) or not actions:
                raise TruthTableError(f"{where}: must map actions to {{P, O, F}}")
            norms[context], sources[context] = {}, {}
            for action, cell in actions.items():
                norms[context][action], source = _cell(f"{where}, action {action!r}", cell)
                if source is not None:
                    sources[context][action] = source
        return cls(norms=norms, sources=sources, description=str(data.get("description", "")), origin=origin)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "TruthTable":
        """Read and validate a truth table YAML file."""
        path = Path(path)
        return cls.from_dict(read_data(path, "truth table", TruthTableError), origin=str(path))


def _canon(label: Any) -> str:
    try:
        return normalise_label(str(label))
    except DialogueError:
        return "?"


def _cell(where: str, cell: Any) -> tuple[dict[str, bool], str | None]:
    if not isinstance(cell, dict):
        raise TruthTableError(f"{where}: must be a mapping {{P: bool, O: bool, F: bool}}, got {cell!r}")
    unknown = set(cell) - _ALLOWED_CELL
    if unknown:
        raise TruthTableError(f"{where}: unknown field(s) {', '.join(sorted(map(str, unknown)))}")
    values: dict[str, bool] = {}
    for op in OPERATORS:
        if op not in cell:
            raise TruthTableError(f"{where}: field {op!r} is missing")
        if not isinstance(cell[op], bool):
            raise TruthTableError(f"{where}, field {op!r}: must be true or false, got {cell[op]!r}")
        values[op] = cell[op]
    if values["F"] == values["P"]:
        raise TruthTableError(f"{where}, field 'F': must be the negation of P (P is {values['P']})")
    if values["O"] and not values["P"]:
        raise TruthTableError(f"{where}, field 'O': obligatory implies permitted, but P is false")
    source = cell.get("source")
    if source is not None and not isinstance(source, str):
        raise TruthTableError(f"{where}, field 'source': must be text, got {source!r}")
    return values, source
