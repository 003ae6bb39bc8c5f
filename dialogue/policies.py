"""Question policies: which norm to ask about next, one question at a time.

A `QuestionPolicy` picks the next `Question` for a context given the knowledge base and what was
already asked at this location (so each answer informs the next pick), or None when nothing is
worth asking. The caller enforces the budget (see `session.ask_norms`); `plan` previews a few.

- `random` (the paper's): permission questions about actions chosen at random, no repeat at a
  location; seeded (the sequence of picks is reproducible for a seed).
- `uncertainty` (default): the question whose answer is expected to change the robot's decisions
  most. Score of a candidate (action a, operator family f), see docs/dialogue.md:

      score = w_f * w_plan(a) * v,   v = (1 + u) / 2                          if never asked
                                     v = max((u + k) / 2, 2 c P_wrong)         otherwise
      u = Pl - Bel (ignorance),  k = 2 min(yes, no) / (yes + no) (conflict in the evidence log)
      P_wrong = the chance that the majority answer is wrong for a human who errs with
      probability eps (`chance_wrong`), eps estimated from the disagreements in the whole KB
      (`human_error_rate`); c = confirm_weight (default 1). Under the paper's rule one answer
      is already categorical ([1,1] or [0,0]): this term is what makes a fallible human's single
      answers worth confirming, and it fades when the human never contradicts themselves.
      w_f = 1 (permission); for obligation, obligation_weight (0.5) x 2 x max(0, r (1 - eps) -
      (1 - r) eps), r = the rate of yes answers to obligation questions so far ((yes + 1) /
      (asked + 2), `obligation_rate`): an unasked obligation is decided "not required", so
      asking pays when it is one and the human says so (r (1 - eps)) and costs when it is not
      and the human wrongly says yes ((1 - r) eps)
      w_plan(a) = planned_weight (default 2) if a is in `planned`, else 1

  Only candidates with score > min_score (default 0) are asked; ties go to the never-asked norm,
  then to the action's order in kb.actions, then permission before obligation. A norm whose
  answer the deontic rules already settle (`kb.implied`) is skipped. The permission family is
  asked as P, or as F ("is it forbidden ...?") when the robot leans to forbidden (Bel+Pl < 1);
  P and F are duals, so at most one of them is asked per action and location.
"""

from __future__ import annotations

import random
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Protocol, Sequence, runtime_checkable

from normbot.errors import DialogueError

from .questions import OPERATORS, Question

if TYPE_CHECKING:  # pragma: no cover
    from knowledge import NormKB


@runtime_checkable
class QuestionPolicy(Protocol):
    """Picks the next norm question for `context`, or None when none is worth asking."""

    name: str

    def next_question(
        self, kb: "NormKB", context: str, *, asked: Sequence[Question], planned: Sequence[str] = ()
    ) -> Question | None: ...


def _asked_at(asked: Sequence[Question], context: str) -> set[tuple[str, str]]:
    """(action, family) pairs already asked here; F counts as the permission family P."""
    return {(q.action, "O" if q.operator == "O" else "P") for q in asked if q.context == context}


class RandomPolicy:
    """The paper's policy: P questions about random actions, no repeat at a location (seeded)."""

    name = "random"

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self._rng = random.Random(seed)

    def next_question(
        self, kb: "NormKB", context: str, *, asked: Sequence[Question], planned: Sequence[str] = ()
    ) -> Question | None:
        done = _asked_at(asked, context)
        left = [a for a in kb.actions if (a, "P") not in done]
        if not left:
            return None
        return Question(context, self._rng.choice(left), "P")


@lru_cache(maxsize=1)
def _polarity() -> dict[tuple[str, str, bool], bool]:
    """(primary family, operator asked, answer) -> the answer's polarity for that family's norm:
    knowledge.deontic's implications read back (imported here, lazily, like all of knowledge)."""
    from knowledge.deontic import OPERATORS as KB_OPERATORS, implications

    return {(family, op, answer): polarity
            for op in KB_OPERATORS for answer in (True, False) for family, polarity in implications(op, answer)}


def _informative(kb: "NormKB", context: str, action: str, family: str) -> list[Any]:
    return [ev for ev in kb.evidence_for(context, action, family) if ev.answer is not None]


def _counts(records: Sequence[Any], family: str) -> tuple[int, int]:
    """(yes, no) answers for the family's norm, F answers read with their polarity inverted."""
    yes = no = 0
    for ev in records:
        polarity = _polarity().get((family, ev.operator, ev.answer))
        if polarity is True:
            yes += 1
        elif polarity is False:
            no += 1
    return yes, no


def _conflict_of(records: Sequence[Any], family: str) -> float:
    yes, no = _counts(records, family)
    return 0.0 if yes + no == 0 else 2.0 * min(yes, no) / (yes + no)


def human_error_rate(kb: "NormKB", prior: tuple[float, float] = (0.5, 10.0)) -> float:
    """An estimate of how often the human answers wrong, from the disagreements in the KB.

    Over every norm asked more than once, the minority answers count as errors; with a prior of
    `prior[0]` errors in `prior[1]` answers: eps = (minority + a) / (answers + b). A human who
    never contradicts themselves drives eps toward 0; one who does, toward their error rate.
    """
    a, b = prior
    tally: dict[tuple[str, str, str], list[int]] = {}
    for ev in kb.evidence:
        if ev.answer is None:
            continue
        for family in ("P", "O"):
            polarity = _polarity().get((family, ev.operator, ev.answer))
            if polarity is not None:
                yes_no = tally.setdefault((ev.context, ev.action, family), [0, 0])
                yes_no[0 if polarity else 1] += 1
    minority = answers = 0
    for yes, no in tally.values():
        if yes + no > 1:
            minority += min(yes, no)
            answers += yes + no
    return min((minority + a) / (answers + b), 0.5)


def obligation_rate(kb: "NormKB") -> float:
    """How often an obligation question was answered yes in this KB, (yes + 1) / (asked + 2)."""
    yes = asked = 0
    for ev in kb.evidence:
        if ev.operator == "O" and ev.answer is not None:
            asked += 1
            yes += ev.answer
    return (yes + 1) / (asked + 2)


def chance_wrong(yes: int, no: int, eps: float) -> float:
    """P(the majority answer is wrong) for a human wrong with probability eps, even prior."""
    if eps <= 0.0:
        return 0.0 if yes != no else 0.5
    odds = (eps / (1.0 - eps)) ** abs(yes - no)
    return odds / (1.0 + odds)


def conflict(kb: "NormKB", context: str, action: str, family: str) -> float:
    """k = 2 min(yes, no) / (yes + no) over the answers bearing on the norm; 0 if none.

    `family` is "P" (permission; F answers count with their polarity inverted) or "O".
    """
    return _conflict_of(_informative(kb, context, action, family), family)


def _settled_from(kb: "NormKB", context: str, action: str, family: str, records: Sequence[Any]) -> bool:
    ops = {ev.operator for ev in records}
    if family == "O":  # only a P/F answer can settle O (kb.implied looks at the other operators)
        return bool(ops & {"P", "F"}) and kb.implied(context, action, "O") is not None
    if not (ops & {"O", "F"} and ops & {"O", "P"}):  # cheap test before the exact one
        return False
    p, f = kb.implied(context, action, "P"), kb.implied(context, action, "F")
    return p is not None and f is not None and p != f


def settled(kb: "NormKB", context: str, action: str, family: str) -> bool:
    """Whether the deontic rules already settle the answer of this family's question.

    Obligation: `kb.implied(O)` (e.g. a "no" to P settles O as no). Permission: both forms are
    implied and agree (e.g. O answered yes settles P yes and F no); an answer to P alone settles
    only F, which is the same question, so it does not count.
    """
    return _settled_from(kb, context, action, family, _informative(kb, context, action, family))


class UncertaintyPolicy:
    """Asks where the answer is expected to change the robot's decisions most (module docstring)."""

    name = "uncertainty"

    def __init__(
        self,
        *,
        operators: Sequence[str] = OPERATORS,
        planned_weight: float = 2.0,
        obligation_weight: float = 0.5,
        confirm_weight: float = 1.0,
        min_score: float = 0.0,
        seed: int = 0,
    ) -> None:
        bad = [op for op in operators if op not in OPERATORS]
        if bad or not operators:
            raise DialogueError(f"operators must be a non-empty subset of {OPERATORS}, got {tuple(operators)}")
        if planned_weight <= 0 or obligation_weight < 0:
            raise DialogueError("planned_weight must be > 0 and obligation_weight >= 0")
        self.operators = tuple(operators)
        self.planned_weight = float(planned_weight)
        self.obligation_weight = float(obligation_weight)
        if confirm_weight < 0:
            raise DialogueError("confirm_weight must be >= 0")
        self.confirm_weight = float(confirm_weight)
        self._eps_cache: tuple[int, int, float, float] = (-1, -1, 0.0, 0.5)
        self.min_score = float(min_score)
        self.seed = seed  # unused: the policy is deterministic; kept so make_policy(seed=...) works

    def scores(
        self, kb: "NormKB", context: str, *, asked: Sequence[Question] = (), planned: Sequence[str] = ()
    ) -> list[tuple[float, Question]]:
        """Every candidate still askable here with its score, best first (for tests and audits)."""
        done = _asked_at(asked, context)
        planned_set = set(planned)
        families = []
        if "P" in self.operators or "F" in self.operators:
            families.append("P")
        if "O" in self.operators:
            families.append("O")
        ranked: list[tuple[float, int, int, int, Question]] = []
        eps, o_rate = self._rates(kb)
        # an unasked obligation is decided "not required": asking pays when it is one and the
        # human says so, and costs when it is not and the human wrongly says yes
        o_weight = self.obligation_weight * 2.0 * max(0.0, o_rate * (1.0 - eps) - (1.0 - o_rate) * eps)
        for index, action in enumerate(kb.actions):
            for f_index, family in enumerate(families):
                if (action, family) in done:
                    continue
                fresh = not kb.has_evidence(context, action, family)
                records = [] if fresh else _informative(kb, context, action, family)
                if records and _settled_from(kb, context, action, family, records):
                    continue
                interval = kb.interval(context, action, family)
                u = interval.pl - interval.bel
                if fresh:
                    value = (1.0 + u) / 2.0
                else:
                    yes, no = _counts(records, family)
                    k = 0.0 if yes + no == 0 else 2.0 * min(yes, no) / (yes + no)
                    value = max((u + k) / 2.0, 2.0 * self.confirm_weight * chance_wrong(yes, no, eps))
                weight = (1.0 if family == "P" else o_weight) * (
                    self.planned_weight if action in planned_set else 1.0
                )
                score = weight * value
                if score <= self.min_score:
                    continue
                operator = family if family == "O" else self._permission_form(interval.bel + interval.pl)
                ranked.append((score, 0 if fresh else 1, index, f_index, Question(context, action, operator)))
        ranked.sort(key=lambda r: (-r[0], r[1], r[2], r[3]))
        return [(r[0], r[4]) for r in ranked]

    def _rates(self, kb: "NormKB") -> tuple[float, float]:
        """(human_error_rate, obligation_rate) of the KB, recomputed only when it has new evidence."""
        key = (id(kb), len(kb))
        if self._eps_cache[:2] != key:
            eps = human_error_rate(kb) if self.confirm_weight else 0.0
            self._eps_cache = (*key, eps, obligation_rate(kb))
        return self._eps_cache[2], self._eps_cache[3]

    def _permission_form(self, bel_plus_pl: float) -> str:
        if "P" not in self.operators:
            return "F"
        if "F" not in self.operators:
            return "P"
        return "F" if bel_plus_pl < 1.0 - 1e-12 else "P"

    def next_question(
        self, kb: "NormKB", context: str, *, asked: Sequence[Question], planned: Sequence[str] = ()
    ) -> Question | None:
        ranked = self.scores(kb, context, asked=asked, planned=planned)
        return ranked[0][1] if ranked else None


def plan(
    policy: QuestionPolicy, kb: "NormKB", context: str, budget: int = 3, *,
    asked: Sequence[Question] = (), planned: Sequence[str] = (),
) -> list[Question]:
    """Up to `budget` questions the policy would ask if no answer came in between (a preview).

    The real dialogue asks one at a time (`session.ask_norms`), so answers change later picks.
    Note: a seeded random policy advances its generator here too.
    """
    if budget < 0:
        raise DialogueError(f"budget must be >= 0, got {budget}")
    out: list[Question] = []
    for _ in range(budget):
        q = policy.next_question(kb, context, asked=[*asked, *out], planned=planned)
        if q is None:
            break
        out.append(q)
    return out


class ScriptedPolicy:
    """Asks a fixed list of questions, in order (a scenario's script; the agent's follow-ups).

    Each item is a Question, or an (action, operator) pair asked about whatever context the
    dialogue is in (a script written before the human has named the place).
    """

    name = "scripted"

    def __init__(self, questions: Sequence["Question | tuple[str, str]"]) -> None:
        self.questions = list(questions)

    def next_question(
        self, kb: "NormKB", context: str, *, asked: Sequence[Question], planned: Sequence[str] = ()
    ) -> Question | None:
        for item in self.questions:
            q = item if isinstance(item, Question) else Question(context, item[0], item[1])
            if q not in asked:
                return q
        return None


#: Built-in policies by name (for a CLI --policy option).
POLICIES: dict[str, type] = {"random": RandomPolicy, "uncertainty": UncertaintyPolicy}
DEFAULT_POLICY = "uncertainty"


def make_policy(name: str = DEFAULT_POLICY, seed: int = 0, **kwargs: Any) -> QuestionPolicy:
    """Build the policy registered as `name`; an unknown name is a DialogueError."""
    try:
        cls = POLICIES[name]
    except KeyError:
        raise DialogueError(f"unknown question policy {name!r}; choose one of {', '.join(POLICIES)}") from None
    try:
        return cls(seed=seed, **kwargs)
    except TypeError as exc:
        raise DialogueError(f"policy {name!r}: {exc}") from exc
