"""The norm table as the paper prints it (Table 2): rows actions, columns contexts."""

from __future__ import annotations

import json

from .ds import format_interval
from .kb import NormKB


def table_rows(kb: NormKB, operator: str = "P") -> tuple[list[str], list[list[str]]]:
    """Header and rows of cells `[a,b]` (2 decimals), `-` where no evidence exists."""
    table = kb.table(operator)
    contexts = list(table)  # kb.table keeps kb.contexts' order and only contexts with norms
    rows = [[a] + [format_interval(table[c][a]) if a in table[c] else "-" for c in contexts] for a in kb.actions]
    return ["action"] + contexts, rows


def render_text(kb: NormKB, operator: str = "P") -> str:
    header, rows = table_rows(kb, operator)
    if len(header) == 1:
        return f"(no {operator} norms learned yet)"
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    line = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


def render_markdown(kb: NormKB, operator: str = "P") -> str:
    header, rows = table_rows(kb, operator)
    cell = lambda text: text.replace("\\", "\\\\").replace("|", "\\|")  # noqa: E731
    header, rows = [cell(h) for h in header], [[cell(c) for c in r] for r in rows]
    out = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def render_json(kb: NormKB, operator: str = "P") -> str:
    """Exactly {"CONTEXT": {"ACTION": [bel, pl], ...}, ...} for the norms with evidence."""
    return json.dumps({c: {a: [iv.bel, iv.pl] for a, iv in row.items()} for c, row in kb.table(operator).items()})
