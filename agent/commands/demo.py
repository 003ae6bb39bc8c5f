"""`normbot demo`: the main job. A scripted tour on the simulated robot, printed as it happens.

It runs scenarios/demo.yaml: Places365 room clips (feature vectors precomputed from the shared
photos and committed, so no photo and no network is needed), a simulated human who answers
from scenarios/truth/places365_rooms.yaml, and a planned behaviour at every location. It
prints the dialogue, the predictions, each location's decisions with reasons, the learned
norm table and a learning curve; `--plot OUT.png` draws the table and the curve.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path


def _run(args: argparse.Namespace) -> int:
    from agent.evaluate import prediction_right, score_decisions
    from agent.report import EchoChannel, TerminalPrinter, print_table
    from agent.session import SessionListener
    from agent.scenario import load_scenario, run_scenario
    from agent.state import StateDir
    from dialogue import TruthTable


    t0 = time.perf_counter()
    if args.plot:
        from agent.plots import check_plot_path

        check_plot_path(args.plot)  # before the tour, not after it: writable, and a format matplotlib draws
    sc = load_scenario(args.scenario)
    sc.settings.setdefault("rule", args.rule)  # the demo's scenario names none: --rule (default adaptive)
    truth = TruthTable.load(sc.path.parent / sc.human["oracle"]) if "oracle" in sc.human else None
    out = sys.stderr if args.json else sys.stdout
    curve: list[dict] = []
    seen: set[str] = set()

    class Curve(SessionListener):
        """The demo's learning curve, a point after each place (and its line, at the terminal)."""

        def started(self, agent) -> None:
            self.kb = agent.kb

        def place_done(self, place, report) -> None:
            point(report, self.kb)

    def point(report, kb) -> None:
        truth_label = next(loc.visit.truth for loc in sc.locations if loc.visit.id == report.id)
        first = truth_label not in seen
        seen.add(truth_label)
        right = bool(prediction_right(report.prediction, truth_label, first))  # nothing guessed: not right
        acc = score_decisions(kb, truth, sc.settings.get("default", "cautious"))[0] if truth else None
        curve.append({"location": report.id, "first_visit": first, "prediction": report.prediction,
                      "prediction_correct": right, "decision_accuracy": acc, "questions": len(report.questions)})
        if not args.json:  # after the printer's outcomes
            tag = "right" if right else "WRONG"
            print(f"  scene prediction {tag} ({'new place: should be unknown' if first else 'revisit'}); "
                  f"decision accuracy over all rooms now {acc:.2f}" if acc is not None else "", file=out)

    with StateDir(args.state) if args.state else contextlib.nullcontext() as state:  # held while it runs
        result = run_scenario(sc, channel_wrap=None if args.json else (lambda ch: EchoChannel(ch, out)), state=state,
                              listeners=[Curve()] if args.json else [TerminalPrinter(out), Curve()])
    elapsed = time.perf_counter() - t0
    new = [c["prediction_correct"] for c in curve if c["first_visit"]]
    known = [c["prediction_correct"] for c in curve if not c["first_visit"]]
    summary = {
        "scenario": sc.name, "locations": len(result.reports), "seconds": round(elapsed, 2),
        "new_category_accuracy": sum(new) / len(new) if new else None,
        "known_category_accuracy": sum(known) / len(known) if known else None,
        "final_decision_accuracy": curve[-1]["decision_accuracy"] if curve else None,
        "questions": sum(c["questions"] for c in curve), "curve": curve, "expectations_failed": result.failures,
    }
    if args.json:
        print(json.dumps(summary))
    elif not curve:
        print(f"all {len(sc.locations)} locations were done in an earlier run with --state {args.state}; "
              "nothing to do (delete that folder to start over)", file=out)
    else:
        print_table(result.kb, out)
        print("\nlearning curve (decision accuracy over every room of the truth table, after each location):",
              file=out)
        print("  " + " ".join(f"{c['decision_accuracy']:.2f}" for c in curve if c["decision_accuracy"] is not None), file=out)
        print(f"\nscene recognition: new places {sum(new)}/{len(new)} said unknown, revisits {sum(known)}/{len(known)} "
              f"named right; {summary['questions']} questions in {len(curve)} location{'s' * (len(curve) != 1)}; "
              f"{elapsed:.1f} s", file=out)
        for f in result.failures:
            print(f"  expectation failed: {f}", file=out)
    if args.plot:
        from agent.plots import plot_demo

        plot_demo(result.kb, curve, args.plot)
        print(f"wrote {args.plot}", file=out)
    return 0 if result.passed else 1


def register(sub: argparse._SubParsersAction) -> None:
    from agent.scenario import SCENARIOS
    from knowledge.rules import DEFAULT_RULE, RULES

    p = sub.add_parser("demo", help="the main job: a scripted tour on the simulated robot (about a second)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--plot", type=Path, metavar="OUT.png", help="draw the learned norms and the learning curve")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout (and nothing else)")
    p.add_argument("--state", type=Path, metavar="DIR", help="keep the session's files in DIR (resumable)")
    p.add_argument("--rule", choices=list(RULES), default=DEFAULT_RULE,
                   help="answer-update rule of the new KB (default adaptive; paper: the paper's rule)")
    p.add_argument("--scenario", type=Path, default=SCENARIOS / "demo.yaml", help=argparse.SUPPRESS)
    p.set_defaults(func=_run)
