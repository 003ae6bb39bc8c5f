"""`normbot eval scenes` on the real photos, with a small N."""

from __future__ import annotations

import argparse
import json

import pytest

pytest.importorskip("torch")

from agent.commands import eval as eval_cmd  # noqa: E402
from normbot.errors import NormbotError  # noqa: E402

KEYS = {"new_category_accuracy", "known_category_accuracy", "heldout_accuracy", "offline_accuracy", "tours", "locations", "timing_s"}


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="normbot")
    eval_cmd.register(parser.add_subparsers())
    args = parser.parse_args(["eval", "scenes", *argv])
    return int(args.func(args))


def test_eval_scenes_small(scenes_dir, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "scenes.json"
    data = scenes_dir / "places365_rooms"
    rc = run([str(data), "--tours", "1", "--categories", "2", "--visits", "2", "--json", str(out)])
    assert rc == 0
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    assert KEYS <= set(result)
    assert set(result["timing_s"]) == {"extract", "predict", "cluster", "train", "total"}
    assert result["tours"] == 1 and result["locations"] == 4
    assert result["new_trials"] == 2 and result["known_trials"] == 2
    for key in ("new_category_accuracy", "known_category_accuracy", "heldout_accuracy", "offline_accuracy"):
        assert 0.0 <= result[key] <= 1.0
    # the first location is always new and nothing is learned yet: predicted unknown
    assert result["new_category_accuracy"] >= 0.5
    assert result["timing_s"]["extract"] > 0 and result["timing_s"]["total"] >= result["timing_s"]["extract"]
    diag = result["open_set_diagnostics"]
    assert diag["trials"] == 3  # every prediction after the tour's first
    assert 0.0 <= diag["nearest_location_accuracy"] <= 1.0
    # no calibrated D can beat the nearest-location labeller on known categories
    assert result["known_category_accuracy"] <= diag["nearest_location_accuracy"]


def test_eval_scenes_errors(tmp_path, scenes_dir) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(NormbotError, match="not a folder"):
        run([str(tmp_path / "nowhere")])
    with pytest.raises(NormbotError, match="categories"):
        run([str(scenes_dir / "places365_rooms"), "--categories", "9"])
    with pytest.raises(NormbotError, match="--calibration-beta"):
        run([str(scenes_dir / "places365_rooms"), "--calibration-beta", "0"])
    with pytest.raises(NormbotError, match="--weights"):
        run([str(scenes_dir / "places365_rooms"), "--extractor", "vgg16_places365", "--tours", "1"])


def test_eval_scenes_help(capsys) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SystemExit):
        run(["--help"])
    text = capsys.readouterr().out
    for opt in ("--extractor", "--weights", "--tours", "--seed", "--categories", "--visits", "--photos", "--calibration-beta", "--normalization", "--classifier", "--json", "--features", "--calibration"):
        assert opt in text


def test_eval_scenes_passes_model_options(monkeypatch, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """--calibration-beta, --normalization and --classifier reach the CBCLPR of every tour."""
    import perception.evaluate as ev

    seen = {}

    def fake(cfg):  # type: ignore[no-untyped-def]
        seen.update(cfg.model_params)
        return {"new_category_accuracy": None}

    monkeypatch.setattr(ev, "evaluate_scenes", fake)
    rc = run([str(tmp_path), "--calibration-beta", "0.9", "--normalization", "center_l2", "--classifier", "softmax"])
    assert rc == 0 and seen == {"calibration_beta": 0.9, "normalization": "center_l2", "classifier": "softmax"}
    seen.clear()
    run([str(tmp_path)])
    assert seen == {}  # defaults: the model's own
    configs = []
    monkeypatch.setattr(ev, "evaluate_scenes", lambda cfg: configs.append(cfg) or {})
    run([str(tmp_path), "--extractor", "efficientnet_lite0", "--features", "posterior", "--calibration", "median"])
    assert (configs[0].extractor, configs[0].features) == ("efficientnet_lite0", "posterior")
    assert configs[0].model_params == {"calibration": "median"}


def test_eval_scenes_passes_the_look_diagnostics(monkeypatch, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """--look-ceiling and --learn-photos reach the evaluation, and need --max-photos (more photos)."""
    import perception.evaluate as ev

    configs = []
    monkeypatch.setattr(ev, "evaluate_scenes", lambda cfg: configs.append(cfg) or {})
    run([str(tmp_path), "--max-photos", "5", "--look-ceiling", "--learn-photos", "1"])
    assert (configs[0].max_photos, configs[0].look_ceiling, configs[0].learn_photos) == (5, True, 1)
    for extra in (["--look-ceiling"], ["--learn-photos", "2"]):
        with pytest.raises(NormbotError, match="--max-photos"):
            run([str(tmp_path), *extra])
    assert len(configs) == 1  # refused before anything ran


def test_cli_defaults_are_the_perception_defaults() -> None:
    """The CLI's literal defaults (kept literal so that `normbot --help` imports no numpy) are
    the package's: the default extractor, features and calibration."""
    import argparse

    from agent.commands.eval_scenes import register_eval
    from agent.commands.run import register as register_run
    from perception.cbclpr import CBCLPR
    from perception.extractors import DEFAULT_EXTRACTOR, DEFAULT_FEATURES

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    register_eval(sub)
    register_run(sub)
    for argv in (["scenes", "DIR"], ["run"]):
        args = parser.parse_args(argv)
        assert (args.extractor, args.features) == (DEFAULT_EXTRACTOR, DEFAULT_FEATURES)
    assert parser.parse_args(["scenes", "DIR"]).calibration == CBCLPR().calibration
