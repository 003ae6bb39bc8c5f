"""Perception: feature extractors, frame sources and CBCL-PR online scene learning.

`import perception` is light (numpy only): torch and cv2 load when an extractor is built or
frames are read. Names are resolved lazily:

    from perception import CBCLPR, UNKNOWN, make_extractor, PanSource
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "CBCLPR": "perception.cbclpr",
    "UNKNOWN": "perception.looking",
    "EXTRACTORS": "perception.extractors",
    "DEFAULT_EXTRACTOR": "perception.extractors",
    "make_extractor": "perception.extractors",
    "SOURCES": "perception.sources",
    "ImageFolderSource": "perception.sources",
    "VideoSource": "perception.sources",
    "WebcamSource": "perception.sources",
    "PanSource": "perception.sources",
    "read_image": "perception.sources",
    "Frame": "perception.types",
    "FrameSource": "perception.types",
    "FeatureExtractor": "perception.types",
    "load_demo_clips": "perception.demo",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'perception' has no attribute {name!r}")
