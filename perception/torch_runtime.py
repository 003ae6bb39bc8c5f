"""A feature network run by torch: `TorchExtractor`, traced and frozen with TorchScript.

What runs the network when `make_extractor(runtime="torch")` is asked for, on a CUDA device,
or where ONNX Runtime is not installed (the default on CPU is perception/onnx_runtime.py, whose
graph is exported from the module `features_module` gives). torch is imported when an extractor
is built, not when this module is imported.
"""

from __future__ import annotations

import logging
import os
import threading
import warnings
from typing import Any, Callable, Sequence

import numpy as np

from normbot.errors import PerceptionError

from .onnx_runtime import cpu_threads
from .spaces import INPUT_SIZE, feature_space, frame_batches, prepare_frame

log = logging.getLogger("normbot.perception")
_threads_lock = threading.Lock()
_threads_set = False


def configure_threads() -> None:
    """One intra-op thread per usable core (torch's default may count hyper-threads or the host's
    cores in a container); respects an explicit OMP_NUM_THREADS. Done once per process."""
    global _threads_set
    import torch

    with _threads_lock:
        if _threads_set:
            return
        if not os.environ.get("OMP_NUM_THREADS"):
            torch.set_num_threads(cpu_threads())
        _threads_set = True


class TorchExtractor:
    """A torch network behind the `FeatureExtractor` protocol: batched `embed(frames)`.

    `features`: "pooled" (the network's `pooled(x)`), "posterior" (sqrt of the softmax of
    `head(pooled)`), or "both" (concatenated, pooled first)."""

    runtime = "torch"

    def __init__(
        self,
        network_name: str,
        network: Any,
        mean: Sequence[float],
        std: Sequence[float],
        device: str = "cpu",
        batch_size: int = 8,
        features: str = "pooled",
        trace: bool = True,
    ) -> None:
        import torch

        self.name = feature_space(network_name, features)
        self.network = network_name
        self.features = features
        self.input_size = int(getattr(network, "input_size", INPUT_SIZE))
        if features != "pooled" and not hasattr(network, "head"):
            raise PerceptionError(f"{network_name} has no classifier head: use features='pooled'")
        n_classes = int(getattr(network, "num_classes", 0))
        self.dimension = {"pooled": network.feature_dim, "posterior": n_classes,
                          "both": network.feature_dim + n_classes}[features]
        self.pooled_dimension = int(network.feature_dim)  # the pooled part's ("both": the first ones)
        self.device = device
        self.batch_size = batch_size
        self.net: Any = network.to(device).eval()  # the torch module (None when read from the compiled cache)
        # traced and frozen (trace=False: eager, for a network about to be exported to ONNX)
        self._forward = _compile(self.net, device, features, self.input_size) if trace else features_module(self.net, features)
        # the per-channel mean and std a batch [n, 3, h, w] of pixels is normalised with
        self.pixel_mean = torch.tensor(mean, dtype=torch.float32, device=device).view(1, 3, 1, 1)
        self.pixel_std = torch.tensor(std, dtype=torch.float32, device=device).view(1, 3, 1, 1)
        self._meta = {"name": self.name, "network": network_name, "features": features, "dimension": self.dimension,
                      "pooled_dimension": self.pooled_dimension, "input_size": self.input_size, "mean": list(mean),
                      "std": list(std), "weights": ""}

    @property
    def weights(self) -> str:
        """The weights file's name and size (`name:size`): with `name`, what fixes the features
        whatever runs the network (FeatureCache keys by it)."""
        return str(self._meta["weights"])

    @weights.setter
    def weights(self, source: str) -> None:
        self._meta["weights"] = source

    def export(self) -> tuple[Any, dict[str, Any]]:
        """(the compiled network, what `compiled` needs besides): what the cache keeps."""
        return self._forward, dict(self._meta)

    @classmethod
    def from_compiled(cls, forward: Any, meta: dict[str, Any], device: str = "cpu", batch_size: int = 8) -> "TorchExtractor":
        """An extractor around a compiled network read back from the cache (compiled.py): no
        network is built, no weights are read, nothing is traced."""
        import torch

        self = cls.__new__(cls)
        self.name, self.network, self.features = meta["name"], meta["network"], meta["features"]
        self.dimension, self.input_size = int(meta["dimension"]), int(meta["input_size"])
        self.pooled_dimension = int(meta["pooled_dimension"])
        self.device, self.batch_size, self._forward, self._meta = device, batch_size, forward, dict(meta)
        self.net = None
        self.pixel_mean = torch.tensor(meta["mean"], dtype=torch.float32, device=device).view(1, 3, 1, 1)
        self.pixel_std = torch.tensor(meta["std"], dtype=torch.float32, device=device).view(1, 3, 1, 1)
        return self

    def prepare(self, image: np.ndarray) -> np.ndarray:
        """Check one frame and resize it to the network's input (spaces.prepare_frame)."""
        return prepare_frame(image, self.input_size, self.name)

    def embed(self, frames: Sequence[np.ndarray]) -> np.ndarray:
        """Feature vectors, float32 [n, dimension], of RGB uint8 frames (any size)."""
        import torch

        if len(frames) == 0:
            return np.zeros((0, self.dimension), dtype=np.float32)
        out = []
        with torch.inference_mode():
            for batch in frame_batches(frames, self.input_size, self.name, self.batch_size):
                x = torch.from_numpy(batch).to(self.device).permute(0, 3, 1, 2).float()
                x = (x - self.pixel_mean) / self.pixel_std
                out.append(self._forward(x).float().cpu().numpy())
        return np.concatenate(out).astype(np.float32, copy=False)

    def __repr__(self) -> str:
        return f"TorchExtractor(name={self.name!r}, dimension={self.dimension}, device={self.device!r})"


def _outputs(net: Any, x: Any, features: str) -> Any:
    """What `features` asks of the network for a normalised batch x."""
    import torch

    pooled = net.pooled(x)
    if features == "pooled":
        return pooled
    posterior = torch.softmax(net.head(pooled), dim=1).sqrt()
    return posterior if features == "posterior" else torch.cat([pooled, posterior], dim=1)


def features_module(network: Any, features: str) -> Any:
    """A torch module giving the network's `features` output for a normalised batch (what is
    traced, and what is exported to ONNX)."""
    import torch

    class _Out(torch.nn.Module):
        def __init__(self, net: Any) -> None:
            super().__init__()
            self.net = net

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return _outputs(self.net, x, features)

    return _Out(network).eval()


def _compile(network: Any, device: str, features: str, size: int) -> Callable[[Any], Any]:
    """The network's `features` output, traced and frozen with TorchScript (batch norm folded
    into the convolutions): about 15 % faster on CPU; falls back to eager mode if tracing fails."""
    import torch

    module = features_module(network, features)
    try:
        with warnings.catch_warnings(), torch.inference_mode():
            warnings.simplefilter("ignore")  # TracerWarnings about the fixed input's padding
            example = torch.zeros(2, 3, size, size, device=device)
            traced = torch.jit.freeze(torch.jit.trace(module, example, check_trace=False))  # no second run to compare
        return traced  # type: ignore[no-any-return]
    except Exception as exc:  # pragma: no cover - TorchScript is optional speed
        log.warning("TorchScript tracing failed (%s): the network runs in eager mode, about 15 %% slower", exc)
        return module
