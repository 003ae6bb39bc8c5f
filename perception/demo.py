"""The committed demo clips (scenarios/data/demo_clips.npz): features without the photos."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from normbot.errors import PerceptionError

DEMO_CLIPS = Path(__file__).resolve().parents[1] / "scenarios" / "data" / "demo_clips.npz"


def load_demo_clips(path: str | Path = DEMO_CLIPS) -> tuple[dict[str, np.ndarray], dict]:
    """The clips {"<category>/<k>": float32 [n_frames, dimension]} and their metadata (the .json,
    whose `extractor` names the feature space they were made in)."""
    p = Path(path)
    meta_path = p.with_suffix(".json")
    if not p.is_file() or not meta_path.is_file():
        raise PerceptionError(f"{p}: demo clips (or {meta_path.name}) missing; build them with bench/make_demo_clips.py")
    with np.load(p, allow_pickle=False) as z:
        clips = {k: z[k].astype(np.float32) for k in z.files}
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    return clips, meta
