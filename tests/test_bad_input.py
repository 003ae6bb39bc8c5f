"""A corpus of bad input that every file reader goes through: each must refuse it, within a small
memory bound (nothing is built from it first), with one NormbotError naming the file, and each command that reads it must exit 2 with one line on
stderr, without a traceback and without touching the file. Add a case here for every new way a
file was found to break a reader.

Readers: knowledge base, norm pack, scenario (its settings included), truth table, behaviour,
session progress (session.json).
"""

from __future__ import annotations

import re
import tracemalloc
from pathlib import Path
from typing import Callable

import pytest

from agent.cli import main
from agent.scenario import load_scenario
from agent.state import StateDir
from dialogue import TruthTable
from knowledge import NormKB
from normbot.errors import NormbotError

# -- the readers, through the API and through the command line ------------------------------------
def kb_text(tmp_path: Path, name: str = "bad-kb.yaml") -> str:
    """A valid KB's snapshot, saved at `tmp_path / name` (its evidence log beside it, named after it)."""
    kb = NormKB()
    kb.add_context("reading_room", is_a="library")
    for i, (c, a, ans) in enumerate([("library", "talkLoudly", False), ("library", "walk", True),
                                     ("kitchen", "talkLoudly", True), ("kitchen", "beQuiet", False)]):
        kb.add_answer(c, a, "P", ans, evidence_id=f"e{i}", time=f"2026-01-01T00:00:0{i}+00:00")
    path = tmp_path / name
    kb.save(path)
    return path.read_text()


VALID = {
    "pack": "schema_version: 1\nkind: normbot-norm-pack\nname: quiet\nnorms:\n"
            "- {context: library, action: talkLoudly, operator: F, value: true}\n",
    "scenario": "schema_version: 1\nname: s\nsettings: {budget: 1}\nlocations:\n- id: a-1\n  label: kitchen\n"
                "  questions: [{action: walk, answer: yes}]\n",
    "truth": "schema_version: 1\ncontexts:\n  kitchen:\n    walk: {P: true, O: false, F: false}\n",
    "behaviour": "- speak: Hello\n- walk: [0.5, 0, 0]\n",
}


def _read_pack(path: Path) -> None:
    NormKB().load_pack(path)


def _read_behaviour(path: Path) -> None:
    from agent.commands.run import _behaviour

    _behaviour(path)


READERS: dict[str, Callable[[Path], object]] = {
    "kb": NormKB.load,
    "pack": _read_pack,
    "scenario": load_scenario,
    "truth": TruthTable.load,
    "behaviour": _read_behaviour,
}


def cli_args(reader: str, path: Path, tmp_path: Path) -> list[str]:
    """A command a user would run that reads `path` as this kind of file (and fails on it)."""
    if reader == "kb":
        return ["kb", "validate", str(path)]
    if reader == "pack":
        return ["kb", "pack", str(tmp_path / "target-kb.yaml"), str(path)]
    if reader == "scenario":
        return ["scenario", "run", str(path), "--quiet"]
    if reader == "truth":  # a scenario whose simulated human answers from it
        sc = tmp_path / "uses-truth.yaml"
        sc.write_text(f"schema_version: 1\nhuman: {{oracle: {path}}}\nlocations:\n- {{id: a-1, label: kitchen}}\n")
        return ["scenario", "run", str(sc), "--quiet"]
    if reader == "behaviour":  # fails before any robot, state folder or network
        return ["run", "--robot", "sim", "--behaviour", str(path), "--state", str(tmp_path / "never-made")]
    raise AssertionError(reader)


def alias_bomb(key: str | None) -> str:
    """Nine levels of anchors, each listing the previous nine times: 9**9 strings if expanded;
    as the value of `key` in a mapping, or (key None) as the last item of a list."""
    head = "- " if key is None else ""
    lines = [f'{head}{"" if key is None else "a0: "}&a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"{head}{'' if key is None else f'a{i}: '}&a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]"
              for i in range(1, 10)]
    return "\n".join(lines) + ("\n- *a9\n" if key is None else f"\n{key}: *a9\n")


def _bomb_under(reader: str, key: str, tmp: Path) -> str:
    """A valid file of this kind with an alias bomb as the value of `key` (a list item for a
    behaviour)."""
    if reader == "behaviour":
        return VALID["behaviour"] + alias_bomb(None)
    return _valid(reader, tmp) + alias_bomb(key)


def _valid(reader: str, tmp: Path, name: str = "bad-kb.yaml") -> str:
    return kb_text(tmp, name) if reader == "kb" else VALID[reader]


#: (name, reader or "*" for every YAML reader, make(tmp) -> bytes, what the message must say)
CORPUS: list[tuple[str, str, Callable[[Path], bytes], str]] = [
    # every YAML reader
    ("alias bomb in a top-level field", "*", lambda t: b"", "anchor or alias"),  # made per reader below
    ("duplicate key", "*", lambda t: b"", "duplicate key"),
    ("nested 5000 levels deep", "*", lambda t: b"[" * 5000 + b"]" * 5000, "nest"),
    ("not UTF-8", "*", lambda t: b"schema_version: 1\nname: \xff\xfe\n", "cannot read"),
    ("empty file", "*", lambda t: b"", ""),
    ("a python object tag", "*", lambda t: b"!!python/object/apply:os.system ['echo pwned']\n", "malformed YAML"),
    ("cut inside a flow list", "*", lambda t: b"schema_version: 1\nname: [a, b\n", "malformed YAML at line"),
    ("a bare number", "*", lambda t: b"42\n", ""),
    # knowledge bases
    ("KB with an unknown top-level key", "kb", lambda t: (kb_text(t) + "colour: blue\n").encode(), "unknown key(s) colour"),
    ("KB without its posterior block", "kb",
     lambda t: kb_text(t)[: kb_text(t).index("\nposterior:") + 1].encode(), "missing posterior"),
    ("KB whose counts lack a field", "kb",
     lambda t: re.sub(r"counts: \{norms: (\d+), ", r"counts: {", kb_text(t)).encode(), "counts"),
    ("KB whose evidence log is missing", "kb",
     lambda t: re.sub(r"file: \S+\.log,", "file: bad-kb.yaml.000000000000.log,", kb_text(t)).encode(),
     "evidence log"),
    ("KB with an alias bomb under rule", "kb",
     lambda t: kb_text(t).replace("rule: {name: paper, weight: 0.5}\n", "").encode() + alias_bomb("rule").encode(),
     "anchor or alias"),
    ("KB with an infinite reliability", "kb",
     lambda t: kb_text(t).replace("inherit_reliability: 0.8", "inherit_reliability: .inf").encode(), "finite"),
    # norm packs
    ("pack with an unknown operator", "pack", lambda t: VALID["pack"].replace("F,", "X,").encode(), "unknown operator"),
    ("pack with a NaN interval", "pack",
     lambda t: VALID["pack"].replace("value: true", "interval: [.nan, 1]").encode(), "finite"),
    # scenarios and their settings
    ("scenario answer the robot would not understand", "scenario",
     lambda t: VALID["scenario"].replace("answer: yes", "answer: perhaps").encode(), "'perhaps' is not an answer"),
    ("scenario question about an unknown action", "scenario",
     lambda t: VALID["scenario"].replace("action: walk", "action: shout").encode(),
     "locations[0] (a-1).questions[0].action: unknown action 'shout'"),
    ("scenario expectation about an unknown action", "scenario",
     lambda t: (VALID["scenario"] + "  expect: {blocked: [shout]}\n").encode(), "unknown action 'shout'"),
    ("scenario interval with NaN", "scenario",
     lambda t: (VALID["scenario"] + "expect:\n  intervals: [{context: kitchen, action: walk, interval: [.nan, 1]}]\n")
     .encode(), "expect.intervals[0].interval"),
    ("scenario interval below 0", "scenario",
     lambda t: (VALID["scenario"] + "expect:\n  intervals: [{context: kitchen, action: walk, interval: [-1, 1]}]\n")
     .encode(), "in [0, 1]"),
    ("scenario table cell with bel > pl", "scenario",
     lambda t: (VALID["scenario"] + "expect:\n  table: {kitchen: {walk: [1, 0.5]}}\n").encode(), "bel <= pl"),
    ("scenario duplicate location key", "scenario",
     lambda t: VALID["scenario"].replace("  label: kitchen\n", "  label: kitchen\n  label: office\n").encode(),
     "duplicate key 'label'"),
    ("scenario misspelt location key", "scenario",
     lambda t: VALID["scenario"].replace("  label: kitchen\n", "  label: kitchen\n  behavior: []\n").encode(),
     "unknown key(s) behavior"),
    ("scenario setting out of range", "scenario",
     lambda t: VALID["scenario"].replace("{budget: 1}", "{budget: 1, thresholds: {block_pl: .nan}}").encode(),
     "settings.thresholds"),
    ("scenario threshold key misspelt", "scenario",
     lambda t: VALID["scenario"].replace("{budget: 1}", "{budget: 1, thresholds: {blok_pl: 0.5}}").encode(),
     "did you mean block_pl?"),
    ("scenario with a broken truth table", "scenario",
     lambda t: (VALID["scenario"] + "human: {oracle: no-such-truth.yaml}\n").encode(), "no such truth table file"),
    # found in review: these ran the tour's first places, then failed with a traceback (exit 1)
    ("scenario clip without a clips file", "scenario",
     lambda t: VALID["scenario"].replace("  label: kitchen\n", "  features: kitchen/0\n").encode(),
     "needs a clips file"),
    ("scenario clips file that is not there", "scenario",
     lambda t: (VALID["scenario"].replace("  label: kitchen\n", "  features: kitchen/0\n")
                + "perception: {features: data/nosuch.npz}\n").encode(), "perception.features: no file"),
    ("scenario place labelled unknown", "scenario",
     lambda t: VALID["scenario"].replace("label: kitchen", "label: unknown").encode(), "what the robot calls a place"),
    ("scenario location the robot cannot perceive", "scenario",
     lambda t: VALID["scenario"].replace("  label: kitchen\n", "").encode(), "give one of label, features"),
    # truth tables
    ("truth table with F == P", "truth", lambda t: VALID["truth"].replace("F: false", "F: true").encode(), "negation"),
    # behaviours
    ("behaviour with an unknown step", "behaviour", lambda t: b"- dance: 3\n", "unknown step 'dance'"),
    ("behaviour walking to infinity", "behaviour", lambda t: b"- walk: [.inf, 0, 0]\n", "finite"),
]


def cases():
    for name, reader, make, message in CORPUS:
        for r in (READERS if reader == "*" else [reader]):
            if r == "behaviour" and name == "empty file":
                continue  # an empty behaviour is no steps; valid
            yield pytest.param(name, r, make, message, id=f"{r}: {name}")


def content(name: str, reader: str, make: Callable[[Path], bytes], tmp: Path) -> bytes:
    if name == "alias bomb in a top-level field":
        key = {"kb": "x_bomb", "pack": "bomb", "scenario": "bomb", "truth": "bomb"}.get(reader, "")
        return _bomb_under(reader, key, tmp).encode()
    if name == "duplicate key":
        return (_valid(reader, tmp) if reader != "behaviour" else "- {walk: 1, walk: 2}\n").encode() + (
            b"schema_version: 1\n" if reader != "behaviour" else b"")
    return make(tmp)


@pytest.mark.parametrize("name,reader,make,message", list(cases()))
def test_every_reader_refuses_bad_input_quickly_and_clearly(tmp_path, capsys, name, reader, make, message):
    path = tmp_path / f"bad-{reader}.yaml"
    path.write_bytes(content(name, reader, make, tmp_path))
    before = path.read_bytes()
    tracemalloc.start()  # refused before anything is built from it: an expanded alias bomb takes gigabytes
    try:
        with pytest.raises(NormbotError) as info:
            READERS[reader](path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32e6, f"refused, but only after {peak / 1e6:.0f} MB of work"
    assert str(path) in str(info.value)
    assert message in str(info.value)
    assert len(str(info.value)) < 600 and "\n" not in str(info.value)  # one short line

    capsys.readouterr()
    assert main(cli_args(reader, path, tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.startswith("normbot: error: ") and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert path.read_bytes() == before
    assert not (tmp_path / "never-made").exists() and not (tmp_path / "target-kb.yaml").exists()


def test_the_valid_files_of_the_corpus_are_read(tmp_path):
    """The corpus's starting points are good files: each bad one is bad for its own reason."""
    for reader in READERS:
        path = tmp_path / f"good-{reader}.yaml"
        path.write_text(_valid(reader, tmp_path, path.name))
        READERS[reader](path)


def test_a_kb_cut_at_any_line_end_is_refused_and_never_rewritten(tmp_path, capsys):
    """`head -n K kb.yaml > cut.yaml` for every K: `kb validate` exits 2, and a session started on
    the cut KB (here `normbot demo --state`) refuses it without rewriting it."""
    lines = kb_text(tmp_path).splitlines(keepends=True)
    assert lines[-1].startswith("# sha256 ")  # the seal: cut off alone, the rest is a whole KB (checked norm by norm)
    assert lines[-2].startswith("# normbot intervals ")  # and the intervals' version line above it
    for k in range(1, len(lines) - 2):
        cut = tmp_path / f"cut-{k}.yaml"
        cut.write_text("".join(lines[:k]))
        assert main(["kb", "validate", str(cut)]) == 2, f"a KB cut after {k} lines passed validation"
        assert main(["kb", "answer", str(cut), "library", "walk", "yes"]) == 2
        assert cut.read_text() == "".join(lines[:k])
    state = tmp_path / "session"
    state.mkdir()
    (state / "kb.yaml").write_text("".join(lines[:5]))
    capsys.readouterr()
    assert main(["demo", "--json", "--state", str(state)]) == 2
    assert "missing" in capsys.readouterr().err
    assert (state / "kb.yaml").read_text() == "".join(lines[:5])


@pytest.mark.parametrize("text,message", [
    ("{not json", "unreadable session progress"),
    ('{"done": "kitchen-1"}', "'done' must be a list"),
    ('{"done": [], "in_progress": {"id": 3}}', "'in_progress' must be null"),
    ('{"done": [' * 3000 + "]" * 3000 + "}", "unreadable session progress"),
    ("[]", "unreadable session progress"),
])
def test_bad_session_progress_is_refused(tmp_path, capsys, text, message):
    state = tmp_path / "session"
    state.mkdir()
    (state / "session.json").write_text(text)
    with pytest.raises(NormbotError, match="session.json: unreadable session progress"):
        StateDir(state, lock=False).progress()
    capsys.readouterr()
    assert main(["demo", "--json", "--state", str(state)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert (state / "session.json").read_text() == text  # refused, not overwritten
