"""What one place costs: extract + predict + learn for a 40-frame clip (issue 17, item 2).

Each way of running the default feature network is timed on the same clips (PanSource over 3
photos of ../shared/data/scenes/places365_rooms; generated photos when it is absent) with a
model that knows 4 categories already (a copy per clip, so every way learns into the same
state):

- `torch`: the TorchScript network (traced and frozen), every frame;
- `torch channels_last`: the same network with channels-last tensors (torch's own means);
- `onnx`: ONNX Runtime on the graph exported from our torch network, every frame;
- `onnx distinct` (the default): ONNX Runtime, each distinct view of the sweep once
  (perception/clips.py: a sweep passes each view twice);
- `onnx int8 distinct` (with --int8): the exported graph with int8 weights
  (onnxruntime.quantization.quantize_dynamic), and its accuracy cost: the features' relative
  error, and `eval scenes` on --int8-tours tours of scene15_indoor against the float graph.

Prints the median and range of each part, per way, and the machine. Run it alone: the figures
are wall-clock seconds on this machine's cores.

Run: python bench/clip_cost.py [--repeats 5] [--int8] [--int8-tours 5]
"""

from __future__ import annotations

import argparse
import copy
import logging
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from machine import describe  # noqa: E402

from perception.cbclpr import CBCLPR  # noqa: E402
from perception.sources import PanSource, list_images  # noqa: E402
from perception.spaces import frame_batches  # noqa: E402

SCENES = ROOT.parent / "shared" / "data" / "scenes"


def clip_photos(n_clips: int, seed: int = 0) -> tuple[list[list[Any]], str]:
    """3 photos of one category per clip, categories in turn (or generated photos)."""
    data = SCENES / "places365_rooms"
    rng = np.random.default_rng(seed)
    if not data.is_dir():
        return ([[rng.integers(0, 255, (256, 256, 3), dtype=np.uint8) for _ in range(3)] for _ in range(n_clips)],
                "generated photos (places365_rooms not found)")
    cats = {p.name: list_images(p) for p in sorted(data.iterdir()) if p.is_dir()}
    names = sorted(cats)
    out = []
    for k in range(n_clips):
        c = cats[names[k % len(names)]]
        out.append([c[i] for i in rng.choice(len(c), 3, replace=False)])
    return out, str(data)


class ChannelsLast:
    """The traced network run with channels-last tensors (torch.channels_last)."""

    def __init__(self, base: Any) -> None:
        import torch

        from perception.extractors import features_module

        self.base = base
        warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
        module = features_module(base.net, base.features).to(memory_format=torch.channels_last)
        example = torch.zeros(1, 3, base.input_size, base.input_size).to(memory_format=torch.channels_last)
        with torch.inference_mode():
            self.forward = torch.jit.freeze(torch.jit.trace(module, example, check_trace=False))

    def embed(self, frames: Sequence[np.ndarray]) -> np.ndarray:
        import torch

        b = self.base
        out = []
        with torch.inference_mode():
            for batch in frame_batches(frames, b.input_size, b.name, b.batch_size):
                x = torch.from_numpy(batch)
                x = ((x.permute(0, 3, 1, 2).float() - b.pixel_mean) / b.pixel_std).contiguous(memory_format=torch.channels_last)
                out.append(self.forward(x).float().numpy())
        return np.concatenate(out)


class Int8:
    """The exported ONNX graph with int8 weights (dynamic quantisation), run by ONNX Runtime."""

    def __init__(self, base: Any, folder: str) -> None:
        from onnxruntime.quantization import QuantType, quantize_dynamic

        from perception.onnx_runtime import OnnxExtractor

        path = Path(folder) / "int8.onnx"
        logging.getLogger().setLevel(logging.ERROR)  # its shape-inference warnings, one per tensor
        quantize_dynamic(str(base.path), str(path), weight_type=QuantType.QUInt8)
        meta = {k: getattr(base, k) for k in ("name", "network", "features", "dimension", "input_size",
                                              "pooled_dimension")}
        meta.update(mean=base.pixel_mean.ravel().tolist(), std=base.pixel_std.ravel().tolist(), weights=base.weights + ":int8")
        self.inner = OnnxExtractor(path, meta)
        self.name, self.dimension, self.weights = self.inner.name, self.inner.dimension, self.inner.weights
        self.size_mb = path.stat().st_size / 1e6, Path(base.path).stat().st_size / 1e6

    def embed(self, frames: Sequence[np.ndarray]) -> np.ndarray:
        return self.inner.embed(frames)


def time_way(name: str, embed: Callable[[list[np.ndarray]], np.ndarray], clips: list[list[np.ndarray]],
             model: CBCLPR) -> dict[str, list[float]]:
    rows: dict[str, list[float]] = {"extract": [], "predict": [], "learn": [], "total": []}
    embed(clips[0][:8])  # warm-up: first runs allocate
    for r, frames in enumerate(clips):
        m = copy.deepcopy(model)
        t0 = time.perf_counter()
        X = embed(frames)
        t1 = time.perf_counter()
        m.predict(X)
        t2 = time.perf_counter()
        m.learn_many(X, f"cat{(4 + r) % 6}")
        t3 = time.perf_counter()
        for k, v in (("extract", t1 - t0), ("predict", t2 - t1), ("learn", t3 - t2), ("total", t3 - t0)):
            rows[k].append(v)
    cells = "  ".join(f"{k} {statistics.median(v):.3f}" for k, v in rows.items())
    print(f"  {name:22s} {cells}   (total min {min(rows['total']):.3f}, max {max(rows['total']):.3f})", flush=True)
    return rows


def int8_accuracy(q: Int8, base: Any, clips: list[list[np.ndarray]], tours: int) -> None:
    from perception.evaluate import EvalConfig, FeatureCache, evaluate_scenes, no_progress

    a, b = base.embed(clips[0]), q.embed(clips[0])
    rel = np.linalg.norm(a - b, axis=1) / np.linalg.norm(a, axis=1)
    print(f"  int8 graph {q.size_mb[0]:.1f} MB (float {q.size_mb[1]:.1f} MB); features' relative error "
          f"median {np.median(rel):.3f}, max {rel.max():.3f}")
    data = SCENES / "scene15_indoor"
    if tours <= 0 or not data.is_dir():
        return
    for label, ext in (("float", base), ("int8", q)):
        t = time.perf_counter()
        r = evaluate_scenes(EvalConfig(data_dir=str(data), tours=tours, seed=0, photos=3, forgetting_check=False),
                            cache=FeatureCache(ext, None), progress=no_progress)
        print(f"  eval scenes scene15_indoor --tours {tours} (P=3, seed 0), {label}: new "
              f"{r['new_category_accuracy']:.3f} known {r['known_category_accuracy']:.3f} min {r['min_new_known']:.3f} "
              f"({time.perf_counter() - t:.0f} s)", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="clips timed per way")
    ap.add_argument("--ways", nargs="*", default=["torch", "torch channels_last", "onnx", "onnx distinct"])
    ap.add_argument("--int8", action="store_true", help="also the int8 graph, with its accuracy cost")
    ap.add_argument("--int8-tours", type=int, default=5, help="eval scenes tours for the int8 accuracy (0: none)")
    args = ap.parse_args()

    from perception.clips import distinct_views, embed_clip
    from perception.extractors import make_extractor
    from perception.onnx_runtime import cpu_threads

    print(describe())
    print(f"cores used: {cpu_threads()}")
    photo_sets, where = clip_photos(4 + args.repeats)
    clips = [[f.image for f in PanSource(p, seed=k).frames()] for k, p in enumerate(photo_sets)]
    onnx = make_extractor(runtime="onnx")
    model = CBCLPR(extractor=onnx.name, seed=0)
    for k in range(4):
        model.learn_many(embed_clip(onnx, clips[k]), f"cat{k}")
    timed = clips[4:]
    views = [len(distinct_views(c)[0]) for c in timed]
    print(f"{onnx.name}: {len(timed)} clips of {len(timed[0])} frames over 3 photos of {where}; "
          f"distinct views per clip {min(views)}-{max(views)}; a model of 4 categories; median s per clip:")
    ways: dict[str, Callable[[list[np.ndarray]], np.ndarray]] = {"onnx": onnx.embed,
                                                               "onnx distinct": lambda f: embed_clip(onnx, f)}
    torch_ext = None
    if any(w.startswith("torch") for w in args.ways):
        torch_ext = make_extractor(runtime="torch", cache=False)
        ways["torch"] = torch_ext.embed
        if "torch channels_last" in args.ways:
            ways["torch channels_last"] = ChannelsLast(torch_ext).embed
    for name in args.ways:
        if name not in ways:
            print(f"  {name}: unknown way; choose from {', '.join(ways)}", file=sys.stderr)
            return 2
        time_way(name, ways[name], timed, model)
    if args.int8:
        with tempfile.TemporaryDirectory() as tmp:
            q = Int8(onnx, tmp)
            time_way("onnx int8 distinct", lambda f: embed_clip(q, f), timed, model)
            int8_accuracy(q, onnx, timed, args.int8_tours)
    return 0


if __name__ == "__main__":
    sys.exit(main())
