"""Question policies: which norm to ask about next, one question at a time.

A `QuestionPolicy` picks the next `Question` for a context given the knowledge base and what was
already asked at this location (so each answer informs the next pick), or None when nothing is
worth asking. The caller enforces the budget (see `session.ask_norms`); `plan` previews a few.

- `random` (the paper's): permission questions about actions chosen at random, no repeat at a
  location; seeded (the sequence of picks is reproducible for a seed).
- `uncertainty` (default): the question with the largest value of information, see
  docs/dialogue.md. For each candidate (action a, family f: permission P/F or obligation O):

      state posterior   pi(s), s in {blocked, allowed, required}, from a's answers here, each
                        source's estimated error rate e and the base rates (kb.read.estimates(),
                        knowledge/reliability.py: Dawid & Skene's EM, from a documented prior)
      now               acc0 = pi(the state the reasoner decides from the KB's intervals)
      after d answers   E_d = sum_s pi(s) sum_{answers x_1..x_d} prod_i P(x_i | s, e)
                              [the state decided from kb.read.what_if(a, x_1..x_d) == s]
      score             w_plan(a) * max_{d = 1..depth} (E_d - acc0) / d

  so the score is the expected number of decisions put right per question, under the estimated
  error rate: a never-asked norm (the robot decides nothing: acc0 = 0) is worth about 1 - e; a
  norm whose answers disagree is worth asking again; one answered the same way twice is worth
  almost nothing; an obligation is worth asking as far as obligations are seen to hold and the
  human is seen to be right. `depth` (2) looks one answer further than the next: a single
  wrong answer can only be outvoted by two (the first would make a tie), so a one-step look
  would never confirm anything. The decided state uses the reasoner's thresholds (`thresholds`:
  one (block_pl, allow_bel, require_bel) for every action, or per action as the agent passes
  them from agent/thresholds.yaml; blocked if Pl(P) < block_pl, required if Bel(O) >=
  require_bel and Bel(P) >= allow_bel, allowed if Bel(P) >= allow_bel, else uncertain, which is never right); w_plan(a) = planned_weight (2) for a planned action.
  "I don't know" is no evidence: it changes neither the posterior nor the intervals.

  A new context's prior (knowledge/prior.py) enters through the intervals: the decision now and
  after each look-ahead answer is read from them. With `prior_posterior` (off by default: on,
  `normbot demo`'s curve fell once, 0.806 -> 0.778, where a truthful person's answers must only
  raise it), for a norm resting on the prior alone pi(s) is the prior's own for the share of the prior its checks measured (the base
  rate's, knowledge/prior_check.py; all of it without a look or a name): permitted with its
  betting probability (Bel + Pl) / 2, split between allowed and required as the base rates split
  it (a prior never says required, so where the prior is sure of P, the obligation question is
  what is left to learn); the share the look and the name gave, unmeasured, keeps the base rates'
  sceptical chances (taking the look's prior at its word made the photo runs slower: places365
  after 3 questions 0.889 against 0.972). And such a norm's permission question
  is worth at least its risk (`prior_risk`): the prior's chance of being wrong (1 - Bel(P) for an
  ALLOWED, all it is not sure of, since acting needs more certainty than refraining; (Bel + Pl)
  / 2 for a BLOCKED; Bel(P) with its permitted mass at the checks' mean, `_at_mean`: their
  lower bound decides whether the robot may act, an expected cost takes the best estimate)
  times what a wrong decision costs (a wrong ALLOWED is a prohibition done, at
  the odds allow_bel / (1 - allow_bel) the action's threshold puts on it: 3 for watch and
  talkLoudly, 1.5 for walk; a wrong BLOCKED is one refusal, 1) times the chance the answer is
  right. So the policy asks first where the prior is least sure, and where a wrong prior costs
  most; a prior-alone ALLOWED's value is also multiplied by `prior_cost` (2). With the earlier,
  unmeasured prior, its chances in pi(s) made the paper table slower to learn (median 10
  questions to all-correct against 7 without a prior); measured per action, median 8 against 7
  (mean 7.47 against 7.40), and without them 7 (mean 6.20), but random-1001 after 3 questions
  0.889 with them against 0.819 without: neither wins on both (docs/BENCHMARKS.md, issue 30).

  Only candidates with score > min_score (default 0) are asked; ties go to the never-asked norm,
  then to the action's order in kb.read.actions, then permission before obligation. When none is
  worth asking and `spare` (default True), the location's spare questions double-check the norm
  checked by the fewest answers (an obligation is not asked where a "no" to P already says
  not O): the value above takes the base rates and error rate as known, and a long tour whose
  few wrong answers made them look more certain than they are would otherwise stop learning;
  `spare=False` stops asking instead. The permission
  family is asked as P, or as F ("is it forbidden ...?") when the robot leans to forbidden
  (Bel+Pl < 1); P and F are duals, so at most one of them is asked per action and location.
"""

from __future__ import annotations

import itertools
import random
from typing import TYPE_CHECKING, Any, Mapping, Protocol, Sequence, runtime_checkable

from knowledge.ds import acts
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


def _family(q: Question) -> str:
    """A question's norm family: O, or P for a P or F question (P and F are duals)."""
    return "O" if q.operator == "O" else "P"


def _asked_at(asked: Sequence[Question], context: str) -> set[tuple[str, str]]:
    """(action, family) pairs already asked here; F counts as the permission family P."""
    return {(q.action, _family(q)) for q in asked if q.context == context}


class RandomPolicy:
    """The paper's policy: P questions about random actions, no repeat at a location (seeded)."""

    name = "random"

    def __init__(self, seed: int = 0, thresholds: Any = None) -> None:
        self.seed = seed
        self._rng = random.Random(seed)
        self.thresholds = thresholds  # unused: random picks ignore the decisions; kept so make_policy(thresholds=...) works

    def next_question(
        self, kb: "NormKB", context: str, *, asked: Sequence[Question], planned: Sequence[str] = ()
    ) -> Question | None:
        done = _asked_at(asked, context)
        left = [a for a in kb.read.actions if (a, "P") not in done]
        if not left:
            return None
        return Question(context, self._rng.choice(left), "P")


def conflict(kb: "NormKB", context: str, action: str, family: str) -> float:
    """k = 2 min(yes, no) / (yes + no) over the answers bearing on the norm; 0 if none.

    `family` is "P" (permission; F answers count with their polarity inverted) or "O". From the
    KB's counts (`kb.read.votes`): no answer is read back.
    """
    yes, no = kb.read.votes(context, action, family)
    return 0.0 if yes + no == 0 else 2.0 * min(yes, no) / (yes + no)


def settled(kb: "NormKB", context: str, action: str, family: str) -> bool:
    """Whether the deontic rules already settle the answer of this family's question.

    Obligation: `kb.read.implied(O)` (e.g. a "no" to P settles O as no). Permission: both forms are
    implied and agree (e.g. O answered yes settles P yes and F no); an answer to P alone settles
    only F, which is the same question, so it does not count. (Under the paper's rule, where an
    answer is categorical; the uncertainty policy weighs such questions by their value instead.)
    """
    ops = kb.read.answered_operators(context, action, family)
    if family == "O":
        return bool(ops & {"P", "F"}) and kb.read.implied(context, action, "O") is not None
    if not (ops & {"O", "F"} and ops & {"O", "P"}):
        return False
    p, f = kb.read.implied(context, action, "P"), kb.read.implied(context, action, "F")
    return p is not None and f is not None and p != f


def decided(p: Any, o: Any, thresholds: tuple[float, float, float] = (0.5, 0.5, 0.5)) -> int | None:
    """The state the reasoner decides from closed (P, O): 0 blocked, 1 allowed, 2 required, None
    uncertain (agent/reasoner.py's rules 2-5; thresholds = (block_pl, allow_bel, require_bel))."""
    block_pl, allow_bel, require_bel = thresholds
    if p[1] < block_pl:
        return 0
    # the reasoner's own test: at the threshold, and more belief than disbelief; and an obligation is
    # acted on only where the action is believed permitted as surely as an allowed one must be
    if acts(o, require_bel) and acts(p, allow_bel):
        return 2
    if acts(p, allow_bel):
        return 1
    return None


class UncertaintyPolicy:
    """Asks the question with the largest value of information (module docstring)."""

    name = "uncertainty"

    def __init__(
        self,
        *,
        operators: Sequence[str] = OPERATORS,
        planned_weight: float = 2.0,
        depth: int = 2,
        min_score: float = 0.0,
        spare: bool = True,
        source: str | None = None,
        thresholds: "tuple[float, float, float] | Mapping[str, tuple[float, float, float]]" = (0.5, 0.5, 0.5),
        seed: int = 0,
        prior_cost: float = 2.0,
        prior_risk: bool = True,
        prior_posterior: bool = False,
        cross: bool = True,
    ) -> None:
        bad = [op for op in operators if op not in OPERATORS]
        if bad or not operators:
            raise DialogueError(f"operators must be a non-empty subset of {OPERATORS}, got {tuple(operators)}")
        if planned_weight <= 0:
            raise DialogueError("planned_weight must be > 0")
        if not isinstance(depth, int) or not 1 <= depth <= 4:
            raise DialogueError(f"depth must be a whole number from 1 to 4, got {depth!r}")
        per_action = dict(thresholds) if isinstance(thresholds, Mapping) else {"*": tuple(thresholds)}
        per_action.setdefault("*", (0.5, 0.5, 0.5))
        for t in per_action.values():
            if len(t) != 3 or not all(0.0 <= x <= 1.0 for x in t):
                raise DialogueError(f"thresholds must be (block_pl, allow_bel, require_bel) in [0, 1], got {t!r}")
        self.operators = tuple(operators)
        self.planned_weight = float(planned_weight)
        self.depth = depth
        self.min_score = float(min_score)
        self.spare = bool(spare)  # nothing worth asking by value: double-check the least-checked norm
        self.source = source  # whose error rate to expect; None: whoever answered last
        # per action ("*": every other action), as the reasoner's ThresholdTable.policy_thresholds() gives them
        self.thresholds = {a: tuple(float(x) for x in t) for a, t in per_action.items()}
        self.seed = seed  # unused: the policy is deterministic; kept so make_policy(seed=...) works
        if prior_cost < 1.0:
            raise DialogueError(f"prior_cost must be >= 1, got {prior_cost}")
        self.prior_cost = float(prior_cost)  # a prior-alone ALLOWED is worth this much more to check
        self.prior_risk = bool(prior_risk)  # a prior-alone decision is worth its risk: chance wrong x cost
        self.prior_posterior = bool(prior_posterior)  # a prior-alone norm's state chances from the prior
        self.cross = bool(cross)  # with more than one person: one question per location another answered (`_cross_first`)

    def scores(
        self, kb: "NormKB", context: str, *, asked: Sequence[Question] = (), planned: Sequence[str] = ()
    ) -> list[tuple[float, Question]]:
        """The candidates worth asking here with their scores, best first; when none is (and
        `spare`), the spare questions instead, least-checked first, with their (<= 0) values."""
        from knowledge.reliability import answer_likelihood, state_posterior

        done = _asked_at(asked, context)
        planned_set = set(planned)
        families = []
        if "P" in self.operators or "F" in self.operators:
            families.append("P")
        if "O" in self.operators:
            families.append("O")
        est = kb.read.estimates()
        tally = kb.read.tally()
        source = self.source if self.source is not None else est.latest_source
        error = est.error(source)
        ranked: list[tuple[float, int, int, int, Question]] = []
        spare: list[tuple[int, float, int, int, Question]] = []
        row = kb.read.prior_row(context)
        for index, action in enumerate(kb.read.actions):
            todo = [f for f in families if (action, f) not in done]
            if not todo:
                continue
            post = state_posterior(tally, est, context, action)
            p, o = kb.read.primary_intervals(context, action)
            lines = self.thresholds.get(action, self.thresholds["*"])
            now = decided(p, o, lines)
            if row is not None and self.prior_posterior and row.measured > 0.0 and kb.read.rests_on_prior(
                    context, action, "P"):
                post = self._prior_post(p, post, row.measured)
            acc0 = 0.0 if now is None else post[now]
            on_prior = row is not None and now in (0, 1) and kb.read.rests_on_prior(context, action, "P")
            cost = self.prior_cost if on_prior and now == 1 else 1.0
            risk = self._risk(self._at_mean(p, row, action), now, lines, error) if on_prior and self.prior_risk else 0.0
            for f_index, family in enumerate(todo):
                operator = family if family == "O" else self._permission_form(p[0] + p[1])
                value = self._value(kb, context, action, operator, source, post, acc0, answer_likelihood, error, lines)
                value *= cost
                if family == "P":  # the permission answer is what puts a wrong prior right
                    value = max(value, risk)
                score = value * (self.planned_weight if action in planned_set else 1.0)
                question = Question(context, action, operator)
                if score <= self.min_score:
                    if self.spare and not (family == "O" and now == 0):  # a "no" to P already says not O
                        checked = sum(y + n for y, n in tally.votes.get((context, action, family), {}).values())
                        spare.append((checked, -score, index, families.index(family), question))
                    continue
                fresh = not kb.read.has_evidence(context, action, family)
                ranked.append((score, 0 if fresh else 1, index, families.index(family), question))
        ranked.sort(key=lambda r: (-r[0], r[1], r[2], r[3]))
        if self.cross and source is not None and any(s != source for s in tally.claims):
            ranked = self._cross_first(tally, context, source, asked, ranked)
        out = [(r[0], r[4]) for r in ranked]
        if not out and spare:  # spare questions: the norm checked least, then the one that loses least
            spare.sort(key=lambda r: (r[0], r[1], r[2], r[3]))
            out = [(-r[1], r[4]) for r in spare]
        return out

    def _value(self, kb: "NormKB", context: str, action: str, operator: str, source: str | None,
               post: tuple[float, float, float], acc0: float, likelihood: Any, error: float,
               lines: tuple[float, float, float]) -> float:
        """max over d of (expected accuracy after d more answers to this question - now) / d."""
        lik = {True: likelihood(operator, True, error), False: likelihood(operator, False, error)}
        best = float("-inf")
        for d in range(1, self.depth + 1):
            expected = 0.0
            for answers in itertools.product((True, False), repeat=d):
                p, o = kb.read.what_if(context, action, [(operator, x) for x in answers], source=source)
                state = decided(p, o, lines)
                if state is None:
                    continue
                chance = post[state]
                for x in answers:
                    chance *= lik[x][state]
                expected += chance
            best = max(best, (expected - acc0) / d)
        return best

    @staticmethod
    def _cross_first(tally: Any, context: str, source: str, asked: Sequence[Question],
                     ranked: list[tuple[float, int, int, int, Question]]) -> list[tuple[float, int, int, int, Question]]:
        """With another person's answers in the KB, one question per location that another already
        answered here and this one has not (the best scored), asked first: the answers that tell
        a careless or contrary person from a careful one are those two people give to the same
        question. Without them two people asked different questions about a pair ("must I?" of
        one, "may I?" of the other) can always both be right, and a liar beside an honest person
        was trusted in 4 of 100 tours (bench/fallible.py --two-sources 0 1; round 46). Reads this
        context's norms only: flat in history."""
        def answered(q: Question) -> tuple[bool, bool]:
            """(whether another person answered q's norm here, whether this one did)."""
            votes = tally.votes.get((context, q.action, _family(q)), {})
            return any(s != source for s, _ in votes), any(s == source for s, _ in votes)

        if any(answered(q) == (True, True) for q in asked if q.context == context):
            return ranked  # this person has answered one another had answered, here: done
        best = next((r for r in ranked if answered(r[4]) == (True, False)), None)
        if best is None or best is ranked[0]:
            return ranked
        return [best, *(r for r in ranked if r is not best)]

    @staticmethod
    def _prior_post(p: Any, post: tuple[float, float, float], measured: float) -> tuple[float, float, float]:
        """A norm resting on the prior alone: its chance of being permitted is the prior's betting
        probability (Bel + Pl) / 2, split between allowed and required as the base rates split
        it, for the share of the prior its checks measured (prior_check.py: the base rate's); the
        rest (what the look and the name gave, unmeasured) keeps the base rates' sceptical chances."""
        perm = 0.5 * (p[0] + p[1])
        held = post[1] + post[2]
        req = post[2] / held if held > 0.0 else 0.0
        mine = (1.0 - perm, perm * (1.0 - req), perm * req)
        if measured >= 1.0:
            return mine
        return tuple(measured * m + (1.0 - measured) * q for m, q in zip(mine, post))  # type: ignore[return-value]

    @staticmethod
    def _at_mean(p: Any, row: Any, action: str) -> tuple[float, float]:
        """A prior-alone P interval with its permitted mass at the checks' mean, not their lower
        bound (prior_check.py): the bound decides whether the robot may act; what a wrong
        decision is expected to cost is weighed at the best estimate of its chance."""
        low, mean = row.per_norm.get((action, "P")), row.refrain.get((action, "P"))
        if not low or mean is None or mean <= low:
            return p
        return (min(p[0] * mean / low, p[1]), p[1])

    @staticmethod
    def _risk(p: Any, now: int | None, lines: tuple[float, float, float], error: float) -> float:
        """What asking about a norm decided on a prior alone is worth: the prior's own chance of
        being wrong (1 - Bel(P) for ALLOWED: all it is not sure of, since acting where the action
        may be forbidden needs more certainty than refraining; (Bel + Pl) / 2 for BLOCKED),
        times what a wrong decision costs (an ALLOWED that is wrong is a prohibition done:
        allow_bel / (1 - allow_bel), the odds the action's threshold puts on it, 3 for watch and
        talkLoudly; a wrong BLOCKED is one refusal: 1), times the chance the answer is right."""
        if now == 1:
            allow = min(lines[1], 0.95)
            return (1.0 - p[0]) * allow / (1.0 - allow) * (1.0 - error)
        if now == 0:
            return 0.5 * (p[0] + p[1]) * (1.0 - error)
        return 0.0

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
