"""A session's files: the KB, the scene model, the event log, the transcript and the progress.

    STATE_DIR/kb.yaml            the norm knowledge base (saved after every location)
    STATE_DIR/model.npz          the CBCL-PR scene model, arrays + a JSON header (after every location)
    STATE_DIR/session.json       which locations are done (a restarted session resumes after them)
    STATE_DIR/events.jsonl       one JSON event per line, flushed as it happens
    STATE_DIR/transcript.jsonl   every dialogue turn (see dialogue.transcript)
"""

from __future__ import annotations

import json
import os
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from normbot.errors import NormbotError
from normbot.fileio import atomic_write

if TYPE_CHECKING:
    from knowledge import NormKB
    from perception import CBCLPR


class EventLog:
    """Appends JSON events to a file, one per line, flushed at once (nothing lost on a crash)."""

    def __init__(self, path: str | os.PathLike[str] | None) -> None:
        self.path = None if path is None else Path(path)
        self.events: list[dict[str, Any]] = []
        self._fh: IO[str] | None = None
        if self.path is not None:
            try:
                self._fh = open(self.path, "a", encoding="utf-8")
            except OSError as exc:
                raise NormbotError(f"{self.path}: cannot open the event log: {exc}") from exc

    def emit(self, event: str, **fields: Any) -> dict[str, Any]:
        record = {"time": datetime.now(timezone.utc).isoformat(timespec="milliseconds"), "event": event, **fields}
        self.events.append(record)
        if self._fh is not None:
            self._fh.write(json.dumps(record, default=str) + "\n")
            self._fh.flush()
        return record

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


class StateDir:
    """The folder a session keeps its files in (created if absent)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise NormbotError(f"{self.path}: is a file; --state needs a folder")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise NormbotError(f"{self.path}: cannot create the state folder: {exc}") from exc

    kb = property(lambda self: self.path / "kb.yaml")
    model = property(lambda self: self.path / "model.npz")
    session = property(lambda self: self.path / "session.json")
    events = property(lambda self: self.path / "events.jsonl")
    transcript = property(lambda self: self.path / "transcript.jsonl")

    def load_kb(self, rule: str = "paper") -> "NormKB":
        """The session's knowledge base, or a new one under `rule` for a new session."""
        from knowledge import NormKB

        return NormKB.load(self.kb) if self.kb.exists() else NormKB(rule)

    def load_model(self, extractor: str, **params: Any) -> "CBCLPR":
        """The session's scene model (refused if made for another extractor), or a new
        `CBCLPR(extractor=extractor, **params)` for a new session."""
        from perception import CBCLPR

        return CBCLPR.load(self.model, extractor=extractor) if self.model.exists() else CBCLPR(extractor=extractor, **params)

    def progress(self) -> tuple[list[str], dict[str, Any] | None]:
        """(done, in_progress) from session.json, read once: the ids of the locations a previous
        run finished, and the one it stopped in after its label was confirmed (None if none);
        ([], None) for a new session."""
        if not self.session.exists():
            return [], None
        try:
            data = json.loads(self.session.read_text(encoding="utf-8"))
            return [str(x) for x in data["done"]], data.get("in_progress")
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise NormbotError(f"{self.session}: unreadable session progress ({exc}); delete it to start over") from exc

    def mark_done(self, done: list[str], in_progress: dict[str, Any] | None = None) -> None:
        """Record the finished locations, and the one under way (its id and confirmed label)."""
        with atomic_write(self.session) as fh:
            json.dump({"schema_version": 1, "done": done, "in_progress": in_progress}, fh, indent=1)
