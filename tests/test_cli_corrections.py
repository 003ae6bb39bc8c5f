"""Issue 32 from the shell: `normbot forget PLACE`, `normbot kb rename|alias|undo|corrections`
correct the norms and the scene model of a session folder together, and can be taken back."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agent.cli import main
from knowledge import NormKB
from perception.cbclpr import CBCLPR
from tests.test_knowledge_corrections import HISTORY, answer, same
from tests.test_perception_corrections import assert_same_state, learn, make

DIM = 16


@pytest.fixture
def tour():
    """The places of HISTORY, each with a clip of the room it really is."""
    rng = np.random.default_rng(7)
    centres = {room: rng.normal(size=DIM) * 4.0 for room in ("kitchen", "bathroom", "living")}
    rooms = {"01-kitchen": "kitchen", "02-bathroom": "bathroom", "03-living": "living", "04-living": "living",
             "05-kitchen": "kitchen", "06-living": "living"}
    told = {}
    for place, context, *_ in HISTORY:
        told.setdefault(place, context)
    return [(p, told[p], centres[rooms[p]] + 0.4 * rng.normal(size=(12, DIM))) for p in rooms]


@pytest.fixture
def folder(tmp_path, tour):
    state = tmp_path / "state"
    state.mkdir()
    kb = NormKB()
    kb.write_ahead(state / "kb.yaml")
    answer(kb, HISTORY)
    kb.save(state / "kb.yaml")
    learn(make(), tour).save(str(state / "model.npz"))
    return state


def run(capsys, *argv: str) -> dict:
    assert main(list(argv) + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_forget_a_place_in_both_then_undo_it(folder, tour, capsys) -> None:
    done = run(capsys, "forget", "02-bathroom", "--state", str(folder))
    assert done["kb"] and done["model"] and done["correction"].startswith("cx-")
    fixed = NormKB()
    answer(fixed, [h for h in HISTORY if h[0] != "02-bathroom"])
    same(NormKB.load(folder / "kb.yaml"), fixed)
    assert_same_state(CBCLPR.load(str(folder / "model.npz")), learn(make(), [t for t in tour if t[0] != "02-bathroom"]))
    run(capsys, "kb", "undo", done["correction"], "--state", str(folder))
    original = NormKB()
    answer(original, HISTORY)
    same(NormKB.load(folder / "kb.yaml"), original)
    assert_same_state(CBCLPR.load(str(folder / "model.npz")), learn(make(), tour))
    listed = run(capsys, "kb", "corrections", "--state", str(folder))
    assert [(r["kind"], r["holds"], r["in"]) for r in listed] == [
        ("forget", False, ["norms", "scene model"]), ("undo", True, ["norms", "scene model"])]


def test_alias_and_rename_join_the_names_in_both(folder, tour, capsys) -> None:
    run(capsys, "kb", "alias", "Lounge", "living room", "--state", str(folder))
    fixed = NormKB()
    answer(fixed, [(p, "living_room" if c == "lounge" else c, *rest) for p, c, *rest in HISTORY])
    same(NormKB.load(folder / "kb.yaml"), fixed)
    model = CBCLPR.load(str(folder / "model.npz"))
    assert_same_state(model, learn(make(), [(p, "living_room" if c == "lounge" else c, X) for p, c, X in tour]))
    assert "lounge" not in model.classes_


def test_a_correction_that_concerns_nothing_is_refused_with_the_reason(folder, capsys) -> None:
    assert main(["forget", "99-garage", "--state", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "nothing to forget 99-garage" in err and "no answers at place" in err and "no place '99-garage'" in err


def test_kb_show_says_the_table_is_of_a_corrected_history(folder, capsys) -> None:
    """Found in review: after a forget or a rename, `kb show`'s table changed and nothing said
    why. It now names the corrections that hold and the command that lists them; a KB without
    any says nothing of them."""
    assert main(["kb", "show", str(folder / "kb.yaml")]) == 0
    assert "corrections:" not in capsys.readouterr().out
    run(capsys, "kb", "rename", "lounge", "den", "--state", str(folder))
    assert main(["kb", "show", str(folder / "kb.yaml")]) == 0
    out = capsys.readouterr().out
    assert "corrections: 1 made, 1 holding (the last: rename lounge -> den)" in out
    assert f"normbot kb corrections --state {folder}" in out


def test_the_corrections_are_listed_while_a_session_holds_the_folder(folder, capsys) -> None:
    """`kb corrections` only reads: a running session's lock does not refuse it (a correction,
    which writes, is refused)."""
    from agent.state import StateDir

    run(capsys, "kb", "rename", "lounge", "den", "--state", str(folder))
    with StateDir(folder):  # a session runs there
        listed = run(capsys, "kb", "corrections", "--state", str(folder))
        assert [c["kind"] for c in listed] == ["rename"]
        assert main(["kb", "rename", "den", "lounge", "--state", str(folder)]) == 2
        assert "in use" in capsys.readouterr().err


def _prior_folder(tmp_path):
    """A folder whose KB knows a bedroom, an office and a kitchen, and a nursery begun as new
    (its first look in kb.yaml.priors.yaml) with one answer of its own."""
    from knowledge.prior import sidecar
    from tests.test_knowledge_prior import household, with_new

    state = tmp_path / "state"
    state.mkdir()
    kb = household()
    priors = with_new(kb, "nursery", {"bedroom": 0.6, "office": 0.4})
    kb.add_answer("nursery", "walk", "P", True, source="ann")
    kb.save(state / "kb.yaml")
    priors.save(sidecar(state / "kb.yaml"))
    return state


def _prior_columns(capsys, kb_path) -> dict[str, str]:
    """{context: its listen cell} from `kb show` (listen: never answered in the nursery), and
    the legend's lines under "legend"."""
    assert main(["kb", "show", str(kb_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    header = next(line for line in out if line.startswith("action")).split()[1:]
    listen = next(line for line in out if line.startswith("listen")).split()[1:]
    return {**dict(zip(header, listen)), "legend": "\n".join(line for line in out if line.startswith("~ "))}


def test_a_new_place_s_prior_follows_its_rename_and_its_undo(tmp_path, capsys) -> None:
    """Found in review: `kb rename` moved the answers but not the first look in the priors
    file, so the renamed place lost its prior ('-' where it had '~') and the look stayed under
    the old name. Now the look moves with the answers, and back with the undo."""
    from knowledge.prior import Priors, sidecar

    state = _prior_folder(tmp_path)
    before = _prior_columns(capsys, state / "kb.yaml")
    assert before["nursery"].endswith("~") and "~ nursery: a new place's prior" in before["legend"]
    done = run(capsys, "kb", "rename", "nursery", "kids room", "--state", str(state))
    assert Priors.load(sidecar(state / "kb.yaml")).visual == {"kids_room": {"bedroom": 0.6, "office": 0.4}}
    after = _prior_columns(capsys, state / "kb.yaml")
    assert "nursery" not in after and after["kids_room"].endswith("~")
    assert "~ kids_room: a new place's prior, like the bedroom" in after["legend"]
    run(capsys, "kb", "undo", done["correction"], "--state", str(state))
    assert Priors.load(sidecar(state / "kb.yaml")).visual == {"nursery": {"bedroom": 0.6, "office": 0.4}}
    assert _prior_columns(capsys, state / "kb.yaml") == before
    listed = run(capsys, "kb", "corrections", "--state", str(state))
    undo = next(c["id"] for c in listed if c["kind"] == "undo")
    run(capsys, "kb", "undo", undo, "--state", str(state))  # an undo of the undo: renamed again
    assert Priors.load(sidecar(state / "kb.yaml")).contexts == ["kids_room"]


def test_a_rename_into_a_known_place_keeps_that_place_s_own_evidence(tmp_path, capsys) -> None:
    """A name that has answers of its own (the office) is a known place: the nursery's look does
    not turn it into a new one; it waits under "nursery", and the undo finds it there. An alias
    always names such a place (its B must be a context), so a look never follows an alias to
    one with answers."""
    from knowledge.prior import Priors, sidecar

    state = _prior_folder(tmp_path)
    before = _prior_columns(capsys, state / "kb.yaml")
    for argv in (("rename", "nursery", "office"), ("alias", "nursery", "bedroom")):
        done = run(capsys, "kb", *argv, "--state", str(state))
        assert Priors.load(sidecar(state / "kb.yaml")).contexts == ["nursery"]
        shown = _prior_columns(capsys, state / "kb.yaml")
        assert "nursery" not in shown and not shown[argv[2]].endswith("~") and shown["legend"] == ""
        run(capsys, "kb", "undo", done["correction"], "--state", str(state))
        assert _prior_columns(capsys, state / "kb.yaml") == before


def test_a_rename_beside_an_unreadable_priors_file_changes_nothing(tmp_path, capsys) -> None:
    """The look is moved after the KB is saved, so a priors file that cannot be read refuses the
    rename first (else the rename would be made, then fail, the look left behind)."""
    from knowledge.prior import sidecar

    state = _prior_folder(tmp_path)
    sidecar(state / "kb.yaml").write_text("kind: [unclosed\n")
    before = (state / "kb.yaml").read_bytes()
    assert main(["kb", "rename", "nursery", "kids room", "--state", str(state)]) == 2
    err = capsys.readouterr().err
    assert "normbot: error:" in err and "priors.yaml: malformed YAML" in err and "repair the file, or remove it" in err
    assert "Traceback" not in err and (state / "kb.yaml").read_bytes() == before
    assert NormKB.load(state / "kb.yaml").corrections.made() == []


def test_a_correction_killed_between_the_norms_and_the_model_is_finished_under_its_id(folder, capsys) -> None:
    """`kb rename` SIGKILLed after the KB's save, before the model's (found by the round 46 kill
    fuzzer): the rename is in the norms only. Run again, it was made in the model under a new id:
    two corrections listed apart, and `kb undo ID` took back only one. Now the second run makes
    the model's under the KB's id, and one undo takes back both."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    kill_at_model_save = ("import os, signal, sys\n"
                          "from perception.cbclpr import CBCLPR\n"
                          "CBCLPR.save = lambda self, path: os.kill(os.getpid(), signal.SIGKILL)\n"
                          "from agent.cli import main\n"
                          "sys.exit(main(sys.argv[1:]))\n")
    root = Path(__file__).resolve().parents[1]
    killed = subprocess.run([sys.executable, "-c", kill_at_model_save, "kb", "rename", "lounge", "den",
                             "--state", str(folder)], cwd=root, capture_output=True, text=True, timeout=120,
                            env=dict(os.environ, PYTHONPATH=str(root)))
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    assert "den" in NormKB.load(folder / "kb.yaml").read.contexts  # in the norms only
    assert "lounge" in CBCLPR.load(str(folder / "model.npz")).classes_
    done = run(capsys, "kb", "rename", "lounge", "den", "--state", str(folder))
    assert done["kb"] and done["model"] and done["refused"] == []
    model = CBCLPR.load(str(folder / "model.npz"))
    assert "den" in model.classes_ and "lounge" not in model.classes_
    listed = run(capsys, "kb", "corrections", "--state", str(folder))
    assert [(r["id"], r["kind"], r["in"]) for r in listed] == [(done["correction"], "rename", ["norms", "scene model"])]
    run(capsys, "kb", "undo", done["correction"], "--state", str(folder))
    assert "lounge" in CBCLPR.load(str(folder / "model.npz")).classes_
    assert "lounge" in NormKB.load(folder / "kb.yaml").read.contexts


def test_a_rename_killed_before_the_priors_file_is_saved_is_caught_up_by_running_it_again(tmp_path, capsys) -> None:
    """`kb rename` SIGKILLed at the priors file's save (found in review, round 46): the rename is
    made (its record on the log the moment it is taken), the look still under the old name, and a
    re-run was refused as made and left it there for good. Run again, the look follows; and the
    same for an undo killed so."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from knowledge.prior import Priors, sidecar

    state = _prior_folder(tmp_path)
    kill = ("import os, signal, sys\nfrom knowledge.prior import Priors\n"
            "Priors.save = lambda self, *a, **k: os.kill(os.getpid(), signal.SIGKILL)\n"
            "from agent.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    root = Path(__file__).resolve().parents[1]

    def killed(*argv: str) -> None:
        r = subprocess.run([sys.executable, "-c", kill, *argv, "--state", str(state)], cwd=root, capture_output=True,
                           text=True, timeout=120, env=dict(os.environ, PYTHONPATH=str(root)))
        assert r.returncode == -signal.SIGKILL, r.stderr

    killed("kb", "rename", "nursery", "kids room")
    assert Priors.load(sidecar(state / "kb.yaml")).contexts == ["nursery"]  # the look left behind
    assert main(["kb", "rename", "nursery", "kids room", "--state", str(state)]) == 2  # made already
    assert "first look moved" in capsys.readouterr().err
    assert Priors.load(sidecar(state / "kb.yaml")).visual == {"kids_room": {"bedroom": 0.6, "office": 0.4}}
    assert _prior_columns(capsys, state / "kb.yaml")["kids_room"].endswith("~")
    made = run(capsys, "kb", "corrections", "--state", str(state))[-1]["id"]
    killed("kb", "undo", made)
    assert main(["kb", "undo", made, "--state", str(state)]) == 2  # undone already
    capsys.readouterr()
    assert Priors.load(sidecar(state / "kb.yaml")).visual == {"nursery": {"bedroom": 0.6, "office": 0.4}}
