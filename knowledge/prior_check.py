"""How often a prior from the other contexts would have been right: a per-norm reliability.

The prior of a new context is a mixture of the known contexts' norms (knowledge/prior.py). How far
to trust it differs by action: every room allows walking, few agree about the camera. `Checks`
measures it on the contexts already known, leave one context out: for each known context k of a
sample (the `sample` most recently first seen, the new context left out), the prior k would get
from the others (the base rate: every other context of the sample alike), and whether its lean
agrees with k's own answers. (Weighing the others by k's own other answers as well, as a new
place's row is once it has answers, was tried: k's ten or so answers pick neighbours far more
sharply than a new place's first one or two do, so that check measured another prior than the
one used; on paper_contexts it put talkLoudly's r at 0.28 and turned right decisions uncertain.)

Per (action, operator) it keeps the checks n, the right leans and the masses claimed (the
mixture's mass on its lean side, before any discount), and gives

    acc = (right + strength * start) / (n + strength)          the leans' accuracy (Beta mean)
    low = acc - z * sqrt(acc * (1 - acc) / (n + strength + 1))  one posterior sd below it (z = 1)
    r   = low * (n + strength) / (claimed + strength),          at most `cap`

the accuracy's lower bound over the claimed confidence, with `strength` (4) pseudo-checks at
`start` (0.7, the base rate's discount before anything is measured): at z = 0 it is the mean,
(right + strength * start) / (claimed + strength). A prior whose leans were right as often as
its masses claim keeps most of its masses (never certain: at most `cap`); one that was wrong
half the time it claimed 0.9 is discounted below any `allow_bel`. The lower bound is the check's
own sample size speaking (the error rates' `estimator.cautious` takes the same one sd): four
known places that all allow the camera were right in all four leave-one-out checks, and the
mean made that r 0.86 (Bel 0.83, past watch's 0.75); but four agreeing checks are little
evidence (Laplace's rule gives a fifth place the same lean 5 times in 6), and on
paper_contexts the one place where the four others agree about the camera or quiet talk is the
exception (the bathroom, the library). The bound gives r 0.74 there (Bel 0.72: below 0.75, above
walk's and listen's 0.6), and 0.87 once eleven agree. The permission P is checked on its lean;
the obligation O on its "not required" mass only (all the prior ever gives O).

Flat: a known context's check is kept with a signature of its own norms (their intervals to
0.05) and of the sample it was checked against, and redone only when that changed;
a row costs the signatures of at most `sample` contexts, plus the checks of those whose answers
changed since (each against at most `sample` others).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

from .deontic import PRIMARY

if TYPE_CHECKING:  # a lower module, for the annotations only
    from .view import NormView

NormId = tuple[str, str]  # (action, primary operator)


@dataclass
class Checks:
    """Leave-one-context-out checks of the prior on the known contexts (module docstring)."""

    sample: int = 32
    strength: float = 4.0
    start: float = 0.7
    cap: float = 0.95
    agree: float = 0.8
    min_support: int = 2
    z: float = 1.0  # posterior sds below the mean accuracy (0: the mean, the checks' first form)
    # context -> (signature, {(action, op): (right, claimed)})
    _done: dict[str, tuple[Any, dict[NormId, tuple[float, float]]]] = field(
        default_factory=dict, repr=False, compare=False)

    def sample_of(self, contexts: list[str], norms: Mapping[Any, Any], actions: tuple[str, ...], new: str) -> list[str]:
        """The known contexts checked: the `sample` most recently first seen with norms, `new` left out."""
        out: list[str] = []
        for c in reversed(contexts):
            if c != new and any((c, a, op) in norms for a in actions for op in PRIMARY):
                out.append(c)
                if len(out) >= self.sample:
                    break
        return out

    def reliabilities(self, view: "NormView", contexts: list[str], actions: tuple[str, ...],
                      new: str) -> dict[NormId, float]:
        """{(action, op): r} from the checks of the sample (module docstring): the acting side's
        discount, `z` sds below the mean accuracy."""
        return {norm: low for norm, (low, _) in self.bounds(view, contexts, actions, new).items()}

    def bounds(self, view: "NormView", contexts: list[str], actions: tuple[str, ...],
               new: str) -> dict[NormId, tuple[float, float]]:
        """{(action, op): (r at `z` sds below the mean accuracy, r at the mean)}: the first
        discounts what would let the robot act (the mass on permitted), the second what makes it
        refrain (the mass on forbidden; refraining needs less certainty than acting)."""
        norms = view.norms
        sample = self.sample_of(contexts, norms, actions, new)
        names = tuple(sample)
        sigs = {c: self._signature(view, c, actions) for c in sample}
        right: dict[NormId, float] = {}
        claimed: dict[NormId, float] = {}
        count: dict[NormId, int] = {}
        for k in sample:
            key = (sigs[k], names)
            kept = self._done.get(k)
            if kept is None or kept[0] != key:
                kept = self._done[k] = (key, self._check(view, k, [c for c in sample if c != k], actions))
            for norm, (ok, said) in kept[1].items():
                right[norm] = right.get(norm, 0.0) + ok
                claimed[norm] = claimed.get(norm, 0.0) + said
                count[norm] = count.get(norm, 0) + 1
        if len(self._done) > 4 * self.sample:  # forget contexts that left the sample: bounded memory
            for c in [c for c in self._done if c not in sigs]:
                del self._done[c]
        out = {}
        for a in actions:
            for op in PRIMARY:
                seen = (right.get((a, op), 0.0), claimed.get((a, op), 0.0), count.get((a, op), 0))
                out[(a, op)] = (self.rate(*seen), self.rate(*seen, z=0.0))
        return out

    def rate(self, right: float, claimed: float, n: int, z: float | None = None) -> float:
        """The discount r from `n` checks, `right` of them right, claiming `claimed` in all: the
        leans' accuracy `z` (default `self.z`) posterior sds below its mean, over the claimed
        confidence, capped."""
        z = self.z if z is None else z
        s = self.strength
        acc = (right + s * self.start) / (n + s)
        low = max(0.0, acc - z * (acc * (1.0 - acc) / (n + s + 1.0)) ** 0.5)
        return min(self.cap, low * (n + s) / (claimed + s))

    @staticmethod
    def _signature(view: "NormView", c: str, actions: tuple[str, ...]) -> tuple[Any, ...]:
        """c's norms to 0.05 (an interval moves across its lean's side only by moving)."""
        norms = view.norms
        out = []
        for a in actions:
            for op in PRIMARY:
                iv = norms.get((c, a, op))
                out.append(None if iv is None else (round(iv[0] * 20), round(iv[1] * 20)))
        return tuple(out)

    def _check(self, view: "NormView", k: str, others: list[str],
               actions: tuple[str, ...]) -> dict[NormId, tuple[float, float]]:
        """k's base-rate prior from `others` per norm: (1 if its lean was k's, the mass it claimed)."""
        norms = view.norms
        out: dict[NormId, tuple[float, float]] = {}
        if len(others) < self.min_support:
            return out
        own = {(a, op): view.lean((k, a, op)) for a in actions for op in PRIMARY}
        w = 1.0 / len(others)
        for a in actions:
            for op in PRIMARY:
                truth = own[(a, op)]
                if not truth:
                    continue
                yes = no = 0.0
                support = 0
                for c in others:
                    iv = norms.get((c, a, op))
                    if iv is not None:
                        yes += w * iv[0]
                        no += w * (1.0 - iv[1])
                        support += 1
                if support < self.min_support:
                    continue
                if op == "O":  # the prior gives O only its "not required" mass
                    if no > 0.0:
                        out[(a, op)] = (float(truth < 0), no)
                    continue
                if abs(yes - no) < 1e-9:
                    continue  # no lean, no claim
                out[(a, op)] = (float((1 if yes > no else -1) == truth), max(yes, no))
        return out


__all__ = ["Checks"]
