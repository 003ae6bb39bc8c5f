"""Pictures of what was learned: the norm table as a heat map, and the learning curve."""

from __future__ import annotations

import os
from typing import Any, Sequence

from knowledge import NormKB
from knowledge.ds import format_interval
from normbot.errors import NormbotError


def plot_demo(kb: NormKB, curve: Sequence[dict[str, Any]], out: str | os.PathLike[str]) -> None:
    """P intervals as a heat map (colour: Bel, hatch: the width of the interval) + the curve."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np
    except ImportError as exc:  # pragma: no cover - matplotlib is in the plot extra
        raise NormbotError(f"--plot needs matplotlib ({exc}); pip install 'normbot[plot]'") from exc
    table = kb.table("P")
    contexts = [c for c in kb.contexts if c in table]
    actions = list(kb.actions)
    bel = np.full((len(actions), len(contexts)), np.nan)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5), gridspec_kw={"width_ratios": [1.3, 1]})
    for j, c in enumerate(contexts):
        for i, a in enumerate(actions):
            iv = table[c].get(a)
            if iv is not None:
                bel[i, j] = (iv.bel + iv.pl) / 2
            ax.text(j, i, format_interval(iv) if iv is not None else "-", ha="center", va="center", fontsize=9,
                    color="black")
    cmap = plt.get_cmap("RdYlGn").copy()
    cmap.set_bad("#dddddd")
    im = ax.imshow(np.ma.masked_invalid(bel), cmap=cmap, vmin=0, vmax=1, aspect="auto")
    ax.set_xticks(range(len(contexts)), contexts, rotation=30, ha="right")
    ax.set_yticks(range(len(actions)), actions)
    ax.set_title("learned permissions P: [Bel, Pl] (colour: midpoint; grey: never asked)")
    fig.colorbar(im, ax=ax, fraction=0.04, label="(Bel + Pl) / 2")
    xs = range(1, len(curve) + 1)
    acc = [c.get("decision_accuracy") for c in curve]
    if any(a is not None for a in acc):
        bx.plot(xs, acc, marker="o", label="decision accuracy (all rooms)")
    right = [1.0 if c["prediction_correct"] else 0.0 for c in curve]
    bx.scatter(xs, right, marker="x", color="tab:red", label="scene prediction right (1) / wrong (0)")
    bx.set_ylim(-0.05, 1.05)
    bx.set_xlabel("location")
    bx.set_title("learning curve")
    bx.legend(loc="lower right", fontsize=8)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=110)
    except OSError as exc:
        raise NormbotError(f"{out}: cannot write the plot: {exc}") from exc
    finally:
        plt.close(fig)
