"""Schema 1 KB files (schema_version: 1, no evidence log): still read, never written.

A schema 1 file held every evidence record in its `evidence` block and the intervals in
`norms`; answers since its last save were in `kb.yaml.journal` (one evidence row per line).
`load_v1` reads the records (each field checked) and the journal, and recomputes the norms
from them, the evidence being the source of truth; the KB's next save writes schema 2 and
removes the journal.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

from normbot.errors import KnowledgeBaseError, KnowledgeBaseFileError, NormbotWarning

from .checks import Checker, read_vocabulary
from .rows import from_row
from .snapshot import KIND

KB_KEYS_V1 = ("schema_version", "kind", "rule", "inherit_reliability", "actions", "contexts", "is_a", "counts",
              "norms", "evidence")


def _lines(chk: Checker, data: dict[str, Any], key: str) -> list[str]:
    text = data.get(key) or ""
    if not isinstance(text, str):
        raise chk.fail(key, f"expected a block of '|'-separated lines, got {type(text).__name__}")
    lines = text.splitlines()
    counts = data.get("counts") or {}
    if isinstance(counts, dict) and key in counts and counts[key] != len(lines):
        raise chk.fail(key, f"holds {len(lines)} lines but the file says {counts[key]}: the file was truncated or "
                       "edited; restore it from a copy")
    return lines


def load_v1(data: dict[str, Any], path: Path, cls: Any) -> Any:
    """A KB (an instance of `cls`, a `NormKB` as a rule) from a schema 1 file's data and its
    journal (unbound: its next save writes schema 2), through the KB's `add_evidence` and `refit`."""
    chk = Checker(path)
    chk.schema(data, KIND, (1,))
    missing = [k for k in KB_KEYS_V1 if k not in data]
    if missing:
        raise chk.fail("top level", f"missing {', '.join(missing)}: the file is cut short or was not written by "
                       "normbot; restore it from a copy")
    kb = read_vocabulary(chk, data, cls)
    _lines(chk, data, "norms")  # recomputed from the evidence below
    for i, line in enumerate(_lines(chk, data, "evidence")):
        try:
            ev = from_row(line)
        except ValueError as exc:
            raise chk.fail(f"evidence line {i + 1}", f"expected 9 '|'-separated fields "
                           f"id|context|action|operator|answer|source|location|time|reliability ({exc})") from None
        try:
            if not kb.add_evidence(ev):
                raise KnowledgeBaseError("duplicate evidence id")
        except KnowledgeBaseError as exc:
            raise chk.fail(f"evidence line {i + 1} (id {ev.id})", str(exc)) from exc
    journal = path.with_name(path.name + ".journal")
    if journal.exists():
        raw = journal.read_bytes()
        end = raw.rfind(b"\n") + 1
        if end < len(raw):
            warnings.warn(f"{journal}: its last line was cut short by a crash while it was being written; that answer "
                          "was never acknowledged and is skipped", NormbotWarning, stacklevel=2)
        for i, line in enumerate(raw[:end].decode("utf-8", "replace").split("\n")[:-1]):
            try:
                kb.add_evidence(from_row(line))
            except (ValueError, KnowledgeBaseError) as exc:
                raise KnowledgeBaseFileError(f"{journal}: line {i + 1}: {exc}") from exc
    kb.refit()
    return kb


__all__ = ["load_v1"]
