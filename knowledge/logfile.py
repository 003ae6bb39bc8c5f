"""The evidence log's files: their names (`kb.yaml.<log id>.log`), finding a KB's log by its id
after the KB was copied or renamed, and reading a log's tail that may end in damage (a write cut
short by a crash, bytes something else appended): what is not a record is kept aside in
`LOG.damaged`, never dropped (evidence.py does the keeping). docs/knowledge.md, "Files a person
can trust", says why a KB stays two files and how each failure is met."""

from __future__ import annotations

import os
import uuid
from pathlib import Path

from normbot.errors import KnowledgeBaseError
from normbot.fileio import fsync_dir

from .rows import Evidence, from_row


def log_name(kb_path: str | os.PathLike[str], log_id: str | None = None) -> Path:
    """The log file of the KB file `kb_path`: `NAME.<log id>.log` beside it (a new id if none)."""
    p = Path(kb_path)
    return p.with_name(f"{p.name}.{log_id or uuid.uuid4().hex[:12]}.log")


def parse_tail(data: bytes) -> tuple[list[Evidence], int]:
    """The records at the start of `data` (the log past a mark) up to the first line that is not
    one (a torn last line, bytes appended by something else), and how many bytes they take."""
    out: list[Evidence] = []
    used = 0
    while True:
        nl = data.find(b"\n", used)
        if nl < 0:
            return out, used
        try:
            out.append(from_row(data[used:nl].decode("utf-8")))
        except (UnicodeDecodeError, ValueError, KnowledgeBaseError):
            return out, used
        used = nl + 1


def salvage(data: bytes, known: set[str]) -> list[bytes]:
    """The whole lines of `data` that are evidence records with ids not in `known` (taken from a
    damaged tail, the rest being kept aside)."""
    out = []
    for raw in data.split(b"\n")[:-1]:
        try:
            ev = from_row(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, KnowledgeBaseError):
            continue
        if ev.id not in known:
            known.add(ev.id)
            out.append(raw + b"\n")
    return out


def damaged_name(file: Path) -> Path:
    """Where the bytes of `file` that are not evidence records are kept aside: `FILE.damaged`."""
    return file.with_name(file.name + ".damaged")


def log_id(name: str) -> str | None:
    """The log id in a log file's name (`kb.yaml.<id>.log` -> id), or None if it is not one."""
    if "/" in name or not name.endswith(".log"):
        return None
    parts = name[:-4].rsplit(".", 1)
    return parts[1] if len(parts) == 2 and parts[1] and parts[0] else None


def find_log(kb_path: Path, recorded: str) -> Path | None:
    """The evidence log of the KB file `kb_path` whose snapshot names `recorded`, found by its id:
    `kb_path.<id>.log` (the log renamed with its KB), `recorded` beside it (the KB copied or
    renamed without its log), or the one file of that id beside it (the log renamed on its own)."""
    lid = log_id(recorded)
    if lid is None:
        return None
    for name in (f"{kb_path.name}.{lid}.log", recorded):
        cand = kb_path.with_name(name)
        if cand.is_file():
            return cand
    try:
        names = sorted(os.listdir(kb_path.parent if str(kb_path.parent) else "."))
    except OSError:
        return None
    found = [n for n in names if n.endswith(f".{lid}.log") and log_id(n) == lid]
    return kb_path.with_name(found[0]) if len(found) == 1 else None


__all__ = ["damaged_name", "find_log", "fsync_dir", "log_id", "log_name", "parse_tail", "salvage"]
