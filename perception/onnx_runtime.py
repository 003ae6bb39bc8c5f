"""The feature networks run by ONNX Runtime: the default on CPU (docs/perception.md).

Why: on 2 cores ONNX Runtime embeds a 40-frame clip of EfficientNet-Lite2 as fast as the traced
TorchScript network when the machine is quiet, and about 3x faster when another CPU-heavy
process runs (torch's OpenMP threads wait for each other when they lose their core). And once
the network is exported, a start-up needs neither torch (1.2 s to import) nor the weights: the
`.onnx` file in the compiled-network cache (perception/compiled.py) is all it reads.

The graph is exported from our own torch network (`export`, torch's TorchScript-based exporter,
opset 17, a dynamic batch), so the features are torch's to within float rounding (a test holds
them within 1e-4). Preprocessing is done in numpy with the same arithmetic as `TorchExtractor`:
resize to the input size, `(x - mean) / std`, channels first.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from normbot.errors import PerceptionError

from .spaces import frame_batches, prepare_frame

OPSET = 17


def available() -> bool:
    """Whether onnxruntime can be imported here (without importing it when it cannot)."""
    import importlib.util

    return importlib.util.find_spec("onnxruntime") is not None


def export(forward: Any, path: str | os.PathLike[str], input_size: int) -> None:
    """Write `forward` (a torch module taking a normalised [n, 3, s, s] batch) as an ONNX graph
    with a dynamic batch size to `path`."""
    import torch

    example = torch.zeros(2, 3, input_size, input_size)
    with warnings.catch_warnings(), torch.inference_mode():
        warnings.simplefilter("ignore")  # TracerWarnings about the fixed input's padding
        torch.onnx.export(
            forward, (example,), str(path), input_names=["x"], output_names=["features"],
            dynamic_axes={"x": {0: "batch"}, "features": {0: "batch"}}, opset_version=OPSET, dynamo=False,
            do_constant_folding=False,  # ONNX Runtime folds them when it loads the graph
        )


def cpu_threads() -> int:
    """The CPU cores this process may use (its affinity set): the network's intra-op threads."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class OnnxExtractor:
    """A feature network run by ONNX Runtime behind the `FeatureExtractor` protocol: batched
    `embed(frames)`, with the same `name`, `dimension`, `pooled_dimension` and `input_size` as the
    `TorchExtractor` it was exported from (`meta`)."""

    runtime = "onnx"

    def __init__(self, path: str | os.PathLike[str], meta: dict[str, Any], batch_size: int = 20) -> None:
        import onnxruntime as ort

        self.path = Path(path)
        self.name, self.network, self.features = meta["name"], meta["network"], meta["features"]
        self.dimension, self.input_size = int(meta["dimension"]), int(meta["input_size"])
        self.pooled_dimension = int(meta["pooled_dimension"])
        self.weights = str(meta["weights"])  # the weights file's name and size (see TorchExtractor.weights)
        self.device = "cpu"
        self.batch_size = batch_size
        # the per-channel mean and std a batch [n, h, w, 3] of pixels is normalised with
        self.pixel_mean = np.asarray(meta["mean"], dtype=np.float32).reshape(1, 1, 1, 3)
        self.pixel_std = np.asarray(meta["std"], dtype=np.float32).reshape(1, 1, 1, 3)
        options = ort.SessionOptions()
        threads = int(os.environ.get("OMP_NUM_THREADS") or 0) or cpu_threads()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        options.log_severity_level = 3  # errors only: its warnings are about its own graph rewrites
        try:
            self._session = ort.InferenceSession(str(self.path), options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own Fail/InvalidGraph classes
            raise PerceptionError(f"{self.path}: ONNX Runtime cannot load this graph ({exc})") from exc

    def prepare(self, image: np.ndarray) -> np.ndarray:
        """Check one frame and resize it to the network's input (spaces.prepare_frame)."""
        return prepare_frame(image, self.input_size, self.name)

    def embed(self, frames: Sequence[np.ndarray]) -> np.ndarray:
        """Feature vectors, float32 [n, dimension], of RGB uint8 frames (any size)."""
        if len(frames) == 0:
            return np.zeros((0, self.dimension), dtype=np.float32)
        out = []
        for batch in frame_batches(frames, self.input_size, self.name, self.batch_size):
            x = np.ascontiguousarray(((batch.astype(np.float32) - self.pixel_mean) / self.pixel_std).transpose(0, 3, 1, 2))
            out.append(self._session.run(None, {"x": x})[0])
        return np.concatenate(out).astype(np.float32, copy=False)

    def __repr__(self) -> str:
        return f"OnnxExtractor(name={self.name!r}, dimension={self.dimension}, path={str(self.path)!r})"


__all__ = ["OnnxExtractor", "available", "export"]
