"""`eval scenes --label-noise P` (issue 32, item 4) on generated photos with a thumbnail stand-in
for the network: a person wrong at rate P, the doubt question and the aside gate measured."""

from __future__ import annotations

import pytest

from normbot.errors import PerceptionError
from perception.evaluate import EvalConfig, evaluate_scenes
from perception.model import GUESS_MARGIN
from tests.test_second_look import generated  # noqa: F401  (the fixture)


def run(base, ext, **kw):
    params = kw.pop("model_params", {})
    return evaluate_scenes(EvalConfig(**{**base, "tours": 2}, model_params={"epochs": 0, **params}, **kw), extractor=ext)


def test_an_honest_person_changes_nothing_and_is_not_doubted(generated) -> None:  # noqa: F811
    base, ext = generated
    plain = run(base, ext)
    honest = run(base, ext, label_noise=0.0, doubt=True, model_params={"aside_gate": 1.3})
    assert honest["labelling"]["wrong_labels"] == 0 and honest["labelling"]["extra_questions"] == 0
    for key in ("new_category_accuracy", "known_category_accuracy"):
        assert honest[key] == plain[key]
    assert "labelling" not in plain


def test_wrong_names_are_counted_and_the_doubt_catches_them(generated) -> None:  # noqa: F811
    base, ext = generated
    without = run(base, ext, label_noise=0.4)["labelling"]
    robust = run(base, ext, label_noise=0.4, doubt=True, model_params={"aside_gate": 1.3})["labelling"]
    assert without["wrong_labels"] > 0 and without["wrong_learned"] == without["wrong_labels"]
    assert without["extra_questions"] == 0 and without["caught_by_doubt"] == 0
    assert robust["caught_by_doubt"] > 0 and robust["extra_questions"] >= robust["doubts"] > 0
    assert robust["wrong_learned"] < without["wrong_learned"]
    assert robust["places"] == without["places"] == 20


def test_a_label_noise_outside_0_1_is_refused(generated) -> None:  # noqa: F811
    base, ext = generated
    with pytest.raises(PerceptionError, match="label-noise"):
        run(base, ext, label_noise=1.5)


def test_the_cli_runs_without_and_with_on_the_same_tours(generated, monkeypatch, capsys) -> None:  # noqa: F811
    """`normbot eval scenes DATA --label-noise P`: both variants, one summary of the figures."""
    import json

    import perception.extractors as extractors
    from agent.cli import main

    base, ext = generated
    monkeypatch.setattr(extractors, "make_extractor", lambda *a, **k: ext)
    assert main(["eval", "scenes", base["data_dir"], "--tours", "1", "--label-noise", "0.3", "--aside-gate", "1.2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["label_noise"] == 0.3 and out["aside_gate"] == 1.2
    assert out["guess_margin"] == GUESS_MARGIN > 0  # the agent's default: a near-thing "yes" doubted too
    assert set(out["summary"]) == {"without", "with_doubt_and_aside"}
    assert out["without"]["doubt"] is False and out["with_doubt_and_aside"]["doubt"] is True
    assert out["with_doubt_and_aside"]["aside_gate"] == 1.2 and out["without"]["aside_gate"] is None
    for figures in out["summary"].values():
        assert {"new_category_accuracy", "known_category_accuracy", "extra_questions_per_place",
                "caught_by_doubt", "wrong_labels"} <= set(figures)
    assert main(["eval", "scenes", base["data_dir"], "--label-noise", "2"]) == 2


def test_the_cli_keeps_a_record_of_the_person_unless_told_not_to(generated, monkeypatch, capsys) -> None:  # noqa: F811
    """`--label-record`: run (the default: one record over the tours), tour or none; checked first."""
    import json

    import perception.extractors as extractors
    from agent.cli import main

    base, ext = generated
    monkeypatch.setattr(extractors, "make_extractor", lambda *a, **k: ext)
    for extra, kind in (([], "run"), (["--label-record", "none"], "none"), (["--label-record", "tour"], "tour")):
        assert main(["eval", "scenes", base["data_dir"], "--tours", "1", "--label-noise", "0.3", *extra]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["label_record"] == kind and out["with_doubt_and_aside"]["record"] == kind
        assert out["without"]["record"] == "none"  # no doubt, no record
    assert main(["eval", "scenes", base["data_dir"], "--label-record", "tour"]) == 2
    assert "--label-record goes with --label-noise" in capsys.readouterr().err
