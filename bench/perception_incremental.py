"""Class-incremental benchmark of CBCL-PR's softmax layer, beside a port of the authors' loop.

The categories of --data come one per increment, in a seeded random order. Per category,
--train photos are learned (their 4 pan crops: the frames a location's clip is made of; one
`learn_many` per category) and --test other photos are held out; after each increment every
variant classifies the whole held-out photos of all categories seen so far, closed-set, with
its linear softmax layer. All variants see the same cached features (bench/scene_features.py),
normalised by CBCLPR's own transform.

Variants:
- `authors`: the authors' training loop (aliayub7/CBCL-PR, main_file.py + my_model.py +
  training_functions.py), ported to torch here: a FRESH `Net` (one nn.Linear, built after
  `torch.manual_seed(seed)`) per increment; SGD lr 0.01, momentum 0.9, weight decay 5e-4; 25
  epochs of batch 64; every epoch reseeds (`torch.manual_seed(seed)`) before `randperm`, so all
  epochs use the same order. It trains on the new frames plus pseudo-samples drawn the authors'
  way (`np.random.seed(seed)` each increment, then per centroid `multivariate_normal(c,
  diag(cov), count)`, a singleton replayed as itself) from the Agg-Var centroids and
  covariances of the shipped CBCLPR as they were before the increment. Reported: the accuracy
  after the last epoch. The authors print the BEST epoch's accuracy on this same test set
  (`train_model` evaluates every epoch); that figure is given too, as `authors (best epoch,
  peeking)`: it chooses with the test labels.
- `CBCLPR warm|fresh lr=...`: the real `CBCLPR(layer_init=..., lr=...)`, other settings as
  shipped (its replay caps, 400 per class / 2000 in all, do not bind at 60 photos x 4 crops).
  With --photos-per-location P it learns each class as locations of P photos, one `learn_many`
  each, as the robot does (the port keeps one increment per class).

Seconds per increment: `authors` = sampling + SGD (the per-epoch test evaluation left out);
CBCLPR = `last_timing_["train"]` (sampling + SGD) and, in brackets, the whole `learn_many`
(summed over the class's locations).
torch runs on 1 thread, as the authors set (OMP_NUM_THREADS=1 in get_centroids.py).

Run: python bench/perception_incremental.py [--seeds 0 1 2] [--train 60] [--test 40]
     [--data ../shared/data/scenes/places365_rooms] [--cache /tmp/fc] [--lrs 0.01 0.05 0.1 0.3]
     [--photos-per-location P] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from machine import describe  # noqa: E402

from perception.cbclpr import CBCLPR  # noqa: E402

AUTHORS_LR, AUTHORS_MOMENTUM, AUTHORS_WD, AUTHORS_EPOCHS, AUTHORS_BATCH = 0.01, 0.9, 5e-4, 25, 64

# a replay source: per learned class, (centroids [m, d], counts [m], diagonal covariances [m, d])
ReplaySource = list[tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass
class Task:
    """One class-incremental run: per increment the new class's frames and held-out photos."""

    order: list[str]
    train: list[np.ndarray]  # [n_frames, dim] raw features of increment t's class
    test: list[np.ndarray]  # [n_photos, dim] raw features of increment t's held-out photos


@dataclass
class Curve:
    """Accuracy after each increment and seconds per increment of one variant on one task."""

    acc: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    total_seconds: list[float] = field(default_factory=list)


def make_task(pooled: np.ndarray, labels: np.ndarray, seed: int, n_train: int, n_test: int) -> Task:
    """Seeded class order and per-class photo split; train = pan crops, test = whole photos."""
    rng = np.random.default_rng(seed)
    names = sorted(set(labels.tolist()))
    order = [names[i] for i in rng.permutation(len(names))]
    train, test = [], []
    for name in order:
        idx = np.flatnonzero(labels == name)
        if len(idx) < n_train + n_test:
            raise SystemExit(f"{name}: {len(idx)} photos, fewer than --train {n_train} + --test {n_test}")
        idx = idx[rng.permutation(len(idx))]
        train.append(pooled[idx[:n_train], 0:4].reshape(-1, pooled.shape[-1]).astype(np.float64))
        test.append(pooled[idx[n_train : n_train + n_test], 4].astype(np.float64))
    return Task(order, train, test)


def seen_test(task: Task, t: int) -> tuple[np.ndarray, np.ndarray]:
    """Held-out photos of increments 0..t and their increment indices."""
    X = np.vstack(task.test[: t + 1])
    y = np.concatenate([np.full(len(task.test[i]), i) for i in range(t + 1)])
    return X, y


FEATURE_SPACE = "efficientnet_lite0"  # of the cached features CBCLPR is fed (main() sets it from --extractor)


def run_cbclpr(task: Task, seed: int, record: list[ReplaySource] | None = None, location_frames: int | None = None,
               **params: Any) -> tuple[Curve, CBCLPR]:
    """The real CBCLPR, one `learn_many` per class (or per `location_frames` frames of it, as the
    robot learns a room type location by location); `record` gets its clusters before each class."""
    model = CBCLPR(seed=seed, **{"extractor": FEATURE_SPACE, **params})
    curve = Curve()
    for t, (X, name) in enumerate(zip(task.train, task.order)):
        if record is not None:
            record.append([(c.centroids.copy(), c.counts.copy(), c.covariances().copy())
                           for c in getattr(model, "clusters_", [])])
        step = location_frames or len(X)
        total = train = 0.0
        for s in range(0, len(X), step):
            t0 = time.perf_counter()
            model.learn_many(X[s : s + step], name)
            total += time.perf_counter() - t0
            train += model.last_timing_["train"]
        curve.total_seconds.append(total)
        curve.seconds.append(train)
        Xt, yt = seen_test(task, t)
        pred = [int(np.argmax(model.class_proba(x[None], "softmax"))) for x in Xt]
        curve.acc.append(float(np.mean(np.asarray(pred) == yt)))
    return curve, model


def authors_replay(source: ReplaySource, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Pseudo-samples as main_file.py draws them: np.random reseeded, then per centroid of every
    old class `count` samples of N(c, diag(cov)), a centroid of count 1 as itself."""
    np.random.seed(seed)
    xs: list[np.ndarray] = []
    ys: list[int] = []
    for k, (cents, counts, covs) in enumerate(source):
        for c, n, cov in zip(cents, counts, covs):
            if n > 1:
                xs.extend(np.random.multivariate_normal(c, np.diag(cov), int(n)))
                ys.extend([k] * int(n))
            else:
                xs.append(c)
                ys.append(k)
    if not xs:
        return np.zeros((0, 0)), np.zeros(0, dtype=np.int64)
    return np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.int64)


def authors_train(
    x: np.ndarray, y: np.ndarray, x_test: np.ndarray, y_test: np.ndarray, n_classes: int, seed: int,
    *, lr: float = AUTHORS_LR, epochs: int = AUTHORS_EPOCHS, batch_size: int = AUTHORS_BATCH,
) -> tuple[float, float, float]:
    """One increment of the authors' loop: a fresh Net, SGD, the per-epoch reseed before randperm.

    Returns (accuracy after the last epoch, best epoch's accuracy on the test set, seconds of
    training without the per-epoch evaluation).
    """
    import torch
    from torch import nn

    torch.manual_seed(seed)  # Net.__init__
    net = nn.Sequential(nn.Linear(x.shape[1], n_classes))
    opt = torch.optim.SGD(net.parameters(), lr=lr, momentum=AUTHORS_MOMENTUM, weight_decay=AUTHORS_WD)
    criterion = nn.CrossEntropyLoss()
    xt, yt = torch.from_numpy(x).float(), torch.from_numpy(y).long()
    xe, ye = torch.from_numpy(x_test).float(), torch.from_numpy(y_test).long()
    best, acc, spent = 0.0, 0.0, 0.0
    for _ in range(epochs):
        t0 = time.perf_counter()
        torch.manual_seed(seed)  # single_batch_train reseeds every epoch: the same order each time
        np.random.seed(seed)
        random.seed(seed)
        net.train()
        perm = torch.randperm(xt.shape[0])
        for i in range(0, xt.shape[0], batch_size):
            idx = perm[i : i + batch_size]
            opt.zero_grad()
            loss = criterion(net(xt[idx]), yt[idx])
            loss.backward()
            opt.step()
        spent += time.perf_counter() - t0
        net.eval()
        with torch.no_grad():
            acc = float((net(xe).argmax(1) == ye).float().mean())
        best = max(best, acc)
    return acc, best, spent


def run_authors(task: Task, seed: int, sources: list[ReplaySource], normalise: Callable[[np.ndarray], np.ndarray],
                lr: float = AUTHORS_LR) -> tuple[Curve, Curve]:
    """The authors' loop over the task (final-epoch curve, best-epoch curve), trained on the
    normalised frames plus pseudo-samples from `sources` (CBCLPR's clusters before each step)."""
    final, best = Curve(), Curve()
    for t in range(len(task.order)):
        t0 = time.perf_counter()
        old_x, old_y = authors_replay(sources[t], seed)
        sampling = time.perf_counter() - t0
        Z = normalise(task.train[t])
        x = np.vstack([old_x, Z]) if len(old_x) else Z
        y = np.concatenate([old_y, np.full(len(Z), t, dtype=np.int64)])
        Xt, yt = seen_test(task, t)
        acc, top, spent = authors_train(x, y, normalise(Xt), yt, t + 1, seed, lr=lr)
        final.acc.append(acc)
        best.acc.append(top)
        for c in (final, best):
            c.seconds.append(sampling + spent)
            c.total_seconds.append(sampling + spent)
    return final, best


def run_all(task: Task, seed: int, lrs: Sequence[float], location_frames: int | None = None) -> dict[str, Curve]:
    """Every variant on one task: the authors' port, CBCLPR with its defaults, and the lr grid."""
    sources: list[ReplaySource] = []
    out: dict[str, Curve] = {}
    run_cbclpr(task, seed, record=sources)  # the port's replay: the clusters after whole classes
    shipped, model = run_cbclpr(task, seed, location_frames=location_frames)
    out["authors"], out["authors (best epoch, peeking)"] = run_authors(task, seed, sources, model.transform)
    d = model.get_params()
    out[f"CBCLPR defaults ({d['layer_init']}, lr={d['lr']:g})"] = shipped
    for init in ("warm", "fresh"):
        for lr in lrs:
            out[f"CBCLPR {init} lr={lr:g}"] = run_cbclpr(task, seed, location_frames=location_frames, layer_init=init, lr=lr)[0]
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description="Class-incremental accuracy and seconds per increment of CBCLPR's softmax layer "
        "(warm/fresh, an lr grid) beside a torch port of the authors' training loop, on cached features.",
        epilog="Features come from bench/scene_features.py's cache (computed there if absent: slow on 2 cores).",
    )
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared/data/scenes/places365_rooms",
                    help="a folder of <category>/*.jpg (default: %(default)s)")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/fc"), help="feature cache folder (default: %(default)s)")
    ap.add_argument("--extractor", default="efficientnet_lite0", help="network of the cached features (default: %(default)s)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="seeds: class order, split, model (default: 0 1 2)")
    ap.add_argument("--train", type=int, default=60, help="train photos per class (4 pan crops each; default 60)")
    ap.add_argument("--test", type=int, default=40, help="held-out whole photos per class (default 40)")
    ap.add_argument("--lrs", type=float, nargs="+", default=[0.01, 0.05, 0.1, 0.3],
                    help="lr grid for CBCLPR warm and fresh (default: 0.01 0.05 0.1 0.3)")
    ap.add_argument("--photos-per-location", type=int, metavar="P",
                    help="CBCLPR learns each class as locations of P photos (one learn_many each, as the "
                    "robot does); default: the whole class at once, as the authors' increments. The port "
                    "always learns one increment per class")
    ap.add_argument("--json", type=Path, help="also write every curve, per seed, to this file")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(1)
    print(describe())
    print(f"torch {torch.__version__} (1 thread), numpy {np.__version__}")
    from scene_features import photo_features

    global FEATURE_SPACE
    FEATURE_SPACE = args.extractor  # pooled features: the network's name is the feature space
    F = photo_features(args.data, args.extractor, args.cache)
    print(f"{args.data.name}: {len(F.labels)} photos, {args.extractor} pooled features; "
          f"{args.train} train (x4 pan crops) / {args.test} test photos per class; seeds {args.seeds}; "
          f"CBCLPR learns {'whole classes' if args.photos_per_location is None else f'locations of {args.photos_per_location} photos'}")
    defaults = CBCLPR().get_params()
    print(f"CBCLPR defaults: layer_init={defaults['layer_init']!r}, lr={defaults['lr']:g}, epochs={defaults['epochs']}")

    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        def tqdm(it: Any, **_: Any) -> Any:  # noqa: E306
            return it
    # torch's first optimiser imports much of torch lazily: pay that before anything is timed
    authors_train(np.zeros((2, 2)), np.zeros(2, dtype=np.int64), np.zeros((1, 2)), np.zeros(1, dtype=np.int64), 2, 0, epochs=1)
    results: dict[int, dict[str, Curve]] = {}
    for seed in tqdm(args.seeds, desc="seeds", disable=not sys.stderr.isatty()):
        task = make_task(F.pooled, F.labels, seed, args.train, args.test)
        per = args.photos_per_location
        results[seed] = run_all(task, seed, args.lrs, None if per is None else 4 * per)
        print(f"seed {seed}: order {task.order}", flush=True)

    names = list(results[args.seeds[0]])
    n_inc = len(results[args.seeds[0]][names[0]].acc)
    head = " | ".join(f"after {t + 1}" for t in range(n_inc))
    print(f"\nmean over seeds {args.seeds}; accuracy on the held-out photos of the classes seen so far")
    print(f"| variant | {head} | final per seed | s / increment (train; learn_many) |")
    print("| --- |" + " --- |" * (n_inc + 2))
    for name in names:
        acc = np.mean([results[s][name].acc for s in args.seeds], axis=0)
        per_seed = " / ".join(f"{results[s][name].acc[-1]:.3f}" for s in args.seeds)
        sec = np.mean([results[s][name].seconds for s in args.seeds])
        tot = np.mean([results[s][name].total_seconds for s in args.seeds])
        cells = " | ".join(f"{a:.3f}" for a in acc)
        timing = f"{sec:.3f}" if name.startswith("authors") else f"{sec:.3f} ({tot:.3f})"
        print(f"| {name} | {cells} | {per_seed} | {timing} |")
    if args.json:
        args.json.write_text(json.dumps({str(s): {k: vars(c) for k, c in r.items()} for s, r in results.items()}, indent=1))
        print(f"curves written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
