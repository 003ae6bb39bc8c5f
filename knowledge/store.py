"""The store: a KB on disk as a YAML snapshot and an append-only evidence log beside it.

`kb.yaml` (schema_version 3; schema 2, the same but for the head's `index`, `answered`, `fit`
and `estimates.obligation_base`, still loads, read whole) holds the vocabulary and the norm view (view.py): everything the
robot needs, bounded by contexts, actions, sources and packs, never by the number of answers.
`kb.yaml.<log id>.log` (evidence.py) holds every record; the snapshot names it and says how
much of it it has taken in (`log`). Loading reads the snapshot and the log's tail past that
mark (the journal of what came after it), so a start-up reads nothing that grows with history;
a snapshot as saved (its seal holds) is read one context at a time, when the robot first needs
it (shards.py, snapshot_view.restore_lazy), each block's lines grouped by context as the head's
`index` counts them. Layout::

    schema_version: 3
    kind: normbot-kb
    rule: {name: adaptive, error_prior: 0.1, prior_strength: 10.0, base_rate: true}
    inherit_reliability: 0.8    # names.INHERIT_RELIABILITY, the default
    contexts: [library]
    is_a: {}
    log: {file: kb.yaml.3f9a0c1d2b4e.log, records: 2, bytes: 166}
    estimates: {permitted_rate: 0.5, obligation_rate: 0.25, obligation_base: 1.0, ...}   # the held ones (null: none)
    fit: {sources: [human], wrong: [0.1], permitted: 1.9, pairs: 2, ...}   # the EM's sums (incremental.FitStats)
    answered: {human: [2, 0]}   # per source: answers, of them with a reliability of their own
    pairs: 2                    # how many (context, action) pairs have an answer
    index: {norms: '2', answers: '2', folds: '', posterior: '1'}   # lines per context, in `contexts`' order
    unknown: {}                 # "I don't know"s per source
    latest_source: human
    counts: {norms: 2, answers: 2, folds: 2, packs: 0, posterior: 1}
    actions: {talkLoudly: speak at a higher volume, ...}
    norms: |        # context|action|operator|bel|pl: each primary norm's interval
    answers: |      # context|action|operator|answer|source|reliability|count: the answers as counts
    folds: |        # context|action|fold|P|O, each "bel,pl" or "-" (view.FOLDS)
    packs: |        # the pack entries, as evidence rows (rows.py)
    posterior: |    # context|action|P(permitted)|P(required) or "-": the held estimates' last E-step
    # normbot intervals 4   # the version of the code that computes norms (reliability.INTERVALS)
    # sha256 <hex>  # the seal (snapshot.SEAL): a snapshot as saved, under this build's intervals'
                    # version, is checked on a sample of its norms (else on every one)

Saving appends the records not yet in the log (a KB that writes ahead has none), then writes
the snapshot atomically, under the file's lock: its cost is the snapshot's, not the history's.
A save `when_due` (a session's save after each step of a place) writes the snapshot only when it
is due: when the log holds `SNAPSHOT_EVERY` records past the snapshot's mark, or the KB changed in
a way its records cannot give back (a context no record names yet, an action, an `is_a` edge, the
rule), or a refit re-estimated the sources (a load would weigh the tail's answers with the old
estimates), or another writer replaced the file. Otherwise its records are on the log, fsynced,
and a load reads them from the tail and weighs them as the robot did: nothing is lost, and a
place's save costs what its records cost, not the snapshot (a whole snapshot is 5 MB at 100,000
answers over 5,000 contexts). In a small KB every refit re-estimates, so nearly every place
writes it (a small snapshot); in a large one a place's answers seldom move the estimates
(incremental.MOVE), and its snapshot is written once in many places.
A save first takes in what another writer appended to the log; if another writer replaced the
snapshot (another log), its evidence is merged in (`NormKB.absorb`, each id once) and a new log
is written, or the save is refused: it never overwrites another writer's answers. Schema 1 files
(evidence inside the YAML, legacy.py) and schema 2 files still load; their next save writes
schema 3.
"""

from __future__ import annotations

import contextlib
import os
import re
import warnings
from pathlib import Path
from typing import Any, Iterable, Iterator, Protocol

from normbot.errors import KnowledgeBaseError, KnowledgeBaseFileError, NormbotWarning, SchemaVersionError
from normbot.datafile import read_data
from normbot.fileio import atomic_write, file_lock, read_text, remove_stale_temps

from .evidence import EvidenceLog, fsync_dir, log_name
from .reader import KBReader
from . import reliability as rel
from .rows import Evidence
from .snapshot import KIND, SCHEMA_VERSION, dumps, kb_from_dict, kb_to_dict, read_sealed, seal, sealed_version
from .snapshot_view import gc_paused


class Stored(Protocol):
    """What the store needs of a KB (`NormKB`, kb.py, is one; at run time the class is passed
    in): its read side, its evidence log to bind and flush, its record of the files it saw, and
    the methods that take in what another writer left."""

    read: KBReader
    log: EvidenceLog
    disk: dict[str, tuple[int, ...] | None]
    #: path -> (the log's records at the snapshot's mark, `head` then, the held estimates then):
    #: the snapshot this KB last read or wrote there, for a save `when_due`
    snapshots: dict[str, tuple[int, tuple[object, ...], object]]

    def take_in(self, records: Iterable[Evidence]) -> int: ...

    def take_vocabulary(self, other: "Stored") -> None: ...

    def absorb(self, other: "Stored") -> int: ...

    def refit(self) -> None: ...

    def verify(self) -> list[str]: ...

    def __len__(self) -> int: ...


def _stamp(path: Path) -> tuple[int, ...] | None:
    """What identifies one version of a file: inode, size, mtime, ctime (None: no file)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def track(kb: Stored, path: str | Path) -> None:
    """Remember `path` as it is now (or that it is absent): a later `save_kb(kb, path)` takes in
    whatever another writer puts there meanwhile instead of overwriting it."""
    kb.disk[os.path.abspath(path)] = _stamp(Path(path))


def bound_to(kb: Stored, path: Path) -> bool:
    """Whether `kb`'s evidence log is the log of the KB file `path`."""
    f = kb.log.file
    return f is not None and f.parent == path.parent and f.name.startswith(path.name + ".") and f.exists()


def logs_of(path: Path) -> list[Path]:
    """The files beside `path` named as its evidence logs (`NAME.<id>.log`)."""
    return sorted(_logs_of(path))


def _logs_of(path: Path) -> list[Path]:
    try:
        names = os.listdir(path.parent if str(path.parent) else ".")
    except OSError:
        return []
    return [path.parent / n for n in names if n.startswith(path.name + ".") and n.endswith(".log")]


#: How many records the evidence log may hold past the snapshot's mark before a save `when_due`
#: writes the snapshot: what a load reads from the log's tail at most (0.1-0.2 s), whatever the
#: size of the KB; at three answers a place, the snapshot is written once in some 300 places.
SNAPSHOT_EVERY = 1000


def head(kb: Stored) -> tuple[object, ...]:
    """What the snapshot holds that the log's records cannot give back, as a value to compare: the
    rule and its parameters, and the vocabulary (which one, its count of changes, and the contexts
    added that no record names yet, vocabulary.Vocabulary.pending: a new place named by its
    answers is in their records)."""
    read = kb.read
    vocabulary = read.vocabulary
    return (repr(read.rule.to_dict()), read.inherit_reliability, vocabulary.serial, vocabulary.edits,
            tuple(vocabulary.pending), vocabulary.disordered)


def save_kb(kb: Stored, path: str | Path, *, lock: bool = True, adopt: bool = False, when_due: bool = False) -> int:
    """Save atomically (temp file beside, fsync, os.replace), holding the file's lock; returns how
    many records another writer had added that came in first (0 as a rule). Temporary files that a
    killed save left beside `path` are removed (every writer of a KB holds its lock, so none of
    them is in use), and so is a log of `path` that this save replaced with one holding all of its
    records. Any other log is left as it is: a save never removes a record it did not write again.

    Refused, writing nothing, where `path` is absent but a log of it is there (its snapshot was
    deleted or moved: `normbot kb repair` rebuilds it from that log instead), unless `adopt` (the repair).

    `when_due`: the records are appended (and another writer's taken in) as always, but the
    snapshot is written only when it is due (the module docstring): a session's save after each
    step of a place, which then costs its records, not the KB, unless the place's refit
    re-estimated the people."""
    path = Path(path)
    key = os.path.abspath(path)
    added = 0
    with file_lock(path, error=KnowledgeBaseError) if lock else contextlib.nullcontext(), kb.log.holding_lock():
        if not adopt:
            _refuse_orphans(kb, path)
        replaced = [kb.log.file, *kb.log.superseded]
        now = _stamp(path)
        ours = key in kb.disk and now is not None and now == kb.disk[key]  # no other writer replaced it
        if key in kb.disk and now is not None and not ours:
            added += _take_in(kb, path, replaced)  # another writer saved here since: take in what it holds
        bound = bound_to(kb, path)
        if bound:
            vocabulary, known = kb.read.vocabulary, len(kb.read.vocabulary.contexts)
            ahead = kb.log.unlogged > 0  # records of this KB not on the log yet: they go after these
            added += kb.take_in(kb.log.read_new(set_aside=True))  # what another writer appended since
            if ahead and kb.read.vocabulary is vocabulary and len(vocabulary.contexts) != known:
                # another writer's new place, on the log before this KB's records, came after them
                # here: a load from the log's tail would put it before a new place they name
                vocabulary.disordered = True
            kb.log.flush()
        else:  # a first save here, a copy, or merged evidence: a log of its own with every record
            before, borrowed = kb.log.file, kb.log.borrowed
            kb.log.write_to(log_name(path), path)
            if borrowed and before is not None and before.exists():
                warnings.warn(f"{path}: its evidence log was {before} (the KB was copied or renamed without its "
                              f"log); it has one of its own now, {kb.log.file.name}, with all {len(kb)} records "
                              f"({before.name} is left as it was)", NormbotWarning, stacklevel=3)
        kb.refit()  # the snapshot holds the estimates its answers give (a folding rule's: reported, and read by the policy)
        if when_due and ours and bound and not kb.log.superseded and not _due(kb, key):
            return added  # every record is on the log (flushed above): a load reads them from its tail
        text = seal(dumps(kb_to_dict(kb.read)))
        remove_stale_temps(path)
        with atomic_write(path, "w", error=KnowledgeBaseError) as fh:
            fh.write(text)
        kb.disk[key] = _stamp(path)
        kb.read.vocabulary.settle()  # every context written
        kb.snapshots[key] = (len(kb.log), head(kb), kb.read.view.held)
        kb.log.superseded = []
        current = kb.log.file
        for old in replaced + [path.with_name(path.name + ".journal")]:  # schema 1's journal too
            if old is not None and old != current and _log_of(path, old) and old.exists():
                with contextlib.suppress(FileNotFoundError):
                    old.unlink()
        fsync_dir(path.parent)
    return added


def _due(kb: Stored, key: str) -> bool:
    """Whether a save `when_due` must write the snapshot at `key`: none known (never written
    here, or read without its seal: edited since its save), `SNAPSHOT_EVERY` records past its
    mark, a change its log cannot give back (`head`), or held estimates other than the
    snapshot's (a full refit since: a load would weigh the tail's answers with the old ones, and
    `kb show` would show them)."""
    last = kb.snapshots.get(key)
    return (last is None or len(kb.log) - last[0] >= SNAPSHOT_EVERY or last[1] != head(kb)
            or not _same_estimates(last[2], kb.read.view.held))


def _same_estimates(a: Any, b: Any) -> bool:
    """Whether two held estimates are one fit's: the incremental refit keeps a fit's estimates as
    a copy (`dataclasses.replace`: the last answer's source and the log posterior new) that
    shares the fit's sources, posterior and rates, which are all that weigh an answer."""
    if a is b:
        return True
    return (a is not None and b is not None and a.sources is b.sources and a.posterior is b.posterior
            and a.permitted_rate == b.permitted_rate and a.obligation_rate == b.obligation_rate
            and a.obligations_asked is b.obligations_asked and a.permission_norms == b.permission_norms
            and a.prior == b.prior)


def _log_of(path: Path, file: Path) -> bool:
    """Whether `file` is named as a log (or schema 1 journal) of the KB file `path`."""
    return file.parent == path.parent and file.name.startswith(path.name + ".")


def orphans(path: Path) -> list[Path]:
    """The evidence logs of `path` that lie beside it while it is absent (its snapshot deleted or moved)."""
    return [] if path.exists() else sorted(_logs_of(path))


def _refuse_orphans(kb: Stored, path: Path) -> None:
    logs = [p for p in orphans(path) if p != kb.log.file]
    if logs:
        raise KnowledgeBaseError(
            f"{path}: no such file, but its evidence log {', '.join(p.name for p in logs)} is beside it (the snapshot "
            f"was deleted or moved); nothing was written: `normbot kb repair {path} --rule RULE` (the rule it had: "
            "paper, dempster or adaptive) rebuilds it from the log (if "
            "that log is of a KB that was renamed and has saved since, remove the log instead)")


def _take_in(kb: Stored, path: Path, replaced: list["Path | None"]) -> int:
    """Merge into `kb` what another writer saved to `path` since `kb` last saw it: on the same
    log, its vocabulary (its records come from the log); on another log, all of it (`absorb`)."""
    try:
        theirs = _from_data(read_data(path, "knowledge base", KnowledgeBaseFileError), path, type(kb))
        if bound_to(kb, path) and theirs.log.file == kb.log.file:
            kb.take_vocabulary(theirs)
            return 0
        replaced.append(theirs.log.file)  # all its records come into the new log
        return kb.absorb(theirs)
    except KnowledgeBaseError as exc:
        raise KnowledgeBaseError(f"{path}: changed on disk since it was loaded, and cannot be merged ({exc}); "
                                 "not saved, so nothing there was overwritten: stop the other writer, "
                                 "fix or move that file, then save again") from exc


def write_ahead(kb: Stored, path: str | Path) -> None:
    """Make `kb` the KB of `path` (saved there now) whose every new record is appended to the
    log, fsynced, before `add_evidence` returns. A KB just loaded from `path` is saved when due:
    its snapshot as saved is already there, so a session's start-up does not write it again."""
    save_kb(kb, path, when_due=True)
    kb.log.durable = True


# -- reading ------------------------------------------------------------------------------------
def load_kb(path: str | Path, cls: "type[Stored]") -> Stored:
    """The KB in `path` (an instance of `cls`, every field checked), tracked for `save_kb`: the
    snapshot, then the records its log holds past the snapshot's mark."""
    path = Path(path)
    before = _stamp(path)
    if before is None and orphans(path):
        raise KnowledgeBaseFileError(f"{path}: no such knowledge base file, but its evidence log "
                                     f"{orphans(path)[0].name} is beside it (the snapshot was deleted or moved): "
                                     f"`normbot kb repair {path} --rule RULE` (the rule it had: paper, dempster or "
                                     "adaptive) rebuilds it from the log")
    try:
        text = read_text(path, "knowledge base", KnowledgeBaseFileError)
        version = sealed_version(text)
        as_saved = version == rel.INTERVALS  # as a save wrote it: `check_consistent` samples its norms, a save copies its lines
        data = (read_sealed(path, text) if as_saved else None) or read_data(path, "knowledge base", KnowledgeBaseFileError, text=text)
        kb = _from_data(data, path, cls, keep_lines=as_saved, remember=os.path.abspath(path) if as_saved else None)
        kb.read.view.sealed = as_saved
        if version is not None and not as_saved:
            _upgrade(kb, path, version)
    except SchemaVersionError:
        raise
    except KnowledgeBaseError as exc:
        logs = [p for p in _logs_of(path) if p.stat().st_size]
        if "kb repair" in str(exc) or not logs or "not beside it" in str(exc) or " not a knowledge base" in str(exc):
            raise
        hinted = type(exc)(f"{_plain(exc)}; its evidence log {logs[0].name} is beside it: `normbot kb repair {path}` "
                           f"rebuilds the snapshot from it (keeping this file as {path.name}.damaged)")
        for where in ("path", "line", "field"):  # a DataFileError's place in the file
            if hasattr(exc, where):
                setattr(hinted, where, getattr(exc, where))
        raise hinted from exc
    kb.disk[os.path.abspath(path)] = before  # as read (a change meanwhile is merged at save)
    return kb


def _upgrade(kb: Stored, path: Path, version: int) -> None:
    """A snapshot sealed by a build whose norm arithmetic differs (`reliability.INTERVALS`): its
    counts, estimates and posteriors are as that build saved them, its norms are what that build
    computed from them, so they are computed again, not taken for damage (found in review, round
    46: every KB saved before an arithmetic change was refused, "stored [0.75, 1], its counts give
    [0.54, 1] ... `normbot kb repair`"). Said once per load until the next save writes them."""
    moved = kb.read.view.recompute()
    if moved:
        warnings.warn(f"{path}: saved by a build whose norm arithmetic was version {version} (this one's is "
                      f"{rel.INTERVALS}); {moved} norm{'' if moved == 1 else 's'} computed again from its answers "
                      "(the next save writes them)", NormbotWarning, stacklevel=3)


def _plain(exc: Exception) -> str:
    """A load error's text without its advice to restore a copy (the repair is the advice then)."""
    return re.sub(r"[;,] restore (it|the log|the KB) from a copy\b", "", str(exc))


def _from_data(data: object, path: Path, cls: "type[Stored]", keep_lines: bool = False,
               remember: str | None = None) -> Stored:
    """The KB a file's YAML data gives: schema 1 (legacy.py) or the snapshot and its log's tail
    (`keep_lines`: snapshot.kb_from_dict's). `remember`: record the snapshot as the one at that
    path (for a save `when_due`), as it was before the tail came in: a tail that brings what the
    records alone cannot give back (a correction rebuilds the vocabulary) or a first fit makes
    the next save write it (a new context of the tail is its records': it does not)."""
    if isinstance(data, dict) and data.get("schema_version") == 1:
        from .legacy import load_v1

        kb = load_v1(data, path, cls)
    else:
        kb = kb_from_dict(data, path, cls, keep_lines=keep_lines)
        if remember is not None:
            kb.snapshots[remember] = (data["log"]["records"], head(kb), kb.read.view.held)  # type: ignore[index]
        try:
            with gc_paused():  # the tail's records are new containers, as the view's are (snapshot_view)
                kb.take_in(kb.log.read_new())
        except KnowledgeBaseError as exc:
            raise KnowledgeBaseFileError(f"{path}: {exc}") from exc
    return kb


#: How many stored norms `check_consistent` recomputes in a snapshot that ends with its own seal
#: (snapshot.SEAL: as a save wrote it): enough to catch a snapshot written by a build whose
#: intervals differ (every norm with answers moves then), at a cost that does not grow with the KB.
SAMPLE = 64


def check_consistent(kb: Stored, path: str | Path, *, full: bool = False) -> None:
    """Raise KnowledgeBaseError unless every stored norm is what the KB's counts give (its
    snapshot agrees with itself), and with `full`, what the evidence log gives (`verify`). A
    snapshot that ends with its own seal is checked on `SAMPLE` norms spread over it (read one
    context at a time: the norms of `SAMPLE` // 8 contexts, view.NormView.check); one edited
    since (by hand, or by another program) on every norm."""
    view = kb.read.view
    problems = kb.verify() if full else view.check(sample=SAMPLE if view.sealed else None)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise KnowledgeBaseError(f"{path}: {problems[0]}{more}; the evidence is the source of truth: "
                                 f"`normbot kb repair {path}` rebuilds the snapshot from it")


@contextlib.contextmanager
def edit_kb(path: str | Path, cls: "type[Stored]", *, create: bool = True, rule: str = "paper") -> Iterator[Stored]:
    """Load (or create), yield and save a KB, holding its lock throughout: safe for concurrent
    writers. A KB whose stored norms its counts do not give is refused, not appended to."""
    path = Path(path)
    with file_lock(path, error=KnowledgeBaseError):
        if path.exists():
            kb = load_kb(path, cls)
            check_consistent(kb, path)
        elif create:
            kb = cls(rule)
        else:
            raise KnowledgeBaseError(f"{path}: no such knowledge base file")
        yield kb
        save_kb(kb, path, lock=False)


def files(path: str | Path) -> list[Path]:
    """The files of the KB at `path` that exist: the snapshot and its evidence log(s)."""
    path = Path(path)
    return [p for p in [path] + sorted(_logs_of(path)) if p.exists()]


__all__ = ["KIND", "SAMPLE", "SCHEMA_VERSION", "SNAPSHOT_EVERY", "head", "check_consistent", "dumps", "edit_kb", "files", "kb_from_dict", "kb_to_dict",
           "load_kb", "save_kb", "track", "write_ahead"]
