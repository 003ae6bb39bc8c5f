"""The `check` question policy: find a careless person early by asking a few norms again.

Early in a tour the error rate e of a new person is not known: few norms have been answered
twice, the prior says careful (1 in 10), and the adaptive rule weighs the first answers as if
they were (issue 28, item 1: beliefs surer than right). `CheckPolicy` wraps the `uncertainty`
policy (`UncertaintyPolicy`, unchanged) and, while the person answering is *new* (see below),
spends at most `per_place` of a location's questions on a **check**: a norm of this context
already answered (by this person or another) asked again, the one whose answer tells most about
e (the mutual information between the answer and e). Where the wrapped policy's own pick is
already such a repeat it counts as the check and costs nothing.

The check posterior of e (kept by the policy, per source, for this session only): the prior's
density e^a (1 - e)^(b - a) (the careful part of estimator.Prior's, a = 1 wrong in b = 10) on a
grid of `GRID` points in (0, 0.5), times, for every (context, action) pair asked through this
policy that holds at least two yes/no answers, the pair's marginal likelihood: the three states
(blocked, allowed, required, with the base rates' prior, as `estimator.state_posterior`) summed
out, this person's answers at the grid's e, everyone else's at their estimated rates. A lone
answer is left out: under the model it says nothing about e but through the base rates, which
the EM estimates from the same answers.

The person stops being new (no more checks, the memory of their pairs dropped) once the check
posterior puts less than `doubt` (0.2) on e >= `careless` (0.2): a threshold read as a
posterior probability (from the prior's 0.31, about three agreeing checks; `doubt` 0.1 took
five, 4.5 more questions to all correct at noise 0 on paper_contexts, docs/BENCHMARKS.md), or
once e is known closely either way (posterior sd < `narrow`, 0.04: a careless person found), or
after `max_checks` checks. At noise 0 nobody is careless: the checks agree and stop.

Cost: bounded by the pairs asked while the person is new (at most a few places' worth), never by
the KB's history; nothing is stored. A person returning in a new session is checked again.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Sequence

from knowledge.estimator import TRUE_IN, answer_error
from normbot.errors import DialogueError

from .policies import POLICIES, UncertaintyPolicy, _asked_at
from .questions import Question

if TYPE_CHECKING:  # pragma: no cover
    from knowledge import NormKB

#: Grid points over e in (0, 0.5): the check posterior (module docstring).
GRID = 64


class CheckPosterior:
    """e's posterior on a grid, from the pairs answered at least twice (module docstring)."""

    def __init__(self, prior_error: float = 0.1, prior_strength: float = 10.0) -> None:
        import numpy as np  # imported here: `import dialogue` stays light

        self.np = np
        self.e = (np.arange(GRID) + 0.5) / GRID * 0.5
        a, b = prior_error * prior_strength, prior_strength
        self.log_prior = a * np.log(self.e) + (b - a) * np.log1p(-self.e)

    def pair_loglik(self, tally: Any, est: Any, pair: tuple[str, str], source: str) -> tuple[Any, int]:
        """(log P(the pair's answers | state, e) as a (3, GRID) array plus the log state prior,
        the number of yes/no answers on the pair)."""
        np = self.np
        rp, ro = est.rate("P", pair), est.rate("O", pair)
        rp, ro = min(max(rp, 1e-9), 1 - 1e-9), min(max(ro, 1e-9), 1 - 1e-9)
        out = np.empty((3, GRID))
        out[0], out[1], out[2] = math.log(1 - rp), math.log(rp) + math.log(1 - ro), math.log(rp) + math.log(ro)
        log_right, log_wrong = np.log1p(-self.e), np.log(self.e)
        n = 0
        for (op, answer, who, own), count in tally.pairs.get(pair, {}).items():
            n += count
            if who == source and own is None:
                right, wrong = log_right, log_wrong
            else:
                e = answer_error(est, who, own)
                right, wrong = math.log1p(-e), math.log(e)
            for s, holds in enumerate(TRUE_IN[op]):
                out[s] = out[s] + count * (right if holds == answer else wrong)
        return out, n

    def posterior(self, tally: Any, est: Any, pairs: Sequence[tuple[str, str]], source: str) -> Any:
        """Normalised weights over the grid of e."""
        np = self.np
        log_post = self.log_prior.copy()
        for pair in pairs:
            ll, n = self.pair_loglik(tally, est, pair, source)
            if n >= 2:
                log_post += np.logaddexp.reduce(ll, axis=0)
        w = np.exp(log_post - log_post.max())
        return w / w.sum()

    def information(self, tally: Any, est: Any, pair: tuple[str, str], operator: str, source: str,
                    weights: Any) -> float:
        """The mutual information (nats) between one more answer of `source` to `operator` on
        `pair` and e, under the check posterior `weights`."""
        np = self.np
        ll, _ = self.pair_loglik(tally, est, pair, source)
        states = np.exp(ll - ll.max(axis=0))
        states /= states.sum(axis=0)
        holds = np.array(TRUE_IN[operator], dtype=float)[:, None]
        p_yes = (states * (holds * (1 - self.e) + (1 - holds) * self.e)).sum(axis=0)
        p_yes = np.clip(p_yes, 1e-12, 1 - 1e-12)
        entropy = lambda p: -(p * np.log(p) + (1 - p) * np.log(1 - p))  # noqa: E731
        mean = float(np.clip((weights * p_yes).sum(), 1e-12, 1 - 1e-12))
        return float(entropy(mean) - (weights * entropy(p_yes)).sum())

    def careless_share(self, weights: Any, careless: float) -> float:
        return float(weights[self.e >= careless].sum())

    def sd(self, weights: Any) -> float:
        mean = float((weights * self.e).sum())
        return float((weights * (self.e - mean) ** 2).sum()) ** 0.5


class CheckPolicy:
    """The `uncertainty` policy, plus check questions while the person is new (module docstring)."""

    name = "check"

    def __init__(self, *, careless: float = 0.2, doubt: float = 0.2, narrow: float = 0.04, max_checks: int = 8,
                 per_place: int = 1, prior_error: float = 0.1, prior_strength: float = 10.0, **kwargs: Any) -> None:
        if not 0.0 < careless < 0.5:
            raise DialogueError(f"careless must be in (0, 0.5), got {careless}")
        if not 0.0 < doubt < 1.0:
            raise DialogueError(f"doubt must be in (0, 1), got {doubt}")
        if narrow <= 0.0 or max_checks < 0 or per_place < 0:
            raise DialogueError("narrow must be > 0, max_checks and per_place >= 0")
        self.inner = UncertaintyPolicy(**kwargs)
        self.thresholds = self.inner.thresholds
        self.seed = self.inner.seed
        self.careless, self.doubt, self.narrow = float(careless), float(doubt), float(narrow)
        self.max_checks, self.per_place = int(max_checks), int(per_place)
        self._posterior = CheckPosterior(prior_error, prior_strength)
        self._pairs: dict[str, list[tuple[str, str]]] = {}  # per new source: the pairs asked (in order)
        self._checks: dict[str, int] = {}
        self._known: set[str] = set()  # sources no longer new
        self._place: tuple[str, int] | None = None  # (context, checks taken at this location)

    def is_new(self, kb: "NormKB", source: str | None) -> bool:
        """Whether `source` is still new (module docstring); settles it for the session once not."""
        return self._new_weights(kb, source) is not None

    def _new_weights(self, kb: "NormKB", source: str | None) -> Any:
        """`source`'s check posterior while they are new, else None (`is_new`)."""
        if source is None or source in self._known:
            return None
        if self._checks.get(source, 0) >= self.max_checks:
            self._settle(source)
            return None
        w = self.weights(kb, source)
        if self._posterior.careless_share(w, self.careless) < self.doubt or self._posterior.sd(w) < self.narrow:
            self._settle(source)
            return None
        return w

    def weights(self, kb: "NormKB", source: str) -> Any:
        """The check posterior of `source`'s e over `CheckPosterior.e`."""
        return self._posterior.posterior(kb.read.tally(), kb.read.estimates(), self._pairs.get(source, ()), source)

    def checks(self, source: str) -> int:
        """How many check questions `source` was asked (natural repeats included)."""
        return self._checks.get(source, 0)

    def _settle(self, source: str) -> None:
        self._known.add(source)
        self._pairs.pop(source, None)

    def next_question(self, kb: "NormKB", context: str, *, asked: Sequence[Question],
                      planned: Sequence[str] = ()) -> Question | None:
        here = [q for q in asked if q.context == context]
        if not here or self._place is None or self._place[0] != context:
            self._place = (context, 0)  # a new location (asked is empty at its first question)
        est = kb.read.estimates()
        source = self.inner.source if self.inner.source is not None else est.latest_source
        pick = self.inner.next_question(kb, context, asked=asked, planned=planned)
        question = pick
        w = self._new_weights(kb, source) if self._place[1] < self.per_place else None
        if w is not None:
            assert source is not None
            repeat = pick is not None and kb.read.has_evidence(context, pick.action, pick.operator)
            if not repeat:
                question = self._check(kb, context, asked, source, w) or pick
            if question is not None and kb.read.has_evidence(context, question.action, question.operator):
                self._checks[source] = self._checks.get(source, 0) + 1
                self._place = (context, self._place[1] + 1)
        if question is not None and source is not None and source not in self._known:
            pairs = self._pairs.setdefault(source, [])
            if (context, question.action) not in pairs:
                pairs.append((context, question.action))
        return question

    def _check(self, kb: "NormKB", context: str, asked: Sequence[Question], source: str,
               w: Any) -> Question | None:
        """The repeat of an answered norm of `context` most informative about e (under the check
        posterior `w`), or None."""
        done = _asked_at(asked, context)
        tally, est = kb.read.tally(), kb.read.estimates()
        best: tuple[float, int, Question] | None = None
        for index, action in enumerate(kb.read.actions):
            ops = tally.pairs.get((context, action))
            if not ops:
                continue
            answered = {op for (op, _, _, _), n in ops.items() if n}
            for family in ("P", "O"):
                if (action, family) in done:
                    continue
                if family == "O":
                    if "O" not in answered:
                        continue
                    operator = "O"
                else:
                    if not answered & {"P", "F"}:
                        continue
                    p, _ = kb.read.primary_intervals(context, action)
                    operator = self.inner._permission_form(p[0] + p[1])
                info = self._posterior.information(tally, est, (context, action), operator, source, w)
                if best is None or info > best[0] + 1e-12:
                    best = (info, index, Question(context, action, operator))
        return None if best is None else best[2]


# registered by name here (checks.py builds on policies.py, never the reverse); the package
# (dialogue/__init__.py) imports this module, so `make_policy("check")` finds it
POLICIES["check"] = CheckPolicy

__all__ = ["CheckPolicy", "CheckPosterior", "GRID"]
