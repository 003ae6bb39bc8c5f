"""Where the adaptive rule's mean accuracy curve falls, and by what (issue 28, item 2): the
`--trace` of bench/careless.py, and the fall's statistics its table uses.

`trace` prints, for one table, noise and number of visits, where adaptive's mean curve falls most
and by what: the mean curve; the fall split into what the location's answers did under the held
estimates and what the refit that ends the location did; and per tour at that location, the
decisions each moved (right->wrong, right->uncertain, ->right), the oracle's estimated error
(and weight) and rho_P before and after the refit, and the answers that were wrong or
contradicted an earlier one on the same pair. `traced_tour` records one tour of `eval
questions` location by location (the same tour as agent/evaluate.py's run_tour), with two
re-scorings of the same KBs: by the MAP of their own pair posterior, and refraining by the
posterior where a pair's own answers lean no. `bootstrap_fall` gives the largest fall of a
mean curve with its standard error over the tours.
"""

from __future__ import annotations

import math
import random
import statistics
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from refit_support import support  # noqa: E402

from agent.evaluate import tour_start  # noqa: E402
from agent.reasoner import Status, decide, truth_status  # noqa: E402
from agent.thresholds import default_thresholds, policy_thresholds  # noqa: E402
from dialogue import TruthTable, ask_norms, make_policy  # noqa: E402
from knowledge import NormKB  # noqa: E402
from knowledge.estimator import TRUE_IN, state_posterior  # noqa: E402


def largest_fall(curve: list[float]) -> float:
    return max((curve[i] - curve[i + 1] for i in range(len(curve) - 1)), default=0.0)



def _consistent(op: str, answer: bool) -> tuple[bool, bool, bool]:
    """The pair states (blocked, allowed, required) an answer is right in (estimator.TRUE_IN)."""
    return tuple(holds == answer for holds in TRUE_IN[op])  # type: ignore[return-value]


def traced_tour(truth: TruthTable, *, rule: str, seed: int, noise: float, visits: int, budget: int = 3,
                policy: str = "uncertainty") -> list[dict[str, Any]]:
    """One tour of `eval questions` (agent/evaluate.py's run_tour: the same order, policy, oracle
    seed, thresholds and scoring), recorded per location: every pair's decision before the
    location, after its answers (under the held estimates) and after the refit that ends it; the
    oracle's estimated error and weight and both base rates around that refit; the answers heard,
    which were wrong, which contradicted an earlier answer on the same pair. Its "accuracy" is
    run_tour's curve (tests/test_careless_trace.py checks they are the same)."""
    order, human = tour_start(truth, seed=seed, noise=noise, visits=visits)
    kb = NormKB(rule)
    table = default_thresholds()
    chooser = make_policy(policy, seed=seed, thresholds=policy_thresholds(table))
    pairs = [(c, a) for c in truth.contexts for a in truth.actions(c)]
    want = {(c, a): truth_status(truth.answer(c, a, "P"), truth.answer(c, a, "O")) for c, a in pairs}
    state = {(c, a): (0 if want[(c, a)] is Status.BLOCKED else 2 if want[(c, a)] is Status.REQUIRED else 1)
             for c, a in pairs}

    def statuses() -> dict[tuple[str, str], Status]:
        out = {}
        for c in truth.contexts:
            d = decide(kb, {c: 1.0}, default="cautious", thresholds=table)
            out.update({(c, a): d[a].status for a in truth.actions(c)})
        return out

    def rates() -> dict[str, float]:
        est = kb.read.estimates()
        return {"e": est.error("oracle"), "w": est.reliability("oracle"), "rho_P": est.permitted_rate,
                "rho_O": est.obligation_rate}

    refit = kb.refit
    seen: dict[tuple[str, str], list[tuple[bool, bool, bool]]] = {}
    out: list[dict[str, Any]] = []
    now = statuses()
    for k, context in enumerate(order):
        human.set_scene(context)
        kb.add_context(context)
        rec: dict[str, Any] = {"location": k, "context": context, "before": now}

        def traced_refit() -> None:
            rec["answered"], rec["held"], old = statuses(), rates(), kb.read.estimates()
            refit()
            rec["after"], rec["refit"] = statuses(), rates()
            if sum(rec["answered"][p] is not rec["after"][p] for p in pairs) > len(pairs) / 3:
                # item 2: a refit moving more than a third of the decisions, and how much better
                # supported it is (log posterior on the same answers) than the fit it replaced
                rec["gain"] = support(kb, kb.read.estimates()) - support(kb, old)

        kb.refit = traced_refit  # type: ignore[method-assign]  # ask_norms refits once, at the end
        try:
            heard = ask_norms(human, kb, context, chooser, budget=budget, location=f"{context}-{k}", source="oracle")
        finally:
            del kb.refit
        rec["answers"] = []
        for q, x in heard:
            if x is None:
                continue
            fits = _consistent(q.operator, x)
            pair = (q.context, q.action)
            contradicts = any(not any(f and g for f, g in zip(fits, old)) for old in seen.get(pair, ()))
            seen.setdefault(pair, []).append(fits)
            rec["answers"].append({"pair": pair, "op": q.operator, "answer": x, "wrong": not fits[state[pair]],
                                   "contradicts": contradicts})
        now = rec["after"]
        rec["accuracy"] = sum(now[p] is want[p] for p in pairs) / len(pairs)
        # the same KB decided by the MAP of its own pair posterior (the EM's model, its held
        # estimates), as the Bayes references decide: what the thresholds' "uncertain" costs
        tally, est = kb.read.tally(), kb.read.estimates()
        post = {p: state_posterior(tally, est, *p) for p in pairs}
        rec["map"] = sum(max(range(3), key=post[p].__getitem__) == state[p] for p in pairs) / len(pairs)
        # the refraining side by the posterior (a lead for item 2's cliff, decisions re-scored only:
        # the tour's questions are the thresholds'): an uncertain pair whose own answers lean "not
        # permitted" is blocked when P(permitted | its answers) < 0.5 (told is told: never against
        # its own lean); everything else as the thresholds decide
        view = kb.read.view
        rec["refrain_by_posterior"] = sum(
            (Status.BLOCKED if now[p] is Status.UNCERTAIN and view.lean((*p, "P")) == -1
             and sum(post[p][1:]) < 0.5 else now[p]) is want[p] for p in pairs) / len(pairs)
        rec["want"] = want
        out.append(rec)
    return out


def _moves(a: dict, b: dict, want: dict) -> dict[str, int]:
    """How the decisions went from `a` to `b`: changed, right->wrong, right->uncertain, to right."""
    moved = [p for p in a if a[p] is not b[p]]
    return {"moved": len(moved),
            "right_wrong": sum(a[p] is want[p] and b[p] is not want[p] and b[p] is not Status.UNCERTAIN for p in moved),
            "right_uncertain": sum(a[p] is want[p] and b[p] is Status.UNCERTAIN for p in moved),
            "to_right": sum(a[p] is not want[p] and b[p] is want[p] for p in moved)}


def bootstrap_fall(curves: list[list[float]], draws: int = 1000, seed: int = 0) -> dict[str, float]:
    """The largest fall of the mean curve and its spread over the tours: the fall's standard error
    by the bootstrap over tours (`draws` resamples; the largest fall of each resampled mean
    curve), and at the location of the observed largest fall the mean step and its standard error
    (the per-tour steps' sd / sqrt(tours)), so a fall can be told from sampling noise."""
    n, m = len(curves), len(curves[0])
    mean = [statistics.fmean(c[i] for c in curves) for i in range(m)]
    k = max(range(1, m), key=lambda i: mean[i - 1] - mean[i]) if m > 1 else 0
    rng = random.Random(seed)
    falls = []
    for _ in range(draws):
        pick = [curves[rng.randrange(n)] for _ in range(n)]
        falls.append(largest_fall([statistics.fmean(c[i] for c in pick) for i in range(m)]))
    steps = [c[k - 1] - c[k] for c in curves] if k else [0.0]
    return {"fall": largest_fall(mean), "fall_se": statistics.pstdev(falls), "at": k,
            "step_se": statistics.pstdev(steps) / math.sqrt(n) if n > 1 else 0.0}


def trace(truth: TruthTable, name: str, *, noise: float, visits: int, tours: int, seeds: list[int], policy: str,
          per_tour: bool = True) -> dict[str, Any]:
    """Where adaptive's mean curve falls most, and by what: printed, and returned for tests."""
    runs = [traced_tour(truth, rule="adaptive", seed=s + t, noise=noise, visits=visits, policy=policy)
            for s in seeds for t in range(tours)]
    curves = [[r["accuracy"] for r in tour] for tour in runs]
    spread = bootstrap_fall(curves)
    k = spread["at"]
    mean = [statistics.fmean(c[i] for c in curves) for i in range(len(curves[0]))]
    n_pairs = len(runs[0][0]["want"])
    print(f"\n#### trace: {name}, noise {noise:g}, {visits} visits, {len(runs)} tours (seeds {seeds} + 0..{tours - 1})")
    print("mean curve: " + " ".join(f"{x:.3f}" for x in mean))
    print(f"final accuracy {statistics.fmean(c[-1] for c in curves):.3f}; the same KBs decided by the MAP of "
          f"their own pair posterior {statistics.fmean(t[-1]['map'] for t in runs):.3f}")
    refrain = [[r["refrain_by_posterior"] for r in tour] for tour in runs]
    print(f"refraining by the posterior where the pair's own answers lean no (re-scored): final "
          f"{statistics.fmean(c[-1] for c in refrain):.3f}, largest fall {bootstrap_fall(refrain)['fall']:.3f}")
    print(f"largest fall {spread['fall']:.3f} (bootstrap se {spread['fall_se']:.3f}) into location {k} "
          f"(step se {spread['step_se']:.3f})")
    # every location: the mean step split into the answers' part (under the held estimates) and the refit's
    by_answers = [statistics.fmean(sum(t[i]["answered"][p] is t[i]["want"][p] for p in t[i]["want"]) / n_pairs
                                   - (t[i - 1]["accuracy"] if i else sum(t[0]["before"][p] is t[0]["want"][p]
                                                                         for p in t[0]["want"]) / n_pairs)
                                   for t in runs) for i in range(len(mean))]
    by_refit = [statistics.fmean(t[i]["accuracy"] - sum(t[i]["answered"][p] is t[i]["want"][p] for p in t[i]["want"])
                                 / n_pairs for t in runs) for i in range(len(mean))]
    print(f"at location {k}: mean step {-spread['fall']:+.3f} = answers {by_answers[k]:+.3f} + refit {by_refit[k]:+.3f}")
    gains = sorted(r["gain"] for t in runs for r in t if "gain" in r)
    big = len(gains)
    print(f"refits moving more than a third of the decisions at once, whole tours: {big}" + (
        f"; their gain in log posterior over the fit they replaced: min {gains[0]:.3f}, median "
        f"{statistics.median(gains):.3f}, max {gains[-1]:.3f}" if gains else ""))
    if per_tour:
        print("| tour | acc before -> after | answers: moved, r->w, r->u, ->r | refit: moved, r->w, r->u, ->r | "
              "e (w) held -> refit | rho_P | answers wrong / contradicting |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
    rows = []
    for seed_tour, t in zip([s + i for s in seeds for i in range(tours)], runs):
        rec, prev = t[k], t[k - 1]
        a, r = _moves(rec["before"], rec["answered"], rec["want"]), _moves(rec["answered"], rec["after"], rec["want"])
        h, f = rec["held"], rec["refit"]
        wrong = sum(x["wrong"] for x in rec["answers"])
        contra = sum(x["contradicts"] for x in rec["answers"])
        rows.append({"tour": seed_tour, "before": prev["accuracy"], "after": rec["accuracy"], "answers": a, "refit": r,
                     "held": h, "refit_rates": f, "wrong": wrong, "contradicting": contra})
        if per_tour and (a["moved"] or r["moved"]):
            print(f"| {seed_tour} | {prev['accuracy']:.3f} -> {rec['accuracy']:.3f} | {a['moved']}, {a['right_wrong']}, "
                  f"{a['right_uncertain']}, {a['to_right']} | {r['moved']}, {r['right_wrong']}, {r['right_uncertain']}, "
                  f"{r['to_right']} | {h['e']:.3f} ({h['w']:.2f}) -> {f['e']:.3f} ({f['w']:.2f}) | "
                  f"{h['rho_P']:.2f} -> {f['rho_P']:.2f} | {wrong} / {contra} |")
    return {"mean": mean, **spread, "by_answers": by_answers, "by_refit": by_refit, "rows": rows, "big_refits": big}
