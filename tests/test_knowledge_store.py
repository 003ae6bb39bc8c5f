"""YAML persistence: round trips, validation errors, atomicity, locking."""

import contextlib
import os
import shutil
import subprocess
import threading

import pytest
import yaml

from kb_files import log_lines, saved
from knowledge import KnowledgeBaseError, NormKB, SchemaVersionError
from knowledge.operations import with_rule


def sample_kb():
    kb = NormKB()
    kb.add_context("reading_room", is_a="library")
    kb.add_answer("library", "talkQuietly", "P", False, location="library-1", time="2026-01-01T00:00:00+00:00",
                  evidence_id="e1")
    kb.add_answer("library", "talkQuietly", "P", True, location="library-2", time="2026-01-02T00:00:00+00:00",
                  evidence_id="e2")
    kb.add_answer("library", "beQuiet", "O", None, location="library-2", evidence_id="e3")
    kb.add_answer("kitchen", "walk", "F", False, source="cook", reliability=0.9, evidence_id="e4")
    return kb


def test_save_load_save_is_byte_identical(tmp_path):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    kb = sample_kb()
    kb.save(a)
    first = a.read_bytes()
    again = NormKB.load(a)
    again.save(a)
    assert a.read_bytes() == first  # nothing new: the same snapshot, the log untouched
    again.save(b)
    assert saved(a) == saved(b)  # a copy: the same snapshot but for its log's name, the same log
    assert again.read.table() == kb.read.table() and again.read.parent("reading_room") == "library"
    assert [e.id for e in again.read.evidence] == ["e1", "e2", "e3", "e4"]
    data = yaml.safe_load(a.read_text())
    assert data["schema_version"] == 3 and "library|talkQuietly|P|0.0|0.5" in data["norms"].splitlines()
    assert data["log"] == {"file": data["log"]["file"], "records": 4, "bytes": len(saved(a)[1])}
    assert log_lines(a)[0].startswith("e1|library|talkQuietly|P|no|human|library-1|2026-01-01")


@pytest.mark.parametrize("rule", ["adaptive", "dempster", "paper"])
def test_a_save_writes_what_a_first_save_of_the_same_kb_writes(tmp_path, rule):
    """A save renders only the lines whose value changed since the last (snapshot_view.Lines): place
    after place, with full and incremental refits, a new person, packs, a merge and a forgotten
    place, each snapshot is the very text a first save of the KB as it is writes."""
    import random

    from knowledge import PEPPER_ACTIONS, snapshot
    from knowledge.operations import merge

    rng = random.Random(3)
    kb, path = NormKB(rule), tmp_path / "kb.yaml"
    contexts = [f"room {i}" for i in range(12)] + ["hall|way", "café"]

    def check() -> None:
        kb.save(path)
        snapshot._LINES.pop(kb.read.view, None)  # what a first save of this KB renders
        assert path.read_text() == snapshot.seal(snapshot.dumps(snapshot.kb_to_dict(kb.read)))

    for place in range(30):
        c = rng.choice(contexts)
        who = "cat" if place >= 20 else rng.choice(("ann", "bob"))
        for a in rng.sample(PEPPER_ACTIONS, 3):
            kb.add_answer(c, a, rng.choice("PPFO"), rng.random() < 0.7, source=who,
                          reliability=rng.choice((None,) * 4 + (0.9,)), location=f"{c}-{place}")
        kb.refit()
        kb.save(path)  # the cache filled: the next save reuses most lines
        if place % 3 == 0:
            check()
    other = NormKB(rule)
    other.add_answer("room 1", "walk", "P", False, source="dan", location="room 1-99")
    kb = merge(kb, other)
    kb.save(path)
    kb.add_answer("room 2", "walk", "O", True, source="dan", location="room 2-100")
    kb.refit()
    check()
    from knowledge.ds import Interval
    from knowledge.rows import Evidence

    kb.add_evidence(Evidence("pack-1", "room 3", "listen", "P", None, "pack", None, "2026-01-01T00:00:00+00:00", None,
                             Interval(0.8, 1.0)))
    kb.refit()
    check()
    kb.corrections.forget_place("room 2-100")  # its answers leave the counts
    kb.refit()
    check()
    kb.corrections.rename_context("room 4", "study")
    kb.refit()
    check()
    kb.save(path)
    kb = NormKB.load(path)  # as saved: the next save copies the lines read
    for a in PEPPER_ACTIONS[:3]:
        kb.add_answer("study", a, "P", True, source="ann", location="study-200")
    kb.refit()
    check()
    kb.save(path)
    text = path.read_text()
    edited = text.replace("|1\n", "|01\n", 1)  # a count of 1 written otherwise: the seal no longer holds
    assert edited != text
    path.write_text(edited)
    kb = NormKB.load(path)
    kb.add_answer("study", "walk", "O", False, source="ann", location="study-201")
    kb.refit()
    check()  # a file edited since its save: every line rendered afresh ("1"), none copied
    assert "|01\n" not in path.read_text()
    key, iv = next((k, v) for k, v in kb.view.norms.items() if v[0] == 0.0)
    kb.view.norms[key] = type(iv).trusted(-0.0, iv[1])  # equal to the line's value, but written apart
    check()
    assert "|-0.0|" in path.read_text()


def test_evidence_kept_so_rules_can_be_swapped(tmp_path):
    sample_kb().save(tmp_path / "kb.yaml")
    d = with_rule(NormKB.load(tmp_path / "kb.yaml"), "dempster")
    assert d.read.interval("library", "talkQuietly").isclose((0.8 * 0.2 / 0.36, 1 - 0.8 * 0.2 / 0.36))


def corrupt(tmp_path, mutate):
    """The sample KB saved, its snapshot's data changed by `mutate` (norms as lists of fields)."""
    path = tmp_path / "kb.yaml"
    sample_kb().save(path)
    data = yaml.safe_load(path.read_text())
    data["norms"] = [line.split("|") for line in data["norms"].splitlines()]
    mutate(data)
    data["norms"] = "".join("|".join(row) + "\n" for row in data["norms"])
    path.write_text(yaml.safe_dump(data))
    return path


def corrupt_log(tmp_path, mutate):
    """The sample KB saved, its evidence log's rows (lists of fields) changed by `mutate`."""
    path = tmp_path / "kb.yaml"
    sample_kb().save(path)
    log = path.with_name(yaml.safe_load(path.read_text())["log"]["file"])
    rows = [line.split("|") for line in log.read_text().splitlines()]
    mutate(rows)
    log.write_text("".join("|".join(row) + "\n" for row in rows))
    return path, log


def set_field(block, row, col, value):
    return lambda d: d[block][row].__setitem__(col, value)


def set_row(row, col, value):
    return lambda rows: rows[row].__setitem__(col, value)


@pytest.mark.parametrize("mutate,message", [
    (lambda d: d.update(schema_version=99), "schema_version is 99"),
    (set_field("norms", 0, 3, "0.7"), r"norms line 1.*bel <= pl"),
    (set_field("norms", 0, 4, "1.2"), r"norms line 1 field 'pl'.*\[0, 1\]"),
    (set_field("norms", 0, 4, "nan"), r"norms line 1 field 'pl'.*finite"),
    (set_field("norms", 0, 2, "F"), r"norms line 1 field 'operator'"),
    (set_field("norms", 0, 0, "attic"), r"norms line 1 field 'context'.*'attic' is not in the contexts"),
    (set_field("norms", 0, 1, "fly"), r"norms line 1 field 'action'.*unknown action 'fly'"),
    (lambda d: d["norms"][0].pop(), r"norms line 1: expected 5 '\|'-separated fields"),
    (lambda d: (d.update(answers="library|walk|P|maybe|human|-|1\n"), d["counts"].update(answers=1)),
     r"answers line 1: expected .*yes or no"),
    (lambda d: d["log"].update(records=-1), r"log: expected"),
    (lambda d: d["log"].update(file="../elsewhere.log"), r"log: expected"),
    (lambda d: d.update(estimates={"permitted_rate": 2}), r"estimates"),
    (lambda d: d["rule"].update(name="vote"), "unknown combination rule 'vote'"),
    (lambda d: d.update(contexts="library"), "contexts: expected a list"),
])
def test_validation_errors_name_file_entry_and_field(tmp_path, mutate, message):
    path = corrupt(tmp_path, mutate)
    before = path.read_bytes()
    with pytest.raises(KnowledgeBaseError, match=message) as info:
        NormKB.load(path)
    assert str(path) in str(info.value)
    assert path.read_bytes() == before  # a failed load never touches the file


@pytest.mark.parametrize("mutate,message", [  # edits that keep each line's length: found record by record
    (set_row(0, 3, "Z"), r"record 1 \(id e1\): unknown deontic operator 'Z'"),
    (set_row(1, 4, "may"), r"record 2 is not an evidence record"),
    (set_row(3, 8, "1.5"), r"record 4 \(id e4\): reliability must be in \[0, 1\]"),
    (set_row(3, 8, "nan"), r"record 4 \(id e4\): reliability must be in \[0, 1\], got nan"),
    (set_row(0, 2, "flyQuietly1"), r"record 1 \(id e1\): unknown action 'flyQuietly1'"),
    (set_row(0, 5, "     "), r"record 1 \(id e1\): evidence source must be a non-empty string"),
    (lambda rows: rows.append(list(rows[0])), r"record 5 \(id e1\): duplicate evidence id"),  # in the tail
    (lambda rows: rows[0].pop(), r"edited or cut short"),  # the snapshot's mark is no longer at a line end
    (lambda rows: rows.pop(), r"edited or cut short"),
])
def test_a_damaged_evidence_log_is_found_by_validate_naming_record_and_field(tmp_path, mutate, message):
    """A load reads only the log's tail (flat start-up); `kb validate` reads it all and names the problem."""
    path, log = corrupt_log(tmp_path, mutate)
    with pytest.raises(KnowledgeBaseError, match=message) as info:
        NormKB.load(path).verify()
    assert str(log) in str(info.value)


def test_a_damaged_record_in_the_logs_tail_is_refused_at_load(tmp_path):
    path = tmp_path / "kb.yaml"
    kb = sample_kb()
    kb.write_ahead(path)
    kb.add_answer("kitchen", "walk", "P", True, evidence_id="e5")
    log = kb.log.file
    log.write_text(log.read_text().replace("e5|kitchen|walk|P", "e5|kitchen|fly|P"))
    with pytest.raises(KnowledgeBaseError, match=r"unknown action 'fly'"):
        NormKB.load(path)


def test_verify_recomputes_norms_from_evidence(tmp_path):
    path = corrupt(tmp_path, set_field("norms", 0, 4, "0.9"))  # library/talkQuietly/P: [0, 0.9]
    kb = NormKB.load(path)
    assert kb.verify() == ["norm library/talkQuietly/P: stored [0.0, 0.9], evidence gives [0.0, 0.5]"]
    assert kb.view.check() == ["norm library/talkQuietly/P: stored [0.0, 0.9], its counts give [0.0, 0.5]"]
    assert sample_kb().verify() == []


def _big_kb(path, contexts):
    kb = NormKB("dempster")
    for i in range(contexts):
        for j, action in enumerate(("walk", "watch", "listen")):
            kb.add_answer(f"room{i}", action, "P", (i + j) % 3 != 0, source=("ann", "bob")[i % 2], evidence_id=f"e{i}-{j}")
    kb.save(path)
    return path


def _norm_lines(text, change):
    """`text` with every line of its norms block passed through `change(fields) -> fields`."""
    out, inside = [], False
    for line in text.splitlines(keepends=True):
        if not line.startswith(" "):
            inside = line.startswith("norms:")
        elif inside:
            fields = line.strip().split("|")
            line = "  " + "|".join(change(fields)) + "\n"
        out.append(line)
    return "".join(out)


def test_a_snapshot_as_saved_is_checked_on_a_sample_and_an_edited_one_on_every_norm(tmp_path, monkeypatch):
    """The seal (knowledge/snapshot.py SEAL): a load of a snapshot that ends with its own seal
    recomputes `SAMPLE` norms, whatever the KB holds (flat in history: 30 and 600 contexts cost
    the same); one edited since, by hand, every norm, and a wrong one is refused; one sealed by a
    build whose intervals differ is refused on the sample."""
    from knowledge import store
    from knowledge.snapshot import SEAL, seal, sealed
    from knowledge.view import NormView

    calls = []
    original = NormView._interval
    monkeypatch.setattr(NormView, "_interval", lambda self, key, *a, **k: calls.append(key) or original(self, key, *a, **k))
    for contexts in (30, 600):
        path = _big_kb(tmp_path / f"kb{contexts}.yaml", contexts)
        text = path.read_text()
        assert text.splitlines()[-1].startswith(SEAL) and sealed(text)
        kb = NormKB.load(path)
        calls.clear()
        store.check_consistent(kb, path)
        assert kb.view.sealed and 0 < len(calls) <= store.SAMPLE  # not 3 x contexts
    body = text[: text.rindex(SEAL)]
    # edited by hand: the seal no longer holds, every norm is recomputed, the wrong one is found
    edited = _norm_lines(body, lambda f: f[:3] + ["0.0", "0.01"] if f[:2] == ["room1", "walk"] else f) + text[len(body):]
    assert edited != text and not sealed(edited)
    path.write_text(edited)
    kb = NormKB.load(path)
    calls.clear()
    with pytest.raises(KnowledgeBaseError, match=r"norm room1/walk/P: stored \[0.0, 0.01\].*kb repair"):
        store.check_consistent(kb, path)
    assert not kb.view.sealed and len(calls) >= 3 * 600
    # sealed by a build whose intervals differ (every norm's belief 0.9 of this build's): refused on the sample
    path.write_text(seal(_norm_lines(body, lambda f: f[:3] + [repr(float(f[3]) * 0.9), f[4]])))
    kb = NormKB.load(path)
    calls.clear()
    with pytest.raises(KnowledgeBaseError, match="its counts give"):
        store.check_consistent(kb, path)
    assert kb.view.sealed and len(calls) <= store.SAMPLE


def test_wrong_schema_is_its_own_error(tmp_path):
    path = corrupt(tmp_path, lambda d: d.update(schema_version=4))
    with pytest.raises(SchemaVersionError, match="schema_version is 4, this normbot reads 2 and 3"):
        NormKB.load(path)


def test_a_schema_2_file_loads_whole_and_its_next_save_writes_schema_3(tmp_path):
    """A KB saved before round 47 (schema 2: no index, no per-source counts, no EM sums in its
    head) loads, read whole, with the same norms; its next save writes schema 3, which the next
    load reads one context at a time."""
    from knowledge.snapshot import dumps, seal

    kb = NormKB("adaptive")
    for i in range(40):
        kb.add_answer(f"room{i % 7}", "walk" if i % 2 else "listen", "O" if i % 5 == 0 else "P", i % 3 != 0,
                      source=("ann", "bob")[i % 2])
    path = tmp_path / "kb.yaml"
    kb.save(path)
    data = yaml.safe_load(path.read_text())
    for key in ("fit", "answered", "pairs", "index"):
        data.pop(key)
    data["estimates"].pop("obligation_base")
    data["schema_version"] = 2
    path.write_text(seal(dumps(data)))
    old = NormKB.load(path)
    assert old.read.view.shards is None  # read whole
    assert dict(old.read.view.norms) == dict(kb.read.view.norms) and old.verify() == []
    old.save(path)
    assert yaml.safe_load(path.read_text())["schema_version"] == 3
    new = NormKB.load(path)
    assert new.read.view.shards is not None and dict(new.read.view.norms) == dict(kb.read.view.norms)


def test_a_schema_1_file_still_loads_and_its_next_save_writes_schema_3(tmp_path):
    path = tmp_path / "kb.yaml"
    path.write_text(
        "schema_version: 1\nkind: normbot-kb\nrule: {name: paper, weight: 0.5}\ninherit_reliability: 0.8\n"
        "contexts: [library]\nis_a: {}\ncounts: {norms: 1, evidence: 2}\nactions:\n  walk: move around\n"
        "norms: |\n  library|walk|P|0.0|0.5\nevidence: |\n"
        "  e1|library|walk|P|no|human|library-1|2026-01-01T00:00:00+00:00|-\n"
        "  e2|library|walk|P|yes|human|library-2|2026-01-02T00:00:00+00:00|-\n")
    journal = tmp_path / "kb.yaml.journal"
    journal.write_text("e3|library|walk|P|yes|human|library-3|2026-01-03T00:00:00+00:00|-\n")
    kb = NormKB.load(path)
    assert len(kb) == 3 and kb.read.interval("library", "walk").isclose((0.25, 0.75))
    kb.save(path)
    assert yaml.safe_load(path.read_text())["schema_version"] == 3 and not journal.exists()
    back = NormKB.load(path)
    assert back.read.table() == kb.read.table() and back.verify() == []


def test_truncated_and_malformed_yaml(tmp_path):
    path = tmp_path / "kb.yaml"
    sample_kb().save(path)
    text = path.read_text()
    path.write_text(text.replace("schema_version: 3", "schema_version: [3"))
    with pytest.raises(KnowledgeBaseError, match=r"malformed YAML at line \d+"):
        NormKB.load(path)
    path.write_text(text[: text.index("|talkQuietly|P|0.0|0.5") + 5])  # cut inside a line
    with pytest.raises(KnowledgeBaseError, match="truncated|cut short"):
        NormKB.load(path)
    path.write_text(text[: text.index("\n", text.index("answers: |") + 12) + 1])  # cut at the end of a line
    with pytest.raises(KnowledgeBaseError, match="missing folds, packs, posterior: the file is cut short"):
        NormKB.load(path)
    path.write_text("")
    with pytest.raises(KnowledgeBaseError, match="empty or truncated"):
        NormKB.load(path)


def test_bad_paths(tmp_path):
    with pytest.raises(KnowledgeBaseError, match="is a directory"):
        NormKB.load(tmp_path)
    with pytest.raises(KnowledgeBaseError, match="is a directory"):
        sample_kb().save(tmp_path)
    with pytest.raises(KnowledgeBaseError, match="no such"):
        NormKB.load(tmp_path / "missing.yaml")
    with pytest.raises(KnowledgeBaseError, match="does not exist"):
        sample_kb().save(tmp_path / "nope" / "kb.yaml")


@contextlib.contextmanager
def unwritable(path):
    """Make `path` really unwritable while the block runs: its permission bits for a user; for
    root, whom permission bits do not stop, the immutable attribute (chattr +i), which stops
    root too (and which os.access reports)."""
    if os.geteuid() != 0:
        mode = path.stat().st_mode
        path.chmod(mode & ~0o222)
        try:
            yield
        finally:
            path.chmod(mode)
        return
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode:
        pytest.skip("running as root on a file system without chattr +i: nothing makes a path unwritable")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", str(path)], check=True)


@pytest.mark.parametrize("what", ["folder", "file"])
def test_unwritable_folder_and_file(tmp_path, what):
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "kb.yaml").write_text("keep me")
    with unwritable(ro if what == "folder" else ro / "kb.yaml"):
        with pytest.raises(OSError):  # the path really is unwritable, for whoever runs the test
            (ro / "kb.yaml").open("a").close() if what == "file" else (ro / "probe").touch()
        with pytest.raises(KnowledgeBaseError, match=f"{what}.*not writable"):
            sample_kb().save(ro / "kb.yaml")
    assert (ro / "kb.yaml").read_text() == "keep me"
    assert sorted(p.name for p in ro.iterdir()) == ["kb.yaml"]  # no log, no temporary file left


def test_failed_save_leaves_old_file_intact(tmp_path, monkeypatch):
    path = tmp_path / "kb.yaml"
    sample_kb().save(path)
    before = path.read_bytes()
    kb = NormKB.load(path)
    kb.add_answer("office", "walk", "P", True)

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(KnowledgeBaseError, match="could not save.*disk full.*old file is unchanged"):
        kb.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


def test_concurrent_writers_lose_nothing(tmp_path):
    path = tmp_path / "kb.yaml"
    errors = []

    def writer(i):
        try:
            for j in range(5):
                with NormKB.edit(path) as kb:
                    kb.add_answer(f"room{i}", "walk", "P", j % 2 == 0, location=f"room{i}-{j}")
        except Exception as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert len(NormKB.load(path)) == 20


def test_malformed_sections_are_clear_errors(tmp_path):
    for mutate, message in [
        (lambda d: d.update(is_a=["a", "b"]), "is_a: expected a mapping"),
        (lambda d: d.update(counts=5), "counts: expected a mapping"),
    ]:
        path = tmp_path / "kb.yaml"
        sample_kb().save(path)
        data = yaml.safe_load(path.read_text())
        mutate(data)
        path.write_text(yaml.safe_dump(data))
        with pytest.raises(KnowledgeBaseError, match=message):
            NormKB.load(path)
    pack = tmp_path / "pack.yaml"
    pack.write_text("schema_version: 1\nkind: normbot-norm-pack\nname: p\nnorms: 5\n")
    with pytest.raises(KnowledgeBaseError, match="norms: expected a list"):
        NormKB().load_pack(pack)


def test_a_count_or_a_pack_reliability_out_of_range_is_a_clear_error(tmp_path):
    """Found in review: a count written as a digit that is not ASCII ("²" passes str.isdigit) and
    a pack entry of reliability 1.5 raised a bare ValueError at load, not the file's error."""
    path = tmp_path / "kb.yaml"
    kb = sample_kb()
    from knowledge.ds import Interval
    from knowledge.rows import Evidence

    kb.add_evidence(Evidence("pack-1", "library", "listen", "P", None, "pack", None, "2026-01-01T00:00:00+00:00",
                             0.9, Interval(0.8, 1.0)))
    kb.save(path)
    good = yaml.safe_load(path.read_text())
    for key, old, new, message in [("answers", "|1\n", "|\u00b2\n", "answers line 1: expected an operator"),
                                   ("packs", "|0.9\n", "|1.5\n", "packs line 1 field 'reliability'")]:
        data = dict(good)
        assert old in data[key]
        data[key] = data[key].replace(old, new, 1)
        path.write_text(yaml.safe_dump(data))
        with pytest.raises(KnowledgeBaseError, match=message):
            NormKB.load(path)


def test_names_that_are_not_text_are_refused():
    with pytest.raises(KnowledgeBaseError, match="not valid text"):
        NormKB().add_answer("\udcff", "walk", "P", True)
