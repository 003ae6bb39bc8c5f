"""Stateful property test: random answers, operators, saves and reloads, with invariants, under
every combination rule in RULES (sessions default to `adaptive`, the paper's rule is `paper`)."""

import tempfile
from pathlib import Path

from hypothesis import settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from kb_files import saved
from knowledge import OPERATORS, PEPPER_ACTIONS, RULES, NormKB
from knowledge.deontic import implications
from knowledge.operations import with_rule

CONTEXTS = ("library", "kitchen", "office")


def polarities(kb, context, action, primary):
    """Polarity of every answer counted for this primary norm so far."""
    out = []
    for ev in kb.read.evidence:
        if ev.context == context and ev.action == action and ev.answer is not None:
            out += [pol for op, pol in implications(ev.operator, ev.answer) if op == primary]
    return out


class NormKBMachine(RuleBasedStateMachine):
    rule_name = "paper"  # each subclass below runs one rule of RULES

    def __init__(self):
        super().__init__()
        self.kb = NormKB(self.rule_name)
        assert self.kb.rule.name == self.rule_name
        self.dir = Path(tempfile.mkdtemp())
        self.saved_table = None

    @rule(context=st.sampled_from(CONTEXTS), action=st.sampled_from(PEPPER_ACTIONS),
          operator=st.sampled_from(OPERATORS), answer=st.sampled_from([True, False, None]))
    def add_answer(self, context, action, operator, answer):
        before = {op: self.kb.read.interval(context, action, op) for op in ("P", "O")}
        agree = {
            op: answer is not None and all(
                p == pol for p in polarities(self.kb, context, action, op)
            ) and bool(polarities(self.kb, context, action, op))
            for op, pol in (implications(operator, answer) if answer is not None else ())
        }
        self.kb.add_answer(context, action, operator, answer, location=f"{context}-x")
        for op, agrees in agree.items():
            if agrees:  # agreeing answers never widen an interval
                after = self.kb.read.interval(context, action, op)
                assert after.ignorance <= before[op].ignorance + 1e-12, (op, before[op], after)

    @rule()
    def save_and_reload(self):
        path = self.dir / "kb.yaml"
        self.kb.save(path)
        reloaded = NormKB.load(path)
        for c in CONTEXTS:
            for a in PEPPER_ACTIONS:
                for op in OPERATORS:
                    assert reloaded.read.interval(c, a, op) == self.kb.read.interval(c, a, op)
        assert [e.id for e in reloaded.read.evidence] == [e.id for e in self.kb.read.evidence]
        reloaded.save(self.dir / "again.yaml")
        assert saved(self.dir / "again.yaml") == saved(path)
        self.kb = reloaded

    @precondition(lambda self: len(self.kb) > 0)
    @rule()
    def recompute_from_evidence(self):
        self.kb.refit()  # a refitting rule (adaptive) weighs answers by the last fit until the next
        same = with_rule(self.kb, self.kb.rule)
        for op in ("P", "O"):  # EM warm from the last fit or cold: the same fixed point, to its tolerance
            mine, theirs = self.kb.read.table(op), same.read.table(op)
            assert {c: set(row) for c, row in mine.items()} == {c: set(row) for c, row in theirs.items()}
            for c, row in mine.items():
                for a, iv in row.items():
                    assert iv.isclose(theirs[c][a], 1e-6), (op, c, a, iv, theirs[c][a])

    @invariant()
    def intervals_are_valid_and_dual(self):
        for c in CONTEXTS:
            for a in PEPPER_ACTIONS:
                p, o, f = (self.kb.read.interval(c, a, op) for op in OPERATORS)
                for iv in (p, o, f):
                    assert 0.0 <= iv.bel <= iv.pl <= 1.0
                assert f.isclose(p.negation(), 1e-12)       # F is the dual of P
                assert p.bel >= o.bel - 1e-12 and o.pl <= p.pl + 1e-12  # O implies P


def _machine_for(rule_name: str) -> type:
    machine = type(f"NormKBMachine_{rule_name}", (NormKBMachine,), {"rule_name": rule_name})
    case = machine.TestCase
    case.settings = settings(max_examples=60 if rule_name == "paper" else 30, stateful_step_count=25, deadline=None)
    return case


for _name in RULES:  # one test case per rule: TestNormKB_paper, TestNormKB_adaptive, ...
    globals()[f"TestNormKB_{_name}"] = _machine_for(_name)


def test_every_rule_has_a_state_machine():
    assert {n for n in globals() if n.startswith("TestNormKB_")} == {f"TestNormKB_{r}" for r in RULES}
