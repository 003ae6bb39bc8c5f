"""`normbot` commands as a user meets them when things go wrong (issue 10, items 13 and 14):
exit codes (2 bad input, 3 lost robot, 130 Ctrl-C), one-line messages without internal names,
no empty --state folder after a failed start, checks before work, no network for a finished
session."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agent.cli import main
from agent.loop import Agent
from agent.robots.sim import SimRobot
from knowledge import NormKB
from normbot.errors import RobotConnectionError, SessionInterrupted

REPO = Path(__file__).resolve().parents[1]


def normbot(*args, **kw):
    return subprocess.run([sys.executable, "-m", "agent.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=120, **kw)


class FakeExtractor:
    name = "efficientnet_lite0"


@pytest.fixture
def quick_run(monkeypatch):
    """`normbot run` with a stand-in for the network and for the robot (no torch, no qi)."""
    import perception

    import agent.robots as robots

    monkeypatch.setattr(perception, "make_extractor", lambda *a, **k: FakeExtractor())
    monkeypatch.setattr(robots, "make_robot", lambda name, **k: SimRobot())

    def run(argv, inputs=()):
        replies = iter(inputs)

        def fake_input(prompt=""):
            reply = next(replies)
            if isinstance(reply, BaseException):
                raise reply
            return reply

        monkeypatch.setattr("builtins.input", fake_input)
        return main(["run", *map(str, argv)])
    return run


def test_ctrl_c_in_a_session_saves_and_exits_130(tmp_path, quick_run, capsys, monkeypatch):
    state = tmp_path / "session"

    def visit(self, v, **kw):
        raise SessionInterrupted("interrupted (Ctrl-C): the session ended")

    assert quick_run(["--robot", "sim", "--state", state], [KeyboardInterrupt()]) == 130  # at the place prompt
    assert "interrupted (Ctrl-C); saving." in capsys.readouterr().err
    monkeypatch.setattr(Agent, "visit", visit)  # during a place's dialogue
    folder = tmp_path / "kitchen"
    folder.mkdir()
    pytest.importorskip("cv2").imwrite(str(folder / "a.jpg"), np.zeros((60, 80, 3), np.uint8))
    assert quick_run(["--robot", "sim", "--state", state], [str(folder)]) == 130
    captured = capsys.readouterr()
    assert "interrupted (Ctrl-C); saving." in captured.err
    assert "SessionEnded" not in captured.err + captured.out and "KeyboardInterrupt" not in captured.err
    assert (state / "session.json").exists()


def test_the_start_line_says_how_to_stop_and_counts_in_words(tmp_path, quick_run, capsys, monkeypatch):
    monkeypatch.setattr("agent.commands.run._keyboard_is_terminal", lambda: True)  # typed, not piped
    assert quick_run(["--robot", "pepper", "--state", tmp_path / "p"], ["q"]) == 0
    out = capsys.readouterr().out
    assert "(0 locations done before); Ctrl-C or q (at any prompt) stops;" in out and "empty answer" not in out
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "session.json").write_text('{"done": ["loc-1"], "in_progress": null}')
    assert quick_run(["--robot", "sim", "--state", tmp_path / "s"], [""]) == 0
    assert "(1 location done before); Ctrl-C or an empty answer stops;" in capsys.readouterr().out


def test_a_lost_robot_exits_3_with_one_well_punctuated_line(tmp_path, quick_run, capsys, monkeypatch):
    def visit(self, v, **kw):
        raise RobotConnectionError("lost the connection to Pepper; the session can be resumed once it is back.")

    monkeypatch.setattr(Agent, "visit", visit)
    assert quick_run(["--robot", "pepper", "--state", tmp_path / "s"], [""]) == 3
    err = capsys.readouterr().err
    assert "once it is back; everything learned so far is saved in" in err and ".;" not in err
    help_text = normbot("run", "--help").stdout
    assert "3 the robot's connection was lost" in " ".join(help_text.split())
    assert "130" in normbot("--help").stdout


def test_messages_name_no_internals_and_usage_errors_are_one_line(tmp_path):
    r = normbot("kb", "answer", tmp_path / "kb.yaml", "library", "fly", "yes")
    assert r.returncode == 2 and "add_action" not in r.stderr and "known actions: talkLoudly" in r.stderr
    r = normbot("kb", "answer", tmp_path / "kb.yaml")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "the following arguments are required" in r.stderr and "--help" in r.stderr
    r = normbot("scenario", "run", REPO / "scenarios" / "filter_forbidden.yaml", "--quiet")
    n = len(__import__("yaml").safe_load((REPO / "scenarios" / "filter_forbidden.yaml").read_text())["locations"])
    assert f"({n} location{'s' * (n != 1)}, 0 failed expectations)" in r.stdout


# -- 14. failed commands leave nothing behind; finished sessions do not load the network ------------
def test_failed_commands_leave_no_state_folder(tmp_path, capsys):
    state = tmp_path / "session"
    assert main(["run", "--robot", "pepper", "--qi-url", "tcp://127.0.0.1:9", "--state", str(state)]) == 2
    bad = tmp_path / "behaviour.yaml"
    bad.write_text("- dance: 1\n")
    assert main(["run", "--robot", "sim", "--behaviour", str(bad), "--state", str(state)]) == 2
    if importlib.util.find_spec("cv2"):
        video = tmp_path / "notvideo.mp4"
        video.write_bytes(b"not a video")
        assert main(["run", "--robot", "sim", "--video", str(video), "--state", str(state)]) == 2
        assert "cannot open this video" in capsys.readouterr().err
    assert not state.exists()


def test_images_and_video_together_are_refused_naming_both(tmp_path, quick_run, capsys):
    """Found in review: with both, --images silently won and the video was never shown."""
    (tmp_path / "tour" / "a_kitchen").mkdir(parents=True)
    video = tmp_path / "clip.mp4"
    video.write_bytes(b"")
    state = tmp_path / "session"
    with pytest.raises(SystemExit) as done:  # argparse's one line, before anything is made
        quick_run(["--robot", "sim", "--images", tmp_path / "tour", "--video", video, "--state", state], [""])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert "--images" in err and "--video" in err and "not allowed with" in err, err
    assert len(err.strip().splitlines()) == 1 and not state.exists()


@pytest.mark.parametrize("given", [["--speech"], ["--qi-url", "tcp://192.168.1.20:9559"], ["--qi-timeout", "3"],
                                   ["--speech", "--qi-timeout", "3"], ["--check"]])
def test_options_only_a_pepper_uses_are_refused_on_the_sim(tmp_path, quick_run, capsys, given):
    """Found in review: --speech, --qi-url and --qi-timeout were silently ignored with --robot sim."""
    state = tmp_path / "session"
    assert quick_run(["--robot", "sim", *given, "--state", state], [""]) == 2
    err = capsys.readouterr().err
    assert err.startswith("normbot: error:") and "add --robot pepper" in err, err
    assert all(flag in err for flag in given if flag.startswith("--")) and len(err.strip().splitlines()) == 1
    assert not state.exists()


def test_the_pepper_options_left_at_their_defaults_are_not_refused_on_the_sim(tmp_path, quick_run, capsys):
    from agent.cli import build_parser
    from agent.commands.run import _pepper_only_given

    parser = build_parser()
    assert _pepper_only_given(parser.parse_args(["run"])) == []
    assert _pepper_only_given(parser.parse_args(["run", "--robot", "sim", "--qi-timeout", "3"])) == ["--qi-timeout"]
    assert quick_run(["--robot", "sim", "--state", tmp_path / "s"], [""]) == 0  # a session, no refusal
    assert "normbot: error" not in capsys.readouterr().err


def test_the_demo_plot_shows_a_new_places_prior_as_its_decision_marked(tmp_path, monkeypatch):
    """Found in review: `demo --plot` drew the cells a new place knows from its prior alone grey,
    like a norm never asked, though the robot decides from them (`kb show` marks them ~)."""
    pytest.importorskip("matplotlib")
    from agent import plots
    from run_helpers import kb_with_a_new_place

    kb, _ = kb_with_a_new_place("lounge")
    seen = {}
    save = plots._save

    def look(plt, fig, out):  # the heat map as drawn, then written as usual
        ax = fig.axes[0]
        seen["contexts"] = [t.get_text() for t in ax.get_xticklabels()]
        seen["colours"] = ax.images[0].get_array()
        seen["texts"] = [t.get_text() for t in ax.texts]
        seen["hatched"] = [p for p in ax.patches if p.get_hatch()]
        seen["legend"] = [t.get_text() for t in ax.get_legend().get_texts()]
        save(plt, fig, out)

    monkeypatch.setattr(plots, "_save", look)
    out = tmp_path / "demo.png"
    plots.plot_demo(kb, [{"decision_accuracy": 0.5, "prediction_correct": True}], out)
    assert out.stat().st_size > 0
    j = seen["contexts"].index("lounge")
    actions = list(kb.read.actions)
    for i, a in enumerate(actions):  # coloured by its interval, as the robot decides from it
        iv = kb.read.interval("lounge", a)
        assert not seen["colours"].mask[i, j] and seen["colours"][i, j] == pytest.approx((iv.bel + iv.pl) / 2)
    assert sum(t.endswith("~") for t in seen["texts"]) == len(actions)  # marked as `kb show` marks it
    assert len(seen["hatched"]) == len(actions)  # and hatched, paler
    assert any(text.startswith("~ a new place's prior") for text in seen["legend"])


def test_eval_questions_counts_in_words_in_its_line_and_its_plot(tmp_path, capsys, monkeypatch):
    """"1 contexts x 1 visit" (found in review)."""
    pytest.importorskip("matplotlib")
    from agent import plots

    truth = tmp_path / "one.yaml"
    actions = ("talkLoudly", "talkQuietly", "beQuiet", "listen", "watch", "walk")
    truth.write_text("schema_version: 1\ncontexts:\n  kitchen:\n" + "".join(
        f"    {a}: {{P: true, O: false, F: false}}\n" for a in actions))
    labels = []
    save = plots._save

    def look(plt, fig, out):
        labels.append(fig.axes[0].get_xlabel())
        save(plt, fig, out)

    monkeypatch.setattr(plots, "_save", look)
    assert main(["eval", "questions", "--truth", str(truth), "--tours", "1", "--visits", "1", "--budget", "1",
                 "--quiet", "--plot", str(tmp_path / "q.png")]) == 0
    out = capsys.readouterr().out
    assert "1 tour of 1 location (1 context x 1 visit, budget 1)" in out, out
    assert labels == ["location (1 context x 1 visit, 1 question each)"]


def test_demo_checks_its_plot_path_before_the_tour(tmp_path, capsys):
    assert main(["demo", "--plot", str(tmp_path / "no" / "such" / "demo.png")]) == 2
    captured = capsys.readouterr()
    assert "does not exist" in captured.err and captured.out == ""  # nothing of the tour was run


def test_a_finished_session_prints_its_tables_without_the_network(tmp_path, monkeypatch, capsys):
    import perception

    def no_network(*a, **k):
        raise AssertionError("the network was loaded")

    monkeypatch.setattr(perception, "make_extractor", no_network)
    (tmp_path / "tour" / "a_kitchen").mkdir(parents=True)
    state = tmp_path / "session"
    state.mkdir()
    (state / "session.json").write_text('{"done": ["01-a_kitchen"], "in_progress": null}')
    kb = NormKB()
    kb.add_answer("kitchen", "walk", "P", True)
    kb.save(state / "kb.yaml")
    assert main(["run", "--robot", "sim", "--images", str(tmp_path / "tour"), "--state", str(state)]) == 0
    out = capsys.readouterr().out
    assert "every place of this tour was done in an earlier run" in out and "kitchen" in out


def test_a_session_refuses_a_kb_without_the_robots_actions_and_leaves_it_alone(tmp_path, capsys):
    """It crashed (KeyError: 'talkLoudly') after rewriting the KB."""
    state = tmp_path / "session"
    state.mkdir()
    kb = NormKB(actions=["walk"])
    kb.add_answer("kitchen", "walk", "P", True)
    kb.save(state / "kb.yaml")
    before = (state / "kb.yaml").read_bytes()
    assert main(["demo", "--json", "--state", str(state)]) == 2
    err = capsys.readouterr().err
    assert "has no action(s) talkLoudly, talkQuietly, beQuiet, listen, watch" in err and "Traceback" not in err
    assert (state / "kb.yaml").read_bytes() == before


def test_a_finished_session_shows_the_norms_as_kb_show_does_priors_included(tmp_path, capsys):
    """Found in review: the finished tour's table was printed without the new places' priors
    (other numbers than `kb show` and the session's own last table)."""
    from knowledge.prior import sidecar
    from run_helpers import kb_with_a_new_place

    (tmp_path / "tour" / "a_kitchen").mkdir(parents=True)
    state = tmp_path / "session"
    state.mkdir()
    (state / "session.json").write_text('{"done": ["01-a_kitchen"], "in_progress": null}')
    kb, priors = kb_with_a_new_place("lounge")
    kb.save(state / "kb.yaml")
    priors.save(sidecar(state / "kb.yaml"))
    assert main(["run", "--robot", "sim", "--images", str(tmp_path / "tour"), "--state", str(state)]) == 0
    out = capsys.readouterr().out
    assert main(["kb", "show", str(state / "kb.yaml")]) == 0
    shown = capsys.readouterr().out
    lounge = [line for line in shown.splitlines() if line.startswith("~ lounge")]
    assert lounge and lounge[0] in out
