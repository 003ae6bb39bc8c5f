"""`normbot eval scenes`: the paper's protocol on a folder of `<category>/*.jpg` photos.

A tour takes K random categories, each visited at V locations, in random order; a location is a
pan clip over P photos of its category, used at no other location. At each location the model
predicts before it learns: a first visit is correct if predicted UNKNOWN, a revisit if predicted
the right label. After each tour, held-out photos of the tour's categories (whole photos, 5 per
category) are classified closed-set by the model's classifier (the forgetting check; the
softmax layer's figure is reported too), beside an offline linear classifier trained on all the
tour's frames at once (the upper bound), same normalised features and training settings.

Threshold-free figures say how separable the features are, whatever D is: for every prediction
after the first of a tour, the distance to the nearest prototype and whether that prototype's
class is right are kept (`open_set_diagnostics`): the nearest-location accuracy of revisits (the
most any D can give to known-category accuracy with this labeller), the AUC of first-visit
against revisit distances, and the single D that would have balanced new- and known-category
accuracy had it been chosen with the test's own labels (an oracle: a diagnostic, not a result).

Looking at more photos (`max_photos`): the second look (`SecondLook`) takes one more of a
place's photos while the evidence is unsure, before the answer; the learning look
(`learn_photos`) sweeps more of a place once it is named new, before it is learned; the look
ceiling (`look_ceiling`, perception/diagnostics.py) looks again exactly while the answer is
wrong, knowing the truth, the most any look policy could give. `mean_photos` counts them all.

Features of identical frames (same photo, same crop box) are computed once per run and reused:
the pixels, so the features, are the same. `timing_s.extract` is the median over the clips whose
frames were all computed afresh (always at least the first one), so it is a real clip's cost.
"""

from __future__ import annotations

import hashlib
import os
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from normbot.errors import PerceptionError

from .cbclpr import CBCLPR, UNKNOWN
from .corrections import NAME_ROUNDS, LabelRecord
from .diagnostics import ceiling_look, open_set_diagnostics
from .extractors import DEFAULT_EXTRACTOR, DEFAULT_FEATURES  # light: torch is imported when one is built
from .rehearsal import softmax, train_softmax
from .sources import PanSource, list_images, read_image

HELDOUT_PER_CATEGORY = 5
RECORDS = ("run", "tour", "none")  # EvalConfig.record


@dataclass
class EvalConfig:
    """What `evaluate_scenes` runs; the defaults are the paper's (10 locations of 5 categories)."""

    data_dir: str
    extractor: str = DEFAULT_EXTRACTOR
    features: str = DEFAULT_FEATURES
    weights: str | None = None
    tours: int = 20
    seed: int = 0
    categories: int = 5
    visits: int = 2
    photos: int = 3
    max_photos: int | None = None  # a second look at up to this many photos when unsure (SecondLook)
    look_margin: float | None = None  # SecondLook's margin and gap (None: its defaults)
    look_gap: float | None = None
    look_ceiling: bool = False  # diagnostic: look again while the answer is wrong, knowing the truth
    learn_photos: int = 0  # photos more of a place once it is named new, before it is learned
    device: str = "cpu"
    model_params: dict[str, Any] = field(default_factory=dict)
    cache_dir: str | None = None  # frames' features kept on disk for the next run (FeatureCache)
    forgetting_check: bool = True  # the held-out and offline figures after each tour (False: open-set figures only)
    label_noise: float | None = None  # a person wrong at this rate (perception/noisy.py); None: always right
    doubt: bool = False  # ask once more when a name contradicts what the robot sees (issue 32, item 1)
    doubt_factor: float | None = None  # its threshold, x D (None: perception.corrections.DOUBT_FACTOR)
    doubt_rounds: int = NAME_ROUNDS  # names doubted per place at most (a name after a "no" to a doubt is one more)
    # with doubt, the robot's record of the person (perception.corrections.LabelRecord): "run", one
    # over every tour (the robot knows its person); "tour", a fresh one each tour; "none", never wary
    record: str = "run"
    guess_margin: float | None = None  # with doubt, a "yes" to a near-thing guess too (CBCLPR.doubt; None: never)
    trace: bool = False  # with a label noise: every place's labelling in the figures' `trace` (bench/label_noise.py)


def load_categories(data_dir: str | Path) -> dict[str, list[Path]]:
    """The `<category>/` folders of `data_dir` and their images (sorted)."""
    root = Path(data_dir)
    if not root.is_dir():
        raise PerceptionError(f"{root}: not a folder; give a folder holding <category>/*.jpg")
    cats = {p.name: list_images(p) for p in sorted(root.iterdir()) if p.is_dir()}
    cats = {c: imgs for c, imgs in cats.items() if imgs}
    if len(cats) < 2:
        raise PerceptionError(f"{root}: needs at least 2 category folders with images, found {len(cats)}")
    return cats


class FeatureCache:
    """Extractor features per frame origin (photo path + crop box), computed once per run, and
    with `cache_dir` once for good: each photo's features are kept in `cache_dir/<space>-<fingerprint>/
    <hash of the photo's bytes>.npz`. The fingerprint is the feature space and the weights file
    (its name and size; ONNX Runtime and torch give the same features within 1e-4, so either
    reads the other's entries), or for an extractor that names no weights its output on a fixed
    test image: other weights or another extractor never read a stale entry; the photo's bytes,
    not its name, are the key."""

    def __init__(self, extractor: Any, cache_dir: str | Path | None = None) -> None:
        self.extractor = extractor
        self._feats: dict[str, np.ndarray] = {}
        self._dir: Path | None = None
        self._loaded: set[str] = set()
        if cache_dir is not None:
            weights = getattr(extractor, "weights", "")
            if weights:  # what fixes the features, whichever runtime computes them (equal within 1e-4)
                mark = hashlib.sha1(f"{extractor.name}\n{weights}".encode("utf-8"))
            else:  # an extractor that does not say: its output on a fixed image
                probe = np.linspace(0, 255, 64 * 64 * 3, dtype=np.float64).reshape(64, 64, 3).astype(np.uint8)
                mark = hashlib.sha1(np.round(np.asarray(extractor.embed([probe]), dtype=np.float64), 4).tobytes())
            self._dir = Path(cache_dir) / f"{extractor.name}-{mark.hexdigest()[:12]}"
            try:
                self._dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise PerceptionError(f"{cache_dir}: cannot make the feature cache there ({exc.strerror})") from exc

    def _file(self, photo: str) -> Path:
        assert self._dir is not None
        digest = hashlib.sha1(Path(photo).read_bytes()).hexdigest()[:24]
        return self._dir / f"{digest}.npz"

    def _load(self, photo: str) -> None:
        """Take in what the disk holds for one photo (once per run)."""
        if self._dir is None or photo in self._loaded:
            return
        self._loaded.add(photo)
        file = self._file(photo)
        if file.exists():
            try:
                with np.load(file, allow_pickle=False) as data:
                    for crop in data.files:
                        self._feats.setdefault(f"{photo}#{crop}", data[crop])
            except (OSError, ValueError):  # a damaged entry is recomputed and rewritten
                pass

    def _store(self, photo: str) -> None:
        if self._dir is None:
            return
        prefix = photo + "#"
        crops = {k[len(prefix):]: v for k, v in self._feats.items() if k.startswith(prefix)}
        file = self._file(photo)
        tmp = file.with_name(f".{file.stem}.{os.getpid()}.tmp.npz")
        np.savez(tmp, **crops)
        os.replace(tmp, file)

    def clip(self, source: PanSource) -> tuple[np.ndarray, float | None]:
        """Features [n, dim] of a clip, and the seconds its extraction took if nothing was cached
        (None otherwise)."""
        frames = list(source.frames())
        for photo in {f.origin.split("#", 1)[0] for f in frames}:
            self._load(photo)
        missing = list({f.origin: f for f in frames if f.origin not in self._feats}.values())  # a view met twice: once
        t0 = time.perf_counter()
        if missing:
            for f, v in zip(missing, self.extractor.embed([f.image for f in missing])):
                self._feats[f.origin] = v
            for photo in {f.origin.split("#", 1)[0] for f in missing}:
                self._store(photo)
        elapsed = time.perf_counter() - t0
        fresh = len(missing) == len({f.origin for f in frames})
        return np.stack([self._feats[f.origin] for f in frames]), (elapsed if fresh else None)

    def photo(self, path: Path) -> np.ndarray:
        """Features [1, dim] of a whole photo."""
        key = f"{path}#full"
        self._load(str(path))
        if key not in self._feats:
            self._feats[key] = self.extractor.embed([read_image(path)])[0]
            self._store(str(path))
        return self._feats[key][None]


class SilentProgress:
    """A progress bar that shows nothing (the stand-in off a terminal, and for scripts)."""

    def update(self, n: int = 1) -> None: ...

    def set_postfix_str(self, s: str) -> None: ...

    def set_description(self, desc: str) -> None: ...

    def close(self) -> None: ...


def no_progress(total: int) -> SilentProgress:
    """`evaluate_scenes(progress=no_progress)`: no bar, even on a terminal."""
    return SilentProgress()


def _progress(total: int) -> Any:
    """A tqdm bar on a terminal, else a silent stand-in."""
    if sys.stderr.isatty():
        try:
            from tqdm import tqdm

            return tqdm(total=total, desc="locations", unit="place", file=sys.stderr, dynamic_ncols=True)
        except ImportError:  # pragma: no cover
            pass
    return SilentProgress()


def evaluate_scenes(cfg: EvalConfig, extractor: Any | None = None, progress: Callable[[int], Any] = _progress,
                    cache: FeatureCache | None = None) -> dict[str, Any]:
    """Run the tours and return the figures (see the module docstring for the protocol). A
    `cache` given is used (and kept) instead of one made from `cfg.cache_dir`: runs in one
    process then read each photo's features from disk once."""
    if cfg.record not in RECORDS:
        raise PerceptionError(f"record must be one of {', '.join(RECORDS)}, got {cfg.record!r}")
    cats = load_categories(cfg.data_dir)
    if not 1 <= cfg.categories <= len(cats):
        raise PerceptionError(f"--categories {cfg.categories}: {cfg.data_dir} has {len(cats)} categories")
    if cfg.tours < 1 or cfg.visits < 1 or cfg.photos < 1:
        raise PerceptionError("--tours, --visits and --photos must each be at least 1")
    most = cfg.photos if cfg.max_photos is None else cfg.max_photos
    if most < cfg.photos:
        raise PerceptionError(f"--max-photos {most} is below --photos {cfg.photos}")
    if cfg.learn_photos < 0:
        raise PerceptionError(f"learn_photos must be >= 0, got {cfg.learn_photos}")
    if (cfg.look_ceiling or cfg.learn_photos) and cfg.max_photos is None:
        raise PerceptionError("--look-ceiling and --learn-photos look at more photos: give --max-photos M too")
    look = None
    if cfg.max_photos is not None and not cfg.look_ceiling:
        from .looking import SecondLook

        defaults = SecondLook()
        look = SecondLook(margin=defaults.margin if cfg.look_margin is None else cfg.look_margin,
                          gap=defaults.gap if cfg.look_gap is None else cfg.look_gap)
    need = cfg.visits * most + HELDOUT_PER_CATEGORY  # a place has `most` photos, looked at or not
    short = [c for c, imgs in cats.items() if len(imgs) < need]
    if short:
        raise PerceptionError(
            f"categories {short} have fewer than {need} photos ({cfg.visits} visits x {most} photos "
            f"+ {HELDOUT_PER_CATEGORY} held out); lower --visits or --photos"
        )
    bar = progress(cfg.tours * cfg.categories * cfg.visits)  # first: building the extractor can take a while
    bar.set_description(f"building the {cfg.extractor} extractor")
    if cache is not None:
        extractor = cache.extractor
    elif extractor is None:
        from .extractors import make_extractor

        try:
            extractor = make_extractor(cfg.extractor, features=cfg.features, weights=cfg.weights, device=cfg.device)
        except BaseException:
            bar.close()
            raise
    cache = cache or FeatureCache(extractor, cfg.cache_dir)
    rng = np.random.default_rng(cfg.seed)
    person = None
    if cfg.label_noise is not None or cfg.doubt:
        from .noisy import FalliblePerson

        if not 0.0 <= (cfg.label_noise or 0.0) <= 1.0:
            raise PerceptionError(f"--label-noise must be within [0, 1], got {cfg.label_noise}")
        person = FalliblePerson(cfg.label_noise or 0.0, seed=cfg.seed, doubt=cfg.doubt, doubt_factor=cfg.doubt_factor,
                                doubt_rounds=cfg.doubt_rounds, guess_margin=cfg.guess_margin,
                                record=LabelRecord() if cfg.doubt and cfg.record != "none" else None)
    names = sorted(cats)
    new_hits: list[bool] = []
    known_hits: list[bool] = []
    held_hits: list[bool] = []
    held_softmax: list[bool] = []
    off_hits: list[bool] = []
    times: dict[str, list[float]] = {"extract": [], "predict": [], "cluster": [], "train": [], "total": []}
    D_values = []
    trials: list[tuple[bool, float, bool]] = []  # (revisit, nearest distance, nearest class right)
    looked: list[int] = []  # photos looked at per place
    trace: list[dict[str, Any]] = []  # with cfg.trace: how each place was labelled and learned
    try:
        for tour in range(cfg.tours):
            chosen = [names[i] for i in rng.choice(len(names), cfg.categories, replace=False)]
            locations, heldout = [], []
            for c in chosen:
                pick = rng.choice(len(cats[c]), need, replace=False)
                photos = [cats[c][i] for i in pick]
                for v in range(cfg.visits):  # a place has `most` photos; the first `photos` are looked at
                    locations.append((c, photos[v * most : (v + 1) * most]))
                heldout += [(c, p) for p in photos[cfg.visits * most :]]
            order = rng.permutation(len(locations))
            bar.set_description(f"tour {tour + 1}/{cfg.tours}: places (features, predict, learn)")
            model = CBCLPR(extractor=extractor.name, seed=cfg.seed + tour, **cfg.model_params)
            if person is not None and person.record is not None and cfg.record == "tour":
                person.record = LabelRecord()  # a new robot that has not met the person
            seen: set[str] = set()
            tour_X, tour_y = [], []
            for i in order:
                label, photos = locations[i]
                X, t_extract = cache.clip(PanSource(photos[: cfg.photos]))
                if t_extract is not None:
                    times["extract"].append(t_extract)
                t0 = time.perf_counter()
                ev = model.evidence(X)
                shown = cfg.photos
                truth = label if label in seen else UNKNOWN
                while look is not None and shown < most and look.unsure(ev):  # a second look: one more photo
                    X, shown = _one_more(cache, X, photos, shown, cfg.photos)
                    ev = model.evidence(X)
                if cfg.look_ceiling:
                    X, shown, ev = ceiling_look(model, X, shown, ev, truth, most,
                                                lambda X, n: _one_more(cache, X, photos, n, cfg.photos))
                pred = ev.prediction
                t_pred = time.perf_counter() - t0
                if model.is_fitted:
                    nearest, distance = model.nearest(X)
                    trials.append((label in seen, distance, nearest == label, tour))
                if label not in seen:  # told it is new: a learning look, more views before it is learned
                    for _ in range(min(cfg.learn_photos, most - shown)):
                        X, shown = _one_more(cache, X, photos, shown, cfg.photos)
                looked.append(shown)
                (known_hits if label in seen else new_hits).append(pred == truth)
                told = label if person is None else person.label(model, X, pred, label, key=(tour, int(i)))
                model.learn_many(X, told, place=f"{tour}-{i}")
                if person is not None:
                    person.learned(told, label, model.last_aside_)
                    if cfg.trace:
                        trace.append({"tour": tour, "place": int(i), "category": label, "revisit": label in seen,
                                      "prediction": pred, "right": pred == truth, "told": told,
                                      "ratio": _ratio(ev.distance, ev.threshold), "gap": _ratio(ev.runner_up - ev.distance, ev.threshold),
                                      "aside": bool(model.last_aside_), **person.last})
                seen.add(label)
                tour_X.append(X)
                tour_y += [label] * len(X)
                times["predict"].append(t_pred)
                times["cluster"].append(model.last_timing_["cluster"])
                times["train"].append(model.last_timing_["train"])
                bar.update(1)
            D_values.append(model.D_)
            if cfg.forgetting_check:
                bar.set_description(f"tour {tour + 1}/{cfg.tours}: {len(heldout)} held-out photos (forgetting check)")
                held_hits += _heldout(model, cache, heldout)
                held_softmax += _heldout(model, cache, heldout, "softmax")
                off_hits += _offline(model, np.vstack(tour_X), tour_y, cache, heldout, cfg.seed + tour)
            bar.set_postfix_str(f"new {np.mean(new_hits):.2f} known {np.mean(known_hits) if known_hits else 0:.2f}")
    finally:
        bar.close()
    med = {k: (statistics.median(v) if v else 0.0) for k, v in times.items()}
    med["total"] = med["extract"] + med["predict"] + med["cluster"] + med["train"]
    mean = lambda xs: float(np.mean(xs)) if xs else None  # noqa: E731  (null in JSON: no trials)
    return {
        "new_category_accuracy": mean(new_hits),
        "known_category_accuracy": mean(known_hits),
        "heldout_accuracy": mean(held_hits),
        "offline_accuracy": mean(off_hits),
        "tours": cfg.tours,
        "locations": cfg.tours * cfg.categories * cfg.visits,
        "timing_s": {k: round(v, 4) for k, v in med.items()},
        "new_trials": len(new_hits),
        "known_trials": len(known_hits),
        "heldout_trials": len(held_hits),
        "heldout_accuracy_softmax_layer": mean(held_softmax),
        "extractor": extractor.name,
        "categories": cfg.categories,
        "visits": cfg.visits,
        "photos": cfg.photos,
        "max_photos": most,
        "mean_photos": float(np.mean(looked)) if looked else float(cfg.photos),
        "look_ceiling": cfg.look_ceiling,
        "learn_photos": cfg.learn_photos,
        "min_new_known": min(mean(new_hits) or 0.0, mean(known_hits) or 0.0),
        "seed": cfg.seed,
        "frames_per_location": PanSource([]).n_frames,
        "distance_threshold_median": float(np.median(D_values)),
        "open_set_diagnostics": open_set_diagnostics(trials),
        "data_dir": str(cfg.data_dir),
        **({} if person is None else {"label_noise": cfg.label_noise or 0.0, "doubt": cfg.doubt,
                                      "record": cfg.record if person.record is not None else "none",
                                      "aside_gate": cfg.model_params.get("aside_gate"),
                                      "labelling": person.tally.figures(),
                                      **({"trace": trace} if cfg.trace else {})}),
    }


def _ratio(d: float, D: float) -> float | None:
    """d / D for the trace (None before anything is learned, or with one class for a runner-up)."""
    return d / D if np.isfinite(d) and np.isfinite(D) and D > 0 else None


def _one_more(cache: FeatureCache, X: np.ndarray, photos: list[Path], shown: int, first: int) -> tuple[np.ndarray, int]:
    """The clip X of a place's first `shown` photos with the next one added (a pan over it as long
    as each of the `first` photos had), and the photos now shown."""
    more, _ = cache.clip(PanSource([photos[shown]], duration_s=PanSource([]).duration_s / first))
    return np.vstack([X, more]), shown + 1


def _heldout(model: CBCLPR, cache: FeatureCache, heldout: list[tuple[str, Path]], classifier: str | None = None) -> list[bool]:
    """Closed-set check of the model's classifier on held-out whole photos (forgetting)."""
    out = []
    for label, path in heldout:
        probs = model.class_proba(cache.photo(path), classifier)
        out.append(model.classes_[int(np.argmax(probs))] == label)
    return out


def _offline(
    model: CBCLPR, X: np.ndarray, y: list[str], cache: FeatureCache, heldout: list[tuple[str, Path]], seed: int
) -> list[bool]:
    """The upper bound: the same linear layer trained on all the tour's frames at once."""
    classes = sorted(set(y))
    Z = model.transform(X)
    yi = np.array([classes.index(v) for v in y])
    W, b = train_softmax(
        Z, yi, np.zeros((len(classes), Z.shape[1]), np.float32), np.zeros(len(classes), np.float32),
        lr=model.lr, momentum=model.momentum, weight_decay=model.weight_decay,
        epochs=model.epochs, batch_size=model.batch_size, rng=np.random.default_rng(seed),
    )
    out = []
    for label, path in heldout:
        p = softmax(model.transform(cache.photo(path)).astype(np.float32) @ W.T + b).mean(axis=0)
        out.append(classes[int(np.argmax(p))] == label)
    return out
