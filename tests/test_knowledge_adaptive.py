"""The adaptive rule (issue 9): Dempster's rule over answers discounted by each source's reliability,
estimated from the answers themselves. Property tests (hypothesis) for any answer sequence, and the
behaviour a user relies on: sources weighed by how often they are right, replay, merge, don't-know."""

from __future__ import annotations

import random
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

import knowledge.reliability as rel

from kb_files import saved
from knowledge import OPERATORS, PEPPER_ACTIONS, Interval, NormKB, make_rule
from knowledge.reliability import Prior, Tally, estimate, fuse
from knowledge.rules import DEFAULT_RULE, AdaptiveRule
from knowledge.operations import merge, with_rule

CONTEXTS = ("library", "kitchen", "office")
SOURCES = ("ann", "bob", "oracle")
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

answer_st = st.tuples(st.sampled_from(CONTEXTS), st.sampled_from(PEPPER_ACTIONS), st.sampled_from(OPERATORS),
                      st.sampled_from([True, False, None]), st.sampled_from(SOURCES))
answers_st = st.lists(answer_st, max_size=40)


def build(answers, rule="adaptive", ids=None) -> NormKB:
    kb = NormKB(rule)
    for i, (c, a, op, ans, src) in enumerate(answers):
        kb.add_answer(c, a, op, ans, source=src, evidence_id=None if ids is None else ids[i],
                      time=f"2026-01-01T00:00:{i:02d}+00:00" if i < 60 else None)
    kb.refit()  # as at the end of a location: the sources re-weighed from all the answers
    return kb


def snapshot(kb: NormKB) -> dict:
    return {(c, a, op): kb.read.interval(c, a, op) for c in kb.read.contexts for a in kb.read.actions for op in OPERATORS}


def same(x: dict, y: dict, tol: float = 1e-9) -> bool:
    return x.keys() == y.keys() and all(x[k].isclose(y[k], tol) for k in x)


# -- properties for any answer sequence --------------------------------------------------------------

@SETTINGS
@given(answers_st)
def test_bounds_and_duality_for_any_answer_sequence(answers):
    kb = build(answers)
    for c in kb.read.contexts:
        for a in kb.read.actions:
            p, o, f = (kb.read.interval(c, a, op) for op in OPERATORS)
            for iv in (p, o, f):
                assert 0.0 <= iv.bel <= iv.pl <= 1.0
            assert f.isclose(p.negation(), 1e-12)  # F is the dual of P
            assert p.bel >= o.bel - 1e-12 and o.pl <= p.pl + 1e-12  # O implies P
    for s in kb.read.sources().values():
        # numbers mean what they say: one answer of a source wrong e of the time is right 1 - e of
        # the time, so the belief its answer alone gives (its weight) is never above 1 - e; a
        # source no better than a coin (e = 0.5) says nothing, nor one wrong more often than right
        # (issue 28, item 4: an estimate may pass 0.5, its weight stays 0)
        assert 0.0 < s.error < 1.0 and 0.0 <= s.reliability <= 1.0 - s.error + 1e-12
        if s.error >= 0.5:
            assert s.reliability == 0.0


@SETTINGS
@given(answers_st, st.sampled_from(CONTEXTS), st.sampled_from(PEPPER_ACTIONS), st.booleans(),
       st.integers(1, 4), st.sampled_from(SOURCES))
def test_agreement_narrows_the_interval(answers, context, action, value, k, source):
    """More answers that agree with everything said about a norm never widen it, nor move it away."""
    kb = build([x for x in answers if (x[0], x[1]) != (context, action)])
    widths, bels = [], []
    for _ in range(k + 1):
        kb.add_answer(context, action, "P", value, source=source)
        p = kb.read.interval(context, action, "P")
        widths.append(p.ignorance)
        bels.append(p.bel if value else 1 - p.pl)
    assert all(b <= a + 1e-9 for a, b in zip(widths, widths[1:]))
    assert all(b >= a - 1e-9 for a, b in zip(bels, bels[1:]))


@SETTINGS
@given(st.lists(st.booleans(), min_size=1, max_size=15), answers_st)
def test_a_reliable_majority_wins(votes, elsewhere):
    """One source's answers on a norm: the side with more answers gets more mass, with the base rate
    on or off (told is told: the base rate only breaks a tie, and only towards refraining)."""
    others = [x for x in elsewhere if x[0] != "hall"]
    for base_rate in (False, True):
        kb = build(others, rule={"name": "adaptive", "base_rate": base_rate})
        for v in votes:
            kb.add_answer("hall", "walk", "P", v, source="ann")
        for refit in (False, True):
            if refit:
                kb.refit()
            m = kb.read.interval("hall", "walk", "P").masses
            yes, no = sum(votes), len(votes) - sum(votes)
            if kb.read.estimates().reliability("ann") == 0.0:
                assert m.a <= 0.5 if no > yes else m.not_a <= 0.5 if yes > no else True  # worthless answers: no side
            elif yes > no:
                assert m.a > m.not_a
            elif yes < no:
                assert m.a < m.not_a
            elif not base_rate:
                assert m.a == pytest.approx(m.not_a)


@SETTINGS
@given(answers_st, st.randoms(use_true_random=False))
def test_replaying_the_evidence_gives_the_same_intervals(answers, rnd):
    kb = build(answers)
    assert kb.verify() == []
    evidence = kb.read.evidence
    rnd.shuffle(evidence)
    fresh = NormKB("adaptive")
    for ev in evidence:  # in any order: the estimate and the fusion do not depend on it
        fresh.add_evidence(ev)
    fresh.refit()
    assert same(snapshot(fresh), snapshot(kb))
    assert same(snapshot(with_rule(kb, "adaptive")), snapshot(kb))
    with tempfile.TemporaryDirectory() as d:
        kb.save(Path(d) / "kb.yaml")
        back = NormKB.load(Path(d) / "kb.yaml")
        assert snapshot(back) == snapshot(kb) and back.verify() == []


@SETTINGS
@given(answers_st, answers_st, st.integers(0, 40))
def test_merge_counts_an_answer_once(mine, theirs, shared):
    ids = [f"m{i}" for i in range(len(mine))]
    a = build(mine, ids=ids)
    b = build(mine[:shared] + theirs, ids=ids[:shared] + [f"t{i}" for i in range(len(theirs))])
    merged = merge(a, b)
    assert len(merged) == len(mine) + len(theirs)
    union = NormKB("adaptive")
    for ev in a.read.evidence + b.read.evidence[min(shared, len(mine)):]:
        union.add_evidence(ev)
    union.refit()
    assert same(snapshot(merged), snapshot(union))
    assert same(snapshot(merge(a, a)), snapshot(a))  # merging a KB with itself changes nothing


@SETTINGS
@given(answers_st, st.lists(st.tuples(st.sampled_from(CONTEXTS), st.sampled_from(PEPPER_ACTIONS),
                                      st.sampled_from(OPERATORS), st.sampled_from(SOURCES)), max_size=8))
def test_dont_know_is_no_evidence(answers, unknowns):
    kb = build(answers)
    before, errors = snapshot(kb), {s: e.error for s, e in kb.read.sources().items()}
    for c, a, op, src in unknowns:
        kb.add_answer(c, a, op, None, source=src)
    after = snapshot(kb)
    assert all(after[k] == before[k] for k in before)
    assert all(kb.read.interval(*k) == Interval(0, 1) for k in after.keys() - before.keys())
    assert {s: e.error for s, e in kb.read.sources().items() if s in errors} == errors


class AdaptiveKBMachine(RuleBasedStateMachine):
    """Random answers from three sources, saves and reloads; the invariants hold after every step."""

    def __init__(self):
        super().__init__()
        self.kb = NormKB("adaptive")
        self.dir = Path(tempfile.mkdtemp())

    @rule(x=answer_st)
    def add_answer(self, x):
        c, a, op, ans, src = x
        self.kb.add_answer(c, a, op, ans, source=src)

    @rule()
    def save_and_reload(self):
        path = self.dir / "kb.yaml"
        self.kb.save(path)
        back = NormKB.load(path)
        assert snapshot(back) == snapshot(self.kb)
        back.save(self.dir / "again.yaml")
        assert saved(self.dir / "again.yaml") == saved(path)
        self.kb = back

    @invariant()
    def consistent_with_the_evidence(self):
        assert self.kb.verify() == []
        for c in self.kb.read.contexts:
            for a in self.kb.read.actions:
                p, o = self.kb.read.primary_intervals(c, a)
                assert 0.0 <= o.bel <= o.pl <= 1.0 and p.bel >= o.bel - 1e-12 and o.pl <= p.pl + 1e-12


TestAdaptiveKB = AdaptiveKBMachine.TestCase
TestAdaptiveKB.settings = settings(max_examples=25, stateful_step_count=20, deadline=None)


# -- behaviour ---------------------------------------------------------------------------------------

def test_the_rule_is_registered_saved_and_the_default_of_sessions():
    assert DEFAULT_RULE == "adaptive"
    rule = make_rule({"name": "adaptive", "error_prior": 0.2, "prior_strength": 4, "base_rate": False})
    assert isinstance(rule, AdaptiveRule) and rule.prior == Prior(error=0.2, strength=4.0)
    assert make_rule(rule.to_dict()).to_dict() == rule.to_dict()
    assert NormKB().rule.name == "paper"  # a KB made in code keeps the paper's rule unless told
    for bad in ({"name": "adaptive", "error_prior": 0.6}, {"name": "adaptive", "prior_strength": 0},
                {"name": "adaptive", "base_rate": "yes"}):
        with pytest.raises(Exception, match="rule 'adaptive'"):
            make_rule(bad)


def test_first_answer_is_the_prior_reliability_and_agreement_narrows_it():
    kb = NormKB("adaptive")
    kb.add_answer("library", "walk", "P", True)
    first = kb.read.interval("library", "walk")
    assert first.bel == pytest.approx(Prior().reliability) and 0.75 < first.bel < 0.8 and first.pl == 1.0  # the prior's cautious weight
    kb.add_answer("library", "walk", "P", True)
    assert kb.read.interval("library", "walk").bel > first.bel
    kb.add_answer("library", "walk", "P", False)  # a contradiction: weighed with the held estimate...
    assert kb.read.sources()["human"].error == pytest.approx(0.1)
    kb.refit()  # ... and at the next refit the human's error estimate rises
    assert kb.read.sources()["human"].error > 0.1


def test_two_sources_of_different_reliability_are_weighed_accordingly():
    """ann is right every time she can be checked, bob contradicts himself: on a norm where they
    disagree, ann's one answer outweighs bob's two."""
    kb = NormKB("adaptive")
    for i, action in enumerate(PEPPER_ACTIONS):
        for _ in range(3):
            kb.add_answer("kitchen", action, "P", True, source="ann")
        kb.add_answer("office", action, "P", True, source="bob")
        kb.add_answer("office", action, "P", i % 2 == 0, source="bob")
    kb.refit()
    ann, bob = kb.read.sources()["ann"], kb.read.sources()["bob"]
    assert ann.error < 0.05 and bob.error > 0.15 and ann.reliability > bob.reliability and bob.contradicted > 2
    kb.add_answer("library", "walk", "P", True, source="ann")
    kb.add_answer("library", "walk", "P", False, source="bob")
    kb.add_answer("library", "walk", "P", False, source="bob")
    assert kb.read.interval("library", "walk", "P").bel >= 0.5  # allowed: ann is believed
    swapped = NormKB("dempster")  # the fixed-reliability rule counts heads instead
    for ev in kb.read.evidence:
        swapped.add_evidence(ev)
    assert swapped.read.interval("library", "walk", "P").pl < 0.5


def test_contradictions_through_the_deontic_rules_count():
    """An O "yes" says P; a P "no" on the same action contradicts it, though no question repeated."""
    kb = NormKB("adaptive")
    for action in PEPPER_ACTIONS:
        kb.add_answer("library", action, "O", True)
        kb.add_answer("library", action, "P", False)
    kb.refit()
    assert kb.read.sources()["human"].error > 0.3


def test_a_rare_obligation_leans_its_answers_way_held_to_what_it_is_worth():
    """Told is told: where 1 asked obligation in 25 holds, a person's "yes, you must" still leans
    the norm its way (nothing is believed against it), but its belief is held to the base rate's
    posterior (reliability.temper; such a "yes" is right about half the time, not 9 in 10), so
    one answer is not acted on as an obligation; a second "yes" is worth more than one; the base
    rate settles what the answers leave even."""
    kb = NormKB("adaptive")
    for k, c in enumerate(("hall", "yard", "shed", "attic")):
        for i, a in enumerate(PEPPER_ACTIONS):
            kb.add_answer(c, a, "P", True)
            kb.add_answer(c, a, "P", not (i == k))  # asked twice: wrong 1 time in 12
            kb.add_answer(c, a, "O", False)  # 24 obligations asked, none holds
    kb.refit()
    r = kb.read.sources()["human"].reliability
    assert 0.05 < kb.read.sources()["human"].error < 0.15
    kb.add_answer("library", "beQuiet", "O", True)
    one = kb.read.interval("library", "beQuiet", "O")
    assert one.pl == 1.0 and rel.KEEP * r - 1e-9 <= one.bel < min(r, 0.85)  # leans yes, short of require_bel
    est = kb.read.estimates()
    rho, e = est.rate("O", ("library", "beQuiet")), 1.0 - r  # 1 - w = e / (1 - e): L = 1 / (1 - w)
    posterior = rho / (rho + (1.0 - rho) * e)
    assert one.bel == pytest.approx(max(posterior, rel.KEEP * r))
    kb.add_answer("library", "beQuiet", "O", False)
    tie = kb.read.interval("library", "beQuiet", "O")
    assert tie.bel + tie.pl < 1.0  # a yes-no tie leans the way obligations go: not obligatory
    kb.add_answer("library", "beQuiet", "O", True)
    two_one = kb.read.interval("library", "beQuiet", "O")
    assert two_one.bel > 1.0 - two_one.pl and two_one.bel > tie.bel  # 2 yes, 1 no: leans yes again
    kb.add_answer("library", "beQuiet", "O", True)
    assert kb.read.interval("library", "beQuiet", "O").bel > two_one.bel


def test_answers_with_their_own_reliability_keep_it():
    kb = NormKB("adaptive")
    kb.add_answer("library", "walk", "P", True, source="sign", reliability=0.99)
    assert kb.read.interval("library", "walk").bel == pytest.approx(0.99)
    assert kb.read.sources()["sign"].fixed == 1
    kb.add_answer("library", "walk", "P", False, source="sign", reliability=1.0)
    kb.add_answer("library", "walk", "P", True, source="sign", reliability=1.0)
    iv = kb.read.interval("library", "walk")  # two certain answers that contradict: no error, no certainty left
    assert iv.bel < 0.9 and iv.pl > 0.1 and kb.verify() == []


def test_a_norm_pack_under_the_adaptive_rule(tmp_path):
    pack = tmp_path / "pack.yaml"
    pack.write_text("schema_version: 1\nkind: normbot-norm-pack\nname: quiet\nnorms:\n"
                    "- {context: library, action: talkLoudly, operator: F, value: true}\n")
    kb = NormKB("adaptive")
    assert kb.load_pack(pack) == 1
    assert kb.read.interval("library", "talkLoudly", "P") == Interval(0, 0)  # the pack alone: as given
    kb.add_answer("library", "talkLoudly", "P", True)  # a human against a certain pack: told is told
    assert kb.read.interval("library", "talkLoudly", "P").isclose((Prior().reliability, 1.0)) and kb.verify() == []
    kb.add_answer("library", "talkLoudly", "P", False)  # a tie: now the pack fills what is open
    assert kb.read.interval("library", "talkLoudly", "P").pl < 0.5 and kb.verify() == []


def test_fuse_is_the_closed_form_of_dempsters_rule():
    from knowledge.ds import dempster

    est = estimate(Tally(), Prior())
    rnd = random.Random(4)
    for _ in range(50):
        y, n = rnd.randrange(6), rnd.randrange(6)
        if y + n == 0:
            continue
        seq = [True] * y + [False] * n
        rnd.shuffle(seq)
        w = est.reliability(None)  # the prior's weight, 0.8 / 0.9
        iv = Interval.simple_support(seq[0], w)
        for v in seq[1:]:
            iv = dempster(iv, Interval.simple_support(v, w))
        assert fuse({("x", None): (y, n)}, est).isclose(iv, 1e-9)


def test_what_if_changes_nothing_and_matches_adding_the_answer():
    kb = build([("library", "walk", "P", True, "ann"), ("library", "walk", "O", False, "ann"),
                ("kitchen", "walk", "P", False, "ann")])
    before = snapshot(kb)
    p, o = kb.read.what_if("library", "walk", [("F", True)], source="ann")
    assert snapshot(kb) == before
    kb.add_answer("library", "walk", "F", True, source="ann")
    # adding it also re-estimates ann: close, not equal
    assert abs(p.bel - kb.read.interval("library", "walk", "P").bel) < 0.2 and p.pl < 1.0 and o.pl <= p.pl


def test_a_remembered_what_if_is_the_one_computed_afresh(tmp_path):
    """The view remembers a refitting rule's intervals while its estimates are held (view.py's
    `_refit_interval`); over answers, packs, refits and hypothetical answers on every norm, what
    it returns is exactly what a copy of the KB that remembers nothing computes."""
    import copy

    rng = random.Random(7)
    kb = NormKB("adaptive")
    contexts, actions = ("library", "kitchen", "office"), (*PEPPER_ACTIONS[:3], "watch")
    asks = [[(op, x)] for op in ("P", "F", "O") for x in (True, False)] + [[("P", True), ("P", False)]]

    def every_what_if(k: NormKB) -> list:
        return [k.read.what_if(c, a, answers, source=s) for c in contexts for a in actions
                for answers in asks for s in ("ann", "bob")]

    for step in range(40):
        c, a = rng.choice(contexts), rng.choice(actions)
        if step == 20:  # a pack entry on a norm that has answers, one on a norm that has none
            pack = tmp_path / "pack.yaml"
            pack.write_text("schema_version: 1\nkind: normbot-norm-pack\nname: house\nnorms:\n"
                            f"- {{context: {c}, action: {a}, operator: P, interval: [0.6, 0.9]}}\n"
                            "- {context: office, action: watch, operator: F, value: true}\n")
            assert kb.load_pack(pack) == 2
        kb.add_answer(c, a, rng.choice("PFO"), rng.random() < 0.6, source=rng.choice(("ann", "bob")))
        if step % 4 == 3:
            kb.refit()
        fresh = copy.deepcopy(kb)
        fresh.view._memo_est = None  # it remembers nothing: every interval computed afresh
        assert every_what_if(kb) == every_what_if(fresh)  # kb's memo: from the steps before


def test_kb_show_reports_each_sources_reliability(tmp_path):
    import json
    import subprocess
    import sys

    kb = tmp_path / "kb.yaml"
    run = lambda *a: subprocess.run([sys.executable, "-m", "agent.cli", *map(str, a)],  # noqa: E731
                                    capture_output=True, text=True)
    assert "[1,1]" in run("kb", "answer", kb, "library", "walk", "yes", "--source", "ann").stdout  # paper: the default
    run("kb", "answer", kb, "library", "walk", "no", "--source", "bob")
    shown = run("kb", "show", kb)
    assert shown.returncode == 0 and "ann" in shown.stdout and "reliability" in shown.stdout
    assert "not used by this rule" in shown.stdout
    data = json.loads(run("kb", "show", kb, "--sources", "--json").stdout)
    assert set(data["sources"]) == {"ann", "bob"} and data["uses_reliability"] is False
    assert 0 < data["sources"]["ann"]["reliability"] < 1
    assert json.loads(run("kb", "show", kb, "--json").stdout) == {"library": {"walk": [0.5, 1.0]}}  # as before
    other = tmp_path / "adaptive.yaml"
    run("kb", "answer", other, "library", "walk", "yes", "--rule", "adaptive")
    data = json.loads(run("kb", "show", other, "--sources", "--json").stdout)
    assert data["rule"]["name"] == "adaptive" and data["uses_reliability"] is True
    md = run("kb", "show", other, "--markdown").stdout
    assert "| source | answers |" in md


def test_the_sessions_default_to_the_adaptive_rule_and_kb_answer_to_the_papers():
    from agent.cli import build_parser

    from knowledge.rules import DEFAULT_RULE

    parser = build_parser()
    # --rule unset means "the KB's own rule": a new session KB takes DEFAULT_RULE, a new `kb answer`
    # file the paper's, and an existing KB keeps its own (so an unset option must stay None)
    assert parser.parse_args(["run"]).rule is None and DEFAULT_RULE == "adaptive"
    assert parser.parse_args(["eval", "questions", "--truth", "x.yaml"]).rule == "adaptive"
    assert parser.parse_args(["kb", "answer", "kb.yaml", "library", "walk", "yes"]).rule is None
    assert parser.parse_args(["run", "--rule", "paper"]).rule == "paper"


def test_a_demo_session_is_adaptive_and_its_transcript_replays_to_the_same_norms(tmp_path):
    import subprocess
    import sys

    from dialogue import replay

    state = tmp_path / "state"
    r = subprocess.run([sys.executable, "-m", "agent.cli", "demo", "--json", "--state", str(state)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    kb = NormKB.load(state / "kb.yaml")
    assert kb.rule.name == "adaptive" and kb.verify() == []
    again = replay(state / "transcript.jsonl", rule="adaptive")
    assert same(snapshot(again), snapshot(kb), 1e-6)  # the session refit warm, the replay cold: EM's tolerance apart
    assert len(replay(state / "transcript.jsonl", kb)) == len(kb)  # replaying into it adds nothing


def test_rule_options_of_demo_and_scenario_run(tmp_path, capsys):
    from types import SimpleNamespace

    from agent.cli import main
    from agent.scenario import SCENARIOS

    def run(*args):  # the CLI in this process: the options are the point, not the interpreter
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out, stderr=err)

    r = run("demo", "--json", "--rule", "paper", "--state", tmp_path / "demo")
    assert r.returncode == 0, r.stderr
    assert NormKB.load(tmp_path / "demo" / "kb.yaml").rule.name == "paper"
    # a scenario that names its rule keeps it: Table 2 is the paper's, whatever --rule says
    r = run("scenario", "run", SCENARIOS / "paper_table2.yaml", "--quiet", "--rule", "adaptive",
            "--state", tmp_path / "t2")
    assert r.returncode == 0 and "PASSED" in r.stdout
    assert NormKB.load(tmp_path / "t2" / "kb.yaml").rule.name == "paper"
    r = run("scenario", "run", SCENARIOS / "filter_speech.yaml", "--quiet", "--state", tmp_path / "fs")
    assert r.returncode == 0 and NormKB.load(tmp_path / "fs" / "kb.yaml").rule.name == "adaptive"


def test_two_people_who_disagree_systematically_are_reported_in_plain_words():
    """Issue 28, item 4: a person who contradicts another on most shared norms is named, with the
    count, and which of them the robot follows, in `kb show --sources` (text and JSON)."""
    import json

    from knowledge.sources import disagreements, render_sources

    kb = NormKB("adaptive")
    rng = random.Random(2)
    for c in range(10):
        for a in PEPPER_ACTIONS[:2]:
            truth = rng.random() < 0.6
            kb.add_answer(f"room{c}", a, "P", truth, source="ann")
            kb.add_answer(f"room{c}", a, "P", truth, source="cat")  # ann and cat agree
            kb.add_answer(f"room{c}", a, "P", not truth if (c, a) != (0, PEPPER_ACTIONS[0]) else truth, source="liar")
    kb.refit()
    found = disagreements(kb.read)
    assert [(d.first, d.second) for d in found] == [("ann", "liar"), ("cat", "liar")]
    d = found[0]
    assert (d.shared, d.disagreed, d.followed) == (20, 19, "ann")
    assert d.words().startswith("ann and liar disagree on 19 of the 20 questions both answered; the robot follows ann")
    assert d.words() in render_sources(kb.read, "text")
    assert json.loads(render_sources(kb.read, "json"))["disagreements"][0]["disagreed"] == 19
    import io

    from agent.report import print_table
    from agent.webview import WebView

    out = io.StringIO()
    print_table(kb, out)  # what `normbot run` (and demo, scenario) print at the end
    assert f"sources: {d.words()}" in out.getvalue()

    class Page:  # the page's publisher: only what WebView calls here
        def refresh_table(self) -> None:
            pass

    assert WebView(Page(), kb).summary("finished")["disagreements"][0] == d.words()  # the page's last word
    folding = NormKB("paper")  # a rule that counts every source the same says so, and follows no one
    for c in range(4):
        folding.add_answer(f"r{c}", "walk", "P", True, source="ann")
        folding.add_answer(f"r{c}", "walk", "P", False, source="liar")
    assert disagreements(folding.read)[0].words().endswith("this rule counts both the same (the adaptive rule would weigh them)")
    agreeing = NormKB("adaptive")
    agreeing.add_answer("x", "walk", "P", True, source="ann")
    agreeing.add_answer("x", "walk", "P", True, source="bob")
    assert disagreements(agreeing.read) == []


def test_beliefs_acted_on_are_right_as_often_as_they_say():
    """Issue 28, item 1, on a small fixed set of tours (bench/norm_calibration.py, the tours of `eval
    questions`): after every location, the beliefs the robot acts on (Bel(P), Bel(O)) of 0.6 and
    more are, pooled, right at least as often as they say at noise 0.2 (the weights of e's mean,
    without `estimator.cautious`, say 0.933 where 0.908 is right on these tours), and at noise 0
    every belief of 0.5 and more is right. The refraining side (Bel(F), 1 - Pl(O)) is not asked:
    told is told keeps a lone "no" at its answer's weight however often such a "no" is wrong
    (docs/BENCHMARKS.md, issue 28's calibration by kind)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import norm_calibration
    from careless import load

    truth = load("paper_contexts")
    assert all(right for _, right in norm_calibration.beliefs(truth, "adaptive", seed=0, noise=0.0, visits=4))
    points = [x for seed in (0, 1)
              for x in norm_calibration.beliefs(truth, "adaptive", seed=seed, noise=0.2, visits=4, sides=True)]
    acted = [(b, right) for b, right, side, _ in points if side == "act" and b >= 0.6]
    assert len(acted) > 100  # enough beliefs for the share to mean something
    belief = sum(b for b, _ in acted) / len(acted)
    right = sum(r for _, r in acted) / len(acted)
    assert right >= belief - 0.01, (belief, right)


class _Reordered(frozenset):
    """A frozenset that iterates in a given order: what a set of strings does when the process's
    hash seed differs (PYTHONHASHSEED)."""

    def __new__(cls, items, order):
        out = super().__new__(cls, items)
        out.order = list(order)
        return out

    def __iter__(self):
        return iter(self.order)


def test_the_obligation_rate_left_out_is_the_same_whatever_order_the_set_gives():
    # rho_O's leave-one-out sums the asked obligations' P(permitted) over a set: in one process
    # order the float sum was 0.6000000000000001, in another 0.6, and a tie in the question
    # policy then broke the other way (a tour of eval questions differed between processes)
    from knowledge.estimator import Estimates

    keys = [("c", a, "O") for a in ("walk", "watch", "listen")]
    posterior = {("c", "walk", "P"): 0.1, ("c", "watch", "P"): 0.2, ("c", "listen", "P"): 0.3}
    bases = {Estimates({}, 0.5, 0.25, Prior(), posterior=posterior,
                       obligations_asked=_Reordered(keys, order)).obligation_base
             for order in (keys, keys[::-1], [keys[1], keys[0], keys[2]])}
    assert bases == {0.6}
