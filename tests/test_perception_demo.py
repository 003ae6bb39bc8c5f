"""The committed demo clips: present, small, well-formed, and learnable without ../shared."""

from __future__ import annotations

import numpy as np

from perception import CBCLPR, UNKNOWN, load_demo_clips
from perception.demo import DEMO_CLIPS
from perception.extractors import DEFAULT_SPACE


def test_demo_clips_shape_and_metadata() -> None:
    clips, meta = load_demo_clips()
    assert DEMO_CLIPS.stat().st_size < 2_500_000
    assert meta["extractor"] == DEFAULT_SPACE and len(meta["categories"]) == 6  # made with the default
    assert set(clips) == {f"{c}/{k}" for c in meta["categories"] for k in range(3)}
    n = meta["sampling"]["frames_per_clip"]
    assert all(v.shape == (n, meta["dimension"]) and np.all(np.isfinite(v)) for v in clips.values())
    photos = [(key.split("/")[0], p) for key, names in meta["clips"].items() for p in names]
    assert len(photos) == len(set(photos)) == 54  # no photo used at two locations


def test_demo_clips_drive_the_model() -> None:
    clips, meta = load_demo_clips()
    model = CBCLPR(seed=0)
    first = meta["categories"][0]
    assert model.predict(clips[f"{first}/0"]) == UNKNOWN
    for cat in meta["categories"]:
        model.learn_many(clips[f"{cat}/0"], cat)
    assert model.classes_ == meta["categories"]
    # a clip the model learned is recognised as itself
    assert model.predict(clips[f"{first}/0"]) == first
