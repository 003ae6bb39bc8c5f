"""A snapshot's blocks read into a new KB's norm view, every field checked (`restore_view`), and
the lines kept with the values they stand for (`Lines`): what a save copies where a value is
unchanged (snapshot.kb_to_dict). snapshot.py has the format and the writing.
"""

from __future__ import annotations

import gc
import math
import weakref
from contextlib import contextmanager
from typing import Any, Iterator

from normbot.errors import KnowledgeBaseError

from . import reliability as rel
from .checks import Checker
from .deontic import OPERATORS, PRIMARY
from .ds import Interval
from .reader import KBReader
from .rows import ANSWERS, NONE, SEP, from_row, parse_unit, unescape
from .tally import Tally
from .view import FOLDS


class Lines:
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


LINES: "weakref.WeakKeyDictionary[Any, Lines]" = weakref.WeakKeyDictionary()


def alike(x: float | None, y: float | None) -> bool:
    """Whether two numbers (or None) are written alike by `repr`: the same value, and a zero of
    the same sign (0.0 == -0.0, but they are written apart)."""
    if x is y:
        return True
    if x is None or y is None or x != y:
        return False
    return x != 0.0 or math.copysign(1.0, x) == math.copysign(1.0, y)


def alike_interval(x: Interval, y: Interval) -> bool:
    """`alike` of both bounds (the common case: the very object, or both bounds non-zero)."""
    return x is y or (alike(x[0], y[0]) and alike(x[1], y[1]))


@contextmanager
def gc_paused() -> Iterator[None]:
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


def restore_view(chk: Checker, read: KBReader, data: dict[str, Any], blocks: dict[str, list[str]]) -> Lines:
    """Fill a new KB's norm view (`read.view`) from the snapshot's blocks, every field checked;
    returns the lines read, each with the value it gave (`Lines`: a save's, where the file is as
    a save wrote it)."""
    view, tally = read.view, read.view.tally
    lines = Lines()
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
                    actions: set[str], kept: Lines) -> rel.Estimates | None:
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


__all__ = ["LINES", "Lines", "alike", "alike_interval", "gc_paused", "restore_view"]
