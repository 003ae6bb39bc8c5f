"""A snapshot's blocks read into a new KB's norm view, every field checked: all at once
(`restore_view`: a snapshot edited since its save, or saved before round 47), or one context at a
time, each when first needed (`restore_lazy`, shards.py: a snapshot as a save wrote it); and the
lines kept with the values they stand for (`Lines`): what a save copies where a value is
unchanged (snapshot.kb_to_dict). snapshot.py has the format and the writing.
"""

from __future__ import annotations

import gc
import math
import re
import weakref
from contextlib import contextmanager
from dataclasses import replace
from itertools import accumulate
from typing import Any, Callable, Iterator

from normbot.errors import KnowledgeBaseError

from . import reliability as rel
from .checks import Checker
from .deontic import OPERATORS, PRIMARY
from .ds import Interval
from .reader import KBReader
from .rows import ANSWERS, NONE, SEP, from_row, parse_unit, unescape
from .shards import EDGES, LazyMap, LazySet, Shard, Shards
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


def _name(chk: Checker, text: str, known: Any, where: Callable[[], str], what: str) -> str:
    """A line's context or action name, unescaped and checked (`where()`: the error's place)."""
    name = unescape(text) if "%" in text else text
    if name not in known:
        raise chk.fail(where(), f"{what} {name!r} is not in the {what}s list" if what == "context" else f"unknown {what} {name!r}")
    return name


def _rows(chk: Checker, lines: list[str], block: str, layout: str, contexts: Any, actions: Any,
          number: Callable[[int], int], only: str | None = None) -> Iterator[list[Any]]:
    """Each of `lines` (a block's, or one context's lines of it) as [its index in `lines`, context,
    action, the other fields], its field count, context and action checked (each name once: a
    context has many lines). `number(i)` is line i's number in the file's block ("norms line 7"),
    computed only for an error. `only`: every line must be of that context (one context's lines,
    as the head's index puts them)."""
    n = layout.count(SEP) + 1
    names: dict[tuple[str, bool], str] = {}
    for i, line in enumerate(lines):
        fields = line.split(SEP)
        if len(fields) != n:
            _fields(chk, line, n, f"{block} line {number(i)}", layout)  # raises
        c, a = fields[0], fields[1]
        cc, aa = names.get((c, True)), names.get((a, False))
        if cc is None:
            cc = names[(c, True)] = _name(chk, c, contexts, lambda: f"{block} line {number(i)} field 'context'", "context")
            if only is not None and cc != only:
                raise chk.fail(f"{block} line {number(i)}", f"is about {cc!r} where the file's index puts the lines "
                               f"of {only!r}: the file was edited; restore it from a copy")
        if aa is None:
            aa = names[(a, False)] = _name(chk, a, actions, lambda: f"{block} line {number(i)} field 'action'", "action")
        fields[0], fields[1] = cc, aa
        fields.insert(0, i)
        yield fields


def _num(chk: Checker, text: str, block: str, line: Callable[[], int], field: str) -> float:
    """A field's number in [0, 1] (`_unit`; `line()` its line's number, and the error message,
    computed only for an error)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if 0.0 <= value <= 1.0:  # NaN and the infinities fail it, as parse_unit's finite check
        return value
    return _unit(chk, text, f"{block} line {line()} field '{field}'")  # raises


def _unit(chk: Checker, text: str, where: str) -> float:
    try:
        return parse_unit(text)
    except ValueError as exc:
        raise chk.fail(where, str(exc)) from None


def _interval(chk: Checker, text: str, where: Callable[[], str]) -> Interval | None:
    """A fold's 'bel,pl' (`where()`: the error's place, computed only for an error)."""
    if text == NONE:
        return None
    try:
        bel, pl = text.split(",")
        return Interval(parse_unit(bel), parse_unit(pl))
    except ValueError as exc:
        raise chk.fail(where(), f"expected 'bel,pl' with 0 <= bel <= pl <= 1 or '-', got {text!r} ({exc})") from None


def _fields(chk: Checker, line: str, n: int, where: str, layout: str) -> list[str]:
    fields = line.split(SEP)
    if len(fields) != n:
        raise chk.fail(where, f"expected {n} '{SEP}'-separated fields {layout}, got {len(fields)}: {line!r} "
                       "(truncated file?)")
    return fields


class _Restore:
    """Reads a snapshot's lines into a new KB's view, every field checked: all of a block's at
    once (`restore_view`), or one context's when first needed (`restore_lazy`, shards.py). Each
    line is kept with the value it gave (`Lines`)."""

    def __init__(self, chk: Checker, read: KBReader, blocks: dict[str, list[str]], lines: Lines,
                 posterior: dict, o_keys: set, per_source: bool) -> None:
        self.chk, self.view, self.tally = chk, read.view, read.view.tally
        self.blocks, self.lines = blocks, lines
        self.contexts, self.actions = set(read.contexts), set(read.actions)
        self.posterior, self.o_keys = posterior, o_keys
        self.per_source = per_source  # False: each source's answer counts are the head's (restore_lazy)
        self.read_pairs: list[tuple[str, str]] = []  # the pairs whose counts `answers` read last
        self.only: str | None = None  # the context the lines read are all of (`shard`: the index's)

    def _number(self, block: str, lines: list[str]) -> Callable[[int], int]:
        """Line i of `lines`'s number in the file's block (lines a context's: found by value)."""
        full = self.blocks[block]
        if lines is full:
            return lambda i: i + 1
        return lambda i: full.index(lines[i]) + 1

    def norms(self, raw: list[str]) -> None:
        chk, setitem, kept = self.chk, dict.__setitem__, self.lines.norms
        norms, trusted, number = self.view.norms, Interval.trusted, self._number("norms", raw)
        for i, c, a, op, bel, pl in _rows(chk, raw, "norms", "context|action|operator|bel|pl", self.contexts,
                                          self.actions, number, self.only):
            if op not in PRIMARY:
                raise chk.fail(f"norms line {number(i)} field 'operator'", f"expected P or O (F is read from P), got {op!r}")
            line = lambda: number(i)  # noqa: E731 (an error's only)
            b, p = _num(chk, bel, "norms", line, "bel"), _num(chk, pl, "norms", line, "pl")
            if b > p:
                raise chk.fail(f"norms line {number(i)}", f"interval needs bel <= pl, got [{b}, {p}]")
            iv = trusted(b, p)  # checked: 0 <= b <= p <= 1
            setitem(norms, (c, a, op), iv)
            kept[(c, a, op)] = (iv, raw[i])

    def answers(self, raw: list[str]) -> None:
        chk, tally, number = self.chk, self.tally, self._number("answers", raw)
        answer_lines: dict[tuple[str, str], list[str]] = {}
        for i, c, a, op, ans, src, own, k in _rows(chk, raw, "answers",
                                                   "context|action|operator|answer|source|reliability|count",
                                                   self.contexts, self.actions, number, self.only):
            if op not in OPERATORS or ans not in ("yes", "no") or not (k.isascii() and k.isdigit()) or int(k) < 1 or not src:
                got = SEP.join((c, a, op, ans, src, own, k))
                raise chk.fail(f"answers line {number(i)}",
                               f"expected an operator P/O/F, yes or no, a source and a count >= 1, got {got!r}")
            r = None if own == NONE else _num(chk, own, "answers", lambda: number(i), "reliability")
            tally.count((c, a), (op, ANSWERS[ans], unescape(src), r), int(k), per_source=self.per_source)
            answer_lines.setdefault((c, a), []).append(raw[i])
        pairs, kept = tally.pairs, self.lines.answers
        for pair, lines in answer_lines.items():
            kept[pair] = (tuple(dict.__getitem__(pairs, pair).items()), lines)
        self.read_pairs = list(answer_lines)

    def folds(self, raw: list[str]) -> None:
        chk, folds, number = self.chk, self.view.folds, self._number("folds", raw)
        for i, c, a, name, p_iv, o_iv in _rows(chk, raw, "folds", "context|action|fold|P|O", self.contexts,
                                               self.actions, number, self.only):
            where = lambda: f"folds line {number(i)}"  # noqa: E731 (an error's only: a line's number is
            if name not in FOLDS:  # found by value in a context's lines, a pass over the block)
                raise chk.fail(f"{where()} field 'fold'", f"expected one of {', '.join(FOLDS)}, got {name!r}")
            fold = {op: iv for op, iv in (("P", _interval(chk, p_iv, where)), ("O", _interval(chk, o_iv, where))) if iv}
            if fold:
                folds.setdefault((c, a), {})[name] = fold

    def posteriors(self, raw: list[str]) -> None:
        chk, posterior, o_keys, kept = self.chk, self.posterior, self.o_keys, self.lines.posterior
        setitem, number = dict.__setitem__, self._number("posterior", raw)
        put = LazySet.put if isinstance(o_keys, LazySet) else set.add  # (a reading reads nothing more)
        for i, c, a, pp, po in _rows(chk, raw, "posterior", "context|action|P|O", self.contexts, self.actions, number, self.only):
            line = lambda: number(i)  # noqa: E731 (an error's only)
            p = _num(chk, pp, "posterior", line, "P")
            setitem(posterior, (c, a, "P"), p)
            o = None
            if po != NONE:
                o = _num(chk, po, "posterior", line, "O")
                setitem(posterior, (c, a, "O"), o)
                put(o_keys, (c, a, "O"))
            kept[(c, a)] = (p, o, raw[i])

    def shard(self, context: str | None, shard: Shard) -> None:
        """One context's lines (shards.Shards' reading; None: every context left, at once): its
        norms, counts, folds and posteriors, and, where the view holds the EM's sums as the
        snapshot stored them, its pairs' counts as read (incremental.FitStats.seen), before
        anything changes them."""
        # the lines read are kept where the next save looks (`LINES`: the last save's, if one
        # came since the load), and a failed reading's pairs are not taken for this one's
        self.lines = LINES.get(self.view) or self.lines
        self.read_pairs = []
        for block, j in shard.get(EDGES, ()):  # type: ignore[union-attr]
            line = self.blocks[block][j]
            name = line[:line.find(SEP)]
            if (unescape(name) if "%" in name else name) == context:
                raise self.chk.fail(f"{block} line {j + 1}", f"is about {context!r} but lies outside the lines the "
                                    "file's index gives it: the file was edited; restore it from a copy")
        with gc_paused():
            for block, read in (("norms", self.norms), ("answers", self.answers), ("folds", self.folds),
                                ("posterior", self.posteriors)):
                lines = shard.get(block)
                if lines:
                    self.only = context
                    read(lines)
            stats = self.view.stored_stats()
            if stats is not None and self.read_pairs:
                stats.seen(self.tally, sorted(self.read_pairs))
            self.read_pairs = []


def restore_view(chk: Checker, read: KBReader, data: dict[str, Any], blocks: dict[str, list[str]]) -> Lines:
    """Fill a new KB's norm view (`read.view`) from the snapshot's blocks, every field checked;
    returns the lines read, each with the value it gave (`Lines`: a save's, where the file is as
    a save wrote it)."""
    lines = Lines()
    posterior: dict[tuple[str, str, str], float] = {}
    o_keys: set[tuple[str, str, str]] = set()
    r = _Restore(chk, read, blocks, lines, posterior, o_keys, per_source=True)
    r.norms(blocks["norms"])
    r.answers(blocks["answers"])
    r.folds(blocks["folds"])
    _head(chk, read, data, blocks)
    if _estimates(chk, data, blocks) is None:
        read.view.held = None
    else:
        r.posteriors(blocks["posterior"])
        read.view.held = _read_estimates(chk, data["estimates"], read.view.tally, posterior, frozenset(o_keys))
    read.view.fitted = read.view.held is not None  # a save refits, so they fit the counts it stored (a log's tail then unfits them)
    return lines


#: The blocks read one context at a time (the packs are few: read at once), and the head's
#: `index`: per block, how many lines each context has, in the vocabulary's order.
INDEXED = ("norms", "answers", "folds", "posterior")
_COUNTS = re.compile(r"\d+(,\d+)*")


def lazy(data: dict[str, Any]) -> bool:
    """Whether a schema 3 snapshot's head holds what `restore_lazy` needs beyond its required
    keys: where it has estimates, rho_O's denominator and the EM's sums (a save writes them but
    where a source has no estimate yet, incremental.held_stats), and the count of the pairs
    answered (`pairs`: a schema 3 file of an earlier build lacks it, and is read whole)."""
    est = data.get("estimates")
    return "pairs" in data and (est is None or (isinstance(est, dict) and "obligation_base" in est and "fit" in data))


def restore_lazy(chk: Checker, read: KBReader, data: dict[str, Any], blocks: dict[str, list[str]]) -> Lines:
    """`restore_view` one context at a time (shards.py): each context's run of lines found by
    the head's `index`, and read into the view when first needed; what a start-up needs of every
    context (each source's answer counts, the pairs answered, the EM's sums, rho_O's
    denominator) from the head. For a snapshot as a
    save wrote it (its seal holds): a field a save wrote wrong would be found when its context is
    read, not at the load."""
    view, tally = read.view, read.view.tally
    lines = Lines()
    offsets: dict[str, list[int]] = {block: [] for block in INDEXED}
    shards = Shards(lambda c, shard: r.shard(c, shard), blocks, offsets)
    view.shards = shards
    view.norms, view.folds = LazyMap(shards), LazyMap(shards)
    tally.votes, tally.pairs, tally.obligations_asked = LazyMap(shards), LazyMap(shards), LazySet(shards)
    posterior, o_keys = LazyMap(shards), LazySet(shards, frozen=True)
    r = _Restore(chk, read, blocks, lines, posterior, o_keys, per_source=False)
    answered = data["answered"]
    if not isinstance(answered, dict) or not all(
            isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in v)
            and v[1] <= v[0] for v in answered.values()):
        raise chk.fail("answered", f"expected a mapping source -> [answers, of them with a reliability of their own], got {answered!r}")
    for src, (n, fixed) in answered.items():
        tally.answers[str(src)] = n
        if fixed:
            tally.fixed[str(src)] = fixed
    pairs = data["pairs"]
    if not isinstance(pairs, int) or isinstance(pairs, bool) or pairs < 0:
        raise chk.fail("pairs", f"expected how many pairs have an answer, a count >= 0, got {pairs!r}")
    tally.answered_pairs = pairs
    names = read.contexts
    for block in INDEXED:
        off = offsets[block]
        text = data["index"].get(block) if isinstance(data["index"], dict) else None
        text = None if text is None else str(text)  # one context's count reads back as a number
        counts = ([0] * len(names) if text == "" else [int(x) for x in text.split(",")]
                  if text is not None and _COUNTS.fullmatch(text) else None)
        if counts is None or len(counts) != len(names) or sum(counts) != len(blocks[block]):
            got = "nothing" if counts is None else f"{len(counts)} summing to {sum(counts)}"
            raise chk.fail(f"index.{block}", f"expected {len(names)} line counts, one per context, summing to the "
                           f"{len(blocks[block])} lines of {block}, got {got}: the file was edited; restore it from a copy")
        off.extend(accumulate(counts, initial=0))
    raw = shards.raw
    for i, c in enumerate(names):
        if any(offsets[b][i + 1] > offsets[b][i] for b in INDEXED):
            raw[c] = i
    _head(chk, read, data, blocks)
    est = _estimates(chk, data, blocks)
    if est is None:
        view.held = None
    else:
        base = est["obligation_base"]
        if not isinstance(base, (int, float)) or isinstance(base, bool) or not 0.0 <= base:
            raise chk.fail("estimates.obligation_base", f"expected a number >= 0, got {base!r}")
        # (rho_O's denominator as stored: a sum over every pair's posterior)
        view.held = replace(_read_estimates(chk, est, tally, posterior, o_keys), obligation_sum=float(base))  # type: ignore[arg-type]
        view.restore_stats(_read_fit(chk, data["fit"], view.held))
    view.fitted = view.held is not None
    return lines


def _estimates(chk: Checker, data: dict[str, Any], blocks: dict[str, list[str]]) -> Any:
    """The file's held estimates (its `estimates` mapping), None where it has none (none fitted
    yet, or a folding rule's saved before round 48), and then no posterior lines."""
    est = data["estimates"]
    if est is None and blocks["posterior"]:
        raise chk.fail("posterior", "holds lines but the file has no estimates")
    return est


def _read_fit(chk: Checker, fit: Any, est: rel.Estimates) -> Any:
    """The EM's sums as the snapshot stored them (incremental.FitStats.stored), or None (none stored)."""
    from .incremental import FitStats

    if fit is None:
        return None
    try:
        return FitStats.stored(fit, est)
    except (KeyError, TypeError, ValueError) as exc:
        raise chk.fail("fit", f"expected the EM's sums (sources, wrong, permitted, pairs, required_asked, "
                       f"permitted_asked, loglik) ({exc})") from None


def _head(chk: Checker, read: KBReader, data: dict[str, Any], blocks: dict[str, list[str]]) -> None:
    """The pack entries (few: read at once), the "I don't know"s and the last source."""
    view, tally = read.view, read.view.tally
    contexts, actions = set(read.contexts), set(read.actions)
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


def _read_estimates(chk: Checker, est: Any, tally: Tally, posterior: dict, o_keys: Any) -> rel.Estimates:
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
    return rel.Estimates(sources, rates[0], rates[1], prior, iterations, tally.latest_source, posterior, o_keys, n_p,
                         logpost)


__all__ = ["LINES", "Lines", "alike", "alike_interval", "gc_paused", "lazy", "restore_lazy", "restore_view"]
