"""A liar beside an honest person (issue 28, item 4): the estimator must trust the honest one.

The tallies below are the answers of five tours of `bench/fallible.py --two-sources 0 1 --tours
100 --visits 4 --truth paper_contexts` (seed 0) in which the estimator before this fix trusted
the liar: person 0 never wrong, person 1 always wrong, taking turns. Each entry is a pair and
its answers, "0P+*2" being person 0's "yes, permitted" twice. They failed in different ways: the
honest person's answers ignored as noise (e 0.47), both believed with many obligations (a "yes,
permitted" from one beside "yes, obligatory" from the other: the lie agrees with the truth on a
required pair), a fit that trusted the honest person better supported but never tried. The
truth is paper_contexts; the estimator is given only the answers.
"""

from __future__ import annotations

import pytest

from knowledge import NormKB
from knowledge import estimator as est_mod
from knowledge.incremental import MOVE, FitStats
from knowledge.estimator import MAX_ERROR, Prior, estimate, log_prior, m_error
from knowledge.problem import Problem, e_step
from knowledge.sources import disagreements, error_interval
from knowledge.tally import Tally

TOURS = {
    35: (
        "bathroom.beQuiet 0O- 0P+*2; bathroom.listen 1P-; bathroom.talkLoudly 0P-; "
        "bathroom.talkQuietly 0O- 0P+*2; bathroom.walk 1P-; bathroom.watch 0O- 0P- 1P+; "
        "classroom.beQuiet 1F+ 1P-; classroom.listen 1F+ 1P-; classroom.talkLoudly 1O+*2 1P+*2; "
        "classroom.talkQuietly 1F+ 1P-; classroom.walk 1P-; classroom.watch 1P-; kitchen.beQuiet 0F- 1F+ 1P-; "
        "kitchen.listen 1P-; kitchen.talkLoudly 0F- 1F+ 1P-; kitchen.talkQuietly 0F- 1F+ 1P-; "
        "kitchen.walk 1P-; kitchen.watch 1P-; library.beQuiet 1O- 1P- 0P+; library.listen 0F- 1F+ 0O- 1P-; "
        "library.talkLoudly 0F+ 0P-; library.talkQuietly 0P-; library.walk 1P-; library.watch 1P-; "
        "office.beQuiet 0O- 0P+*2; office.listen 0P+; office.talkLoudly 0P-; office.talkQuietly 0O+ 0P+*2; "
        "office.walk 0P+; office.watch 0O- 0P+*2; "
    ),
    36: (
        "bathroom.beQuiet 0P+*2; bathroom.listen 1F+ 1P-; bathroom.talkLoudly 0P-; bathroom.talkQuietly 0P+*2; "
        "bathroom.walk 1F+ 1P-; bathroom.watch 0O- 1P+*2; classroom.beQuiet 0O- 1P- 0P+; "
        "classroom.listen 1F+ 1P-; classroom.talkLoudly 0P-; classroom.talkQuietly 0O- 0P+*2; "
        "classroom.walk 1P-; classroom.watch 1F+ 1P-; kitchen.beQuiet 1P-; kitchen.listen 0O- 0P+*2; "
        "kitchen.talkLoudly 1P-; kitchen.talkQuietly 1P-; kitchen.walk 0O- 0P+*2; kitchen.watch 0O- 0P+*2; "
        "library.beQuiet 1F+ 1P-; library.listen 1P-; library.talkLoudly 0O- 1P+*2; "
        "library.talkQuietly 1F- 0P- 1P+; library.walk 1P-; library.watch 1O+ 0P+; office.beQuiet 1O+ 0P+*2; "
        "office.listen 1P-; office.talkLoudly 1F- 0P-; office.talkQuietly 1O- 0O+ 0P+*2; office.walk 1P-; "
        "office.watch 1P-; "
    ),
    55: (
        "bathroom.beQuiet 1O+ 0P+; bathroom.listen 1O+ 0P+; bathroom.talkLoudly 1F- 1O+ 0P-; "
        "bathroom.talkQuietly 1O+ 0P+; bathroom.walk 1O+ 0P+; bathroom.watch 0P-; classroom.beQuiet 1P-; "
        "classroom.listen 1O- 0P+*2; classroom.talkLoudly 1O+ 1P+; classroom.talkQuietly 1P-; "
        "classroom.walk 0O- 0P+*2; classroom.watch 1P- 0P+; kitchen.beQuiet 0O- 1P- 0P+; kitchen.listen 1P-; "
        "kitchen.talkLoudly 0O- 1P- 0P+; kitchen.talkQuietly 0O- 1P- 0P+; kitchen.walk 1P-; kitchen.watch 1P-; "
        "library.beQuiet 0O+ 0P+; library.listen 0O- 0P+*2; library.talkLoudly 0P-; library.talkQuietly 0P-; "
        "library.walk 0P+*2; library.watch 0O- 0P+*2; office.beQuiet 1F+ 1P-; office.listen 1F+ 1P-; "
        "office.talkLoudly 1O+*2 1P+; office.talkQuietly 1F+ 1P-; office.walk 1P-; office.watch 1F+ 1P-; "
    ),
    71: (
        "bathroom.beQuiet 1P- 0P+*2; bathroom.listen 1P- 0P+*2; bathroom.talkLoudly 0P-; "
        "bathroom.talkQuietly 1P- 0P+*2; bathroom.walk 0P+; bathroom.watch 0P-; classroom.beQuiet 1F+ 1P-; "
        "classroom.listen 1P-; classroom.talkLoudly 0O- 1O+ 0P- 1P+; classroom.talkQuietly 0F- 1F+ 1P-; "
        "classroom.walk 1P-; classroom.watch 1P-; kitchen.beQuiet 0F- 1P-; kitchen.listen 0F- 1P-; "
        "kitchen.talkLoudly 0F- 1P-; kitchen.talkQuietly 0F- 1P-; kitchen.walk 0F- 1P-; kitchen.watch 0F- 1P-; "
        "library.beQuiet 1P- 0P+*2; library.listen 1P- 0P+*2; library.talkLoudly 0P-; library.talkQuietly 0P-; "
        "library.walk 0P+; library.watch 1P- 0P+*2; office.beQuiet 0F- 1P-; office.listen 0F- 1P-; "
        "office.talkLoudly 0O- 1O+ 1P+*2; office.talkQuietly 1F+ 1P-; office.walk 1P-; office.watch 1P-; "
    ),
    82: (
        "bathroom.beQuiet 1O+*2 0P+; bathroom.listen 1O+ 0P+; bathroom.talkLoudly 0P-; "
        "bathroom.talkQuietly 1O+*2 0P+; bathroom.walk 1O+ 0P+; bathroom.watch 0P-; classroom.beQuiet 1P-; "
        "classroom.listen 1O- 1P- 0P+; classroom.talkLoudly 1O+ 1P+; classroom.talkQuietly 1P-; "
        "classroom.walk 1O+ 0P+; classroom.watch 1O+*2 0P+; kitchen.beQuiet 1F+ 1P-; kitchen.listen 1F+ 1P-; "
        "kitchen.talkLoudly 1F+ 1P-; kitchen.talkQuietly 1F+ 1P-; kitchen.walk 1F+ 1P-; kitchen.watch 1F+ 1P-; "
        "library.beQuiet 0O+ 0P+; library.listen 0O- 0P+*2; library.talkLoudly 0P-; library.talkQuietly 0P-; "
        "library.walk 0O- 0P+; library.watch 0O- 0P+*2; office.beQuiet 1P-; office.listen 0O- 0P+*2; "
        "office.talkLoudly 0O- 1P+; office.talkQuietly 1P-; office.walk 0O- 0P+; office.watch 0O- 0P+*2; "
    ),
}


def tally_of(text: str, names: tuple[str, str] = ("honest", "liar")) -> Tally:
    tally = Tally()
    for entry in filter(None, (e.strip() for e in text.split(";"))):
        pair, *answers = entry.split()
        context, action = pair.split(".")
        for a in answers:
            kind, _, n = a.partition("*")
            who, op, yes = names[int(kind[0])], kind[1], kind[2] == "+"
            tally.count((context, action), (op, yes, who, None), int(n or 1))
    return tally


def text(tour: int) -> str:
    return "".join(TOURS[tour])


@pytest.mark.parametrize("tour", sorted(TOURS))
@pytest.mark.parametrize("names", [("honest", "liar"), ("zoe", "ann")])  # the names' order is no tie-break
def test_the_liar_of_a_lost_tour_is_found(tour, names):
    est = estimate(tally_of(text(tour), names))
    honest, liar = est.sources[names[0]], est.sources[names[1]]
    assert honest.error < 0.1 and liar.error > 0.9, (honest.error, liar.error)
    assert honest.reliability > 0.7 and liar.reliability == 0.0


@pytest.mark.parametrize("tour", [36, 82])
def test_the_liar_of_a_lost_tour_is_found_in_a_large_kb(tour):
    """The same answers over 70 copies of the contexts (2,100 pairs). The fit from the prior
    trusts the liar (judged wrong 0.001 of the time) and judges the honest person wrong only 0.225
    (tour 36) or 0.122 (tour 82) of the time: no one looks doubtful, yet only the restarts find the
    honest person. A rule that ran them only where someone looks doubtful (tried in round 42, to
    make a large KB's refit cheaper) fails here."""
    base, tally = tally_of(text(tour)), Tally()
    for copy in range(70):
        for (context, action), kinds in base.pairs.items():
            for kind, n in kinds.items():
                tally.count((f"{context}{copy}", action), kind, n)
    assert len(tally.pairs) >= 2000
    est = estimate(tally)
    assert est.error("honest") < 0.1 and est.error("liar") > 0.9, (est.error("honest"), est.error("liar"))


@pytest.mark.parametrize("tour", sorted(TOURS))
def test_the_kept_fit_is_a_mode_of_the_posterior_it_reports(tour):
    """No liar flag: the fit is a fixed point of EM under the documented prior (the careful Beta
    mixed with its mirror), and moving any rate a little lowers the log posterior it reports."""
    tally = tally_of(text(tour))
    est = estimate(tally)
    sources = sorted(tally.claims)
    problem = Problem(tally, sources, sorted(tally.pairs))
    error = [est.error(s) for s in sources]

    def logpost(e: list[float], rp: float, ro: float) -> float:
        return float(e_step(problem, e, rp, ro)[2].sum()) + log_prior(est.prior, e, rp, ro)

    top = logpost(error, est.permitted_rate, est.obligation_rate)
    assert top == pytest.approx(est.log_posterior, abs=1e-6)
    for i in range(len(sources)):
        for d in (-1e-3, 1e-3):
            moved = list(error)
            moved[i] = min(max(moved[i] + d, 1e-6), MAX_ERROR)
            assert logpost(moved, est.permitted_rate, est.obligation_rate) <= top + 1e-9
    for d in (-1e-3, 1e-3):
        assert logpost(error, est.permitted_rate + d, est.obligation_rate) <= top + 1e-9
        assert logpost(error, est.permitted_rate, est.obligation_rate + d) <= top + 1e-9


def test_a_careful_person_alone_is_estimated_as_before():
    """The mirror in the prior costs a careful person nothing: its share at e <= 0.4 is below
    1e-3 of the careful part's, so the M-step is the documented e = (a + wrong) / (b + n)."""
    prior = Prior()
    a, b = prior.error * prior.strength, prior.strength
    for e, wrong, n in [(0.1, 3.0, 30.0), (0.3, 60.0, 200.0), (0.4, 40.0, 100.0), (0.05, 10.0, 300.0)]:
        assert float(m_error(prior, wrong, n, e)) == pytest.approx((a + wrong) / (b + n), rel=1e-3)


def test_without_the_mirror_the_step_is_the_careful_one(monkeypatch):
    monkeypatch.setattr(est_mod, "CONTRARY", 0.0)
    prior = Prior()
    assert float(m_error(prior, 29.0, 30.0, 0.9)) == pytest.approx((1.0 + 29.0) / 40.0)


def test_the_incremental_refit_takes_the_same_step_beside_a_liar():
    """incremental.py's one EM step uses the same M-step (m_error): at the full fit's fixed point
    beside a liar it moves nothing, so a place that changes nothing needs no full refit."""
    tally = tally_of(text(82))
    est, kept = estimate(tally, keep=True)
    assert est.error("honest") < 0.1 < 0.9 < est.error("liar")
    move, logpost = FitStats(kept, est).step(tally, sorted(tally.pairs)[:3])  # pairs redone, unchanged
    assert move < MOVE and logpost == pytest.approx(est.log_posterior, abs=1e-6)


def test_kb_show_says_who_disagrees_and_whom_the_robot_follows():
    kb = NormKB("adaptive")
    tally = tally_of(text(35), ("ann", "bob"))
    for (c, a), kinds in sorted(tally.pairs.items()):
        for (op, yes, who, _own), n in sorted(kinds.items()):
            for _ in range(n):
                kb.add_answer(c, a, op, yes, source=who)
    kb.refit()
    found = disagreements(kb.read)
    assert len(found) == 1 and found[0].followed == "ann"
    assert "the robot follows ann" in found[0].words()
    lo, hi = error_interval(kb.read.sources()["bob"], Prior().strength)
    assert hi > 0.9 and lo < hi <= 1.0  # the interval is not cut at 0.5 any more


def _sparse_kb(seed: int) -> tuple[NormKB, dict[str, float]]:
    """Three people, 300 answers each over 1,200 pairs: most answers checked by no one else."""
    import random

    from knowledge import PEPPER_ACTIONS

    people = {"careful": 0.05, "usual": 0.10, "careless": 0.30}
    rng = random.Random(seed)
    truth = {}
    for c in range(200):
        for a in PEPPER_ACTIONS:
            p = rng.random() < 0.8
            truth[(f"c{c}", a)] = (p, p and rng.random() < 0.15)
    kb = NormKB("adaptive")
    for name, error in people.items():
        for c, a in rng.sample(sorted(truth), 150):
            p, o = truth[(c, a)]
            for op in (rng.choice(("P", "F")), "O"):
                right = {"P": p, "F": not p, "O": o}[op]
                kb.add_answer(c, a, op, (not right) if rng.random() < error else right, source=name)
    kb.refit()
    return kb, people


def test_the_interval_kb_show_gives_says_how_unsure_an_unchecked_estimate_is():
    """Issue 28, item 4: with 300 answers per person over 1,200 pairs the estimates may miss by
    more than 0.03 (bench/error_intervals.py: 21 of 30 within it over 10 seeds); the interval
    `kb show --sources` gives (Laplace's, over the EM's posterior) is wider than one that counts
    every answer as checked, covers the truth, and is the one printed."""
    from knowledge.sources import error_intervals, render_sources

    kb, people = _sparse_kb(seed=0)
    spans = error_intervals(kb.read)
    for name, error in people.items():
        s = kb.read.sources()[name]
        lo, hi = spans[name]
        clo, chi = error_interval(s, Prior().strength)
        assert lo <= error <= hi and lo <= s.error <= hi, (name, s.error, lo, hi)
        assert hi - lo > chi - clo
    assert f"({lo:.2f}-{hi:.2f})" in render_sources(kb.read, "text")
