"""What one place costs the web page as the places the robot knows grow (flat in history): the
norm table it sends at every question (dialogue/web/summary.table_view) and the learning curve's
settled share after each place (agent/webview.settled_share), on a KB just loaded, as a session
has it; and the count of norms known that a web session takes at its start and end
(agent/webview.norms_known).

    python bench/page_cost.py [--contexts 100 1000 5000] [--repeat 5]

For each size a KB of 3 answers per context from three people (bench/answer_cost.py's `build`)
is saved, then each figure is timed in a fresh process (load, then the call: its first time, and
its median over `--repeat` more, wall seconds). To compare two versions, run it in both checkouts.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
from answer_cost import build  # noqa: E402
from machine import describe  # noqa: E402

_RUN = """
import json, statistics, sys, time
from knowledge import NormKB
from agent.webview import norms_known, settled_share
from dialogue.web.summary import table_view
kb = NormKB.load(sys.argv[1])
here = kb.read.contexts[len(kb.read.contexts) // 2]
out = {}
for name, call in (("table", lambda: table_view(kb)), ("settled", lambda: settled_share(kb)),
                   ("norms_known", lambda: norms_known(kb))):
    t = time.perf_counter(); call(); first = time.perf_counter() - t
    runs = []
    for _ in range(int(sys.argv[2])):
        t = time.perf_counter(); call(); runs.append(time.perf_counter() - t)
    out[name] = (first, statistics.median(runs))
print(json.dumps(out))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--contexts", type=int, nargs="+", default=[100, 1000, 5000])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(describe())
    print("| places | norm table s: first (then) | settled share s: first (then) | norms known s: first (then) |")
    print("| --- | --- | --- | --- |")
    for n in args.contexts:
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "kb.yaml"
            build(3 * n, n).save(path)
            got = json.loads(subprocess.run([sys.executable, "-c", _RUN, str(path), str(args.repeat)], check=True,
                                            capture_output=True, text=True, cwd=ROOT).stdout)
            cells = " | ".join(f"{got[k][0]:.3f} ({got[k][1]:.3f})" for k in ("table", "settled", "norms_known"))
            print(f"| {n:,} | {cells} |", flush=True)


if __name__ == "__main__":
    main()
