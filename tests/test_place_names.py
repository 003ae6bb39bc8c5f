"""Place names made from outside text (a tour folder's name): control characters are normalised
before the robot asks anything, so what the page was told is taken is on disk, and a resume
finds the same places."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import pytest

from knowledge import NormKB
from knowledge.names import MAX_NAME, check_name, clean_name
from normbot.errors import KnowledgeBaseError
from run_helpers import EXTRACTOR, ROOT, WebRun, photos, wait_for


def test_clean_name_makes_any_text_a_name_the_kb_takes() -> None:
    assert clean_name("a\nkitchen") == "a kitchen"
    assert clean_name("  a\t\t\u200bb\r\n") == "a b"  # a run of refused characters is one space
    # a byte that is not UTF-8, as os.fsdecode gives it
    assert clean_name("bad\udcffbytes") == clean_name("bad\udcff bytes") == "bad bytes"
    assert clean_name("Küche, zweiter Stock") == "Küche, zweiter Stock"  # a name the KB takes is kept
    assert len(clean_name("x" * 300)) == MAX_NAME
    for text in ("a\nkitchen", "\u202eevil", "x" * 300, "tab\there", "nul\x00"):
        assert check_name("location", clean_name(text)) == clean_name(text)
        with pytest.raises(KnowledgeBaseError):
            check_name("location", text)


def answer_until_done(run: WebRun, reply: Callable[[dict[str, Any]], str | None], seen: set[str]) -> list[str]:
    """Answer each question the page shows (`reply` None: stop there) until the run ends."""
    import httpx

    asked = []
    while True:
        def next_one() -> dict[str, Any] | str | None:
            if run.proc.poll() is not None:
                return "ended"
            try:
                q = httpx.get(run.base + "/api/state", timeout=10).json()["question"]
            except httpx.HTTPError:
                return None
            return q if q and q["open"] and q["id"] not in seen else None
        q = wait_for(next_one, 120, "a question or the end of the run")
        if q == "ended":
            return asked
        text = reply(q)
        if text is None:
            return asked
        seen.add(q["id"])
        asked.append(q["text"])
        r = httpx.post(run.base + "/api/answer", json={"id": q["id"], "reply": text}, timeout=30)
        assert r.status_code == 200 and r.json()["recorded"] is True, r.text


def test_a_tour_folder_with_a_newline_in_its_name_runs_and_resumes(tmp_path: Path) -> None:
    pytest.importorskip("cv2")
    pytest.importorskip("httpx")
    images, state = tmp_path / "tour", tmp_path / "s"
    photos(images / "a\nkitchen", 1)
    photos(images / "b_office", 2)
    args = ("--robot", "sim", "--images", str(images), "--state", str(state), "--clip", "2", "--policy", "random")
    norms = [0]

    def first(q: dict[str, Any]) -> str | None:
        about = q.get("about") or {}
        if about.get("type") == "scene":
            return "kitchen" if about.get("step") == "name" else "yes"
        norms[0] += 1
        return "yes" if norms[0] == 1 else None  # one norm answer acknowledged, then Ctrl-C

    run = WebRun(*args)
    seen: set[str] = set()
    try:
        answer_until_done(run, first, seen)
        assert run.proc.poll() is None, "\n".join(run.lines.drain())
        assert run.interrupt() == 130
    finally:
        run.stop()
    out = "\n".join(run.output)
    assert "Traceback" not in out and "normbot: error" not in out, out
    kb = NormKB.load(state / "kb.yaml")
    assert [(ev.location, ev.context) for ev in kb.read.evidence if ev.answer is not None] == [("01-a kitchen", "kitchen")]

    def rest(q: dict[str, Any]) -> str:
        about = q.get("about") or {}
        if about.get("type") == "scene":
            return "office" if about.get("step") == "name" else "yes"
        return "no"

    again = WebRun(*args)  # resume: the first place goes on where it stopped, then the second
    try:
        asked = answer_until_done(again, rest, set())
        assert again.proc.wait(timeout=120) == 0
    finally:
        again.stop()
    out = "\n".join(again.output)
    assert "Traceback" not in out and "What is this place called?" not in " ".join(asked[:2]), (asked, out)
    assert "I don't know this place. What is it called?" in asked  # the second place only
    session = json.loads((state / "session.json").read_text())
    assert session["done"] == ["01-a kitchen", "02-b_office"]
    kb = NormKB.load(state / "kb.yaml")
    answered = [(ev.location, ev.context) for ev in kb.read.evidence if ev.answer is not None]
    assert answered.count(("01-a kitchen", "kitchen")) == 3 and answered.count(("02-b_office", "office")) == 3
    assert kb.verify() == []
    done = subprocess.run([sys.executable, "-m", "agent.cli", "run", *EXTRACTOR, *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)  # a third run: nothing left to visit
    assert done.returncode == 0 and "every place of this tour was done" in done.stdout, done.stderr


def test_the_agent_refuses_a_place_id_the_kb_would_refuse_before_asking(tmp_path: Path) -> None:
    """Any other way a place is named (a scenario, a script): refused before the first question."""
    from agent.loop import Agent, AgentConfig, Visit
    from agent.robots.sim import SimRobot
    from dialogue import ScriptedChannel, make_policy

    channel = ScriptedChannel(["yes"] * 5)
    kb = NormKB()
    agent = Agent(SimRobot(), channel, kb, make_policy("random", seed=1), config=AgentConfig())
    with pytest.raises(KnowledgeBaseError, match="U\\+000A"):
        agent.visit(Visit("01-a\nkitchen", label="kitchen"))
    assert channel.asked == [] and len(kb.read.evidence) == 0
