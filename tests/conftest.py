"""Shared fixtures: where the real photos are (../shared/data/scenes)."""

from __future__ import annotations

import logging
import os
import signal
from pathlib import Path
from typing import Iterator

import pytest

#: Under pytest-xdist each worker gets its share of the cores for its math libraries' threads
#: (torch, ONNX Runtime and OpenBLAS read these when they load; the subprocesses a test starts
#: inherit them). Left alone, each of the 2 workers on 2 cores ran 2 threads: 4 threads
#: spinning on 2 cores made a torch test take 3x the CPU (33 s against 11 s).
_WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT") or 0)
if _WORKERS > 1:
    _share = str(max(1, (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
                     // _WORKERS))
    for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_name, _share)


def pytest_configure(config: pytest.Config) -> None:
    """Ctrl-C reaches the tests that send it (to themselves, or to a normbot they started) as at a
    terminal, however pytest was started: a shell starts a background job with SIGINT ignored, and
    Python then installs no KeyboardInterrupt handler, in pytest, its xdist workers and every
    normbot they spawn (an ignored signal stays ignored across exec; a handler does not)."""
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)

SCENES = Path(__file__).resolve().parents[2] / "shared" / "data" / "scenes"


@pytest.fixture(scope="session")
def scenes_dir() -> Path:
    """../shared/data/scenes; skips without it, but fails under CI=true (CI must have the photos)."""
    if not (SCENES / "places365_rooms").is_dir():
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true but the scene photos are missing: {SCENES} (copy shared/ beside the clone)")
        pytest.skip(f"real scene photos not found at {SCENES}")
    return SCENES


@pytest.fixture(scope="session", autouse=True)
def _compiled_networks_cache(tmp_path_factory):
    """Compiled feature networks (perception/compiled.py) go to a folder of the test run, not the
    user's ~/.cache; subprocesses inherit it. Under pytest-xdist (`-n 2`) the workers share one
    folder (the run's root, above each worker's own), so a network is compiled once per run, not
    once per worker; the cache's writes are atomic (a temporary file per process, then
    `os.replace`), so two workers storing the same entry at once is safe."""
    if "NORMBOT_CACHE_DIR" not in os.environ:
        if os.environ.get("PYTEST_XDIST_WORKER"):
            folder = tmp_path_factory.getbasetemp().parent / "normbot-cache"
            folder.mkdir(exist_ok=True)
        else:
            folder = tmp_path_factory.mktemp("normbot-cache")
        os.environ["NORMBOT_CACHE_DIR"] = str(folder)
    yield


@pytest.fixture()
def logs(caplog: pytest.LogCaptureFixture) -> Iterator[pytest.LogCaptureFixture]:
    """Every log record of the web app and of uvicorn (whose loggers do not reach the root's)."""
    uvicorn = logging.getLogger("uvicorn")
    uvicorn.addHandler(caplog.handler)
    caplog.set_level(logging.INFO)
    try:
        yield caplog
    finally:
        uvicorn.removeHandler(caplog.handler)
