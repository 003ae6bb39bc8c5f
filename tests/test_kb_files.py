"""The file operations a person does to a KB, against every `normbot kb` command (issue 27).

A KB is two files, the snapshot `kb.yaml` and its evidence log `kb.yaml.<id>.log`. Whatever a
person does to them (copy, rename, move, back up and restore, merge into an existing output,
truncate, append junk, delete one of them, two writers at once, a kill mid-write), every kb
command either works or says in one line what is wrong and what to do; none prints a
traceback; and no answer that was acknowledged is lost (where the log still holds it:
`kb repair`, which the line names, gets it back).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from agent.cli import main
from knowledge import NormKB
from kb_files import SAFE_LOADER

ROOT = Path(__file__).resolve().parents[1]
IDS = ["e1", "e2", "e3"]


def make_kb(path: Path, ids=IDS) -> NormKB:
    kb = NormKB()
    kb.write_ahead(path)
    for i, eid in enumerate(ids):
        kb.add_answer(["kitchen", "office", "library"][i % 3], "walk", "P", i % 2 == 0, evidence_id=eid)
    kb.save(path)
    return kb


def the_log(path: Path) -> Path:
    return path.with_name(yaml.load(path.read_text(), Loader=SAFE_LOADER)["log"]["file"])


def ids_in(path: Path) -> set[str]:
    return {ev.id for ev in NormKB.load(path).read.evidence}


# -- the file operations: each returns (the KB path to use, the ids that must survive or None) --------
def op_copy(tmp: Path):  # cp kb.yaml other.yaml: the snapshot only
    shutil.copy(tmp / "kb.yaml", tmp / "other.yaml")
    return tmp / "other.yaml", set(IDS)


def op_copy_both(tmp: Path):  # cp kb.yaml other.yaml; cp kb.yaml.ID.log other.yaml.ID.log
    log = the_log(tmp / "kb.yaml")
    shutil.copy(tmp / "kb.yaml", tmp / "other.yaml")
    shutil.copy(log, tmp / log.name.replace("kb.yaml", "other.yaml"))
    return tmp / "other.yaml", set(IDS)


def op_rename(tmp: Path):  # mv kb.yaml other.yaml: the snapshot only
    os.rename(tmp / "kb.yaml", tmp / "other.yaml")
    return tmp / "other.yaml", set(IDS)


def op_rename_log_only(tmp: Path):  # mv kb.yaml.ID.log notes.ID.log
    log = the_log(tmp / "kb.yaml")
    os.rename(log, tmp / log.name.replace("kb.yaml", "notes"))
    return tmp / "kb.yaml", set(IDS)


def op_move(tmp: Path):  # mv kb.yaml kb.yaml.*.log elsewhere/
    (tmp / "elsewhere").mkdir()
    for p in [tmp / "kb.yaml", the_log(tmp / "kb.yaml")]:
        shutil.move(p, tmp / "elsewhere" / p.name)
    return tmp / "elsewhere" / "kb.yaml", set(IDS)


def op_move_snapshot_only(tmp: Path):  # mv kb.yaml elsewhere/: the log left behind (a clear line)
    (tmp / "elsewhere").mkdir()
    shutil.move(tmp / "kb.yaml", tmp / "elsewhere" / "kb.yaml")
    return tmp / "elsewhere" / "kb.yaml", None


def op_backup_restore(tmp: Path):  # cp kb.yaml* backup/; everything lost; cp backup/* .
    (tmp / "backup").mkdir()
    files = [tmp / "kb.yaml", the_log(tmp / "kb.yaml")]
    for p in files:
        shutil.copy2(p, tmp / "backup" / p.name)
        p.unlink()
    for p in files:
        shutil.copy2(tmp / "backup" / p.name, p)
    return tmp / "kb.yaml", set(IDS)


def op_restore_old_snapshot(tmp: Path):  # the snapshot from yesterday's backup, today's log
    old = (tmp / "kb.yaml").read_bytes()
    kb = NormKB.load(tmp / "kb.yaml")
    kb.write_ahead(tmp / "kb.yaml")
    kb.add_answer("hall", "walk", "P", True, evidence_id="e4")  # acknowledged: in the log
    kb.save(tmp / "kb.yaml")
    (tmp / "kb.yaml").write_bytes(old)
    return tmp / "kb.yaml", set(IDS) | {"e4"}


def op_merge_into_existing(tmp: Path):  # kb merge a.yaml b.yaml -o kb.yaml (kb.yaml exists)
    make_kb(tmp / "a.yaml", ["a1"])
    make_kb(tmp / "b.yaml", ["b1", "b2"])
    assert main(["kb", "merge", str(tmp / "a.yaml"), str(tmp / "b.yaml"), "-o", str(tmp / "kb.yaml")]) == 0
    return tmp / "kb.yaml", set(IDS) | {"a1", "b1", "b2"}


def op_truncate_snapshot(tmp: Path):
    p = tmp / "kb.yaml"
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    return p, set(IDS)


def op_truncate_log(tmp: Path):  # the last record cut in half: it is gone, the others must stay
    log = the_log(tmp / "kb.yaml")
    log.write_bytes(log.read_bytes()[:-20])
    return tmp / "kb.yaml", {"e1", "e2"}


def op_append_junk(tmp: Path):  # head -c 300 /dev/urandom >> kb.yaml.ID.log
    with open(the_log(tmp / "kb.yaml"), "ab") as fh:
        fh.write(bytes(range(256)) + b"\n\x00junk\xff" * 4)
    return tmp / "kb.yaml", set(IDS)


def op_delete_log(tmp: Path):  # the source of truth gone: a clear line, never a new KB over it
    the_log(tmp / "kb.yaml").unlink()
    return tmp / "kb.yaml", None


def op_delete_snapshot(tmp: Path):
    (tmp / "kb.yaml").unlink()
    return tmp / "kb.yaml", set(IDS)


OPS = [op_copy, op_copy_both, op_rename, op_rename_log_only, op_move, op_move_snapshot_only, op_backup_restore,
       op_restore_old_snapshot, op_merge_into_existing, op_truncate_snapshot, op_truncate_log, op_append_junk,
       op_delete_log, op_delete_snapshot]


def commands(kb: Path, tmp: Path) -> dict[str, list[str]]:
    pack = tmp / "pack.yaml"
    pack.write_text("schema_version: 1\nkind: normbot-norm-pack\nname: house\n"
                    "norms:\n- {context: hall, action: talkLoudly, operator: F, value: true}\n")
    return {"show": ["kb", "show", str(kb)], "validate": ["kb", "validate", str(kb)],
            "answer": ["kb", "answer", str(kb), "garden", "walk", "yes", "--id", "new1"],
            "pack": ["kb", "pack", str(kb), str(pack)],
            "merge": ["kb", "merge", str(kb), str(kb), "-o", str(tmp / "merged.yaml")],
            "repair": ["kb", "repair", str(kb)]}


def repair(kb: Path, capsys) -> int:
    """`kb repair KB`, as its line says: with the rule the KB had (make_kb's, paper) where the repair
    asks for it (a deleted snapshot took the rule with it)."""
    rc = main(["kb", "repair", str(kb)])
    if rc == 2:
        err = capsys.readouterr().err
        check_lines(err)
        assert "--rule RULE" in err, err
        rc = main(["kb", "repair", str(kb), "--rule", "paper"])
    return rc


def check_lines(err: str) -> None:
    """No traceback; every line of stderr is normbot's own, at most one of them an error."""
    assert "Traceback" not in err and "Warning:" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert all(line.startswith("normbot: ") for line in lines), err
    assert sum(line.startswith("normbot: error:") for line in lines) <= 1, err


@pytest.mark.parametrize("command", ["show", "validate", "answer", "pack", "merge", "repair"])
@pytest.mark.parametrize("op", OPS, ids=[f.__name__[3:] for f in OPS])
def test_every_kb_command_after_every_file_operation(tmp_path, capsys, op, command):
    make_kb(tmp_path / "kb.yaml")
    kb, keep = op(tmp_path)
    capsys.readouterr()
    rc = main(commands(kb, tmp_path)[command])
    out, err = capsys.readouterr()
    check_lines(err)
    if rc != 0:
        assert rc == 2 and "normbot: error:" in err, (rc, err)
        if keep is not None:  # the line says what to do: following it gets every answer back
            assert "kb repair" in err, err
    if keep is None:
        assert rc == 2 and ("not beside it" in err or "is missing" in err or "not in" in err), err
        return
    if rc != 0 or command != "repair":
        assert repair(kb, capsys) == 0, capsys.readouterr().err
    check_lines(capsys.readouterr().err)
    have = ids_in(kb)
    assert keep <= have, (keep - have)
    if command == "answer" and rc == 0:
        assert "new1" in have
    assert main(["kb", "validate", str(kb)]) == 0, capsys.readouterr().err
    assert not list(kb.parent.glob("*.lock")), "a lock file was left behind"


def test_a_copy_gets_a_log_of_its_own_and_the_two_kbs_never_share_one(tmp_path, capsys):
    make_kb(tmp_path / "kb.yaml")
    shutil.copy(tmp_path / "kb.yaml", tmp_path / "other.yaml")
    assert main(["kb", "answer", str(tmp_path / "other.yaml"), "garden", "walk", "no", "--id", "o1"]) == 0
    assert main(["kb", "answer", str(tmp_path / "kb.yaml"), "hall", "walk", "yes", "--id", "k1"]) == 0
    assert "has one of its own now" in capsys.readouterr().err
    assert the_log(tmp_path / "other.yaml").name.startswith("other.yaml.")
    assert ids_in(tmp_path / "other.yaml") == set(IDS) | {"o1"}
    assert ids_in(tmp_path / "kb.yaml") == set(IDS) | {"k1"}


def test_merge_into_an_existing_output_keeps_it_and_says_so(tmp_path, capsys):
    """Issue 27 item 1: a, b merged into an existing c lost c's answer and its log."""
    for name, ctx, act, ans in (("a", "kitchen", "walk", "yes"), ("b", "office", "walk", "no"),
                                ("c", "library", "talkLoudly", "no")):
        assert main(["kb", "answer", str(tmp_path / f"{name}.yaml"), ctx, act, ans, "--id", name]) == 0
    capsys.readouterr()
    assert main(["kb", "merge", str(tmp_path / "a.yaml"), str(tmp_path / "b.yaml"), "-o", str(tmp_path / "c.yaml")]) == 0
    assert "existed, so A and B were merged into it" in capsys.readouterr().out
    assert ids_in(tmp_path / "c.yaml") == {"a", "b", "c"}
    assert len(list(tmp_path.glob("c.yaml.*.log"))) == 1


def test_a_damaged_log_tail_fails_validate_and_is_kept_aside_not_dropped(tmp_path, capsys):
    """Issue 27 item 4: junk appended to the log passed validate and the next write dropped it."""
    path = tmp_path / "kb.yaml"
    make_kb(path)
    log = the_log(path)
    junk = b"\x93\x00random bytes\nmore|of|them\n" + b"e9|garden|walk|P|yes|human|-|2026-01-01T00:00:00+00:00|-\n"
    with open(log, "ab") as fh:
        fh.write(junk)
    assert main(["kb", "validate", str(path)]) == 2
    err = capsys.readouterr().err
    check_lines(err)
    assert "not evidence records" in err and "kb repair" in err
    assert main(["kb", "answer", str(path), "hall", "walk", "yes", "--id", "n1"]) == 0  # a write keeps it aside
    err = capsys.readouterr().err
    assert "kept aside" in err and "whole records among them were taken" in err
    assert (log.with_name(log.name + ".damaged")).read_bytes() == junk  # every byte kept
    assert ids_in(path) == set(IDS) | {"e9", "n1"}  # the whole record among the junk was taken
    assert main(["kb", "validate", str(path)]) == 0


def test_repair_rebuilds_a_damaged_snapshot_from_its_log_and_keeps_the_damaged_file(tmp_path, capsys):
    """Issue 27 item 3."""
    path = tmp_path / "kb.yaml"
    kb = NormKB("adaptive")
    kb.add_context("reading_room", is_a="library")
    kb.write_ahead(path)
    for eid in IDS:
        kb.add_answer("reading_room", "talkLoudly", "P", False, evidence_id=eid)
    kb.save(path)
    whole = path.read_bytes()
    damaged = whole[:whole.rindex(b"# sha256 ")][:-40]  # the last 40 bytes before the seal (and the seal) lost
    path.write_bytes(damaged)
    assert main(["kb", "show", str(path)]) == 2
    assert "kb repair" in capsys.readouterr().err
    assert main(["kb", "repair", str(path)]) == 0
    out = capsys.readouterr().out
    assert "rebuilt from its evidence log" in out and "kb.yaml.damaged" in out
    assert (tmp_path / "kb.yaml.damaged").read_bytes() == damaged
    back = NormKB.load(path)
    assert back.rule.name == "adaptive" and back.read.parent("reading_room") == "library"  # read back from the head
    assert {ev.id for ev in back.read.evidence} == set(IDS)
    assert back.read.interval("reading_room", "talkLoudly") == kb.read.interval("reading_room", "talkLoudly")


def test_a_failed_command_leaves_no_lock_file_and_no_kb(tmp_path, capsys):
    """Issue 27 item 5: `kb answer new.yaml x fly yes` left new.yaml.lock."""
    assert main(["kb", "answer", str(tmp_path / "new.yaml"), "x", "fly", "yes"]) == 2
    assert "unknown action 'fly'" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []
    assert main(["kb", "answer", str(tmp_path / "new.yaml"), "x", "talkloudly", "yes"]) == 2
    assert "did you mean talkLoudly?" in capsys.readouterr().err


def test_a_retried_answer_with_its_id_counts_once(tmp_path, capsys):
    """Issue 27 item 10: a `kb answer` killed after writing but before printing, run again."""
    path = tmp_path / "kb.yaml"
    args = ["kb", "answer", str(path), "kitchen", "walk", "no", "--id", "r1"]
    assert main(args) == 0 and "evidence r1" in capsys.readouterr().out
    assert main(args) == 0 and "already recorded" in capsys.readouterr().out
    assert NormKB.load(path).read.votes("kitchen", "walk") == (0, 1)
    assert main(args[:5] + ["yes", "--id", "r1"]) == 2
    assert "already holds another answer" in capsys.readouterr().err


# -- processes: two writers, and kills mid-write ----------------------------------------------------
WRITER = """
import os, signal, sys
from agent.cli import main
# between two commands; inside one, main's own. os._exit, not sys.exit: the signal may come while
# a weakref callback runs (a KB collected after its command), where a SystemExit is only printed
# ("Exception ignored in ...") and lost; between two commands nothing is left to finish
signal.signal(signal.SIGTERM, lambda *a: os._exit(143))
kb, tag, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
for i in range(n):
    eid = f"{tag}{i}"
    rc = main(["kb", "answer", kb, "kitchen", "walk", "yes", "--id", eid])
    if rc == 0:
        print("ACK", eid, flush=True)
    elif rc == 143:
        sys.exit(rc)
"""


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def _writer(path: Path, tag: str, n: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", WRITER, str(path), tag, str(n)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=_env())


def _acked(out: str) -> set[str]:
    return {line.split()[1] for line in out.splitlines() if line.startswith("ACK ")}


def test_two_writers_lose_nothing(tmp_path):
    path = tmp_path / "kb.yaml"
    make_kb(path)
    a, b = _writer(path, "a", 8), _writer(path, "b", 8)
    (out_a, err_a), (out_b, err_b) = a.communicate(timeout=120), b.communicate(timeout=120)
    check_lines(err_a + err_b)
    assert _acked(out_a) | _acked(out_b) == {f"{t}{i}" for t in "ab" for i in range(8)}
    assert ids_in(path) == set(IDS) | _acked(out_a) | _acked(out_b)
    assert not list(tmp_path.glob("*.lock"))


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_writer_killed_mid_write_loses_no_acknowledged_answer(tmp_path, sig):
    path = tmp_path / "kb.yaml"
    make_kb(path)
    w = _writer(path, "k", 400)
    assert w.stdout is not None
    first = w.stdout.readline()  # one acknowledged: then kill it while it writes the next ones
    time.sleep(0.05 + (hash(str(tmp_path)) % 100) / 1000)
    w.send_signal(sig)
    rest, err = w.communicate(timeout=60)
    acked = _acked(first + rest)
    assert acked
    if sig == signal.SIGTERM:
        check_lines(err)
        assert w.returncode == 143, err
    rc = main(["kb", "validate", str(path)])
    if rc != 0:  # a record torn by SIGKILL: never acknowledged; the repair keeps it aside
        assert main(["kb", "repair", str(path)]) == 0
    assert set(IDS) | acked <= ids_in(path)
    assert main(["kb", "validate", str(path)]) == 0
    assert not list(tmp_path.glob("*.lock")) or sig == signal.SIGKILL


def _as_an_older_build_saved_it(path: Path, old_norm: str, new_norm: str, version: int) -> None:
    """Rewrite `path` as a build of intervals version `version` would have saved it: one stored
    norm line as that build computed it, the version line, and a valid seal over it all."""
    import hashlib

    from knowledge.snapshot import INTERVALS_LINE, SEAL

    text = path.read_text()
    body = text[: text.index(INTERVALS_LINE)]
    assert old_norm in body
    body = body.replace(old_norm, new_norm, 1) + f"# normbot intervals {version}\n"
    path.write_text(f"{body}{SEAL}{hashlib.sha256(body.encode('utf-8')).hexdigest()}\n")


def test_a_kb_saved_by_a_build_whose_arithmetic_differed_is_computed_again_not_refused(tmp_path):
    """Found in review (round 46): after an arithmetic change (reliability.INTERVALS) every KB saved
    before it was refused by every command ("stored [0.75, 1], its counts give [0.54, 1] ... kb
    repair"). Its counts are the truth and its norms only what the older build made of them."""
    from knowledge import NormKB
    from knowledge.snapshot import sealed_version

    import knowledge.reliability as rel

    kb_path = tmp_path / "kb.yaml"
    kb = NormKB("adaptive")
    kb.add_answer("library", "beQuiet", "O", True)
    kb.add_answer("office", "walk", "P", True)
    kb.save(kb_path)
    now = NormKB.load(kb_path).read.interval("library", "beQuiet", "O")
    line = next(ln for ln in kb_path.read_text().splitlines() if ln.strip().startswith("library|beQuiet|O|"))
    older = line.rsplit("|", 2)[0] + "|0.7462144831652384|1.0"
    _as_an_older_build_saved_it(kb_path, line, older, rel.INTERVALS - 1)
    assert sealed_version(kb_path.read_text()) == rel.INTERVALS - 1
    r = subprocess.run([sys.executable, "-m", "agent.cli", "kb", "show", str(kb_path)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "norm arithmetic was version" in r.stderr and "1 norm computed again" in r.stderr
    assert NormKB.load(kb_path).read.interval("library", "beQuiet", "O") == now
    r = subprocess.run([sys.executable, "-m", "agent.cli", "kb", "answer", str(kb_path), "office", "listen", "yes"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and sealed_version(kb_path.read_text()) == rel.INTERVALS, r.stderr  # written anew
    # the same edit with no valid seal (by hand) is still damage, named as such
    text = kb_path.read_text()
    line = next(ln for ln in text.splitlines() if ln.strip().startswith("library|beQuiet|O|"))
    kb_path.write_text(text.replace(line, line.rsplit("|", 2)[0] + "|0.7462144831652384|1.0", 1))
    r = subprocess.run([sys.executable, "-m", "agent.cli", "kb", "show", str(kb_path)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "kb repair" in r.stderr
