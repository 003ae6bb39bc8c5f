"""The norm table as the paper prints it (Table 2): rows actions, columns contexts.

A context that is a kind of another (`is_a`) shows the norms it inherits, as the reasoner uses
them (discounted), marked `*`; `-` is left for norms neither asked nor inherited.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Sequence

from .deontic import check_operator
from .ds import Interval, format_interval
from .reader import KBReader

if TYPE_CHECKING:
    from .prior import PriorRow

INHERITED = "*"
PRIOR = "~"


def prior_table(kb: KBReader, operator: str = "P", contexts: Sequence[str] | None = None) -> dict[str, dict[str, Interval]]:
    """{context: {action: interval}} for the norms of a new context known from its prior alone
    (knowledge/prior.py: no answer of its own, no ancestor's), as the reasoner reads them;
    `contexts`: among those only."""
    check_operator(operator)
    out: dict[str, dict[str, Interval]] = {}
    priors = kb.priors
    if priors is None:
        return out
    for c in (priors.contexts if contexts is None else [c for c in contexts if c in priors]):
        for a in kb.actions:
            if kb.rests_on_prior(c, a, operator):
                out.setdefault(c, {})[a] = kb.interval(c, a, operator)
    return out


def inherited_table(kb: KBReader, operator: str = "P", contexts: Sequence[str] | None = None,
                    own: dict[str, dict[str, Interval]] | None = None) -> dict[str, dict[str, tuple[Interval, str]]]:
    """{context: {action: (interval, ancestor)}} for the norms a context has no evidence of its
    own for but inherits through `is_a` (the interval as the reasoner reads it, discounted);
    `contexts`: of those only; `own`: `kb.table(operator, contexts)`, where the caller has it."""
    check_operator(operator)
    if own is None:
        own = kb.table(operator, contexts)
    out: dict[str, dict[str, tuple[Interval, str]]] = {}
    for c in (kb.contexts if contexts is None else contexts):
        if kb.parent(c) is None:
            continue
        for a in kb.actions:
            if a in own.get(c, {}):
                continue
            norm = kb.norm(c, a, operator)
            if norm.inherited_from is not None:
                out.setdefault(c, {})[a] = (norm.interval, norm.inherited_from)
    return out


def table_rows(kb: KBReader, operator: str = "P", contexts: Sequence[str] | None = None) -> tuple[list[str], list[list[str]]]:
    """Header and rows of cells `[a,b]` (2 decimals), `[a,b]*` where inherited through is_a,
    `-` where no evidence exists; `contexts`: the columns among those only (in that order)."""
    table = kb.table(operator, contexts)
    inherited = inherited_table(kb, operator, contexts, own=table)
    prior = prior_table(kb, operator, contexts)
    contexts = [c for c in (kb.contexts if contexts is None else contexts) if c in table or c in inherited or c in prior]

    def cell(c: str, a: str) -> str:
        if a in table.get(c, {}):
            return format_interval(table[c][a])
        if a in inherited.get(c, {}):
            return format_interval(inherited[c][a][0]) + INHERITED
        if a in prior.get(c, {}):
            return format_interval(prior[c][a]) + PRIOR
        return "-"

    rows = [[a] + [cell(c, a) for c in contexts] for a in kb.actions]
    return ["action"] + contexts, rows


def _legend(kb: KBReader, header: list[str], rows: list[list[str]]) -> list[str]:
    """What the table's marks mean: `*` if a cell has it, and each new place's prior whose
    column has a `~` cell (not every context with a prior: a table of O norms may show none)."""
    out = []
    if any(c.endswith(INHERITED) for r in rows for c in r[1:]):
        out.append(f"{INHERITED} inherited through is_a (no answers of its own), discounted by "
                   f"inherit_reliability {kb.inherit_reliability:g} per step")
    marked = {header[i] for r in rows for i, cell in enumerate(r) if i and cell.endswith(PRIOR)}
    for c in (kb.priors.contexts if kb.priors is not None else ()):
        row = kb.prior_row(c) if c in marked else None
        if row is not None and row.intervals:
            out.append(f"{PRIOR} {c}: a new place's prior, {row.origin()} ({_discount(row)}; it fills only "
                       "what the place's own answers leave open)")
    return out


def _discount(row: "PriorRow") -> str:
    """The discount the row's intervals were taken at: one r, or the range of the per-action ones
    (knowledge/prior_check.py: how often such a prior was right on the known places)."""
    rs = sorted({round(row.per_norm[k], 2) for k in row.intervals if k in row.per_norm})
    if not rs:
        return f"r = {row.reliability:.2f}"
    if rs[0] == rs[-1]:
        return f"r = {rs[0]:.2f}"
    return f"r = {rs[0]:.2f} to {rs[-1]:.2f} by action"


def render_text(kb: KBReader, operator: str = "P") -> str:
    header, rows = table_rows(kb, operator)
    if len(header) == 1:
        return f"(no {operator} norms learned yet)"
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    line = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows] + _legend(kb, header, rows))


def render_markdown(kb: KBReader, operator: str = "P") -> str:
    header, rows = table_rows(kb, operator)
    legend = _legend(kb, header, rows)
    cell = lambda text: text.replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*").replace("~", "\\~")  # noqa: E731
    header, rows = [cell(h) for h in header], [[cell(c) for c in r] for r in rows]
    out = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out + ["", *(f"\\{line}" for line in legend)] if legend else out)


def render_json(kb: KBReader, operator: str = "P") -> str:
    """Exactly {"CONTEXT": {"ACTION": [bel, pl], ...}, ...} for the norms with evidence."""
    return json.dumps({c: {a: [iv.bel, iv.pl] for a, iv in row.items()} for c, row in kb.table(operator).items()})
