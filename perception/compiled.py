"""Compiled feature networks kept on disk: a start-up loads the ONNX graph (run by ONNX Runtime,
perception/onnx_runtime.py: the default) or the TorchScript module an earlier run exported,
instead of building the network, reading its weights and tracing it (about 1.3 s for
EfficientNet-Lite2 on 2 cores); an ONNX start-up does not even import torch.

Where: `$NORMBOT_CACHE_DIR`, else `$XDG_CACHE_HOME/normbot`, else `~/.cache/normbot`, in a
`compiled/` folder; `NORMBOT_CACHE_DIR=off` turns the cache off. An entry's key is the weights
file (its absolute path, size and modification time), the network, the features, the device,
the runtime and torch's version (read from its package metadata, without importing it): other
weights, or another torch, make a new entry. Each entry is `<key>.onnx` or `<key>.pt`
(torch.jit.save) and `<key>.json` (what the extractor needs besides: its name, dimension, input
size, mean, std and `weights`, the weights file's name and size), written to temporary files and renamed; a damaged entry is built again.
torch 2.13 marks `torch.jit.save`/`load` deprecated in favour of `torch.export`; the extractor
is TorchScript-traced already (extractors._compile), so the cache keeps that form (moving both to
torch.export is left for when TorchScript goes).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import threading
import warnings
from pathlib import Path
from typing import Any

META_KEYS = {"name", "network", "features", "dimension", "pooled_dimension", "input_size", "mean", "std", "weights"}


def cache_dir() -> Path | None:
    """The folder compiled networks are kept in, or None when the cache is off."""
    env = os.environ.get("NORMBOT_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in ("", "off", "0", "none") else Path(env) / "compiled"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "normbot" / "compiled"


def _torch_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("torch")
    except PackageNotFoundError:
        return "none"


def key(weights: str | os.PathLike[str], network: str, features: str, device: str, runtime: str = "torch") -> str | None:
    """The cache key of one extractor, or None (no cache, or no weights file to key it by)."""
    if cache_dir() is None:
        return None
    try:
        st = os.stat(weights)
    except OSError:
        return None
    parts = [os.path.abspath(weights), str(st.st_size), str(st.st_mtime_ns), network, features, device, _torch_version()]
    if runtime != "torch":  # torch entries keep the keys they had
        parts.append(runtime)
    return hashlib.sha1("\n".join(parts).encode("utf-8")).hexdigest()[:24]


def _meta(file: Path) -> dict[str, Any] | None:
    try:
        info = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) and set(info) == META_KEYS else None


def load_onnx(entry: str | None) -> tuple[Path, dict[str, Any]] | None:
    """(the ONNX graph's path, its metadata) from the cache, or None (not there or damaged)."""
    folder = cache_dir()
    if entry is None or folder is None:
        return None
    graph, meta = folder / f"{entry}.onnx", folder / f"{entry}.json"
    info = _meta(meta) if graph.is_file() and graph.stat().st_size > 0 else None
    return (graph, info) if info is not None else None


#: torch's ONNX exporter is not thread-safe: two threads of one process exporting at once can
#: crash it (a segmentation fault, seen in a fresh-clone CI run where a test built two
#: extractors at once). One export at a time per process; processes use their own temp files.
_EXPORT_LOCK = threading.Lock()


def store_onnx(entry: str | None, forward: Any, meta: dict[str, Any], folder: Path | None = None) -> Path:
    """Export `forward` as `<entry>.onnx` (+ `.json`) into the cache, or into `folder` when
    given (an uncached run's temporary folder); returns the graph's path. Written to temporary
    files and renamed, so a crash never leaves half a graph under the entry's name."""
    from . import onnx_runtime

    folder = folder or cache_dir()
    if folder is None or entry is None:
        raise ValueError("store_onnx: no folder to write to")
    folder.mkdir(parents=True, exist_ok=True)
    mine = f"{os.getpid()}-{threading.get_ident()}"  # a thread's own temporary files
    tmp_graph = folder / f".{entry}.{mine}.onnx"
    tmp_json = folder / f".{entry}.{mine}.json"
    try:
        with _EXPORT_LOCK:
            onnx_runtime.export(forward, tmp_graph, int(meta["input_size"]))
        tmp_json.write_text(json.dumps(meta), encoding="utf-8")
        os.replace(tmp_graph, folder / f"{entry}.onnx")
        os.replace(tmp_json, folder / f"{entry}.json")
    finally:
        for tmp in (tmp_graph, tmp_json):
            with contextlib.suppress(OSError):
                tmp.unlink()
    return folder / f"{entry}.onnx"


def load(entry: str | None, device: str) -> tuple[Any, dict[str, Any]] | None:
    """(the compiled module, its metadata) from the cache, or None (not there, or damaged)."""
    folder = cache_dir()
    if entry is None or folder is None:
        return None
    module, meta = folder / f"{entry}.pt", folder / f"{entry}.json"
    if not (module.is_file() and meta.is_file()):
        return None
    import torch

    info = _meta(meta)
    if info is None:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # TorchScript's; see the module docstring
            forward = torch.jit.load(str(module), map_location=device)
    except (OSError, ValueError, RuntimeError):
        return None  # built again, and stored over it
    return forward.eval(), info


def store(entry: str | None, forward: Any, meta: dict[str, Any]) -> None:
    """Keep a traced module for the next start-up (an eager one, where tracing failed, is not kept).
    A cache that cannot be written is skipped: it is a speed-up, never a requirement."""
    folder = cache_dir()
    if entry is None or folder is None:
        return
    import torch

    if not isinstance(forward, torch.jit.ScriptModule):
        return
    tmp_pt = folder / f".{entry}.{os.getpid()}.pt"
    tmp_json = folder / f".{entry}.{os.getpid()}.json"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            torch.jit.save(forward, str(tmp_pt))
        tmp_json.write_text(json.dumps(meta), encoding="utf-8")
        os.replace(tmp_pt, folder / f"{entry}.pt")
        os.replace(tmp_json, folder / f"{entry}.json")
    except (OSError, RuntimeError):
        for tmp in (tmp_pt, tmp_json):
            with contextlib.suppress(OSError):
                tmp.unlink()


__all__ = ["cache_dir", "key", "load", "load_onnx", "store", "store_onnx"]
