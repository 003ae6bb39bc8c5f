"""`normbot kb ...` as a user runs it: real subprocesses, exit codes, one-line errors; the
commands' tables and JSON through `agent.cli.main` in this process (the same parser and code,
without a second of interpreter start-up per command)."""

import contextlib
import io
import json
import subprocess
import sys
from types import SimpleNamespace

import pytest

from agent.cli import main


def normbot(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "agent.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd)


def in_process(*args) -> SimpleNamespace:
    """`normbot ARGS` as `main` runs it: its exit code and what it printed, like `normbot`'s."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as done:  # argparse's --help and usage errors
            code = done.code if isinstance(done.code, int) else 2
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def test_answer_show_validate_merge(tmp_path):
    normbot = in_process
    kb = tmp_path / "kb.yaml"
    assert normbot("kb", "answer", kb, "library", "talkQuietly", "no", "--location", "library-1").returncode == 0
    r = normbot("kb", "answer", kb, "library", "talkQuietly", "yes", "--location", "library-2")
    assert r.returncode == 0 and "[0,0.5]" in r.stdout
    normbot("kb", "answer", kb, "kitchen", "talkLoudly", "yes")
    normbot("kb", "answer", kb, "kitchen", "walk", "unknown")
    shown = normbot("kb", "show", kb)
    assert shown.returncode == 0
    lines = shown.stdout.splitlines()
    assert lines[0].split() == ["action", "library", "kitchen"]
    assert lines[2].split() == ["talkLoudly", "-", "[1,1]"]
    assert lines[3].split() == ["talkQuietly", "[0,0.5]", "-"]
    assert json.loads(normbot("kb", "show", kb, "--json").stdout) == {
        "library": {"talkQuietly": [0.0, 0.5]}, "kitchen": {"talkLoudly": [1.0, 1.0]}}
    assert json.loads(normbot("kb", "show", kb, "--json", "--operator", "F").stdout)["kitchen"] == {
        "talkLoudly": [0.0, 0.0]}
    md = normbot("kb", "show", kb, "--markdown").stdout
    assert md.startswith("| action | library | kitchen |")
    assert "valid" in normbot("kb", "validate", kb).stdout
    other = tmp_path / "other.yaml"
    normbot("kb", "answer", other, "office", "walk", "yes", "--operator", "O")
    out = tmp_path / "merged.yaml"
    assert normbot("kb", "merge", kb, other, "-o", out).returncode == 0
    merged = json.loads(normbot("kb", "show", out, "--json").stdout)
    assert merged["office"] == {"walk": [1.0, 1.0]} and merged["library"] == {"talkQuietly": [0.0, 0.5]}


@pytest.mark.parametrize("args,message", [
    (["kb", "answer", "{kb}", "library", "fly", "yes"], "unknown action 'fly'"),
    (["kb", "show", "{dir}"], "is a directory"),
    (["kb", "show", "{dir}/missing.yaml"], "no such knowledge base file"),
    (["kb", "validate", "{bad}"], "malformed YAML at line"),
    (["kb", "answer", "{dir}/no/such/dir/kb.yaml", "library", "walk", "yes"], "does not exist"),
])
def test_user_errors_are_one_line_and_exit_2(tmp_path, args, message):
    bad = tmp_path / "bad.yaml"
    bad.write_text("schema_version: 1\nevidence: [\n")
    args = [a.format(kb=tmp_path / "kb.yaml", dir=tmp_path, bad=bad) for a in args]
    r = normbot(*args)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_help_for_every_kb_command():
    normbot = in_process
    for cmd in ["answer", "show", "validate", "merge", "pack"]:
        r = normbot("kb", cmd, "--help")
        assert r.returncode == 0 and "usage: normbot kb " + cmd in r.stdout


def test_validate_recomputes_the_norms(tmp_path):
    normbot = in_process
    kb = tmp_path / "kb.yaml"
    normbot("kb", "answer", kb, "library", "walk", "no")
    normbot("kb", "answer", kb, "library", "walk", "yes")
    kb.write_text(kb.read_text().replace("library|walk|P|0.0|0.5", "library|walk|P|1.0|1.0"))
    r = normbot("kb", "validate", kb)
    assert r.returncode == 2 and "stored [1.0, 1.0], evidence gives [0.0, 0.5]" in r.stderr


def test_repair_of_a_deleted_snapshot_asks_for_the_rule_it_had(tmp_path):
    """Found in review: with the snapshot deleted, `kb repair` rebuilt an adaptive KB under paper
    (the default) and every interval changed; only the snapshot names the rule, not the log."""
    from knowledge import NormKB

    kb = tmp_path / "kb.yaml"
    for i, answer in enumerate(["yes", "yes", "no"]):
        assert in_process("kb", "answer", kb, "kitchen", "walk", answer, "--rule", "adaptive", "--id",
                          f"e{i}").returncode == 0
    before = NormKB.load(kb).read.interval("kitchen", "walk")
    kb.unlink()
    r = in_process("kb", "repair", kb)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith("normbot: error:") and "--rule RULE" in r.stderr and "nothing was changed" in r.stderr
    assert not kb.exists() and not list(tmp_path.glob("*.damaged"))  # refused before anything was written
    r = in_process("kb", "repair", kb, "--rule", "adaptive")
    assert r.returncode == 0, r.stderr
    back = NormKB.load(kb)
    assert back.rule.name == "adaptive" and {ev.id for ev in back.read.evidence} == {"e0", "e1", "e2"}
    assert back.read.interval("kitchen", "walk") == before


def test_repair_of_a_snapshot_whose_rule_is_damaged_asks_for_the_rule_it_had(tmp_path):
    """The same with the snapshot damaged where it names the rule: it was rebuilt under paper, the
    report saying only "read back: none (the rule is --rule's, or paper)" (round 46)."""
    from knowledge import NormKB

    kb = tmp_path / "kb.yaml"
    for i, answer in enumerate(["yes", "no"]):
        assert in_process("kb", "answer", kb, "kitchen", "walk", answer, "--rule", "adaptive", "--id",
                          f"e{i}").returncode == 0
    before = NormKB.load(kb).read.interval("kitchen", "walk")
    damaged = kb.read_text().replace("rule: {name: adaptive", "rule: {name: [adaptive", 1)
    kb.write_text(damaged)
    r = in_process("kb", "repair", kb)
    assert r.returncode == 2 and "could not be read back" in r.stderr and "--rule RULE" in r.stderr, r.stderr
    assert kb.read_text() == damaged and not list(tmp_path.glob("*.damaged"))  # nothing was changed
    r = in_process("kb", "repair", kb, "--rule", "adaptive")
    assert r.returncode == 0 and "2 records" in r.stdout, r.stderr
    back = NormKB.load(kb)
    assert back.rule.name == "adaptive" and back.read.interval("kitchen", "walk") == before


def test_validate_counts_in_words(tmp_path):
    """"1 contexts, 1 evidence records" (found in review)."""
    kb = tmp_path / "kb.yaml"
    in_process("kb", "answer", kb, "kitchen", "walk", "yes")
    out = in_process("kb", "validate", kb).stdout
    assert "valid: 1 context, 6 actions, 1 evidence record, 1 norm " in out, out


def test_kb_help_reads_for_a_newcomer():
    top = " ".join(in_process("kb", "--help").stdout.split())
    assert "usage: normbot kb [-h] COMMAND" in top  # not ACTION: that is the robot's action in `kb answer`
    assert "evidence log" in top and "[Bel, Pl]" in top
    validate = " ".join(in_process("kb", "validate", "--help").stdout.split())
    assert "recompute every stored norm" in validate and "Nothing is written" in validate
    repair = " ".join(in_process("kb", "repair", "--help").stdout.split())
    assert "needed when the snapshot is missing" in repair
