"""The unknown-scene threshold against the oracle, draw by draw (issue 17, items 4 and 5).

For each dataset, photo count and seed, `evaluate_scenes` runs the paper's tours (5 categories x
2 visits, --tours of them) and gives the calibrated threshold's new- and known-category accuracy
and the oracle: the single D that, chosen with the test's own labels, balances the two best. The
figure is min(new, known); its gap to the oracle's says how far the calibration is from the best
any single threshold could do. Beside it, the oracle's D chosen on the other half of the tours
(even / odd) and applied to this half: the gap a threshold chosen with test labels has on tours
it was not chosen on, i.e. the in-sample oracle's optimism, the noise floor of the comparison. With --max-photos the second look runs (one more photo per look
while unsure) and the mean number of photos looked at is reported beside it.

Features come from `--cache-dir` (eval scenes' feature cache, filled by the first run), so a
rerun extracts nothing; the forgetting check is skipped (it does not depend on the threshold).

Run: python bench/calibration.py --cache-dir CACHE [--photos 3 5] [--seeds 0 1 2 3 4]
     [--datasets places365_rooms scene15_indoor] [--max-photos 5 [--look-ceiling] [--learn-photos N]]
     [--param name=value ...]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from machine import describe  # noqa: E402

from perception.evaluate import EvalConfig, FeatureCache, evaluate_scenes, no_progress  # noqa: E402

SCENES = ROOT.parent / "shared" / "data" / "scenes"


def _value(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache-dir", required=True, help="eval scenes' feature cache (filled on the first run)")
    ap.add_argument("--datasets", nargs="+", default=["places365_rooms", "scene15_indoor"])
    ap.add_argument("--photos", nargs="+", type=int, default=[3, 5])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--tours", type=int, default=20)
    ap.add_argument("--max-photos", type=int, default=None, help="a second look, up to this many photos")
    ap.add_argument("--look-margin", type=float, default=None)
    ap.add_argument("--look-gap", type=float, default=None)
    ap.add_argument("--look-ceiling", action="store_true",
                    help="instead of the second look, look again exactly while the answer is wrong (the ceiling)")
    ap.add_argument("--learn-photos", type=int, default=0, help="photos more of a place named new, before learning it")
    ap.add_argument("--param", nargs="*", default=[], metavar="NAME=VALUE", help="CBCLPR parameters")
    ap.add_argument("--json", default=None, help="also write every run's figures here")
    args = ap.parse_args()

    from perception.extractors import make_extractor

    params = {k: _value(v) for k, v in (p.split("=", 1) for p in args.param)}
    print(describe())
    extractor = make_extractor()
    cache = FeatureCache(extractor, args.cache_dir)
    print(f"extractor {extractor.name} ({extractor.runtime}); params {params or 'defaults'}; tours {args.tours}"
          + (f"; {'look ceiling' if args.look_ceiling else 'second look'} up to {args.max_photos} photos"
             if args.max_photos else "")
          + (f"; learning look {args.learn_photos}" if args.learn_photos else ""))
    rows, gaps = [], {}
    for ds in args.datasets:
        for photos in args.photos:
            for seed in args.seeds:
                t0 = time.perf_counter()
                cfg = EvalConfig(data_dir=str(SCENES / ds), tours=args.tours, seed=seed, photos=photos,
                                 max_photos=args.max_photos, look_margin=args.look_margin, look_gap=args.look_gap,
                                 look_ceiling=args.look_ceiling, learn_photos=args.learn_photos,
                                 model_params=dict(params), forgetting_check=False)
                r = evaluate_scenes(cfg, cache=cache, progress=no_progress)
                oracle = r["open_set_diagnostics"]["oracle_balanced"]
                o = min(oracle["new_category_accuracy"], oracle["known_category_accuracy"])
                other = r["open_set_diagnostics"]["oracle_other_tours"]
                o_cv = min(other["new_category_accuracy"], other["known_category_accuracy"]) if other else float("nan")
                m = r["min_new_known"]
                gaps.setdefault((ds, photos), []).append(o - m)
                rows.append({"dataset": ds, "photos": photos, "seed": seed, "new": r["new_category_accuracy"],
                             "known": r["known_category_accuracy"], "min": m, "oracle": o, "oracle_other_tours": o_cv,
                             "mean_photos": r["mean_photos"]})
                print(f"{ds:16s} P={photos} seed {seed}: new {r['new_category_accuracy']:.3f} known "
                      f"{r['known_category_accuracy']:.3f} min {m:.3f} | oracle {o:.3f} gap {o - m:+.3f} "
                      f"(on other tours {o_cv:.3f}) | "
                      f"photos {r['mean_photos']:.2f} ({time.perf_counter() - t0:.0f} s)", flush=True)
    print("\nsummary (gap = oracle min - calibrated min; target: mean <= 0.02, every seed <= 0.04)")
    for (ds, photos), g in gaps.items():
        mins = [r["min"] for r in rows if r["dataset"] == ds and r["photos"] == photos]
        looked = [r["mean_photos"] for r in rows if r["dataset"] == ds and r["photos"] == photos]
        cv = [r["oracle"] - r["oracle_other_tours"] for r in rows if r["dataset"] == ds and r["photos"] == photos]
        print(f"{ds:16s} P={photos}: min(new, known) {statistics.mean(mins):.3f}, mean gap {statistics.mean(g):+.3f}, "
              f"worst {max(g):+.3f}, mean photos {statistics.mean(looked):.2f}; the oracle's own D on other "
              f"tours: mean gap {statistics.mean(cv):+.3f}, worst {max(cv):+.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
