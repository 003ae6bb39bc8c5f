"""Stateful property test: random answers, operators, saves and reloads, with invariants."""

import tempfile
from pathlib import Path

from hypothesis import settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from kb_files import saved
from knowledge import OPERATORS, PEPPER_ACTIONS, NormKB
from knowledge.deontic import implications

CONTEXTS = ("library", "kitchen", "office")


def polarities(kb, context, action, primary):
    """Polarity of every answer counted for this primary norm so far."""
    out = []
    for ev in kb.evidence:
        if ev.context == context and ev.action == action and ev.answer is not None:
            out += [pol for op, pol in implications(ev.operator, ev.answer) if op == primary]
    return out


class NormKBMachine(RuleBasedStateMachine):
    def __init__(self):
        super().__init__()
        self.kb = NormKB()
        self.dir = Path(tempfile.mkdtemp())
        self.saved_table = None

    @rule(context=st.sampled_from(CONTEXTS), action=st.sampled_from(PEPPER_ACTIONS),
          operator=st.sampled_from(OPERATORS), answer=st.sampled_from([True, False, None]))
    def add_answer(self, context, action, operator, answer):
        before = {op: self.kb.interval(context, action, op) for op in ("P", "O")}
        agree = {
            op: answer is not None and all(
                p == pol for p in polarities(self.kb, context, action, op)
            ) and bool(polarities(self.kb, context, action, op))
            for op, pol in (implications(operator, answer) if answer is not None else ())
        }
        self.kb.add_answer(context, action, operator, answer, location=f"{context}-x")
        for op, agrees in agree.items():
            if agrees:  # agreeing answers never widen an interval
                after = self.kb.interval(context, action, op)
                assert after.ignorance <= before[op].ignorance + 1e-12, (op, before[op], after)

    @rule()
    def save_and_reload(self):
        path = self.dir / "kb.yaml"
        self.kb.save(path)
        reloaded = NormKB.load(path)
        for c in CONTEXTS:
            for a in PEPPER_ACTIONS:
                for op in OPERATORS:
                    assert reloaded.interval(c, a, op) == self.kb.interval(c, a, op)
        assert [e.id for e in reloaded.evidence] == [e.id for e in self.kb.evidence]
        reloaded.save(self.dir / "again.yaml")
        assert saved(self.dir / "again.yaml") == saved(path)
        self.kb = reloaded

    @precondition(lambda self: len(self.kb) > 0)
    @rule()
    def recompute_from_evidence(self):
        same = self.kb.with_rule(self.kb.rule)
        assert same.table("P") == self.kb.table("P") and same.table("O") == self.kb.table("O")

    @invariant()
    def intervals_are_valid_and_dual(self):
        for c in CONTEXTS:
            for a in PEPPER_ACTIONS:
                p, o, f = (self.kb.interval(c, a, op) for op in OPERATORS)
                for iv in (p, o, f):
                    assert 0.0 <= iv.bel <= iv.pl <= 1.0
                assert f.isclose(p.negation(), 1e-12)       # F is the dual of P
                assert p.bel >= o.bel - 1e-12 and o.pl <= p.pl + 1e-12  # O implies P


TestNormKB = NormKBMachine.TestCase
TestNormKB.settings = settings(max_examples=60, stateful_step_count=25, deadline=None)
