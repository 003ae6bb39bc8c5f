"""Is a refit that moves many decisions at once better supported than the fit it replaces?
(issue 28, item 2: "a refit that would move more than a third of the decisions at once is shown
to be better supported (posterior) than the fit it replaces, or not taken").

Random tours under the default `adaptive` rule: 8 contexts whose six actions are each permitted
with probability 0.6, 24 places of three answers, people wrong 20 or 30% of the time, and in
every third tour a person who always lies. After each place the KB refits. Where the refit turns
more than a third of the permission decisions (Bel(P) > 0.5 allowed, Pl(P) < 0.5 blocked, else
not sure), the new estimates' log posterior (the answers' likelihood, each pair's states summed
out, times the documented priors: estimator._em's figure) is compared with the old estimates' on
the same answers. By construction it is never lower: `estimate` keeps the best of its starts, one
of which is the old fit, and EM only climbs from there; this measures that it holds.

Run: python bench/refit_support.py [--seeds 100]
"""

from __future__ import annotations

import argparse
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

from knowledge import PEPPER_ACTIONS, NormKB  # noqa: E402
from knowledge.estimator import Estimates, log_prior  # noqa: E402
from knowledge.problem import Problem, e_step  # noqa: E402


def support(kb: NormKB, est: Estimates) -> float:
    """The log posterior of estimates `est` on the KB's answers now."""
    import numpy as np

    tally = kb.read.tally()
    sources = sorted(tally.claims)
    pairs = sorted(p for p, counts in tally.pairs.items() if counts)
    errors = np.array([est.error(s) for s in sources])
    _, _, logz = e_step(Problem(tally, sources, pairs), errors, est.permitted_rate, est.obligation_rate)
    return float(logz.sum()) + log_prior(est.prior, errors, est.permitted_rate, est.obligation_rate)


def sides(kb: NormKB) -> dict[tuple[str, str], int]:
    out = {}
    for c in kb.read.contexts:
        for a in kb.read.actions:
            iv = kb.read.interval(c, a, "P")
            out[(c, a)] = 1 if iv.bel > 0.5 else (-1 if iv.pl < 0.5 else 0)
    return out


def run(seeds: int, places: int = 24, contexts: int = 8) -> dict[str, object]:
    """{"refits", "large" (moving > 1/3 of the decisions), "less_supported", "margins"}."""
    refits = large = worse = 0
    margins: list[float] = []
    for seed in range(seeds):
        rng = random.Random(seed)
        truth = {(f"c{i}", a): rng.random() < 0.6 for i in range(contexts) for a in PEPPER_ACTIONS}
        noise = rng.choice((0.2, 0.3))
        people = ["ann", "bob"] + (["liar"] if seed % 3 == 0 else [])
        kb = NormKB("adaptive")
        for place in range(places):
            c, who = f"c{rng.randrange(contexts)}", people[place % len(people)]
            for a in rng.sample(PEPPER_ACTIONS, 3):
                said = truth[(c, a)] if who != "liar" else not truth[(c, a)]
                kb.add_answer(c, a, "P", said if who == "liar" or rng.random() >= noise else not said, source=who)
            before, old = sides(kb), kb.read.estimates()
            kb.refit()
            after = sides(kb)
            refits += 1
            if before and sum(before[k] != after[k] for k in before) > len(before) / 3:
                large += 1
                margin = support(kb, kb.read.estimates()) - support(kb, old)
                margins.append(margin)
                worse += margin < -1e-6
    return {"refits": refits, "large": large, "less_supported": worse, "margins": margins}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=100, help="tours (default 100)")
    args = p.parse_args(argv)
    print(describe())
    r = run(args.seeds)
    margins = sorted(r["margins"])  # type: ignore[arg-type]
    low = f"{margins[0]:.3f}" if margins else "-"
    print(f"{r['refits']} refits in {args.seeds} tours; {r['large']} moved more than a third of the decisions at "
          f"once; {r['less_supported']} of those less supported than the fit they replaced (smallest gain in "
          f"log posterior: {low})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
