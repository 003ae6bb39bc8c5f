"""`normbot run`, the interactive session, driven at its keyboard (stdin) as a person would."""

import json
import subprocess
import sys

import pytest

pytest.importorskip("cv2")

from run_helpers import EXTRACTOR, photos  # noqa: E402


def run(*args, stdin: str):
    return subprocess.run([sys.executable, "-m", "agent.cli", "run", *EXTRACTOR, *map(str, args)], input=stdin,
                          capture_output=True, text=True, timeout=300)


def test_a_sim_session_at_the_keyboard_saves_and_resumes(tmp_path):
    tour = tmp_path / "tour"
    photos(tour / "a_kitchen", 1)
    photos(tour / "b_office", 2)
    state = tmp_path / "session"
    # place 1: unknown -> name it, confirm, 3 answers; then the input ends (Ctrl-D)
    r = run("--robot", "sim", "--images", tour, "--state", state, "--clip", "2", "--policy", "random",
            stdin="kitchen\nyes\nyes\nno\nyes\n")
    assert r.returncode == 0, r.stderr
    assert "I don't know this place. What is it called?" in r.stdout
    assert "session ended" in r.stderr and (state / "kb.yaml").exists() and (state / "model.npz").exists()
    session = json.loads((state / "session.json").read_text())
    assert session["done"] == ["01-a_kitchen"]
    # again with the same --state: the kitchen is not revisited, the office is next
    r = run("--robot", "sim", "--images", tour, "--state", state, "--clip", "2", "--policy", "random",
            stdin="office\nyes\nno\nno\nno\n")
    assert r.returncode == 0, r.stderr
    assert "=== location 02-b_office" in r.stdout and "01-a_kitchen" not in r.stdout
    assert json.loads((state / "session.json").read_text())["done"] == ["01-a_kitchen", "02-b_office"]
    shown = subprocess.run([sys.executable, "-m", "agent.cli", "kb", "show", state / "kb.yaml", "--json"],
                           capture_output=True, text=True)
    assert set(json.loads(shown.stdout)) == {"kitchen", "office"}


def test_a_pepper_session_over_qi(tmp_path):
    pytest.importorskip("qi")
    from agent.robots.naoqi_sim import SimPepperServer

    folder = photos(tmp_path / "room", 3)
    with SimPepperServer(images=folder, listen_url="tcp://127.0.0.1:0", time_scale=0.0) as server:
        r = run("--robot", "pepper", "--qi-url", server.url, "--state", tmp_path / "s", "--clip", "2",
                stdin="\nbedroom\nyes\nyes\nyes\nyes\nq\n")
        said = [e for e in server.log if e["service"] == "ALTextToSpeech" and e["method"] == "say"]
    assert r.returncode == 0, r.stderr
    assert any("What is it called" in json.dumps(e) for e in said)
    assert (tmp_path / "s" / "kb.yaml").exists()


def test_no_robot_to_connect_to_is_a_clear_error(tmp_path):
    r = run("--robot", "pepper", "--qi-url", "tcp://127.0.0.1:9", "--state", tmp_path / "s", stdin="")
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert "127.0.0.1:9" in r.stderr


def test_a_lost_robot_connection_saves_and_exits_3(tmp_path, monkeypatch, capsys):
    """The robot goes away mid-session: what was done is saved, the event log says the session
    stopped, and `normbot run` says so and exits 3."""
    import argparse

    import io

    from agent.commands import run as run_cmd
    from agent.robots.sim import SimRobot
    from knowledge import NormKB
    from normbot.errors import RobotConnectionError

    tour = tmp_path / "tour"
    photos(tour / "a_kitchen", 1)
    photos(tour / "b_office", 2)
    state = tmp_path / "session"
    real_arrive = SimRobot.arrive

    def arrive(self, location):  # the real session at the first place; the robot is gone at the second
        if location != "01-a_kitchen":
            raise RobotConnectionError("the robot went away")
        real_arrive(self, location)

    monkeypatch.setattr(SimRobot, "arrive", arrive)
    monkeypatch.setattr(sys, "stdin", io.StringIO("kitchen\nyes\nyes\nno\nyes\n"))  # the person at the keyboard
    parser = argparse.ArgumentParser(prog="normbot")
    run_cmd.register(parser.add_subparsers())
    args = parser.parse_args(["run", *EXTRACTOR, "--robot", "sim", "--images", str(tour), "--state", str(state),
                              "--clip", "2", "--policy", "random"])
    assert args.func(args) == 3
    err = capsys.readouterr().err
    assert "the robot went away" in err and f"saved in {state}" in err
    assert json.loads((state / "session.json").read_text())["done"] == ["01-a_kitchen"]
    kb = NormKB.load(state / "kb.yaml")  # the first place's label and answers were saved
    assert "kitchen" in kb.read.contexts and len(kb.read.evidence) == 3
    events = [json.loads(line) for line in (state / "events.jsonl").read_text().splitlines()]
    assert events[-1]["event"] == "stopped" and events[-1]["done"] == 1


def test_session_progress_keeps_this_tours_places_and_a_live_sessions_count_only(tmp_path):
    """session.json does not grow with history: a tour's run keeps that tour's places done (not an
    earlier tour's), a live session (places numbered loc-1, loc-2, ...) only how many there were."""
    import json

    from agent.loop import Agent
    from agent.state import StateDir
    from dialogue import ScriptedChannel, make_policy
    from knowledge import NormKB

    with StateDir(tmp_path / "s") as state:
        state.mark_done(["old-1", "old-2"], places=40)
    with StateDir(tmp_path / "s") as state:
        agent = Agent(None, ScriptedChannel([]), NormKB(), make_policy("random"), state=state)
        assert agent.places == 40 and agent.done == ["old-1", "old-2"]
        agent.tour = {"new-1", "new-2"}
        agent.progress.finish("new-1")  # one more place done (agent.state.Progress)
        agent.stop()
    data = json.loads((tmp_path / "s" / "session.json").read_text())
    assert data["done"] == ["new-1"] and data["places"] == 41
    with StateDir(tmp_path / "s") as state:
        agent = Agent(None, ScriptedChannel([]), NormKB(), make_policy("random"), state=state)
        agent.tour = set()  # live: numbered from the count
        agent.stop()
    assert json.loads((tmp_path / "s" / "session.json").read_text())["done"] == []


def test_a_name_confirmed_just_before_a_crash_is_not_asked_again(tmp_path):
    """Durable before acknowledged (found in review): the "yes" that confirms a place's name is on
    disk (the transcript, fsynced) when the page gets its 200, but the place was marked in
    progress only once it was learned; a crash between the two made the resumed session ask for
    the name again. The crash is made here by taking the in-progress mark out of session.json
    after a run that stopped right after the confirmation."""

    from dialogue.transcript import read_transcript
    from knowledge import NormKB

    tour = tmp_path / "tour"
    photos(tour / "a_kitchen", 1)
    state = tmp_path / "session"
    first = run("--robot", "sim", "--images", tour, "--state", state, "--clip", "2", stdin="kitchen\nyes\n")
    assert "What is it called?" in first.stdout, first.stdout + first.stderr
    human = [t for t in read_transcript(state / "transcript.jsonl") if t["speaker"] == "human"]
    assert human[-1].get("confirmed") and human[-1].get("label") == "kitchen"
    progress = json.loads((state / "session.json").read_text())
    progress["in_progress"] = None  # as if killed before the place was learned
    (state / "session.json").write_text(json.dumps(progress))
    second = run("--robot", "sim", "--images", tour, "--state", state, "--clip", "2", stdin="yes\nyes\nyes\n")
    assert second.returncode == 0, second.stderr
    assert "What is it called?" not in second.stdout and "So this is a kitchen" not in second.stdout
    saved = NormKB.load(state / "kb.yaml")
    assert [e.context for e in saved.read.evidence if e.answer is not None] == ["kitchen"] * 3


def test_a_no_to_the_guess_taken_before_a_crash_is_not_asked_again(tmp_path):
    """Durable before acknowledged: the person said "no" to the robot's guess and the robot asked
    for the name (which acknowledges the "no"; the page got its 200), then the session stopped.
    The resumed session asked about its guess again. It now gives the "no" back from the
    transcript (dialogue.Replaying) and asks for the name; the replayed turns are marked."""
    from dialogue.transcript import read_transcript
    from knowledge import NormKB

    tour = tmp_path / "tour"
    photos(tour / "a_kitchen", 1)
    photos(tour / "b_kitchen", 1)  # looks like the first: the robot guesses "kitchen"
    state = tmp_path / "session"
    args = ("--robot", "sim", "--images", tour, "--state", state, "--clip", "2", "--policy", "random")
    first = run(*args, stdin="kitchen\nyes\nyes\nyes\nyes\nno\n")  # the input ends after the "no"
    assert first.returncode == 0, first.stderr
    assert first.stdout.count("I think this is a kitchen. Am I right?") == 1, first.stdout
    assert "What is this place called?" in first.stdout
    second = run(*args, stdin="pantry\nyes\nyes\nyes\nyes\n")
    assert second.returncode == 0, second.stderr
    assert "Am I right?" not in second.stdout, second.stdout
    assert "What is this place called?" in second.stdout and "So this is a pantry, right?" in second.stdout
    turns = [t for t in read_transcript(state / "transcript.jsonl") if t.get("location") == "02-b_kitchen"]
    guesses = [t for t in turns if t.get("scene", {}).get("step") == "confirm"]
    assert [(t["speaker"], t.get("replayed", False)) for t in guesses] == [
        ("robot", False), ("human", False), ("robot", True), ("human", True)]
    saved = NormKB.load(state / "kb.yaml")
    assert "pantry" in saved.read.contexts
    assert json.loads((state / "session.json").read_text())["done"] == ["01-a_kitchen", "02-b_kitchen"]


def test_a_place_under_way_follows_a_rename_and_cannot_be_forgotten(tmp_path):
    """Found in review: a place stopped in after its name was confirmed, then `kb rename` of that
    name: the resumed session asked the rest of its questions under the old name, which came back
    as a second context beside the new one. And `normbot forget` of that place left the resume
    asking there, under the budget of the answers it withdrew: refused now until it is done."""
    from knowledge import NormKB

    tour = tmp_path / "tour"
    photos(tour / "a_kitchen", 1)
    state = tmp_path / "session"
    args = ("--robot", "sim", "--images", tour, "--state", state, "--clip", "2", "--policy", "random")
    first = run(*args, stdin="cookroom\nyes\nyes\n")  # named, one answer, then the input ends
    assert first.returncode == 0, first.stderr
    assert json.loads((state / "session.json").read_text())["in_progress"]["label"] == "cookroom"
    refused = subprocess.run([sys.executable, "-m", "agent.cli", "forget", "01-a_kitchen", "--state", state],
                             capture_output=True, text=True)
    assert refused.returncode == 2 and "still under way" in refused.stderr, refused.stderr
    renamed = subprocess.run([sys.executable, "-m", "agent.cli", "kb", "rename", "cookroom", "kitchen", "--state", state],
                             capture_output=True, text=True)
    assert renamed.returncode == 0, renamed.stderr
    second = run(*args, stdin="yes\nno\n")
    assert second.returncode == 0, second.stderr
    kb = NormKB.load(state / "kb.yaml")
    assert kb.read.contexts == ["kitchen"]
    assert len([e for e in kb.read.evidence if e.answer is not None]) == 3
    refused = subprocess.run([sys.executable, "-m", "agent.cli", "kb", "rename", "kitchen", "Unknown", "--state", state],
                             capture_output=True, text=True)
    assert refused.returncode == 2 and "a place it does not know" in refused.stderr, refused.stderr


def test_a_place_header_without_a_folder_has_one_space_before_its_rule():
    """Review (round 46): a place shown from no folder printed "=== location loc-1  ===" (two spaces)."""
    import io

    from agent.report import TerminalPrinter
    from agent.loop import Visit
    from agent.session import Place

    for where, line in (("", "=== location loc-1 ==="), ("kitchen/", "=== location loc-1 (kitchen/) ===")):
        out = io.StringIO()
        TerminalPrinter(out, where=True).place_started(Place(Visit("loc-1"), where=where))
        assert out.getvalue().strip() == line
