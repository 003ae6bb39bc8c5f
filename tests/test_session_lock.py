"""One session per state folder (issue 10, item 4): a session holds its --state folder with a
lock naming its pid and host, a second one is refused (exit 2), a stale lock is taken over; a KB
that another writer changed meanwhile is merged when the session saves. Also: the event log is
strict JSON (item 12), and opening a folder removes a killed save's temporary files (14)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest

from agent.cli import main
from agent.loop import Agent, AgentConfig, Visit
from agent.robots.sim import SimRobot
from agent.session import Session, tour_places
from agent.state import StateDir
from dialogue import ScriptedChannel, ScriptedPolicy
from knowledge import NormKB
from normbot.errors import StateInUseError


def normbot(*args, **kw):
    return subprocess.run([sys.executable, "-m", "agent.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=120, **kw)


def test_a_second_session_on_one_state_folder_is_refused(tmp_path, capsys):
    state = tmp_path / "session"
    first = StateDir(state)
    held = json.loads((state / "session.lock").read_text())
    assert held["pid"] == os.getpid() and held["host"] == socket.gethostname()
    with pytest.raises(StateInUseError, match=rf"in use by another normbot session \(pid {os.getpid()}"):
        StateDir(state)
    r = normbot("run", "--robot", "sim", "--state", state, input="")  # a second process, as a user would
    assert r.returncode == 2 and "in use by another normbot session" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert main(["demo", "--json", "--state", str(state)]) == 2
    first.close()
    assert not (state / "session.lock").exists()
    StateDir(state).close()  # free again


def test_a_stale_lock_is_taken_over_but_another_hosts_lock_is_not(tmp_path, capsys):
    state = tmp_path / "session"
    state.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    lock = {"pid": int(dead.stdout), "host": socket.gethostname(), "started": "2026-01-01T00:00:00+00:00"}
    (state / "session.lock").write_text(json.dumps(lock))
    with StateDir(state):  # the process that held it is gone: stale
        assert json.loads((state / "session.lock").read_text())["pid"] == os.getpid()
    assert "took over a stale lock" in capsys.readouterr().err
    (state / "session.lock").write_text(json.dumps({**lock, "host": "pepper-laptop"}))
    with pytest.raises(StateInUseError, match="on host pepper-laptop"):
        StateDir(state)


def session_agent(state: StateDir, replies):
    return Agent(SimRobot(), ScriptedChannel(replies), state.load_kb(), ScriptedPolicy([("walk", "P")]),
                 config=AgentConfig(budget=1, ask_uncertain=False), state=state, notify=lambda text: None)


def test_kb_answer_during_a_session_is_merged_not_overwritten(tmp_path, capsys):
    state = StateDir(tmp_path / "session")
    agent = session_agent(state, ["yes", "no"])
    agent.visit(Visit("kitchen-1", label="kitchen"))  # saved
    assert main(["kb", "answer", str(state.kb), "library", "talkLoudly", "no"]) == 0  # another writer
    agent.visit(Visit("office-1", label="office"))
    agent.stop()
    saved = NormKB.load(state.kb)
    assert {(e.context, e.action, e.answer) for e in saved.read.evidence} == {
        ("kitchen", "walk", True), ("library", "talkLoudly", False), ("office", "walk", False)}
    assert saved.verify() == [] and saved.read.interval("library", "talkLoudly") == (0.0, 0.0)
    assert agent.kb.read.interval("library", "talkLoudly") == (0.0, 0.0)  # the session sees it too


def test_a_kb_made_by_another_writer_before_the_first_save_is_merged(tmp_path, capsys):
    state = StateDir(tmp_path / "session")
    agent = session_agent(state, ["yes"])
    assert main(["kb", "answer", str(state.kb), "library", "walk", "no"]) == 0
    Session(agent).run(tour_places([Visit("kitchen-1", label="kitchen")]))
    assert {e.context for e in NormKB.load(state.kb).read.evidence} == {"kitchen", "library"}


def test_the_event_log_is_strict_json_an_unknown_scene_has_a_null_distance(tmp_path):
    from perception import CBCLPR

    state = StateDir(tmp_path / "session")
    agent = Agent(SimRobot(), ScriptedChannel(["kitchen", "yes"]), NormKB(), ScriptedPolicy([]),
                  model=CBCLPR(extractor="test"), config=AgentConfig(budget=0), state=state)
    clip = np.random.default_rng(0).normal(size=(4, 8)).astype(np.float32)
    Session(agent).run(tour_places([Visit("kitchen-1", features=clip)]))

    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    events = [json.loads(line, parse_constant=refuse) for line in state.events.read_text().splitlines()]
    perceived = next(e for e in events if e["event"] == "perceived")
    assert perceived["prediction"] == "unknown" and perceived["distance"] is None


def test_opening_a_state_folder_removes_a_killed_saves_temporary_files(tmp_path):
    state = tmp_path / "session"
    state.mkdir()
    left = [".session.json.q1w2e3r4.tmp", ".kb.yaml.priors.yaml.a1b2c3d4.tmp", ".robot.json.zz99zz99.tmp"]
    for name in left:  # a new place's priors and the robot record too (review, round 46)
        (state / name).write_text("{")
    with StateDir(state):
        assert not any((state / name).exists() for name in left)
