"""Build scenarios/data/demo_clips.npz (+ .json): precomputed clip features for `normbot demo`.

The demo must not read ../shared at run time, so the features are committed (the photos are
not). For each of the 6 places365_rooms categories, 3 locations; each location is a PanSource
clip (20 s, 2 frames/s, 320x240) over 3 distinct photos of the category (no photo is used twice),
embedded with the default extractor (`perception.extractors.DEFAULT_SPACE`, or --extractor),
stored float16 as "<category>/<k>" -> [n_frames, dimension]. If the file would pass 2.5 MB,
frames are thinned (every other one) until it fits.

Run: python bench/make_demo_clips.py [--data ../shared/data/scenes/places365_rooms] [--seed 0]
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from normbot.fileio import atomic_write  # noqa: E402
from perception.extractors import DEFAULT_SPACE, make_extractor  # noqa: E402
from perception.sources import PanSource, list_images  # noqa: E402

MAX_BYTES = 2_500_000


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT.parent / "shared/data/scenes/places365_rooms"))
    ap.add_argument("--out", default=str(ROOT / "scenarios/data/demo_clips.npz"))
    ap.add_argument("--locations", type=int, default=3)
    ap.add_argument("--photos", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--extractor", default=DEFAULT_SPACE, help="feature space (network[_features])")
    args = ap.parse_args()
    data = Path(args.data)
    rng = np.random.default_rng(args.seed)
    ext = make_extractor(args.extractor)
    clips: dict[str, np.ndarray] = {}
    meta_clips: dict[str, list[str]] = {}
    cats = sorted(p.name for p in data.iterdir() if p.is_dir())
    t0 = time.perf_counter()
    src = PanSource([])
    for cat in cats:
        photos = list_images(data / cat)
        pick = rng.choice(len(photos), args.locations * args.photos, replace=False)
        for k in range(args.locations):
            chosen = [photos[i] for i in pick[k * args.photos : (k + 1) * args.photos]]
            frames = [f.image for f in PanSource(chosen, seed=args.seed).frames()]
            clips[f"{cat}/{k}"] = ext.embed(frames).astype(np.float16)
            meta_clips[f"{cat}/{k}"] = [p.name for p in chosen]
    step = 1
    while True:
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k: v[::step] for k, v in clips.items()})
        if buf.tell() <= MAX_BYTES:
            break
        step *= 2
    n_frames = len(next(iter(clips.values()))[::step])
    with atomic_write(args.out, "wb") as fh:
        fh.write(buf.getvalue())
    meta = {
        "schema_version": 1,
        "extractor": ext.name,
        "dimension": ext.dimension,
        "dtype": "float16",
        "dataset": "places365_rooms (see ../shared/data/scenes/MANIFEST.csv for the photos' sources)",
        "categories": cats,
        "locations_per_category": args.locations,
        "photos_per_location": args.photos,
        "sampling": {"source": "pan", "duration_s": src.duration_s, "fps": src.fps / step,
                     "size": list(src.size), "frames_per_clip": n_frames, "seed": args.seed},
        "keys": "<category>/<k> -> [frames_per_clip, dimension]",
        "clips": meta_clips,
        "made_by": "bench/make_demo_clips.py",
    }
    with atomic_write(Path(args.out).with_suffix(".json"), "w") as fh:
        json.dump(meta, fh, indent=1)
        fh.write("\n")
    print(f"{len(clips)} clips x {n_frames} frames -> {args.out} ({buf.tell() / 1e6:.2f} MB) in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
