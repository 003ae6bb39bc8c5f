"""A sealed snapshot is read one context at a time (knowledge/shards.py; flat in history): a
start-up reads the head, a sample of contexts for its check, and then only the contexts the robot
meets. The view it fills is the one an eager load fills, whatever is read in whatever order; a
save writes what the KB that never stopped writes; the EM's sums come from the head, so the first
refit after a load reads no pair but the changed ones.
"""

from __future__ import annotations

import copy
import pickle
import random
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from knowledge import NormKB, PEPPER_ACTIONS
from knowledge import estimator, incremental, problem
from knowledge.snapshot import INTERVALS_LINE, SEAL, kb_from_dict, read_sealed, seal
from knowledge.store import check_consistent, files
from normbot.datafile import read_data
from normbot.errors import KnowledgeBaseError

RULES = ("paper", "dempster", "adaptive")


def history(rule: str, n: int, contexts: int, seed: int, names: tuple[str, ...] = ()) -> NormKB:
    """A KB of `n` answers from three people over `contexts` contexts, some obligations, some
    answers of a reliability of their own, and a pack entry."""
    rng = random.Random(seed)
    kb = NormKB(rule)
    pool = [*names, *(f"ctx{i}" for i in range(contexts - len(names)))]
    truth: dict[tuple[str, str], bool] = {}
    for i in range(n):
        c, a = rng.choice(pool), rng.choice(PEPPER_ACTIONS)
        p = truth.setdefault((c, a), rng.random() < 0.75)
        who = ("ann", "bob", "cat")[i % 3]
        op = "O" if rng.random() < 0.15 else "P"
        said = (p and rng.random() < 0.3) if op == "O" else p
        if rng.random() < (0.05, 0.15, 0.3)[i % 3]:
            said = not said
        try:
            kb.add_answer(c, a, op, said, source=who, reliability=0.9 if rng.random() < 0.05 else None)
        except KnowledgeBaseError:  # paper: two certain answers that contradict (told twice)
            continue
    kb.read.estimates()
    return kb


def eager(path: Path) -> NormKB:
    """The KB at `path` read all at once (as a snapshot edited since its save is)."""
    return kb_from_dict(read_data(path, "knowledge base"), path, NormKB)


def same_view(lazy: NormKB, full: NormKB) -> None:
    a, b = lazy.read.view, full.read.view
    assert dict(a.norms) == dict(b.norms)
    assert dict(a.tally.pairs) == dict(b.tally.pairs)
    assert dict(a.tally.votes) == dict(b.tally.votes)
    assert set(a.tally.obligations_asked) == set(b.tally.obligations_asked)
    assert a.tally.answers == b.tally.answers and a.tally.fixed == b.tally.fixed and a.tally.unknown == b.tally.unknown
    assert dict(a.folds) == dict(b.folds)
    if b.held is not None:
        assert dict(a.held.posterior) == dict(b.held.posterior)
        assert set(a.held.obligations_asked) == set(b.held.obligations_asked)
        assert a.held.obligation_base == b.held.obligation_base


@pytest.mark.parametrize("rule", RULES)
def test_a_sealed_load_reads_only_the_contexts_asked_about(tmp_path, rule):
    kb = history(rule, 3000, 200, seed=1)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    shards = back.read.view.shards
    assert shards is not None and len(shards.raw) >= 190  # read: nothing yet
    check_consistent(back, path)  # a sample of contexts, spread over them
    before = len(shards.raw)
    assert 150 <= before < 200
    c = next(iter(shards.raw))
    assert back.read.interval(c, "walk", "P") == kb.read.interval(c, "walk", "P")
    assert len(shards.raw) == before - 1 and c not in shards.raw
    same_view(back, eager(path))  # and, read whole, the view an eager load gives


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rule=st.sampled_from(RULES), seed=st.integers(0, 10_000), order=st.randoms(use_true_random=False))
def test_any_order_of_reading_gives_the_eager_view(tmp_path, rule, seed, order):
    """Contexts read in any order, some by lookups, some by answers, then the rest by a whole
    read: the view of an eager load that took the same answers."""
    kb = history(rule, 400, 30, seed=seed, names=("child's bedroom", "a|b%c", "kök"))
    path = tmp_path / f"kb-{seed}-{rule}.yaml"
    kb.save(path)
    lazy, full = NormKB.load(path), eager(path)
    unread = list(lazy.read.view.shards.raw)
    order.shuffle(unread)
    for i, c in enumerate(unread[: len(unread) // 2]):
        if i % 3 == 0:
            for one in (lazy, full):
                try:
                    one.add_answer(c, "watch", "P", True, source="ann", evidence_id=f"x{i}")
                except KnowledgeBaseError:
                    pass
        else:
            assert lazy.read.interval(c, "talkLoudly", "P") == full.read.interval(c, "talkLoudly", "P")
    same_view(lazy, full)


@pytest.mark.parametrize("rule", RULES)
def test_a_save_after_a_lazy_load_writes_what_the_kb_that_never_stopped_writes(tmp_path, rule):
    kb = history(rule, 2000, 150, seed=3)
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    kb.save(a / "kb.yaml")
    back = NormKB.load(a / "kb.yaml")
    for one in (kb, back):
        for act in ("walk", "listen"):
            one.add_answer("ctx7", act, "P", True, source="bob", evidence_id=f"late-{act}")
    assert len(back.read.view.shards.raw) > 100  # the save writes the unread contexts' lines as read
    kb.save(b / "kb.yaml")
    back.save(a / "kb.yaml")

    def body(path: Path) -> str:
        text = path.read_text()
        return text[: text.index(INTERVALS_LINE)].replace(kb.log.file.name if kb.log.file else "", "LOG").replace(
            back.log.file.name if back.log.file else "", "LOG")

    assert body(a / "kb.yaml") == body(b / "kb.yaml")


def test_the_first_refit_after_a_load_reads_no_pair_but_the_changed_ones(tmp_path, monkeypatch):
    """The EM's sums are in the head (incremental.FitStats.stored): no E-step over every pair
    (held_stats, whole_problem) at the load or at the first place's refit, and the result is the
    KB that never stopped's, to the last bit of its estimates."""
    kb = NormKB("adaptive")
    rng = random.Random(11)
    truth: dict[tuple[str, str], bool] = {}
    for i in range(6000):  # (as tests/test_knowledge_incremental.py's: a place moves no estimate by MOVE)
        c, a = f"ctx{rng.randrange(300)}", rng.choice(PEPPER_ACTIONS)
        p = truth.setdefault((c, a), rng.random() < 0.7)
        kb.add_answer(c, a, "P", p if rng.random() >= (0.05, 0.2)[i % 2] else not p, source=("ann", "bob")[i % 2])
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    back.write_ahead(path)

    def refused(*args, **kwargs):
        raise AssertionError("a pass over every pair")

    monkeypatch.setattr(incremental, "held_stats", refused)
    monkeypatch.setattr(problem, "whole_problem", refused)
    monkeypatch.setattr(estimator, "whole_problem", refused)
    import knowledge.view as view_module
    monkeypatch.setattr(view_module, "held_stats", refused)
    for one in (kb, back):
        for a in ("walk", "watch", "listen"):
            one.add_answer("ctx3", a, "P", truth.get(("ctx3", a), True), source="ann", evidence_id=f"new-{a}",
                           location="ctx3-new")
    kb.refit()
    back.refit()
    assert back.view.full_fits == 0
    assert back.read.estimates().error("bob") == kb.read.estimates().error("bob")
    assert back.read.view.held.log_posterior == kb.read.view.held.log_posterior
    assert len(back.read.view.shards.raw) > 200
    for a in PEPPER_ACTIONS:
        assert back.read.interval("ctx3", a, "P") == kb.read.interval("ctx3", a, "P")
    # an obligation's answer after the refit: its base rate's leave-one-out reads rho_O's
    # denominator, kept from the head across the refit (a sum over every pair otherwise)
    unread = len(back.read.view.shards.raw)
    for one in (kb, back):
        one.add_answer("ctx4", "walk", "O", True, source="bob", evidence_id="new-o", location="ctx4-new")
    assert back.read.interval("ctx4", "walk", "O") == kb.read.interval("ctx4", "walk", "O")
    assert len(back.read.view.shards.raw) >= unread - 1


@pytest.mark.parametrize("contexts", [300, 3000])
def test_a_start_up_and_a_place_read_as_many_contexts_whatever_the_kb_holds(tmp_path, contexts):
    """Flat in history: the open, its check, one place's answers and decisions read the same
    handful of contexts at 300 contexts as at 3,000 (the refit after it reads no more where it is
    incremental, test_the_first_refit_after_a_load_reads_no_pair_but_the_changed_ones; a full
    one, in a KB small enough for a place to move the estimates, reads them all)."""
    kb = NormKB("adaptive")
    rng = random.Random(9)
    for i in range(contexts * 6):
        c, a = f"ctx{rng.randrange(contexts)}", rng.choice(PEPPER_ACTIONS)
        kb.add_answer(c, a, "P", rng.random() < 0.8, source=("ann", "bob", "cat")[i % 3])
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    check_consistent(back, path)
    back.write_ahead(path)
    for a in ("walk", "watch", "listen"):
        back.add_answer("ctx5", a, "P", True, source="ann", location="ctx5-new")
    for a in PEPPER_ACTIONS:
        back.read.interval("ctx5", a, "P")
        back.read.interval("ctx5", a, "O")
    back.read.sources()
    read = len({key[0] for key, _ in back.read.view.norms.loaded()})
    assert read <= 10 and len(back.read.view.shards.raw) >= contexts - 10 - 6


def test_a_copy_of_a_lazily_read_kb_is_whole_and_plain(tmp_path):
    kb = history("adaptive", 1500, 100, seed=8)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    for clone in (copy.deepcopy(back.read.view), pickle.loads(pickle.dumps(back.read.view))):
        assert type(clone.norms) is dict and type(clone.tally.pairs) is dict
        assert clone.norms == dict(eager(path).read.view.norms)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rule=st.sampled_from(RULES), seed=st.integers(0, 10_000), n=st.integers(0, 300))
def test_a_sealed_snapshots_blocks_split_as_the_yaml_reader_reads_them(tmp_path, rule, seed, n):
    kb = history(rule, n, 12, seed=seed, names=("a b", "x%y", "ĉambro", "2", "null", "- dash"))
    path = tmp_path / f"kb-{rule}-{seed}-{n}.yaml"
    kb.save(path)
    text = path.read_text()
    fast = read_sealed(path, text)
    slow = read_data(path, "knowledge base")
    assert fast is not None
    for key, value in slow.items():
        if isinstance(value, str) and key in ("norms", "answers", "folds", "packs", "posterior"):
            assert fast[key] == value.splitlines(), key
        else:
            assert fast[key] == value, key


def test_an_index_that_does_not_match_its_lines_is_refused(tmp_path):
    """A file resealed by another program after its index was changed: a context whose lines are
    not where the index says is refused when it is read alone, naming the index (a line cut off
    its run, or a line of another context in it)."""
    kb = history("adaptive", 600, 20, seed=2)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    text = path.read_text()
    body = text[: text.index(INTERVALS_LINE)]
    start = body.index("index: {norms: '") + len("index: {norms: '")
    counts = body[start: body.index("'", start)].split(",")
    i = next(k for k, v in enumerate(counts) if int(v) > 1)
    j = next(k for k, v in enumerate(counts) if k > i and int(v) > 0)
    counts[i], counts[j] = str(int(counts[i]) - 1), str(int(counts[j]) + 1)
    body = body[:start] + ",".join(counts) + body[body.index("'", start):]
    path.write_text(seal(body))
    assert SEAL in path.read_text()
    names = back_names = yaml_contexts(path)
    for name in (names[i], back_names[j]):  # the one cut short, and the one given a line not its own
        back = NormKB.load(path)
        with pytest.raises(KnowledgeBaseError, match="index"):
            back.read.interval(name, "walk", "P")
    # read whole, the lines place themselves (by their own context field): nothing is lost
    whole = NormKB.load(path)
    assert dict(whole.read.view.norms) == dict(kb.read.view.norms)
    assert len(files(path)) == 2


def yaml_contexts(path: Path) -> list[str]:
    return list(read_data(path, "knowledge base")["contexts"])


def test_a_walk_over_every_context_reads_the_rest_at_once(tmp_path):
    """Something that looks up every context in turn (the page's norm table) reads ONE_BY_ONE of
    them one at a time, then all the rest at once, dropping the stored sums (the next refit makes
    them in one E-step over every pair, as for a snapshot read whole); what it reads is the same."""
    from knowledge import shards as shards_module

    kb = history("adaptive", 4000, 300, seed=6)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    view = back.read.view
    assert view.stored_stats() is not None
    limit = shards_module.ONE_BY_ONE
    names = list(view.shards.raw)
    for k, c in enumerate(names):
        assert back.read.interval(c, "walk", "P") == kb.read.interval(c, "walk", "P")
        if k < limit - 1:
            assert len(view.shards.raw) == len(names) - k - 1
    assert not view.shards.raw and view.stored_stats() is None
    # all read: the maps are plain dicts at dict speed (a full refit's passes over them)
    assert type(view.norms) is shards_module.ReadMap and type(view.tally.pairs) is shards_module.ReadMap
    same_view(back, eager(path))


# -- review of round 47's lazy load: what a partly read view must not get wrong -------------------

def _lazy_and_eager(tmp_path: Path, seed: int = 12) -> tuple[NormKB, NormKB, Path]:
    kb = history("adaptive", 2000, 60, seed=seed)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    return NormKB.load(path), eager(path), path


def test_a_partly_read_set_is_whole_to_every_set_operation(tmp_path):
    """The obligations asked (Tally's, and the held estimates') after one context is read: a set
    subclass's C paths (set(), frozenset(), |, -, a frozenset's ==, another set's ==) copied the
    entries read so far and gave a wrong answer without a word."""
    lazy, full, path = _lazy_and_eager(tmp_path)
    want = set(full.read.view.tally.obligations_asked)
    want_held = frozenset(full.read.view.held.obligations_asked)
    assert len(want) > 5 and len(want_held) > 5

    def fresh():
        back = NormKB.load(path)
        back.read.interval(next(iter(back.read.view.shards.raw)), "walk", "P")  # one context read
        return back.read.view

    assert set(fresh().tally.obligations_asked) == want
    assert frozenset(fresh().tally.obligations_asked) == want
    assert set() | fresh().tally.obligations_asked == want
    assert fresh().tally.obligations_asked | set() == want
    assert fresh().tally.obligations_asked - set() == want
    assert want - fresh().tally.obligations_asked == set()
    assert frozenset(fresh().held.obligations_asked) == want_held
    assert want_held == fresh().held.obligations_asked
    a, b = fresh(), fresh()
    assert a.tally.obligations_asked == b.tally.obligations_asked  # two partly read sets
    assert a.tally == b.tally  # (a dataclass's ==: its fields')
    view = fresh()
    key = sorted(want)[-1]
    if key[0] in view.shards.raw:
        view.tally.obligations_asked.discard(key)
        assert key not in view.tally.obligations_asked  # not brought back by its context's read
    assert copy.deepcopy(fresh().tally.obligations_asked) == want
    assert pickle.loads(pickle.dumps(fresh().held)).obligations_asked == want_held


def test_a_lazy_maps_union_reversal_and_in_place_union_are_whole(tmp_path):
    """`m | other` of a map nothing is read of yet was `other` alone (CPython copies an empty dict
    as empty), `reversed(m)` walked the entries read so far, and `m |= other` wrote past an
    unread context, which its reading then overwrote with the file's values."""
    lazy, full, path = _lazy_and_eager(tmp_path)
    want = dict(full.read.view.norms)
    assert NormKB.load(path).read.view.norms | {} == want
    assert {} | NormKB.load(path).read.view.norms == want
    back = NormKB.load(path)
    back.read.interval(next(iter(back.read.view.shards.raw)), "walk", "P")
    assert list(reversed(back.read.view.norms)) == list(reversed(list(back.read.view.norms)))
    assert len(list(reversed(NormKB.load(path).read.view.norms))) == len(want)
    back = NormKB.load(path)
    view = back.read.view
    key = next(k for k in want if k[0] in view.shards.raw)
    from knowledge.ds import Interval
    view.norms |= {key: Interval(0.0, 1.0)}
    assert view.norms[key] == Interval(0.0, 1.0)
    assert None not in view.norms and view.norms.get(None) is None and () not in view.norms  # as a dict: no key


def _damaged(tmp_path: Path) -> tuple[NormKB, Path, str]:
    """A snapshot resealed after one norms line of ctx5 was given a bel of 1.5."""
    kb = history("adaptive", 600, 20, seed=2)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    text = path.read_text()
    lines = text[: text.index(INTERVALS_LINE)].split("\n")
    k = next(i for i, line in enumerate(lines) if line.startswith("  ctx5|") and line.count("|") == 4)
    fields = lines[k].split("|")
    fields[3] = "1.5"
    lines[k] = "|".join(fields)
    path.write_text(seal("\n".join(lines)))
    return kb, path, path.read_text()


def test_a_damaged_context_stays_refused_and_a_save_does_not_launder_it(tmp_path):
    """A context whose lines are refused when it is read is refused every time after, by a whole
    read too; and a save is refused, leaving the file as it was: the context was taken out of the
    unread ones before its reading failed, so the second lookup gave [0, 1] without a word and a
    save wrote a freshly sealed file without that context's norms."""
    from normbot.errors import KnowledgeBaseFileError

    kb, path, text = _damaged(tmp_path)
    back = NormKB.load(path)
    for _ in range(2):
        with pytest.raises(KnowledgeBaseFileError, match=r"norms line \d+ field 'bel'.*1\.5"):
            back.read.interval("ctx5", "listen", "P")
    with pytest.raises(KnowledgeBaseFileError, match="1.5"):
        back.read.view.norms.items()
    with pytest.raises(KnowledgeBaseFileError, match="1.5"):
        back.save(path)
    assert path.read_text() == text
    # the other contexts are read as ever
    assert back.read.interval("ctx6", "walk", "P") == kb.read.interval("ctx6", "walk", "P")


def test_the_lines_of_a_context_read_after_a_save_are_kept_for_the_next(tmp_path):
    """A save copies the lines of unchanged values (snapshot_view.Lines); a context read after the
    first save after a load had its lines kept where that save no longer looks, so every later
    save rendered them again."""
    from knowledge.snapshot_view import LINES

    kb = history("adaptive", 2000, 150, seed=3)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    back.save(path)
    c = next(iter(back.read.view.shards.raw))
    back.read.interval(c, "walk", "P")
    kept = LINES[back.read.view]
    assert any(key[0] == c for key in kept.norms) and any(pair[0] == c for pair in kept.answers)


def test_a_damaged_snapshot_read_whole_first_stays_refused(tmp_path):
    """The same where a whole read comes first (every context left read at once): every context
    it left part read is refused after, and so is a save."""
    from normbot.errors import KnowledgeBaseFileError

    kb, path, text = _damaged(tmp_path)
    back = NormKB.load(path)
    unread = set(back.read.view.shards.raw)
    with pytest.raises(KnowledgeBaseFileError, match="1.5"):
        dict(back.read.view.tally.pairs)
    assert "ctx5" in unread and "ctx5" in back.read.view.shards.raw  # (and what it left part read)
    with pytest.raises(KnowledgeBaseFileError, match="1.5"):
        back.read.interval("ctx5", "walk", "P")
    for c in sorted(back.read.view.shards.raw):
        if c != "ctx5":  # read right, or refused: never part read
            try:
                assert back.read.interval(c, "walk", "P") == kb.read.interval(c, "walk", "P")
            except KnowledgeBaseFileError as exc:
                assert "1.5" in str(exc)
    with pytest.raises(KnowledgeBaseFileError, match="1.5"):
        back.save(path)
    assert path.read_text() == text


def test_kb_validate_finds_a_head_whose_per_source_counts_are_not_the_logs(tmp_path):
    """The head's per-source answer counts (what a load one context at a time takes instead of
    counting the lines) are checked against the evidence log by `verify` (`normbot kb validate`)."""
    kb = history("adaptive", 300, 10, seed=4)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    text = path.read_text()
    body = text[: text.index(INTERVALS_LINE)]
    n = kb.read.tally().answers["ann"]
    assert f"ann: [{n}, " in body
    path.write_text(seal(body.replace(f"ann: [{n}, ", f"ann: [{n + 150}, ", 1)))
    back = NormKB.load(path)
    assert back.read.tally().answers["ann"] == n + 150
    assert any("per source" in p for p in back.verify())
    assert NormKB.load(path).read.view.differences(eager(path).read.view) != []


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rule=st.sampled_from(RULES), seed=st.integers(0, 10_000), n=st.integers(0, 200), packed=st.booleans())
def test_the_pairs_known_are_counted_as_they_come_and_read_back_from_the_head(tmp_path, rule, seed, n, packed):
    """`known_pairs` (the page's count of the norms known) is the number of pairs with a norm,
    before and after a save and a load that reads no context, and after more answers."""
    kb = history(rule, n, 15, seed=seed)
    kb.add_answer("ctx1", "walk", "P", None, source="ann")  # a don't-know is no evidence of a norm
    if packed:
        pack = tmp_path / f"pack-{rule}-{seed}-{n}.yaml"
        pack.write_text("schema_version: 1\nkind: normbot-norm-pack\nname: p\nnorms:\n"
                        "- {context: ctx2, action: watch, operator: P, value: true}\n"
                        "- {context: packed only, action: walk, operator: F, value: true}\n")
        kb.load_pack(pack)

    def counted(one: NormKB) -> int:
        norms = dict(one.read.view.norms)
        return len({(c, a) for c, a, _ in norms})

    assert kb.read.known_pairs() == counted(kb)
    path = tmp_path / f"kb-{rule}-{seed}-{n}-{packed}.yaml"
    kb.save(path)
    back = NormKB.load(path)
    got = back.read.known_pairs()
    if back.read.view.shards is not None:
        # nothing read but the contexts of the pack entries (are they answered too?)
        assert len(back.read.view.shards.raw) >= len({c for c, _, _ in kb.read.view.norms}) - 2 * packed
    assert got == counted(kb)
    for one in (kb, back):
        one.add_answer("a new place", "listen", "P", True, source="bob", evidence_id="late")
    assert back.read.known_pairs() == counted(back) == counted(kb) == kb.read.known_pairs()


def test_a_schema_3_file_saved_before_the_heads_pairs_count_still_loads(tmp_path):
    """Review of 38b0e25: a schema 3 snapshot as the build before the head's `pairs` sealed it
    (no `pairs` line) was refused as "cut short" (`missing pairs`); it loads, read whole (which
    counts the pairs answered), and its next save writes the count."""
    import re

    kb = history("adaptive", 120, 12, seed=4)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    text = path.read_text()
    body = text[: text.index(INTERVALS_LINE)]
    assert re.search(r"^pairs: \d+\n", body, re.M)
    path.write_text(seal(re.sub(r"^pairs: \d+\n", "", body, count=1, flags=re.M)))  # as that build wrote it
    back = NormKB.load(path)
    check_consistent(back, path, full=True)
    assert back.read.known_pairs() == kb.read.known_pairs() and back.read.table() == kb.read.table()
    back.save(path)
    assert re.search(r"^pairs: \d+\n", path.read_text(), re.M)
    again = NormKB.load(path)
    assert again.read.view.shards is not None and again.read.known_pairs() == kb.read.known_pairs()


@pytest.mark.parametrize("rule", ["paper", "dempster"])
def test_a_whole_read_after_some_contexts_computes_no_line_number(tmp_path, monkeypatch, rule):
    """Round 48: the folds' reading computed each line's number in the file's block ("folds line
    7", for an error) before any error. A context's lines are found in the block by value, a
    pass over it, so the whole read that follows a few contexts' (the first question after a
    start-up, under a folding rule) took 48 s at 100,000 answers (bench/kb_session.py --rule
    dempster). No line's number is computed unless a line is wrong; a wrong one is still named."""
    from knowledge import snapshot_view

    kb = history(rule, 3000, 120, seed=4)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    real = snapshot_view._Restore._number

    def counted(self, block, lines):
        number = real(self, block, lines)
        if lines is self.blocks[block]:
            return number

        def never(i):
            raise AssertionError(f"{block} line {i}'s number computed without an error")
        return never

    monkeypatch.setattr(snapshot_view._Restore, "_number", counted)
    back = NormKB.load(path)
    names = list(back.read.view.shards.raw)
    for c in names[:5]:
        back.read.interval(c, "walk", "P")  # a few contexts one at a time
    assert dict(back.read.view.folds) == dict(eager(path).read.view.folds)  # then the rest at once
    same_view(back, eager(path))

    monkeypatch.setattr(snapshot_view._Restore, "_number", real)
    text = path.read_text()
    head, sep, _ = text.partition("folds: |")
    body = text[len(head) + len(sep):].split("\n")
    first = next(i for i, line in enumerate(body) if line.strip() and "|" in line)
    fields = body[first].split("|")
    fields[-1] = "0.9,0.1"  # bel above pl
    body[first] = "|".join(fields)
    path.write_text(head + sep + "\n".join(body))  # edited: the seal no longer matches, read whole
    with pytest.raises(KnowledgeBaseError, match="folds line 1"):
        NormKB.load(path)
