"""Pseudo-rehearsal and the linear softmax classifier of CBCL-PR.

Old classes are replayed from their Agg-Var clusters: a centroid that represents n vectors gives n
samples of N(c, Sigma) (a singleton replays as itself, as in the authors' code); a cap bounds the
replay per class (counts scaled down, at least one per centroid) so training time grows linearly
with the number of classes. The classifier is one linear layer with softmax, trained by mini-batch
SGD with momentum and weight decay (torch.optim.SGD's update rule, written in numpy: for these
sizes numpy is faster than torch's per-step overhead).
"""

from __future__ import annotations

import numpy as np


def replay_counts(counts: np.ndarray, cap: int | None) -> np.ndarray:
    """Pseudo-exemplars per centroid: its count, scaled down so the class total is <= cap."""
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    if cap is None or total <= cap:
        return counts.copy()
    scaled = np.floor(counts * (cap / total)).astype(np.int64)
    return np.maximum(scaled, 1)


def pseudo_exemplars(
    centroids: np.ndarray,
    counts: np.ndarray,
    covariances: np.ndarray,
    rng: np.random.Generator,
    cap: int | None = None,
) -> np.ndarray:
    """Samples [sum(replay_counts), d] drawn from N(centroid, covariance) per centroid.

    `covariances` is [m, d] (diagonal) or [m, d, d] (full). A centroid of count 1, or one whose
    covariance is zero, is replayed as itself.
    """
    reps = replay_counts(counts, cap)
    d = centroids.shape[1]
    out = np.empty((int(reps.sum()), d))
    at = 0
    full = covariances.ndim == 3
    for c, n_orig, n, cov in zip(centroids, counts, reps, covariances):
        n = int(n)
        if n_orig <= 1 or not np.any(cov):
            out[at : at + n] = c
        elif full:
            # eigh handles the rank-deficient covariances that few vectors give
            vals, vecs = np.linalg.eigh(cov)
            root = vecs * np.sqrt(np.clip(vals, 0.0, None))
            out[at : at + n] = c + rng.standard_normal((n, d)) @ root.T
        else:
            out[at : at + n] = c + rng.standard_normal((n, d)) * np.sqrt(np.clip(cov, 0.0, None))
        at += n
    return out


def softmax(logits: np.ndarray) -> np.ndarray:
    """Row-wise softmax, numerically stable."""
    z = logits - logits.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def init_linear(k: int, d: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A new linear layer (W [k, d], b [k]) initialised as torch's `nn.Linear`: weights and
    biases uniform in +-1/sqrt(d) (kaiming-uniform with a = sqrt(5))."""
    bound = 1.0 / np.sqrt(d)
    W = rng.uniform(-bound, bound, (k, d)).astype(np.float32)
    b = rng.uniform(-bound, bound, k).astype(np.float32)
    return W, b


def train_softmax(
    X: np.ndarray,
    y: np.ndarray,
    W: np.ndarray,
    b: np.ndarray,
    *,
    lr: float,
    momentum: float,
    weight_decay: float,
    epochs: int,
    batch_size: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Train the linear softmax layer (W [k, d], b [k]) on (X, y) with SGD; returns new (W, b).

    Cross-entropy loss averaged over each mini-batch; weight decay on W and b as torch applies
    it (added to the gradient); momentum buffers start at zero each call.
    """
    X = np.asarray(X, dtype=np.float32)
    W = W.astype(np.float32, copy=True)
    b = b.astype(np.float32, copy=True)
    vW = np.zeros_like(W)
    vb = np.zeros_like(b)
    n = len(X)
    k = W.shape[0]
    onehot = np.eye(k, dtype=np.float32)[y]
    for _ in range(epochs):
        order = rng.permutation(n)
        for s in range(0, n, batch_size):
            idx = order[s : s + batch_size]
            xb = X[idx]
            p = softmax(xb @ W.T + b)
            g = (p - onehot[idx]) / len(idx)
            gW = g.T @ xb + weight_decay * W
            gb = g.sum(axis=0) + weight_decay * b
            vW = momentum * vW + gW
            vb = momentum * vb + gb
            W -= lr * vW
            b -= lr * vb
    return W, b
