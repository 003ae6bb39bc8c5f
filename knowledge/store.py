"""YAML persistence of a `NormKB`, and norm packs.

File layout (schema_version 1)::

    schema_version: 1
    kind: normbot-kb
    rule: {name: paper, weight: 0.5}
    inherit_reliability: 0.8
    actions: {talkLoudly: speak at a higher volume, ...}
    contexts: [library, kitchen, reading_room]
    is_a: {reading_room: library}
    counts: {norms: 1, evidence: 1}
    norms: |                  # the intervals the evidence gives: context|action|operator|bel|pl
      library|talkQuietly|P|0.0|0.5
    evidence: |               # every answer in the order received (fields in knowledge/rows.py)
      ev-1|library|talkQuietly|P|no|human|library-1|2026-01-01T00:00:00+00:00|-

The norms and the evidence are `|`-separated text blocks: a KB of 300,000 answers then loads
and saves in about a second, where one YAML scalar per field takes a minute. Loading validates
every field; `NormKB.verify` (the `kb validate` command) also recomputes every norm from the
evidence. Only `yaml.safe_load` / `safe_dump` semantics are used (the C implementations when
present). Saving is atomic and locked; a failed load or save never touches the file on disk.
A KB remembers the state of the file it was loaded from (or saved to, or `track`ed); if another
writer changed that file since, the save first takes in its evidence (`NormKB.absorb`, each id
once), or is refused when the two cannot be merged: it never overwrites another writer's answers.

This module does not import `kb` (the KB's class comes in as an argument), so the imports run
one way: kb -> store.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import yaml

from normbot.errors import KnowledgeBaseError, SchemaVersionError
from normbot.fileio import atomic_write, file_lock, read_yaml, remove_stale_temps

from . import journal

from .deontic import OPERATORS, PRIMARY
from .ds import Interval
from .rows import ANSWERS, FIELDS, NONE, SEP, Evidence, escape, parse_unit, unescape

if TYPE_CHECKING:  # for the annotations only: at run time the class is passed in
    from .kb import NormKB

SCHEMA_VERSION = 1
KIND = "normbot-kb"
PACK_KIND = "normbot-norm-pack"
NORM_FIELDS = ("context", "action", "operator", "bel", "pl")
#: Every top-level key of a KB file: all are written, all are required (a file cut short at a line
#: end lacks the last ones), and no other is accepted.
KB_KEYS = ("schema_version", "kind", "rule", "inherit_reliability", "actions", "contexts", "is_a", "counts",
           "norms", "evidence")

_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


# -- writing ------------------------------------------------------------------------------------
def kb_to_dict(kb: NormKB) -> dict[str, Any]:
    """The KB as plain data (the YAML document)."""
    names = {n: escape(n) for n in (*kb._contexts, *kb._actions)}
    norms = [f"{names[c]}{SEP}{names[a]}{SEP}{op}{SEP}{iv[0]!r}{SEP}{iv[1]!r}" for (c, a, op), iv in kb._norms.items()]
    data: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "kind": KIND,
        "rule": kb.rule.to_dict(),
        "inherit_reliability": kb.inherit_reliability,
        "actions": {a: kb.action_description(a) for a in kb.actions},
        "contexts": kb.contexts,
        "is_a": dict(kb._parents),
        "counts": {"norms": len(norms), "evidence": len(kb._rows)},  # catches a file cut at a line end
        "norms": "".join(line + "\n" for line in norms),
        "evidence": "".join(r + "\n" for r in kb._rows.values()),
    }
    return data


def _block(key: str, text: str) -> str:
    """A YAML literal block (`key: |`). Its lines are escaped (rows.escape): printable, no leading
    space, no line breaks, so writing it directly is exact and far faster than the emitter."""
    if not text:
        return f"{key}: ''\n"
    return f"{key}: |\n  " + text[:-1].replace("\n", "\n  ") + "\n"


def dumps(data: dict[str, Any]) -> str:
    """Deterministic YAML: key order as built; short lists and maps in flow style."""
    head = {k: v for k, v in data.items() if k not in ("actions", "norms", "evidence")}
    text = yaml.dump(head, Dumper=_Dumper, sort_keys=False, default_flow_style=None, allow_unicode=True, width=100)
    text += yaml.dump({"actions": data["actions"]}, Dumper=_Dumper, sort_keys=False, allow_unicode=True)
    return text + _block("norms", data["norms"]) + _block("evidence", data["evidence"])


def _stamp(path: Path) -> tuple[int, ...] | None:
    """What identifies one version of a file: inode, size, mtime, ctime (None: no file)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def track(kb: "NormKB", path: str | Path) -> None:
    """Remember `path` as it is now (or that it is absent): a later `save_kb(kb, path)` takes in
    whatever another writer puts there meanwhile instead of overwriting it."""
    kb._on_disk[os.path.abspath(path)] = _stamp(Path(path))


def save_kb(kb: "NormKB", path: str | Path, *, lock: bool = True) -> int:
    """Save atomically (temp file beside, fsync, os.replace), holding the file's lock.

    If `kb` was loaded from (or saved to, or tracked at) `path` and the file changed since,
    its evidence is merged into `kb` first (each evidence id once); a file that cannot be read
    or merged is left as it is and the save is refused. Returns how many evidence records came
    in that way (0 as a rule). Temporary files that a killed save left beside `path` are removed
    (every writer of a KB holds its lock, so none of them is in use)."""
    path = Path(path)
    key = os.path.abspath(path)
    added = 0
    with file_lock(path, error=KnowledgeBaseError) if lock else contextlib.nullcontext():
        if key in kb._on_disk and _stamp(path) != kb._on_disk[key] and path.exists():
            added = _take_in(kb, path)
        # the journal is on-disk state too: answers another process appended since this KB was
        # read (a session writing ahead) go into the snapshot before the journal is removed
        added += replay_journal(kb, path)
        kb.refit()  # the file holds the norms its evidence gives (what a load and `kb validate` recompute)
        text = dumps(kb_to_dict(kb))
        remove_stale_temps(path)
        with atomic_write(path, "w", error=KnowledgeBaseError) as fh:
            fh.write(text)
        journal.reset(path)  # compacted: the snapshot holds the journal's records now
        kb._on_disk[key] = _stamp(path)
    return added


def _take_in(kb: "NormKB", path: Path) -> int:
    """Merge into `kb` the evidence another writer saved to `path` since `kb` last saw it."""
    try:
        return kb.absorb(load_kb(path, type(kb)))
    except KnowledgeBaseError as exc:
        raise KnowledgeBaseError(f"{path}: changed on disk since it was loaded, and cannot be merged ({exc}); "
                                 "not saved, so nothing there was overwritten: stop the other writer, "
                                 "fix or move that file, then save again") from exc


# -- reading ------------------------------------------------------------------------------------
class _Checker:
    """Builds clear 'file: entry: field: problem' messages."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, where: str, problem: str) -> KnowledgeBaseError:
        return KnowledgeBaseError(f"{self.path}: {where}: {problem}")

    def prob(self, value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(where, f"expected a finite number, got {value!r}")
        if not 0.0 <= value <= 1.0:
            raise self.fail(where, f"must be in [0, 1], got {value!r}")
        return float(value)

    def interval(self, value: Any, where: str) -> Interval:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(where, f"expected an interval [bel, pl], got {value!r}")
        bel, pl = self.prob(value[0], where + " bel"), self.prob(value[1], where + " pl")
        if bel > pl:
            raise self.fail(where, f"interval needs bel <= pl, got [{bel}, {pl}]")
        return Interval(bel, pl)

    def text(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(where, f"expected a non-empty string, got {value!r}")
        return value

    def operator(self, value: Any, where: str) -> str:
        if value not in OPERATORS:
            raise self.fail(where, f"unknown operator {value!r}; use P, O or F")
        return value

    def schema(self, data: Any, kind: str) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail("top level", "expected a mapping with schema_version, got "
                            f"{type(data).__name__} (empty or truncated file?)")
        version = data.get("schema_version")
        if version != SCHEMA_VERSION:
            raise SchemaVersionError(f"{self.path}: schema_version is {version!r}, this normbot reads "
                                     f"{SCHEMA_VERSION}; upgrade normbot or convert the file")
        if data.get("kind", kind) != kind:
            raise self.fail("kind", f"expected {kind!r}, got {data.get('kind')!r}")
        return data


def kb_from_dict(data: Any, path: str | Path, cls: "type[NormKB]") -> "NormKB":
    """Rebuild a KB (an instance of `cls`) from its plain-data form, validating every field:
    every key of KB_KEYS present, no other."""
    chk = _Checker(Path(path))
    data = chk.schema(data, KIND)
    missing = [k for k in KB_KEYS if k not in data]
    if missing:
        raise chk.fail("top level", f"missing {', '.join(missing)}: the file is cut short or was not written by "
                       "normbot; restore it from a copy")
    unknown = [str(k) for k in data if k not in KB_KEYS]
    if unknown:
        raise chk.fail("top level", f"unknown key(s) {', '.join(unknown)}; a KB file has only "
                       f"{', '.join(KB_KEYS)}")
    reliability = chk.prob(data.get("inherit_reliability", 0.8), "inherit_reliability")
    try:
        kb = cls(data.get("rule", "paper"), actions=[], inherit_reliability=reliability)
    except KnowledgeBaseError as exc:
        raise chk.fail("rule", str(exc)) from exc
    actions = data.get("actions") or {}
    if not isinstance(actions, dict):
        raise chk.fail("actions", "expected a mapping action -> description")
    for name, desc in actions.items():
        kb.add_action(chk.text(name, f"actions[{name!r}]"), desc if isinstance(desc, str) else "")
    contexts = data.get("contexts") or []
    if not isinstance(contexts, list):
        raise chk.fail("contexts", "expected a list of context names")
    for i, name in enumerate(contexts):
        kb.add_context(chk.text(name, f"contexts[{i}]"))
    is_a = data.get("is_a") or {}
    if not isinstance(is_a, dict):
        raise chk.fail("is_a", "expected a mapping child -> parent context")
    for child, parent in is_a.items():
        try:
            kb.set_parent(chk.text(child, "is_a"), chk.text(parent, f"is_a.{child}"))
        except KnowledgeBaseError as exc:
            raise chk.fail(f"is_a.{child}", str(exc)) from exc
    counts = data.get("counts") or {}
    if not isinstance(counts, dict) or set(counts) != {"norms", "evidence"}:
        raise chk.fail("counts", f"expected a mapping {{norms: N, evidence: M}}, got {counts!r}")
    for key, read in (("norms", _read_norms), ("evidence", _read_evidence)):
        text = data.get(key) or ""
        if not isinstance(text, str):
            raise chk.fail(key, f"expected a block of '{SEP}'-separated lines, got {type(text).__name__}")
        lines = text.splitlines()
        if key in counts and counts[key] != len(lines):
            raise chk.fail(key, f"holds {len(lines)} lines but the file says {counts[key]}: the file was "
                           "truncated or edited; restore it from a copy")
        read(chk, kb, lines)
    return kb


def _read_norms(chk: _Checker, kb: NormKB, lines: list[str]) -> None:
    norms, contexts, actions, make = kb._norms, kb._contexts, kb._actions, Interval
    for i, line in enumerate(lines):
        fields = line.split(SEP)
        if len(fields) != 5 or "%" in line:
            _norm_problem(chk, kb, i, line)
            fields = [unescape(f) for f in fields]
        c, a, op, bel, pl = fields
        if c not in contexts or a not in actions or op not in PRIMARY:
            _norm_problem(chk, kb, i, line)
        try:
            norms[(c, a, op)] = make(bel, pl)
        except ValueError as exc:
            _norm_problem(chk, kb, i, line)  # names the field when one of the numbers is the problem
            raise chk.fail(f"norms line {i + 1}", str(exc)) from None


def _norm_problem(chk: _Checker, kb: NormKB, i: int, line: str) -> None:
    where = f"norms line {i + 1}"
    fields = line.split(SEP)
    if len(fields) != len(NORM_FIELDS):
        raise chk.fail(where, f"expected {len(NORM_FIELDS)} '{SEP}'-separated fields {'|'.join(NORM_FIELDS)}, "
                       f"got {len(fields)}: {line!r} (truncated file?)")
    c, a, op, bel, pl = fields
    c, a = unescape(c), unescape(a)
    if c not in kb._contexts:
        raise chk.fail(f"{where} field 'context'", f"context {c!r} is not in the contexts list")
    if a not in kb._actions:
        raise chk.fail(f"{where} field 'action'", f"unknown action {a!r}")
    if op not in PRIMARY:
        raise chk.fail(f"{where} field 'operator'", f"expected P or O (F is read from P), got {op!r}")
    for name, value in (("bel", bel), ("pl", pl)):
        try:
            parse_unit(value)
        except ValueError as exc:
            raise chk.fail(f"{where} field {name!r}", str(exc)) from None


def _read_evidence(chk: _Checker, kb: NormKB, lines: list[str]) -> None:
    """Validate each line and keep it; the intervals come from the norms block (see verify)."""
    actions, contexts, store, answers = kb._actions, kb._contexts, kb._rows, ANSWERS
    for i, line in enumerate(lines):
        fields = line.split(SEP)
        if len(fields) == 9 and "%" not in line:
            eid, context, action, op, answer, source, _location, time, reliability = fields
            if (action in actions and context in contexts and op in OPERATORS and answer in answers
                    and reliability == NONE and eid and source and time and eid not in store):
                store[eid] = line
                continue
        _row_problem(chk, kb, i, line)  # escapes, a given interval, a reliability, or a real problem
        store[unescape(fields[0])] = line
    kb._by_pair = None  # rebuilt on first use


def _row_problem(chk: _Checker, kb: NormKB, i: int, line: str) -> None:
    """Raise the exact problem of an evidence line that failed the fast check (or return if none)."""
    fields = line.split(SEP)
    if len(fields) != len(FIELDS):
        raise chk.fail(f"evidence line {i + 1}", f"expected {len(FIELDS)} '{SEP}'-separated fields "
                       f"{'|'.join(FIELDS)}, got {len(fields)}: {line!r} (truncated file?)")
    eid, context, action, op, answer, source, location, time, reliability = fields
    where = f"evidence line {i + 1} (id {unescape(eid)})"
    context, action = unescape(context), unescape(action)
    for name, value in (("id", eid), ("source", source), ("time", time)):
        if not value.strip():
            raise chk.fail(f"{where} field {name!r}", "must not be empty")
    if unescape(eid) in kb._rows:
        raise chk.fail(where, "duplicate evidence id")
    if context not in kb._contexts:
        raise chk.fail(f"{where} field 'context'", f"context {context!r} is not in the contexts list")
    if action not in kb._actions:
        raise chk.fail(f"{where} field 'action'", f"unknown action {action!r}")
    chk.operator(op, f"{where} field 'operator'")
    if answer not in ANSWERS:
        try:
            bel, pl = (parse_unit(x) for x in answer.split(","))
        except ValueError:
            raise chk.fail(f"{where} field 'answer'", f"expected yes, no, unknown or 'bel,pl', got {answer!r}") from None
        chk.interval([bel, pl], f"{where} field 'answer'")
    if reliability != NONE:
        try:
            parse_unit(reliability)
        except ValueError as exc:
            raise chk.fail(f"{where} field 'reliability'", str(exc)) from None


def load_kb(path: str | Path, cls: "type[NormKB]") -> "NormKB":
    """The KB in `path` (an instance of `cls`, every field checked), tracked for `save_kb`."""
    path = Path(path)
    before = _stamp(path)
    kb = kb_from_dict(read_yaml(path, "knowledge base", KnowledgeBaseError), path, cls)
    kb._on_disk[os.path.abspath(path)] = before  # as read (a change meanwhile is merged at save)
    replay_journal(kb, path)
    return kb


def replay_journal(kb: "NormKB", path: str | Path) -> int:
    """Add the records of `path`'s journal (journal.py) that `kb` lacks; returns how many. A KB
    whose snapshot was never written (a first session killed early) is its journal alone."""
    added = 0
    for i, ev in enumerate(journal.read(path)):
        try:
            added += kb.add_evidence(ev, journal=False)
        except KnowledgeBaseError as exc:
            raise KnowledgeBaseError(f"{journal.journal_path(path)}: line {i + 1}: {exc}") from exc
    if added:
        kb.refit()
    return added


def check_consistent(kb: "NormKB", path: str | Path) -> None:
    """Raise KnowledgeBaseError unless every stored norm is what its evidence gives (`verify`)."""
    problems = kb.verify()
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise KnowledgeBaseError(f"{path}: {problems[0]}{more}; the evidence is the source of truth: "
                                 "`normbot kb merge KB KB -o OUT` rewrites the norms from it")


@contextlib.contextmanager
def edit_kb(path: str | Path, cls: "type[NormKB]", *, create: bool = True, rule: str = "paper") -> Iterator["NormKB"]:
    """Load (or create), yield and save a KB, holding its lock throughout: safe for concurrent
    writers. A KB that `kb validate` would reject (norms its evidence does not give) is refused,
    not appended to."""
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


# -- norm packs ---------------------------------------------------------------------------------
def read_pack(path: str | Path) -> list[Evidence]:
    """A norm pack's entries as given-norm evidence (ids are stable: loading twice adds nothing).

    Pack layout::

        schema_version: 1
        kind: normbot-norm-pack
        name: quiet-places
        source: "house rules of the city library"
        reliability: 0.9            # optional, discounts every entry
        norms:
        - {context: library, action: talkLoudly, operator: F, value: true}
        - {context: library, action: walk, operator: P, interval: [0.6, 1.0]}
    """
    path = Path(path)
    chk = _Checker(path)
    data = chk.schema(read_yaml(path, "norm pack", KnowledgeBaseError), PACK_KIND)
    name = chk.text(data.get("name"), "name")
    source = chk.text(data.get("source", f"pack:{name}"), "source")
    reliability = data.get("reliability")
    reliability = None if reliability is None else chk.prob(reliability, "reliability")
    time = str(data.get("time", "1970-01-01T00:00:00+00:00"))
    out = []
    entries = data.get("norms") or []
    if not isinstance(entries, list):
        raise chk.fail("norms", "expected a list of {context, action, operator, value | interval}")
    for i, entry in enumerate(entries):
        where = f"norms[{i}]"
        if not isinstance(entry, dict):
            raise chk.fail(where, f"expected a mapping, got {entry!r}")
        context = chk.text(entry.get("context"), f"{where} field 'context'")
        action = chk.text(entry.get("action"), f"{where} field 'action'")
        op = chk.operator(entry.get("operator"), f"{where} field 'operator'")
        if "interval" in entry:
            given = chk.interval(entry["interval"], f"{where} field 'interval'")
        elif isinstance(entry.get("value"), bool):
            given = Interval(1.0, 1.0) if entry["value"] else Interval(0.0, 0.0)
        else:
            raise chk.fail(where, "needs 'value: true|false' or 'interval: [bel, pl]'")
        out.append(Evidence(f"pack:{name}:{context}:{action}:{op}", context, action, op, None, source, None,
                            time, reliability, given))
    return out
