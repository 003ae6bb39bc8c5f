"""The DS algebra over {A, not A}: intervals, negation, Dempster, Yager, discounting."""

import math

import pytest
from hypothesis import given, strategies as st

from knowledge import Interval, TotalConflictError, dempster, yager


@st.composite
def intervals(draw):
    a = draw(st.floats(0, 1))
    b = draw(st.floats(0, 1))
    return Interval(min(a, b), max(a, b))


@pytest.mark.parametrize("bel,pl", [(-0.1, 0.5), (0.6, 0.5), (0.2, 1.01), (math.nan, 1), (0, math.inf)])
def test_invalid_intervals_are_value_errors(bel, pl):
    with pytest.raises(ValueError):
        Interval(bel, pl)


def test_interval_is_immutable_and_unpacks():
    iv = Interval(0.25, 0.75)
    bel, pl = iv
    assert (bel, pl) == (0.25, 0.75)
    assert iv.masses == (0.25, 0.25, 0.5)
    with pytest.raises(AttributeError):
        iv.bel = 0.5  # type: ignore[misc]
    assert iv == Interval(0.25, 0.75) and hash(iv) == hash(Interval(0.25, 0.75))


@given(intervals())
def test_negation_is_an_involution(iv):
    assert iv.negation().negation().isclose(iv, 1e-12)
    n = iv.negation()
    assert n.bel == pytest.approx(1 - iv.pl) and n.pl == pytest.approx(1 - iv.bel)


@given(intervals(), intervals())
def test_dempster_commutative(x, y):
    try:
        xy = dempster(x, y)
    except TotalConflictError:
        with pytest.raises(TotalConflictError):
            dempster(y, x)
        return
    assert xy.isclose(dempster(y, x), 1e-9)


@given(intervals(), intervals(), intervals())
def test_dempster_associative_where_defined(x, y, z):
    try:
        left = dempster(dempster(x, y), z)
        right = dempster(x, dempster(y, z))
    except TotalConflictError:
        return
    assert left.isclose(right, 1e-6)


@given(intervals(), intervals())
def test_yager_never_fails_and_moves_conflict_to_ignorance(x, y):
    """Yager never raises, and never claims more than Dempster: Dempster shares the conflict out
    over A and not A, Yager gives it to ignorance, so Yager's interval holds Dempster's; with no
    conflict (one of them vacuous, or both on the same side) the two agree."""
    xy = yager(x, y)
    assert 0.0 <= xy.bel <= xy.pl <= 1.0
    assert xy.ignorance >= x.ignorance * y.ignorance - 1e-9  # what neither knows stays unknown
    try:
        d = dempster(x, y)
    except TotalConflictError:
        assert xy.isclose((0.0, 1.0), 1e-9)  # all of it conflict: nothing known
        return
    assert xy.bel <= d.bel + 1e-9 and xy.pl >= d.pl - 1e-9
    if (x.bel == 0.0 and y.bel == 0.0) or (x.pl == 1.0 and y.pl == 1.0):  # no conflict to move
        assert xy.isclose(d, 1e-9)


def test_yager_known_value():
    # 0.8 for A against 0.5 for not A: m(A) = 0.8 * 0.5 = 0.4, m(not A) = 0.2 * 0.5 = 0.1, and
    # the conflict 0.8 * 0.5 = 0.4 joins the ignorance 0.2 * 0.5: [0.4, 0.9] (Dempster: [0.67, 0.83])
    assert yager(Interval(0.8, 1), Interval(0, 0.5)).isclose((0.4, 0.9))
    assert yager(Interval(1, 1), Interval(0, 0)).isclose((0.0, 1.0))  # total conflict: vacuous
    assert yager(Interval(0.8, 1), Interval(0.8, 1)).isclose((0.96, 1.0))  # agreeing: as Dempster


def test_total_conflict_is_a_clear_error():
    with pytest.raises(TotalConflictError, match="totally conflicting"):
        dempster(Interval(1, 1), Interval(0, 0))


def test_dempster_known_value():
    # two independent 0.8 supports for A: m(A) = 1 - 0.2 * 0.2
    assert dempster(Interval(0.8, 1), Interval(0.8, 1)).isclose((0.96, 1.0))
    # 0.8 for A against 0.5 for not A: K = 0.4
    r = dempster(Interval(0.8, 1), Interval(0, 0.5))
    assert r.isclose((0.4 / 0.6, 1 - 0.1 / 0.6))


@given(intervals())
def test_discounting_ends(iv):
    assert iv.discount(1.0).isclose(iv, 1e-12)
    assert iv.discount(0.0) == Interval(0.0, 1.0)


@given(intervals(), st.floats(0, 1))
def test_discounting_only_widens(iv, r):
    d = iv.discount(r)
    assert d.bel <= iv.bel + 1e-12 and d.pl >= iv.pl - 1e-12
