"""A session's files: the KB, the scene model, the event log, the transcript and the progress.

    STATE_DIR/kb.yaml            the norm knowledge base (a snapshot, saved after every location)
    STATE_DIR/kb.yaml.<id>.log   every answer (its evidence log), each fsynced before the robot goes on
    STATE_DIR/model.npz          the CBCL-PR scene model, arrays + a JSON header (after every location)
    STATE_DIR/model.npz.places   each place's increment to the model (its ledger: forget, rename, alias, undo)
    STATE_DIR/kb.yaml.priors.yaml  a new place's first look, from which its prior is made (knowledge/prior.py)
    STATE_DIR/session.json       which places of the tour are done (a restarted session resumes after them), how many in all
    STATE_DIR/events.jsonl       one JSON event per line, flushed as it happens
    STATE_DIR/transcript.jsonl   every dialogue turn (see dialogue.transcript)
    STATE_DIR/session.lock       who holds the folder: {pid, host, started} (while a session runs)
    STATE_DIR/robot.json         what the robot had before the session changed it (RobotKeep); gone
                                 once the session put it all back, so one left means put it back now
    STATE_DIR/web-token          the web page's token (--web-host beyond this machine), kept so that a
                                 restarted session keeps the phone's page; readable by this user only

One session at a time: `StateDir` takes the folder's lock when it opens it and gives it back in
`close` (the agent's `stop`), so a second `normbot run --state DIR` is refused (exit 2) rather
than both saving over each other. A lock left by a process that no longer runs on this host is
stale and taken over. A KB that someone else (`normbot kb answer DIR/kb.yaml`) changed meanwhile
is merged by evidence id when the session saves (see knowledge.store.save_kb).
"""

from __future__ import annotations

import json
import math
import os
import secrets
import socket
import sys
import weakref
from collections import deque
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, MutableSequence

from normbot.errors import NormbotError, StateInUseError
from normbot.fileio import atomic_write, fsync_dir, remove_stale_temps

if TYPE_CHECKING:
    from knowledge import NormKB
    from perception import CBCLPR


class EventLog:
    """Appends JSON events to a file, one per line, flushed at once (nothing lost on a crash).
    `events` holds them all for a log without a file, and the last `RECENT` of one with a file
    (the file has them all): a session's memory does not grow with its length."""

    RECENT = 1000

    def __init__(self, path: str | os.PathLike[str] | None) -> None:
        self.path = None if path is None else Path(path)
        self.events: MutableSequence[dict[str, Any]] = [] if self.path is None else deque(maxlen=self.RECENT)
        self._fh: IO[str] | None = None
        if self.path is not None:
            try:
                self._fh = open(self.path, "a", encoding="utf-8")
            except OSError as exc:
                raise NormbotError(f"{self.path}: cannot open the event log: {exc}") from exc

    def emit(self, event: str, **fields: Any) -> dict[str, Any]:
        record = {"time": datetime.now(timezone.utc).isoformat(timespec="milliseconds"), "event": event,
                  **json_safe(fields)}
        self.events.append(record)
        if self._fh is not None:
            self._fh.write(json.dumps(record, default=str, allow_nan=False) + "\n")
            self._fh.flush()
        return record

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def json_safe(value: Any) -> Any:
    """`value` as strict JSON data: NaN and infinities (an unknown scene's distance) become
    null, numpy scalars plain numbers, tuples lists."""
    if type(value).__module__ == "numpy" and getattr(value, "ndim", None) == 0:  # a numpy scalar
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def _start_time(pid: int) -> str | None:
    """When process `pid` started (Linux: /proc/PID/stat field 22), to tell a reused pid apart."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat[stat.rindex(")") + 2:].split()[19]
    except (OSError, ValueError, IndexError):
        return None


def _running(pid: int, started: str | None) -> bool:
    """True when process `pid` runs on this host (and is the one that started at `started`)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: it runs
        pass
    except OSError:
        return False
    now = _start_time(pid)
    return started is None or now is None or now == started


class StateDir:
    """The folder a session keeps its files in (created if absent), held by this session.

    Opening it takes the folder's lock (`session.lock`: pid, host, start time); a folder that a
    running session holds raises StateInUseError. `close()` gives the lock back and removes the
    folder again if this session created it and wrote nothing there. `lock=False` opens the
    folder without holding it (to read it)."""

    LOCK = "session.lock"

    def __init__(self, path: str | os.PathLike[str], *, lock: bool = True) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise NormbotError(f"{self.path}: is a file; --state needs a folder")
        self._created = not self.path.exists()
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            if self._created:  # the new folder's entry in its parent, or a power cut may take all it will hold
                fsync_dir(self.path.parent)
        except OSError as exc:
            raise NormbotError(f"{self.path}: cannot create the state folder: {exc}") from exc
        self._token: str | None = None
        self._finalizer: Any = None
        if lock:
            try:
                self.hold()
            except BaseException:
                self._remove_if_empty()
                raise

    # -- the session lock -------------------------------------------------------------------------
    @property
    def lock_file(self) -> Path:
        return self.path / self.LOCK

    def holder(self) -> dict[str, Any] | None:
        """Who holds the folder, as its lock file says ({pid, host, started, ...}), or None."""
        try:
            data = json.loads(self.lock_file.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError):
            return {}  # unreadable: a lock file cut short by a crash, stale
        return data if isinstance(data, dict) else {}

    def hold(self) -> None:
        """Take the folder's lock (no-op if this object holds it); StateInUseError if a running
        session holds it. A lock whose process has died on this host is stale: taken over."""
        if self._token is not None:
            return
        from filelock import FileLock, Timeout

        guard = FileLock(str(self.path / ".session.lock.guard"))  # makes check-then-write atomic
        try:
            with guard.acquire(timeout=10):
                held = self.holder()
                if held and not self._stale(held):
                    where = "" if held.get("host") == socket.gethostname() else f" on host {held.get('host')}"
                    raise StateInUseError(
                        f"{self.path}: in use by another normbot session (pid {held.get('pid')}{where}, since "
                        f"{held.get('started', '?')}); wait for it to end, or use another --state folder "
                        f"(if that process is gone, delete {self.lock_file})")
                if held is not None:
                    print(f"normbot: {self.path}: took over a stale lock (pid {held.get('pid')} no longer runs)",
                          file=sys.stderr)
                token = secrets.token_hex(8)
                record = {"pid": os.getpid(), "host": socket.gethostname(), "started": _now(),
                          "process_start": _start_time(os.getpid()), "token": token,
                          "command": " ".join(sys.argv[:4])}
                with atomic_write(self.lock_file, error=StateInUseError) as fh:
                    json.dump(record, fh)
        except Timeout as exc:
            raise StateInUseError(f"{self.path}: another process is taking this folder's lock; try again") from exc
        self._token = token
        # left by a save that was killed (a new place's priors and the robot record too: review, round 46)
        for name in ("kb.yaml", "model.npz", "session.json", "kb.yaml.priors.yaml", "robot.json"):
            remove_stale_temps(self.path / name)
        self._finalizer = weakref.finalize(self, _release, self.lock_file, token)

    @staticmethod
    def _stale(held: dict[str, Any]) -> bool:
        if not held.get("pid") or held.get("host") != socket.gethostname():
            return not held.get("pid")  # another host's lock cannot be checked from here: not stale
        try:
            pid = int(held["pid"])
        except (TypeError, ValueError):
            return True
        return not _running(pid, held.get("process_start"))

    def close(self) -> None:
        """Give the folder's lock back (safe to call twice); remove the folder if this session
        made it and left nothing in it (a command that failed before it started)."""
        if self._finalizer is not None:
            self._finalizer()
            self._finalizer = None
        self._token = None
        self._remove_if_empty()

    def _remove_if_empty(self) -> None:
        if not self._created:
            return
        try:
            left = {p.name for p in self.path.iterdir()}
            if left <= {".session.lock.guard"}:
                for name in left:
                    (self.path / name).unlink()
                self.path.rmdir()
        except OSError:
            pass  # not empty after all, or gone: leave it

    def __enter__(self) -> "StateDir":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    kb = property(lambda self: self.path / "kb.yaml")
    model = property(lambda self: self.path / "model.npz")
    session = property(lambda self: self.path / "session.json")
    events = property(lambda self: self.path / "events.jsonl")
    transcript = property(lambda self: self.path / "transcript.jsonl")

    def load_kb(self, rule: str = "paper") -> "NormKB":
        """The session's knowledge base, or a new one under `rule` for a new session. Refused
        when it cannot be read in full, is inconsistent (`normbot kb validate` says why) or lacks
        one of the robot's six actions: nothing rewrites a KB it could not fully use. It writes
        ahead: every answer is in the KB's evidence log (`kb.yaml.<id>.log`), fsynced, before
        the robot goes on; a new session's KB is saved at once, so the log has a snapshot to go with."""
        from knowledge import PEPPER_ACTIONS, KnowledgeBaseError, NormKB
        from knowledge.store import check_consistent, track

        if not self.kb.exists():
            kb = NormKB(rule)
            track(kb, self.kb)  # a KB that another writer creates meanwhile is merged, not overwritten
            kb.write_ahead(self.kb)
            return kb
        kb = NormKB.load(self.kb)
        check_consistent(kb, self.kb)
        missing = [a for a in PEPPER_ACTIONS if a not in kb.read.actions]
        if missing:
            raise KnowledgeBaseError(f"{self.kb}: has no action(s) {', '.join(missing)}, which the robot needs; "
                                     "give the session a KB with all six (or another --state folder)")
        kb.write_ahead(self.kb)
        return kb

    WEB_TOKEN = "web-token"

    def web_token(self) -> str:
        """The web page's token for sessions on this folder: made once (`secrets.token_urlsafe(16)`,
        128 bits, as a session's own would be), then kept in STATE_DIR/web-token (mode 0600), so that
        a restarted session keeps the address a phone has open. Deleting the file makes a new one
        (the old address stops working). A file that is not a token is replaced."""
        path = self.path / self.WEB_TOKEN
        try:
            kept = path.read_text(encoding="ascii").strip()
        except FileNotFoundError:
            kept = ""
        except (OSError, UnicodeError) as exc:
            raise NormbotError(f"{path}: cannot read the web page's token ({exc}); delete it to make a new one") from exc
        if len(kept) >= 22 and all(c.isascii() and (c.isalnum() or c in "-_") for c in kept):
            return kept
        token = secrets.token_urlsafe(16)
        tmp = path.with_name(f".{self.WEB_TOKEN}.{os.getpid()}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)  # never readable by others
            with os.fdopen(fd, "w", encoding="ascii") as fh:
                fh.write(token + "\n")
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
            fsync_dir(self.path)  # the address a phone was given survives a power cut (review, round 46)
        except OSError as exc:
            raise NormbotError(f"{path}: cannot keep the web page's token ({exc.strerror or exc})") from exc
        return token

    def load_model(self, extractor: str, **params: Any) -> "CBCLPR":
        """The session's scene model (refused if made for another extractor), or a new
        `CBCLPR(extractor=extractor, **params)` for a new session."""
        from perception import CBCLPR

        return CBCLPR.load(self.model, extractor=extractor) if self.model.exists() else CBCLPR(extractor=extractor, **params)

    def read_progress(self) -> Progress:
        """The session's progress from session.json (a new `Progress` for a new session). Reads
        only: nothing of the folder, nor of this object, changes. Refused when it is not one."""
        if not self.session.exists():
            return Progress()
        try:
            data = json.loads(self.session.read_text(encoding="utf-8"))
            done, in_progress = data["done"], data.get("in_progress")
            if not isinstance(done, list) or not all(isinstance(x, str) for x in done):
                raise ValueError("'done' must be a list of location ids")
            places = data.get("places", len(done))
            if isinstance(places, bool) or not isinstance(places, int) or places < 0:
                raise ValueError("'places' must be a count of places")
            if in_progress is not None and not (isinstance(in_progress, dict) and all(
                    isinstance(in_progress.get(k), str) for k in ("id", "label"))):
                raise ValueError("'in_progress' must be null or {id, label, log}")
            log = in_progress.get("log") if in_progress else None
            if log is not None and not (isinstance(log, list) and len(log) == 2 and isinstance(log[1], int)
                                        and (log[0] is None or isinstance(log[0], str))):
                raise ValueError("'in_progress.log' must be [log file name, byte offset]")
            record = data.get("label_record", {"answers": 0, "taken_back": 0})  # older files: none kept
            if not (isinstance(record, dict) and all(
                    isinstance(record.get(k), int) and not isinstance(record.get(k), bool) and record[k] >= 0
                    for k in ("answers", "taken_back"))):
                raise ValueError("'label_record' must be {answers, taken_back}, counts")
            return Progress(list(done), in_progress, places, record["answers"], record["taken_back"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError) as exc:
            raise NormbotError(f"{self.session}: unreadable session progress ({exc}); delete it to start over") from exc

    def progress(self) -> tuple[list[str], dict[str, Any] | None]:
        """(done, in_progress) of `read_progress()`; reads only."""
        p = self.read_progress()
        return p.done, p.in_progress

    def write_progress(self, progress: Progress) -> None:
        """Record `progress` in session.json (atomically: a killed save leaves the one before)."""
        self.mark_done(progress.done, progress.in_progress, places=progress.places,
                       label_record={"answers": progress.label_answers, "taken_back": progress.labels_taken_back})

    def mark_done(self, done: list[str], in_progress: dict[str, Any] | None = None, *,
                  places: int | None = None, label_record: dict[str, int] | None = None) -> None:
        """Record the finished locations (of the tour under way), how many places this folder has
        seen in all, the one under way (its id, confirmed label, and where the KB's evidence
        log stood then), and the robot's record of the person's scene answers (issue 32; written
        once the person has taken a label back: an honest person's file is as it was)."""
        kept = {"label_record": label_record} if label_record and label_record.get("taken_back") else {}
        with atomic_write(self.session) as fh:
            json.dump({"schema_version": 1, "done": done, "places": len(done) if places is None else places,
                       "in_progress": in_progress, **kept}, fh, indent=1)


@dataclass
class Progress:
    """Where a session on a state folder stands: the ids of the tour's places done, the place it
    stopped in after its label was learned (id, label and where the KB's evidence log stood
    then; a resume starts there), and how many places this folder has seen in all. Read and
    written by `StateDir` only (`read_progress`, `write_progress`); the agent keeps the one of
    the session under way."""

    done: list[str] = field(default_factory=list)
    in_progress: dict[str, Any] | None = None
    places: int = 0
    # the robot's record of the person's scene answers (perception.corrections.LabelRecord): kept
    # from session to session, so a person known to slip stays known (issue 32, round 38)
    label_answers: int = 0
    labels_taken_back: int = 0

    def finish(self, place: str) -> None:
        """`place` is done: one more place in all, none under way."""
        self.done.append(place)
        self.places += 1
        self.in_progress = None


class RobotKeep:
    """What a robot had before a session changed it (its speech gain, languages, awareness,
    Autonomous Life, whether a vocabulary was set), in the state folder's `robot.json`.

    Written (atomically, fsynced) before the session changes anything, updated when it changes
    something more, removed once everything was put back. A file still there when a session
    starts means the last one died (SIGKILL, a dead link) before it could: the new session
    puts the robot back as the file says first, so the owner's own settings are never lost
    (not the ones the dead session left)."""

    NAME = "robot.json"
    SCHEMA_VERSION = 1

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    @classmethod
    def in_folder(cls, folder: str | os.PathLike[str]) -> "RobotKeep":
        return cls(Path(folder) / cls.NAME)

    def read(self) -> dict[str, Any] | None:
        """The record, or None when there is none (the robot was left as it was found)."""
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise NormbotError(f"{self.path}: unreadable ({exc}); it says what the robot had before an "
                               "earlier session changed it: fix or delete it") from exc
        if not isinstance(data, dict) or not isinstance(data.get("before"), dict):
            raise NormbotError(f"{self.path}: not a robot record ({{schema_version, robot, before}}); "
                               "fix or delete it")
        return data

    def write(self, robot: str, before: dict[str, Any]) -> None:
        """Record `before` for `robot` (its address), durably, before anything is changed."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(self.path) as fh:
            json.dump({"schema_version": self.SCHEMA_VERSION, "robot": robot, "written": _now(),
                       "pid": os.getpid(), "process_start": _start_time(os.getpid()),
                       "before": json_safe(before)}, fh, indent=1)

    @staticmethod
    def writer_alive(record: dict[str, Any]) -> bool:
        """True when the session that wrote `record` still runs (on this host): its robot is in
        use, not left behind."""
        pid = record.get("pid")
        if not isinstance(pid, int) or pid == os.getpid():
            return False
        return _running(pid, record.get("process_start"))

    def clear(self) -> None:
        """Everything was put back: the record goes."""
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _release(lock_file: Path, token: str) -> None:
    """Remove `lock_file` if it still holds `token` (it is ours); at close, collection or exit."""
    try:
        if json.loads(lock_file.read_text(encoding="utf-8")).get("token") == token:
            lock_file.unlink()
    except (OSError, ValueError, AttributeError):
        pass
