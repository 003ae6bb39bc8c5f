"""The journal: every answer on disk before the robot goes on (durable before acknowledged).

A KB file `kb.yaml` is a snapshot; beside it, `kb.yaml.journal` is an append-only log of the
evidence records added since that snapshot, one per line in the snapshot's own evidence-row
format (rows.py: `id|context|action|operator|answer|source|location|time|reliability`, %-escaped).
SQLite's write-ahead habit:

- append: a KB that writes ahead (`NormKB.write_ahead(path)`) appends each new record, flushes
  and fsyncs it (and, the first time, the folder, so the file itself survives a power cut), under
  the KB file's lock, before `add_evidence` returns, so before the robot asks its next question,
  replies, or the web page gets its 200;
- replay: loading the KB reads the snapshot, then the journal; records already in the snapshot
  (by evidence id) are skipped, so a crash between a snapshot and the journal's reset loses and
  doubles nothing. A last line without its newline is a record torn by a crash mid-write: it was
  never acknowledged, so it is dropped with a warning. Any other bad line is an error naming the
  file and line (nothing is silently skipped);
- compact: saving the KB writes the snapshot atomically (temp file, fsync, rename) and only then
  empties the journal, under the same lock.

Cost: one append is one short write and one fsync, whatever the KB's size.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

from normbot.errors import KnowledgeBaseError
from normbot.fileio import file_lock

from .rows import Evidence, from_row, to_row

SUFFIX = ".journal"


def journal_path(kb_path: str | os.PathLike[str]) -> Path:
    """Where the journal of the KB file `kb_path` lives: beside it, `NAME.journal`."""
    p = Path(kb_path)
    return p.with_name(p.name + SUFFIX)


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - a platform without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Journal:
    """Appends evidence records to the journal of one KB file, each durable before `append` returns."""

    def __init__(self, kb_path: str | os.PathLike[str]) -> None:
        self.kb_path = Path(kb_path)
        self.path = journal_path(kb_path)

    def append(self, ev: Evidence) -> None:
        line = (to_row(ev) + "\n").encode("utf-8")
        with file_lock(self.kb_path, error=KnowledgeBaseError):
            new = not self.path.exists()
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
                try:
                    _cut_torn_tail(fd)
                    os.write(fd, line)
                    os.fsync(fd)
                finally:
                    os.close(fd)
                if new:
                    _fsync_dir(self.path.parent)
            except OSError as exc:
                raise KnowledgeBaseError(f"{self.path}: cannot record the answer ({exc.strerror}); it was not "
                                         "taken: free some space or fix the folder's permissions") from exc

    def reset(self) -> None:
        """Empty the journal (its records are in a snapshot now). The caller holds the KB's lock."""
        reset(self.kb_path)


def _cut_torn_tail(fd: int) -> None:
    """Cut a last line without its newline (a record torn by a crash: never acknowledged, and
    dropped by `read`) so the next record starts on a line of its own. Under the KB's lock."""
    size = os.fstat(fd).st_size
    if not size:
        return
    start = max(0, size - 65536)  # a record is a few hundred bytes at most
    os.lseek(fd, start, os.SEEK_SET)
    tail = os.read(fd, size - start)
    if tail.endswith(b"\n"):
        return
    cut = tail.rfind(b"\n")
    os.ftruncate(fd, start + cut + 1 if cut >= 0 else start)


def reset(kb_path: str | os.PathLike[str]) -> None:
    """Remove the journal of `kb_path` once a snapshot holds its records (caller holds the lock)."""
    path = journal_path(kb_path)
    try:
        path.unlink()
    except FileNotFoundError:
        return
    except OSError as exc:
        raise KnowledgeBaseError(f"{path}: cannot remove the journal after saving the snapshot ({exc.strerror})") from exc
    _fsync_dir(path.parent)


def read(kb_path: str | os.PathLike[str]) -> list[Evidence]:
    """The records in the journal of `kb_path` (none if it has no journal), in the order written."""
    path = journal_path(kb_path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return []
    except OSError as exc:
        raise KnowledgeBaseError(f"{path}: cannot read the journal ({exc.strerror})") from exc
    lines = data.split(b"\n")
    torn = lines.pop()  # b"" when the file ends with a newline, as every complete record does
    if torn:
        warnings.warn(f"{path}: its last line ({len(torn)} bytes) was cut short by a crash while it was being "
                      "written; that answer was never acknowledged and is dropped", RuntimeWarning, stacklevel=2)
    out = []
    for i, raw in enumerate(lines):
        try:
            out.append(from_row(raw.decode("utf-8")))
        except (UnicodeDecodeError, ValueError, KnowledgeBaseError) as exc:
            raise KnowledgeBaseError(f"{path}: line {i + 1} is not an evidence record ({exc}); the journal was "
                                     "edited or damaged: move it aside to load the snapshot alone") from exc
    return out


__all__ = ["SUFFIX", "Journal", "journal_path", "read", "reset"]
