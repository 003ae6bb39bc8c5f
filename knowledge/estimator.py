"""The estimator: how often is each source wrong? EM over the answers (Dawid & Skene), with the
model, the prior and the restarts described in reliability.py's docstring.

`estimate(tally, prior, start=...)` runs EM from the documented prior (and the restarts below),
and from the estimates of the last refit (`start`), and keeps the fixed point of the highest
posterior. Its cost is one pass over the (context, action) pairs per iteration, whatever the
number of answers (they are counts, see tally.py): flat in history.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from normbot.errors import KnowledgeBaseError

from .ds import Interval
from .problem import TRUE_IN, Problem, _fixed_error, _numpy, e_step, whole_problem
from .tally import NormKey, Tally

#: Pair states: blocked (not P), allowed (P, not O), required (P and O).
STATES: tuple[str, ...] = ("blocked", "allowed", "required")
MIN_ERROR = 1e-6  # an estimate never reaches 0: a source is never infallible by inference
MAX_ERROR = 1.0 - MIN_ERROR  # nor 1 (a source wrong more often than right is one that answers the opposite)
#: The prior share of sources who answer the opposite of what holds (who hear "forbidden" for
#: "permitted", or lie): the prior on e is the mixture (1 - CONTRARY) Beta(a + 1, b - a + 1) +
#: CONTRARY Beta(b - a + 1, a + 1), the documented careful prior and its mirror (`log_prior`).
CONTRARY = 0.01


@dataclass(frozen=True)
class Prior:
    """What is assumed before any answer (see the module docstring): a source is wrong with
    probability `error`, a belief worth `strength` answers; Beta priors of rho_P and rho_O."""

    error: float = 0.1
    strength: float = 10.0
    permitted: tuple[float, float] = (1.0, 1.0)
    obligatory: tuple[float, float] = (1.0, 3.0)

    def __post_init__(self) -> None:
        if not 0.0 < self.error < 0.5:
            raise KnowledgeBaseError(f"the prior error rate must be in (0, 0.5), got {self.error}")
        if not self.strength > 0.0:
            raise KnowledgeBaseError(f"the prior strength must be > 0 answers, got {self.strength}")
        for name in ("permitted", "obligatory"):
            a, b = getattr(self, name)
            if not (a > 0 and b > 0):
                raise KnowledgeBaseError(f"the {name} Beta prior needs two numbers > 0, got {(a, b)}")

    @property
    def reliability(self) -> float:
        """The weight of one answer of a source nothing is known about yet (`weight` of
        `cautious` e: 0.765 for e = 0.1 worth 10 answers)."""
        return weight(cautious(self.error, 0, self.strength))


def cautious(error: float, answers: float, strength: float) -> float:
    """The error rate one posterior standard deviation above its estimate (the Beta posterior's
    mean `error`, `strength + answers` pseudo-counts): the uncertainty of e widens the interval
    (issue 28, item 1). Early on the estimate lags a careless person (the prior says 1 in 10);
    the weights of the mean made beliefs surer than right (docs/BENCHMARKS.md)."""
    return min(0.5, error + (error * (1.0 - error) / (strength + answers + 1.0)) ** 0.5)


def judged(error: float, contradicted: float, prior: Prior) -> float:
    """How many answers a source's estimate rests on, from what the estimate keeps (and the
    snapshot stores): the M-step's e = (a + wrong) / (b + n) read backwards."""
    a, b = prior.error * prior.strength, prior.strength
    return max((a + contradicted) / max(error, MIN_ERROR) - b, 0.0)


def weight(error: float) -> float:
    """The weight of a simple support for one answer of a source wrong with probability `error`:
    w = (1 - 2e) / (1 - e), so that 1 - w = e / (1 - e) and Dempster's rule over such answers
    keeps the plausibility ratio Pl(A) / Pl(not A) equal to the Bayesian odds of A under a flat
    prior, ((1 - e) / e) ** (yes - no): the flat posterior lies in [Bel, Pl], and Bel is at most
    the posterior (reliability.py). (The earlier r = 1 - 2e, Shafer's discount of a source that
    guesses when unreliable, gave two agreeing answers of e = 0.3 Bel 0.64 where the posterior is
    0.84; issue 28.) 0 from e = 0.5 on: a source no better than a coin says nothing.
    """
    return max(0.0, (1.0 - 2.0 * error) / (1.0 - error)) if error < 0.5 else 0.0


class SourceEstimate(NamedTuple):
    """One source as the KB sees it: how many answers, how often it is estimated wrong."""

    source: str
    answers: int  # yes/no answers (an "I don't know" is not one)
    unknown: int  # "I don't know" answers
    error: float  # estimated probability that one of its answers is wrong
    reliability: float  # weight(cautious(error)): the weight its answers get
    contradicted: float  # expected number of its answers that are wrong, under the estimate
    fixed: int  # answers recorded with a reliability of their own (not estimated)
    # False for a source with no yes/no answer of its own to judge (only "I don't know", only
    # answers with their own reliability, or first heard since the last refit): its error is the prior's
    estimated: bool = True

    def to_dict(self) -> dict[str, float | int | bool]:
        return {"answers": self.answers, "unknown": self.unknown, "error": self.error,
                "reliability": self.reliability, "contradicted": self.contradicted, "fixed": self.fixed,
                "estimated": self.estimated}


@dataclass(frozen=True)
class Estimates:
    """The EM's result: every source's estimate and the two base rates."""

    sources: dict[str, SourceEstimate]
    permitted_rate: float
    obligation_rate: float
    prior: Prior
    iterations: int = 0
    latest_source: str | None = None  # who gave the last answer (the one talking now)
    posterior: dict[NormKey, float] = field(default_factory=dict)  # P(norm holds), the EM's last E-step
    obligations_asked: frozenset[NormKey] = frozenset()
    permission_norms: int = 0  # how many P norms rho_P is taken over
    log_posterior: float = 0.0  # of the answers under these estimates (what picks among EM's fixed points)
    #: `obligation_base` as computed once (or read from a snapshot's head, which has it without
    #: every pair's posterior read): a field, so that a copy over the same posteriors
    #: (`dataclasses.replace`, the incremental refit's) has it too
    obligation_sum: float | None = field(default=None, compare=False, repr=False)

    def error(self, source: str | None) -> float:
        """The estimated error rate of `source`; the prior's for a source not seen yet."""
        est = self.sources.get(source) if source is not None else None
        return self.prior.error if est is None else est.error

    def reliability(self, source: str | None) -> float:
        """The weight of one of `source`'s answers: `weight` of its `cautious` error rate."""
        est = self.sources.get(source) if source is not None else None
        e = self.error(source)
        answers = judged(e, est.contradicted, self.prior) if est is not None and est.estimated else 0.0
        return weight(cautious(e, answers, self.prior.strength))

    def rate(self, op: str, leave_out: tuple[str, str] | None = None) -> float:
        """rho_P (op "P") or rho_O ("O"), leaving out the norm of (context, action) `leave_out`."""
        if op == "P":
            (a, b), rate, keys = self.prior.permitted, self.permitted_rate, None
        else:
            (a, b), rate, keys = self.prior.obligatory, self.obligation_rate, self.obligations_asked
        if leave_out is None:
            return rate
        key = (*leave_out, op)
        p = self.posterior.get(key)
        if p is None or (keys is not None and key not in keys):
            return rate
        if op == "P":
            n = self.permission_norms
            total = rate * (a + b + n) - a  # the sum of the posteriors
            return (a + total - p) / (a + b + n - 1)
        # rho_O = (a + sum P(required)) / (a + b + sum P(permitted)) over the asked obligations
        # (the M-step): this pair's two posteriors out of both sums
        permitted = self.posterior.get((*leave_out, "P"), p)
        base = self.obligation_base
        total = rate * (a + b + base) - a
        return min(max((a + total - p) / (a + b + base - permitted), 0.0), 1.0)

    @property
    def obligation_base(self) -> float:
        """The expected number of permitted pairs among those whose obligation was asked: the
        denominator of rho_O's M-step, for its leave-one-out (`rate`); computed once
        (`obligation_sum`)."""
        if self.obligation_sum is None:
            # fsum: exactly rounded, so the same whatever order the set gives (its order follows
            # the strings' hashes, which change from one process to the next)
            object.__setattr__(self, "obligation_sum", math.fsum(
                self.posterior.get((c, a, "P"), 0.0) for c, a, _ in self.obligations_asked))
        return self.obligation_sum  # type: ignore[return-value]

    def base_support(self, op: str, leave_out: tuple[str, str] | None = None) -> Interval:
        """The base rate as a simple support function for primary norm `op` (P or O), its rate
        taken over the other norms than (context, action) `leave_out`."""
        rho = self.rate(op, leave_out)
        return Interval.simple_support(True, 2 * rho - 1) if rho >= 0.5 else Interval.simple_support(False, 1 - 2 * rho)

    def to_dict(self) -> dict[str, object]:
        return {"sources": {s: e.to_dict() for s, e in self.sources.items()},
                "permitted_rate": self.permitted_rate, "obligation_rate": self.obligation_rate,
                "prior": {"error": self.prior.error, "strength": self.prior.strength}}


def answer_error(est: Estimates, source: str, own: float | None) -> float:
    """The error rate one recorded answer is weighed at: its source's estimate, or (an answer
    given with its own reliability) that reliability's, kept off 0 and 1 for the logs."""
    e = est.error(source) if own is None else _fixed_error(own)
    return min(max(e, 1e-12), 1 - 1e-12)


def _log_error_prior(prior: Prior, e: "Any") -> "Any":
    """log of the prior density of error rates `e` (an array), up to a constant: the careful
    Beta and, with weight CONTRARY, its mirror (both have the same normaliser)."""
    np = _numpy()
    a, b = prior.error * prior.strength, prior.strength
    careful = a * np.log(e) + (b - a) * np.log(1.0 - e)
    if CONTRARY <= 0.0:
        return careful
    contrary = (b - a) * np.log(e) + a * np.log(1.0 - e)
    return np.logaddexp(math.log1p(-CONTRARY) + careful, math.log(CONTRARY) + contrary)


def m_error(prior: Prior, wrong: "Any", answers: "Any", error: "Any") -> "Any":
    """The M-step of the error rates: each source's expected wrong answers `wrong` among its
    `answers`, its current rate `error` (arrays). The prior is a mixture (CONTRARY), so the step
    is EM's over which part a source comes from too: r, the posterior share of the mirror at the
    current rate, turns the careful prior's pseudo-counts (a wrong, b - a right) towards the
    mirror's (b - a wrong, a right); with CONTRARY 0 it is e = (a + wrong) / (b + answers).
    Shared with the incremental refit (incremental.py), so both take the same step."""
    np = _numpy()
    a, b = prior.error * prior.strength, prior.strength
    e = np.clip(np.asarray(error, dtype=float), MIN_ERROR, MAX_ERROR)
    if CONTRARY > 0.0:
        careful = math.log1p(-CONTRARY) + a * np.log(e) + (b - a) * np.log(1.0 - e)
        contrary = math.log(CONTRARY) + (b - a) * np.log(e) + a * np.log(1.0 - e)
        r = np.exp(contrary - np.logaddexp(careful, contrary))
        a = a * (1.0 - r) + (b - a) * r
    return np.clip((a + wrong) / (b + answers), MIN_ERROR, MAX_ERROR)


def log_prior(prior: Prior, error: "Any", rp: float, ro: float) -> float:
    """The priors (the M-step's): what `_em` adds to the log likelihood. The error rates' is the
    careful Beta mixed with its mirror (`CONTRARY`, `m_error`)."""
    np = _numpy()
    e = np.clip(np.asarray(error, dtype=float), MIN_ERROR, MAX_ERROR)
    out = float(_log_error_prior(prior, e).sum())
    return out + (prior.permitted[0] * math.log(rp) + prior.permitted[1] * math.log(1 - rp)
                  + prior.obligatory[0] * math.log(ro) + prior.obligatory[1] * math.log(1 - ro))


#: A restart whose iterate comes this close (in every error rate and both base rates) to a fixed
#: point already found has joined that point's basin: it would end there, no better (`_em`).
_JOINED = 1e-4


def _em(problem: Problem, sources: list[str], prior: Prior, start: dict[str, float], max_iterations: int,
        tol: float, rates: tuple[float, float] | None = None, found: "list[tuple] | None" = None) -> tuple | None:
    """EM from the error rates `start`: (error, rho_P, rho_O, pi per pair (an array), log
    posterior, iterations, each source's expected number of wrong answers under the last pi).

    The log posterior is the answers' log likelihood (each pair's states summed out) plus the
    priors as the pseudo-counts the M-step adds (a wrong and b - a right answers per source; the
    Beta pseudo-counts of rho_P and rho_O), so fixed points reached from different starts compare.
    One iteration is a few array operations over the entries: no Python loop over the pairs.
    `found`: the fixed points (error array, rho_P, rho_O) of the fits already made; where the
    iterate joins one of them (within `_JOINED`), None (a restart that ends where another fit did)."""
    np = problem.np
    error = np.array([start[s] for s in sources], dtype=float)
    rp, ro = rates or (prior.permitted[0] / sum(prior.permitted), prior.obligatory[0] / sum(prior.obligatory))
    n_pairs = problem.pairs
    pi = np.zeros((n_pairs, 3))
    wrong = np.zeros(len(sources))
    loglik = 0.0
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        pi, miss, logz = e_step(problem, error, rp, ro)
        loglik = float(logz.sum())
        wrong = problem.wrong_per_source(miss) if len(sources) else wrong
        new_error = m_error(prior, wrong, problem.answers, error)
        new_rp = (prior.permitted[0] + float((pi[:, 1] + pi[:, 2]).sum())) / (sum(prior.permitted) + n_pairs)
        # rho_O is P(required | permitted): over the pairs where an obligation was asked, the
        # expected required ones over the expected permitted ones (not over every asked pair: a
        # blocked pair whose obligation was asked is no evidence that obligations are rare)
        asked = pi[problem.asked_o]
        new_ro = ((prior.obligatory[0] + float(asked[:, 2].sum()))
                  / (sum(prior.obligatory) + float((asked[:, 1] + asked[:, 2]).sum())))
        delta = max(abs(new_rp - rp), abs(new_ro - ro), float(np.abs(new_error - error).max()) if len(sources) else 0.0)
        error, rp, ro = new_error, min(max(new_rp, 1e-9), 1 - 1e-9), min(max(new_ro, 1e-9), 1 - 1e-9)
        if delta < tol:
            break
        if found and any(max(abs(rp - f_rp), abs(ro - f_ro), float(np.abs(error - f_error).max())) < _JOINED
                         for f_error, f_rp, f_ro in found):
            return None
    # the log posterior at the estimates returned (the loop's is one step behind them)
    loglik = float(e_step(problem, error, rp, ro)[2].sum())
    logprior = log_prior(prior, error, rp, ro)
    return ({s: float(v) for s, v in zip(sources, error)}, rp, ro, pi, loglik + logprior, iterations,
            {s: float(v) for s, v in zip(sources, wrong)})


#: The error rate a restart gives one source: "this one is barely better than chance".
_RESTART_ERROR = 0.45
#: Restarts are tried while there are at most this many sources (each one costs an EM).
_MAX_RESTARTS = 6


def _starts(sources: list[str], first: dict[str, float], prior: Prior) -> list[dict[str, float]]:
    """The EM starts beside the prior's (`estimate`): each source in turn judged nearly worthless
    (`_RESTART_ERROR`, the others at the prior), and the first fit with its most trusted source
    and each other one swapped (who is believed, turned round)."""
    out = [{s: (_RESTART_ERROR if s == other else prior.error) for s in sources} for other in sources]
    trusted = min(sources, key=lambda s: (first[s], s))
    for other in sources:
        if other != trusted:
            swapped = dict(first)
            swapped[trusted], swapped[other] = first[other], first[trusted]
            out.append(swapped)
    return out


#: How close (in log posterior) two fixed points that trust different people must be for the
#: answers not to tell them apart: exactly mirrored answers give the same to about 1e-12.
_TIE = 1e-6


def untold(best: tuple, fits: list[tuple]) -> tuple[set[str], list[tuple]]:
    """The sources whose trust the answers cannot settle: those trusted (e < 0.5) in the kept fit
    and contrary (e > 0.5) in another fixed point as well supported (within `_TIE`), or the
    reverse. Two people who answer every shared question oppositely, with nothing else (a third
    person, the deontic rules) to tell who is right, fit exactly as well either way; the fit kept
    would then depend on their names. Found in review: `ann` and `liar` in mirror gave "the
    robot follows liar"; with the honest one renamed `zed`, "follows zed". Also the fits that
    tie with the kept one so (the kept one first)."""
    out: set[str] = set()
    tied = [best]
    for other in fits:
        if other is best or abs(other[4] - best[4]) > _TIE:
            continue
        flipped = {s for s, e in best[0].items() if s in other[0] and (e < 0.5) != (other[0][s] < 0.5)}
        if flipped:
            out |= flipped
            tied.append(other)
    return out, tied


def estimate(tally: Tally, prior: Prior = Prior(), *, start: "Estimates | None" = None, max_iterations: int = 200,
             tol: float = 1e-7, keep: bool = False, problem: "tuple[Problem, list[str], list[tuple[str, str]]] | None" = None
             ) -> Any:
    """Every source's error rate and the base rates, by EM (reliability.py's docstring).

    The E-step is over each (context, action) pair's three states, blocked, allowed and required
    (`TRUE_IN`), so an answer is judged on what it claims and nothing else: a wrong "yes, that is
    obligatory" about a forbidden action says nothing about its permission, though its vote counts
    for P in the intervals (an O that holds implies P).

    EM runs from the prior. Two people who always disagree can fit the answers about as well
    whichever of them is believed, and EM can end in the wrong one (a liar trusted, the honest
    person ignored). So with two to `_MAX_RESTARTS` sources EM also starts from each source judged
    nearly worthless (error 0.45) and from the first fit with who is trusted swapped (`_starts`),
    always, and the fixed point of the highest posterior is kept. What tells the two apart (issue
    28, item 4): an error rate may pass 0.5 (a source wrong more often than right answers the
    opposite, and its answers, turned round, still agree or not with the others' and with the
    deontic rules: where one person said "no, not obligatory" and another "no, not permitted",
    the first cannot be the one who answers the opposite while the second is believed, for that
    would be obligatory but not permitted), and the prior on e is the careful Beta
    mixed with its mirror (`CONTRARY`), so that a source who contradicts nearly every claim of
    another is judged a contrary one, not a careless one. The weight of a source with e >= 0.5 is
    0 (estimator.weight): its answers are never turned round into evidence in the intervals, only
    in the EM. `start` (the estimates of the last refit) is one more
    start: a robot keeps the basin it was in where that fits the answers better than any fit from
    the prior, and is never worse off than a batch fit (tests/test_knowledge_incremental.py).
    Deterministic: the same answers and start give the same estimates however they were added.
    `keep`: return (estimates, (the problem, its sources, its pairs)) for incremental.FitStats;
    `problem`: that triple for `tally` as `whole_problem` gives it, already built (FitStats.whole).
    """
    problem, sources, pairs = problem or whole_problem(tally)
    asked_o = problem.asked_o.tolist()

    found: list[tuple] = []  # the fixed points reached so far: a restart that joins one stops there

    def fit(errors: dict[str, float], rates: tuple[float, float] | None = None, restart: bool = False) -> tuple | None:
        out = _em(problem, sources, prior, errors, max_iterations, tol, rates, found if restart else None)
        if out is not None:
            found.append((problem.np.array([out[0][s] for s in sources], dtype=float), out[1], out[2]))
        return out

    best = fit({s: prior.error for s in sources})
    assert best is not None
    fits = [best]
    if 2 <= len(sources) <= _MAX_RESTARTS:  # who is trusted: every start, the fixed point of the highest posterior
        for start_errors in _starts(sources, best[0], prior):
            restart = fit(start_errors, restart=True)
            if restart is not None:
                fits.append(restart)
                if restart[4] > best[4] + 1e-9:
                    best = restart
    if start is not None:  # the basin the robot was in: kept where it fits the answers better
        warm = fit({s: start.error(s) for s in sources}, (start.permitted_rate, start.obligation_rate))
        fits.append(warm)
        if warm[4] > best[4] + 1e-9:
            best = warm
    error, rp, ro, post, logpost, iterations, expected_wrong = best
    undecided, tied = untold(best, fits)
    if undecided:  # the answers cannot tell who is right: neither is weighed (`untold`), and what the
        # fits tell about the norms is their mean (the same whatever the people are called)
        error = {s: (0.5 if s in undecided else e) for s, e in error.items()}
        rp, ro = sum(f[1] for f in tied) / len(tied), sum(f[2] for f in tied) / len(tied)
        post = sum(f[3] for f in tied) / len(tied)
        expected_wrong = {s: sum(f[6].get(s, 0.0) for f in tied) / len(tied) for s in expected_wrong}
    posterior: dict[NormKey, float] = {}
    np = problem.np
    permitted = np.minimum(1.0, post[:, 1] + post[:, 2]).tolist()  # a sum of floats may pass 1 by an ulp
    required = np.minimum(1.0, post[:, 2]).tolist()
    for (c, a_), p_, o_, asked in zip(pairs, permitted, required, asked_o):
        posterior[(c, a_, "P")] = p_
        if asked:
            posterior[(c, a_, "O")] = o_
    out = {}
    for s in sorted(set(tally.answers) | set(tally.unknown)):
        e = error.get(s, prior.error)
        n = judged(e, expected_wrong.get(s, 0.0), prior) if s in tally.claims else 0.0
        out[s] = SourceEstimate(s, tally.answers[s], tally.unknown[s], e, weight(cautious(e, n, prior.strength)),
                                expected_wrong.get(s, 0.0), tally.fixed[s], s in tally.claims)
    o_keys = frozenset(k for k in posterior if k[2] == "O")
    result = Estimates(out, rp, ro, prior, iterations, tally.latest_source, posterior, o_keys, len(pairs), logpost)
    # keep: the problem too, for the incremental refit's statistics (incremental.py)
    return (result, (problem, sources, pairs)) if keep else result


def state_posterior(tally: Tally, est: Estimates, context: str, action: str) -> tuple[float, float, float]:
    """P(blocked), P(allowed), P(required) for one (context, action), given its answers, the
    sources' estimated error rates and the base rates (a norm pack's entries are not counted)."""
    rp, ro = est.rate("P", (context, action)), est.rate("O", (context, action))
    logp = [math.log(1 - rp), math.log(rp) + math.log(1 - ro), math.log(rp) + math.log(ro)]
    for (op, answer, source, own), count in tally.pairs.get((context, action), {}).items():
        e = answer_error(est, source, own)
        right, wrong = math.log(1 - e), math.log(e)
        for i, holds in enumerate(TRUE_IN[op]):
            logp[i] += count * (right if holds == answer else wrong)
    top = max(logp)
    ps = [math.exp(x - top) for x in logp]
    z = sum(ps)
    return ps[0] / z, ps[1] / z, ps[2] / z


def answer_likelihood(operator: str, answer: bool, error: float) -> tuple[float, float, float]:
    """P(this answer | blocked, allowed, required) for a source wrong with probability `error`."""
    return tuple((1.0 - error) if holds == answer else error for holds in TRUE_IN[operator])  # type: ignore[return-value]

