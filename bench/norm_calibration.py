"""Do the adaptive rule's intervals mean what they say? Reliability diagrams over the truth tables
(issue 28, item 1).

    python bench/norm_calibration.py [--truth paper_contexts ... random8] [--noise 0 0.1 0.2 0.3]
                                     [--visits 4] [--tours 30] [--seeds 0] [--rule adaptive]
                                     [--plot docs/images/norm_calibration.png] [--json OUT]

The tours of `eval questions` (agent/evaluate.py: the same order, oracle and policy). After each
location, every norm of the context just visited that has evidence gives four beliefs, each with
the event it is a belief in: Bel(P) in "permitted", Bel(F) = 1 - Pl(P) in "forbidden", Bel(O) in
"obligatory", 1 - Pl(O) in "not obligatory". The beliefs of 0.5 and more (those a decision can
rest on: every threshold is at least 0.5) are binned by tenths, and per bin we report how many,
their mean belief and the share of them that is right on the table. Calibrated means: the share
right is at least the mean belief in every bin (`short`: the largest shortfall, 0 when none).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from careless import SHIPPED, load  # noqa: E402
from machine import describe  # noqa: E402

from agent.thresholds import default_thresholds, policy_thresholds  # noqa: E402
from dialogue import ask_norms, make_channel, make_policy  # noqa: E402
from knowledge import NormKB  # noqa: E402

BINS = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0 + 1e-9]


def beliefs(truth, rule: str, *, seed: int, noise: float, visits: int) -> list[tuple[float, bool]]:
    """(belief, right) pairs of one tour (module docstring)."""
    rng = random.Random(seed)
    order = [c for c in truth.contexts for _ in range(visits)]
    rng.shuffle(order)
    kb = NormKB(rule)
    policy = make_policy("uncertainty", seed=seed, thresholds=policy_thresholds(default_thresholds()))
    human = make_channel("oracle", truth, error_rate=noise, seed=seed + 7919)
    out = []
    for k, context in enumerate(order):
        human.set_scene(context)
        kb.add_context(context)
        ask_norms(human, kb, context, policy, budget=3, location=f"{context}-{k}", source="oracle")
        for action in truth.actions(context):
            p, o = kb.read.primary_intervals(context, action)
            tp, to = truth.answer(context, action, "P"), truth.answer(context, action, "O")
            for b, right in ((p.bel, tp), (1 - p.pl, not tp), (o.bel, to), (1 - o.pl, not to)):
                if b >= 0.5:
                    out.append((b, right))
    return out


def diagram(points: list[tuple[float, bool]]) -> list[dict[str, float]]:
    rows = []
    for lo, hi in zip(BINS, BINS[1:]):
        inside = [(b, r) for b, r in points if lo <= b < hi]
        if inside:
            rows.append({"from": lo, "to": min(hi, 1.0), "n": len(inside),
                         "belief": sum(b for b, _ in inside) / len(inside),
                         "right": sum(r for _, r in inside) / len(inside)})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--truth", nargs="+", default=[*SHIPPED, "random8"])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.1, 0.2, 0.3])
    ap.add_argument("--visits", type=int, nargs="+", default=[4])
    ap.add_argument("--tours", type=int, default=30)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--rule", default="adaptive")
    ap.add_argument("--plot", type=Path, metavar="OUT.png")
    ap.add_argument("--json", type=Path, metavar="OUT")
    args = ap.parse_args()
    print(describe())
    print(f"rule {args.rule}; {args.tours} tours from each seed of {args.seeds}; beliefs >= 0.5 after every location")
    print("| truth | noise | visits | bins: mean belief -> share right (n) | short |")
    print("| --- | --- | --- | --- | --- |")
    results = []
    for name in args.truth:
        truth = load(name)
        for noise in args.noise:
            for visits in args.visits:
                points = [x for s in args.seeds for t in range(args.tours)
                          for x in beliefs(truth, args.rule, seed=s + t, noise=noise, visits=visits)]
                rows = diagram(points)
                short = max((r["belief"] - r["right"] for r in rows), default=0.0)
                cells = "; ".join(f"{r['belief']:.2f} -> {r['right']:.3f} ({r['n']})" for r in rows)
                print(f"| {name} | {noise:g} | {visits} | {cells} | {max(short, 0.0):.3f} |", flush=True)
                results.append({"truth": name, "noise": noise, "visits": visits, "bins": rows})
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        names = list(dict.fromkeys(r["truth"] for r in results))
        fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.4), squeeze=False)
        for ax, name in zip(axes[0], names):
            ax.plot([0.5, 1], [0.5, 1], color="grey", lw=0.8, ls="--")
            for r in (r for r in results if r["truth"] == name):
                xs = [b["belief"] for b in r["bins"]]
                ys = [b["right"] for b in r["bins"]]
                ax.plot(xs, ys, marker="o", ms=3, label=f"noise {r['noise']:g}, {r['visits']} visits")
            ax.set_title(name, fontsize=9)
            ax.set_xlabel("belief")
            ax.set_xlim(0.5, 1.0)
            ax.set_ylim(0.3, 1.0)
        axes[0][0].set_ylabel("share right")
        axes[0][-1].legend(fontsize=6, loc="lower right")
        fig.suptitle(f"{args.rule}: reliability diagram ({args.tours} tours, on or above the line: calibrated)",
                     fontsize=9)
        fig.tight_layout()
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
