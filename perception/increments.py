"""What each place added to CBCL-PR, kept apart, so that a wrong name can be taken back exactly.

A place's **increment** is what the model learns from its clip, in counts and sums, the frames
gone: the pooled vector, the split-half distance, the spread (for the first clip's threshold) and
the clip's own Agg-Var clusters (counts, means, Welford sums; merged into the class by
`aggvar.merge_clusters`). The **ledger** is the model's history: one record per place learned,
and one per correction, in order, appended, never rewritten:

- `place`: an increment and the label the person told;
- `forget`: the increments of one place id recorded before it are withdrawn;
- `rename`: a label is another name for another (`rename OLD NEW`, `alias A B`): every increment
  told OLD, before or after, counts as NEW;
- `undo`: a correction (or an undo) no longer holds.

The model's state is a function of the ledger's effective history (the increments not withdrawn,
under their corrected labels, in order): `rebuild` recomputes it from the increments, which is
exactly what learning that history from the start would have made (the softmax layer aside, which
is trained once on the pseudo-exemplars of the rebuilt clusters: it labels nothing by default).
A correction costs a replay of the stored increments (linear in places, no frame is needed);
learning one more place only appends one record.

On disk the ledger is a JSON-lines file beside the model (`MODEL.places`), appended and fsynced
before the model that counts it is saved; the model's header keeps how many bytes of it it has
taken in, so a record written by a session killed before its model was saved is ignored and cut
off at the next save. Start-up never reads it: only a correction does.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Hashable, Iterable

import numpy as np

from normbot.errors import PerceptionError

from .aggvar import Clusters, agg_var, merge_clusters
from .calibration import MIN_SPREAD, split_half_distance
from .normalize import l2_normalize

KINDS = ("place", "forget", "rename", "undo")
ASIDE_KEEP = 50  # places kept aside at most (the newest): the model stays bounded


@dataclass
class Increment:
    """One place's increment (see the module docstring), and the label the person told."""

    place: str
    label: Hashable
    pooled: np.ndarray
    half: float | None
    spread: float
    local: Clusters

    def record(self) -> dict[str, Any]:
        """The ledger record (plain JSON; floats round-trip exactly)."""
        return {
            "kind": "place", "place": self.place, "label": self.label, "pooled": self.pooled.tolist(),
            "half": self.half, "spread": self.spread, "centroids": self.local.centroids.tolist(),
            "counts": self.local.counts.tolist(), "m2": self.local.m2.tolist(),
        }

    @classmethod
    def from_record(cls, r: dict[str, Any], dim: int, full: bool) -> "Increment":
        """The increment of a `place` record."""
        m2 = np.asarray(r["m2"], dtype=np.float64).reshape((-1, dim, dim) if full else (-1, dim))
        local = Clusters(np.asarray(r["centroids"], dtype=np.float64).reshape(-1, dim),
                         np.asarray(r["counts"], dtype=np.int64), m2)
        return cls(str(r["place"]), r["label"], np.asarray(r["pooled"], dtype=np.float64),
                   None if r["half"] is None else float(r["half"]), float(r["spread"]), local)


def active(records: list[dict[str, Any]]) -> list[bool]:
    """Which corrections hold: a record holds unless an `undo` of it holds (an undo of an undo
    restores it). Place records always hold (a `forget` withdraws them)."""
    held = [True] * len(records)
    for i in range(len(records) - 1, -1, -1):  # an undo only points back
        r = records[i]
        if r["kind"] == "undo" and held[i]:
            held[int(r["of"])] = False
    return held


def renames(records: list[dict[str, Any]], held: list[bool]) -> list[tuple[Hashable, Hashable]]:
    """The (old, new) names that hold, in the order they were made."""
    return [(r["old"], r["new"]) for r, h in zip(records, held) if h and r["kind"] == "rename"]


def relabel(label: Hashable, names: Iterable[tuple[Hashable, Hashable]]) -> Hashable:
    """A told label under the corrections `names`, applied in order."""
    for old, new in names:
        if label == old:
            label = new
    return label


def effective(records: list[dict[str, Any]]) -> list[tuple[int, dict[str, Any]]]:
    """The place records of the corrected history, with their index: those not withdrawn by a
    `forget` of their place that holds and comes after them."""
    held = active(records)
    out = []
    for i, r in enumerate(records):
        if r["kind"] != "place":
            continue
        if any(h and f["kind"] == "forget" and f["place"] == r["place"] for f, h in zip(records[i + 1:], held[i + 1:])):
            continue
        out.append((i, r))
    return out


def ledger_path(model_path: str | os.PathLike[str]) -> Path:
    """The ledger file of a model file: `MODEL.places` beside it."""
    p = Path(model_path)
    return p.with_name(p.name + ".places")


def read_ledger(file: Path, size: int) -> list[dict[str, Any]]:
    """The first `size` bytes of a ledger file, as records (what the model took in)."""
    if size == 0:
        return []
    try:
        with open(file, "rb") as fh:
            data = fh.read(size)
    except OSError as exc:
        raise PerceptionError(f"{file}: the scene model's place ledger cannot be read ({exc.strerror}); "
                              "without it no place can be forgotten or renamed") from exc
    if len(data) < size:
        raise PerceptionError(f"{file}: the place ledger is shorter ({len(data)} bytes) than the model says "
                              f"({size}); it was cut or replaced: restore it beside the model")
    out = []
    for n, line in enumerate(data.decode("utf-8").splitlines(), 1):
        try:
            r = json.loads(line)
        except ValueError as exc:
            raise PerceptionError(f"{file}: line {n} is not a ledger record ({exc}); restore it from a copy") from exc
        if not isinstance(r, dict) or r.get("kind") not in KINDS:
            raise PerceptionError(f"{file}: line {n} is not a ledger record (kind {r.get('kind')!r})")
        out.append(r)
    return out


def append_ledger(file: Path, size: int, records: list[dict[str, Any]]) -> int:
    """Cut the ledger file to `size` bytes (what the saved model took in: a record of a session
    killed before its model was saved goes), append `records`, fsync; the new size."""
    text = "".join(json.dumps(r, allow_nan=False) + "\n" for r in records).encode("utf-8")
    new = not file.exists()
    if new:  # none yet, or removed by hand: what it held is gone (those places cannot be corrected)
        size = 0
    try:
        with open(file, "r+b" if not new else "wb") as fh:
            fh.truncate(size)
            fh.seek(size)
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        raise PerceptionError(f"{file}: cannot write the scene model's place ledger ({exc.strerror})") from exc
    if new:  # the file's creation, too, survives a power cut
        try:
            fd = os.open(file.parent, os.O_RDONLY)
        except OSError:  # pragma: no cover - a platform without directory fds
            fd = -1
        if fd >= 0:
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
    return size + len(text)


class IncrementLearning:
    """How `CBCLPR` (perception/cbclpr.py) turns a clip into an increment and learns one: a
    mixin, so that learning and replaying a ledger run the very same code; the state is the
    model's."""

    classes_: list[Any]
    aside_: list[tuple[Increment, Hashable]]
    unknown_: Any  # the model's UnknownThreshold (calibration.py)

    def _increment(self, Z: np.ndarray, label: Hashable, place: str | None) -> Increment:
        """A normalised clip's increment: its pooled vector, split-half distance, spread and its
        frames' own Agg-Var clusters (threshold: `cluster_threshold`, else r x its own spread,
        what D0 would be were it the first clip: a function of the clip alone)."""
        pooled = l2_normalize(Z.mean(axis=0))
        spread = float(np.linalg.norm(Z - pooled, axis=1).mean())
        if self.cluster_threshold is not None:
            threshold = float(self.cluster_threshold)
        else:
            threshold = self.unknown_.spread_ratio() * spread if spread > MIN_SPREAD else self.unknown_.fallback()
        local = agg_var(Clusters.empty(self.zdim_, self.covariance == "full"), Z, threshold)
        name = place if place is not None else f"#{self.places_seen_ + 1}"
        return Increment(str(name), label, pooled, split_half_distance(Z), spread, local)

    def _take(self, inc: Increment, label: Hashable) -> bool:
        """Merge an increment into class `label`, or keep it aside (item 3 of issue 32): with
        `aside_gate`, a place of a known class whose pooled clip lies farther than gate x D from
        that class's prototypes waits, unless a place kept aside under the same label agrees
        with it (within D); a later place that agrees with one kept aside brings it in. Whether
        it was merged. The first clip calibrates D0."""
        self.unknown_.start(inc.spread)  # self-calibration from the first clip's spread
        joining: list[tuple[Increment, Hashable]] = []
        if self.aside_gate is not None and label in self.classes_:
            D = self.unknown_.at(inc.half)
            joining = [a for a in self.aside_ if a[1] == label and np.linalg.norm(a[0].pooled - inc.pooled) < D]
            own = self._class_distances(inc.pooled)[self.classes_.index(label)]
            if own > self.aside_gate * D and not joining:
                self.aside_ = (self.aside_ + [(inc, label)])[-ASIDE_KEEP:]
                return False
        self._merge(inc, label)
        for a in joining:
            self.aside_.remove(a)
            self._merge(a[0], label)
        return True

    def _merge(self, inc: Increment, label: Hashable) -> None:
        """Add an increment's counts and sums to class `label` (a new class if need be)."""
        # what the clip said, now that its label is told (rule `told`)
        self.unknown_.observe(inc.pooled, inc.half, label, self.classes_, self.prototypes_)
        if label not in self.classes_:
            self.classes_.append(label)
            self.clusters_.append(Clusters.empty(self.zdim_, self.covariance == "full"))
            self.prototypes_.append(Clusters.empty(self.zdim_, False))
            self.coef_ = np.vstack([self.coef_, np.zeros((1, self.zdim_), np.float32)])
            self.intercept_ = np.append(self.intercept_, np.float32(0.0))
        k = self.classes_.index(label)
        self.unknown_.add_half(inc.half)
        threshold = self.cluster_threshold if self.cluster_threshold is not None else self.unknown_.D0
        self.clusters_[k] = merge_clusters(self.clusters_[k], inc.local, threshold)
        self.prototypes_[k] = agg_var(self.prototypes_[k], inc.pooled[None], self.unknown_.D)
        self._enforce_budget()
        self.unknown_.recalibrate(self.prototypes_)
        self.n_locations_ += 1

