"""Crash-safe file writing (after pip's `adjacent_tmp_file`), a lock for concurrent writers,
and the one YAML reader every data file goes through.

`atomic_write` writes a temporary file beside the target, flushes and fsyncs it, then
`os.replace`s it over the target and fsyncs the folder: a crash leaves either the old file or the
new one, never half, and once it returns a power cut does not bring the old one back.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path
from typing import IO, Any, Iterator

from .errors import NormbotError


def _strict_loader() -> type:
    """The safe YAML loader (the C one when present) that also refuses duplicate keys.

    Built once, on first use: importing this module needs only the standard library."""
    global _LOADER
    if _LOADER is None:
        import yaml

        base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

        class StrictLoader(base):  # type: ignore[misc, valid-type]
            def construct_mapping(self, node: Any, deep: bool = False) -> Any:
                if isinstance(node, yaml.MappingNode):
                    seen: dict[Any, Any] = {}
                    for key_node, _ in node.value:
                        key = self.construct_object(key_node, deep=True)
                        try:
                            first = seen.setdefault(key, key_node)
                        except TypeError:  # an unhashable key: the base constructor says so
                            continue
                        if first is not key_node:
                            raise yaml.constructor.ConstructorError(
                                None, None, f"duplicate key {key!r} (first given at line "
                                f"{first.start_mark.line + 1}); give each key once", key_node.start_mark)
                return super().construct_mapping(node, deep=deep)

        _LOADER = StrictLoader
    return _LOADER


_LOADER: type | None = None


def _refuse_aliases(text: str, loader: type, path: Path, what: str, error: type[NormbotError]) -> None:
    """Raise `error` at the first YAML anchor or alias: normbot's files never need them, and
    an alias bomb (anchors nested a few levels deep) would expand to gigabytes."""
    if "&" not in text and "*" not in text:  # no anchor or alias can be there: skip the scan
        return
    import yaml

    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
            mark = event.start_mark
            raise error(f"{path}: YAML anchor or alias ({'*' if isinstance(event, yaml.AliasEvent) else '&'}"
                        f"{event.anchor}) at line {mark.line + 1}, column {mark.column + 1}: normbot {what} "
                        "files do not use them; write the values out in full")


def read_text(path: Path, what: str, error: type[NormbotError] = NormbotError) -> str:
    """The text of `path` (UTF-8), or `error` saying what is wrong: no such file, a folder, unreadable."""
    if path.is_dir():
        raise error(f"{path}: is a directory, not a {what} file")
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read {what} file: {exc}") from exc


def read_yaml(path: Path, what: str, error: type[NormbotError] = NormbotError, *, text: str | None = None) -> Any:
    """The YAML document in `path` (safe loader only, the C one when present), or `error` saying
    what is wrong: no such file, a folder, unreadable, malformed YAML with its line and column,
    a duplicate key, an anchor or alias (refused: an alias bomb would take gigabytes), or
    nesting too deep. `what` names the kind of file in the messages ("knowledge base", ...).
    `text`: the file's text, already read (`read_text`), parsed instead of reading it again."""
    import yaml  # here, not at import: the rest of this module needs only the standard library

    if text is None:
        text = read_text(path, what, error)
    loader = _strict_loader()
    try:
        _refuse_aliases(text, loader, path, what, error)
        return yaml.load(text, Loader=loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        hint = "" if "duplicate key" in problem else " (is the file truncated?)"
        raise error(f"{path}: malformed YAML{where}: {problem}{hint}") from exc
    except RecursionError:
        raise error(f"{path}: YAML nested too deeply to be a {what} file") from None


def check_writable(path: Path, error: type[NormbotError] = NormbotError) -> None:
    """Raise `error` with a clear message unless `path` can be (re)written as a file."""
    if path.is_dir():
        raise error(f"{path}: is a directory; give a file path instead")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise error(f"{path}: folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK):
        raise error(f"{path}: folder {parent} is not writable; choose another path")
    if path.exists() and not os.access(path, os.W_OK):
        raise error(f"{path}: file is not writable; check its permissions")


def remove_stale_temps(path: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files that `atomic_write` calls for `path` left behind when killed
    (`.NAME.XXXXXXXX.tmp` beside it); returns them. Call it only while holding what keeps other
    writers of `path` away (its file lock or the session lock): theirs would be in use."""
    target = Path(path)
    pattern = re.compile(rf"\.{re.escape(target.name)}\.[A-Za-z0-9_]{{8}}\.tmp")
    removed = []
    try:
        names = os.listdir(target.parent if str(target.parent) else ".")
    except OSError:
        return removed
    for name in names:
        if pattern.fullmatch(name):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(target.parent / name)
                removed.append(target.parent / name)
    return removed


def fsync_dir(folder: Path) -> None:
    """Make a file's creation, rename or removal in `folder` survive a power cut."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - a platform without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_write(
    path: str | os.PathLike[str], mode: str = "w", error: type[NormbotError] = NormbotError
) -> Iterator[IO]:
    """Yield a file object whose content replaces `path` atomically when the block ends.

    If the block raises, the temporary file is removed and `path` is untouched. The folder is
    fsynced after the rename (pip's does not): what is acknowledged once this returns (a session's
    progress, a place's prior, the snapshot that a removed old log's records moved into) is the
    new file after a power cut too, not the old one (found in review, round 46).
    """
    target = Path(path)
    check_writable(target, error)
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent or ".", prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise error(f"{path}: cannot write a file beside it ({exc.strerror}); choose another folder") from exc
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        if target.exists():
            os.chmod(tmp, target.stat().st_mode & 0o777)
        else:
            os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise error(f"{path}: could not save ({exc.strerror or exc}); the old file is unchanged") from exc
        raise
    try:
        fsync_dir(target.parent if str(target.parent) else Path("."))
    except OSError as exc:
        raise error(f"{path}: saved, but its folder could not be synced to disk ({exc.strerror or exc}); "
                    "a power cut now may bring the old file back: check the disk") from exc


@contextlib.contextmanager
def file_lock(
    path: str | os.PathLike[str], timeout_s: float = 30.0, error: type[NormbotError] = NormbotError
) -> Iterator[None]:
    """Hold an exclusive inter-process lock on `path` (a `path.lock` file beside it). `path` must
    be writable (`check_writable`, raising `error`): checked before the lock file is made.

    The lock file exists only while the lock is held: the holder removes it before it lets go,
    so no command, failed or not, leaves one behind. (An flock on the file, and after taking it a
    check that the name still points at the file locked: a waiter that got the lock on a file
    the holder had just removed tries again.) A process killed while holding it leaves the file,
    but not the lock (the kernel drops an flock with its process): the next writer takes it."""
    check_writable(Path(path), error)
    lock_path = str(path) + ".lock"
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: filelock's lock, whose file stays
        fcntl = None
    if fcntl is None:  # pragma: no cover
        from filelock import FileLock, Timeout

        lock = FileLock(lock_path)
        try:
            lock.acquire(timeout=timeout_s)
        except Timeout as exc:
            raise NormbotError(f"{path}: another normbot process holds {path}.lock for over {timeout_s:.0f} s; "
                               "wait for it or remove a stale lock file") from exc
        try:
            yield
        finally:
            lock.release()
        return
    fd = _take_flock(fcntl, Path(path), lock_path, timeout_s)
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock_path)  # still held: nobody else can hold this file now
        os.close(fd)  # lets go of the lock


def _take_flock(fcntl: Any, path: Path, lock_path: str, timeout_s: float) -> int:
    """An open fd of `lock_path` that holds its exclusive flock, the name still naming that file."""
    import time

    deadline = time.monotonic() + timeout_s
    delay = 0.001
    while True:
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise NormbotError(f"{path}: cannot create the lock file {lock_path} ({exc.strerror}); "
                               "is the folder writable?") from exc
        try:
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if time.monotonic() > deadline:
                        raise NormbotError(f"{path}: another normbot process holds {lock_path} for over "
                                           f"{timeout_s:.0f} s; wait for it to finish (a process that "
                                           "died holds no lock)") from None
                    time.sleep(delay)
                    delay = min(delay * 2, 0.05)
            try:
                same = os.fstat(fd).st_ino == os.stat(lock_path).st_ino
            except FileNotFoundError:
                same = False
        except BaseException:
            os.close(fd)
            raise
        if same:
            return fd
        os.close(fd)  # the holder removed the file we waited on: take the new one
