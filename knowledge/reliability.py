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
       under pi, n_s its answers; rho_P = mean P(permitted); rho_O = P(required | permitted):
       sum P(required) / sum P(permitted) over the pairs where an obligation was asked (each
       with its Beta prior). (Dividing by the asked pairs instead, blocked ones included, biased
       rho_O low by the share of blocked pairs among them; issue 30.)

(An earlier version ran the E-step per norm over the answers' deontic implications, which counts
a wrong O "yes" as evidence for P too; a careful person, wrong 5% of the time, was then estimated
at 9% in `tests/test_knowledge_estimator.py`'s world.)

The documented prior (`Prior`): a source is wrong 1 time in 10, worth 10 answers (a = 1, b = 10);
rho_P ~ Beta(1, 1); rho_O ~ Beta(1, 3) (obligations are rarer than permissions). A single answer
cannot show whether it is wrong: a source's estimate moves away from the prior only through
answers that disagree (or agree) with other answers on the same norm, directly or through the
deontic rules (an O "yes" against a P "no" on the same action). Answers recorded with a
reliability of their own keep it and are not used to estimate their source.

The intervals (discounted simple supports, then Dempster's rule). Each answer of a source
estimated wrong with probability e is a simple support of weight w = (1 - 2e) / (1 - e)
(estimator.weight; an answer recorded with a reliability of its own: that weight); y yes and n
no answers fused by Dempster's rule give, with Q_yes = prod (1 - w)^y and Q_no = prod (1 - w)^n
over the sources,

    m(A) = (1 - Q_yes) Q_no / Z,   m(not A) = (1 - Q_no) Q_yes / Z,   Z = 1 - K = Q_yes + Q_no - Q_yes Q_no

so Pl(A) / Pl(not A) = Q_no / Q_yes, and with 1 - w = e / (1 - e) that is the likelihood ratio
of the answers, the Bayesian odds of A under a flat prior. The flat posterior p = Q_no / (Q_yes
+ Q_no) then lies in [Bel, Pl] (Bel <= p because Q_yes^2 >= 0): a belief b is right at least b
of the time when the error rates are right (issue 28; docs/knowledge.md). Shafer's discount
r = 1 - 2e (a source that guesses when unreliable), used before, gave two agreeing answers of
e = 0.3 Bel 0.64 against a posterior of 0.84: thresholds written as probabilities were not reached.

Told is told (`norm_interval`, ds.fill). What other contexts suggest is no evidence about this
one that could outweigh a person's direct answer: the base rate (rho_P, the share of norms that
permit; rho_O, the share of asked obligations that hold; each taken over the *other* norms, leave
one out) and a norm's pack entries only fill the ignorance m(Theta) that its own answers leave,
and only on the side those answers lean to (on a tie, the refraining side only: ds.fill). The
base rate is a simple support "permitted" of weight 2 rho_P - 1 (or "forbidden", 1 - 2 rho_P,
when rho_P < 1/2) and "not obligatory" of weight 1 - 2 rho_O. So a yes-no tie stays a tie where
most norms permit (a refusal where most forbid), and a "no" in a
household that permits nearly everything stays a "no": [0, 0.19] from a source wrong 1 time in
10, however many "yes" answers came from other rooms. One thing the base rate does to an
answer's own side: an obligation's Bel(O) is held to its posterior under rho_O (`temper`, round
46), for where obligations are rare a lone "yes, that is obligatory" is right far less often
than its weight says; it only lowers Bel(O), by at most half, and adds nothing against it. A norm never
asked stays [0, 1]; one known only from a pack keeps the packs' interval (Dempster's rule, Yager's
where they conflict totally).

The estimates are held (`NormKB.refit`): an answer is weighed with the reliabilities and base
rates of the last refit, so one more "no" never raises a norm's Bel or Pl; the agent refits after
each location's questions (dialogue.ask_norms), and a load, merge, `with_rule` and save refit.
Nothing here depends on the order of the answers: the same evidence gives the same intervals.
"""

from __future__ import annotations


from itertools import chain, repeat
from typing import Any, Sequence

from normbot.errors import TotalConflictError

from .ds import _TIE, VACUOUS, Interval, dempster, fill, yager
from .estimator import STATES, Estimates, Prior, SourceEstimate, answer_likelihood, estimate, state_posterior, weight
from .tally import NormKey, SourceKey, Tally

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


def votes_with(key: NormKey, tally: Tally, extra: dict[SourceKey, Sequence[int]] | None = None
               ) -> dict[SourceKey, Sequence[int]] | None:
    """One primary norm's own answers as votes per source, `extra`'s hypothetical votes added
    (a copy then); None where it has none."""
    votes = tally.votes.get(key)
    if extra:
        merged = {k: list(v) for k, v in (votes or {}).items()}
        for k, (y, n) in extra.items():
            counts = merged.setdefault(k, [0, 0])
            counts[0] += y
            counts[1] += n
        votes = merged
    return votes or None


def norm_evidence(key: NormKey, tally: Tally, extra: dict[SourceKey, Sequence[int]] | None = None
                  ) -> tuple[dict[SourceKey, Sequence[int]] | None, Interval | None]:
    """One primary norm's own answers as votes per source (`votes_with`) and its norm-pack
    entries' interval (Dempster's rule among them); None for what it lacks."""
    votes = votes_with(key, tally, extra)
    packs = None
    for g in tally.given.get(key, ()):
        packs = g if packs is None else combine(packs, g)
    return votes, packs


def norm_interval(key: NormKey, tally: Tally, est: Estimates, *, base_rate: bool = True,
                  extra: dict[SourceKey, Sequence[int]] | None = None) -> Interval | None:
    """The interval of one primary norm, or None when no evidence bears on it.

    Told is told (ds.fill): the norm's own answers, fused, decide it; its norm-pack entries and
    then the base rate fill only what the answers leave open, on the side they lean to. A norm
    with no answers keeps its packs' interval (Dempster's rule among them). `extra` adds
    hypothetical answers (votes) to the norm's own, for a what-if.
    """
    votes, packs = norm_evidence(key, tally, extra)
    if not votes:
        return packs
    own = fuse(votes, est)
    iv, side = own, lean(votes)
    if packs is not None:
        iv = fill(iv, packs, side)
    if base_rate:
        iv = fill(iv, est.base_support(key[2], leave_out=key[:2]), side)
        if key[2] == "O":  # (a pack is not tempered: what the packs alone give is kept)
            iv = temper(iv, own, est.rate("O", key[:2]), 0.0 if packs is None else packs[0])
    return iv


#: The least share of an obligation's Bel(O) that `temper` leaves it.
KEEP = 0.5


def temper(iv: Interval, own: Interval, rho: float, floor: float = 0.0) -> Interval:
    """An obligation's Bel(O) held to the posterior of O under the obligation base rate `rho`
    (round 46): p = rho L / (rho L + 1 - rho), L = Pl(O) / Pl(not O) of the norm's own fused
    answers (`own`), their likelihood ratio (the module docstring). Without it a lone "yes, you
    must" from a person judged wrong 1 time in 10 was believed at 0.87 and acted on (require_bel
    0.85) where obligations are rare, and was right 0 to 77% of the time by table
    (bench/norm_calibration.py --kinds, `O 1/0`; docs/knowledge.md): a belief that did not mean
    what it said. Told is told still: only Bel(O) moves, and only down; Pl(O), the belief against,
    is as before (a "no" is never touched), and Bel(O) keeps at least `KEEP` of itself, so a
    lone "yes" still leans its way (tests/test_norm_safety.py). Each of p and Bel moves with the
    answers' way, so one more "yes" never lowers the result and one more "no" never raises it.
    Doing what one must is acting, and acting needs more certainty than refraining. A permission
    is not tempered: a reliable person's "yes, you may" is acted on whatever other places permit
    (tests/test_norm_safety.py, `check_yes`), and its beliefs are right as often as they say
    already (`P 1/0`: 0.91 said, 0.98 right at noise 0.1 on paper_contexts). Nor is a norm pack:
    a norm known only from its packs keeps their interval, so `floor`, the Bel(O) of the norm's
    packs (0 without), is the least that tempering leaves (review 46b: a pack's obligation
    [0.95, 1], required, fell to [0.59, 1] when a person agreed, and one more "yes" lowered
    Bel(O); tests/test_norm_safety.py)."""
    odds = rho * own[1]
    den = odds + (1.0 - rho) * (1.0 - own[0])
    if den <= 0.0:  # a certain "yes" where no obligation holds: the answer is all there is
        return iv
    bel = max(odds / den, KEEP * iv[0], floor)
    return iv if bel >= iv[0] else Interval.trusted(bel, iv[1])


def intervals(tally: Tally, est: Estimates, *, base_rate: bool = True) -> dict[NormKey, Interval]:
    """Every primary norm with evidence, keyed (context, action, P or O): `norm_interval` of each,
    to the last bit, computed over arrays for the norms answered and with no pack entry (a full
    refit's every norm: 20,000 of them in 0.07 s, against 0.98 s one by one; 0.12 s where the
    tally's rows of votes are made first, after a load), one by one for the rest. It makes the
    rows it reads (Tally.vote_row): a read that writes to the tally's cache."""
    plain = [key for key in tally.votes if key not in tally.given]
    if len(plain) < _ARRAYS_FROM or norm_interval is not _NORM_INTERVAL:  # (a bench may swap the rule of one norm in)
        plain = []
    fast = dict(zip(plain, _plain_intervals(plain, tally, est, base_rate)))
    if not tally.given and len(fast) == len(tally.votes) and None not in fast.values():
        return fast  # every norm computed over arrays, in the tally's order: the dict below
    out = {}
    for key in (*tally.votes, *(k for k in tally.given if k not in tally.votes)):
        iv = fast.get(key) or norm_interval(key, tally, est, base_rate=base_rate)
        if iv is not None:
            out[key] = iv
    return out


#: From how many norms `intervals` computes over arrays (below it, numpy's overhead is more than it saves).
_ARRAYS_FROM = 64


def _plain_intervals(keys: list[NormKey], tally: Tally, est: Estimates, base_rate: bool) -> list[Interval]:
    """`norm_interval` of norms with answers and no pack entry, over arrays, each operation the
    one `fuse`, `fill`, `Estimates.rate` and `_shares` do on one norm, in the same order, so each
    result is the very float the scalar path gives (tests/test_knowledge_intervals.py)."""
    if not keys:
        return []
    import numpy as np  # imported here: `import knowledge` stays light

    # `fuse`'s products, as it takes them: each norm's terms q ** y in its votes' order, multiplied
    # left to right (numpy's multiply.reduceat does: only its add sums pairwise; and 1.0 * x is x,
    # so a term q ** 0 = 1.0 is the scalar loop's skipped one). Each q ** y is Python's, computed
    # once per distinct (source, count): numpy's power may be another pow (SVML on AVX-512 CPUs)
    rows_of, row = tally.rows, tally.vote_row
    rows = [rows_of.get(key) or row(key) for key in keys]
    sizes = np.fromiter(map(len, rows), dtype=np.int64, count=len(rows))
    if not sizes.all():  # a norm without votes (never made by `Tally.count`): one by one
        return [norm_interval(key, tally, est, base_rate=base_rate) for key in keys]  # type: ignore[misc]
    flat = np.fromiter(chain.from_iterable(rows), dtype=np.int64, count=int(sizes.sum())).reshape(-1, 3)
    starts = np.concatenate(([0], np.cumsum(sizes // 3)[:-1]))
    q_of = [1.0 - (est.reliability(source) if own is None else own) for source, own in tally.source_ids]
    width = int(flat[:, 1:].max()) + 1
    terms, at = np.unique(flat[:, :1] * width + flat[:, 1:], return_inverse=True)
    powers = np.array([q_of[t // width] ** (t % width) for t in terms.tolist()])[at.reshape(-1)].reshape(-1, 2)
    q_yes = np.multiply.reduceat(powers[:, 0], starts)
    q_no = np.multiply.reduceat(powers[:, 1], starts)
    net = np.add.reduceat(flat[:, 1] - flat[:, 2], starts)
    z = q_yes + q_no - q_yes * q_no
    vacuous = z <= 1e-300
    z = np.where(vacuous, 1.0, z)
    bel, pl = _from_masses(np, (1.0 - q_yes) * q_no / z, (1.0 - q_no) * q_yes / z)
    bel, pl = np.where(vacuous, 0.0, bel), np.where(vacuous, 1.0, pl)
    side = np.sign(net)
    supports = None
    if base_rate:  # what each norm's base rate left one out reads from the posteriors
        post, asked, nan = est.posterior, est.obligations_asked, float("nan")
        is_p = np.fromiter((key[2] == "P" for key in keys), dtype=bool, count=len(keys))
        own = np.array([post.get(key, nan) if key[2] == "P" or key in asked else nan for key in keys])
        permitted = np.array([nan if key[2] == "P" else post.get((key[0], key[1], "P"), nan) for key in keys])
        supports = _base_supports(np, is_p, own, permitted, est)
    if supports is not None:
        own_bel, own_pl = bel, pl
        bel, pl = _fill(np, bel, pl, *supports[:2], side)
        bel = np.where(is_p, bel, _temper(np, bel, own_bel, own_pl, supports[2]))
    # estimates no fit gives (a rate edited into a file by hand), or bel > pl (never by
    # construction): the scalar path, which raises where it must and says what is wrong
    if (base_rate and supports is None) or np.any(bel > pl):
        return [norm_interval(key, tally, est, base_rate=base_rate) for key in keys]  # type: ignore[misc]
    # Interval.trusted of each (its tuple.__new__, mapped without a Python call per norm)
    return list(map(tuple.__new__, repeat(Interval, len(keys)), zip(bel.tolist(), pl.tolist())))


def _from_masses(np: Any, m_a: Any, m_not_a: Any) -> tuple[Any, Any]:
    """`Interval.from_masses` over arrays."""
    bel = np.minimum(np.maximum(m_a, 0.0), 1.0)
    pl = np.minimum(np.maximum(1.0 - m_not_a, 0.0), 1.0)
    close = (bel > pl) & (bel - pl < 1e-9)
    mid = (bel + pl) / 2
    return np.where(close, mid, bel), np.where(close, mid, pl)


def _base_supports(np: Any, is_p: Any, p: Any, permitted: Any, est: Estimates) -> tuple[Any, Any, Any] | None:
    """Each norm's base rate (`Estimates.base_support`, its own norm left out) as its masses
    (m(A), m(not A)) over arrays, and the rate itself (for `temper`): `is_p`, whether the norm is a P (else an O); `p`, its
    posterior (NaN where `Estimates.rate` leaves nothing out); `permitted`, an O's pair's P
    posterior (NaN where none). None where a rate left one out is not in [0, 1] (estimates that
    no fit gives, where `base_support` raises). Both formulas are taken over every norm, each
    kept where it applies: the same floats, element by element."""
    left = ~np.isnan(p)
    (a, b), rate = est.prior.permitted, est.permitted_rate
    n = est.permission_norms
    total = rate * (a + b + n) - a
    with np.errstate(divide="ignore", invalid="ignore"):
        rho_p = np.where(left, (a + total - p) / np.float64(a + b + n - 1), rate)
    (a, b), rate = est.prior.obligatory, est.obligation_rate
    permitted = np.where(np.isnan(permitted), p, permitted)
    base = est.obligation_base if (left & ~is_p).any() else 0.0
    total = rate * (a + b + base) - a
    with np.errstate(divide="ignore", invalid="ignore"):
        rho_o = np.where(left, np.minimum(np.maximum((a + total - p) / (a + b + base - permitted), 0.0), 1.0), rate)
    rho = np.where(is_p, rho_p, rho_o)
    if not np.all((rho >= 0.0) & (rho <= 1.0)):  # NaN fails it too
        return None
    # Interval.simple_support(True, 2 rho - 1) or (False, 1 - 2 rho): masses (m(A), m(not A))
    high = rho >= 0.5
    pa = np.where(high, 2 * rho - 1, 0.0)
    pb = 1.0 - np.where(high, 1.0, 1.0 - (1 - 2 * rho))
    return pa, pb, rho


def _temper(np: Any, bel: Any, own_bel: Any, own_pl: Any, rho: Any) -> Any:
    """`temper` over arrays: the tempered Bel(A) of each norm (Pl is as filled; these norms have
    no pack entry, so `temper`'s floor is 0)."""
    odds = rho * own_pl
    den = odds + (1.0 - rho) * (1.0 - own_bel)
    with np.errstate(divide="ignore", invalid="ignore"):
        tempered = np.maximum(odds / np.where(den > 0.0, den, 1.0), KEEP * bel)
    moves = (den > 0.0) & (tempered < bel)
    return np.where(moves, tempered, bel)


def _fill(np: Any, bel: Any, pl: Any, pa: Any, pb: Any, lean: Any) -> tuple[Any, Any]:
    """`ds.fill` over arrays: own [bel, pl] filled by a prior of masses (pa, pb), each norm's lean."""
    a, b = bel, 1.0 - pl
    theta = pl - bel
    w = (a - b) / _TIE
    at_a = np.where(lean > 0, 1.0, 0.0)
    at_b = np.where(lean > 0, 0.0, 1.0)
    share_a = np.where(w >= 1.0, 1.0, np.where(w <= -1.0, 0.0, np.where(w >= 0.0, at_a + (1.0 - at_a) * w,
                                                                        at_a * (1.0 + w))))
    share_b = np.where(w >= 1.0, 0.0, np.where(w <= -1.0, 1.0, np.where(w >= 0.0, at_b * (1.0 - w),
                                                                        at_b + (1.0 - at_b) * -w)))
    new_bel, new_pl = _from_masses(np, a + theta * pa * share_a, b + theta * pb * share_b)
    keep = theta <= 0.0
    return np.where(keep, bel, new_bel), np.where(keep, pl, new_pl)


_NORM_INTERVAL = norm_interval

#: The version of the arithmetic that gives a stored norm its value: this module's, ds.fill's,
#: estimator.weight's and cautious's, and the folding rules' (rules.py). Bump it with any change that gives some norm another value:
#: a snapshot sealed under another version (snapshot.INTERVALS_LINE) is then checked norm by norm
#: at its load, not on a sample that might miss the norms the change moved, and its first refit
#: recomputes every norm (a start-up on a snapshot sealed under this version recomputes none).
#: tests/test_knowledge_intervals.py pins it to a digest of fixed histories' norms, so a change
#: that moves a norm and leaves this as it is fails there.
INTERVALS = 4  # 4: `temper` never below the norm's packs' Bel(O) (review 46b); 3: the acting side's belief held to the base rate's posterior (round 46, `temper`); 2: `dempster` from the counts (round 45)


__all__ = ["Estimates", "INTERVALS", "Prior", "STATES", "SourceEstimate", "Tally", "answer_likelihood", "combine", "estimate",
           "fuse", "intervals", "lean", "norm_evidence", "norm_interval", "state_posterior", "temper", "votes_with", "weight"]
