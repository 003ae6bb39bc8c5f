"""Do the adaptive rule's intervals mean what they say? Reliability diagrams over the truth tables
(issue 28, item 1).

    python bench/norm_calibration.py [--truth paper_contexts ... random8] [--noise 0 0.1 0.2 0.3]
                                     [--visits 4] [--tours 30] [--seeds 0] [--rule adaptive]
                                     [--plot docs/images/norm_calibration.png] [--plot-side all|act|refrain]
                                     [--json OUT]
                                     [--way NAME]  (one of bench/calibration_ways.py's, for the run)

The tours of `eval questions` (agent/evaluate.py: the same order, oracle and policy). After each
location, every norm of the context just visited that has evidence gives four beliefs, each with
the event it is a belief in: Bel(P) in "permitted", Bel(F) = 1 - Pl(P) in "forbidden", Bel(O) in
"obligatory", 1 - Pl(O) in "not obligatory". The beliefs of 0.5 and more (those a decision can
rest on: every threshold is at least 0.5) are binned by tenths, and per bin we report how many,
their mean belief and the share of them that is right on the table. Calibrated means: the share
right is at least the mean belief in every bin (`short`: the largest shortfall, 0 when none;
`big`: the same over the bins holding at least 5% of the beliefs, which small bins of a few
beliefs do not dominate).

`act` and `refrain` split the beliefs by what the robot does on them (issue 28, item 1): Bel(P)
and Bel(O) are what it acts on (allow_bel, require_bel), Bel(F) and 1 - Pl(O) what it refrains
on. Told is told bounds the second: a lone "no" among mostly permitted norms keeps its answer's
weight however rarely such a "no" is right (tests/test_norm_safety.py), so that side can be
surer than right by design; errors there are on the refraining side. `--split` prints a row per
side as well; `--kinds` a row per kind of belief: the event and how many of the norm's own
answers said yes and no to it (e.g. `F 0/1`: Bel(F) of a norm told "not permitted" once), with
how many, the mean belief and the share right, so that a shortfall is traced to its cause.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from careless import SHIPPED, load  # noqa: E402
from machine import describe  # noqa: E402

from agent.evaluate import tour_start  # noqa: E402
from agent.thresholds import default_thresholds, policy_thresholds  # noqa: E402
from dialogue import ask_norms, make_policy  # noqa: E402
from knowledge import NormKB  # noqa: E402

BINS = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0 + 1e-9]


def counts(kb: NormKB, context: str, action: str) -> tuple[int, int, int, int]:
    """How many of the norm's own answers said permitted, not permitted, obligatory, not obligatory."""
    py = pn = oy = on = 0
    for ev in kb.read.evidence_for(context, action, "P"):
        if ev.answer is None:
            continue
        if ev.operator == "O":
            oy, on = oy + ev.answer, on + (not ev.answer)
            py += ev.answer  # an O yes says permitted too
        else:
            yes = ev.answer if ev.operator == "P" else not ev.answer
            py, pn = py + yes, pn + (not yes)
    return py, pn, oy, on


def beliefs(truth, rule: str, *, seed: int, noise: float, visits: int,
            sides: bool = False, policy_name: str = "uncertainty") -> list[tuple[float, bool]] | list[tuple[float, bool, str, str]]:
    """(belief, right) pairs of one tour (module docstring); `sides`: (belief, right, "act" or
    "refrain", the kind of belief: `--kinds`)."""
    order, human = tour_start(truth, seed=seed, noise=noise, visits=visits)
    kb = NormKB(rule)
    policy = make_policy(policy_name, seed=seed, thresholds=policy_thresholds(default_thresholds()))
    out = []
    for k, context in enumerate(order):
        human.set_scene(context)
        kb.add_context(context)
        ask_norms(human, kb, context, policy, budget=3, location=f"{context}-{k}", source="oracle")
        for action in truth.actions(context):
            p, o = kb.read.primary_intervals(context, action)
            tp, to = truth.answer(context, action, "P"), truth.answer(context, action, "O")
            py, pn, oy, on = counts(kb, context, action) if sides else (0, 0, 0, 0)
            for b, right, side, kind in ((p.bel, tp, "act", f"P {py}/{pn}"), (1 - p.pl, not tp, "refrain", f"F {pn}/{py}"),
                                         (o.bel, to, "act", f"O {oy}/{on}"), (1 - o.pl, not to, "refrain", f"not O {on}/{oy}")):
                if b >= 0.5:
                    out.append((b, right, side, kind) if sides else (b, right))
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


def shortfall(rows: list[dict[str, float]], *, share: float = 0.0) -> float:
    """The largest shortfall (mean belief minus share right, 0 when none) over the bins holding at
    least `share` of the beliefs."""
    total = sum(r["n"] for r in rows)
    return max([r["belief"] - r["right"] for r in rows if r["n"] >= share * total] + [0.0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--truth", nargs="+", default=[*SHIPPED, "random8"])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.1, 0.2, 0.3])
    ap.add_argument("--visits", type=int, nargs="+", default=[4])
    ap.add_argument("--tours", type=int, default=30)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--rule", default="adaptive")
    ap.add_argument("--policy", default="uncertainty", help="the question policy (dialogue.POLICIES): uncertainty, check")
    ap.add_argument("--plot", type=Path, metavar="OUT.png")
    ap.add_argument("--plot-side", choices=("all", "act", "refrain"), default="all",
                    help="the beliefs the plot draws: all, those acted on (Bel(P), Bel(O)) or refrained on")
    ap.add_argument("--json", type=Path, metavar="OUT")
    ap.add_argument("--split", action="store_true", help="a row per side too: beliefs acted on, refrained on")
    ap.add_argument("--kinds", action="store_true", help="a row per kind of belief (event, answers yes/no) too")
    ap.add_argument("--way", default=None, help="put one of bench/calibration_ways.py's ways in place for the run")
    args = ap.parse_args()
    if args.way:
        from calibration_ways import use  # imports this module: only when asked

        use(args.way)
    print(describe())
    print(f"way {args.way or 'shipped'}; rule {args.rule}, policy {args.policy}; {args.tours} tours from each seed of {args.seeds}; beliefs >= 0.5 after every location")
    print("| truth | noise | visits | beliefs | bins: mean belief -> share right (n) | short | big |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    results = []
    for name in args.truth:
        truth = load(name)
        for noise in args.noise:
            for visits in args.visits:
                points = [x for s in args.seeds for t in range(args.tours)
                          for x in beliefs(truth, args.rule, seed=s + t, noise=noise, visits=visits, sides=True,
                                                   policy_name=args.policy)]
                split = {"all": [(b, r) for b, r, _, _ in points]}
                for side in ("act", "refrain"):
                    split[side] = [(b, r) for b, r, s_, _ in points if s_ == side]
                row: dict[str, object] = {"truth": name, "noise": noise, "visits": visits}
                for side, pts in split.items():
                    rows = diagram(pts)
                    row[side if side != "all" else "bins"] = rows
                    if side != "all" and not args.split:
                        continue
                    cells = "; ".join(f"{r['belief']:.2f} -> {r['right']:.3f} ({r['n']})" for r in rows)
                    print(f"| {name} | {noise:g} | {visits} | {side} | {cells} | {shortfall(rows):.3f} | "
                          f"{shortfall(rows, share=0.05):.3f} |", flush=True)
                if args.kinds:
                    kinds: dict[str, list[tuple[float, bool]]] = {}
                    for b, r, _, kind in points:
                        kinds.setdefault(kind, []).append((b, r))
                    cells = "; ".join(f"{k}: {sum(b for b, _ in v) / len(v):.2f} -> {sum(r for _, r in v) / len(v):.3f} ({len(v)})"
                                      for k, v in sorted(kinds.items(), key=lambda kv: -len(kv[1]))
                                      if len(v) >= 0.02 * len(points))
                    print(f"| {name} | {noise:g} | {visits} | kinds | {cells} | | |", flush=True)
                    row["kinds"] = {k: {"n": len(v), "belief": sum(b for b, _ in v) / len(v),
                                        "right": sum(r for _, r in v) / len(v)} for k, v in kinds.items()}
                results.append(row)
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
                bins = r["bins" if args.plot_side == "all" else args.plot_side]
                xs = [b["belief"] for b in bins]
                ys = [b["right"] for b in bins]
                ax.plot(xs, ys, marker="o", ms=3, label=f"noise {r['noise']:g}, {r['visits']} visits")
            ax.set_title(name, fontsize=9)
            ax.set_xlabel("belief")
            ax.set_xlim(0.5, 1.0)
            ax.set_ylim(0.3, 1.0)
        axes[0][0].set_ylabel("share right")
        axes[0][-1].legend(fontsize=6, loc="lower right")
        side = {"all": "every belief", "act": "the beliefs acted on", "refrain": "the beliefs refrained on"}[args.plot_side]
        fig.suptitle(f"{args.rule} ({args.way or 'shipped'}): reliability diagram of {side} ({args.tours} tours, "
                     "on or above the line: calibrated)", fontsize=9)
        fig.tight_layout()
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
