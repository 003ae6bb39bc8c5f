"""A sealed snapshot read one context at a time (flat in history: a start-up reads no more of a
KB than the places it meets).

A load of a snapshot as a save wrote it (its seal holds, snapshot.SEAL) does not turn its lines
into the view at once: it sorts them by context (`Shards.raw`), and a context's lines become
its norms, counts, folds and posteriors the first time anything reads or writes one of them
(`Shards.need`). The view's maps are `LazyMap`s: a lookup of one key reads that key's context
(the first field of every key), and what reads the whole map (iterating it, its length, a copy)
reads every context first. So nothing can see a map without the contexts it asks about: the
view is the one an eager load gives, only filled later. A save writes an unread context's lines
as they were read (nothing about it changed: a change reads it first).

What a start-up needs beyond the places it meets is in the snapshot's head (snapshot.py): each
source's answer counts, the EM's sums (incremental.FitStats.stored) and rho_O's denominator.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Iterator

#: A context's lines, per snapshot block (snapshot.BLOCKS but packs, which are read at once).
Shard = dict[str, list[str]]
#: How many contexts `Shards.need` reads one at a time before it reads all the rest at once: a
#: place reads a handful (its own, its prior's pool, the load's check), while a walk over every
#: context (the page's norm table, `kb show`) pays each one's E-step part (incremental.FitStats.seen)
#: where one E-step over them all costs less.
ONE_BY_ONE = 256


class Shards:
    """A snapshot's contexts not read yet (`raw`: context -> its place in the vocabulary, in the
    file's order), their lines (each block's, grouped by context: `offsets[block][i]` is where
    context i's lines begin), and the function that reads one context's into the view
    (snapshot_view)."""

    __slots__ = ("raw", "blocks", "offsets", "_read", "on_all", "one_by_one")

    def __init__(self, read: Callable[[str, Shard], None], blocks: dict[str, list[str]],
                 offsets: dict[str, list[int]]) -> None:
        self.raw: dict[str, int] = {}
        self.blocks, self.offsets = blocks, offsets
        self._read = read
        #: called once before every context is read (view.NormView.restore_stats)
        self.on_all: Callable[[], None] | None = None
        self.one_by_one = 0  # contexts read by `need`

    def lines(self, context: str, block: str) -> list[str]:
        """An unread context's lines of one block, as the file has them."""
        i, off = self.raw[context], self.offsets[block]
        return self.blocks[block][off[i]:off[i + 1]]

    def need(self, context: str) -> None:
        """Read `context`'s lines into the view, if they are not yet (taken out of `raw` first, so
        that the reading itself, which writes the view's maps, does not come back here). Past
        `ONE_BY_ONE` contexts read one at a time, the rest are read at once (something is
        walking them all: `need_all` reads them for less)."""
        if context not in self.raw:
            return
        self.one_by_one += 1
        if self.one_by_one > ONE_BY_ONE:
            self.need_all()
        else:
            self._take(context)

    def need_all(self) -> None:
        """Read every context not read yet, in the file's order."""
        if self.raw and self.on_all is not None:
            self.on_all()
        while self.raw:
            self._take(next(iter(self.raw)))

    def _take(self, context: str) -> None:
        i = self.raw.pop(context)
        self._read(context, {block: self.blocks[block][off[i]:off[i + 1]] for block, off in self.offsets.items()
                             if off[i + 1] > off[i]})

    def __bool__(self) -> bool:
        return bool(self.raw)

    def __reduce_ex__(self, protocol: Any) -> Any:
        """A copy of the view has none: its maps copy as plain dicts of every entry (`LazyMap`)."""
        self.need_all()
        return (type(None), ())


def _plain(value: Any) -> Any:
    return dict(value) if isinstance(value, LazyMap) else value


class LazyMap(dict):
    """A dict whose keys are tuples led by a context, filled from `Shards` when first asked: a
    lookup reads its key's context, anything that sees the whole map reads them all. A copy
    (copy, deepcopy, pickle) is a plain dict of every entry."""

    __slots__ = ("_shards",)

    def __init__(self, shards: Shards) -> None:
        dict.__init__(self)
        self._shards = shards

    def _one(self, key: Any) -> None:
        if self._shards.raw:
            self._shards.need(key[0])

    def _all(self) -> None:
        if self._shards.raw:
            self._shards.need_all()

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


class LazySet(set):
    """A set of tuples led by a context, filled from `Shards` as `LazyMap` is: membership and
    `add` read the element's context, anything that sees the whole set reads them all. A copy
    is a plain set (or frozenset, `frozen`)."""

    __slots__ = ("_shards", "_frozen")

    def __init__(self, shards: Shards, frozen: bool = False) -> None:
        set.__init__(self)
        self._shards = shards
        self._frozen = frozen

    def _all(self) -> None:
        if self._shards.raw:
            self._shards.need_all()

    def __contains__(self, key: Any) -> bool:
        if self._shards.raw:
            self._shards.need(key[0])
        return set.__contains__(self, key)

    def add(self, key: Any) -> None:
        if self._shards.raw:
            self._shards.need(key[0])
        set.add(self, key)

    def __iter__(self) -> Iterator[Any]:
        self._all()
        return set.__iter__(self)

    def __len__(self) -> int:
        self._all()
        return set.__len__(self)

    def __eq__(self, other: object) -> bool:
        self._all()
        return set(set.__iter__(self)) == (set(other) if isinstance(other, LazySet) else other)

    def __ne__(self, other: object) -> bool:
        return not self == other

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        self._all()
        return set.__repr__(self)

    def copy(self) -> set:
        self._all()
        return set(set.__iter__(self))

    def __reduce_ex__(self, protocol: Any) -> Any:
        return (frozenset if self._frozen else set, (self.copy(),))


__all__ = ["LazyMap", "LazySet", "Shard", "Shards"]
