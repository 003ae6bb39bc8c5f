"""A sealed snapshot read one context at a time (flat in history: a start-up reads no more of a
KB than the places it meets).

A load of a snapshot as a save wrote it (its seal holds, snapshot.SEAL) does not turn its lines
into the view at once: the save grouped them by context and the head's `index` says where each
context's run is (`Shards.raw`, `offsets`), and a context's lines become its norms, counts,
folds and posteriors the first time anything reads or writes one of them (`Shards.need`); once
every context is read the maps are plain dicts again (`ReadMap`). The view's maps are `LazyMap`s: a lookup of one key reads that key's context
(the first field of every key), and what reads the whole map (iterating it, its length, a copy)
reads every context first. So nothing can see a map without the contexts it asks about: the
view is the one an eager load gives, only filled later. A save writes an unread context's lines
as they were read (nothing about it changed: a change reads it first).

What a start-up needs beyond the places it meets is in the snapshot's head (snapshot.py): each
source's answer counts, the number of pairs answered, the EM's sums (incremental.FitStats.stored)
and rho_O's denominator.
"""

from __future__ import annotations

from collections.abc import MutableSet, Set as AbstractSet
from typing import Any, Callable, Iterable, Iterator

from normbot.errors import KnowledgeBaseError

#: A context's lines, per snapshot block (snapshot.BLOCKS but packs, which are read at once).
Shard = dict[str, list[str]]
#: How many contexts `Shards.need` reads one at a time before it reads all the rest at once: a
#: place reads a handful (its own, its prior's pool, the load's check), while a walk over every
#: context (`kb show`) pays each one's reading on its own, where one pass over every block reads
#: them all for less.
ONE_BY_ONE = 256
#: The key under which a context's reading gets the places of the lines just before and after its
#: run in each block (block, index): they must be of other contexts, or the head's index cut a
#: line of it off (snapshot_view._Restore.shard refuses that).
EDGES = "edges"


class Shards:
    """A snapshot's contexts not read yet (`raw`: context -> its place in the vocabulary, in the
    file's order), their lines (each block's, grouped by context: `offsets[block][i]` is where
    context i's lines begin), and the function that reads one context's into the view, or (None)
    the lines of all those left (snapshot_view)."""

    __slots__ = ("raw", "blocks", "offsets", "_read", "on_all", "one_by_one", "broken", "maps")

    def __init__(self, read: Callable[[str | None, Shard], None], blocks: dict[str, list[str]],
                 offsets: dict[str, list[int]]) -> None:
        self.raw: dict[str, int] = {}
        self.blocks, self.offsets = blocks, offsets
        self._read = read
        #: called once before every context is read (view.NormView.restore_stats)
        self.on_all: Callable[[], None] | None = None
        self.one_by_one = 0  # contexts read by `need`
        #: the contexts whose reading failed (a line refused), with the error (None: a reading of
        #: all those left): part of their lines are in the view, so they stay in `raw`, and every
        #: later read of one, or of every context, and a save (`intact`), is refused as the first
        #: read was; nothing may see them part read, nor a save write them so
        self.broken: dict[str | None, BaseException] = {}
        #: the maps these contexts fill (`LazyMap` registers itself): once every context is read
        #: they become `ReadMap`s, plain dicts at C speed (a full refit's passes over them)
        self.maps: list[LazyMap | ReadMap] = []

    def lines(self, context: str, block: str) -> list[str]:
        """An unread context's lines of one block, as the file has them."""
        return self._run(block, self.raw[context])

    def _run(self, block: str, i: int) -> list[str]:
        """The lines of the context at place i of the vocabulary in one block (the index's run)."""
        off = self.offsets[block]
        return self.blocks[block][off[i]:off[i + 1]]

    def need(self, context: str) -> None:
        """Read `context`'s lines into the view, if they are not yet (taken out of `raw` first, so
        that the reading itself, which writes the view's maps, does not come back here). Past
        `ONE_BY_ONE` contexts read one at a time, the rest are read at once (something is
        walking them all: `need_all` reads them for less)."""
        if context not in self.raw:
            return
        if self.broken:
            exc = self.broken.get(context) or self.broken.get(None)
            if exc is not None:
                raise exc.with_traceback(None)
        self.one_by_one += 1
        if self.one_by_one > ONE_BY_ONE:
            self.need_all()
        else:
            self._take(context)

    def need_all(self) -> None:
        """Read every context not read yet, in the file's order: their lines at once, one pass
        per block (the lines' own context fields place them: the index is not needed)."""
        if not self.raw:
            return
        self.intact()
        if self.on_all is not None:
            self.on_all()
        left = dict(self.raw)
        places = list(left.values())
        self.raw.clear()
        self._all_read(True)  # nothing left to read on a lookup: the reading itself at dict speed
        shard = {}
        for block, off in self.offsets.items():
            if len(places) == len(off) - 1:  # none read yet: the whole block
                shard[block] = self.blocks[block]
            else:
                shard[block] = [line for i in places for line in self._run(block, i)]
        try:
            self._read(None, shard)
        except BaseException as exc:
            self._failed(None, left, exc)
            raise

    def _all_read(self, read: bool) -> None:
        """Every map as a `ReadMap` (all read) or back as a `LazyMap` (a reading that failed)."""
        for m in self.maps:
            m.__class__ = ReadMap if read else LazyMap

    def _take(self, context: str) -> None:
        i = self.raw.pop(context)
        shard: Shard = {}
        edges = []  # the lines just outside the context's run, per block: another context's
        for block, off in self.offsets.items():
            run = self._run(block, i)
            if run:
                shard[block] = run
            edges.extend((block, j) for j in (off[i] - 1, off[i + 1]) if 0 <= j < len(self.blocks[block]))
        try:
            self._read(context, {**shard, EDGES: edges})  # type: ignore[dict-item]
        except BaseException as exc:
            self._failed(context, {context: i}, exc)
            raise
        if not self.raw:
            self._all_read(True)

    def _failed(self, context: str | None, unread: dict[str, int], exc: BaseException) -> None:
        """A reading that raised: its contexts part read, unread again and refused (`broken`)."""
        self.raw.update(unread)
        self._all_read(False)
        self.broken[context] = exc if isinstance(exc, Exception) else KnowledgeBaseError(
            f"the reading of {'the snapshot' if context is None else repr(context)}'s lines was interrupted "
            f"({type(exc).__name__}); load the KB again")

    def intact(self) -> None:
        """Raise the error of a reading that failed, if one did (`broken`): a read of every
        context, or a save, of a view with contexts part read is refused as that read was."""
        if self.broken:
            raise next(iter(self.broken.values())).with_traceback(None)

    def __bool__(self) -> bool:
        return bool(self.raw)

    def __reduce_ex__(self, protocol: Any) -> Any:
        """A copy of the view has none: its maps copy as plain dicts of every entry (`LazyMap`)."""
        self.need_all()
        return (type(None), ())


def _plain(value: Any) -> Any:
    return dict(value) if isinstance(value, LazyMap) else value


class _Reads:
    """What `LazyMap` and `LazySet` share: a lookup of one key reads its context (the key's first
    field; a key that is no tuple is of no context, and in no map), a whole read every context."""

    __slots__ = ()
    _shards: Shards

    def _one(self, key: Any) -> None:
        if self._shards.raw and isinstance(key, tuple) and key:
            self._shards.need(key[0])

    def _all(self) -> None:
        if self._shards.raw:
            self._shards.need_all()


class LazyMap(_Reads, dict):
    """A dict whose keys are tuples led by a context, filled from `Shards` when first asked: a
    lookup reads its key's context, anything that sees the whole map reads them all. A copy
    (copy, deepcopy, pickle) is a plain dict of every entry."""

    __slots__ = ("_shards",)

    def __init__(self, shards: Shards) -> None:
        dict.__init__(self)
        self._shards = shards
        shards.maps.append(self)

    # one key: its context
    def __getitem__(self, key: Any) -> Any:
        self._one(key)
        return dict.__getitem__(self, key)

    def get(self, key: Any, default: Any = None) -> Any:
        self._one(key)
        return dict.get(self, key, default)

    def __contains__(self, key: Any) -> bool:
        self._one(key)
        return dict.__contains__(self, key)

    def __setitem__(self, key: Any, value: Any) -> None:
        self._one(key)
        dict.__setitem__(self, key, value)

    def __delitem__(self, key: Any) -> None:
        self._one(key)
        dict.__delitem__(self, key)

    def setdefault(self, key: Any, default: Any = None) -> Any:
        self._one(key)
        return dict.setdefault(self, key, default)

    _NO = object()

    def pop(self, key: Any, default: Any = _NO) -> Any:
        self._one(key)
        return dict.pop(self, key) if default is LazyMap._NO else dict.pop(self, key, default)

    # the whole map: every context
    def __iter__(self) -> Iterator[Any]:
        self._all()
        return dict.__iter__(self)

    def __len__(self) -> int:
        self._all()
        return dict.__len__(self)

    def keys(self) -> Any:
        self._all()
        return dict.keys(self)

    def values(self) -> Any:
        self._all()
        return dict.values(self)

    def items(self) -> Any:
        self._all()
        return dict.items(self)

    def update(self, *args: Any, **kwargs: Any) -> None:
        self._all()
        dict.update(self, *args, **kwargs)

    def popitem(self) -> Any:
        self._all()
        return dict.popitem(self)

    def clear(self) -> None:
        self._all()
        dict.clear(self)

    def copy(self) -> dict:
        self._all()
        return dict(dict.items(self))

    # (dict's C code for these reads the entries it holds, not through the methods above; and it
    # copies an empty dict as empty: `m | other` of a map nothing is read of yet was `other`)
    def __or__(self, other: Any) -> Any:
        if not isinstance(other, dict):
            return NotImplemented
        out = self.copy()
        out.update(_plain(other))
        return out

    def __ror__(self, other: Any) -> Any:
        if not isinstance(other, dict):
            return NotImplemented
        out = dict(other)
        out.update(self.copy())
        return out

    def __ior__(self, other: Any) -> "LazyMap":
        self.update(_plain(other))
        return self

    def __reversed__(self) -> Iterator[Any]:
        self._all()
        return dict.__reversed__(self)

    def __eq__(self, other: object) -> bool:
        self._all()
        return dict.__eq__(self, _plain(other))

    def __ne__(self, other: object) -> bool:
        return not self == other

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        self._all()
        return dict.__repr__(self)

    def __reduce_ex__(self, protocol: Any) -> Any:
        return (dict, (self.copy(),))

    def loaded(self) -> Iterable[tuple[Any, Any]]:
        """The entries read so far, reading nothing (a save's: the unread contexts' lines are
        written as they were read)."""
        return dict.items(self)


class ReadMap(dict):
    """A `LazyMap` whose contexts are all read (`Shards._all_read` sets its class): a dict, its every
    method dict's own; a copy is a plain dict."""

    __slots__ = ("_shards",)

    def loaded(self) -> Iterable[tuple[Any, Any]]:
        return dict.items(self)

    def __reduce_ex__(self, protocol: Any) -> Any:
        return (dict, (dict(self),))


class LazySet(_Reads, MutableSet):
    """A set of tuples led by a context, filled from `Shards` as `LazyMap` is: membership, `add`
    and `discard` read the element's context, anything that sees the whole set reads them all. A
    copy is a plain set (or frozenset, `frozen`).

    Not a `set` subclass: CPython's set code (set(s), frozenset(s), s | t, t - s, a frozenset's
    ==, another set's ==) reads a set's own entries, not through its methods, and so saw the
    contexts read so far only. An abstract set's every operation goes through the methods here."""

    __slots__ = ("_shards", "_frozen", "_items")

    def __init__(self, shards: Shards, frozen: bool = False) -> None:
        self._shards = shards
        self._frozen = frozen
        self._items: set[Any] = set()

    def put(self, key: Any) -> None:
        """Add an element of the context being read (snapshot_view: nothing more read)."""
        self._items.add(key)

    def __contains__(self, key: Any) -> bool:
        self._one(key)
        return key in self._items

    def add(self, key: Any) -> None:
        self._one(key)
        self._items.add(key)

    def discard(self, key: Any) -> None:
        self._one(key)
        self._items.discard(key)

    def __iter__(self) -> Iterator[Any]:
        self._all()
        return iter(self._items)

    def __len__(self) -> int:
        self._all()
        return len(self._items)

    @classmethod
    def _from_iterable(cls, it: Iterable[Any]) -> set:
        return set(it)  # what `|`, `&`, `-` and `^` give: a plain set

    def __eq__(self, other: object) -> bool:
        if isinstance(other, LazySet):
            other = other.copy()
        elif isinstance(other, AbstractSet) and not isinstance(other, (set, frozenset)):
            other = set(other)
        elif not isinstance(other, (set, frozenset)):
            return NotImplemented
        self._all()
        return self._items == other

    def __ne__(self, other: object) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        self._all()
        return repr(self._items)

    def copy(self) -> set:
        self._all()
        return set(self._items)

    # a set's methods by name, over every context
    def union(self, *others: Iterable[Any]) -> set:
        return self.copy().union(*others)

    def intersection(self, *others: Iterable[Any]) -> set:
        return self.copy().intersection(*others)

    def difference(self, *others: Iterable[Any]) -> set:
        return self.copy().difference(*others)

    def symmetric_difference(self, other: Iterable[Any]) -> set:
        return self.copy().symmetric_difference(other)

    def issubset(self, other: Iterable[Any]) -> bool:
        return self.copy().issubset(other)

    def issuperset(self, other: Iterable[Any]) -> bool:
        return self.copy().issuperset(other)

    def update(self, *others: Iterable[Any]) -> None:
        for other in others:
            for key in other:
                self.add(key)

    def __reduce_ex__(self, protocol: Any) -> Any:
        return (frozenset if self._frozen else set, (self.copy(),))


__all__ = ["EDGES", "LazyMap", "LazySet", "ONE_BY_ONE", "ReadMap", "Shard", "Shards"]
