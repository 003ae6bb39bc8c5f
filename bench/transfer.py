"""Benchmark a new place's prior (what `normbot eval transfer` measures), with and without it.

    nice python bench/transfer.py [--tours 3] [--noise 0 0.1] [--random 3] [--seed 0]
        [--evidence visual,name,answers] [--no-prior-posterior] [--json OUT] [--plot OUT.png]

Every truth table in scenarios/truth, and `--random` seeded random tables (`random_table`: a few
norm profiles, e.g. quiet, loud and private places, each context a noisy copy of one; names that
share no words, so only the answers speak), at each noise level: leave one context out; the
targets of issue 30 (item 5) checked and printed beside the figures.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from agent.transfer import eval_transfer  # noqa: E402
from dialogue import TruthTable  # noqa: E402
from knowledge import PEPPER_ACTIONS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def random_table(seed: int, *, contexts: int = 8, profiles: int = 3, flip: float = 0.1) -> TruthTable:
    """A seeded random truth table: `profiles` norm profiles (each action permitted with
    probability 0.7, required with 0.15 where permitted), each context a copy of one profile with
    every cell redrawn with probability `flip`; deontically consistent (F = not P, O -> P)."""
    rng = random.Random(seed)

    def cell() -> tuple[bool, bool]:
        p = rng.random() < 0.7
        return p, p and rng.random() < 0.15

    base = [{a: cell() for a in PEPPER_ACTIONS} for _ in range(profiles)]
    norms = {}
    for i in range(contexts):
        prof = base[i % profiles]
        cells = {a: (cell() if rng.random() < flip else prof[a]) for a in PEPPER_ACTIONS}
        norms[f"place{chr(97 + i)}"] = {a: {"P": p, "O": o, "F": not p} for a, (p, o) in _speakable(cells).items()}
    return TruthTable.from_dict({"schema_version": 1, "contexts": norms}, origin=f"random-{seed}")


def _speakable(cells: dict[str, tuple[bool, bool]]) -> dict[str, tuple[bool, bool]]:
    """The cells made decidable by a robot with one speech mode at a time (agent/reasoner.py, rule
    6), as every real table is: staying quiet is always permitted, talking loudly never required,
    and a required quiet mode forbids the louder ones."""
    out = dict(cells)
    out["beQuiet"] = (True, out["beQuiet"][1])
    out["talkLoudly"] = (out["talkLoudly"][0], False)
    if out["beQuiet"][1]:
        out["talkLoudly"], out["talkQuietly"] = (False, False), (False, False)
    elif out["talkQuietly"][1]:
        out["talkLoudly"] = (False, False)
    return out


def targets(r: dict) -> dict[str, bool]:
    b, a, q = r["accuracy_before_first_question"], r["accuracy_after_question"], r["questions_to_all_correct_median"]
    return {"before >= 0.6": b["prior"] >= 0.6,
            "after 3 >= none after 6": a["prior"][2] >= a["none"][5] - 1e-12,
            "questions -30%": q["prior"] <= 0.7 * q["none"],
            "prohibitions <= 2/100": r["prohibitions_on_prior_per_100"] <= 2.0,
            "none against own no": r["prohibitions_against_own_no"]["prior"] == 0,
            "known within 0.005": abs(r["known_accuracy"]["prior"] - r["known_accuracy"]["none"]) <= 0.005,
            "no known decision changed by the prior": r.get("known_decisions_changed_by_prior", 0) == 0,
            "questions not higher": r["questions_in_first_visits"]["prior"] <= r["questions_in_first_visits"]["none"] + 1e-12}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tours", type=int, default=3)
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.1])
    ap.add_argument("--random", type=int, default=3, help="how many seeded random tables (default 3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--evidence", default="visual,name,answers")
    ap.add_argument("--truth", nargs="*", help="table names (default: every scenarios/truth/*.yaml)")
    ap.add_argument("--photos", type=Path, metavar="ROOT",
                    help="the first look from real photos, ROOT/<table name>/<context>/*.jpg, for the tables that "
                    "have a folder there (e.g. ../shared/data/scenes: places365_rooms, scene15_indoor)")
    ap.add_argument("--cache-dir", help="keep each photo's features here for the next run")
    ap.add_argument("--no-prior-posterior", action="store_true",
                    help="the new place's policy without the prior's own chances (its risk kept)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--plot", type=Path, help="OUT.png: one plot per noise level, OUT-noise<E>.png")
    args = ap.parse_args()
    print(describe())
    names = args.truth if args.truth is not None else sorted(p.stem for p in (ROOT / "scenarios" / "truth").glob("*.yaml"))
    tables = [TruthTable.load(ROOT / "scenarios" / "truth" / f"{n}.yaml") for n in names]
    tables += [random_table(1000 + args.seed + k) for k in range(args.random)]
    kinds = tuple(args.evidence.split(","))
    looks = {}
    if args.photos is not None:
        from agent.transfer_photos import first_looks

        tables = [t for t in tables if (args.photos / Path(str(t.origin)).stem).is_dir()]
        for t in tables:
            looks[t.origin] = first_looks(t, args.photos / Path(str(t.origin)).stem, tours=args.tours, seed=args.seed,
                                          cache_dir=args.cache_dir)
    results = []
    print("| table | noise | before 1st q: prior / none | after 3 q: prior (none after 6) | questions to all right: "
          "prior / none | prohibitions on prior /100 | known acc prior / none | q in 3 visits prior / none | targets missed |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for noise in args.noise:
        for truth in tables:
            r = eval_transfer(truth, noise=noise, tours=args.tours, seed=args.seed, kinds=kinds,
                              visual=looks.get(truth.origin),
                              policy_options={"prior_posterior": False} if args.no_prior_posterior else None)
            results.append(r)
            b, a, q = r["accuracy_before_first_question"], r["accuracy_after_question"], r["questions_to_all_correct_median"]
            k, v = r["known_accuracy"], r["questions_in_first_visits"]
            missed = [name for name, ok in targets(r).items() if not ok]
            print(f"| {Path(str(truth.origin)).stem}{' (photos)' if truth.origin in looks else ''} | {noise:g} | {b['prior']:.3f} / {b['none']:.3f} | "
                  f"{a['prior'][2]:.3f} ({a['none'][5]:.3f}) | {q['prior']:g} / {q['none']:g} | "
                  f"{r['prohibitions_on_prior_per_100']:.2f} | {k['prior']:.3f} / {k['none']:.3f} | "
                  f"{v['prior']:.2f} / {v['none']:.2f} | {', '.join(missed) or '-'} |", flush=True)
    print("\nthe prior's beliefs at first sight (Bel(P) or Bel(F) >= 0.5 on a prior alone): mean belief / right (n)")
    for r in results:
        cal = ", ".join(f"{c['mean_belief']:.2f} / {c['right']:.2f} ({c['n']})" for c in r["prior_calibration"])
        print(f"  {Path(str(r['truth'])).stem}, noise {r['noise']:g}: {cal or 'none'}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    if args.plot:
        from agent.plots import plot_transfer

        for noise in args.noise:
            out = args.plot.with_name(f"{args.plot.stem}-noise{noise:g}{args.plot.suffix}")
            plot_transfer([r for r in results if r["noise"] == noise and not str(r["truth"]).startswith("random")], out,
                          title=f"A new place: decision accuracy per question, leave one context out, {args.tours} tours, "
                          f"noise {noise:g}{' (photos)' if looks else ''}")
            print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
