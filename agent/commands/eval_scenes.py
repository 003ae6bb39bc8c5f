"""`normbot eval scenes DATA_DIR`: online scene learning (CBCL-PR) measured on photo folders."""

from __future__ import annotations

import argparse
import json
import sys

from normbot.errors import NormbotError


def register_eval(eval_sub: argparse._SubParsersAction) -> None:
    """Add the `scenes` evaluation to the `normbot eval` subcommands."""
    from perception.extractors import DEFAULT_EXTRACTOR, DEFAULT_FEATURES, EXTRACTORS, FEATURES
    from perception.model import GUESS_MARGIN

    p = eval_sub.add_parser(
        "scenes",
        help="measure online scene learning and unknown-scene detection (CBCL-PR)",
        description=(
            "Tours of simulated locations, as in Ayub & Wagner (ICSR 2020). A tour takes K random "
            "categories of DATA_DIR, each visited at V locations, in random order; a location is a "
            "20 s pan clip (40 frames) over P photos of its category, used at no other location. The "
            "model predicts before it learns: a first visit is correct if predicted unknown, a revisit "
            "if predicted the right label. After each tour, held-out photos are classified (forgetting "
            "check) beside an offline classifier trained on the whole tour (upper bound). Prints JSON."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("data_dir", metavar="DATA_DIR", help="folder of <category>/*.jpg photos")
    p.add_argument("--extractor", default=DEFAULT_EXTRACTOR, help=f"feature extractor: {', '.join(EXTRACTORS)}")
    p.add_argument("--features", default=DEFAULT_FEATURES, choices=FEATURES,
                   help="what a frame becomes: the network's pooled vector, the square root of its classifier "
                        "head's class posteriors, or both concatenated")
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="weights file (needed for the *_places365 extractors; nothing is downloaded)")
    p.add_argument("--tours", type=int, default=20, metavar="N", help="number of tours")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (photos, order, model)")
    p.add_argument("--categories", type=int, default=5, metavar="K", help="categories per tour")
    p.add_argument("--visits", type=int, default=2, metavar="V", help="locations per category")
    p.add_argument("--photos", type=int, default=3, metavar="P", help="photos per location")
    p.add_argument("--max-photos", type=int, default=None, metavar="M",
                   help="a second look when unsure: a place has M photos, the first P are looked at, and while "
                        "the clip's evidence is ambiguous (its distance within --look-margin of the threshold, or "
                        "two categories within --look-gap) one more photo is swept, up to M; the figures then "
                        "include mean_photos (docs/perception.md)")
    p.add_argument("--look-margin", type=float, default=None, metavar="F",
                   help="unsure when |distance - D| < F x D (default: perception.looking.SecondLook's)")
    p.add_argument("--look-gap", type=float, default=None, metavar="F",
                   help="unsure when the runner-up category is within F x D of the nearest (default: SecondLook's)")
    p.add_argument("--look-ceiling", action="store_true",
                   help="a diagnostic, not a policy: instead of the second look, look again (up to --max-photos) "
                        "exactly while the answer is wrong, knowing the truth; the most any look policy could give "
                        "at its mean_photos")
    p.add_argument("--learn-photos", type=int, default=0, metavar="N",
                   help="a learning look: once a place is named new, N more of its photos (up to --max-photos) "
                        "are swept before it is learned; counted in mean_photos")
    p.add_argument("--device", default="cpu", help="torch device for the extractor (cpu or cuda)")
    p.add_argument("--distance-threshold", type=float, default=None, metavar="D",
                   help="unknown-scene threshold D; None: calibrated online, see docs/perception.md")
    p.add_argument("--calibration-beta", type=float, default=None, metavar="B",
                   help="operating point of the calibrated D: D = B x median distance between learned "
                        "categories' prototypes; larger B says 'known' more often; None: the value shipped with the "
                        "extractor's statistics (docs/perception.md)")
    p.add_argument("--normalization", default="auto", choices=("auto", "pca_l2", "center_l2", "whiten", "l2"),
                   help="feature normalisation before CBCL-PR (auto: the extractor's shipped one; "
                        "see docs/perception.md)")
    p.add_argument("--calibration", default="geometric", choices=("geometric", "told", "median"),
                   help="how D is calibrated once two categories are learned: beta x sqrt(median between-category "
                        "distance x the clips' split-half distance); told: the same with beta refitted from the "
                        "labels the robot was told; median: beta x the median alone (docs/perception.md)")
    p.add_argument("--classifier", default="prototype", choices=("prototype", "softmax"),
                   help="what labels a known scene: the nearest prototype, or the paper's softmax layer")
    p.add_argument("--label-noise", type=float, default=None, metavar="P",
                   help="a person wrong at rate P (a wrong yes or no to the robot's guess, or a wrong name drawn "
                        "from the other known classes; seeded by --seed): runs twice, without and with the doubt "
                        "question and the aside gate (issue 32), and reports new/known accuracy, the extra "
                        "questions per place and the wrong labels caught (docs/perception.md)")
    p.add_argument("--aside-gate", type=float, default=None, metavar="G",
                   help="with --label-noise: keep a place aside when it lies farther than G x D from its own "
                        "class (default: perception.corrections.ASIDE_GATE)")
    p.add_argument("--guess-margin", type=float, default=None, metavar="M",
                   help="with --label-noise: the run with the doubt also doubts a 'yes' to the robot's own guess when "
                        "the guess was a near thing (its class farther than (1 - M) x D from the clip), as the agent "
                        f"does (None: the agent's default, {GUESS_MARGIN:g}, perception.model.GUESS_MARGIN; 0: names only)")
    p.add_argument("--label-record", default="run", choices=("run", "tour", "none"),
                   help="with --label-noise: the robot's record of the person in the run with the doubt (a label taken "
                        "back makes it doubt more: a wider guess margin, a label insisted on asked once more, as the "
                        "agent does): run, kept over every tour (the robot knows its person); tour, a fresh one each "
                        "tour; none, never wary (docs/perception.md)")
    p.add_argument("--json", default=None, metavar="OUT", help="also write the figures to this JSON file")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="keep every photo's frame features in DIR (keyed by the photo's bytes and the "
                        "extractor's fingerprint): a later run extracts nothing it has seen")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (it is shown on stderr at a terminal: what is being done, and an estimate)")
    p.set_defaults(func=run_scenes)


def run_scenes(args: argparse.Namespace) -> int:
    """Run the evaluation; print the figures as JSON (and write --json OUT)."""
    from dataclasses import replace
    from pathlib import Path

    from normbot.fileio import atomic_write, check_writable
    from perception.evaluate import EvalConfig, evaluate_scenes

    if args.json:  # before the run, not after minutes of it
        check_writable(Path(args.json), NormbotError)

    params: dict[str, float | str] = {}
    if args.classifier != "prototype":
        params["classifier"] = args.classifier
    if args.calibration != "geometric":
        params["calibration"] = args.calibration
    if args.normalization != "auto":
        params["normalization"] = args.normalization
    if args.distance_threshold is not None:
        params["distance_threshold"] = args.distance_threshold
    if args.calibration_beta is not None:
        if not args.calibration_beta > 0:
            raise NormbotError(f"--calibration-beta must be > 0, got {args.calibration_beta}")
        params["calibration_beta"] = args.calibration_beta
    cfg = EvalConfig(
        data_dir=args.data_dir, extractor=args.extractor, features=args.features, weights=args.weights, tours=args.tours,
        seed=args.seed, categories=args.categories, visits=args.visits, photos=args.photos,
        max_photos=args.max_photos, look_margin=args.look_margin, look_gap=args.look_gap,
        look_ceiling=args.look_ceiling, learn_photos=args.learn_photos,
        device=args.device, model_params=params, cache_dir=args.cache_dir,
    )
    if (args.look_ceiling or args.learn_photos) and args.max_photos is None:
        raise NormbotError("--look-ceiling and --learn-photos look at more photos: give --max-photos M too")
    from perception.evaluate import no_progress

    if args.guess_margin is not None and args.label_noise is None:
        raise NormbotError("--guess-margin goes with --label-noise P (the run with the doubt question)")
    if args.label_record != "run" and args.label_noise is None:
        raise NormbotError("--label-record goes with --label-noise P (the run with the doubt question)")
    if args.label_noise is not None:
        result = _with_and_without(replace(cfg, record=args.label_record), args.label_noise, args.aside_gate,
                                   no_progress if args.quiet else None, guess_margin=args.guess_margin)
    else:
        result = evaluate_scenes(cfg, progress=no_progress) if args.quiet else evaluate_scenes(cfg)
    text = json.dumps(result, indent=2, allow_nan=False)
    print(text)
    if args.json:
        with atomic_write(args.json, "w", error=NormbotError) as fh:
            fh.write(text + "\n")
    sys.stdout.flush()
    return 0


def _with_and_without(cfg: "object", noise: float, gate: float | None, progress: "object" = None,
                      guess_margin: float | None = None) -> dict:
    """The label-noise run (issue 32): the same tours and the same person, without and with the
    doubt question and the aside gate; one extraction serves both (the feature cache)."""
    from dataclasses import replace

    from perception.corrections import ASIDE_GATE
    from perception.model import GUESS_MARGIN
    from perception.evaluate import FeatureCache, evaluate_scenes
    from perception.extractors import make_extractor

    if not 0.0 <= noise <= 1.0:
        raise NormbotError(f"--label-noise must be within [0, 1], got {noise}")
    gate = ASIDE_GATE if gate is None else gate
    if not gate > 0:
        raise NormbotError(f"--aside-gate must be > 0, got {gate}")
    guess_margin = GUESS_MARGIN if guess_margin is None else guess_margin  # the agent's default
    if not 0.0 <= guess_margin < 1.0:
        raise NormbotError(f"--guess-margin must be within [0, 1) (0: never), got {guess_margin}")
    extractor = make_extractor(cfg.extractor, features=cfg.features, weights=cfg.weights, device=cfg.device)
    cache = FeatureCache(extractor, cfg.cache_dir)
    kw = {} if progress is None else {"progress": progress}
    plain = evaluate_scenes(replace(cfg, label_noise=noise, doubt=False), cache=cache, **kw)
    robust = evaluate_scenes(replace(cfg, label_noise=noise, doubt=True, guess_margin=guess_margin or None,
                                     model_params={**cfg.model_params, "aside_gate": gate}), cache=cache, **kw)
    keys = ("new_category_accuracy", "known_category_accuracy")
    return {
        "label_noise": noise, "aside_gate": gate, "guess_margin": guess_margin, "label_record": cfg.record,
        "summary": {name: {**{k: r[k] for k in keys}, **r["labelling"]} for name, r in
                    (("without", plain), ("with_doubt_and_aside", robust))},
        "without": plain, "with_doubt_and_aside": robust,
    }
