"""Pictures of what was learned: the norm table as a heat map, the learning curve, and the
decision-accuracy curves of `normbot eval questions`."""

from __future__ import annotations

import os
from typing import Any, Sequence

from agent.commands import plural
from knowledge import NormKB
from knowledge.ds import format_interval
from knowledge.table import INHERITED, PRIOR
from normbot.errors import NormbotError


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - matplotlib is in the plot extra
        raise NormbotError(f"--plot needs matplotlib ({exc}); pip install 'normbot[plot]'") from exc
    return plt


def check_plot_path(out: str | os.PathLike[str]) -> None:
    """Refuse, before any work, a --plot file that cannot be written or whose format (its
    suffix) matplotlib cannot draw: the run would otherwise end in that error after minutes."""
    from pathlib import Path

    from normbot.fileio import check_writable

    path = Path(out)
    check_writable(path)
    _pyplot()
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in formats:
        raise NormbotError(f"{path}: --plot draws {', '.join(sorted(formats))} (said by the file's suffix), not "
                           f"{suffix or 'a file without a suffix'}; give e.g. {path.with_suffix('.png').name}")


def plot_questions(results: Sequence[dict[str, Any]], out: str | os.PathLike[str], title: str = "") -> None:
    """Decision accuracy after each location (mean over tours, 10th-90th percentile band) and
    permission accuracy (dashed), one colour per result of `agent.evaluate.eval_questions`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 5))
    for k, r in enumerate(results):
        colour = f"C{k}"
        xs = range(1, r["locations"] + 1)
        s = r["final_accuracy_spread"]
        label = (f"{r['policy']}, rule {r['rule']}: decisions (final {s['mean']:.3f} +- {s['sd']:.3f}, "
                 f"lowest {s['min']:.3f})")
        ax.plot(xs, r["accuracy_after_location"], color=colour, marker="o", markersize=3, label=label)
        ax.fill_between(xs, r["accuracy_p10_after_location"], r["accuracy_p90_after_location"], color=colour,
                        alpha=0.15, linewidth=0)
        ax.plot(xs, r["permission_accuracy_after_location"], color=colour, linestyle="--", linewidth=1,
                label=f"{r['policy']}, rule {r['rule']}: permissions only")
    first = results[0]
    ax.set_xlabel(f"location ({plural(len(first['contexts']), 'context')} x {plural(first['visits'], 'visit')}, "
                  f"{plural(first['budget'], 'question')} each)")
    ax.set_ylabel("share of decisions right (all contexts x actions)")
    ax.set_ylim(0, 1.02)
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.grid(alpha=0.3)
    ax.set_title(title or f"noise {first['noise']:g}, {plural(first['tours'], 'tour')} (band: 10th-90th percentile)")
    ax.legend(loc="lower right", fontsize=8)
    _save(plt, fig, out)


def _save(plt: Any, fig: Any, out: str | os.PathLike[str]) -> None:
    """Write a figure as PNG and close it; an unwritable path is a NormbotError."""
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=110)
    except OSError as exc:
        raise NormbotError(f"{out}: cannot write the plot: {exc}") from exc
    finally:
        plt.close(fig)


#: How the heat map marks a cell the KB has no answer of its own for (knowledge/table.py's marks):
#: kind -> (the mark after its text, the hatch drawn over it, the legend's words).
_MARKS = {
    "prior": (PRIOR, "///", f"{PRIOR} a new place's prior (no answer of its own yet): the robot decides from it"),
    "inherited": (INHERITED, "...", f"{INHERITED} inherited through is_a (no answer of its own), discounted"),
}


def demo_cells(kb: NormKB) -> tuple[list[str], list[str], dict[tuple[int, int], tuple[Any, str]]]:
    """The P table as `normbot kb show` prints it: its contexts, its actions, and per known cell
    (action index, context index) its interval and kind ("own", "inherited" or "prior"); a cell
    left out is never asked. A new place's prior and an inherited norm are what the robot decides
    from there (found in review: the plot drew them grey, like a norm nobody knows)."""
    from knowledge.table import inherited_table, prior_table

    read = kb.read
    own = read.table("P")
    inherited, prior = inherited_table(read, "P", own=own), prior_table(read, "P")
    contexts = [c for c in read.contexts if c in own or c in inherited or c in prior]
    actions = list(read.actions)
    cells: dict[tuple[int, int], tuple[Any, str]] = {}
    for j, c in enumerate(contexts):
        for i, a in enumerate(actions):
            if a in own.get(c, {}):
                cells[i, j] = (own[c][a], "own")
            elif a in inherited.get(c, {}):
                cells[i, j] = (inherited[c][a][0], "inherited")
            elif a in prior.get(c, {}):
                cells[i, j] = (prior[c][a], "prior")
    return contexts, actions, cells


def plot_demo(kb: NormKB, curve: Sequence[dict[str, Any]], out: str | os.PathLike[str]) -> None:
    """P intervals as a heat map (colour: the interval's midpoint (Bel + Pl) / 2, grey: never
    asked, each cell's text: [Bel, Pl]) beside the learning curve (decision accuracy after each
    location, and a cross at 1 or 0 for each scene prediction right or wrong). A norm known only
    from a new place's prior (`~`) or inherited through is_a (`*`) is coloured by its interval
    too, as the robot decides from it, but paler and hatched, with its mark, as `kb show` marks
    it; the legend under the map says what each means. The curve's legend sits below the axes,
    so no point (a wrong prediction at 0) is hidden under it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np
        from matplotlib.patches import Patch, Rectangle
    except ImportError as exc:  # pragma: no cover - matplotlib is in the plot extra
        raise NormbotError(f"--plot needs matplotlib ({exc}); pip install 'normbot[plot]'") from exc
    contexts, actions, cells = demo_cells(kb)
    mid = np.full((len(actions), len(contexts)), np.nan)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.4), gridspec_kw={"width_ratios": [1.3, 1]})
    for j in range(len(contexts)):
        for i in range(len(actions)):
            iv, kind = cells.get((i, j), (None, ""))
            mark = _MARKS[kind][0] if kind in _MARKS else ""
            if iv is not None:
                mid[i, j] = (iv.bel + iv.pl) / 2
            if kind in _MARKS:  # paler and hatched: a decision the place's own answers have not made yet
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor=(1, 1, 1, 0.45),
                                       edgecolor=(0.25, 0.25, 0.25, 0.55), hatch=_MARKS[kind][1], linewidth=0,
                                       zorder=2))
            ax.text(j, i, format_interval(iv) + mark if iv is not None else "-", ha="center", va="center",
                    fontsize=9, color="black", zorder=3,
                    bbox=dict(boxstyle="round,pad=0.15", facecolor="white", alpha=0.7, linewidth=0) if mark else None)
    cmap = plt.get_cmap("RdYlGn").with_extremes(bad="#dddddd")  # grey: never asked
    im = ax.imshow(np.ma.masked_invalid(mid), cmap=cmap, vmin=0, vmax=1, aspect="auto", zorder=1)
    ax.set_xticks(range(len(contexts)), contexts, rotation=30, ha="right")
    ax.set_yticks(range(len(actions)), actions)
    ax.set_title("learned permissions P: [Bel, Pl] (colour: midpoint)")
    fig.colorbar(im, ax=ax, fraction=0.04, label="(Bel + Pl) / 2")
    kinds = {kind for _, kind in cells.values()}
    legend = [Patch(facecolor=cmap(0.85), edgecolor=(0.25, 0.25, 0.25), hatch=_MARKS[k][1], linewidth=0,
                    alpha=0.6, label=_MARKS[k][2]) for k in _MARKS if k in kinds]
    if len(cells) < len(contexts) * len(actions):
        legend.append(Patch(facecolor="#dddddd", label="- never asked"))
    if legend:
        ax.legend(handles=legend, loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=8, ncol=1,
                  frameon=False)
    xs = range(1, len(curve) + 1)
    acc = [c.get("decision_accuracy") for c in curve]
    if any(a is not None for a in acc):
        bx.plot(xs, acc, marker="o", label="decision accuracy (all rooms)")
    right = [1.0 if c["prediction_correct"] else 0.0 for c in curve]
    bx.scatter(xs, right, marker="x", color="tab:red", label="scene prediction right (1) / wrong (0)")
    bx.set_ylim(-0.05, 1.05)
    bx.set_xlabel("location")
    bx.xaxis.get_major_locator().set_params(integer=True)  # locations are counted: no 1.2
    bx.set_title("learning curve")
    bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, ncol=2, frameon=False)
    bx.grid(alpha=0.3)
    fig.subplots_adjust(bottom=0.3)
    _save(plt, fig, out)


def plot_transfer(results: Sequence[dict[str, Any]], out: str | os.PathLike[str], title: str = "") -> None:
    """A new place's decision accuracy before its first question (0) and after each of its first 9,
    with the prior (solid) and without it (dashed), one colour per result of `agent.transfer.eval_transfer`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 5))
    xs = list(range(0, 10))
    for k, r in enumerate(results):
        colour = f"C{k}"
        name = os.path.basename(str(r["truth"])).rsplit(".", 1)[0]
        for arm, style in (("prior", "-"), ("none", "--")):
            ys = [r["accuracy_before_first_question"][arm], *r["accuracy_after_question"][arm]]
            ax.plot(xs, ys, color=colour, linestyle=style, marker="o", markersize=3,
                    label=f"{name}, noise {r['noise']:g}: {'with the prior' if arm == 'prior' else 'without'}")
    ax.set_xlabel("questions asked in the new place")
    ax.set_ylabel("decision accuracy in the new place")
    ax.set_ylim(0, 1.02)
    ax.set_xticks(xs)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
