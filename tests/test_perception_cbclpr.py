"""CBCL-PR: Agg-Var, covariances, pseudo-rehearsal, learning, unknown detection, persistence."""

from __future__ import annotations

import numpy as np
import pytest

from normbot.errors import ModelFormatError, PerceptionError
from perception.aggvar import Clusters, agg_var, budget_quotas, merge_groups, reduce_to
from perception.cbclpr import CBCLPR, UNKNOWN
from perception.rehearsal import pseudo_exemplars, replay_counts

DIM = 16


def test_aggvar_hand_computed() -> None:
    X = np.array([[0.0, 0.0], [1.0, 0.0], [10.0, 0.0], [0.5, 0.0]])
    cl = agg_var(Clusters.empty(2, full=False), X, threshold=2.0)
    # x0 starts c0; x1 is 1 away -> c0 = (0+1)/2 = 0.5; x2 is 9.5 away -> new c1; x3 -> c0 = (2*0.5+0.5)/3
    assert cl.counts.tolist() == [3, 1]
    np.testing.assert_allclose(cl.centroids, [[0.5, 0.0], [10.0, 0.0]])
    # m2 of c0 over {0, 1, 0.5}: sum of squared deviations from 0.5 = 0.5
    np.testing.assert_allclose(cl.m2[0], [0.5, 0.0])
    np.testing.assert_allclose(cl.covariances()[1], [0.0, 0.0])  # singleton


def test_aggvar_threshold_is_strict() -> None:
    cl = agg_var(Clusters.empty(1, full=False), np.array([[0.0], [1.0]]), threshold=1.0)
    assert cl.counts.tolist() == [1, 1]  # distance 1.0 is not < D


@pytest.mark.parametrize("full", [False, True])
def test_covariances_match_numpy(full: bool) -> None:
    rng = np.random.default_rng(1)
    X = rng.normal(size=(50, 4)) * [1.0, 2.0, 0.5, 3.0]
    cl = agg_var(Clusters.empty(4, full=full), X, threshold=1e9)  # one centroid takes all
    assert cl.counts.tolist() == [50]
    np.testing.assert_allclose(cl.centroids[0], X.mean(axis=0), atol=1e-12)
    expected = np.cov(X, rowvar=False) if full else X.var(axis=0, ddof=1)
    np.testing.assert_allclose(cl.covariances()[0], expected, rtol=1e-10, atol=1e-12)


def test_merge_pools_counts_and_covariances_exactly() -> None:
    rng = np.random.default_rng(2)
    A, B = rng.normal(size=(20, 3)), rng.normal(3.0, 1.0, size=(30, 3))
    big = 1e9
    ca = agg_var(Clusters.empty(3, True), A, big)
    cb = agg_var(Clusters.empty(3, True), B, big)
    both = Clusters(np.vstack([ca.centroids, cb.centroids]), np.concatenate([ca.counts, cb.counts]),
                    np.concatenate([ca.m2, cb.m2]))
    merged = merge_groups(both, np.array([0, 0]))
    all_x = np.vstack([A, B])
    assert merged.counts.tolist() == [50]
    np.testing.assert_allclose(merged.centroids[0], all_x.mean(axis=0))
    np.testing.assert_allclose(merged.covariances()[0], np.cov(all_x, rowvar=False))


def test_budget_quotas_and_reduce() -> None:
    assert budget_quotas([2, 3], 10) == [2, 3]
    q = budget_quotas([50, 5, 1], 20)
    assert sum(q) <= 20 and q[1:] == [5, 1]
    rng = np.random.default_rng(0)
    cl = agg_var(Clusters.empty(2, False), rng.normal(size=(40, 2)) * 10, threshold=0.5)
    small = reduce_to(cl, 4, rng)
    assert len(small.counts) <= 4 and small.counts.sum() == cl.counts.sum()


def test_pseudo_exemplar_counts() -> None:
    cents = np.array([[0.0, 0.0], [5.0, 5.0], [9.0, 9.0]])
    counts = np.array([10, 1, 4])
    covs = np.array([[1.0, 1.0], [0.0, 0.0], [0.5, 0.5]])
    rng = np.random.default_rng(0)
    X = pseudo_exemplars(cents, counts, covs, rng)
    assert len(X) == 15
    np.testing.assert_array_equal(X[10], cents[1])  # a singleton replays as itself
    assert replay_counts(counts, cap=None).tolist() == [10, 1, 4]
    capped = replay_counts(np.array([100, 100, 2]), cap=50)
    assert capped.sum() <= 50 and capped.min() >= 1
    full = pseudo_exemplars(cents, counts, np.array([np.eye(2)] * 3), rng)
    assert full.shape == (15, 2)


def blob(rng: np.random.Generator, centre: np.ndarray, n: int = 30, noise: float = 0.3) -> np.ndarray:
    return centre + noise * rng.normal(size=(n, centre.size))


@pytest.fixture
def centres() -> np.ndarray:
    rng = np.random.default_rng(42)
    return rng.normal(size=(12, DIM)) * 4.0


def make_model(**kw: object) -> CBCLPR:
    params = dict(extractor="synthetic", distance_threshold=0.6, normalization="l2", seed=0)
    params.update(kw)
    return CBCLPR(**params)  # type: ignore[arg-type]


def test_unknown_before_learning() -> None:
    m = make_model()
    X = np.ones((5, DIM))
    assert m.predict(X) == UNKNOWN
    assert m.predict_proba(X) == {UNKNOWN: 1.0}
    assert m.distance(X) == float("inf")


@pytest.mark.parametrize("classifier", ["prototype", "softmax"])
def test_separable_classes_learned_and_far_clusters_unknown(centres: np.ndarray, classifier: str) -> None:
    rng = np.random.default_rng(0)
    m = make_model(classifier=classifier)
    for k in range(3):
        m.learn_many(blob(rng, centres[k]), f"c{k}")
    for k in range(3):
        assert m.predict(blob(rng, centres[k])) == f"c{k}"
        proba = m.predict_proba(blob(rng, centres[k]))
        assert max(proba, key=proba.get) == f"c{k}"
        assert abs(sum(proba.values()) - 1.0) < 1e-6
    far = blob(rng, centres[7])
    assert m.predict(far) == UNKNOWN
    assert m.distance(far) >= m.D_ > m.distance(blob(rng, centres[0]))
    assert m.predict_proba(far)[UNKNOWN] > 0.5
    # closed set: the nearest class is named even for a far clip, with the distance the test uses
    label, d = m.nearest(far)
    assert label in m.classes_ and d == pytest.approx(m.distance(far)) and d >= m.D_
    with pytest.raises(PerceptionError, match="nothing learned"):
        make_model().nearest(far)


@pytest.mark.parametrize("classifier", ["prototype", "softmax"])
def test_no_forgetting_after_ten_more_classes(centres: np.ndarray, classifier: str) -> None:
    rng = np.random.default_rng(3)
    m = make_model(classifier=classifier)
    m.learn_many(blob(rng, centres[0]), "first")
    for k in range(1, 11):
        m.learn_many(blob(rng, centres[k]), f"c{k}")
    assert m.predict(blob(rng, centres[0])) == "first"
    assert len(m.classes_) == 11


def test_budget_bounds_centroids(centres: np.ndarray) -> None:
    rng = np.random.default_rng(4)
    m = make_model(max_centroids=12, cluster_threshold=0.05)
    for k in range(4):
        m.learn_many(blob(rng, centres[k], n=40), f"c{k}")
    assert len(m.counts_) <= 12
    assert m.counts_.sum() == 160  # merging keeps every frame's count
    assert m.predict(blob(rng, centres[2])) == "c2"


def test_revisit_updates_known_class(centres: np.ndarray) -> None:
    rng = np.random.default_rng(5)
    m = make_model()
    m.learn_many(blob(rng, centres[0]), "kitchen")
    m.learn_many(blob(rng, centres[0]), "kitchen")
    assert m.classes_ == ["kitchen"] and m.counts_.sum() == 60


def _best_threshold_interval(model: CBCLPR, known: list[np.ndarray], new: list[np.ndarray]) -> tuple[float, float]:
    """The thresholds the labels would choose: every one between the farthest revisit of a
    learned category and the nearest clip of a new one tells all of them apart."""
    lo, hi = max(model.distance(X) for X in known), min(model.distance(X) for X in new)
    assert lo < hi  # the clips can be told apart at all
    return lo, hi


def test_self_calibrated_threshold_scales_with_features(centres: np.ndarray) -> None:
    """No threshold given: the calibrated one tells revisits from new categories, close to the
    one the labels would choose, and grows as the learned categories lie farther apart."""
    rng = np.random.default_rng(6)
    a = make_model(distance_threshold=None, self_calibration_factor=2.0)
    a.learn_many(blob(rng, centres[0]), "x")
    assert a.D_ > 0 and np.isfinite(a.D_)
    a.learn_many(blob(rng, centres[1]), "y")  # two categories: D from their prototypes
    known = [blob(rng, centres[k]) for k in (0, 1) for _ in range(5)]
    new = [blob(rng, centres[k]) for k in range(2, 12)]
    lo, hi = _best_threshold_interval(a, known, new)
    for X in known:
        assert a.predict(X) in ("x", "y") and a.distance(X) < a.threshold(X)
    for X in new:
        assert a.predict(X) == UNKNOWN and a.distance(X) > a.threshold(X)
    # the geometric rule sits near the middle of the labels' interval on a log scale
    assert np.sqrt(lo * hi) / 2 < a.D_ < 2 * np.sqrt(lo * hi)

    def learned(far: float, **kw: object) -> CBCLPR:
        r = np.random.default_rng(6)
        m = make_model(distance_threshold=None, self_calibration_factor=2.0, **kw)
        m.learn_many(blob(r, centres[0]), "x")
        m.learn_many(blob(r, centres[0] + far * (centres[1] - centres[0])), "y")
        return m

    for rule in ("geometric", "median"):
        near_pair, far_pair = learned(0.3, calibration=rule), learned(1.0, calibration=rule)
        assert near_pair.D_ < far_pair.D_, rule


def test_save_load_identical(tmp_path, centres: np.ndarray) -> None:
    rng = np.random.default_rng(7)
    m = make_model(covariance="full")
    for k in range(3):
        m.learn_many(blob(rng, centres[k]), f"c{k}")
    path = tmp_path / "scenes.npz"
    m.save(str(path))
    back = CBCLPR.load(str(path))
    for k in [0, 1, 2, 9]:
        X = blob(rng, centres[k])
        assert back.predict(X) == m.predict(X)
        assert back.predict_proba(X) == m.predict_proba(X)
        assert back.distance(X) == m.distance(X)
    np.testing.assert_array_equal(back.covariances_, m.covariances_)
    # learning goes on identically after a reload (the random state is saved too)
    X = blob(rng, centres[4])
    m.learn_many(X, "c4")
    back.learn_many(X, "c4")
    np.testing.assert_array_equal(back.coef_, m.coef_)
    with np.load(path, allow_pickle=False) as z:  # plain arrays only
        assert "__header__" in z.files


def test_told_calibration_learns_from_answers_keeps_a_bounded_history_and_survives_a_reload(
        tmp_path, centres: np.ndarray, monkeypatch: pytest.MonkeyPatch) -> None:
    """Rule `told`: each told clip adds its ratios (a new place's, a revisit's), beta is refitted
    from them, at most TOLD_KEEP of each kind are kept, and a reload keeps them all."""
    from perception import calibration

    monkeypatch.setattr(calibration, "TOLD_KEEP", 6)
    rng = np.random.default_rng(11)
    m = make_model(distance_threshold=None, self_calibration_factor=2.0, calibration="told")
    for k in range(3):
        m.learn_many(blob(rng, centres[k]), f"c{k}")
    assert m.unknown_.prior_beta > 0 and len(m.unknown_.told_new) >= 1  # a new category's ratio once two are learned
    for visit in range(8):  # revisits: a known ratio each (and a new one, to the nearest other category)
        m.learn_many(blob(rng, centres[visit % 3]), f"c{visit % 3}")
    assert len(m.unknown_.told_known) == 6 and len(m.unknown_.told_new) == 6  # bounded: the newest kept
    assert max(m.unknown_.told_known) < m.unknown_.beta < min(m.unknown_.told_new)  # well apart: beta lies between them
    assert m.unknown_.beta == m.unknown_.prior_beta  # and nothing pulls it from the shipped one
    m.unknown_.told_known, m.unknown_.told_new = [1.0] * 6, [1.2] * 6  # answers that say the boundary is near 1.1
    assert 1.0 < m.unknown_.told_beta() < 1.2 and abs(m.unknown_.told_beta() - 1.1) < abs(m.unknown_.prior_beta - 1.1)
    m.unknown_.beta = m.unknown_.told_beta()
    path = tmp_path / "told.npz"
    m.save(str(path))
    back = CBCLPR.load(str(path))
    assert (back.unknown_.told_new, back.unknown_.told_known, back.unknown_.prior_beta, back.unknown_.beta) == (
        m.unknown_.told_new, m.unknown_.told_known, m.unknown_.prior_beta, m.unknown_.beta)
    X = blob(rng, centres[1])
    m.learn_many(X, "c1")
    back.learn_many(X, "c1")
    assert back.unknown_.beta == m.unknown_.beta and back.D_ == m.D_


def test_load_rejects_other_extractor_and_garbage(tmp_path, centres: np.ndarray) -> None:
    m = make_model()
    m.learn_many(blob(np.random.default_rng(0), centres[0]), "a")
    path = tmp_path / "m.npz"
    m.save(str(path))
    with pytest.raises(ModelFormatError, match="extractor"):
        CBCLPR.load(str(path), extractor="efficientnet_lite0")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ModelFormatError):
        CBCLPR.load(str(bad))
    with pytest.raises(ModelFormatError):
        CBCLPR.load(str(tmp_path / "missing.npz"))


def test_wrong_dimension_is_an_error(centres: np.ndarray) -> None:
    m = make_model()
    m.learn_many(blob(np.random.default_rng(0), centres[0]), "a")
    with pytest.raises(PerceptionError, match="dimensions"):
        m.predict(np.ones((3, DIM + 1)))
    with pytest.raises(PerceptionError):
        m.learn_many(np.ones((3, DIM)), UNKNOWN)
    with pytest.raises(PerceptionError):
        make_model().learn_many(np.full((2, DIM), np.nan), "a")


def test_hyperparameters_only_in_constructor() -> None:
    m = make_model(epochs=3)
    assert m.get_params()["epochs"] == 3
    assert not any(k.endswith("_") for k in vars(m))


def test_hyperparameters_are_read_from_the_constructor_and_saved_in_its_order(tmp_path) -> None:
    """get_params lists every keyword of the constructor, in its order (what a saved model's
    header keeps and `load` passes back): a subclass's own hyper-parameter is saved and reloaded
    with no list to keep by hand."""
    import inspect
    import json
    from typing import Any

    names = [n for n in inspect.signature(CBCLPR.__init__).parameters if n != "self"]
    m = make_model(epochs=3, aside_gate=1.3)
    assert list(m.get_params()) == names and m.get_params()["aside_gate"] == 1.3

    class Tuned(CBCLPR):  # its own hyper-parameter, the base's passed on
        def __init__(self, *, margin: float = 0.5, **params: Any) -> None:
            super().__init__(**params)
            self.margin = margin

    t = Tuned(margin=0.7, extractor="plain", epochs=2)
    assert list(t.get_params()) == ["margin"] + names and t.get_params()["epochs"] == 2
    t.learn_many(blob(np.random.default_rng(0), np.zeros(DIM)), "a")
    t.save(tmp_path / "t.npz")
    with np.load(tmp_path / "t.npz") as z:
        header = json.loads(z["__header__"].tobytes())
    assert list(header["params"]) == ["margin"] + names and header["params"]["margin"] == 0.7
    assert Tuned.load(tmp_path / "t.npz").margin == 0.7


def test_the_unknown_threshold_owns_its_state_and_a_reload_restores_the_generator(tmp_path, centres: np.ndarray) -> None:
    """The threshold and what calibrates it live in `unknown_` (nothing of it on the model but
    the read-only D_); the generator's state comes and goes through rng_state / set_rng_state."""
    from perception.calibration import UnknownThreshold

    rng = np.random.default_rng(9)
    m = make_model(distance_threshold=None, self_calibration_factor=2.0)
    m.learn_many(blob(rng, centres[0]), "a")
    u = m.unknown_
    assert isinstance(u, UnknownThreshold) and u.D0 == u.D == m.D_ and u.between is None and u.half_count == 1
    m.learn_many(blob(rng, centres[1]), "b")
    assert u.between is not None and u.half_count == 2 and m.D_ == u.D >= 0.25 * u.D0
    assert not any(k in vars(m) for k in ("D_", "D0_", "beta_", "between_"))
    with pytest.raises(AttributeError):
        m.D_ = 1.0  # type: ignore[misc]
    state = m.rng_state()
    other = make_model(seed=5)
    other.learn_many(blob(rng, centres[2]), "c")
    assert other.rng_state() != state
    other.set_rng_state(state)
    assert other.rng_state() == state
    with pytest.raises(ValueError):
        other.set_rng_state({"bit_generator": "MT19937"})


def test_degenerate_clips_never_collapse_the_threshold(tmp_path) -> None:
    """The same view named twice differently, and a one-frame clip, keep D positive and usable."""
    from perception import CBCLPR

    rng = np.random.default_rng(5)
    view = rng.normal(size=(1, 1280)).astype(np.float32)
    model = CBCLPR(extractor="efficientnet_lite0")
    model.learn_many(view, "kitchen")  # one frame: no spread to calibrate from
    assert model.D_ > 0.1
    model.learn_many(view, "bathroom")  # the very same features, another name
    assert model.D_ > 0.1
    other = rng.normal(size=(8, 1280)).astype(np.float32)
    assert model.threshold(other) > 0.1  # a clip's own threshold too
    probs = model.predict_proba(other)
    assert all(np.isfinite(v) for v in probs.values())
    model.save(tmp_path / "m.npz")
    assert CBCLPR.load(tmp_path / "m.npz").D_ == model.D_


def test_default_normalisation_is_the_shipped_pca(tmp_path) -> None:
    """efficientnet_lite0 features are centred and projected onto scene15's 64 principal
    directions; the calibration factor of the default (geometric) rule ships with them; a
    reload keeps both."""
    from perception import CBCLPR
    from perception.normalize import shipped_stats

    stats = shipped_stats("efficientnet_lite0")
    assert stats is not None and stats["pca_components"].shape == (64, 1280)
    rng = np.random.default_rng(3)
    base = np.abs(rng.normal(size=1280))

    def clip(shift: np.ndarray) -> np.ndarray:
        return (base + shift + 0.1 * rng.normal(size=(12, 1280))).astype(np.float32)

    a, b = rng.normal(size=1280), rng.normal(size=1280)
    lite0 = "efficientnet_lite0"
    model = CBCLPR(extractor=lite0, seed=0).learn_many(clip(a), "kitchen").learn_many(clip(b), "bathroom")
    assert model.transform_.kind == "pca_l2" and model.zdim_ == 64
    assert model.centroids_.shape[1] == 64 and model.coef_.shape == (2, 64)
    assert model.calibration == "geometric"
    assert model.unknown_.beta == pytest.approx(float(stats["beta_geometric_pca_l2"]))
    median = CBCLPR(extractor=lite0, calibration="median", seed=0).learn_many(clip(a), "x")
    assert median.unknown_.beta == pytest.approx(float(stats["beta_median_pca_l2"]))
    assert CBCLPR(extractor=lite0, seed=0, calibration_beta=0.9).learn_many(clip(a), "x").unknown_.beta == 0.9
    # the first clip's D follows its spread: a noisier first clip gets a larger one, and with
    # it a revisit is still recognised while another category is not
    first = CBCLPR(extractor=lite0, seed=0).learn_many(clip(a), "kitchen")
    noisy_first = CBCLPR(extractor=lite0, seed=0).learn_many(clip(a) + 0.3 * rng.normal(size=(12, 1280)), "kitchen")
    assert first.unknown_.D0 < noisy_first.unknown_.D0
    assert first.predict(clip(a)) == "kitchen" and first.predict(clip(b)) == UNKNOWN
    model.save(tmp_path / "m.npz")
    back = CBCLPR.load(tmp_path / "m.npz", extractor=lite0)
    assert back.transform_.kind == "pca_l2" and back.unknown_.beta == model.unknown_.beta
    probe = clip(a)
    assert back.predict(probe) == model.predict(probe)
    assert back.predict_proba(probe) == pytest.approx(model.predict_proba(probe))
    with pytest.raises(PerceptionError, match="calibration_beta"):
        CBCLPR(extractor=lite0, calibration_beta=0).learn_many(clip(a), "x")
    with pytest.raises(PerceptionError, match="calibration must be"):
        CBCLPR(extractor=lite0, calibration="oracle").learn_many(clip(a), "x")


def test_geometric_threshold_follows_the_clip_noise() -> None:
    """Once two categories are learned, D = beta x sqrt(median between-category distance x
    RMS(clip's split-half distance, learned clips' RMS)): hand-computed on a small model, and a
    noisier clip (its halves far apart) gets a larger D than a clean one."""
    from perception.cbclpr import split_half_distance
    from perception.normalize import l2_normalize

    rng = np.random.default_rng(4)
    model = CBCLPR(extractor="plain", calibration_beta=0.9, seed=0)
    centres = {c: l2_normalize(rng.normal(size=DIM)) * 3 for c in ("a", "b", "c")}
    for c, m in centres.items():
        model.learn_many(m + 0.3 * rng.normal(size=(20, DIM)), c)
    clean = centres["a"] + 0.05 * rng.normal(size=(20, DIM))
    noisy = np.vstack([centres["a"] + 2.0 * rng.normal(size=(10, DIM)), centres["b"] + 2.0 * rng.normal(size=(10, DIM))])
    steps = [centres["a"] + s * rng.normal(size=(20, DIM)) for s in (0.05, 0.3, 1.0, 3.0)]
    thresholds = [model.threshold(X) for X in steps]
    assert thresholds == sorted(thresholds) and thresholds[0] < thresholds[-1]  # the noisier, the larger
    assert model.threshold(noisy) > model.threshold(clean)
    assert model.predict(clean) == "a"  # a clean revisit is recognised at its own threshold
    # beta scales the threshold; a clip whose halves are as far apart as the learned clips' gets D
    half = CBCLPR(extractor="plain", calibration_beta=0.45, seed=0)
    for c, m in centres.items():
        half.learn_many(m + 0.3 * np.random.default_rng(4).normal(size=(20, DIM)), c)
    assert half.threshold(clean) < model.threshold(clean)
    assert split_half_distance(model.transform(clean)[:1]) is None  # one frame: no halves
    # the median rule ignores the clip: D is beta x median
    med = CBCLPR(extractor="plain", calibration="median", calibration_beta=0.9, seed=0)
    for c, m in centres.items():
        med.learn_many(m + 0.3 * rng.normal(size=(20, DIM)), c)
    assert med.threshold(noisy) == med.threshold(clean) == med.D_
    assert all(med.predict(m + 0.3 * rng.normal(size=(20, DIM))) == c for c, m in centres.items())


def test_a_model_file_without_calibration_in_its_header_keeps_its_threshold(tmp_path) -> None:
    """A model file (version 1) without `calibration` in its header reloads as the median rule, its
    D used as saved."""
    import json

    rng = np.random.default_rng(6)
    model = CBCLPR(extractor="plain", calibration="median", seed=0)
    for c in ("a", "b"):
        model.learn_many(rng.normal(3 if c == "a" else -3, 1, (12, DIM)), c)
    model.save(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz") as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["__header__"].tobytes())
    del header["params"]["calibration"], header["between"], header["half_sq_sum"], header["half_count"]
    arrays["__header__"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "old.npz", **arrays)
    old = CBCLPR.load(tmp_path / "old.npz")
    probe = rng.normal(3, 1, (12, DIM))
    assert old.calibration == "median" and old.threshold(probe) == model.D_
    assert old.predict(probe) == model.predict(probe)


def test_one_category_threshold_follows_the_split_half_distance(tmp_path) -> None:
    """While one category is learned, the geometric rule's D is r_h x RMS(clip's split-half
    distance, learned clips' RMS), r_h = D / half shipped for the feature space (not the first
    clip's spread, which grows with the photos a location shows); the median rule keeps D_; a
    reload keeps r_h, and a model file (version 1) whose header has no `half_ratio` uses D_ as saved."""
    import json

    from perception.extractors import DEFAULT_SPACE
    from perception.normalize import shipped_stats

    stats = shipped_stats(DEFAULT_SPACE)
    assert stats is not None and "half_pca_l2" in stats
    rng = np.random.default_rng(8)
    dim = stats["mean"].shape[0]
    base = np.abs(rng.normal(size=dim))

    def clip(noise: float) -> np.ndarray:
        return (base + noise * rng.normal(size=(24, dim))).astype(np.float32)

    model = CBCLPR(extractor=DEFAULT_SPACE, seed=0).learn_many(clip(0.3), "kitchen")
    ratio = float(stats["D_pca_l2"] / stats["half_pca_l2"])
    assert model.unknown_.half_ratio == pytest.approx(ratio)
    clean, noisy = clip(0.1), clip(1.0)
    thresholds = [model.threshold(clip(noise)) for noise in (0.1, 0.3, 1.0, 3.0)]
    assert thresholds == sorted(thresholds) and thresholds[0] < thresholds[-1]  # the noisier, the larger
    assert model.threshold(noisy) > model.threshold(clean)
    assert model.predict(clip(0.3)) == "kitchen"  # a revisit like the learned clip is recognised
    median = CBCLPR(extractor=DEFAULT_SPACE, calibration="median", seed=0).learn_many(clip(0.3), "kitchen")
    assert median.threshold(clean) == median.threshold(noisy) == median.D_
    model.save(tmp_path / "m.npz")
    back = CBCLPR.load(tmp_path / "m.npz")
    assert back.unknown_.half_ratio == model.unknown_.half_ratio and back.threshold(clean) == model.threshold(clean)
    with np.load(tmp_path / "m.npz") as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["__header__"].tobytes())
    del header["half_ratio"]
    arrays["__header__"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "old.npz", **arrays)
    assert CBCLPR.load(tmp_path / "old.npz").threshold(clean) == model.D_
