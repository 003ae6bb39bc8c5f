"""The snapshot's format: a KB's vocabulary and norm view as one YAML document (store.py has the
layout). Its blocks of `|`-separated lines are written and read directly, not through the YAML
emitter: a snapshot of 30,000 pairs then loads in well under a second.
"""

from __future__ import annotations

import gc
import math
import weakref
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import yaml

from normbot.errors import KnowledgeBaseError

from . import reliability as rel
from .checks import Checker, read_vocabulary
from .evidence import find_log, log_id
from .deontic import OPERATORS, PRIMARY
from .ds import Interval
from .rows import ANSWER_TEXT, ANSWERS, NONE, SEP, escape, from_row, parse_unit, to_row, unescape
from .reader import KBReader
from .tally import Tally
from .view import FOLDS

SCHEMA_VERSION = 2
KIND = "normbot-kb"
#: Every top-level key of a schema 2 KB file: all are written, all are required (a file cut short
#: at a line end lacks the last ones), and no other is accepted.
KB_KEYS = ("schema_version", "kind", "rule", "inherit_reliability", "contexts", "is_a", "log", "estimates",
           "unknown", "latest_source", "counts", "actions", "norms", "answers", "folds", "packs", "posterior")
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


class _Lines:
    """One view's snapshot lines as its last save rendered them (or a load read them from a file
    as a save wrote it), per key with the value they were rendered from: a norm's interval, a
    pair's posteriors, a pair's answer counts. A save copies a line whose value is the same, and
    renders the others: after a place, that place's pairs (a full refit: every norm and
    posterior, whose values move). Rendering every float of 30,000 pairs again was most of a
    save's cost (docs/BENCHMARKS.md, round 41)."""

    def __init__(self) -> None:
        self.norms: dict[tuple, tuple[Any, str]] = {}
        self.answers: dict[tuple, tuple[tuple, list[str]]] = {}
        self.posterior: dict[tuple, tuple[Any, Any, str]] = {}


_LINES: "weakref.WeakKeyDictionary[Any, _Lines]" = weakref.WeakKeyDictionary()


def _alike(x: float | None, y: float | None) -> bool:
    """Whether two numbers (or None) are written alike by `repr`: the same value, and a zero of
    the same sign (0.0 == -0.0, but they are written apart)."""
    if x is y:
        return True
    if x is None or y is None or x != y:
        return False
    return x != 0.0 or math.copysign(1.0, x) == math.copysign(1.0, y)


def _alike_interval(x: Interval, y: Interval) -> bool:
    """`_alike` of both bounds (the common case: the very object, or both bounds non-zero)."""
    return x is y or (_alike(x[0], y[0]) and _alike(x[1], y[1]))


def kb_to_dict(read: KBReader) -> dict[str, Any]:
    """The KB's snapshot as plain data (the YAML document), from its read side (`read.read`)."""
    view, tally = read.view, read.view.tally
    names: dict[str, str] = {}

    def n(name: str) -> str:
        out = names.get(name)
        if out is None:
            out = names[name] = escape(name)
        return out

    cache = _LINES.get(view)
    if cache is None:
        cache = _LINES[view] = _Lines()
    fresh = _Lines()  # what this save rendered or reused: keys gone from the view leave the cache
    norms = []
    for key, iv in view.norms.items():
        hit = cache.norms.get(key)
        if hit is None or not _alike_interval(hit[0], iv):
            c, a, op = key
            hit = (iv, f"{n(c)}{SEP}{n(a)}{SEP}{op}{SEP}{iv[0]!r}{SEP}{iv[1]!r}")
        fresh.norms[key] = hit
        norms.append(hit[1])
    answers = []
    for pair, counts in tally.pairs.items():
        kinds = tuple(counts.items())
        got = cache.answers.get(pair)
        if got is None or got[0] != kinds:
            c, a = pair
            got = (kinds, [SEP.join((n(c), n(a), op, ANSWER_TEXT[ans], n(src), NONE if own is None else repr(own), str(k)))
                           for (op, ans, src, own), k in kinds])
        fresh.answers[pair] = got
        answers.extend(got[1])
    folds = [SEP.join((n(c), n(a), name, _iv(f.get("P")), _iv(f.get("O"))))
             for (c, a), per in view.folds.items() for name, f in per.items()]
    packs = [to_row(ev) for ev in view.packs.values()]
    # a refitting rule's save refits, so its estimates fit the counts stored; a folding rule's are
    # a report, not stored (a snapshot is a function of the evidence: a merge of a KB with itself
    # is the same file), and fitted once on the first reading after a load
    est = view.held if read.rule.refits else None
    posterior = []
    if est is not None:
        for (c, a, op), p in est.posterior.items():
            if op == "P":
                o = est.posterior.get((c, a, "O"))
                line = cache.posterior.get((c, a))
                if line is None or not (_alike(line[0], p) and _alike(line[1], o)):
                    line = (p, o, SEP.join((n(c), n(a), repr(p), NONE if o is None else repr(o))))
                fresh.posterior[(c, a)] = line
                posterior.append(line[2])
    _LINES[view] = fresh
    log = read.log
    assert log.file is not None
    blocks = {"norms": norms, "answers": answers, "folds": folds, "packs": packs, "posterior": posterior}
    return {
        "schema_version": SCHEMA_VERSION,
        "kind": KIND,
        "rule": read.rule.to_dict(),
        "inherit_reliability": read.inherit_reliability,
        "contexts": read.contexts,
        "is_a": read.hierarchy,
        "log": {"file": log.file.name, "records": len(log), "bytes": log.size},
        "estimates": _estimates(est),
        "unknown": dict(tally.unknown),
        "latest_source": tally.latest_source,
        "counts": {k: len(v) for k, v in blocks.items()},  # catches a file cut at a line end
        "actions": {a: read.action_description(a) for a in read.actions},
        **{k: "\n".join(v) + "\n" if v else "" for k, v in blocks.items()},
    }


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


def seal(text: str) -> str:
    """`text` with its seal as the last line."""
    import hashlib

    return f"{text}{SEAL}{hashlib.sha256(text.encode('utf-8')).hexdigest()}\n"


def sealed(text: str) -> bool:
    """Whether `text` ends with the seal of everything above it (as `seal` wrote it)."""
    import hashlib

    body, sep, last = text[:-1].rpartition("\n")
    if not text.endswith("\n") or not last.startswith(SEAL):
        return False
    body += sep
    return last[len(SEAL):] == hashlib.sha256(body.encode("utf-8")).hexdigest()


def kb_from_dict(data: Any, path: str | Path, cls: Any, *, keep_lines: bool = False) -> Any:
    """Rebuild a KB (an instance of `cls`) from its snapshot, validating every field: every key
    of KB_KEYS present, no other. Its log is bound, not read. `keep_lines`: the snapshot is as a
    save wrote it (its seal holds), so its lines are the ones a save of the view renders, and the
    next save copies those whose value is unchanged (`_Lines`), as after a save."""
    path = Path(path)
    chk = Checker(path)
    data = chk.schema(data, KIND, (SCHEMA_VERSION,))
    missing = [k for k in KB_KEYS if k not in data]
    if missing:
        raise chk.fail("top level", f"missing {', '.join(missing)}: the file is cut short or was not written by "
                       "normbot; restore it from a copy")
    unknown = [str(k) for k in data if k not in KB_KEYS]
    if unknown:
        raise chk.fail("top level", f"unknown key(s) {', '.join(unknown)}; a KB file has only {', '.join(KB_KEYS)}")
    kb = read_vocabulary(chk, data, cls)
    counts = data["counts"]
    if not isinstance(counts, dict) or set(counts) != set(BLOCKS):
        raise chk.fail("counts", f"expected a mapping of {', '.join(BLOCKS)} to line counts, got {counts!r}")
    blocks = {}
    for key in BLOCKS:
        text = data[key] or ""
        if not isinstance(text, str):
            raise chk.fail(key, f"expected a block of '{SEP}'-separated lines, got {type(text).__name__}")
        lines = text.splitlines()
        if counts[key] != len(lines):
            raise chk.fail(key, f"holds {len(lines)} lines but the file says {counts[key]}: the file was "
                           "truncated or edited; restore it from a copy")
        blocks[key] = lines
    read = kb.read
    with _gc_paused():
        lines = restore_view(chk, read, data, blocks)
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


@contextmanager
def _gc_paused() -> Iterator[None]:
    """The cyclic garbage collector off while a snapshot's lines become the view (and back on as
    it was): the view's counts and intervals are hundreds of thousands of new containers with no
    cycle among them, and each collection while they are made went through all that were made
    before (a third of a load of 30,000 pairs)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _at_line_end(file: Path, offset: int) -> bool:
    """Whether `file` has a line end just before byte `offset` (or `offset` is 0): a cheap check
    at load that the log is the one the snapshot took in, not shortened or edited."""
    if offset == 0:
        return True
    with open(file, "rb") as fh:
        fh.seek(offset - 1)
        return fh.read(1) == b"\n"




def _name(chk: Checker, text: str, known: Any, where: str, what: str) -> str:
    name = unescape(text) if "%" in text else text
    if name not in known:
        raise chk.fail(where, f"{what} {name!r} is not in the {what}s list" if what == "context" else f"unknown {what} {name!r}")
    return name


def _rows(chk: Checker, blocks: dict[str, list[str]], block: str, layout: str, contexts: Any,
          actions: Any) -> Iterator[list[Any]]:
    """Each line of a block as [its line number, context, action, the other fields], its field
    count, context and action checked (each name once: a context has many lines). The line's
    place in the file ("norms line 7") is written only for an error."""
    n = layout.count(SEP) + 1
    names: dict[tuple[str, bool], str] = {}
    for i, line in enumerate(blocks[block]):
        fields = line.split(SEP)
        if len(fields) != n:
            _fields(chk, line, n, f"{block} line {i + 1}", layout)  # raises
        c, a = fields[0], fields[1]
        cc, aa = names.get((c, True)), names.get((a, False))
        if cc is None:
            cc = names[(c, True)] = _name(chk, c, contexts, f"{block} line {i + 1} field 'context'", "context")
        if aa is None:
            aa = names[(a, False)] = _name(chk, a, actions, f"{block} line {i + 1} field 'action'", "action")
        fields[0], fields[1] = cc, aa
        fields.insert(0, i + 1)
        yield fields


def _num(chk: Checker, text: str, block: str, line: int, field: str) -> float:
    """A field's number in [0, 1] (`_unit`, its error message written only for an error)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if 0.0 <= value <= 1.0:  # NaN and the infinities fail it, as parse_unit's finite check
        return value
    return _unit(chk, text, f"{block} line {line} field '{field}'")  # raises


def _unit(chk: Checker, text: str, where: str) -> float:
    try:
        return parse_unit(text)
    except ValueError as exc:
        raise chk.fail(where, str(exc)) from None


def _interval(chk: Checker, text: str, where: str) -> Interval | None:
    if text == NONE:
        return None
    try:
        bel, pl = text.split(",")
        return Interval(parse_unit(bel), parse_unit(pl))
    except ValueError as exc:
        raise chk.fail(where, f"expected 'bel,pl' with 0 <= bel <= pl <= 1 or '-', got {text!r} ({exc})") from None


def _fields(chk: Checker, line: str, n: int, where: str, layout: str) -> list[str]:
    fields = line.split(SEP)
    if len(fields) != n:
        raise chk.fail(where, f"expected {n} '{SEP}'-separated fields {layout}, got {len(fields)}: {line!r} "
                       "(truncated file?)")
    return fields


def restore_view(chk: Checker, read: KBReader, data: dict[str, Any], blocks: dict[str, list[str]]) -> _Lines:
    """Fill a new KB's norm view (`read.view`) from the snapshot's blocks, every field checked;
    returns the lines read, each with the value it gave (`_Lines`: a save's, where the file is as
    a save wrote it)."""
    view, tally = read.view, read.view.tally
    lines = _Lines()
    contexts, actions = set(read.contexts), set(read.actions)
    trusted = Interval.trusted
    for no, c, a, op, bel, pl in _rows(chk, blocks, "norms", "context|action|operator|bel|pl", contexts, actions):
        if op not in PRIMARY:
            raise chk.fail(f"norms line {no} field 'operator'", f"expected P or O (F is read from P), got {op!r}")
        b, p = _num(chk, bel, "norms", no, "bel"), _num(chk, pl, "norms", no, "pl")
        if b > p:
            raise chk.fail(f"norms line {no}", f"interval needs bel <= pl, got [{b}, {p}]")
        iv = view.norms[(c, a, op)] = trusted(b, p)  # checked: 0 <= b <= p <= 1
        lines.norms[(c, a, op)] = (iv, blocks["norms"][no - 1])
    answer_lines: dict[tuple[str, str], list[str]] = {}
    for no, c, a, op, ans, src, own, k in _rows(chk, blocks, "answers",
                                                "context|action|operator|answer|source|reliability|count",
                                                contexts, actions):
        if op not in OPERATORS or ans not in ("yes", "no") or not (k.isascii() and k.isdigit()) or int(k) < 1 or not src:
            got = SEP.join((c, a, op, ans, src, own, k))
            raise chk.fail(f"answers line {no}",
                           f"expected an operator P/O/F, yes or no, a source and a count >= 1, got {got!r}")
        r = None if own == NONE else _num(chk, own, "answers", no, "reliability")
        tally.count((c, a), (op, ANSWERS[ans], unescape(src), r), int(k))
        answer_lines.setdefault((c, a), []).append(blocks["answers"][no - 1])
    for pair, raw in answer_lines.items():
        lines.answers[pair] = (tuple(tally.pairs[pair].items()), raw)
    for no, c, a, name, p_iv, o_iv in _rows(chk, blocks, "folds", "context|action|fold|P|O", contexts, actions):
        where = f"folds line {no}"
        if name not in FOLDS:
            raise chk.fail(f"{where} field 'fold'", f"expected one of {', '.join(FOLDS)}, got {name!r}")
        fold = {op: iv for op, iv in (("P", _interval(chk, p_iv, where)), ("O", _interval(chk, o_iv, where))) if iv}
        if fold:
            view.folds.setdefault((c, a), {})[name] = fold
    for i, line in enumerate(blocks["packs"]):
        where = f"packs line {i + 1}"
        try:
            ev = from_row(line)
        except ValueError as exc:
            raise chk.fail(where, f"not an evidence row ({exc})") from None
        if ev.given is None or ev.context not in contexts or ev.action not in actions:
            raise chk.fail(where, f"expected a pack entry about a known context and action, got {line!r}")
        if ev.reliability is not None and not 0.0 <= ev.reliability <= 1.0:
            raise chk.fail(f"{where} field 'reliability'", f"must be a finite number in [0, 1], got {ev.reliability!r}")
        view.add_pack(ev)
    unknown = data["unknown"] or {}
    if not isinstance(unknown, dict) or not all(isinstance(v, int) and v >= 0 for v in unknown.values()):
        raise chk.fail("unknown", f"expected a mapping source -> count, got {unknown!r}")
    for src, k in unknown.items():
        tally.unknown[str(src)] += k
    latest = data["latest_source"]
    if latest is not None and not isinstance(latest, str):
        raise chk.fail("latest_source", f"expected a source name or null, got {latest!r}")
    tally.latest_source = latest
    view.held = _read_estimates(chk, data["estimates"], tally, blocks["posterior"], contexts, actions, lines)
    view.fitted = view.held is not None  # a save refits, so they fit the counts it stored (a log's tail then unfits them)
    return lines


def _read_estimates(chk: Checker, est: Any, tally: Tally, lines: list[str], contexts: set[str],
                    actions: set[str], kept: _Lines) -> rel.Estimates | None:
    if est is None:
        if lines:
            raise chk.fail("posterior", "holds lines but the file has no estimates")
        return None
    try:
        p = est["prior"]
        prior = rel.Prior(float(p["error"]), float(p["strength"]), tuple(p["permitted"]), tuple(p["obligatory"]))
        rates = [chk.prob(est[k], f"estimates.{k}") for k in ("permitted_rate", "obligation_rate")]
        iterations, n_p, logpost = int(est["iterations"]), int(est["permission_norms"]), float(est["log_posterior"])
        raw = dict(est["sources"])
    except (KeyError, TypeError, ValueError, KnowledgeBaseError) as exc:
        raise chk.fail("estimates", f"expected rates, iterations, permission_norms, prior and sources ({exc})") from None
    sources = {}
    for s, value in raw.items():
        if not (isinstance(value, list) and len(value) == 3 and isinstance(value[2], bool)):
            raise chk.fail(f"estimates.sources.{s}", f"expected [error, contradicted, estimated], got {value!r}")
        e = chk.prob(value[0], f"estimates.sources.{s} error")
        sources[s] = rel.SourceEstimate(s, tally.answers[s], tally.unknown[s], e, rel.weight(e),  # reported only: Estimates.reliability weighs
                                        float(value[1]), tally.fixed[s], value[2])
    posterior: dict[tuple[str, str, str], float] = {}
    for no, c, a, pp, po in _rows(chk, {"posterior": lines}, "posterior", "context|action|P|O", contexts, actions):
        p = posterior[(c, a, "P")] = _num(chk, pp, "posterior", no, "P")
        o = None
        if po != NONE:
            o = posterior[(c, a, "O")] = _num(chk, po, "posterior", no, "O")
        kept.posterior[(c, a)] = (p, o, lines[no - 1])
    o_keys = frozenset(k for k in posterior if k[2] == "O")
    return rel.Estimates(sources, rates[0], rates[1], prior, iterations, tally.latest_source, posterior, o_keys, n_p,
                         logpost)


__all__ = ["BLOCKS", "KB_KEYS", "KIND", "SCHEMA_VERSION", "SEAL", "dumps", "kb_from_dict", "kb_to_dict", "restore_view",
           "seal", "sealed"]
