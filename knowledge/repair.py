"""`normbot kb repair`: rebuild a KB's snapshot from its evidence log, the source of truth.

A snapshot can be damaged (cut short, edited, overwritten), deleted, or disagree with its log
(`kb validate` says so), while the log is intact: every record the KB was given is there. The
repair reads the whole log, takes every record in again under the KB's rule, keeps what was at
`KB` beside it as `KB.damaged` (never overwritten: `.damaged.1`, ...), and writes a new
snapshot bound to the same log. Bytes at the log's end that are not records are kept aside in
`LOG.damaged` (evidence.py). The vocabulary (rule, actions, contexts, is_a) comes from the
damaged snapshot as far as it can still be read (its head is written first), else from the
records and `--rule`; the report says which.
"""

from __future__ import annotations

import re
import shutil
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from normbot.errors import KnowledgeBaseError, NormbotWarning
from normbot.fileio import file_lock

from .checks import Checker, read_vocabulary
from .corrections import is_correction
from .evidence import find_log, log_id

_KEY = re.compile(r"^[a-z_]+:", re.M)
_VOCABULARY = ("rule", "inherit_reliability", "actions", "contexts", "is_a")


@dataclass
class Repair:
    """What `repair_kb` did, for the line it prints."""

    path: Path
    log: Path | None = None
    records: int = 0
    kept: Path | None = None  # where the old snapshot went
    reason: str = ""
    lost: int = 0  # records the old snapshot counted that the log no longer holds
    settings: list[str] = field(default_factory=list)  # vocabulary fields read back from the old snapshot
    repaired: bool = True
    aside: int = 0  # damaged bytes at the log's end kept aside (the snapshot itself sound)

    def describe(self) -> str:
        if self.aside:
            return (f"{self.path}: its snapshot is sound; {self.aside} bytes at the end of its evidence log that were "
                    f"not records were kept aside in {self.log.name if self.log else '-'}.damaged (the whole records "
                    f"among them were taken: {self.records} record{'' if self.records == 1 else 's'} now)")
        if not self.repaired:
            return f"{self.path}: nothing to repair: its snapshot and its evidence log ({self.log.name if self.log else '-'}, " \
                   f"{self.records} record{'' if self.records == 1 else 's'}) agree"
        got = ", ".join(self.settings) if self.settings else "none (the rule is --rule's)"
        out = (f"{self.path}: rebuilt from its evidence log {self.log.name if self.log else '-'} ({self.records} record{'' if self.records == 1 else 's'}; "
               f"{self.reason}); read back from the old snapshot: {got}")
        if self.kept is not None:
            out += f"; the old snapshot is kept as {self.kept.name}"
        if self.lost:
            out += (f"; WARNING: the old snapshot counted {self.lost} more records than the log holds (the log was cut "
                    "short): restore the log from a backup, then repair again, to get them back")
        return out


def _head(path: Path) -> dict[str, Any]:
    """The top-level fields of a (possibly damaged) snapshot that can still be parsed: the whole
    file, or its longest prefix that ends before a top-level key and parses."""
    import yaml

    try:
        text = path.read_bytes().decode("utf-8", "replace")
    except OSError:
        return {}
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    cuts = [len(text)] + [m.start() for m in _KEY.finditer(text)][::-1]
    for cut in cuts:
        try:
            data = yaml.load(text[:cut], Loader=loader)
        except yaml.YAMLError:
            continue
        if isinstance(data, dict):
            return data
    return {}


def _vocabulary(path: Path, head: dict[str, Any], cls: Any, rule: str | None) -> tuple[Any, list[str]]:
    """An empty KB with as much of the old snapshot's vocabulary as reads back (each field checked)."""
    chk = Checker(path)
    taken: dict[str, Any] = {}
    for key in _VOCABULARY:
        if key in head and not (key == "rule" and rule):
            try:
                read_vocabulary(chk, {**taken, key: head[key]}, cls)
            except KnowledgeBaseError:
                continue
            taken[key] = head[key]
    if rule:
        taken["rule"] = rule
    if "actions" not in taken:
        from .names import ACTION_DESCRIPTIONS, PEPPER_ACTIONS

        taken["actions"] = {a: ACTION_DESCRIPTIONS.get(a, "") for a in PEPPER_ACTIONS}
    kb = read_vocabulary(chk, taken, cls)
    return kb, [k for k in _VOCABULARY if k in taken and k in head and not (k == "rule" and rule)]


def _the_log(path: Path, head: dict[str, Any]) -> Path:
    log = head.get("log")
    if isinstance(log, dict) and isinstance(log.get("file"), str) and log_id(log["file"]):
        found = find_log(path, log["file"])
        if found is not None:
            return found
    from .store import logs_of

    logs = logs_of(path)
    if not logs:
        named = log["file"] if isinstance(log, dict) and isinstance(log.get("file"), str) else f"{path.name}.<id>.log"
        raise KnowledgeBaseError(f"{path}: its evidence log ({named}) is not beside it, so there is nothing to rebuild "
                                 "the KB from: copy that log beside it from where the KB came from, or restore both "
                                 "files from a backup")
    if len(logs) > 1:
        logs.sort(key=lambda p: (p.stat().st_size, p.stat().st_mtime_ns))
    return logs[-1]  # several: a save killed between writing a new log and removing the old: the new holds all


def _keep(path: Path) -> Path | None:
    """Copy what is at `path` to `path.damaged` (or `.damaged.N`, never over another); None if absent."""
    if not path.exists():
        return None
    target = path.with_name(path.name + ".damaged")
    n = 0
    while target.exists():
        n += 1
        target = path.with_name(f"{path.name}.damaged.{n}")
    shutil.copy2(path, target)
    return target


def repair_kb(path: str | Path, cls: Any, *, rule: str | None = None) -> Repair:
    """Rebuild the snapshot at `path` from its evidence log where it is damaged, missing or
    disagrees with the log; a KB that loads and agrees is left as it is (a damaged log tail is
    still kept aside). Holds the KB's lock throughout."""
    from .store import check_consistent, load_kb, save_kb

    path = Path(path)
    out = Repair(path)
    with file_lock(path, error=KnowledgeBaseError):
        old_count = None
        try:
            with warnings.catch_warnings():  # a damaged log tail: this repair's to report
                warnings.simplefilter("ignore", NormbotWarning)
                current = load_kb(path, cls) if path.exists() else None
        except KnowledgeBaseError as exc:
            current, out.reason = None, f"the snapshot did not load: {_short(exc)}"
        if current is not None:
            try:
                check_consistent(current, path, full=True)
                if not rule or current.rule.name == rule:
                    damaged = current.log.damaged
                    save_kb(current, path, lock=False)  # a damaged log tail is kept aside here
                    out.repaired, out.log, out.records = False, current.log.file, len(current)
                    out.aside = damaged
                    return out
                out.reason = f"the rule changes to {rule}"
            except KnowledgeBaseError as exc:
                out.reason = f"the snapshot disagreed with its log: {_short(exc)}"
        elif not path.exists():
            out.reason = "the snapshot was missing"
        head = _head(path) if path.exists() else {}
        if head.get("schema_version") == 1:
            raise KnowledgeBaseError(f"{path}: a schema 1 KB holds its evidence inside the file, so there is no log "
                                     "to rebuild it from: restore it from a backup")
        log = _the_log(path, head)
        if isinstance(head.get("log"), dict) and isinstance(head["log"].get("records"), int):
            old_count = head["log"]["records"]
        kb, out.settings = _vocabulary(path, head, cls, rule)
        if rule is None and "rule" not in out.settings:  # rebuilt under paper's default it would change every norm
            from .rules import DEFAULT_RULE, RULES

            raise KnowledgeBaseError(
                f"{path}: the rule its answers were combined under could not be read back from the "
                f"{'damaged snapshot' if path.exists() else 'snapshot, which is missing'} (it is written only there, "
                f"not in its evidence log {log.name}): nothing was changed; give the rule it had: `normbot kb repair {path} "
                f"--rule RULE`, RULE one of {', '.join(RULES)} (a KB made by `normbot run` or `normbot demo` is "
                f"{DEFAULT_RULE} unless --rule said otherwise; one begun by `normbot kb answer`, paper)")
        kb.log.bind(log, path, 0, 0)
        seen: set[str] = set()
        records = []
        for ev in kb.log.read_new(set_aside=True):  # the whole log; damage at its end kept aside
            if ev.id in seen:
                raise KnowledgeBaseError(f"{log}: evidence id {ev.id} is there twice (the log was edited?): remove one "
                                         "of the two lines, then repair again")
            seen.add(ev.id)
            records.append(ev)
            if ev.action not in kb.read.vocabulary.actions and not is_correction(ev):  # a correction's kind is no action
                kb.add_action(ev.action)
        with kb.corrections.deferred():  # corrections (issue 32): the view rebuilt once all are in
            for i, ev in enumerate(records):
                try:
                    kb.take_in([ev])
                except KnowledgeBaseError as exc:
                    raise KnowledgeBaseError(f"{log}: record {i + 1} (id {ev.id}): {exc}; fix or remove that line, "
                                             "then repair again") from exc
        out.kept = _keep(path)
        save_kb(kb, path, lock=False, adopt=True)  # replaces it atomically
        out.log, out.records = kb.log.file, len(kb)
        if old_count is not None and old_count > len(kb):
            out.lost = old_count - len(kb)
    return out


def _short(exc: Exception) -> str:
    text = str(exc)
    return text if len(text) < 160 else text[:157] + "..."


__all__ = ["Repair", "repair_kb"]
