"""A new place starts from the places it resembles (issue 30, knowledge/prior.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from agent.reasoner import Status, decide
from dialogue import TruthTable, make_policy
from dialogue.questions import Question
from agent.thresholds import default_thresholds, policy_thresholds
from knowledge import Interval, NormKB
from knowledge.evidence import Evidence
from knowledge.prior import Priors, name_match, sidecar

ROOT = Path(__file__).resolve().parents[1]
QUIET = {"talkLoudly", "watch"}  # what the bedroom forbids


def household(rule: str = "adaptive") -> NormKB:
    """A bedroom (no loud talk, no camera), an office (no loud talk) and a kitchen (everything)."""
    kb = NormKB(rule)
    for c, no in (("bedroom", QUIET), ("office", {"talkLoudly"}), ("kitchen", set())):
        for _ in range(2):
            for a in kb.read.actions:
                kb.add_answer(c, a, "P", a not in no, source="ann")
    kb.add_answer("bedroom", "talkQuietly", "O", True, source="ann")
    kb.add_answer("bedroom", "talkQuietly", "O", True, source="ann")
    kb.refit()
    return kb


def with_new(kb: NormKB, context: str, look: dict | None = None) -> Priors:
    priors = Priors()
    priors.begin(context, look)
    kb.use_priors(priors)
    kb.add_context(context)
    return priors


def test_name_words_match_the_room_not_the_word_room():
    assert name_match("childs_bedroom", "bedroom") == 1.0
    assert name_match("dining_room", "living_room") == 0.0  # "room" says nothing
    assert name_match("bedroom", "childs_bedroom") == 0.5


def test_a_new_place_that_looks_like_the_bedroom_starts_from_the_bedroom():
    kb = household()
    before = {a: kb.read.primary_intervals("nursery", a) for a in kb.read.actions}
    assert all(p == (0.0, 1.0) for p, _ in before.values())  # today: nothing known
    with_new(kb, "nursery", {"bedroom": 0.8, "office": 0.1, "kitchen": 0.1})
    d = decide(kb, {"nursery": 1.0})
    assert d["talkLoudly"].status is Status.BLOCKED and d["watch"].status is Status.BLOCKED
    assert d["walk"].status is Status.ALLOWED and d["listen"].status is Status.ALLOWED
    assert d["walk"].prior == "like the bedroom" and "like the bedroom" in d["walk"].reason
    assert d["walk"].to_dict()["prior"] == "like the bedroom"  # what the page is sent
    row = kb.read.prior_row("nursery")
    assert 0.7 <= row.reliability <= 0.9 and row.kinds == ("visual",)
    assert all(iv.bel <= 0.9 and iv.pl >= 0.1 for iv in row.intervals.values())  # never certain
    assert kb.read.norm("nursery", "walk").prior == "like the bedroom"
    # an obligation is never acted on from a prior alone, though the bedroom requires it
    assert decide(kb, {"bedroom": 1.0})["talkQuietly"].status is Status.REQUIRED
    assert d["talkQuietly"].status is not Status.REQUIRED and kb.read.interval("nursery", "talkQuietly", "O").bel == 0.0


def test_the_name_and_an_is_a_parent_speak_without_a_look():
    kb = household()
    with_new(kb, "childs_bedroom")
    assert kb.read.prior_row("childs_bedroom").like() == ["bedroom"]
    kb2 = household()
    kb2.add_context("den", is_a="office")
    with_new(kb2, "den")
    row = kb2.read.prior_row("den")
    assert row.like() == ["office"] and "name" in row.kinds


def test_answers_so_far_move_the_likeness_to_the_contexts_that_agree():
    kb = household()
    with_new(kb, "study", {"bedroom": 0.5, "office": 0.5})
    kb.add_answer("study", "watch", "P", True, source="ann")  # the office allows the camera, the bedroom not
    row = kb.read.prior_row("study")
    assert row.like()[0] == "office" and "answers" in row.kinds


def test_told_is_told_one_no_is_never_outweighed_by_the_prior():
    kb = household()
    with_new(kb, "nursery", {"kitchen": 1.0})  # looks like the kitchen, which allows everything
    assert decide(kb, {"nursery": 1.0})["walk"].status is Status.ALLOWED
    kb.add_answer("nursery", "walk", "P", False, source="ann")
    d = decide(kb, {"nursery": 1.0})["walk"]
    assert d.p.bel == 0.0 and d.status is Status.BLOCKED and not d.prior
    assert kb.read.norm("nursery", "walk").prior is not None  # the prior filled only what the answer left open


def test_a_prior_allows_an_action_only_where_its_belief_clears_allow_bel():
    kb = household()
    with_new(kb, "pantry", {"kitchen": 1.0})
    t = default_thresholds()
    d = decide(kb, {"pantry": 1.0})
    for action, dec in d.items():
        if dec.status is Status.ALLOWED:
            assert dec.p.bel >= t.for_action(action).allow_bel
    assert d["talkLoudly"].p.bel < 0.75 and d["talkLoudly"].status is not Status.ALLOWED  # kitchen-like, not sure enough


def test_known_contexts_are_unchanged_by_a_prior():
    kb = household()
    before = {c: kb.read.closed_intervals(c) for c in ("bedroom", "office", "kitchen")}
    with_new(kb, "nursery", {"bedroom": 1.0})
    assert {c: kb.read.closed_intervals(c) for c in before} == before


def test_the_policy_checks_a_prior_alone_allowed_norm_first():
    kb = household()
    with_new(kb, "pantry", {"kitchen": 1.0})
    table = default_thresholds()
    # the value of information alone (the prior's own risk and chances off: tests/test_prior_policy.py)
    cheap = make_policy("uncertainty", thresholds=policy_thresholds(table), prior_cost=1.0, prior_risk=False,
                        prior_posterior=False)
    costly = make_policy("uncertainty", thresholds=policy_thresholds(table), prior_cost=3.0, prior_risk=False,
                         prior_posterior=False)
    plain = dict((q, s) for s, q in cheap.scores(kb, "pantry"))
    weighed = dict((q, s) for s, q in costly.scores(kb, "pantry"))
    walk = Question("pantry", "walk", "P")
    assert decide(kb, {"pantry": 1.0})["walk"].status is Status.ALLOWED
    assert weighed[walk] == pytest.approx(3.0 * plain[walk])


def test_priors_file_round_trip(tmp_path):
    priors = Priors()
    priors.begin("nursery", {"bedroom": 0.7, "office": 0.3, "unknown": 0.0})
    path = sidecar(tmp_path / "kb.yaml")
    priors.save(path)
    back = Priors.load(path)
    assert back.visual == {"nursery": {"bedroom": 0.7, "office": 0.3}}
    assert Priors.load(tmp_path / "absent.yaml").contexts == []


def test_eval_transfer_cli_reports_with_and_without(tmp_path):
    cells = lambda no: {a: {"P": a not in no, "O": False, "F": a in no}  # noqa: E731
                        for a in ("talkLoudly", "talkQuietly", "beQuiet", "listen", "watch", "walk")}
    table = {"schema_version": 1, "contexts": {"bedroom": cells(QUIET), "nursery": cells(QUIET),
                                               "kitchen": cells(set()), "hall": cells(set())}}
    truth = tmp_path / "t.yaml"
    truth.write_text(yaml.safe_dump(table))
    out = tmp_path / "r.json"
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    run = subprocess.run([sys.executable, "-m", "agent.cli", "eval", "transfer", "--truth", str(truth), "--tours", "1",
                          "--json", str(out)], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr
    r = json.loads(out.read_text())
    assert r["accuracy_before_first_question"]["none"] == 0.0
    assert r["accuracy_before_first_question"]["prior"] >= 0.5
    assert r["questions_to_all_correct_median"]["prior"] < r["questions_to_all_correct_median"]["none"]
    assert len(r["accuracy_after_question"]["prior"]) == 9 and "prohibitions_on_prior_per_100" in r
    assert r["prohibitions_against_own_no"] == {"prior": 0, "none": 0}
    assert TruthTable.load(truth).contexts == r["contexts"]


def test_kb_show_says_where_a_new_place_s_intervals_come_from(tmp_path, capsys):
    from agent.cli import main

    kb = household()
    priors = with_new(kb, "nursery", {"bedroom": 0.6, "office": 0.4})
    kb.add_answer("nursery", "walk", "P", True, source="ann")
    path = tmp_path / "kb.yaml"
    kb.save(path)
    priors.save(sidecar(path))
    assert main(["kb", "show", str(path)]) == 0
    out = capsys.readouterr().out
    header = next(line for line in out.splitlines() if line.startswith("action"))
    assert "nursery" in header
    listen = next(line for line in out.splitlines() if line.startswith("listen"))
    assert listen.split()[-1].endswith("~")  # the nursery's listen: its prior alone
    walk = next(line for line in out.splitlines() if line.startswith("walk"))
    assert not walk.split()[-1].endswith("~")  # answered: its own
    assert "~ nursery: a new place's prior, like the bedroom and the office" in out
    # the discount printed is the one the intervals were taken at (per action, prior_check.py)
    row = kb.read.prior_row("nursery")
    rs = sorted({round(row.per_norm[k], 2) for k in row.intervals})
    said = f"r = {rs[0]:.2f}" + (f" to {rs[-1]:.2f} by action" if rs[-1] != rs[0] else "")
    assert f"({said};" in out, (said, out)


def test_calibration_bins_say_how_often_a_prior_belief_was_right():
    from agent.transfer import calibration

    bins = calibration([(0.72, 0.0, True), (0.75, 0.0, False), (0.0, 0.65, False), (0.3, 0.2, True)])
    assert bins == [{"from": 0.6, "to": 0.7, "n": 1, "mean_belief": 0.65, "right": 1.0},
                    {"from": 0.7, "to": 0.8, "n": 2, "mean_belief": pytest.approx(0.735), "right": 0.5}]


def test_the_live_agent_keeps_a_new_place_s_first_look_beside_the_kb(tmp_path):
    """A session names a place it has not seen: its prior begins, and its first look is kept in
    KB.priors.yaml, so a later session (and `kb show`) starts the place from the same evidence."""
    from agent.scenario import run_scenario
    from agent.scenario_schema import load_scenario
    from agent.state import StateDir

    sc = load_scenario(ROOT / "scenarios" / "prior_new_place.yaml")
    with StateDir(tmp_path / "state") as state:
        assert run_scenario(sc, state=state).passed
        kb_path = state.kb
    back = Priors.load(sidecar(kb_path))
    assert back.contexts == ["bedroom", "office", "childs_bedroom"]  # each began new, in order
    kb = NormKB.load(kb_path)
    kb.use_priors(back)
    assert kb.read.prior_row("childs_bedroom").like() == ["bedroom"]
    assert decide(kb, {"childs_bedroom": 1.0})["walk"].status is Status.ALLOWED


@pytest.mark.parametrize("rule", ["paper", "dempster", "adaptive"])
@pytest.mark.parametrize("r", [0.0, 1e-6, 0.05, None])
def test_an_answer_about_a_norm_does_not_choose_the_contexts_its_own_prior_comes_from(rule, r):
    """Found by hypothesis (test_norm_safety): a faint "yes" to talking loudly in a new place made
    the answers-likeness favour the place whose pack says a certain no over the one whose answers
    say no, and the norm's Bel fell (8.1e-8 -> 3.0e-8 under a weightless yes). An action's own
    answers now weigh the contexts only for the other actions' priors, so a yes moves its norm up."""
    kb = NormKB(rule)
    for _ in range(10):
        kb.add_answer("room0", "talkLoudly", "P", False, source="ann")
    kb.add_answer("room0", "talkLoudly", "P", True, source="ann")
    kb.add_evidence(Evidence("pack-room1", "room1", "talkLoudly", "P", None, "pack", None,
                             "1970-01-01T00:00:00+00:00", None, Interval(0.0, 0.0)))
    kb.refit()
    priors = Priors()
    priors.begin("bathroom", {})
    kb.use_priors(priors)
    before = kb.read.interval("bathroom", "talkLoudly", "P")
    assert before.pl < 0.5  # the prior alone leans no
    kb.add_answer("bathroom", "talkLoudly", "P", True, source="ann", reliability=r)
    after = kb.read.interval("bathroom", "talkLoudly", "P")
    assert after.bel >= before.bel and after.pl >= before.pl, (before, after)
    # the answer still speaks for the other actions' weights: the contexts are ranked by it
    row = kb.read.prior_row("bathroom")
    assert row is not None and "answers" in row.kinds


def test_a_merge_and_a_change_of_rule_carry_the_new_places_priors(tmp_path, capsys):
    from agent.cli import main
    from knowledge.operations import merge, with_rule

    kb = household()
    with_new(kb, "nursery", {"bedroom": 0.8, "office": 0.1, "kitchen": 0.1})
    other = NormKB("adaptive")
    other.add_answer("hall", "walk", "P", True, source="bob")
    with_new(other, "studio", {"office": 1.0})
    expected = kb.read.interval("nursery", "talkLoudly", "P")
    assert expected.pl < 0.5  # the nursery is quiet, like the bedroom, on its prior alone
    both = merge(kb, other)
    assert both.read.priors is not None and set(both.read.priors.contexts) == {"nursery", "studio"}
    assert both.read.interval("nursery", "talkLoudly", "P").pl < 0.5  # still like the bedroom
    assert both.read.norm("nursery", "walk").prior == "like the bedroom"
    again = with_rule(kb, "dempster")
    assert again.read.priors is not None and "nursery" in again.read.priors
    assert again.read.interval("nursery", "talkLoudly", "P").pl < 0.5
    # `normbot kb merge` writes the merged first looks beside its output, and into an existing one
    a, b, out = tmp_path / "a.yaml", tmp_path / "b.yaml", tmp_path / "out.yaml"
    kb.save(a)
    kb.read.priors.save(sidecar(a))
    other.save(b)
    other.read.priors.save(sidecar(b))
    assert main(["kb", "merge", str(a), str(b), "-o", str(out)]) == 0
    assert set(Priors.load(sidecar(out)).contexts) == {"nursery", "studio"}
    assert main(["kb", "show", str(out)]) == 0
    assert "~ nursery: a new place's prior, like the bedroom" in capsys.readouterr().out
    third = NormKB("adaptive")
    third.add_answer("garage", "walk", "P", True, source="cat")
    with_new(third, "workshop", {"garage": 1.0})
    c = tmp_path / "c.yaml"
    third.save(c)
    third.read.priors.save(sidecar(c))
    assert main(["kb", "merge", str(c), str(a), "-o", str(out)]) == 0  # out exists: merged into it
    assert set(Priors.load(sidecar(out)).contexts) == {"nursery", "studio", "workshop"}


def test_carry_moves_a_first_look_to_a_new_name_only_where_it_has_nothing_of_its_own():
    """`Priors.carry` (a rename's or an alias's, agent/commands/correct.py): the look follows a
    renamed place to a name with no look and no answers of its own, in its place in the order
    the contexts began; a name with either keeps its own, and the look stays where it was."""
    kb = household()
    priors = with_new(kb, "nursery", {"bedroom": 0.6, "office": 0.4})
    priors.begin("studio", {"office": 1.0})
    kb.add_answer("nursery", "walk", "P", True, source="ann")
    kb.read.prior_row("nursery")  # its name scores are cached under the old name
    assert not priors.carry("nursery", "studio")  # a look of its own
    assert not priors.carry("nursery", "office", answered={"office"})  # answers of its own
    assert not priors.carry("attic", "loft") and not priors.carry("nursery", "nursery")
    answered = {c for c, _, _ in kb.view.norms}
    kb.corrections.rename_context("nursery", "childs_bedroom")
    assert priors.carry("nursery", "childs_bedroom", answered)
    kb.use_priors(priors)  # the KB's cached rows are of the old names
    assert priors.contexts == ["childs_bedroom", "studio"]
    row = kb.read.prior_row("childs_bedroom")
    assert row.like() == ["bedroom"] and row.kinds == ("visual", "name", "answers")  # the new name speaks too
    assert kb.read.prior_row("nursery") is None and kb.read.rests_on_prior("childs_bedroom", "listen")
    assert priors.carry("childs_bedroom", "nursery") and priors.contexts == ["nursery", "studio"]


def test_a_first_look_keeps_its_most_likely_contexts_and_the_file_reads_back(tmp_path):
    """Flat in history: a first look keeps its LOOK_TOP most likely known contexts (the scene
    model gives every known one a probability: whole, the looks grew with the square of the
    places), and the priors file is JSON a YAML reader reads too; a file of YAML, as earlier
    builds wrote it, still loads."""
    import yaml

    from knowledge.prior import LOOK_TOP, Priors

    p = Priors()
    look = {f"room {j}": 1.0 / (j + 1) for j in range(3 * LOOK_TOP)}
    p.begin("nursery", look)
    kept = p.visual["nursery"]
    assert list(kept) == [f"room {j}" for j in range(LOOK_TOP)]  # the most likely, in their order
    p.begin("small", {"room 0": 0.5, "room 1": 0.25})
    assert p.visual["small"] == {"room 0": 0.5, "room 1": 0.25}  # a short look: whole
    path = tmp_path / "kb.yaml.priors.yaml"
    p.save(path)
    back = Priors.load(path)
    assert back.visual == {c: {k: round(v, 6) for k, v in vis.items()} for c, vis in p.visual.items()}
    changes = yaml.safe_load(path.read_text())  # a YAML list of changes, each a JSON mapping
    assert changes[0]["kind"] == "normbot-priors" and changes[-1] == {"begin": "small", "look": {"room 0": 0.5, "room 1": 0.25}}
    old = p.to_dict() | {"schema_version": 1}
    path.write_text("# an earlier build's\n" + yaml.safe_dump(old, sort_keys=False))
    assert Priors.load(path).visual == back.visual
    path.write_text("# an earlier build's, as JSON\n" + json.dumps(old))
    assert Priors.load(path).visual == back.visual


def test_the_priors_file_reads_back_as_floats_to_a_yaml_reader_and_a_damaged_one_is_refused(tmp_path):
    """Review of 472ca19: JSON writes a small probability as 1e-06, which a YAML reader (PyYAML,
    YAML 1.1) read as the string '1e-06': the file is "YAML too" only with 1.0e-06. Names with
    quotes and other scripts read back; a file nested too deeply (damaged) is a KnowledgeBaseError,
    not a RecursionError."""
    import yaml

    from knowledge.prior import Priors
    from normbot.errors import KnowledgeBaseError

    p = Priors()
    p.begin('say "hi" \\ café 新しい部屋 😀', {"#hash: x": 0.000001, "- dash": 0.00004, "room": 0.5})
    path = tmp_path / "kb.yaml.priors.yaml"
    p.save(path)
    assert Priors.load(path).visual == p.visual
    assert {c["begin"]: c["look"] for c in yaml.safe_load(path.read_text())[1:]} == p.visual
    path.write_text("[" * 100_000)
    with pytest.raises(KnowledgeBaseError, match="priors|YAML"):
        Priors.load(path)


def test_the_priors_file_takes_each_change_as_one_appended_line(tmp_path):
    """Flat in history: a new place's save appends its first look's line (the file was written
    whole at every new place: 0.38 s at 5,000 new places); a rename's move likewise; a file
    changed by another writer since, or one read from schema 1, is written whole; a last line cut
    short by a kill is left out and the next save writes the file whole again."""
    from knowledge.prior import Priors

    path = tmp_path / "kb.yaml.priors.yaml"
    p = Priors()
    for i in range(30):
        p.begin(f"room {i}", {f"room {j}": 1.0 / (j + 2) for j in range(i)})
    p.save(path)
    before = path.read_bytes()
    p.begin("nursery", {"room 3": 0.7, "room 4": 0.3})
    p.save(path)
    after = path.read_bytes()
    assert after.startswith(before) and after[len(before):].count(b"\n") == 1  # one line more
    assert p.carry("nursery", "playroom")
    p.save(path)
    assert path.read_bytes().startswith(after) and b'"move": ["nursery", "playroom"]' in path.read_bytes()
    back = Priors.load(path)
    assert back.visual == {c: {k: round(v, 6) for k, v in vis.items()} for c, vis in p.visual.items()}
    assert back.contexts[-1] == "playroom"
    back.begin("attic", {"room 1": 1.0})  # the loaded object appends too
    back.save(path)
    assert Priors.load(path).contexts[-1] == "attic"

    other = Priors.load(path)  # another writer saves in between: the next save writes whole (as
    other.begin("cellar", {"room 2": 1.0})  # every save did before: the file is its writer's, the
    other.save(path)  # session's, which holds its state folder)
    size = path.stat().st_size
    back.begin("hall", {"room 2": 1.0})
    back.save(path)
    assert Priors.load(path).contexts == back.contexts and path.stat().st_size != size

    text = path.read_text()
    path.write_text(text + '- {"begin": "torn", "look": {"room')  # a kill in the middle of an append
    cut = Priors.load(path)
    assert "torn" not in cut.contexts and cut.contexts == Priors.load(tmp_path / "none").contexts + back.contexts
    cut.begin("kept", {"room 1": 1.0})
    cut.save(path)  # written whole: the torn line is gone
    assert path.read_text().endswith("\n") and Priors.load(path).contexts[-1] == "kept"
    assert "torn" not in path.read_text()


def test_a_loaded_priors_file_parses_a_look_only_when_it_is_used(tmp_path):
    """Flat in history: a session's start-up read every look of the priors file (0.24 s at
    5,000 new places, 500 of them renamed: bench/priors_file.py); it now keeps each look as its
    line's text and parses the one a prior row asks for. The rows, the looks and a whole save
    are as they were."""
    from knowledge.prior import Priors

    path = tmp_path / "kb.yaml.priors.yaml"
    p = Priors()
    for i in range(20):
        p.begin(f"room {i}", {f"room {j}": 1.0 / (j + 2) for j in range(i)})
    p.save(path)
    back = Priors.load(path)
    assert all(isinstance(v, str) for v in back.looks.values())  # nothing parsed yet
    assert back.look("room 5") == {f"room {j}": round(1.0 / (j + 2), 6) for j in range(5)}
    assert [c for c, v in back.looks.items() if not isinstance(v, str)] == ["room 5"]
    assert "room 19" in back and back.contexts == p.contexts and back.look("attic") == {}

    kb, eager = NormKB("adaptive"), NormKB("adaptive")
    kb.use_priors(Priors.load(path))
    eager.use_priors(Priors.load(path))
    assert len(eager.priors.visual) == 20  # every look read
    for kbx in (kb, eager):
        for k in range(6):
            kbx.add_answer(f"room {k}", "walk", "P", True, source="ann")
            kbx.add_answer(f"room {k}", "talkLoudly", "P", k % 2 == 1, source="ann")
        kbx.add_context("room 10")
        kbx.add_context("room 19")
    for c in ("room 10", "room 19"):
        assert kb.read.prior_row(c) == eager.read.prior_row(c) and kb.read.prior_row(c).like()

    other = tmp_path / "other.priors.yaml"  # a whole save writes an unread look's line as it was
    back.begin("attic", {"room 1": 1.0})
    back.save(other)
    assert other.read_text().split("\n")[2:] == path.read_text().split("\n")[2:-1] + [other.read_text().split("\n")[-2], ""]
    assert Priors.load(other).visual == {**Priors.load(path).visual, "attic": {"room 1": 1.0}}


def test_a_priors_file_replays_its_renames_in_one_pass_as_they_were_made(tmp_path):
    """The load replays each move in its place in constant time (each move rebuilt the whole
    mapping: quadratic in a file of many renames), with the order and the looks `carry` gave,
    a chain of renames and a rename back included; a move onto a context of its own (a file
    edited by hand) reads as `_move` makes it."""
    import random

    from knowledge.prior import Priors

    rng = random.Random(7)
    p = Priors()
    names = [f"room {i}" for i in range(40)]
    for i, c in enumerate(names):
        p.begin(c, {names[j]: 1.0 / (j + 1) for j in range(i)})
    for step in range(60):
        old = rng.choice(p.contexts)
        p.carry(old, f"{old.split(' (')[0]} ({step})" if step % 7 else names[0] if names[0] not in p else old + "!")
    path = tmp_path / "kb.yaml.priors.yaml"
    p.save(path)  # whole
    q = Priors.load(path)
    for step in range(30):  # then appended, one save each
        old = rng.choice(q.contexts)
        q.carry(old, old + f" [{step}]")
        q.save(path)
    back = Priors.load(path)
    assert back.contexts == q.contexts and back.visual == q.visual

    text = path.read_text() + f'- {{"move": [{json.dumps(q.contexts[0])}, {json.dumps(q.contexts[5])}]}}\n'
    path.write_text(text)  # onto a context that has a look of its own
    ref = Priors.load(path)
    q._move(q.contexts[0], q.contexts[5])
    assert ref.contexts == q.contexts and ref.visual == q.visual


def test_a_damaged_look_is_named_when_read_and_by_kb_validate(tmp_path, capsys):
    """A look's line is parsed when the look is used: a damaged one (a file edited by hand) is a
    KnowledgeBaseError naming the file and the place then, and `normbot kb validate` reads every
    look, so it finds it first."""
    from agent.cli import main
    from knowledge.prior import Priors, sidecar
    from normbot.errors import KnowledgeBaseError

    kb_path = tmp_path / "kb.yaml"
    kb = NormKB("adaptive")
    kb.add_answer("bedroom", "walk", "P", True, source="ann")
    kb.save(kb_path)
    p = Priors()
    p.begin("nursery", {"bedroom": 1.0})
    p.begin("attic", {"bedroom": 1.0})
    p.save(sidecar(kb_path))
    assert main(["kb", "validate", str(kb_path)]) == 0
    assert "the first looks of 2 new places" in capsys.readouterr().out
    text = sidecar(kb_path).read_text().replace('"bedroom": 1.0}}\n- {"begin": "attic"', '"bedroom": 1.0,}}\n- {"begin": "attic"')
    sidecar(kb_path).write_text(text)
    back = Priors.load(sidecar(kb_path))  # the start-up does not read it
    assert back.look("attic") == {"bedroom": 1.0}
    with pytest.raises(KnowledgeBaseError, match=r"priors\.yaml: context 'nursery': its first look is damaged"):
        back.look("nursery")
    assert main(["kb", "validate", str(kb_path)]) == 2
    assert "context 'nursery': its first look is damaged" in capsys.readouterr().err


def test_a_look_read_later_is_the_look_read_at_once(tmp_path):
    """Review of round 48's lazy looks: a look is cleaned under the name it began under (a
    rename onto a known context kept that context's weight: the look read after the rename lost
    it); a look given as a JSON string is refused at the load, not taken for a look's text (a
    whole save then wrote a file no load read); a line with a key after the look is read whole,
    as before; an unread look copies and pickles; a damaged look names the file it came from
    after a merge (`union`)."""
    import copy
    import pickle

    from knowledge.prior import Priors, Unread
    from normbot.errors import KnowledgeBaseError

    path = tmp_path / "kb.yaml.priors.yaml"
    p = Priors()
    p.begin("nursery", {"bedroom": 0.6, "office": 0.4})
    p.save(path)
    assert p.carry("nursery", "bedroom")
    p.save(path)
    assert Priors.load(path).visual == p.visual == {"bedroom": {"bedroom": 0.6, "office": 0.4}}
    back = Priors.load(path)
    assert back.carry("bedroom", "nursery") and back.visual == {"nursery": {"bedroom": 0.6, "office": 0.4}}

    head = path.read_text().split("\n")[:2]
    path.write_text("\n".join(head + ['- {"begin": "attic", "look": "oops"}', ""]))
    with pytest.raises(KnowledgeBaseError, match="attic.*must be a mapping"):
        Priors.load(path)
    path.write_text("\n".join(head + ['- {"begin": "attic", "look": {"bedroom": 1.0}, "note": {}}', ""]))
    assert Priors.load(path).visual == {"attic": {"bedroom": 1.0}}
    path.write_text("\n".join(head + ['- {"begin": "a{b}", "look": {"c}d": 1.0}}', ""]))
    assert Priors.load(path).visual == {"a{b}": {"c}d": 1.0}}

    path.write_text("\n".join(head + ['- {"begin": "attic", "look": {"bedroom": 1.0,}}', ""]))
    unread = Priors.load(path)
    assert isinstance(unread.looks["attic"], Unread)
    for twin in (copy.deepcopy(unread), pickle.loads(pickle.dumps(unread))):
        assert isinstance(twin.looks["attic"], Unread) and twin.looks["attic"].began == "attic"
    merged = Priors().union(unread)
    with pytest.raises(KnowledgeBaseError, match=r"priors\.yaml: context 'attic': its first look is damaged"):
        merged.look("attic")
    with pytest.raises(KnowledgeBaseError, match="damaged"):
        merged.save(tmp_path / "other.priors.yaml")  # written whole: every look read, a damaged one refused
