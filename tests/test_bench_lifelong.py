"""bench/lifelong.py keeps working: a tiny long use (the figures themselves are in docs/BENCHMARKS.md)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_lifelong_bench_runs_and_reports_every_checkpoint(tmp_path):
    out = tmp_path / "rows.json"
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "lifelong.py"), "--locations", "90", "--contexts", "8",
                        "--checkpoints", "40", "90", "--window", "4", "--dim", "16", "--json", str(out),
                        "--state", str(tmp_path / "state")], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rows = json.loads(out.read_text())
    assert [row["locations"] for row in rows] == [40, 90]
    assert rows[-1]["answers"] == 3 * 90 and 0.0 <= rows[-1]["accuracy"] <= 1.0
    assert set(rows[-1]["sizes_mb"]) == {"kb.yaml", "evidence log", "model.npz", "events.jsonl", "transcript.jsonl",
                                         "session.json"}
    assert "| 90 | 270 |" in r.stdout  # the table, one row per checkpoint
