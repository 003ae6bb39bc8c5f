"""A full refit computes every norm's interval over arrays (reliability.intervals); a new answer
computes its norm's one by one (reliability.norm_interval). Both must give the very same floats,
or a norm would differ by the last bit according to the way the KB was built (a snapshot is a
function of the evidence, and `store.check_consistent` compares stored norms with recomputed ones).
"""

from __future__ import annotations

import random

import pytest

import knowledge.reliability as rel
from knowledge import NormKB
from knowledge.ds import Interval
from knowledge.rows import Evidence

ACTIONS = ("talkLoudly", "talkQuietly", "beQuiet", "listen", "watch", "walk")
T = "2026-01-01T00:00:00+00:00"


def one_by_one(tally: rel.Tally, est: rel.Estimates, base_rate: bool) -> dict:
    out = {}
    for key in (*tally.votes, *(k for k in tally.given if k not in tally.votes)):
        iv = rel.norm_interval(key, tally, est, base_rate=base_rate)
        if iv is not None:
            out[key] = iv
    return out


def random_kb(seed: int) -> NormKB:
    """Answers of three people of random error rates (one no better than a coin) about random
    pairs, some recorded with a reliability of their own (certain ones among them, which can
    contradict each other totally), every operator, and a few norm-pack entries."""
    rng = random.Random(seed)
    kb = NormKB("adaptive")
    people = {"ann": rng.random() * 0.3, "bob": rng.random() * 0.5, "cat": 0.4 + rng.random() * 0.6}
    contexts = [f"place{i}" for i in range(rng.choice((12, 40, 120)))]
    truth: dict = {}
    for i in range(rng.choice((400, 1500))):
        c, a = rng.choice(contexts), rng.choice(ACTIONS)
        p, o = truth.setdefault((c, a), (rng.random() < 0.7, rng.random() < 0.25))  # no `hash`: the same KB in every process
        op = rng.choice("PPFO")
        right = {"P": p, "F": not p, "O": p and o}[op]
        who = rng.choice(list(people))
        said = right if rng.random() >= people[who] else not right
        own = rng.choice((None,) * 12 + (1.0, 0.9, 0.6))
        kb.add_answer(c, a, op, said, source=who, reliability=own, evidence_id=f"e{i}", location="l", time=T)
    for j in range(rng.randrange(6)):
        c, a = rng.choice(contexts), rng.choice(ACTIONS)
        kb.add_evidence(Evidence(f"pack{j}", c, a, "P", None, "pack", None, T, None,
                                 Interval(0.7, 1.0) if rng.random() < 0.5 else Interval(0.0, 0.2)))
    kb.refit()
    return kb


@pytest.mark.parametrize("seed", range(12))
def test_the_arrays_give_every_norm_the_very_floats_of_one_by_one(seed):
    kb = random_kb(seed)
    tally, est = kb.read.tally(), kb.read.estimates()
    assert sum(1 for k in tally.votes if k not in tally.given) >= rel._ARRAYS_FROM  # the arrays' path runs
    for base_rate in (True, False):
        fast, slow = rel.intervals(tally, est, base_rate=base_rate), one_by_one(tally, est, base_rate)
        assert list(fast.items()) == list(slow.items())  # the same keys in the same order, the same bits
        assert all(type(iv) is Interval for iv in fast.values())


def test_estimates_no_fit_gives_fail_as_one_by_one_does():
    """A rate edited into a snapshot by hand can make a norm's base rate, left one out, pass 1:
    the arrays then take the one-by-one path, which says so (found in review)."""
    from dataclasses import replace

    tally = rel.Tally()
    for i in range(70):
        tally.count((f"c{i}", "walk"), ("P", i % 3 != 0, "ann", None))
    est = replace(rel.estimate(tally), permitted_rate=1.0)
    with pytest.raises(ValueError, match="support weight must be in"):
        rel.norm_interval(("c0", "walk", "P"), tally, est)
    with pytest.raises(ValueError, match="support weight must be in"):
        rel.intervals(tally, est)


@pytest.mark.parametrize("seed", range(4))
def test_a_norm_answered_again_is_read_afresh_by_the_arrays(seed):
    """The arrays read each norm's votes from a row the tally keeps (Tally.vote_row) and drops
    when the norm's votes change: after more answers on norms already read (a new person's
    among them, and some of a reliability of their own), the arrays still give one by one's floats."""
    kb = random_kb(seed)
    tally = kb.read.tally()
    rel.intervals(tally, kb.read.estimates())
    read = set(tally.rows)
    assert read  # the rows were made
    rng = random.Random(seed)
    norms = sorted(k for k in tally.votes if k not in tally.given)
    for i in range(150):
        c, a, op = rng.choice(norms)
        kb.add_answer(c, a, rng.choice("PFO") if op == "P" else "O", rng.random() < 0.5,
                      source=rng.choice(("ann", "bob", "dan")), reliability=rng.choice((None, None, 0.8)),
                      evidence_id=f"again{i}", location="l", time=T)
    assert read - set(kb.read.tally().rows)  # the new answers dropped their norms' rows
    kb.refit()
    tally, est = kb.read.tally(), kb.read.estimates()
    for base_rate in (True, False):
        assert list(rel.intervals(tally, est, base_rate=base_rate).items()) == list(one_by_one(tally, est, base_rate).items())


#: reliability.INTERVALS -> the digest of every norm of `random_kb(0..2)`, each to 6 decimals.
INTERVALS_DIGEST = {1: "442c83938efdd39a2a7540554227bd671852125fb3fd585d0807448d39462eb7",
                    # 2: `dempster` from the counts (round 45); these adaptive norms did not move
                    2: "442c83938efdd39a2a7540554227bd671852125fb3fd585d0807448d39462eb7",
                    # 3: an obligation's belief held to the base rate's posterior (round 46, reliability.temper)
                    3: "04778b597d7458fabff82224132f45048f8fc7922c14579bf9870b85d05bbe86",
                    # 4: `temper` never below a norm's packs' Bel(O) (review 46b); these histories' packs
                    # are P entries, which give an obligation no belief: these norms did not move
                    4: "04778b597d7458fabff82224132f45048f8fc7922c14579bf9870b85d05bbe86"}


def test_a_change_to_the_norms_arithmetic_comes_with_a_new_intervals_version():
    """A snapshot sealed under this build's `reliability.INTERVALS` is trusted: its load checks a
    sample of its norms and its start-up recomputes none (knowledge/snapshot.py). So a change that
    gives some norm another value must bump INTERVALS, or such a snapshot keeps norms the code no
    longer gives. This digest of fixed histories' norms catches the change: bump INTERVALS and
    put the new digest beside it (round 44's obligation tempering moved it; so does `half`, a
    way of bench/calibration_ways.py that weighs answers half an sd more surely)."""
    import hashlib

    h = hashlib.sha256()
    for seed in range(3):
        for key, iv in sorted(random_kb(seed).read.view.norms.items()):
            h.update(f"{key}|{iv[0]:.6f}|{iv[1]:.6f}\n".encode())
    assert INTERVALS_DIGEST.get(rel.INTERVALS) == h.hexdigest(), (
        f"the norms' arithmetic changed (digest {h.hexdigest()}): bump knowledge.reliability.INTERVALS "
        "and record the digest in INTERVALS_DIGEST")
