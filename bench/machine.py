"""What machine a benchmark ran on, printed at the top of every bench script's output."""

from __future__ import annotations

import os
import platform
import sys


def describe() -> str:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"machine: {cpu or 'unknown cpu'}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {sys.version.split()[0]}")


def header(*columns: str) -> str:
    """A Markdown table's first two lines, for the columns named."""
    return "| " + " | ".join(columns) + " |\n|" + " --- |" * len(columns)
