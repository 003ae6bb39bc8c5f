"""What `eval scenes` measures beside its figures: the threshold-free open-set figures of its
trials (`open_set_diagnostics`) and the look ceiling (`ceiling_look`). Both know the test's labels:
they say how far a result is from the best any threshold or any look policy could do, and are
never a result themselves (perception/evaluate.py, docs/perception.md)."""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np


def open_set_diagnostics(trials: Sequence[tuple[Any, ...]]) -> dict[str, Any]:
    """Threshold-free figures of (revisit, nearest-prototype distance, nearest class right[, tour])
    trials.

    `nearest_location_accuracy`: revisits whose nearest prototype has the right class (with
    D = infinity; no threshold can do better with the nearest-prototype labeller).
    `distance_auc`: P(first-visit distance > revisit distance), ties counted half.
    `oracle_balanced`: the D (over the observed distances) maximising min(new, known) accuracy,
    chosen with the labels of these very trials, and the accuracies it gives.
    `oracle_other_tours`: the same D chosen on the other half of the tours (even / odd) and
    applied to this half, both halves pooled: what the best single threshold gives on tours it
    was not chosen on (the in-sample oracle's optimism is the difference).
    """
    rev = np.array([t[0] for t in trials], dtype=bool)
    d = np.array([t[1] for t in trials], dtype=np.float64)
    ok = np.array([t[2] for t in trials], dtype=bool)
    half = np.array([t[3] % 2 if len(t) > 3 else 0 for t in trials], dtype=int)
    out: dict[str, Any] = {"trials": len(trials), "nearest_location_accuracy": None, "distance_auc": None,
                           "oracle_balanced": None, "oracle_other_tours": None}
    if rev.any():
        out["nearest_location_accuracy"] = float(ok[rev].mean())
    if rev.any() and (~rev).any():
        a, b = d[~rev], d[rev]
        out["distance_auc"] = float(((a[:, None] > b[None]).sum() + 0.5 * (a[:, None] == b[None]).sum()) / (len(a) * len(b)))
        D, new, known = _balanced(d, rev, ok)
        out["oracle_balanced"] = {"D": D, "new_category_accuracy": new, "known_category_accuracy": known}
        hits_new, hits_known = [], []
        for h in (0, 1):
            train, test = half != h, half == h
            if not (rev[train].any() and (~rev[train]).any()):
                break
            D = _balanced(d[train], rev[train], ok[train])[0]
            hits_new += list(d[test & ~rev] >= D)
            hits_known += list((d[test & rev] < D) & ok[test & rev])
        else:
            if hits_new and hits_known:
                out["oracle_other_tours"] = {"new_category_accuracy": float(np.mean(hits_new)),
                                             "known_category_accuracy": float(np.mean(hits_known))}
    return out


def _balanced(d: np.ndarray, rev: np.ndarray, ok: np.ndarray) -> tuple[float, float, float]:
    """(D, new, known accuracy) of the D over the observed distances maximising min(new, known)."""
    best = None
    for D in np.unique(np.concatenate([d, d + 1e-9])):  # a trial is unknown when d >= D
        new = float((d[~rev] >= D).mean())
        known = float(((d[rev] < D) & ok[rev]).mean())
        if best is None or min(new, known) > min(best[1], best[2]):
            best = (float(D), new, known)
    assert best is not None
    return best


def ceiling_look(model: Any, X: np.ndarray, shown: int, ev: Any, truth: Any, most: int,
                 one_more: Callable[[np.ndarray, int], tuple[np.ndarray, int]]) -> tuple[np.ndarray, int, Any]:
    """The look ceiling (a diagnostic; it knows the truth): one more photo at a time
    (`one_more(X, shown)`) while the answer is wrong, up to `most` photos; the clip, photo count
    and evidence of the first right answer, or the first look's when none is right (nothing
    gained, no photo counted)."""
    X_c, shown_c, ev_c = X, shown, ev
    while ev_c.prediction != truth and shown_c < most:
        X_c, shown_c = one_more(X_c, shown_c)
        ev_c = model.evidence(X_c)
    return (X_c, shown_c, ev_c) if ev_c.prediction == truth else (X, shown, ev)


__all__ = ["ceiling_look", "open_set_diagnostics"]
