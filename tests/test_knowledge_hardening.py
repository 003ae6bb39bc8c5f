"""Knowledge-base hardening (issue 10): a KB changed on disk is never overwritten (item 4),
merging a KB with itself changes nothing (6), `kb show` shows inherited norms (9), `kb answer`
writes one spelling per context and refuses invisible characters (10) and inconsistent KBs (11),
and a killed save's temporary files are cleaned up (14)."""

from __future__ import annotations

import pytest

from agent.cli import main
from kb_files import saved
from knowledge import KnowledgeBaseError, NormKB
from knowledge.operations import merge


def test_a_kb_changed_on_disk_that_cannot_be_merged_is_not_overwritten(tmp_path):
    path = tmp_path / "kb.yaml"
    kb = NormKB()
    kb.add_context("reading_room", is_a="library")
    kb.save(path)
    other = NormKB.load(path)
    other.vocabulary.parents.clear()
    other.add_context("reading_room", is_a="office")  # the other writer's hierarchy differs
    other.disk.clear()
    other.save(path)
    before = path.read_bytes()
    kb.add_answer("library", "walk", "P", True)
    with pytest.raises(KnowledgeBaseError, match="changed on disk since it was loaded, and cannot be merged"):
        kb.save(path)
    assert path.read_bytes() == before


# -- 6. merging a KB with itself changes nothing ----------------------------------------------------
def test_merging_a_kb_with_itself_changes_nothing_even_with_a_norm_pack(tmp_path):
    kb = NormKB()
    kb.add_answer("library", "walk", "P", True, time="2026-03-01T00:00:00+00:00")
    kb.add_answer("library", "walk", "P", False, time="2026-03-02T00:00:00+00:00")
    pack = tmp_path / "pack.yaml"
    pack.write_text("schema_version: 1\nkind: normbot-norm-pack\nname: house\nnorms:\n"
                    "- {context: library, action: walk, operator: P, interval: [0.6, 1.0]}\n"
                    "- {context: library, action: talkLoudly, operator: F, value: true}\n")
    kb.load_pack(pack)  # dated 1970, loaded after the answers
    a = tmp_path / "a.yaml"
    kb.save(a)
    merged = merge(kb, kb)
    for op in ("P", "O", "F"):
        assert merged.read.table(op) == kb.read.table(op)
    assert [e.id for e in merged.read.evidence] == [e.id for e in kb.read.evidence]
    out = tmp_path / "b.yaml"
    assert main(["kb", "merge", str(a), str(a), "-o", str(out)]) == 0
    assert NormKB.load(out).read.table() == kb.read.table()
    assert saved(out) == saved(a)  # the same snapshot and the same log, record for record


# -- 9. kb show shows inherited norms, marked -------------------------------------------------------
def test_kb_show_marks_the_norms_a_context_inherits(tmp_path, capsys):
    kb = tmp_path / "kb.yaml"
    assert main(["kb", "answer", str(kb), "library", "talkLoudly", "no"]) == 0
    assert main(["kb", "answer", str(kb), "reading_room", "walk", "yes", "--is-a", "library"]) == 0
    capsys.readouterr()
    assert main(["kb", "show", str(kb)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2].split() == ["talkLoudly", "[0,0]", "[0,0.2]*"]  # was "-"; 0.2: discounted by 0.8
    assert any(line.startswith("* inherited through is_a") for line in lines)  # the legend
    assert main(["kb", "show", str(kb), "--markdown"]) == 0
    assert "| talkLoudly | [0,0] | [0,0.2]\\* |" in capsys.readouterr().out


# -- 10, 11. kb answer: one spelling per context, no invisible characters, no appending to a bad KB -
def test_kb_answer_normalises_labels_and_refuses_invisible_or_huge_ones(tmp_path, capsys):
    kb = tmp_path / "kb.yaml"
    assert main(["kb", "answer", str(kb), "Dining Room", "walk", "yes"]) == 0
    assert main(["kb", "answer", str(kb), "dining_rooms", "walk", "no"]) == 0
    assert NormKB.load(kb).read.contexts == ["dining_room"]
    capsys.readouterr()
    for label in ["dining\nroom", "dining\troom", "dining\u200broom", "\u202edining", "x" * 100_000]:
        assert main(["kb", "answer", str(kb), label, "walk", "yes"]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and ("invisible or control character" in err or "at most 200" in err)
    assert len(NormKB.load(kb)) == 2


def test_kb_answer_refuses_a_kb_that_kb_validate_rejects(tmp_path, capsys):
    kb = tmp_path / "kb.yaml"
    main(["kb", "answer", str(kb), "library", "walk", "no"])
    main(["kb", "answer", str(kb), "library", "walk", "yes"])
    kb.write_text(kb.read_text().replace("library|walk|P|0.0|0.5", "library|walk|P|1.0|1.0"))
    before = kb.read_bytes()
    capsys.readouterr()
    assert main(["kb", "validate", str(kb)]) == 2
    assert main(["kb", "answer", str(kb), "library", "walk", "yes"]) == 2
    assert "evidence gives [0.0, 0.5]" in capsys.readouterr().err
    assert kb.read_bytes() == before



def test_temporary_files_left_by_a_killed_save_are_removed(tmp_path):
    kb = NormKB()
    kb.add_answer("library", "walk", "P", True)
    path = tmp_path / "kb.yaml"
    left = [tmp_path / ".kb.yaml.abcd1234.tmp", tmp_path / ".kb.yaml.zz_9zz_9.tmp"]
    keep = [tmp_path / ".kb.yaml.bak", tmp_path / ".kb.yaml.toolongname.tmp"]
    stale_lock = tmp_path / "kb.yaml.lock"  # a killed writer's: holds no lock, and the save removes it
    for p in left + keep + [stale_lock]:
        p.write_text("half a KB")
    kb.save(path)
    assert not any(p.exists() for p in left) and all(p.exists() for p in keep) and not stale_lock.exists()


def test_two_writers_of_one_kb_file_both_keep_their_answers(tmp_path):
    """Each loaded the file, answered, saved: the second save takes in the first one's answer."""
    path = tmp_path / "kb.yaml"
    NormKB().save(path)
    a, b = NormKB.load(path), NormKB.load(path)
    a.add_answer("library", "talkLoudly", "P", False)
    assert a.save(path) == 0
    b.add_answer("kitchen", "walk", "P", True)
    assert b.save(path) == 1  # one record came in from the other writer
    saved = NormKB.load(path)
    assert {e.context for e in saved.read.evidence} == {"library", "kitchen"} and saved.verify() == []
