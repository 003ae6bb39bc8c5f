"""Issue 32: scene learning from a person who is sometimes wrong, with and without the doubt
question and the aside gate, on photo folders (the features cached by `--cache-dir`).

    python bench/label_noise.py DATA_DIR [DATA_DIR ...] --cache-dir DIR [--tours 20] [--seeds 0 1]
        [--noise 0 0.1 0.2] [--gates 1.3] [--doubts 1.0] [--guess-margins 0 0.15] [--records run tour none]
        [--rounds 3] [--breakdown]

Prints, per data folder and label noise, new- and known-place accuracy without and with items 1
and 3, the extra questions per place, and the wrong labels caught (perception/noisy.py); with
`--breakdown`, why each revisit changed against the same seed's noise 0 (the round-38 analysis;
`--rounds 1 --records none` is the doubt before round 38). The
forgetting check is off (it measures nothing the labels change here): open-set figures only.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.machine import describe  # noqa: E402
from perception.corrections import NAME_ROUNDS  # noqa: E402
from perception.evaluate import RECORDS, EvalConfig, FeatureCache, evaluate_scenes, no_progress  # noqa: E402
from perception.extractors import make_extractor  # noqa: E402
from perception.noisy import revisit_losses  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data", nargs="+")
    ap.add_argument("--cache-dir", required=True)
    ap.add_argument("--tours", type=int, default=20)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds (photos, order, model, the person's slips)")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.1, 0.2])
    ap.add_argument("--gates", type=float, nargs="+", default=[1.3], help="aside gates to try (x D)")
    ap.add_argument("--doubts", type=float, nargs="+", default=[1.3], help="doubt factors to try (x D; the agent's is DOUBT_FACTOR, 1.0)")
    ap.add_argument("--without-noise", type=float, nargs="*", default=None,
                    help="the label noises to run the variant without items 1 and 3 at (default: every --noise)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--rounds", type=int, default=NAME_ROUNDS,
                    help="names doubted per place at most (1: a name given after a 'no' to a doubt is not doubted)")
    ap.add_argument("--records", nargs="+", default=["run"], choices=RECORDS,
                    help="the robot's record of the person (LabelRecord) with the doubt: run (kept over the tours), "
                         "tour (fresh each tour), none (never wary: the doubt before round 38 when --rounds 1)")
    ap.add_argument("--guess-margins", type=float, nargs="+", default=[0.0],
                    help="the guess margins to try with the doubt and the gate: a 'yes' to a guess within this x D "
                         "of unknown is doubted (CBCLPR.doubt guess_margin); 0: never (the doubt of names alone)")
    ap.add_argument("--breakdown", action="store_true",
                    help="after the table, why each revisit changed against the same seed's and variant's noise 0 "
                         "(perception.noisy.revisit_losses: how its category's first visit was labelled); "
                         "needs 0 among --noise")
    ap.add_argument("--epochs", type=int, default=0,
                    help="the softmax layer's epochs (it labels nothing here: prototype classifier, no forgetting "
                         "check; 0 gives the same new/known figures, faster)")
    args = ap.parse_args()
    print(describe())
    base = EvalConfig(data_dir=args.data[0], tours=args.tours, forgetting_check=False)
    extractor = make_extractor(base.extractor, features=base.features, weights=base.weights, device="cpu")
    cache = FeatureCache(extractor, args.cache_dir)
    rows = []
    traces: dict[tuple[str, int, str, float], list] = {}
    print("| data | seed | noise | variant | new | known | extra q/place | doubts (of right labels) | wrong labels | caught by doubt | kept aside (wrong / right) | learned wrong |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    ep = {"epochs": args.epochs}
    variants = [("without", dict(doubt=False), ep)]
    variants += [(f"doubt {d} + aside {g}" + (f" + guesses {m}" if m else "") + f" + record {rec}",
                  dict(doubt=True, doubt_factor=d, doubt_rounds=args.rounds, guess_margin=m or None, record=rec),
                  {**ep, "aside_gate": g})
                 for g in args.gates for d in args.doubts for m in args.guess_margins for rec in args.records]
    for data, seed, noise in ((d, s, n) for d in args.data for s in args.seeds for n in args.noise):
        for name, kw, params in variants:
            if name == "without" and args.without_noise is not None and noise not in args.without_noise:
                continue
            t0 = time.perf_counter()
            cfg = replace(base, data_dir=data, seed=seed, label_noise=noise, model_params=params,
                          trace=args.breakdown, **kw)
            r = evaluate_scenes(cfg, progress=no_progress, cache=cache)
            lab = r["labelling"]
            if args.breakdown:
                traces[(Path(data).name, seed, name, noise)] = r["trace"]
            rows.append({"data": Path(data).name, "seed": seed, "noise": noise, "variant": name,
                         "new": r["new_category_accuracy"], "known": r["known_category_accuracy"], **lab,
                         "seconds": time.perf_counter() - t0})
            print(f"| {Path(data).name} | {seed} | {noise} | {name} | {r['new_category_accuracy']:.3f} | "
                  f"{r['known_category_accuracy']:.3f} | {lab['extra_questions_per_place']:.3f} | "
                  f"{lab['doubts']} ({lab['doubts_of_right_labels']}) | {lab['wrong_labels']} | "
                  f"{lab['caught_by_doubt']} | {lab['wrong_kept_aside']} / {lab['right_kept_aside']} | "
                  f"{lab['wrong_learned']} |", flush=True)
    if args.breakdown:
        print("\n| data | seed | variant | noise | revisits changed against noise 0 | why (how the category's first visit was labelled) |")
        print("| --- | --- | --- | --- | --- | --- |")
        for (data, seed, name, noise), trace in traces.items():
            clean = traces.get((data, seed, name, 0.0))
            if noise == 0 or clean is None:
                continue
            for why, n in revisit_losses(clean, trace).items():
                print(f"| {data} | {seed} | {name} | {noise} | {n} | {why} |")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
