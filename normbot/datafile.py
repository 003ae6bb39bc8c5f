"""The one data-file layer: read a YAML or JSON data file, check its schema version, check its
fields, and say what was wrong where (file, line, field) in one error family (`DataFileError`).

Every reader of a user's data file goes through it: the knowledge base's snapshot, its schema 1
reader and norm packs (knowledge/), truth tables (dialogue/truth.py), scenarios and behaviour lists
(agent/scenario_schema.py, agent/behaviour.py) and threshold tables (agent/thresholds.py). Each
reader keeps its own error class (`KnowledgeBaseError`, `ScenarioError`, `TruthTableError`, ...),
which is a `DataFileError` when it is about a file; a wrong schema version raises an error that is
both the reader's class and `SchemaVersionError`, so it is caught as either.

The line is looked up only when a check fails (the file is composed again, node by node), so the
readers' happy path costs nothing more.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Any, Iterable

import yaml

from .errors import DataFileError, NormbotError, SchemaVersionError, schema_version_error
from .fileio import read_text, read_yaml

_STEP = re.compile(r"\.?([^.\[\]\s]+)|\[(\d+)\]")
_BLOCK_LINE = re.compile(r"^(\w+) line (\d+)")


def read_data(path: str | os.PathLike[str], what: str, error: type[NormbotError] = DataFileError, *,
              fmt: str = "yaml", text: str | None = None) -> Any:
    """The parsed content of a YAML file (`fmt="yaml"`: safe, strict, no aliases; see fileio) or a
    JSON file (`fmt="json"`), every failure to read or parse raised as `error` naming the file and
    the line. The format is the caller's, not the file name's: a KB named kb.json is still YAML.
    `text`: the file's text, already read (`fileio.read_text`), parsed instead of reading it again."""
    path = Path(path)
    if fmt not in ("yaml", "json"):
        raise ValueError(f"fmt must be 'yaml' or 'json', got {fmt!r}")
    if fmt == "yaml":
        return read_yaml(path, what, error, text=text)
    if text is None:
        text = read_text(path, what, error)
    try:
        return json.loads(text)
    except ValueError as exc:
        line = getattr(exc, "lineno", None)
        raise error(f"{path}: malformed JSON{f' at line {line}' if line else ''} ({exc})") from None


def locate(path: str | os.PathLike[str] | None, where: str) -> int | None:
    """The 1-based line of `where` in the YAML file `path`, or None when it cannot be told.

    `where` is a field path as the readers write it: `settings.budget`, `locations[2].questions[0]`,
    `locations[0] (kitchen-1).expect` (the part in brackets is ignored), or a line of one of the
    KB's `|`-separated blocks, `norms line 3 field 'bel'`. The deepest node found is used, so a
    missing field gives the line of the mapping that lacks it."""
    if path is None:
        return None
    path = Path(path)
    if not path.is_file():
        return None
    try:
        root = yaml.compose(path.read_text(encoding="utf-8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None
    if root is None:
        return None
    block = _BLOCK_LINE.match(where)
    if block:  # a line of a literal block: the line after its key, plus the line's index
        key = _child(root, block.group(1))
        if key is None:
            return None
        return key.start_mark.line + 1 + int(block.group(2)) if isinstance(key, yaml.ScalarNode) else None
    steps = re.sub(r"\s*\([^)]*\)", "", re.sub(r" field '([^']+)'", r".\1", where)).split(" ")[0]
    node = root
    for name, index in _STEP.findall(steps):
        child = _child(node, name) if name else _item(node, int(index))
        if child is None:
            break
        node = child
    return node.start_mark.line + 1


def _child(node: Any, key: str) -> Any:
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                return v
    return None


def _item(node: Any, index: int) -> Any:
    if isinstance(node, yaml.SequenceNode) and 0 <= index < len(node.value):
        return node.value[index]
    return None


#: What each kind of normbot data file is, by its `kind` (messages say it when a file is given
#: in the wrong place).
KINDS = {"normbot-kb": "a knowledge base (KB) file", "normbot-norm-pack": "a norm pack",
         "normbot-thresholds": "a threshold table"}
#: What a reader without a `kind` of its own expects, by its error class.
_WANTED = {"ScenarioError": "a scenario", "ThresholdsError": "a threshold table", "TruthTableError": "a truth table"}


def describe(data: Any) -> str | None:
    """What kind of normbot data file `data` (a parsed file) is, or None when it cannot be told:
    its `kind`, or for the kinds without one, the keys only they have."""
    if not isinstance(data, dict):
        return None
    kind = data.get("kind")
    if isinstance(kind, str) and kind in KINDS:
        return KINDS[kind]
    if "kind" in data:
        return None
    if "locations" in data and ("name" in data or "human" in data or "settings" in data):
        return "a scenario"
    if isinstance(data.get("contexts"), dict) and "sources" in data:
        return "a truth table"
    return None


class Fields:
    """Field checks for one data file: each failure is `error`, its message 'file: field: problem
    (line N)'. One instance per file read; the checks return the value they checked."""

    def __init__(self, path: str | os.PathLike[str] | None, error: type[NormbotError] = DataFileError) -> None:
        #: what messages name: the file, or an origin such as '<memory>' for data not read from one
        self.origin = "<memory>" if path is None else str(path)
        self.path = None if path is None or self.origin.startswith("<") else Path(path)
        self.error = error

    def fail(self, where: str, problem: str) -> NormbotError:
        """The error to raise for a bad field `where` (its line found in the file when it can be)."""
        line = locate(self.path, where)
        at = f" (line {line})" if line else ""
        exc = self.error(f"{self.origin}: {where}: {problem}{at}")
        if isinstance(exc, DataFileError):
            exc.path, exc.line, exc.field = self.path, line, where
        return exc

    def schema(self, data: Any, versions: Iterable[int], kind: str | None = None) -> dict[str, Any]:
        """`data` when it is a mapping whose schema_version is one of `versions` (and whose `kind`,
        when the file names one, is `kind`); a wrong version raises `SchemaVersionError` in the
        reader's family, so that old callers' `except` clauses still catch it. A file of another
        kind (a KB given as a scenario, a scenario given as a KB) is said to be that, not a version
        problem; a file without schema_version is said to lack it."""
        versions = tuple(versions)
        if not isinstance(data, dict):
            raise self.fail("top level", "expected a mapping with schema_version, got "
                            f"{type(data).__name__} (empty or truncated file?)")
        want = KINDS.get(kind) if kind is not None else _WANTED.get(type(self).__name__) or _WANTED.get(self.error.__name__)
        got = describe(data)
        if got is not None and want is not None and got != want and not (kind is not None and data.get("kind") == kind):
            raise self.fail("top level", f"this is {got}, not {want}: give {want} here")
        version = data.get("schema_version")
        if "schema_version" not in data:
            head = f"'schema_version: {versions[-1]}'" + (f" and 'kind: {kind}'" if kind else "")
            raise self.fail("top level", f"no schema_version: {want or 'a normbot data file'} starts with {head}"
                            f"{'' if got in (None, want) else f' (this looks like {got})'}; is this the right file?")
        if version not in versions:
            exc = schema_version_error(self.error)(
                f"{self.origin}: schema_version is {version!r}, this normbot reads "
                f"{' and '.join(map(str, versions))}; upgrade normbot or convert the file")
            exc.path, exc.line, exc.field = self.path, locate(self.path, "schema_version"), "schema_version"
            raise exc
        if kind is not None and data.get("kind", kind) != kind:
            raise self.fail("kind", f"expected {kind!r}, got {data.get('kind')!r}")
        return data

    def keys(self, where: str, data: dict[str, Any], known: Iterable[str]) -> None:
        """Refuse a key of `data` not in `known` (a misspelt one would be silently ignored)."""
        known = set(known)
        extra = [str(k) for k in data if k not in known]
        if extra:
            raise self.fail(where, f"unknown key(s) {', '.join(sorted(extra))}; known: {', '.join(sorted(known))}")

    def kind(self, where: str, value: Any, kind: type | tuple[type, ...], what: str) -> Any:
        """`value` when it is an instance of `kind` (a bool is not a number here)."""
        if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
            raise self.fail(where, f"expected {what}, got {value!r}")
        return value

    def prob(self, value: Any, where: str) -> float:
        """A finite number in [0, 1]."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(where, f"expected a finite number, got {value!r}")
        if not 0.0 <= value <= 1.0:
            raise self.fail(where, f"must be in [0, 1], got {value!r}")
        return float(value)

    def text(self, value: Any, where: str) -> str:
        """A non-empty string."""
        if not isinstance(value, str) or not value.strip():
            raise self.fail(where, f"expected a non-empty string, got {value!r}")
        return value


__all__ = ["DataFileError", "Fields", "SchemaVersionError", "locate", "read_data"]
