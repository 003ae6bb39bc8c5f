"""A saved KB as the files it is: for tests that compare two saves."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

#: libyaml's safe loader where PyYAML has it (as normbot's own reads), else the pure-Python one:
#: the same data, read many times faster (the state machines compare thousands of saves)
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def saved(path: Path) -> tuple[str, bytes]:
    """(the snapshot's text with its log's name and its seal, which hashes that name, left out,
    the evidence log's bytes): two saves of the same KB to different paths give the same pair."""
    text = path.read_text()
    log = path.with_name(yaml.load(text, Loader=SAFE_LOADER)["log"]["file"])
    text = re.sub(r"^# sha256 [0-9a-f]{64}$", "# sha256 SEAL", text, flags=re.M)
    return re.sub(r"file: \S+\.log,", "file: LOG,", text), log.read_bytes()


def log_lines(path: Path) -> list[str]:
    """The evidence log's lines of the KB saved at `path`."""
    return saved(path)[1].decode().splitlines()
