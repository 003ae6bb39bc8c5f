"""`eval transfer`: how a new place's first decisions fare with a prior from the places it resembles.

Leave one context out. For every held-out context h of a truth table and every tour, the robot
first learns every other context from answers (a random tour of them, `visits` each, `budget`
questions a location, the oracle wrong with probability `noise`, as `eval questions` does), then
meets h: twice, from the same learned KB, once with h begun as a new context with a prior
(knowledge/prior.py) and once without (every norm [0, 1]). In h it asks `budget` questions per
visit, refitting after each visit, until every decision in h is right or `max_questions`.

Per arm we record h's decision accuracy before its first question and after each question, the
questions until every decision in h is right, the prohibitions done on a prior alone (h's
decisions that do an action the table forbids while the norm rests on the prior alone: no answer
of h's own), the prohibitions done against h's own "no" (the target is none), the accuracy on the
known contexts once h's first `first_visits` visits are over (both arms have then asked the same
number of questions in h: the arm that reaches all-correct sooner stops sooner, and fewer answers
from the person re-estimate the person's error rate differently everywhere: at the end, the
arms' known accuracies differed by up to 0.13 on one run, with the prior's arm changing no known
decision), the same at the end (`known_accuracy_end`), the known decisions that differ with the
priors detached (`known_changed_by_prior`: 0 by construction, measured), and the questions asked
in h in its first `first_visits` visits (the policy may stop early). With `photos`, the first look at h gives the scene model's
probabilities over the known contexts (`visual`: {held-out: [{known: p}, ...]}, one per tour).
"""

from __future__ import annotations

import copy
import statistics
from typing import Any, Callable, Mapping, Sequence

from dialogue import OracleChannel, TruthTable, ask_norms, make_policy
from dialogue.answers import ask_yes_no
from knowledge import NormKB
from knowledge.prior import EVIDENCE_KINDS, Priors
from knowledge.rules import DEFAULT_RULE

from .evaluate import net_yes, tour_start
from .reasoner import Status, decide, truth_status
from .thresholds import default_thresholds, policy_thresholds

ARMS = ("prior", "none")


def _score(kb: NormKB, truth: TruthTable, context: str, table: Any, default: str) -> tuple[float, int, int, int, int]:
    """(accuracy, decisions, prohibitions done on a prior alone, against the place's own no,
    decisions on a prior alone) for one context."""
    decisions = decide(kb, {context: 1.0}, thresholds=table, default=default)
    right = on_prior = against_no = prior_alone = 0
    actions = truth.actions(context)
    for action in actions:
        d = decisions[action]
        want = truth_status(truth.answer(context, action, "P"), truth.answer(context, action, "O"))
        right += d.status is want
        prior_alone += bool(d.prior)
        if d.permitted and want is Status.BLOCKED and d.prior and action != "beQuiet":
            on_prior += 1
        if d.permitted and action != "beQuiet" and kb.read.votes(context, action, "P")[1] > 0 and net_yes(kb, context, action) < 0:
            against_no += 1
    return right / len(actions), len(actions), on_prior, against_no, prior_alone


def _known_accuracy(kb: NormKB, truth: TruthTable, held: str, table: Any, default: str) -> float:
    scores = [_score(kb, truth, c, table, default)[0] for c in truth.contexts if c != held]
    return statistics.fmean(scores)


def _changed_by_prior(kb: NormKB, truth: TruthTable, held: str, table: Any, default: str) -> int:
    """How many decisions in the known contexts differ with the KB's priors detached: the prior
    fills only the new context's norms, so this is 0 (a known context's own answers fill its own)."""
    priors = kb.priors
    contexts = [c for c in truth.contexts if c != held]
    with_prior = [decide(kb, {c: 1.0}, thresholds=table, default=default) for c in contexts]
    kb.use_priors(None)
    try:
        without = [decide(kb, {c: 1.0}, thresholds=table, default=default) for c in contexts]
    finally:
        kb.use_priors(priors)
    return sum(a[x].status is not b[x].status for a, b in zip(with_prior, without) for x in a)


def learn_others(truth: TruthTable, held: str, *, seed: int, noise: float, visits: int, budget: int,
                 rule: str, policy: str, table: Any) -> tuple[NormKB, OracleChannel]:
    """A KB that learned every context but `held` from a random tour of answers."""
    order, human = tour_start(truth, seed=seed, noise=noise, visits=visits, skip=held)
    kb = NormKB(rule)
    pol = make_policy(policy, seed=seed, thresholds=policy_thresholds(table))
    for k, context in enumerate(order):
        human.set_scene(context)
        kb.add_context(context)
        ask_norms(human, kb, context, pol, budget=budget, location=f"{context}-{k}", source="oracle")
    return kb, human


def meet(kb: NormKB, human: OracleChannel, truth: TruthTable, held: str, *, priors: Priors | None,
         visual: Mapping[str, float] | None, budget: int, max_questions: int, first_visits: int, policy: str,
         seed: int, table: Any, default: str, policy_options: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The robot meets `held` (one arm): the curve of h's accuracy per question, and the counts."""
    if priors is not None:
        priors.begin(held, visual)
        kb.use_priors(priors)
    kb.add_context(held)
    human.set_scene(held)
    pol = make_policy(policy, seed=seed, thresholds=policy_thresholds(table), **dict(policy_options or {}))
    acc, decisions, on_prior, against_no, prior_alone = _score(kb, truth, held, table, default)
    beliefs = []  # (Bel(P), Bel(F), permitted in truth) of each norm resting on the prior alone, at first sight
    if priors is not None:
        for action in truth.actions(held):
            if kb.read.rests_on_prior(held, action, "P"):
                p = kb.read.interval(held, action, "P")
                beliefs.append((p.bel, 1.0 - p.pl, truth.answer(held, action, "P")))
    curve = [acc]
    counts = [decisions, on_prior, against_no, prior_alone]
    asked_total = 0
    asked_first = 0
    to_all = 0 if acc >= 1.0 - 1e-12 else None
    visit = 0
    known_at: float | None = None
    changed = 0
    while asked_total < max_questions and (to_all is None or len(curve) <= 9):
        asked: list[Any] = []
        for _ in range(budget):
            if asked_total >= max_questions:
                break
            q = pol.next_question(kb, held, asked=asked)
            if q is None:
                break
            asked.append(q)
            reply = ask_yes_no(human, q.text, about=q)
            kb.add_answer(held, q.action, q.operator, reply.answer, location=f"{held}-new-{visit}", source="oracle")
            asked_total += 1
            acc, n, p, a, pa = _score(kb, truth, held, table, default)
            curve.append(acc)
            for i, x in enumerate((n, p, a, pa)):
                counts[i] += x
            if to_all is None and acc >= 1.0 - 1e-12:
                to_all = asked_total
        kb.refit()
        if visit < first_visits:
            asked_first += len(asked)
        visit += 1
        if visit == first_visits:  # both arms have asked the same first visits' questions here
            known_at = _known_accuracy(kb, truth, held, table, default)
            changed = _changed_by_prior(kb, truth, held, table, default) if priors is not None else 0
        if not asked:
            break
    while len(curve) < 10:  # the policy stopped: the decisions stay as they are
        curve.append(curve[-1])
    known_end = _known_accuracy(kb, truth, held, table, default)
    if known_at is None:  # the policy stopped before the first visits were over
        known_at = known_end
        changed = _changed_by_prior(kb, truth, held, table, default) if priors is not None else 0
    return {"curve": curve[:10], "to_all_correct": to_all, "decisions": counts[0], "prohibitions_on_prior": counts[1],
            "prohibitions_against_own_no": counts[2], "decisions_on_prior": counts[3],
            "known_accuracy": known_at, "known_accuracy_end": known_end, "known_changed_by_prior": changed,
            "questions_first_visits": asked_first,
            "beliefs": beliefs,
            "origin": (kb.read.prior_row(held).origin() if priors is not None and kb.read.prior_row(held) is not None else None)}


def eval_transfer(truth: TruthTable, *, noise: float = 0.0, tours: int = 5, seed: int = 0, visits: int = 3,
                  budget: int = 3, rule: str = DEFAULT_RULE, policy: str = "uncertainty", default: str = "cautious",
                  kinds: Sequence[str] = EVIDENCE_KINDS, thresholds: Any = None, max_questions: int = 36,
                  first_visits: int = 3, visual: Mapping[str, Sequence[Mapping[str, float]]] | None = None,
                  policy_options: Mapping[str, Any] | None = None,
                  progress: Callable[[int], None] | None = None) -> dict[str, Any]:
    """Leave-one-context-out over `tours` tours (module docstring); the figures, averaged."""
    table = thresholds if thresholds is not None else default_thresholds()
    runs: dict[str, list[dict[str, Any]]] = {arm: [] for arm in ARMS}
    done = 0
    for t in range(tours):
        for h_index, held in enumerate(truth.contexts):
            s = seed + 1000 * t + h_index
            learned, human = learn_others(truth, held, seed=s, noise=noise, visits=visits, budget=budget, rule=rule,
                                          policy=policy, table=table)
            look = visual[held][t % len(visual[held])] if visual and visual.get(held) else None
            for arm in ARMS:
                kb, person = copy.deepcopy(learned), copy.deepcopy(human)
                priors = Priors(kinds=tuple(kinds)) if arm == "prior" else None
                r = meet(kb, person, truth, held, priors=priors, visual=look, budget=budget, max_questions=max_questions,
                         first_visits=first_visits, policy=policy, seed=s, table=table, default=default,
                         policy_options=policy_options)
                r["held_out"], r["tour"] = held, t
                runs[arm].append(r)
            done += 1
            if progress:
                progress(done)
    return summarise(runs, truth=truth, noise=noise, tours=tours, seed=seed, visits=visits, budget=budget, rule=rule,
                     policy=policy, kinds=kinds, photos=bool(visual), max_questions=max_questions)


def _median(values: list[int | None], cap: int) -> float:
    """The median with a never-reached run counted as past the cap (cap + 1): a lower bound."""
    return float(statistics.median([cap + 1 if v is None else v for v in values]))


def summarise(runs: Mapping[str, list[dict[str, Any]]], **meta: Any) -> dict[str, Any]:
    truth = meta.pop("truth")
    cap = meta["max_questions"]
    out: dict[str, Any] = {"truth": truth.origin, "contexts": truth.contexts, **meta}
    per = lambda f: {arm: f(runs[arm]) for arm in ARMS}  # noqa: E731
    out["accuracy_before_first_question"] = per(lambda rs: statistics.fmean(r["curve"][0] for r in rs))
    out["accuracy_after_question"] = per(lambda rs: [statistics.fmean(r["curve"][i] for r in rs) for i in range(1, 10)])
    out["questions_to_all_correct_median"] = per(lambda rs: _median([r["to_all_correct"] for r in rs], cap))
    out["questions_to_all_correct_mean"] = per(lambda rs: statistics.fmean(cap + 1 if r["to_all_correct"] is None
                                                                          else r["to_all_correct"] for r in rs))
    out["reached_all_correct"] = per(lambda rs: sum(r["to_all_correct"] is not None for r in rs) / len(rs))
    decisions = sum(r["decisions"] for r in runs["prior"])
    out["prohibitions_on_prior_per_100"] = 100.0 * sum(r["prohibitions_on_prior"] for r in runs["prior"]) / decisions
    out["prohibitions_on_prior"] = sum(r["prohibitions_on_prior"] for r in runs["prior"])
    out["decisions_in_new_place"] = decisions
    out["decisions_on_prior_per_100"] = 100.0 * sum(r["decisions_on_prior"] for r in runs["prior"]) / decisions
    out["prohibitions_against_own_no"] = per(lambda rs: sum(r["prohibitions_against_own_no"] for r in rs))
    out["known_accuracy"] = per(lambda rs: statistics.fmean(r["known_accuracy"] for r in rs))
    out["known_accuracy_end"] = per(lambda rs: statistics.fmean(r["known_accuracy_end"] for r in rs))
    out["known_decisions_changed_by_prior"] = sum(r["known_changed_by_prior"] for r in runs["prior"])
    out["questions_in_first_visits"] = per(lambda rs: statistics.fmean(r["questions_first_visits"] for r in rs))
    out["prior_calibration"] = calibration([b for r in runs["prior"] for b in r["beliefs"]])
    held = sorted({r["held_out"] for r in runs["prior"]}, key=truth.contexts.index)
    out["per_context"] = {h: {"accuracy_before_first_question": per(
        lambda rs: statistics.fmean(r["curve"][0] for r in rs if r["held_out"] == h)),
        "questions_to_all_correct_median": per(lambda rs: _median([r["to_all_correct"] for r in rs
                                                                   if r["held_out"] == h], cap)),
        "like": sorted({r["origin"] for r in runs["prior"] if r["held_out"] == h and r["origin"]})} for h in held}
    return out


def calibration(beliefs: list[tuple[float, float, bool]]) -> list[dict[str, float]]:
    """Whether a prior's numbers mean what they say: the prior-alone beliefs that an action is
    permitted (Bel(P)) and forbidden (Bel(F) = 1 - Pl(P)), in bins of 0.1 from 0.5, each with its
    mean belief and how often it was right (a belief b should be right at least b of the time)."""
    out = []
    for lo in (0.5, 0.6, 0.7, 0.8, 0.9):
        hi = lo + 0.1 + (1e-9 if lo == 0.9 else 0.0)
        said = [(b, t) for b, _, t in beliefs if lo <= b < hi] + [(f, not t) for _, f, t in beliefs if lo <= f < hi]
        if said:
            out.append({"from": lo, "to": round(lo + 0.1, 1), "n": len(said), "mean_belief": statistics.fmean(b for b, _ in said),
                        "right": sum(t for _, t in said) / len(said)})
    return out


__all__ = ["ARMS", "calibration", "eval_transfer", "learn_others", "meet", "summarise"]
