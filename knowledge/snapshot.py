"""The snapshot's format: a KB's vocabulary and norm view as one YAML document (store.py has the
layout). Its blocks of `|`-separated lines are written and read directly, not through the YAML
emitter (snapshot_view.py reads them into the view, every field checked).
"""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path
from typing import Any

import yaml

from normbot.datafile import read_data
from normbot.errors import KnowledgeBaseFileError

from . import reliability as rel
from .checks import Checker, read_vocabulary
from .evidence import find_log, log_id
from .ds import Interval
from .rows import ANSWER_TEXT, NONE, SEP, escape, to_row
from .reader import KBReader
from .shards import LazyMap, ReadMap
from .snapshot_view import LINES as _LINES, Lines, alike, alike_interval, gc_paused, lazy, restore_lazy, restore_view

#: 3 (round 47): schema 2 with each block's lines grouped by context, the head's `index`,
#: `answered`, `fit` and `estimates.obligation_base`, so that a load reads one context at a time
#: (shards.py). Schema 2 files still load (read whole); their next save writes schema 3.
SCHEMA_VERSION = 3
READS = (2, 3)
KIND = "normbot-kb"
#: Every top-level key of a schema 2 KB file: all are written, all are required (a file cut short
#: at a line end lacks the last ones), and no other is accepted but OPTIONAL_KEYS.
KB_KEYS = ("schema_version", "kind", "rule", "inherit_reliability", "contexts", "is_a", "log", "estimates",
           "unknown", "latest_source", "counts", "actions", "norms", "answers", "folds", "packs", "posterior")
#: Schema 3's further keys, all written, all required: `answered` (each source's answers and, of
#: them, those with a reliability of their own), `pairs` (how many pairs have an answer) and
#: `index` (per block, each context's lines).
KB_KEYS_3 = ("answered", "pairs", "index")
#: Of those, the ones a schema 3 file of an earlier build of round 47 lacks (`pairs` came after
#: schema 3 itself): such a file still loads, read whole (snapshot_view.lazy), which counts them.
LATER_KEYS_3 = ("pairs",)
#: Written only where there is something to write: `is_a_told`, the `is_a` edges as told where a
#: rename that holds moved some (vocabulary.Vocabulary.correct; `is_a` has them as corrected);
#: `fit` (schema 3), the EM's sums under the held estimates (incremental.FitStats.to_dict).
OPTIONAL_KEYS = ("is_a_told", "fit")
BLOCKS = ("norms", "answers", "folds", "packs", "posterior")
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


# -- writing ------------------------------------------------------------------------------------
def _iv(iv: Interval | None) -> str:
    return NONE if iv is None else f"{iv[0]!r},{iv[1]!r}"


def _estimates(est: rel.Estimates | None) -> dict[str, Any] | None:
    if est is None:
        return None
    p = est.prior
    return {"permitted_rate": est.permitted_rate, "obligation_rate": est.obligation_rate,
            "iterations": est.iterations, "permission_norms": est.permission_norms, "log_posterior": est.log_posterior,
            "prior": {"error": p.error, "strength": p.strength, "permitted": list(p.permitted),
                      "obligatory": list(p.obligatory)},
            "sources": {s: [e.error, e.contradicted, e.estimated] for s, e in est.sources.items()}}


def kb_to_dict(read: KBReader) -> dict[str, Any]:
    """The KB's snapshot as plain data (the YAML document), from its read side (`read.read`)."""
    view, tally = read.view, read.view.tally
    names: dict[str, str] = {}

    def n(name: str) -> str:
        out = names.get(name)
        if out is None:
            out = names[name] = escape(name)
        return out

    cache = _LINES.get(view) or Lines()
    fresh = Lines()  # what this save rendered or reused: keys gone from the view leave the cache
    shards = view.shards
    if shards is not None:
        shards.intact()  # a context part read (its reading refused) is not written so
    unread = shards.raw if shards else {}
    # per context, its lines: rendered from the entries read so far, each block's (an unread
    # context's lines are written as they were read: nothing about it changed, a change reads it)
    norms: defaultdict[str, list[str]] = defaultdict(list)
    for key, iv in _read_so_far(view.norms):
        hit = cache.norms.get(key)
        if hit is None or not alike_interval(hit[0], iv):
            c, a, op = key
            hit = (iv, f"{n(c)}{SEP}{n(a)}{SEP}{op}{SEP}{iv[0]!r}{SEP}{iv[1]!r}")
        fresh.norms[key] = hit
        norms[key[0]].append(hit[1])
    answers: defaultdict[str, list[str]] = defaultdict(list)
    for pair, counts in _read_so_far(tally.pairs):
        kinds = tuple(counts.items())
        got = cache.answers.get(pair)
        if got is None or got[0] != kinds:
            c, a = pair
            got = (kinds, [SEP.join((n(c), n(a), op, ANSWER_TEXT[ans], n(src), NONE if own is None else repr(own), str(k)))
                           for (op, ans, src, own), k in kinds])
        fresh.answers[pair] = got
        answers[pair[0]].extend(got[1])
    folds: defaultdict[str, list[str]] = defaultdict(list)
    for (c, a), per in _read_so_far(view.folds):
        folds[c].extend(SEP.join((n(c), n(a), name, _iv(f.get("P")), _iv(f.get("O")))) for name, f in per.items())
    packs = [to_row(ev) for ev in view.packs.values()]
    # a save refits (store.save_kb), so the held estimates fit the counts stored, under any rule:
    # a folding rule's norms do not read them, but its question policy does, and a load that
    # had to fit them afresh cost an EM over every pair at the first question (flat in history)
    est = view.held
    posterior: defaultdict[str, list[str]] = defaultdict(list)
    fit = None
    if est is not None:
        post = est.posterior
        for (c, a, op), p in _read_so_far(post):
            if op == "P":
                o = post.get((c, a, "O"))
                line = cache.posterior.get((c, a))
                if line is None or not (alike(line[0], p) and alike(line[1], o)):
                    line = (p, o, SEP.join((n(c), n(a), repr(p), NONE if o is None else repr(o))))
                fresh.posterior[(c, a)] = line
                posterior[c].append(line[2])
        fit = view.fit_stats()
    _LINES[view] = fresh
    order = {c: i for i, c in enumerate(read.contexts)}
    blocks: dict[str, list[str]] = {"packs": packs}
    index: dict[str, str] = {}
    for key, done in (("norms", norms), ("answers", answers), ("folds", folds), ("posterior", posterior)):
        # grouped by context, in the vocabulary's order, and the head's index says how many lines
        # each has: a load reads them one context at a time (snapshot_view.restore_lazy)
        for c in unread:
            lines = shards.lines(c, key)  # type: ignore[union-attr]
            if lines:
                done[c] = lines
        names = sorted(done, key=lambda c: order.get(c, len(order)))
        blocks[key] = [line for c in names for line in done[c]]
        assert all(c in order for c in names), "a context with lines is in the vocabulary (a load refuses one that is not)"
        index[key] = ",".join(str(len(done[c])) if c in done else "0" for c in read.contexts) if done else ""
    blocks = {k: blocks[k] for k in BLOCKS}
    estimates = _estimates(est)
    if estimates is not None:
        estimates["obligation_base"] = est.obligation_base  # type: ignore[union-attr]
    log = read.log
    assert log.file is not None
    return {
        "schema_version": SCHEMA_VERSION,
        "kind": KIND,
        "rule": read.rule.to_dict(),
        "inherit_reliability": read.inherit_reliability,
        "contexts": read.contexts,
        "is_a": read.hierarchy,
        **({"is_a_told": dict(read.vocabulary.told)} if read.vocabulary.told is not None else {}),
        "log": {"file": log.file.name, "records": len(log), "bytes": log.size},
        "estimates": estimates,
        **({"fit": fit.to_dict()} if fit is not None else {}),
        "answered": {s: [k, tally.fixed.get(s, 0)] for s, k in tally.answers.items()},
        "pairs": tally.answered_pairs,
        "index": index,
        "unknown": dict(tally.unknown),
        "latest_source": tally.latest_source,
        "counts": {k: len(v) for k, v in blocks.items()},  # catches a file cut at a line end
        "actions": {a: read.action_description(a) for a in read.actions},
        **{k: "\n".join(v) + "\n" if v else "" for k, v in blocks.items()},
    }


def _read_so_far(m: Any) -> Any:
    """A map's entries read so far (a snapshot's unread contexts' are not: shards.LazyMap.loaded),
    reading nothing; a plain dict's every entry."""
    return m.loaded() if isinstance(m, (LazyMap, ReadMap)) else m.items()


def _block(key: str, text: str) -> str:
    """A YAML literal block (`key: |`). Its lines are escaped (rows.escape): printable, no leading
    space, no line breaks, so writing it directly is exact and far faster than the emitter."""
    if not text:
        return f"{key}: ''\n"
    return f"{key}: |\n  " + text[:-1].replace("\n", "\n  ") + "\n"


def dumps(data: dict[str, Any]) -> str:
    """Deterministic YAML: key order as built; short lists and maps in flow style."""
    head = {k: v for k, v in data.items() if k not in ("actions", *BLOCKS)}
    text = yaml.dump(head, Dumper=_Dumper, sort_keys=False, default_flow_style=None, allow_unicode=True, width=100)
    text += yaml.dump({"actions": data["actions"]}, Dumper=_Dumper, sort_keys=False, allow_unicode=True)
    return text + "".join(_block(k, data[k]) for k in BLOCKS)


#: The last line a save writes: the SHA-256 of every line above it (`seal`). A file that still
#: ends with its own seal is as a save wrote it, so its norms are the ones its counts gave when
#: written, and a load checks a sample of them (`NormView.check`'s `sample`), not every one; a
#: file edited by hand or by another program since (a YAML comment: other readers ignore it) is
#: checked norm by norm, as every file was before.
SEAL = "# sha256 "


#: The line above the seal: the version of the code that computes the norms
#: (`reliability.INTERVALS`). A snapshot sealed under another version is not "as saved" for this
#: build: its load checks every norm, not a sample, and its first refit recomputes them all.
INTERVALS_LINE = f"# normbot intervals {rel.INTERVALS}\n"


def seal(text: str) -> str:
    """`text` with the intervals' version line and its seal (the SHA-256 of every line above it,
    that one included) as the last two lines."""
    import hashlib

    text += INTERVALS_LINE
    return f"{text}{SEAL}{hashlib.sha256(text.encode('utf-8')).hexdigest()}\n"


def sealed(text: str) -> bool:
    """Whether `text` ends with the seal of everything above it (as `seal` wrote it) under this
    build's intervals' version."""
    return sealed_version(text) == rel.INTERVALS


def sealed_version(text: str) -> int | None:
    """The intervals' version (`reliability.INTERVALS`) of the build that wrote `text`, where it
    ends with the seal of everything above it (as `seal` wrote it, by this build or another);
    None where it does not (edited since, or written before seals)."""
    import hashlib

    # (positions, not slices: each slice of a 5 MB text is a copy)
    if not text.endswith("\n"):
        return None
    cut = text.rfind("\n", 0, len(text) - 1) + 1  # where the last line (the seal's) begins
    if not text.startswith(SEAL, cut):
        return None
    if text[cut + len(SEAL):-1] != hashlib.sha256(text[:cut].encode("utf-8")).hexdigest():
        return None
    line = text[text.rfind("\n", 0, cut - 1) + 1:cut - 1]
    head = INTERVALS_LINE[:INTERVALS_LINE.rindex(" ") + 1]  # "# normbot intervals "
    number = line[len(head):]
    return int(number) if line.startswith(head) and number.isdigit() else None


_NOT_INDENTED = re.compile(r"\n(?! )")  # a line end whose next line is not a block's (indented) line


def read_sealed(path: Path, text: str) -> dict[str, Any] | None:
    """A snapshot as a save wrote it (its seal holds: `dumps`' layout, byte for byte) as
    `kb_from_dict` reads it: the head through the YAML reader, each block (`_block`) split
    into its lines directly (a block is most of a large file, and a YAML parser scans all of
    it: 0.06 s of 5 MB). None where the text is not in that layout (the caller parses it all)."""
    at = text.find("\nnorms: ")
    if at < 0:
        return None
    data = read_data(path, "knowledge base", KnowledgeBaseFileError, text=text[:at + 1])
    if not isinstance(data, dict) or any(k in data for k in BLOCKS):
        return None
    p = at + 1
    for key in BLOCKS:
        empty, literal = f"{key}: ''\n", f"{key}: |\n  "
        if text.startswith(empty, p):
            data[key] = []
            p += len(empty)
        elif text.startswith(literal, p):
            p += len(literal)
            end = _NOT_INDENTED.search(text, p)
            if end is None:
                return None
            data[key] = text[p:end.start()].split("\n  ")
            p = end.start() + 1
        else:
            return None
    return data if text.startswith(INTERVALS_LINE[:len("# normbot intervals ")], p) else None


def kb_from_dict(data: Any, path: str | Path, cls: Any, *, keep_lines: bool = False) -> Any:
    """Rebuild a KB (an instance of `cls`) from its snapshot, validating every field: every key
    of KB_KEYS present, no other. Its log is bound, not read. `keep_lines`: the snapshot is as a
    save wrote it (its seal holds), so its lines are the ones a save of the view renders, and the
    next save copies those whose value is unchanged (snapshot_view.Lines), as after a save."""
    path = Path(path)
    chk = Checker(path)
    data = chk.schema(data, KIND, READS)
    required = KB_KEYS + (tuple(k for k in KB_KEYS_3 if k not in LATER_KEYS_3) if data["schema_version"] >= 3 else ())
    optional = OPTIONAL_KEYS + LATER_KEYS_3 if data["schema_version"] >= 3 else ("is_a_told",)
    missing = [k for k in required if k not in data]
    if missing:
        raise chk.fail("top level", f"missing {', '.join(missing)}: the file is cut short or was not written by "
                       "normbot; restore it from a copy")
    unknown = [str(k) for k in data if k not in required and k not in optional]
    if unknown:
        raise chk.fail("top level", f"unknown key(s) {', '.join(unknown)}; a KB file has only {', '.join(required)}")
    kb = read_vocabulary(chk, data, cls)
    counts = data["counts"]
    if not isinstance(counts, dict) or set(counts) != set(BLOCKS):
        raise chk.fail("counts", f"expected a mapping of {', '.join(BLOCKS)} to line counts, got {counts!r}")
    blocks = {}
    for key in BLOCKS:
        text = data[key] or ""
        if isinstance(text, list):  # split already (read_sealed)
            lines = text
        elif not isinstance(text, str):
            raise chk.fail(key, f"expected a block of '{SEP}'-separated lines, got {type(text).__name__}")
        else:
            lines = text.splitlines()
        if counts[key] != len(lines):
            raise chk.fail(key, f"holds {len(lines)} lines but the file says {counts[key]}: the file was "
                           "truncated or edited; restore it from a copy")
        blocks[key] = lines
    read = kb.read
    with gc_paused():
        lines = (restore_lazy if keep_lines and data["schema_version"] >= 3 and lazy(data) else restore_view)(
            chk, read, data, blocks)
    if keep_lines:
        _LINES[read.view] = lines
    log = data["log"]
    if not (isinstance(log, dict) and set(log) == {"file", "records", "bytes"} and isinstance(log["file"], str)
            and all(isinstance(log[k], int) and not isinstance(log[k], bool) and log[k] >= 0 for k in ("records", "bytes"))
            and log_id(log["file"]) is not None):
        raise chk.fail("log", f"expected {{file: {path.name}.<id>.log, records: N, bytes: B}}, got {log!r}")
    file = find_log(path, log["file"])
    if file is None:
        lid = log_id(log["file"])
        raise chk.fail("log", f"its evidence log {log['file']} is not beside it (a KB is two files): copy that log "
                       f"here as {path.name}.{lid}.log from where {path.name} came from, or restore both from a backup")
    if not _at_line_end(file, log["bytes"]):
        raise chk.fail("log", f"its evidence log {file} does not end a line where the snapshot's mark is "
                       f"({log['bytes']} bytes): the log was edited or cut short, or is another KB's; "
                       f"`normbot kb repair {path}` rebuilds the snapshot from what the log holds")
    read.log.bind(file, path, log["bytes"], log["records"])
    return kb


def _at_line_end(file: Path, offset: int) -> bool:
    """Whether `file` has a line end just before byte `offset` (or `offset` is 0): a cheap check
    at load that the log is the one the snapshot took in, not shortened or edited."""
    if offset == 0:
        return True
    with open(file, "rb") as fh:
        fh.seek(offset - 1)
        return fh.read(1) == b"\n"




__all__ = ["BLOCKS", "INTERVALS_LINE", "KB_KEYS", "KIND", "SCHEMA_VERSION", "SEAL", "dumps", "kb_from_dict", "kb_to_dict", "read_sealed", "restore_view",
           "seal", "sealed", "sealed_version"]
