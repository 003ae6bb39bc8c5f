"""bench/perception_stats.py's pieces that shape the shipped statistics: the pan order of the
simulated clips and the optional within-category whitening."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from perception_stats import pan_clip, pan_order, within_category_whitening  # noqa: E402


def test_within_category_whitening_shrinks_the_directions_photos_of_a_room_differ_in() -> None:
    """Two room types apart along axis 0, their photos spread along axis 1: after W the
    within-category spread along axis 1 shrinks relative to the between-category gap, and W
    is the inverse square root of the shrunk scatter."""
    rng = np.random.default_rng(0)
    n, k = 200, 4
    y = np.repeat(np.array(["a", "b"]), n)
    Z = np.zeros((2 * n, 1, k))
    Z[:, 0, 0] = np.where(y == "a", 1.0, -1.0)
    Z[:, 0, 1] = 3.0 * rng.normal(size=2 * n)
    Z[:, 0, 2:] = 0.1 * rng.normal(size=(2 * n, k - 2))
    W = within_category_whitening(Z, y, shrinkage=1.0)
    np.testing.assert_allclose(W, W.T, atol=1e-12)
    M = Z[:, 0] / np.linalg.norm(Z[:, 0], axis=1, keepdims=True)
    S = sum(((M[y == c] - M[y == c].mean(0)).T @ (M[y == c] - M[y == c].mean(0))) for c in ("a", "b")) / len(M)
    shrunk = S + np.trace(S) / k * np.eye(k)
    np.testing.assert_allclose(W @ shrunk @ W, np.eye(k), atol=1e-9)
    ratio = lambda X: np.abs(X[:, 1]).mean() / np.abs(X[:, 0]).mean()  # noqa: E731
    assert ratio(M @ W) < 0.7 * ratio(M)


def test_pan_clip_shows_the_photos_in_sweep_order() -> None:
    """A 40-frame clip over 3 photos shows them as PanSource's sweep does (so the split halves
    of a clip see mostly different photos), each photo's k-th frame taking its crop k mod 4."""
    order = pan_order(3)
    assert len(order) == 40 and set(order) == {0, 1, 2}
    assert set(order[:20]) != set(order[20:])
    F = np.arange(10 * 4 * 2, dtype=float).reshape(10, 4, 2)
    X = pan_clip(F, np.array([7, 2, 5]), order)
    assert X.shape == (40, 2)
    first = [tuple(x) for x in X[order == 0]]
    assert first[:5] == [tuple(F[7, j % 4]) for j in range(5)]
