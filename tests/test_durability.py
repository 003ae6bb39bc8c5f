"""Durable before acknowledged (issue 16, item 1): an answer the robot has taken survives SIGKILL.

The evidence log on its own (append, the tail read on load, a torn last record, compaction), then `normbot run` at
the keyboard killed at random instants after the human answered: every answer the robot had
taken (it went on to its next question) is in the KB when it is loaded again, nothing it was not
told is there, and the resumed session does not ask an answered question again.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
import warnings

import pytest
import yaml

from knowledge import KnowledgeBaseError, NormKB

from run_helpers import EXTRACTOR, ROOT, Lines, photos


def log_ids(kb: NormKB) -> list[str]:
    """The ids in the KB's evidence log file, in the order written."""
    return [line.split("|", 1)[0] for line in kb.log.file.read_text().splitlines()]


def test_an_answer_is_in_the_log_before_add_answer_returns_and_a_load_reads_it(tmp_path):
    path = tmp_path / "kb.yaml"
    kb = NormKB("adaptive")
    kb.add_answer("kitchen", "walk", "P", True, evidence_id="e1")
    kb.save(path)
    kb.write_ahead(path)
    kb.add_answer("kitchen", "talkLoudly", "P", False, evidence_id="e2")
    assert log_ids(kb) == ["e1", "e2"]  # on disk now, past what the snapshot has taken in
    assert yaml.safe_load(path.read_text())["log"]["records"] == 1
    back = NormKB.load(path)  # as after a crash: the snapshot, then the log's tail
    assert {ev.id for ev in back.read.evidence} == {"e1", "e2"} and back.verify() == []
    assert back.read.interval("kitchen", "talkLoudly", "P").pl < 0.5
    kb.save(path)  # compaction: the snapshot takes the tail in; the log is not rewritten
    assert yaml.safe_load(path.read_text())["log"]["records"] == 2 and len(NormKB.load(path)) == 2
    assert log_ids(kb) == ["e1", "e2"]


def torn_log(tmp_path):
    """A KB file with one record in its log's tail and a second torn by a crash mid-write."""
    path = tmp_path / "kb.yaml"
    kb = NormKB()
    kb.write_ahead(path)
    kb.add_answer("kitchen", "walk", "P", True, evidence_id="e1")
    with open(kb.log.file, "ab") as fh:
        fh.write(b"e2|kitchen|wa")
    return path


def test_a_torn_last_record_and_a_damaged_one_are_not_taken_with_a_warning(tmp_path):
    path = torn_log(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        back = NormKB.load(path)
    assert [ev.id for ev in back.read.evidence] == ["e1"]
    assert any("cut short" in str(w.message) for w in caught)
    back.log.file.write_bytes(b"e1|kitchen|walk|P|yes|human|-|2026|-\nnot a record\n")
    with pytest.warns(RuntimeWarning, match="from line 2, were not taken"):  # reported, not taken, not an error
        again = NormKB.load(path)
    assert [ev.id for ev in again.read.evidence] == ["e1"] and again.log.damaged == len(b"not a record\n")


def test_a_record_that_cannot_be_written_is_not_taken(tmp_path):
    path = tmp_path / "kb.yaml"
    kb = NormKB()
    kb.write_ahead(path)
    kb.log.file.unlink()
    kb.log.file.mkdir()  # the log cannot be opened for writing
    with pytest.raises(KnowledgeBaseError, match="nothing was taken"):
        kb.add_answer("kitchen", "walk", "P", True)
    assert len(kb) == 0 and kb.read.interval("kitchen", "walk", "P").ignorance == 1.0


def test_a_session_killed_before_its_first_place_ends_keeps_its_answers(tmp_path):
    from agent.state import StateDir

    with StateDir(tmp_path / "s") as state:
        kb = state.load_kb("adaptive")
        kb.add_answer("kitchen", "walk", "P", False, evidence_id="only")
    assert yaml.safe_load((tmp_path / "s" / "kb.yaml").read_text())["log"]["records"] == 0  # never saved since
    with StateDir(tmp_path / "s") as state:
        assert [ev.id for ev in state.load_kb("adaptive").read.evidence] == ["only"]  # the log's tail holds it


QUESTION_STARTS = ("robot: Am I", "robot: Do I", "robot: Is it", "robot: May I", "robot: Must I", "robot: Should I")


def _session(state, tour, seed: int, kill_after: int | None, answers: dict):
    """Drive `normbot run` at its keyboard; with `kill_after`, SIGKILL it a random instant after
    the answer to that norm question. Returns the answers the robot had taken (it asked its next
    norm question, or went on to decide, after each) and the norm questions it asked."""
    rng = random.Random(seed)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "agent.cli", "run", *EXTRACTOR, "--robot", "sim", "--images",
                             str(tour), "--state", str(state), "--clip", "2", "--policy", "random"],
                            cwd=ROOT, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines = Lines(proc, "normbot run")
    taken: list[str] = []
    asked: list[str] = []
    pending = None
    try:
        while True:
            line = lines.expect("", timeout_s=120)
            while line.startswith("> "):  # the keyboard prompt, printed without a line end
                line = line[2:]
            if line.startswith(QUESTION_STARTS) or "decisions:" in line:
                if pending is not None:
                    taken.append(pending)  # it went on: the previous answer was taken
                    pending = None
                if "decisions:" in line:
                    continue
                asked.append(line)
                answer = answers.setdefault(line, rng.choice(["yes", "no"]))
                proc.stdin.write(answer + "\n")
                proc.stdin.flush()
                pending = line
                if kill_after is not None and len(asked) > kill_after:
                    time.sleep(rng.uniform(0.0, 0.05))  # a random instant: before, during or after the write
                    proc.send_signal(signal.SIGKILL)
                    proc.wait(timeout=30)
                    return taken, asked
            elif "What is it called?" in line:
                proc.stdin.write("kitchen\n" if not any("02-" in seen for seen in lines.seen) else "office\n")
                proc.stdin.flush()
            elif "right?" in line:
                proc.stdin.write("yes\n")
                proc.stdin.flush()
            elif "session ended" in line or "learned norms" in line:
                proc.stdin.close()
                proc.wait(timeout=60)
                return taken, asked
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


@pytest.mark.parametrize("trial", range(4))
def test_sigkill_at_a_random_instant_loses_no_answer_the_robot_took(tmp_path, trial):
    pytest.importorskip("cv2")
    tour = tmp_path / "tour"
    photos(tour / "a_kitchen", 1)
    photos(tour / "b_office", 2)
    state = tmp_path / "s"
    answers: dict[str, str] = {}
    # after the 2nd, 3rd (the last of the first place), 5th or 6th answer: mid-place, and at its end
    taken, asked = _session(state, tour, seed=trial, kill_after=(1, 2, 4, 5)[trial], answers=answers)
    assert taken, "the robot took no answer before the kill"
    kb = NormKB.load(state / "kb.yaml")
    said = {(ev.action, ev.operator, ev.answer) for ev in kb.read.evidence if ev.answer is not None}
    assert len(kb.read.evidence) >= len(taken)  # every answer taken is there (at most the one being written more)
    assert len(kb.read.evidence) <= len(asked)  # and nothing it was not told
    assert kb.verify() == []
    # resume: the answered questions of the first place are not asked again
    _, again = _session(state, tour, seed=100 + trial, kill_after=None, answers=answers)
    first_place = asked
    kb2 = NormKB.load(state / "kb.yaml")
    recorded_at_first = [ev for ev in kb2.read.evidence if ev.location == "01-a_kitchen"]
    assert len(recorded_at_first) == 3  # the budget, neither more (asked twice) nor less
    assert said <= {(ev.action, ev.operator, ev.answer) for ev in kb2.read.evidence}
    assert len(again) + len(first_place) >= 3


@pytest.mark.parametrize("trial", range(3))
def test_sigkill_after_the_page_got_its_200_loses_no_answer(tmp_path, trial):
    """With the web channel, every norm answer the page got a 200 for is in the KB after a
    SIGKILL at a random instant, even one sent as the robot was killed."""
    pytest.importorskip("cv2")
    httpx = pytest.importorskip("httpx")
    from run_helpers import WebRun, tour, wait_for

    rng = random.Random(trial)
    state = tmp_path / "s"
    run = WebRun("--robot", "sim", "--images", str(tour(tmp_path / "tour")), "--state", str(state),
                 "--clip", "2", "--policy", "random")
    acknowledged: list[tuple[str, str, bool]] = []
    norm_answers = 0
    seen: set[str] = set()
    kill_at = (2, 3, 4)[trial]  # the answer sent as it is killed: mid-place, the place's last, the next place's first
    try:
        while True:
            def open_one():
                q = httpx.get(run.base + "/api/state").json()["question"]
                return q if q and q["open"] and q["id"] not in seen else None
            q = wait_for(open_one, 60, "a question on the page")
            seen.add(q["id"])
            about = q.get("about") or {}
            if about.get("type") == "scene":
                reply = "kitchen" if about.get("step") == "name" else "yes"
            else:
                reply = rng.choice(["yes", "no"])
            if about.get("type") == "norm" and norm_answers + 1 >= kill_at:
                # the last answer: sent, and the robot killed at a random instant while it is taken
                sent: list[httpx.Response] = []

                def send(qid=q["id"], reply=reply):
                    try:
                        sent.append(httpx.post(run.base + "/api/answer", json={"id": qid, "reply": reply}, timeout=30))
                    except httpx.HTTPError:
                        pass  # killed before it answered: the page was told nothing
                post = threading.Thread(target=send)
                post.start()
                time.sleep(rng.uniform(0.0, 0.05))
                run.proc.send_signal(signal.SIGKILL)
                run.proc.wait(timeout=30)
                post.join(30)
                if sent and sent[0].status_code == 200:
                    acknowledged.append((about["action"], about["operator"], reply == "yes"))
                break
            r = httpx.post(run.base + "/api/answer", json={"id": q["id"], "reply": reply}, timeout=30)
            assert r.status_code == 200 and r.json()["recorded"] is True, r.text
            if about.get("type") == "norm":
                norm_answers += 1
                acknowledged.append((about["action"], about["operator"], reply == "yes"))
    finally:
        run.stop()
    assert acknowledged
    kb = NormKB.load(state / "kb.yaml")
    recorded = [(ev.action, ev.operator, ev.answer) for ev in kb.read.evidence if ev.answer is not None]
    for item in acknowledged:  # every answer the page was told is taken is in the KB
        assert item in recorded, (item, recorded)
    assert len(recorded) <= norm_answers + 1 and kb.verify() == []


def test_a_save_takes_in_what_another_process_appended_meanwhile(tmp_path):
    path = tmp_path / "kb.yaml"
    NormKB("adaptive").save(path)
    session = NormKB.load(path)
    session.write_ahead(path)
    other = NormKB.load(path)  # e.g. `normbot kb answer` beside a live session
    session.add_answer("kitchen", "talkLoudly", "P", False, evidence_id="taken")  # fsynced, acknowledged
    other.add_answer("kitchen", "walk", "P", True, evidence_id="mine")
    assert other.save(path) == 1  # the session's answer came in
    assert {ev.id for ev in NormKB.load(path).read.evidence} == {"taken", "mine"}
    session.add_answer("kitchen", "watch", "P", True, evidence_id="next")  # the session reads "mine" first
    assert {ev.id for ev in session.read.evidence} == {"taken", "mine", "next"}
    assert {ev.id for ev in NormKB.load(path).read.evidence} == {"taken", "mine", "next"}


def test_the_next_record_after_a_torn_one_starts_on_its_own_line(tmp_path):
    path = torn_log(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = NormKB.load(path)
    again.write_ahead(path)
    again.add_answer("kitchen", "watch", "P", False, evidence_id="e3")  # the session goes on
    assert log_ids(again) == ["e1", "e3"]  # loads cleanly: no warning, no error
    assert {ev.id for ev in NormKB.load(path).read.evidence} == {"e1", "e3"}


# -- found by the kill-point fuzzer of round 46 (a chain of `normbot run`s, each SIGKILLed at a
# random moment, checked and resumed) and its review of the fsync order --------------------------

#: `normbot run` killed (SIGKILL) when the place named by argv[1] is about to be saved as learned:
#: its name was confirmed and acknowledged (the page had its 200), the place not yet saved.
KILL_BEFORE_LEARNED = (
    "import os, signal, sys\n"
    "from agent.loop import Agent\n"
    "save = Agent._save\n"
    "def _save(self, step):\n"
    "    if step == 'learned' and self._current == sys.argv[1]:\n"
    "        os.kill(os.getpid(), signal.SIGKILL)\n"
    "    save(self, step)\n"
    "Agent._save = _save\n"
    "from agent.cli import main\n"
    "sys.exit(main(sys.argv[2:]))\n")


def test_a_no_to_a_doubt_taken_before_a_crash_keeps_the_person_known_to_slip(tmp_path):
    """The person named the office "kitchen", said "no" to the robot's doubt ("This does not look
    like the kitchen I know. Is it really the kitchen?"), named it office and confirmed it; the
    robot was killed before the place was saved. The resumed session took the confirmed name
    from the transcript, asking nothing (right), but its record of the person lost the label
    taken back: the robot was no longer wary of them (perception.corrections.LabelRecord)."""
    pytest.importorskip("cv2")
    tour = tmp_path / "tour"
    photos(tour / "a_kitchen", 1)
    photos(tour / "b_office", 2)
    state = tmp_path / "s"
    args = ["run", *EXTRACTOR, "--robot", "sim", "--images", str(tour), "--state", str(state), "--clip", "2",
            "--policy", "random"]
    killed = subprocess.run([sys.executable, "-c", KILL_BEFORE_LEARNED, "02-b_office", *args], cwd=ROOT,
                            input="kitchen\nyes\nyes\nyes\nyes\nkitchen\nyes\nno\noffice\nyes\n",
                            capture_output=True, text=True, timeout=300)
    assert killed.returncode == -signal.SIGKILL, killed.stdout + killed.stderr
    assert "Is it really the kitchen?" in killed.stdout and "So this is an office, right?" in killed.stdout
    assert "label_record" not in (state / "session.json").read_text()  # killed before it was saved
    again = subprocess.run([sys.executable, "-m", "agent.cli", *args], cwd=ROOT, input="yes\nyes\nyes\n",
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "called?" not in again.stdout and "Is it really" not in again.stdout  # nothing asked again
    import json

    saved = json.loads((state / "session.json").read_text())
    assert saved["done"] == ["01-a_kitchen", "02-b_office"]
    assert saved["label_record"]["taken_back"] == 1


def test_a_naming_given_up_on_is_asked_afresh_not_replayed(tmp_path):
    """Three read-backs answered "no": the robot gives up the place's naming and the session
    ends. Every later run replayed those answers from the transcript (dialogue.Replaying, meant
    for a naming a crash cut short) and gave up again at once: the place could never be named."""
    pytest.importorskip("cv2")
    tour = tmp_path / "tour"
    photos(tour / "a_kitchen", 1)
    state = tmp_path / "s"
    args = ["run", *EXTRACTOR, "--robot", "sim", "--images", str(tour), "--state", str(state), "--clip", "2",
            "--policy", "random"]
    first = subprocess.run([sys.executable, "-m", "agent.cli", *args], cwd=ROOT,
                           input="kitchen\nno\nkitchen\nno\nkitchen\nno\n", capture_output=True, text=True, timeout=300)
    assert "not confirmed after 3 rounds" in first.stderr, first.stdout + first.stderr
    second = subprocess.run([sys.executable, "-m", "agent.cli", *args], cwd=ROOT,
                            input="pantry\nyes\nyes\nyes\nyes\n", capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert "not confirmed" not in second.stderr
    assert "What is it called?" in second.stdout and "So this is a pantry, right?" in second.stdout
    assert "pantry" in NormKB.load(state / "kb.yaml").read.contexts


def _fsyncs(monkeypatch) -> list[str]:
    """Record each fsync as 'dir' or 'file', and each os.replace as 'replace', in order."""
    import stat

    calls: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        calls.append("dir" if stat.S_ISDIR(os.fstat(fd).st_mode) else "file")
        real_fsync(fd)

    def replace(a, b):
        calls.append("replace")
        real_replace(a, b)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    return calls


def test_an_atomic_write_syncs_its_folder_after_the_rename(tmp_path, monkeypatch):
    """A power cut after `atomic_write` returned brought the old file back: its rename was never
    synced (session.json's progress, a place's prior, the snapshot before old logs are removed)."""
    from normbot.fileio import atomic_write

    calls = _fsyncs(monkeypatch)
    with atomic_write(tmp_path / "session.json") as fh:
        fh.write("{}")
    assert calls == ["file", "replace", "dir"]


def test_a_new_transcript_s_first_sync_syncs_its_folder(tmp_path, monkeypatch):
    """The transcript is fsynced when a place's name is given (the page then gets its 200); a new
    transcript's name was not, so a power cut could take the whole file."""
    from dialogue.transcript import Transcript

    calls = _fsyncs(monkeypatch)
    with Transcript(tmp_path / "transcript.jsonl") as t:
        t.human("kitchen")
        assert t.sync()
        t.human("yes")
        assert t.sync()
    assert calls == ["file", "dir", "file"]  # the folder once: the file's name is on disk from then on


def test_a_record_written_in_part_is_not_taken(tmp_path, monkeypatch):
    """A full disk makes os.write write part of a record and return its count, no error: the
    answer was acknowledged, its record torn (and skipped on load as 'never acknowledged')."""
    path = tmp_path / "kb.yaml"
    kb = NormKB()
    kb.write_ahead(path)
    kb.add_answer("kitchen", "walk", "P", True, evidence_id="e1")
    real_write = os.write
    monkeypatch.setattr(os, "write", lambda fd, data: real_write(fd, data[:7]) if b"e2|" in data else real_write(fd, data))
    with pytest.raises(KnowledgeBaseError, match="nothing was taken"):
        kb.add_answer("kitchen", "watch", "P", False, evidence_id="e2")
    monkeypatch.undo()
    assert log_ids(kb) == ["e1"] and len(kb) == 1  # the part written was cut off again
    kb.add_answer("kitchen", "watch", "P", False, evidence_id="e3")
    assert {ev.id for ev in NormKB.load(path).read.evidence} == {"e1", "e3"}


def test_a_new_state_folder_and_the_web_token_are_synced_into_their_folders(tmp_path, monkeypatch):
    """Review (round 46): a new state folder's entry in its parent and the web page's token (the
    address a phone was given) were renamed or made without their folder fsynced."""
    from agent.state import StateDir

    calls = _fsyncs(monkeypatch)
    with StateDir(tmp_path / "new", lock=False) as state:
        assert calls[:1] == ["dir"]  # the parent, before anything is written in the new folder
        del calls[:]
        token = state.web_token()
        assert calls == ["file", "replace", "dir"]
        del calls[:]
        assert state.web_token() == token and calls == []  # read back: nothing written
