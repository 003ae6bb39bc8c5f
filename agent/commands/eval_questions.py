"""`normbot eval questions`: compare question policies with a simulated (oracle) human."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agent.commands import DEFAULT_HELP, POLICY_HELP, plural


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from agent.commands.eval import check_run
    from agent.evaluate import eval_questions, load_truth

    check_run(args)
    truth = load_truth(args.truth)
    from agent.thresholds import ThresholdTable

    thresholds = ThresholdTable.load(args.thresholds) if args.thresholds else None
    bar = tqdm(total=args.tours, desc=f"eval questions: {args.policy} policy, {args.rule} rule: tours", unit="tour",
               disable=args.quiet or not sys.stderr.isatty(), leave=False, dynamic_ncols=True)
    result = eval_questions(truth, policy=args.policy, tours=args.tours, noise=args.noise, visits=args.visits,
                            budget=args.budget, seed=args.seed, default=args.default, rule=args.rule,
                            thresholds=thresholds, progress=lambda k: bar.update(1))
    bar.close()
    q, qp = result["questions_to_all_correct"], result["questions_to_all_permissions_correct"]
    fmt = lambda s: (f"median {s['median']:g}, mean {s['mean']:.1f} questions (reached in {s['reached']:.0%} of tours)"  # noqa: E731
                     if s["median"] is not None else "never reached")
    print(f"policy {args.policy}, rule {args.rule}, noise {args.noise:g}, {plural(args.tours, 'tour')} of "
          f"{plural(result['locations'], 'location')} ({plural(len(truth.contexts), 'context')} x "
          f"{plural(args.visits, 'visit')}, budget {args.budget})")
    curve = " ".join(f"{x:.2f}" for x in result["accuracy_after_location"])
    print(f"decision accuracy after each location: {curve}")
    s = result["final_accuracy_spread"]
    print(f"final decision accuracy: {s['mean']:.3f} (sd {s['sd']:.3f} over tours, lowest {s['min']:.3f}, "
          f"10th percentile {s['p10']:.3f}); permission accuracy: {result['final_permission_accuracy']:.3f}")
    print(f"to all-correct decisions: {fmt(q)}")
    print(f"to all-correct permissions: {fmt(qp)}")
    print(f"prohibitions told 'no': {result['prohibitions_told_no']}; done anyway against the person's answers: "
          f"{result['prohibitions_broken']} (in {result['tours_breaking_a_prohibition']} of {args.tours} tours); "
          f"turned by the person's own later answers: {result['prohibitions_turned']}")
    from agent.commands.eval import write_outputs
    from agent.plots import plot_questions

    write_outputs(args, result, plot_questions, title=f"{Path(truth.origin).stem}: noise {args.noise:g}, "
                  f"{args.tours} tours (band: 10th-90th percentile of the tours)")
    return 0


def register_eval(eval_sub: argparse._SubParsersAction) -> None:
    from dialogue import DEFAULT_POLICY, POLICIES
    from knowledge.rules import DEFAULT_RULE, RULES

    p = eval_sub.add_parser(
        "questions", help="questions a policy needs until the robot decides right (oracle human)",
        description="Random tours of a truth table's contexts with a simulated human who answers from the "
        "table (wrong with probability --noise). After each location the reasoner decides every action in "
        "every context; reports the accuracy curve and the questions asked to reach all-correct decisions.")
    p.add_argument("--truth", type=Path, required=True, metavar="FILE",
                   help="a truth table, e.g. scenarios/truth/paper_contexts.yaml")
    p.add_argument("--policy", choices=list(POLICIES), default=DEFAULT_POLICY, help=POLICY_HELP)
    p.add_argument("--rule", choices=list(RULES), default=DEFAULT_RULE,
                   help="the answer-update rule of each tour's new KB (default %(default)s; paper: the paper's)")
    p.add_argument("--tours", type=int, default=50, help="number of random tours (default 50)")
    p.add_argument("--noise", type=float, default=0.0, help="the human's error rate (default 0)")
    p.add_argument("--visits", type=int, default=4, help="visits per context in a tour (default 4)")
    p.add_argument("--budget", type=int, default=3, help="questions per location (default 3)")
    p.add_argument("--default", choices=["cautious", "permissive"], default="cautious", help=DEFAULT_HELP)
    p.add_argument("--seed", type=int, default=0,
                   help="the first tour's random seed; tour t uses SEED + t (its order of places, the simulated "
                   "human's mistakes, the random policy's picks): the same seed gives the same figures "
                   "(default %(default)s)")
    p.add_argument("--thresholds", type=Path, metavar="FILE",
                   help="the reasoner's per-action thresholds (default agent/thresholds.yaml)")
    p.add_argument("--json", type=Path, metavar="OUT", help="write all figures to OUT as JSON")
    p.add_argument("--plot", type=Path, metavar="OUT.png", help="draw the decision-accuracy curves to OUT.png")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (it is shown on stderr at a terminal: tours done and an estimate)")
    p.set_defaults(func=_run)
