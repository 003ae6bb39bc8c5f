"""Who answered, and how far each source is trusted: the per-source report of `normbot kb show`.

Every answer names its source (`--source`, default "human"; the simulated human is "oracle").
The estimates come from the answers themselves (reliability.py); under the `adaptive` rule they
weigh the answers, under `paper` and `dempster` they are reported only.
"""

from __future__ import annotations

import json

from .kb import NormKB

_HEADER = ("source", "answers", "don't know", "est. error", "reliability", "contradicted", "fixed r")


def _used(kb: NormKB) -> str:
    if kb.rule.refits:
        return f"rule {kb.rule.name}: each answer weighs its source's reliability"
    return f"rule {kb.rule.name}: estimated for information, not used by this rule"


def source_rows(kb: NormKB) -> list[list[str]]:
    rows = []
    for s in kb.sources().values():
        error = f"{s.error:.3f}" if s.estimated else f"not estimated (prior {s.error:g})"
        rows.append([s.source, str(s.answers), str(s.unknown), error, f"{s.reliability:.3f}",
                     f"{s.contradicted:.1f}", str(s.fixed)])
    return rows


def render_sources(kb: NormKB, fmt: str = "text") -> str:
    """The sources as a text table, a Markdown table or JSON ({"rule", "sources", base rates})."""
    est = kb.estimates()
    if fmt == "json":
        return json.dumps({"rule": kb.rule.to_dict(), "uses_reliability": kb.rule.refits,
                           **est.to_dict(), "sources": {s: e.to_dict() for s, e in kb.sources().items()}})
    rows = source_rows(kb)
    foot = (f"base rates: permitted {est.permitted_rate:.2f}, obligation asked holds {est.obligation_rate:.2f}; "
            f"prior: wrong {est.prior.error:g}, worth {est.prior.strength:g} answers; {_used(kb)}")
    if not rows:
        return "(no answers yet)"
    if fmt == "markdown":
        cell = lambda text: text.replace("\\", "\\\\").replace("|", "\\|")  # noqa: E731
        out = ["| " + " | ".join(_HEADER) + " |", "|" + " --- |" * len(_HEADER)]
        out += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
        return "\n".join(out + ["", foot])
    widths = [max(len(r[i]) for r in [list(_HEADER)] + rows) for i in range(len(_HEADER))]
    line = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    return "\n".join([line(list(_HEADER)), line(["-" * w for w in widths])] + [line(r) for r in rows] + [foot])
