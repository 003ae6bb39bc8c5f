"""Inheritance through `is_a`: a context's norm as its own evidence and its ancestors give it.

A norm with nothing of its own inherits its nearest ancestor's, discounted by the KB's
`inherit_reliability` per level; one with answers of its own keeps them, the parent's filling
only what they leave open, on the side they lean to (told is told, ds.fill). Functions of the
KB's read side (`kb.read`, reader.py, or anything with the attributes of `Lookups`): its
vocabulary's `parents`, its view's norms and leans, its prior rows.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, Sequence

from . import deontic
from .deontic import PRIMARY
from .ds import VACUOUS, Interval, fill

if TYPE_CHECKING:  # lower modules, for the annotations only
    from .prior import PriorRow
    from .view import NormView
    from .vocabulary import Vocabulary


class Lookups(Protocol):
    """What inheritance reads: `KBReader` (reader.py) is one."""

    @property
    def vocabulary(self) -> "Vocabulary": ...

    @property
    def view(self) -> "NormView": ...

    @property
    def inherit_reliability(self) -> float: ...

    def prior_row(self, context: str) -> "PriorRow | None": ...


#: the origin `primary` gives a norm known from a new context's prior alone (prior.py)
PRIOR = "(prior)"


def with_parent(reader: Lookups, context: str, action: str, op: str, iv: Interval, side: int | None) -> Interval:
    """A norm with answers of its own, the parent's (discounted) filling what they leave open,
    then a new context's prior filling what is still open (told is told: `fill` keeps the result
    inside the answers' interval, on their side)."""
    parents = reader.vocabulary.parents
    if context in parents and iv.ignorance > 0.0 and side is not None:
        inherited, origin = primary(reader, parents[context], action, op)
        if origin is not None:
            iv = fill(iv, inherited.discount(reader.inherit_reliability), side)
    if side is not None and iv.ignorance > 0.0:
        row = reader.prior_row(context)
        prior = row.get(action, op) if row is not None else None
        if prior is not None:
            iv = fill(iv, prior, side)
    return iv


def primary(reader: Lookups, context: str, action: str, op: str) -> tuple[Interval, str | None]:
    """The primary interval of (context, action, op) and the context it came from (itself, an
    ancestor, or None for nothing known)."""
    ctx: str | None = context
    discount = 1.0
    norms, parents = reader.view.norms, reader.vocabulary.parents
    while ctx is not None:
        iv = norms.get((ctx, action, op))
        if iv is not None:
            if ctx == context:
                iv = with_parent(reader, context, action, op, iv, reader.view.lean((context, action, op)))
            return (iv if discount == 1.0 else iv.discount(discount)), ctx
        ctx = parents.get(ctx)
        discount *= reader.inherit_reliability
    row = reader.prior_row(context)
    prior = row.get(action, op) if row is not None else None
    if prior is not None:
        return prior, PRIOR
    return VACUOUS, None


def what_if(reader: Lookups, context: str, action: str, answers: Sequence[tuple[str, bool]],
            source: str | None) -> tuple[Interval, Interval]:
    """`KBReader.what_if`: the view's intervals with the answers added, inheritance applied."""
    changed = reader.view.what_if(context, action, answers, source)
    out = []
    for op in PRIMARY:
        if op not in changed:  # as queried now (inheritance and all)
            out.append(primary(reader, context, action, op)[0])
            continue
        iv, net = changed[op]
        out.append(with_parent(reader, context, action, op, iv, (net > 0) - (net < 0)))
    return deontic.close(out[0], out[1])


__all__ = ["PRIOR", "Lookups", "primary", "what_if", "with_parent"]
