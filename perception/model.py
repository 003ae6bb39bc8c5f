"""The `SceneModel` Protocol: what the behaviour loop needs from an online scene learner.

CBCL-PR (`perception.cbclpr.CBCLPR`) is the built-in one. The agent asks a model for a clip's
evidence (a category or UNKNOWN, its distance and the belief), teaches it one place's clip under
its confirmed label, and saves it (at a session's first save, then after each place it learns).
"""

from __future__ import annotations

from typing import Any, Hashable, Protocol, runtime_checkable

from .looking import ClipEvidence

# A "yes" to the robot's own guess is asked about once more when the guess was within this x D of
# being called new (`LearnsPlaces.doubt`'s guess_margin; CBCLPR: perception/corrections.py). The
# agent and `eval scenes --label-noise` use it by default; 0 turns it off. Why this value: the
# measured trade-off of docs/BENCHMARKS.md (issue 32), "The guess doubt by default".
GUESS_MARGIN = 0.15


@runtime_checkable
class SceneModel(Protocol):
    """An online scene-category learner that learns one clip (one place) at a time."""

    @property
    def is_fitted(self) -> bool:
        """Whether at least one place has been learned."""

    def evidence(self, X: Any) -> ClipEvidence:
        """What the clip `X` (float32 [n, dim] features) says: prediction, distance, threshold, belief."""

    def learn_many(self, X: Any, label: Hashable) -> Any:
        """Learn the clip `X` as one place of the category `label`."""

    def save(self, path: str) -> None:
        """Write the model to `path` atomically (.npz, no pickle)."""


@runtime_checkable
class LearnsPlaces(Protocol):
    """A scene model that keeps each place's increment under its id (so it can be forgotten) and
    can doubt a told label that contradicts what it sees (issue 32; CBCL-PR does both)."""

    def learn_many(self, X: Any, label: Hashable, *, place: str | None = None) -> Any:
        """Learn the clip `X` as the place `place` of the category `label`."""

    def canonical(self, label: Hashable) -> Hashable:
        """The class a told label is learned under (a renamed or aliased name corrected)."""

    def doubt(self, X: Any, label: Hashable, *, guess_margin: float | None = None) -> Any:
        """Why the told `label` contradicts the clip (`LabelDoubt`: `looks_like`), or None;
        `guess_margin` m: `label` was the model's own guess, doubted when a near thing."""
