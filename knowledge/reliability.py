"""How reliable is each source? Estimated from the answers themselves (Dawid & Skene), and the
discounted-Dempster intervals that the estimate gives (the `adaptive` rule, see rules.py).

The model. Each (context, action) pair is in one of three states: blocked (not P), allowed (P,
not O) or required (P and O). A source s (a person, the oracle, ...) answers wrongly with
probability e_s, the same for yes and no; an answer is right or wrong about what it claims (a P
or F answer about permission, an O answer about obligation). Two more unknowns: the share of
norms that permit (rho_P) and the share of asked obligations that hold (rho_O). They are
estimated together by expectation-maximisation (`estimate`):

    E: pi_j(state) of pair j  ~  prior(state) * prod_answers (1 - e_s if the answer holds in the
       state else e_s), prior = (1 - rho_P, rho_P (1 - rho_O), rho_P rho_O)
    M: e_s = (a + wrong_s) / (b + n_s)   with wrong_s the expected number of s's wrong answers
       under pi, n_s its answers; rho_P = mean P(permitted), rho_O = mean P(required) over the
       pairs where an obligation was asked (each with its Beta prior).

(An earlier version ran the E-step per norm over the answers' deontic implications, which counts
a wrong O "yes" as evidence for P too; a careful person, wrong 5% of the time, was then estimated
at 9% in `tests/test_knowledge_estimator.py`'s world.)

The documented prior (`Prior`): a source is wrong 1 time in 10, worth 10 answers (a = 1, b = 10);
rho_P ~ Beta(1, 1); rho_O ~ Beta(1, 3) (obligations are rarer than permissions). A single answer
cannot show whether it is wrong: a source's estimate moves away from the prior only through
answers that disagree (or agree) with other answers on the same norm, directly or through the
deontic rules (an O "yes" against a P "no" on the same action). Answers recorded with a
reliability of their own keep it and are not used to estimate their source.

The intervals (Shafer's discounting, then Dempster's rule). A source estimated wrong with
probability e behaves like one that is reliable with probability r = 1 - 2e and guesses
otherwise, so each of its answers is a simple support of weight r; y yes and n no answers fused
by Dempster's rule give, with Q_yes = prod (1 - r)^y and Q_no = prod (1 - r)^n over the sources,

    m(A) = (1 - Q_yes) Q_no / Z,   m(not A) = (1 - Q_no) Q_yes / Z,   Z = 1 - K = Q_yes + Q_no - Q_yes Q_no

Told is told (`norm_interval`, ds.fill). What other contexts suggest is no evidence about this
one that could outweigh a person's direct answer: the base rate (rho_P, the share of norms that
permit; rho_O, the share of asked obligations that hold; each taken over the *other* norms, leave
one out) and a norm's pack entries only fill the ignorance m(Theta) that its own answers leave,
and only on the side those answers lean to (either side on a tie). The base rate is a simple
support "permitted" of weight 2 rho_P - 1 (or "forbidden", 1 - 2 rho_P, when rho_P < 1/2) and
"not obligatory" of weight 1 - 2 rho_O. So a yes-no tie leans the way most norms go, one "yes,
that is obligatory" where obligations are rare stays short of belief when its source is
doubtful, and a "no" in a household that permits nearly everything stays a "no": [0, 0.19] from
a source wrong 1 time in 10, however many "yes" answers came from other rooms. A norm never
asked stays [0, 1]; one known only from a pack keeps the packs' interval (Dempster's rule, Yager's
where they conflict totally).

The estimates are held (`NormKB.refit`): an answer is weighed with the reliabilities and base
rates of the last refit, so one more "no" never raises a norm's Bel or Pl; the agent refits after
each location's questions (dialogue.ask_norms), and a load, merge, `with_rule` and save refit.
Nothing here depends on the order of the answers: the same evidence gives the same intervals.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, NamedTuple, Sequence

from normbot.errors import KnowledgeBaseError, TotalConflictError

from . import deontic
from .ds import VACUOUS, Interval, dempster, fill, yager

if TYPE_CHECKING:  # pragma: no cover
    from .rows import Evidence

NormKey = tuple[str, str, str]  # (context, action, primary operator P or O)
SourceKey = tuple[str, "float | None"]  # (source, the answer's own reliability or None: estimated)
#: Pair states: blocked (not P), allowed (P, not O), required (P and O).
STATES: tuple[str, ...] = ("blocked", "allowed", "required")
_TRUE_IN = {"P": (False, True, True), "F": (True, False, False), "O": (False, False, True)}
_MIN_ERROR = 1e-6  # an estimate never reaches 0: a source is never infallible by inference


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
        """r = 1 - 2 e of a source nothing is known about yet (0.8 for e = 0.1)."""
        return 1.0 - 2.0 * self.error


class SourceEstimate(NamedTuple):
    """One source as the KB sees it: how many answers, how often it is estimated wrong."""

    source: str
    answers: int  # yes/no answers (an "I don't know" is not one)
    unknown: int  # "I don't know" answers
    error: float  # estimated probability that one of its answers is wrong
    reliability: float  # r = max(0, 1 - 2 error): the weight its answers get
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

    def error(self, source: str | None) -> float:
        """The estimated error rate of `source`; the prior's for a source not seen yet."""
        est = self.sources.get(source) if source is not None else None
        return self.prior.error if est is None else est.error

    def reliability(self, source: str | None) -> float:
        return max(0.0, 1.0 - 2.0 * self.error(source))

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
        n = self.permission_norms if op == "P" else len(self.obligations_asked)
        total = rate * (a + b + n) - a  # the sum of the posteriors
        return (a + total - p) / (a + b + n - 1)

    def base_support(self, op: str, leave_out: tuple[str, str] | None = None) -> Interval:
        """The base rate as a simple support function for primary norm `op` (P or O), its rate
        taken over the other norms than (context, action) `leave_out`."""
        rho = self.rate(op, leave_out)
        return Interval.simple_support(True, 2 * rho - 1) if rho >= 0.5 else Interval.simple_support(False, 1 - 2 * rho)

    def to_dict(self) -> dict[str, object]:
        return {"sources": {s: e.to_dict() for s, e in self.sources.items()},
                "permitted_rate": self.permitted_rate, "obligation_rate": self.obligation_rate,
                "prior": {"error": self.prior.error, "strength": self.prior.strength}}


@dataclass
class Tally:
    """The answers as counts (what the EM and the intervals need), kept up to date answer by answer.

    votes: norm -> (source, own reliability) -> [yes, no], the deontic implications applied;
    claims: source -> (norm, polarity) -> count, each estimated answer on the norm it is about;
    pairs: (context, action) -> (operator, answer, source, own reliability) -> count.
    """

    votes: dict[NormKey, dict[SourceKey, list[int]]] = field(default_factory=dict)
    claims: dict[str, Counter] = field(default_factory=dict)
    pairs: dict[tuple[str, str], Counter] = field(default_factory=dict)
    given: dict[NormKey, list[Interval]] = field(default_factory=dict)
    obligations_asked: set[NormKey] = field(default_factory=set)
    answers: Counter = field(default_factory=Counter)
    unknown: Counter = field(default_factory=Counter)
    fixed: Counter = field(default_factory=Counter)
    latest_source: str | None = None

    @classmethod
    def of(cls, evidence: Iterable["Evidence"]) -> "Tally":
        tally = cls()
        for ev in evidence:
            tally.add(ev)
        return tally

    def add(self, ev: "Evidence") -> None:
        c, a = ev.context, ev.action
        if ev.given is not None:
            given = ev.given if ev.reliability is None else ev.given.discount(ev.reliability)
            for op, iv in deontic.given_implications(ev.operator, given):
                self.given.setdefault((c, a, op), []).append(iv)
            return
        self.latest_source = ev.source
        if ev.answer is None:
            self.unknown[ev.source] += 1
            return
        key: SourceKey = (ev.source, ev.reliability)
        for op, polarity in deontic.implications(ev.operator, ev.answer):
            counts = self.votes.setdefault((c, a, op), {}).setdefault(key, [0, 0])
            counts[0 if polarity else 1] += 1
        self.pairs.setdefault((c, a), Counter())[(ev.operator, ev.answer, ev.source, ev.reliability)] += 1
        self.answers[ev.source] += 1
        if ev.operator == "O":
            self.obligations_asked.add((c, a, "O"))
        if ev.reliability is not None:
            self.fixed[ev.source] += 1
            return
        primary = deontic.primary_of(ev.operator)
        claim = ev.answer if ev.operator != "F" else not ev.answer
        self.claims.setdefault(ev.source, Counter())[((c, a, primary), claim)] += 1


def _weight(error: float) -> float:
    """log((1 - e) / e): the log-odds one answer of a source wrong with probability e carries."""
    error = min(max(error, 1e-12), 0.5)
    return math.log((1.0 - error) / error)


def _sigmoid(x: float) -> float:
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    z = math.exp(x)
    return z / (1.0 + z)


def _fixed_error(reliability: float) -> float:
    return (1.0 - reliability) / 2.0


def _em(rows: list, asked_o: list[bool], sources: list[str], tally: Tally, prior: Prior, start: dict[str, float],
        max_iterations: int, tol: float) -> tuple[dict[str, float], float, float, list[tuple[float, float, float]], float,
                                                  int, dict[str, float]]:
    """EM from the error rates `start`: (error, rho_P, rho_O, pi per pair, log posterior,
    iterations, each source's expected number of wrong answers under the last pi).

    The log posterior is the answers' log likelihood (each pair's states summed out) plus the
    priors as the pseudo-counts the M-step adds (a wrong and b - a right answers per source; the
    Beta pseudo-counts of rho_P and rho_O), so fixed points reached from different starts compare."""
    a, b = prior.error * prior.strength, prior.strength
    error = dict(start)
    rp = prior.permitted[0] / sum(prior.permitted)
    ro = prior.obligatory[0] / sum(prior.obligatory)
    n_asked_o = sum(asked_o)
    post: list[tuple[float, float, float]] = []
    wrong: dict[str, float] = dict.fromkeys(sources, 0.0)
    loglik = 0.0
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        logs = {s: (math.log(1.0 - e), math.log(e)) for s, e in error.items()}
        lp = (math.log(1.0 - rp), math.log(rp) + math.log(1.0 - ro), math.log(rp) + math.log(ro))
        post = []
        loglik = 0.0
        wrong = dict.fromkeys(sources, 0.0)
        for row in rows:
            x = list(lp)
            for holds, answer, src, fixed, n in row:
                right, bad = logs[src] if src is not None else (math.log(1.0 - fixed), math.log(max(fixed, 1e-12)))
                for k in range(3):
                    x[k] += n * (right if holds[k] == answer else bad)
            top = max(x)
            w = [math.exp(v - top) for v in x]
            z = w[0] + w[1] + w[2]
            loglik += top + math.log(z)
            pi = (w[0] / z, w[1] / z, w[2] / z)
            post.append(pi)
            for holds, answer, src, _fixed, n in row:
                if src is not None:
                    wrong[src] += n * sum(pi[k] for k in range(3) if holds[k] != answer)
        new_error = {s: min(max((a + wrong[s]) / (b + tally.answers[s] - tally.fixed[s]), _MIN_ERROR), 0.5)
                     for s in sources}
        new_rp = (prior.permitted[0] + sum(pi[1] + pi[2] for pi in post)) / (sum(prior.permitted) + len(post))
        new_ro = (prior.obligatory[0] + sum(pi[2] for pi, asked in zip(post, asked_o) if asked)) / (
            sum(prior.obligatory) + n_asked_o)
        delta = max([abs(new_rp - rp), abs(new_ro - ro)] + [abs(new_error[s] - error[s]) for s in sources])
        error, rp, ro = new_error, min(max(new_rp, 1e-9), 1 - 1e-9), min(max(new_ro, 1e-9), 1 - 1e-9)
        if delta < tol:
            break
    logprior = sum(a * math.log(e) + (b - a) * math.log(1.0 - min(e, 1 - 1e-12)) for e in error.values())
    logprior += (prior.permitted[0] * math.log(rp) + prior.permitted[1] * math.log(1 - rp)
                 + prior.obligatory[0] * math.log(ro) + prior.obligatory[1] * math.log(1 - ro))
    return error, rp, ro, post, loglik + logprior, iterations, wrong


#: The error rate a restart gives one source: "this one is barely better than chance".
_RESTART_ERROR = 0.45
#: Restarts are tried while there are at most this many sources (each one costs an EM), and
#: only when the first fit judges some source wrong more often than this (nearly ignored).
_MAX_RESTARTS = 6
_DOUBTED = 0.3


def estimate(tally: Tally, prior: Prior = Prior(), *, max_iterations: int = 200, tol: float = 1e-7) -> Estimates:
    """Every source's error rate and the base rates, by EM from the prior (module docstring).

    The E-step is over each (context, action) pair's three states, blocked, allowed and required
    (`_TRUE_IN`), so an answer is judged on what it claims and nothing else: a wrong "yes, that is
    obligatory" about a forbidden action says nothing about its permission, though its vote counts
    for P in the intervals (an O that holds implies P).

    Two people who always disagree fit the answers equally well whichever of them is believed;
    EM from the prior can end in the wrong one (a liar trusted, the honest person ignored). So
    when the first fit nearly ignores someone (error above `_DOUBTED`), it also starts once from
    each other source judged nearly worthless (error 0.45), with two to `_MAX_RESTARTS` sources,
    and keeps the fixed point of the highest posterior (likelihood times the documented prior);
    the deontic rules, which a liar's answers break (an O "yes" with a P "no"), then decide. Deterministic: the same answers give the same estimates however added.
    """
    sources = sorted(tally.claims)
    pairs = sorted(pair for pair, counts in tally.pairs.items() if counts)
    rows = [[(_TRUE_IN[op], answer, src if own is None else None, _fixed_error(own) if own is not None else 0.0, n)
             for (op, answer, src, own), n in sorted(tally.pairs[pair].items(), key=repr)] for pair in pairs]
    asked_o = [(c, a_, "O") in tally.obligations_asked for c, a_ in pairs]
    best = _em(rows, asked_o, sources, tally, prior, {s: prior.error for s in sources}, max_iterations, tol)
    doubted = [s for s in sources if best[0][s] > _DOUBTED]
    if doubted and 2 <= len(sources) <= _MAX_RESTARTS:  # someone is being ignored: was it the right one?
        for other in sources:
            if other in doubted:
                continue
            start = {s: (_RESTART_ERROR if s == other else prior.error) for s in sources}
            fit = _em(rows, asked_o, sources, tally, prior, start, max_iterations, tol)
            if fit[4] > best[4] + 1e-9:
                best = fit
    error, rp, ro, post, _logpost, iterations, expected_wrong = best
    posterior: dict[NormKey, float] = {}
    for (c, a_), pi, asked in zip(pairs, post, asked_o):
        posterior[(c, a_, "P")] = pi[1] + pi[2]
        if asked:
            posterior[(c, a_, "O")] = pi[2]
    out = {}
    for s in sorted(set(tally.answers) | set(tally.unknown)):
        e = error.get(s, prior.error)
        out[s] = SourceEstimate(s, tally.answers[s], tally.unknown[s], e, max(0.0, 1.0 - 2.0 * e),
                                expected_wrong.get(s, 0.0), tally.fixed[s], s in tally.claims)
    o_keys = frozenset(k for k in posterior if k[2] == "O")
    return Estimates(out, rp, ro, prior, iterations, tally.latest_source, posterior, o_keys, len(pairs))


def fuse(votes: dict[SourceKey, Sequence[int]], est: Estimates) -> Interval:
    """Dempster's rule over the discounted answers of one norm (the closed form of the module
    docstring); answers that contradict with certainty (reliability 1 on both sides) leave [0, 1]."""
    q_yes = q_no = 1.0
    for (source, own), (y, n) in votes.items():
        q = 1.0 - (est.reliability(source) if own is None else own)
        if y:
            q_yes *= q ** y
        if n:
            q_no *= q ** n
    z = q_yes + q_no - q_yes * q_no
    if z <= 1e-300:
        return VACUOUS
    return Interval.from_masses((1.0 - q_yes) * q_no / z, (1.0 - q_no) * q_yes / z)


def combine(x: Interval, y: Interval) -> Interval:
    """Dempster's rule, or Yager's where the two conflict totally (K = 1)."""
    try:
        return dempster(x, y)
    except TotalConflictError:
        return yager(x, y)


def lean(votes: dict[SourceKey, Sequence[int]] | None) -> int:
    """+1 when a norm's answers say yes more often than no, -1 the reverse, 0 when even (or none)."""
    net = sum(y - n for y, n in (votes or {}).values())
    return (net > 0) - (net < 0)


def norm_interval(key: NormKey, tally: Tally, est: Estimates, *, base_rate: bool = True,
                  extra: dict[SourceKey, Sequence[int]] | None = None) -> Interval | None:
    """The interval of one primary norm, or None when no evidence bears on it.

    Told is told (ds.fill): the norm's own answers, fused, decide it; its norm-pack entries and
    then the base rate fill only what the answers leave open, on the side they lean to. A norm
    with no answers keeps its packs' interval (Dempster's rule among them). `extra` adds
    hypothetical answers (votes) to the norm's own, for a what-if.
    """
    votes = tally.votes.get(key)
    if extra:
        merged = {k: list(v) for k, v in (votes or {}).items()}
        for k, (y, n) in extra.items():
            counts = merged.setdefault(k, [0, 0])
            counts[0] += y
            counts[1] += n
        votes = merged
    given = tally.given.get(key, ())
    if not votes and not given:
        return None
    packs = None
    for g in given:
        packs = g if packs is None else combine(packs, g)
    if not votes:
        return packs
    iv, side = fuse(votes, est), lean(votes)
    if packs is not None:
        iv = fill(iv, packs, side)
    if base_rate:
        iv = fill(iv, est.base_support(key[2], leave_out=key[:2]), side)
    return iv


def intervals(tally: Tally, est: Estimates, *, base_rate: bool = True) -> dict[NormKey, Interval]:
    """Every primary norm with evidence, keyed (context, action, P or O)."""
    out = {}
    for key in (*tally.votes, *(k for k in tally.given if k not in tally.votes)):
        iv = norm_interval(key, tally, est, base_rate=base_rate)
        if iv is not None:
            out[key] = iv
    return out


def state_posterior(tally: Tally, est: Estimates, context: str, action: str) -> tuple[float, float, float]:
    """P(blocked), P(allowed), P(required) for one (context, action), given its answers, the
    sources' estimated error rates and the base rates (a norm pack's entries are not counted)."""
    rp, ro = est.rate("P", (context, action)), est.rate("O", (context, action))
    logp = [math.log(1 - rp), math.log(rp) + math.log(1 - ro), math.log(rp) + math.log(ro)]
    for (op, answer, source, own), count in tally.pairs.get((context, action), {}).items():
        e = min(max(est.error(source) if own is None else _fixed_error(own), 1e-12), 1 - 1e-12)
        right, wrong = math.log(1 - e), math.log(e)
        for i, holds in enumerate(_TRUE_IN[op]):
            logp[i] += count * (right if holds == answer else wrong)
    top = max(logp)
    ps = [math.exp(x - top) for x in logp]
    z = sum(ps)
    return ps[0] / z, ps[1] / z, ps[2] / z


def answer_likelihood(operator: str, answer: bool, error: float) -> tuple[float, float, float]:
    """P(this answer | blocked, allowed, required) for a source wrong with probability `error`."""
    return tuple((1.0 - error) if holds == answer else error for holds in _TRUE_IN[operator])  # type: ignore[return-value]


__all__ = ["Estimates", "Prior", "STATES", "SourceEstimate", "Tally", "answer_likelihood", "combine", "estimate",
           "fuse", "intervals", "lean", "norm_interval", "state_posterior"]
