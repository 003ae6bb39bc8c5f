"""Ways to calibrate the adaptive rule's weights, measured side by side (issue 28, items 1-3).

    python bench/calibration_ways.py [--ways now 2sd weak4 weak4-0.75sd prior0.2 upper fewer]
                                     [--truth paper_contexts random8] [--noise 0 0.1 0.2 0.3]
                                     [--tours 10] [--seed 0] [--rule adaptive] [--policy check]

Each way replaces, for the run only, the adaptive rule's prior, `estimator.cautious` (the
error rate the weight of an answer is taken at), or `reliability.norm_interval` (how a norm's
interval is made); nothing is changed in the shipped code:

- now: e one posterior sd above its estimate, prior 1 in 10 worth 10 answers (shipped);
- 2sd: two sd above;  weak4: the prior worth 4 answers;  weak4-0.75sd: worth 4, 0.75 sd (one
  answer of a new person weighs 0.75, as now 0.765);  prior0.2: the prior 1 in 5 worth 10;
- upper: one sd plus (e - 0.1) once e passes the prior's 0.1 (the prior's pull added back);
- fewer: the sd over n (0.1 / e)^2 answers once e passes 0.1 (fewer answers judged the person);
- mean: the weight at e's estimate itself (no sd);  half: half an sd above it;
- posterior, posterior-1.5sd, posterior-2sd, posterior-point (round 38): a norm's interval from
  its posterior odds instead of discounted Dempster (`posterior_interval`): each source's net
  answers carry log((1 - e) / e), e taken at the end of [e - z sd, e + z sd] that weakens the
  interval (z = 1, 1.5, 2, 0), the base rate's logit added only on the side the answers lean to;
  posterior-o: the same, a "yes, obligatory" also tempered by a low rho_O (never below 0.5);
- o-post, o-post-1.5sd: P as shipped, O by posterior-o;
- o-base (rounds 43 and 44): as shipped, then answers that lean "obligatory" combined by
  Dempster's rule with the obligation base rate's "not obligatory", its weight capped at half of
  what would make a tie (`obligations_by_base_rate`);
- informed, informed-post, informed-post-2sd: e's sd taken over the informative answers only
  (those on a pair with more than one answer), with the shipped intervals or `posterior`.

`--policy check` asks with the check policy (dialogue/checks.py) instead of `uncertainty`: a
person found careless early, so the way the weights offset a lagging estimate can be less wide.

Over the tours of `eval questions` (agent/evaluate.py: the same order, oracle and policy) one
line per table and noise: the final accuracy (an uncertain decision is wrong), the largest fall
of the mean accuracy curve, the largest shortfall of the reliability diagram over the bins
holding 5% of the beliefs or more (bench/norm_calibration.py's beliefs, both sides; `act big`:
the same over the beliefs acted on, Bel(P) and Bel(O), bins holding 5% of those), the tours
all correct and their median questions to all correct, and the bins.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from careless import load  # noqa: E402
from machine import describe  # noqa: E402
from norm_calibration import diagram, shortfall  # noqa: E402

import knowledge.estimator as estimator  # noqa: E402
import knowledge.incremental as incremental  # noqa: E402
import knowledge.reliability as rel  # noqa: E402
import knowledge.rules as rules  # noqa: E402
from knowledge.ds import VACUOUS, Interval, fill  # noqa: E402
from agent.evaluate import score_decisions, tour_start  # noqa: E402
from agent.thresholds import default_thresholds, policy_thresholds  # noqa: E402
from dialogue import ask_norms, make_policy  # noqa: E402
from knowledge import NormKB  # noqa: E402


def _cautious(k: float = 1.0, upper: float = 0.0, fewer: float = 0.0, prior_error: float = 0.1):
    def cautious(error: float, answers: float, strength: float) -> float:
        n = answers * min(1.0, prior_error / max(error, 1e-12)) ** fewer
        e = error + k * (error * (1.0 - error) / (strength + n + 1.0)) ** 0.5 + upper * max(0.0, error - prior_error)
        return min(0.5, e)
    return cautious


def _ratio(e: float) -> float:
    """log((1 - e) / e): the log likelihood ratio one answer of a source wrong with probability
    e carries; 0 from e = 0.5 on (a source no better than a coin, or a contrary one, says nothing)."""
    if e >= 0.5:
        return 0.0
    return math.inf if e <= 0.0 else math.log((1.0 - e) / e)


def _sigmoid(x: float) -> float:
    if x == math.inf:
        return 1.0
    if x == -math.inf:
        return 0.0
    return 1.0 / (1.0 + math.exp(-x)) if x >= 0 else math.exp(x) / (1.0 + math.exp(x))


def posterior_interval(z: float = 1.0, temper_o: bool = False):
    """The `posterior` ways: a norm's interval from its posterior odds, e over +- z posterior sd.

    For each source the net answers (yes - no) carry net * log((1 - e) / e); Bel is the posterior
    with every source's e at the end of its box [e - z sd, e + z sd] that weakens the yeses and
    strengthens the noes, Pl the other end (so e's uncertainty widens the interval). An answer with
    a reliability r of its own: e = (1 - r) / (2 - r), the error whose DS weight is r. Told is told:
    the base rate (logit rho, leave one out) is added only where it pushes the way the answers lean
    (temper_o: an O "yes" may also be tempered by a low rho_O, never below 0.5); at a tie it may
    fill either way but the acting bound stays at most 0.5 (a tie is never acted on); all "yes"
    keeps Pl 1, all "no" Bel 0 (nothing said against them); packs fill what is left (ds.fill).
    """
    def norm_interval(key, tally, est, *, base_rate=True, extra=None):
        votes, packs = rel.norm_evidence(key, tally, extra)
        if not votes:
            return packs
        lo = hi = 0.0
        sure_yes = sure_no = False
        yes_only = all(n == 0 for _, n in votes.values())
        no_only = all(y == 0 for y, _ in votes.values())
        strength = est.prior.strength
        for (source, own), (y, n) in votes.items():
            net = y - n
            if net == 0:
                continue
            if own is None:
                e = est.error(source)
                s_est = est.sources.get(source)
                informed = getattr(est, "informed", None)
                answers = (0.0 if s_est is None or not s_est.estimated
                           else informed.get(source, 0) if informed is not None
                           else estimator.judged(e, s_est.contradicted, est.prior))
                sd = (e * (1.0 - e) / (strength + answers + 1.0)) ** 0.5
                e_weak, e_strong = min(0.5, e + z * sd), max(1e-9, e - z * sd)
            else:
                e_weak = e_strong = (1.0 - own) / (2.0 - own)
            weak, strong = _ratio(e_weak), _ratio(e_strong)
            if net > 0:
                if weak == math.inf:
                    sure_yes = True
                else:
                    lo += net * weak
                    hi += net * strong
            else:
                if weak == math.inf:
                    sure_no = True
                else:
                    lo += net * strong
                    hi += net * weak
        if sure_yes and sure_no:
            return VACUOUS
        if sure_yes:
            lo = hi = math.inf
        elif sure_no:
            lo = hi = -math.inf
        side = rel.lean(votes)
        bel, pl = _sigmoid(lo), _sigmoid(hi)
        if base_rate and not (sure_yes or sure_no):
            rho = min(max(est.rate(key[2], leave_out=key[:2]), 1e-9), 1 - 1e-9)
            b = math.log(rho / (1.0 - rho))
            if side == 0:
                bel, pl = min(_sigmoid(lo + b), max(bel, 0.5)), _sigmoid(hi + b)
            elif (b > 0) == (side > 0):
                bel, pl = _sigmoid(lo + b), _sigmoid(hi + b)
            elif temper_o and key[2] == "O" and side > 0:
                bel, pl = max(_sigmoid(lo + b), min(bel, 0.5)), max(_sigmoid(hi + b), min(pl, 0.5))
        if yes_only:
            pl = 1.0
        if no_only:
            bel = 0.0
        iv = Interval.trusted(min(bel, pl), max(bel, pl))
        if packs is not None:
            iv = fill(iv, packs, side)
        return iv
    return norm_interval


def obligations_by_posterior(z: float = 1.0):
    """The `o-post` way: P as shipped (discounted Dempster), O by `posterior_interval` with a
    "yes, obligatory" tempered by a low rho_O (never below 0.5): the lone O "yes" where
    obligations are rare, the acting side's largest shortfall by kind."""
    post = posterior_interval(z, temper_o=True)

    def norm_interval(key, tally, est, *, base_rate=True, extra=None):
        fn = post if key[2] == "O" else _SHIPPED_INTERVAL
        return fn(key, tally, est, base_rate=base_rate, extra=extra)
    return norm_interval


def obligations_by_base_rate(share: float = 0.5):
    """The `o-base` way (round 43): the shipped interval, then a norm's "yes, obligatory" combined
    by Dempster's rule with the obligation base rate's "not obligatory" (weight 1 - 2 rho_O, its
    own norm left out), that weight capped at `share` of the one that would make the norm a tie
    (b* = (m(O) - m(not O)) / (m(O) + m(Theta))): the base rate lowers the belief the robot acts
    on, never outweighs the answers (the lean stays). Only where the answers, weighed, lean
    "obligatory" (m(O) > m(not O); round 43 took the lean by count, and then a weightless "no"
    after one "yes" made a tie and raised Bel(O)); P norms and norms with pack entries as shipped.
    Round 44 shipped this in knowledge/reliability.py, measured it (docs/BENCHMARKS.md "Round
    44") and took it out again: it costs noise 0 on paper_contexts."""

    def norm_interval(key, tally, est, *, base_rate=True, extra=None):
        iv = _SHIPPED_INTERVAL(key, tally, est, base_rate=base_rate, extra=extra)
        if iv is None or key[2] != "O" or not base_rate:
            return iv
        votes, packs = rel.norm_evidence(key, tally, extra)
        if not votes or packs is not None:
            return iv
        own = rel.fuse(votes, est)
        a, c, theta = own.bel, 1.0 - own.pl, own.pl - own.bel
        if a <= c:  # the answers, weighed, do not lean "obligatory" (round 44: their count did, in 43)
            return iv
        b = 1.0 - est.base_support("O", leave_out=key[:2]).pl  # m(not O) of the base support
        b = min(b, share * (a - c) / (a + theta))
        if b <= 0.0:
            return iv
        k = a * b
        m_o, m_not = a * (1 - b) / (1 - k), (c + theta * b) / (1 - k)
        pl = min(1.0 - m_not, iv.pl)
        return Interval.trusted(min(m_o, iv.bel, pl), pl)
    return norm_interval


def _informed_estimate(tally, prior=estimator.Prior(), *, start=None, **kw):
    """The shipped EM, its estimates marked with each source's informative answers: those on a
    pair that has more than one answer (`informed` ways). A lone answer says nothing of whether
    it is wrong, yet counts in the n that e's posterior sd shrinks with (estimator.judged)."""
    out = _SHIPPED_ESTIMATE(tally, prior, start=start, **kw)
    est = out[0] if kw.get("keep") else out
    n: dict[str, int] = {}
    for counts in tally.pairs.values():
        if sum(counts.values()) < 2:
            continue
        for (op, answer, source, own), count in counts.items():
            if own is None and answer is not None:
                n[source] = n.get(source, 0) + count
    object.__setattr__(est, "informed", n)  # for this bench only (Estimates is frozen)
    return out


def _informed_reliability(self, source):
    """Estimates.reliability with e's sd over the informative answers only (`_informed_estimate`)."""
    informed = getattr(self, "informed", None)
    if informed is None:
        return _SHIPPED_RELIABILITY(self, source)
    est = self.sources.get(source) if source is not None else None
    n = informed.get(source, 0) if est is not None and est.estimated else 0
    return estimator.weight(estimator.cautious(self.error(source), n, self.prior.strength))


_SHIPPED_ESTIMATE = rel.estimate
_SHIPPED_RELIABILITY = estimator.Estimates.reliability

#: way -> (error prior, prior strength, cautious[, norm_interval[, informed]])
WAYS = {"now": (0.1, 10.0, None), "2sd": (0.1, 10.0, _cautious(k=2.0)), "weak4": (0.1, 4.0, None),
        "weak4-0.75sd": (0.1, 4.0, _cautious(k=0.75)), "prior0.2": (0.2, 10.0, None),
        "upper": (0.1, 10.0, _cautious(upper=1.0)), "fewer": (0.1, 10.0, _cautious(fewer=2.0)),
        "mean": (0.1, 10.0, _cautious(k=0.0)), "half": (0.1, 10.0, _cautious(k=0.5)),
        "posterior": (0.1, 10.0, None, posterior_interval(1.0)),
        "posterior-point": (0.1, 10.0, None, posterior_interval(0.0)),
        "posterior-2sd": (0.1, 10.0, None, posterior_interval(2.0)),
        "posterior-1.5sd": (0.1, 10.0, None, posterior_interval(1.5)),
        "posterior-o": (0.1, 10.0, None, posterior_interval(1.0, temper_o=True)),
        "informed": (0.1, 10.0, None, None, True),
        "o-post": (0.1, 10.0, None, obligations_by_posterior(1.0)),
        "o-post-1.5sd": (0.1, 10.0, None, obligations_by_posterior(1.5)),
        "o-base": (0.1, 10.0, None, obligations_by_base_rate(0.5)),
        "informed-post": (0.1, 10.0, None, posterior_interval(1.0), True),
        "informed-post-2sd": (0.1, 10.0, None, posterior_interval(2.0), True)}


def use(way: str) -> None:
    """Put `way` in place for this process (WAYS)."""
    error, strength, cautious, *more = WAYS[way]
    interval, informed = (more + [None, False])[:2]
    rules.AdaptiveRule.__init__.__defaults__ = (error, strength, True)
    estimator.cautious = cautious or _SHIPPED
    incremental.cautious = estimator.cautious  # the incremental refit imports it by name
    rel.norm_interval = interval or _SHIPPED_INTERVAL  # rel.intervals and the rule call it by name
    rel.estimate = _informed_estimate if informed else _SHIPPED_ESTIMATE  # the rules call rel.estimate
    estimator.Estimates.reliability = _informed_reliability if informed else _SHIPPED_RELIABILITY


_SHIPPED = estimator.cautious
_SHIPPED_INTERVAL = rel.norm_interval


def tour(truth, *, seed: int, noise: float, visits: int, rule: str,
         policy_name: str = "uncertainty") -> tuple[list, list[float], int | None]:
    """(beliefs as bench/norm_calibration.py takes them, the accuracy after each location, the
    questions to all correct or None) of one tour of `eval questions`."""
    order, human = tour_start(truth, seed=seed, noise=noise, visits=visits)
    kb = NormKB(rule)
    table = default_thresholds()
    policy = make_policy(policy_name, seed=seed, thresholds=policy_thresholds(table))
    points, acc, asked, total = [], [], [], 0
    for k, context in enumerate(order):
        human.set_scene(context)
        kb.add_context(context)
        total += len(ask_norms(human, kb, context, policy, budget=3, location=f"{context}-{k}", source="oracle"))
        acc.append(score_decisions(kb, truth, "cautious", table)[0])
        asked.append(total)
        for action in truth.actions(context):
            p, o = kb.read.primary_intervals(context, action)
            tp, to = truth.answer(context, action, "P"), truth.answer(context, action, "O")
            points += [(b, r, act) for b, r, act in ((p.bel, tp, True), (1 - p.pl, not tp, False), (o.bel, to, True),
                                                     (1 - o.pl, not to, False)) if b >= 0.5]
    return points, acc, next((asked[i] for i, x in enumerate(acc) if x >= 1 - 1e-12), None)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ways", nargs="+", default=list(WAYS), choices=list(WAYS))
    ap.add_argument("--truth", nargs="+", default=["paper_contexts", "random8"])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.1, 0.2, 0.3])
    ap.add_argument("--visits", type=int, default=4)
    ap.add_argument("--tours", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rule", default="adaptive")
    ap.add_argument("--policy", default="uncertainty", help="the question policy: uncertainty or check")
    args = ap.parse_args()
    print(describe())
    print(f"{args.tours} tours from seed {args.seed}, {args.visits} visits; rule {args.rule}, policy {args.policy}")
    print("| way | truth | noise | accuracy | fall | big | act big | all correct | median questions | bins | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for way in args.ways:
        use(way)
        for name in args.truth:
            truth = load(name)
            for noise in args.noise:
                t0 = time.perf_counter()
                runs = [tour(truth, seed=args.seed + t, noise=noise, visits=args.visits, rule=args.rule,
                             policy_name=args.policy)
                        for t in range(args.tours)]
                points = [x for r in runs for x in r[0]]
                curve = [statistics.fmean(r[1][i] for r in runs) for i in range(len(runs[0][1]))]
                fall = max((curve[i] - curve[i + 1] for i in range(len(curve) - 1)), default=0.0)
                reached = [r[2] for r in runs if r[2] is not None]
                rows = diagram([(b, r) for b, r, _ in points])
                act = diagram([(b, r) for b, r, a in points if a])
                cells = "; ".join(f"{r['belief']:.2f} -> {r['right']:.3f} ({r['n']})" for r in rows)
                median = statistics.median(reached) if reached else "-"
                print(f"| {way} | {name} | {noise:g} | {statistics.fmean(r[1][-1] for r in runs):.3f} | {fall:.3f} | "
                      f"{shortfall(rows, share=0.05):.3f} | {shortfall(act, share=0.05):.3f} | {len(reached)}/{len(runs)} | {median} | {cells} | "
                      f"{time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
