"""CBCL-PR's softmax layer in class-incremental learning: its initialisation (`layer_init`), its
defaults against a port of the authors' training loop (bench/perception_incremental.py), and
that the choice is checked and saved with the model."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from normbot.errors import PerceptionError
from perception.cbclpr import CBCLPR
from perception.rehearsal import init_linear

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

DIM = 16
SYNTHETIC = {"extractor": "synthetic", "normalization": "l2"}


def test_fresh_init_draws_like_torch_nn_linear() -> None:
    torch = pytest.importorskip("torch")
    k, d = 400, 64
    W, b = init_linear(k, d, np.random.default_rng(0))
    torch.manual_seed(0)
    ref = torch.nn.Linear(d, k)
    ref_W, ref_b = ref.weight.detach().numpy(), ref.bias.detach().numpy()
    assert W.shape == ref_W.shape and b.shape == ref_b.shape
    bound = 1.0 / np.sqrt(d)
    for ours, theirs in ((W, ref_W), (b, ref_b)):
        assert np.abs(ours).max() <= bound and np.abs(theirs).max() <= bound
        # both uniform on [-bound, bound]: they reach the bound, with the uniform's spread
        assert np.abs(ours).max() > 0.97 * bound and np.abs(theirs).max() > 0.97 * bound
    assert W.std() == pytest.approx(ref_W.std(), rel=0.03)
    assert W.std() == pytest.approx(bound / np.sqrt(3), rel=0.03)


def test_fresh_layer_restarts_each_location_warm_keeps_it() -> None:
    rng = np.random.default_rng(1)
    X = rng.normal(size=(20, DIM))
    untrained = {init: CBCLPR(layer_init=init, epochs=0, **SYNTHETIC).learn_many(X, "a").learn_many(X + 3, "b")
                 for init in ("warm", "fresh")}
    assert not np.any(untrained["warm"].coef_)  # warm: old rows kept (here zero), the new row starts at 0
    fresh = untrained["fresh"]
    assert fresh.coef_.shape == (2, DIM) and np.any(fresh.coef_)
    assert np.abs(fresh.coef_).max() <= 1 / np.sqrt(DIM) and np.abs(fresh.intercept_).max() <= 1 / np.sqrt(DIM)


def test_layer_init_is_validated() -> None:
    with pytest.raises(PerceptionError, match="layer_init"):
        CBCLPR(layer_init="cold", **SYNTHETIC).learn_many(np.ones((3, DIM)), "a")


@pytest.mark.parametrize("init", ["warm", "fresh"])
def test_layer_init_and_lr_survive_save_load(tmp_path: Path, init: str) -> None:
    rng = np.random.default_rng(2)
    model = CBCLPR(layer_init=init, lr=0.2, **SYNTHETIC).learn_many(rng.normal(size=(15, DIM)), "a")
    path = tmp_path / "m.npz"
    model.save(str(path))
    back = CBCLPR.load(str(path))
    assert back.get_params()["layer_init"] == init and back.lr == 0.2
    X = rng.normal(2.0, 1.0, size=(15, DIM))
    model.learn_many(X, "b")
    back.learn_many(X, "b")  # learning resumes identically, fresh layer or warm
    np.testing.assert_array_equal(model.coef_, back.coef_)
    np.testing.assert_array_equal(model.intercept_, back.intercept_)


def _synthetic_task(seed: int):  # type: ignore[no-untyped-def]
    """6 overlapping Gaussian classes in 16-d, 60 frames to learn and 50 to test each: a
    problem where the layer's training matters (about 0.6-0.75 final accuracy)."""
    from perception_incremental import Task

    rng = np.random.default_rng(100 + seed)
    centres = rng.normal(size=(6, DIM))
    train = [c + 2.0 * rng.normal(size=(60, DIM)) for c in centres]
    test = [c + 2.0 * rng.normal(size=(50, DIM)) for c in centres]
    return Task([f"c{i}" for i in range(6)], train, test)


def test_defaults_learn_class_incrementally_at_least_as_well_as_the_authors_loop() -> None:
    pytest.importorskip("torch")
    from perception_incremental import run_authors, run_cbclpr

    ours, port = [], []
    for seed in (0, 1):
        task = _synthetic_task(seed)
        sources: list = []
        curve, model = run_cbclpr(task, seed, record=sources, **SYNTHETIC)  # the constructor's defaults
        final, _ = run_authors(task, seed, sources, model.transform)
        assert len(curve.acc) == len(final.acc) == 6 and curve.acc[0] == final.acc[0] == 1.0
        ours.append(curve.acc[-1])
        port.append(final.acc[-1])
    assert np.mean(ours) >= np.mean(port)
    assert min(ours) > 1 / 6 + 0.3  # it learned: far above chance over 6 classes
