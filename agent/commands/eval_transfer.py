"""`normbot eval transfer`: a new place's first decisions with and without a prior (leave one context out)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agent.commands import plural


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from agent.evaluate import load_truth
    from agent.transfer import eval_transfer
    from normbot.errors import NormbotError

    from agent.commands.eval import check_run

    check_run(args, min_budget=1, more=((args.look_photos < 1, f"--look-photos >= 1, got {args.look_photos}"),))
    truth = load_truth(args.truth, min_contexts=2)
    from knowledge.prior import EVIDENCE_KINDS, Priors
    from normbot.errors import KnowledgeBaseError

    kinds = tuple(k.strip() for k in args.evidence.split(",") if k.strip())
    try:
        Priors(kinds=kinds)  # its own check of the kinds, before the run rather than after its first context
    except KnowledgeBaseError as exc:
        raise NormbotError(f"--evidence {args.evidence!r}: {exc}") from None
    if not kinds:
        raise NormbotError(f"--evidence: name at least one of {','.join(EVIDENCE_KINDS)}")
    visual = None
    if args.photos is not None:
        from agent.transfer_photos import first_looks

        print(f"first looks from {args.photos}: a scene model per held-out context, from the other contexts' "
              "photos (a minute or so) ...", file=sys.stderr, flush=True)
        visual = first_looks(truth, args.photos, tours=args.tours, seed=args.seed, photos=args.look_photos)
    from agent.thresholds import ThresholdTable

    thresholds = ThresholdTable.load(args.thresholds) if args.thresholds else None
    bar = tqdm(total=args.tours * len(truth.contexts), desc="held-out contexts", disable=not sys.stderr.isatty(),
               leave=False)
    r = eval_transfer(truth, noise=args.noise, tours=args.tours, seed=args.seed, visits=args.visits,
                      budget=args.budget, rule=args.rule, kinds=kinds, thresholds=thresholds, visual=visual,
                      progress=lambda k: bar.update(1))
    bar.close()
    b, a, q = r["accuracy_before_first_question"], r["accuracy_after_question"], r["questions_to_all_correct_median"]
    print(f"{truth.origin}: leave one context out, {plural(len(truth.contexts), 'context')} x "
          f"{plural(args.tours, 'tour')}, noise "
          f"{args.noise:g}, rule {args.rule}, evidence {','.join(kinds)}{' (photos)' if visual else ''}")
    print(f"accuracy in the new place before its first question: prior {b['prior']:.3f}, none {b['none']:.3f}")
    for arm in ("prior", "none"):
        print(f"  after questions 1-9 ({arm}): " + " ".join(f"{x:.2f}" for x in a[arm]))
    print(f"questions until every decision in the new place is right (median; never = {r['max_questions'] + 1}): "
          f"prior {q['prior']:g}, none {q['none']:g}")
    print(f"prohibitions done on a prior alone: {r['prohibitions_on_prior']} of {r['decisions_in_new_place']} decisions "
          f"({r['prohibitions_on_prior_per_100']:.2f} per 100); done against the place's own 'no': "
          f"prior {r['prohibitions_against_own_no']['prior']}, none {r['prohibitions_against_own_no']['none']}")
    cal = ", ".join(f"{c['mean_belief']:.2f} right {c['right']:.2f} (n {c['n']})" for c in r["prior_calibration"])
    print(f"the prior's beliefs (Bel(P) or Bel(F) >= 0.5 on a prior alone, at first sight), mean belief and how often "
          f"right, per bin of 0.1: {cal or 'none'}")
    k = r["known_accuracy"]
    e = r["known_accuracy_end"]
    print(f"accuracy on the known places after the new one's first 3 visits: prior {k['prior']:.3f}, none "
          f"{k['none']:.3f} (at the end: prior {e['prior']:.3f}, none {e['none']:.3f}); known decisions the prior "
          f"changed: {r['known_decisions_changed_by_prior']}; questions in the new place's first 3 visits: prior "
          f"{r['questions_in_first_visits']['prior']:.2f}, none {r['questions_in_first_visits']['none']:.2f}")
    from agent.commands.eval import write_outputs
    from agent.plots import plot_transfer

    write_outputs(args, r, plot_transfer, title=f"{Path(truth.origin).stem}: a new place, noise {args.noise:g}, "
                  f"{plural(args.tours, 'tour')} x {plural(len(truth.contexts), 'held-out context')}")
    return 0


def register_eval(eval_sub: argparse._SubParsersAction) -> None:
    from knowledge.prior import EVIDENCE_KINDS
    from knowledge.rules import DEFAULT_RULE, RULES

    p = eval_sub.add_parser(
        "transfer", help="a new place's first decisions with and without a prior from the places it resembles",
        description="Leave one context out: the robot learns every other context of the table from answers "
        "(wrong with probability --noise), then meets the held-out one, with a prior from the contexts it "
        "resembles (knowledge/prior.py) and without. Reports its decision accuracy before its first question "
        "and after each of its first 9, the questions until every decision there is right, and the "
        "prohibitions done on a prior alone per 100 decisions.")
    p.add_argument("--truth", type=Path, required=True, metavar="FILE",
                   help="a truth table, e.g. scenarios/truth/places365_rooms.yaml")
    p.add_argument("--noise", type=float, default=0.0, help="the human's error rate (default 0)")
    p.add_argument("--tours", type=int, default=5, help="tours per held-out context (default 5)")
    p.add_argument("--seed", type=int, default=0,
                   help="random seed of the tours (their order of places, the simulated human's mistakes, the "
                   "photos of the first looks): the same seed gives the same figures (default %(default)s)")
    p.add_argument("--visits", type=int, default=3, help="visits per known context while learning (default 3)")
    p.add_argument("--budget", type=int, default=3, help="questions per location (default 3)")
    p.add_argument("--rule", choices=list(RULES), default=DEFAULT_RULE, help="the KB's rule (default %(default)s)")
    p.add_argument("--evidence", default=",".join(EVIDENCE_KINDS), metavar="KINDS",
                   help=f"the prior's evidence, comma-separated from {','.join(EVIDENCE_KINDS)} (default: all)")
    p.add_argument("--photos", type=Path, metavar="DIR",
                   help="the new place's first look from real photos: DIR/<context>/*.jpg (e.g. "
                   "../shared/data/scenes/places365_rooms for the places365_rooms table)")
    p.add_argument("--look-photos", type=int, default=3, metavar="N",
                   help="photos in the new place's first look (with --photos; default 3)")
    p.add_argument("--thresholds", type=Path, metavar="FILE",
                   help="the reasoner's per-action thresholds (default agent/thresholds.yaml)")
    p.add_argument("--json", type=Path, metavar="OUT", help="write all figures to OUT as JSON")
    p.add_argument("--plot", type=Path, metavar="OUT.png", help="draw the per-question accuracy curves to OUT.png")
    p.set_defaults(func=_run)
