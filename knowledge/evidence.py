"""The evidence log: every answer and norm-pack entry the KB was given, by id, in order.

On disk it is an append-only file of evidence rows (rows.py), one per line, beside the KB file
and named after it and a log id: `kb.yaml.3f9a0c1d2b4e.log`. The snapshot (store.py) names its
log and how many bytes of it it has taken in; everything past that is the journal of what came
after. SQLite's write-ahead habit:

- append: a log that is `durable` (`NormKB.write_ahead`) writes, flushes and fsyncs each record
  (the first time, the folder too) before `add` returns, under the KB file's lock: before the
  robot asks its next question, replies, or the page gets its 200. One short write and one
  fsync, whatever the log's length.
- read on load: only the tail past the snapshot's mark (store.py). A last line without its
  newline is a record torn by a crash mid-write, never acknowledged: it is skipped with a warning
  and cut off by the next append. Any other bad line is an error naming the file and line.
- compact: the snapshot is rewritten (atomically) with a new mark; the log itself is never
  rewritten, so a save costs what the snapshot costs, not what the history does.
- other writers: appends and saves first read what another process appended since (`writing`),
  so two writers of one KB (a session and `normbot kb answer`) never lose each other's answers.

In memory the log holds the records added since it was read (all of them for a KB never saved);
the records before the mark are read from the file only when someone asks for them (`records`,
`for_pair`, `get` of an id it does not hold): a merge, `kb show`, `kb validate`. The robot's
hot path (one more answer, one more location) never does.
"""

from __future__ import annotations

import contextlib
import errno
import os
import warnings
from pathlib import Path
from typing import Iterator

from normbot.errors import KnowledgeBaseError, NormbotWarning
from normbot.fileio import file_lock

from .logfile import damaged_name, find_log, fsync_dir, log_id, log_name, parse_tail, salvage
from .rows import SEP, Evidence, Row, from_row, to_row, unescape

#: A place in the log: (its file name, a byte offset); see `mark` and `since`.
Mark = tuple["str | None", int]


def _parse(path: Path, data: bytes, first_line: int) -> tuple[list[Evidence], int]:
    """The records in `data` (whole lines of `path` from line `first_line`) and how many bytes
    they take; a last line without its newline is torn: skipped, with a warning."""
    end = data.rfind(b"\n") + 1
    if end < len(data):
        warnings.warn(f"{path}: its last line ({len(data) - end} bytes) was cut short by a crash while it was "
                      "being written; that answer was never acknowledged and is skipped", NormbotWarning, stacklevel=3)
    out = []
    for i, raw in enumerate(data[:end].split(b"\n")[:-1]):
        try:
            out.append(from_row(raw.decode("utf-8")))
        except (UnicodeDecodeError, ValueError, KnowledgeBaseError) as exc:
            raise KnowledgeBaseError(f"{path}: line {first_line + i} is not an evidence record ({exc}); the log was "
                                     "edited or damaged: restore it from a copy") from exc
    return out, end


class EvidenceLog:
    """The evidence records of one KB, in the order added, and the log file that holds them."""

    def __init__(self) -> None:
        self._rows: dict[str, Row] = {}  # the records in memory, by id, in order
        self._count = 0  # records in all, read or not
        self._file: Path | None = None  # the log file this log is bound to
        self._lock: Path | None = None  # the KB file whose lock guards the log
        self._base = 0  # bytes at the start of the file whose records are not in `_rows` (0: all read)
        self._base_count = 0
        self._size = 0  # bytes of the file taken in (this log's own appends included)
        self._lines = 0  # lines of the file taken in
        self._unlogged: list[str] = []  # ids in memory not yet in the file
        self._locked = False  # inside `writing`
        self._by_pair: dict[tuple[str, str], list[str]] | None = None
        self.durable = False  # append each record as it comes (NormKB.write_ahead)
        #: bytes past what was taken in that are not evidence records (a torn write, junk): not
        #: taken; the next write under the lock keeps them aside (`damaged_name`) and takes what it can
        self.damaged = 0
        #: log files whose every record this log holds too (a merge's): a save that writes this
        #: log to the KB's file may remove those of them that are that KB's
        self.superseded: list[Path] = []
        #: bound to another KB's log (this KB was copied or renamed without its own): read only;
        #: its first save writes a log of its own
        self.borrowed = False

    # -- what it holds ------------------------------------------------------------------------------
    def __len__(self) -> int:
        return self._count

    @property
    def file(self) -> Path | None:
        """The log file this log is bound to (None: never saved)."""
        return self._file

    @property
    def size(self) -> int:
        """How many bytes of the file this log has taken in (what a snapshot records)."""
        return self._size

    @property
    def unlogged(self) -> int:
        """How many of its records are in memory only, not yet in the file (a log that does not
        write ahead: its save appends them)."""
        return len(self._unlogged)

    def holds(self, eid: str) -> bool:
        """Whether the record with this id is in memory (no file read: for records read back from the log)."""
        return eid in self._rows

    def get(self, eid: str) -> Evidence | None:
        """The record with this id, or None. An id it does not hold in memory reads the file once."""
        row = self._rows.get(eid)
        if row is None and self._base:
            self._read_all()
            row = self._rows.get(eid)
        return None if row is None else from_row(row)

    def records(self) -> list[Evidence]:
        """Every record, in the order added (reads the file's older part once)."""
        self._read_all()
        out = []
        for i, row in enumerate(self._rows.values()):
            try:
                out.append(from_row(row))
            except ValueError as exc:
                raise KnowledgeBaseError(f"{self._file or 'the evidence log'}: record {i + 1} is not an evidence "
                                         f"record: expected 9 '{SEP}'-separated fields "
                                         "id|context|action|operator|answer|source|location|time|reliability "
                                         f"({exc}); restore the log from a copy") from None
        return out

    def rows(self) -> list[Row]:
        """Every record as its row of text (rows.py), in order (reads the file's older part once)."""
        self._read_all()
        return list(self._rows.values())

    def for_pair(self, context: str, action: str) -> list[Evidence]:
        """The records about one (context, action), in order (reads the file's older part once)."""
        self._read_all()
        if self._by_pair is None:
            index: dict[tuple[str, str], list[str]] = {}
            for eid, row in self._rows.items():
                _, c, a, _ = row.split(SEP, 3)
                index.setdefault((unescape(c), unescape(a)), []).append(eid)
            self._by_pair = index
        return [from_row(self._rows[i]) for i in self._by_pair.get((context, action), ())]

    def mark(self) -> Mark:
        """Where the log ends now: `since(mark)` later gives what came after (a location's answers)."""
        return (self._file.name if self._file is not None else None, self._size if not self._unlogged else -1)

    def since(self, mark: Mark) -> list[Evidence]:
        """The records added after `mark`, read from that byte of the log file; where the mark is
        not in this log's file (an older log, a log never saved), every record: the caller filters."""
        name, offset = mark
        if self._file is not None and name == self._file.name and 0 <= offset <= self._size and not self._unlogged:
            with open(self._file, "rb") as fh:
                fh.seek(offset)
                data = fh.read(self._size - offset)
            return _parse(self._file, data, 0)[0]
        return self.records()

    # -- adding ---------------------------------------------------------------------------------------
    def add(self, ev: Evidence, *, logged: bool = False) -> None:
        """Take in a record whose id is new here (the caller checked, with `get`). A durable log
        appends it to the file first (inside `writing`); `logged`: it was read from the file.
        A log whose every record is on file keeps none in memory: its memory stays flat however
        long the session (what is on file is read back when asked for)."""
        row = to_row(ev)
        if not logged:
            if self.durable and self._file is not None:
                self._append([row])
            else:
                self._unlogged.append(ev.id)
        self._count += 1
        if self._file is not None and not self._unlogged:
            self._rows, self._by_pair = {}, None
            self._base, self._base_count = self._size, self._count
            return
        self._rows[ev.id] = row
        if self._by_pair is not None:
            self._by_pair.setdefault((ev.context, ev.action), []).append(ev.id)

    @contextlib.contextmanager
    def writing(self) -> Iterator[list[Evidence]]:
        """Hold the KB file's lock while records are added to a durable log, yielding the records
        other writers appended since this log last looked (the caller takes them in first)."""
        if self._file is None or not self.durable or self._locked:
            yield []
            return
        assert self._lock is not None
        with file_lock(self._lock, error=KnowledgeBaseError):
            self._locked = True
            try:
                yield self.read_new(set_aside=True)
            finally:
                self._locked = False

    @contextlib.contextmanager
    def holding_lock(self) -> Iterator[None]:
        """Mark the KB file's lock as held by the caller (a save): `writing` then takes no lock."""
        before, self._locked = self._locked, True
        try:
            yield
        finally:
            self._locked = before

    def read_new(self, *, set_aside: bool = False) -> list[Evidence]:
        """The records past what this log has taken in (another writer's, or the journal a load
        reads); the size taken in moves past them. The caller adds those it lacks (`add(logged=True)`).

        Reading stops at the first line that is not a record (a write torn by a crash, bytes
        that something else appended): those bytes are not taken (`damaged`), with one warning.
        With `set_aside` (the caller holds the KB file's lock: a write), they are first copied
        to `FILE.damaged` (fsynced), then cut from the log, and the whole records among them
        appended again and returned too: nothing is dropped without being kept, and said."""
        if self._file is None:
            return []
        try:
            with open(self._file, "rb") as fh:
                fh.seek(self._size)
                data = fh.read()
        except OSError as exc:
            raise self._unusable(exc, "cannot read the KB's evidence log") from exc
        records, used = parse_tail(data)
        self._size += used
        self._lines += len(records)
        self.damaged = len(data) - used
        if self.damaged and set_aside:
            records += self._set_aside(data[used:], {ev.id for ev in records})
        elif self.damaged:
            torn = b"\n" not in data[used:]
            what = ("its last line has no line end: a write cut short by a crash (never acknowledged), or bytes "
                    "something else appended" if torn
                    else "they are not evidence records (the file was edited, or something else wrote to it)")
            warnings.warn(f"{self._file}: the last {self.damaged} bytes, from line {self._lines + 1}, were not taken: "
                          f"{what}; the KB's next save (or `normbot kb repair`) keeps them aside in "
                          f"{damaged_name(self._file).name}", NormbotWarning, stacklevel=3)
        return records

    def _set_aside(self, tail: bytes, fresh: set[str]) -> list[Evidence]:
        """Keep `tail` (the damaged end of the file, past `_size`) in FILE.damaged, cut it off the
        log, and append again the whole records in it whose ids the log lacks; those records."""
        assert self._file is not None
        aside = damaged_name(self._file)
        known = set(fresh)
        if self._size:
            with open(self._file, "rb") as fh:  # a rare repair: the ids already in the file
                for line in fh.read(self._size).split(b"\n")[:-1]:
                    known.add(unescape(line.split(SEP.encode(), 1)[0].decode("utf-8", "replace")))
        again = salvage(tail, known)
        try:
            with open(aside, "ab") as fh:
                fh.write(tail)
                fh.flush()
                os.fsync(fh.fileno())
            fsync_dir(aside.parent)
        except OSError as exc:
            raise KnowledgeBaseError(f"{aside}: cannot keep aside the {len(tail)} damaged bytes at the end of "
                                     f"{self._file} ({exc.strerror or exc}); nothing was changed: free some space "
                                     "or make the folder writable") from exc
        fd = os.open(self._file, os.O_RDWR)
        try:
            os.ftruncate(fd, self._size)
            os.fsync(fd)
        finally:
            os.close(fd)
        self.damaged = 0
        warnings.warn(f"{self._file}: {len(tail)} bytes at its end, from line {self._lines + 1}, were not evidence "
                      f"records (a write cut short by a crash, or the file was edited): kept aside in {aside.name}"
                      + (f"; the {len(again)} whole records among them were taken" if again else ""),
                      NormbotWarning, stacklevel=4)
        if not again:
            return []
        rows = [r.decode("utf-8")[:-1] for r in again]
        self._append(rows, "cannot take the records back")
        return [from_row(r) for r in rows]

    def flush(self) -> None:
        """Append the records not yet in the file (a save of a KB that does not write ahead)."""
        if self._unlogged and self._file is not None:
            self._append([self._rows[i] for i in self._unlogged], "could not save")
            self._unlogged = []
            self._rows, self._by_pair = {}, None  # all on file now: read back when asked for
            self._base, self._base_count = self._size, self._count

    def _unusable(self, exc: OSError, failed: str) -> KnowledgeBaseError:
        """The error of a log file that cannot be opened: gone (another writer replaced the KB), or not usable."""
        if isinstance(exc, FileNotFoundError):
            return KnowledgeBaseError(f"{self._file}: the KB's evidence log is gone (another writer replaced the "
                                      "KB?); nothing was taken: load the KB again")
        return KnowledgeBaseError(f"{self._file}: {failed} ({exc.strerror or exc}); nothing was taken, the old file "
                                  "is unchanged: fix the file, its folder's permissions or free some space")

    def _append(self, rows: list[Row], failed: str = "cannot record the answer") -> None:
        assert self._file is not None
        data = "".join(r + "\n" for r in rows).encode("utf-8")
        try:
            fd = os.open(self._file, os.O_RDWR | os.O_APPEND)
        except OSError as exc:
            raise self._unusable(exc, failed) from exc
        try:
            end = os.fstat(fd).st_size
            if end > self._size:  # what is past the part taken in can only be a torn last line (see read_new)
                os.lseek(fd, self._size, os.SEEK_SET)
                if b"\n" in os.read(fd, end - self._size):
                    raise KnowledgeBaseError(f"{self._file}: another writer appended records this KB has not "
                                             "taken in; the answer was not taken")
                os.ftruncate(fd, self._size)
            if os.write(fd, data) != len(data):  # a full disk writes part of it, and says so only thus
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            os.fsync(fd)
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, self._size)
            raise KnowledgeBaseError(f"{self._file}: {failed} ({exc.strerror or exc}); nothing was taken, the old "
                                     "file is unchanged: free some space") from exc
        finally:
            os.close(fd)
        self._size += len(data)
        self._lines += len(rows)

    # -- the file ---------------------------------------------------------------------------------------
    def bind(self, file: Path, lock: Path, size: int, count: int) -> None:
        """After a snapshot is read: the first `size` bytes of `file` hold `count` records,
        read only when asked for; nothing is in memory yet. A `file` not named after the KB file
        `lock` is another KB's (the KB was copied or renamed without its log): `borrowed`."""
        self.borrowed = not file.name.startswith(lock.name + ".") or file.parent != lock.parent
        self._rows, self._unlogged, self._by_pair = {}, [], None
        self._file, self._lock = file, lock
        self._base = self._size = size
        self._base_count = self._count = count
        self._lines = count

    def write_to(self, file: Path, lock: Path) -> None:
        """Write every record to a new log file (fsynced, then renamed into place) and bind to it."""
        self._read_all()
        tmp = file.with_name(f".{file.name}.tmp")
        data = "".join(r + "\n" for r in self._rows.values()).encode("utf-8")
        try:
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, file)
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise KnowledgeBaseError(f"{file}: cannot write the evidence log ({exc.strerror}); nothing was saved") from exc
        fsync_dir(file.parent)
        self._file, self._lock, self.borrowed = file, lock, False
        self._base = self._base_count = 0
        self._size, self._lines, self._unlogged = len(data), len(self._rows), []

    def _read_all(self) -> None:
        if not self._base or self._file is None:
            return
        try:
            with open(self._file, "rb") as fh:
                data = fh.read(self._base)
        except OSError as exc:
            raise KnowledgeBaseError(f"{self._file}: cannot read the evidence log ({exc.strerror})") from exc
        if len(data) < self._base:
            raise KnowledgeBaseError(f"{self._file}: holds {len(data)} bytes, but its snapshot has taken in "
                                     f"{self._base}: the log was cut short; restore it from a copy")
        try:
            lines = data.decode("utf-8").split("\n")[:-1]  # the mark is at a line's end
        except UnicodeDecodeError as exc:
            raise KnowledgeBaseError(f"{self._file}: is not an evidence log ({exc}); restore it from a copy") from exc
        if len(lines) != self._base_count:
            raise KnowledgeBaseError(f"{self._file}: its first {self._base} bytes hold {len(lines)} records, but "
                                     f"its snapshot says {self._base_count}; restore the KB from a copy")
        rows: dict[str, Row] = {}
        for i, line in enumerate(lines):
            eid = unescape(line.split(SEP, 1)[0])
            if rows.setdefault(eid, line) is not line:
                raise KnowledgeBaseError(f"{self._file}: record {i + 1} (id {eid}): duplicate evidence id (the log "
                                         "was edited?); restore it from a copy")
        twice = next((eid for eid in self._rows if eid in rows), None)
        if twice is not None:
            raise KnowledgeBaseError(f"{self._file}: record {len(rows) + list(self._rows).index(twice) + 1} (id {twice}): "
                                     "duplicate evidence id (the log was edited?); restore it from a copy")
        rows.update(self._rows)
        self._rows, self._base, self._by_pair = rows, 0, None


__all__ = ["EvidenceLog", "Mark", "damaged_name", "find_log", "fsync_dir", "log_id", "log_name"]
