"""Benchmark the question policies with an oracle human (what `normbot eval questions` measures).

    python bench/questions.py [--tours 100]

For each truth table, noise level and tour length: the final decision accuracy and the median
questions to all-correct decisions (and to all-correct permissions), random vs uncertainty.
Targets (issue 5): at noise 0, uncertainty reaches all-correct with >= 30% fewer questions than
random; at noise 0.1 it ends with a higher decision accuracy than random.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from agent.evaluate import eval_questions  # noqa: E402
from agent.scenario import SCENARIOS  # noqa: E402
from dialogue import TruthTable  # noqa: E402


def _q(summary: dict) -> str:
    return "never" if summary["median"] is None else f"{summary['median']:g} ({summary['reached']:.0%})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tours", type=int, default=100)
    ap.add_argument("--truth", nargs="*", default=["paper_contexts", "places365_rooms"])
    args = ap.parse_args()
    print(describe())
    print("| truth | noise | visits | policy | final accuracy | final permission acc. | questions to all-correct "
          "(tours reaching) | to all-correct permissions |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in args.truth:
        truth = TruthTable.load(SCENARIOS / "truth" / f"{name}.yaml")
        for noise in (0.0, 0.1):
            for visits in (4, 8):
                for policy in ("random", "uncertainty"):
                    r = eval_questions(truth, policy=policy, tours=args.tours, noise=noise, visits=visits)
                    print(f"| {name} | {noise:g} | {visits} | {policy} | {r['final_accuracy']:.3f} | "
                          f"{r['final_permission_accuracy']:.3f} | {_q(r['questions_to_all_correct'])} | "
                          f"{_q(r['questions_to_all_permissions_correct'])} |", flush=True)


if __name__ == "__main__":
    main()
