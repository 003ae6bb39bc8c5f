"""How quickly the web channel's page sees a question and the robot gets the page's answer.

    python bench/web_latency.py [--questions 200] [--pages 1]

The real server (uvicorn on a free loopback port) with `--pages` event streams open, as that many
browsers would hold them. For each question the agent's side asks (`WebChannel.ask_about`, on a
thread of its own as in `normbot run`), every page's stream receives it, the first page POSTs
"yes" to /api/answer, and the ask returns. Prints the median and 95th percentile of: ask -> the
question on every page's stream; the POST's round trip; POST sent -> the ask returned (what a
tap costs the robot); and the machine.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

import httpx  # noqa: E402

from dialogue import Question, ScriptedChannel  # noqa: E402
from dialogue.web import open_web  # noqa: E402
from knowledge import NormKB  # noqa: E402


class Stream:
    """One page's event stream over a socket; `seen[id]` is when each question id first arrived."""

    def __init__(self, port: int) -> None:
        self.seen: dict[str, float] = {}
        self.changed = threading.Condition()
        self.sock = socket.create_connection(("127.0.0.1", port))
        self.sock.sendall(f"GET /api/events HTTP/1.0\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for raw in self.sock.makefile("rb"):
            line = raw.decode().strip()
            if not line.startswith("data:"):
                continue
            message = json.loads(line[5:])
            q = message["data"] if message["part"] == "question" else None
            if q and q["open"] and q["id"] not in self.seen:
                with self.changed:
                    self.seen[q["id"]] = time.perf_counter()
                    self.changed.notify_all()

    def wait(self, qid: str) -> float:
        with self.changed:
            self.changed.wait_for(lambda: qid in self.seen, timeout=10)
            return self.seen[qid]


def pct(values: list[float], q: float) -> float:
    return sorted(values)[min(len(values) - 1, int(q * len(values)))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--questions", type=int, default=200)
    ap.add_argument("--pages", type=int, default=1)
    args = ap.parse_args()
    kb = NormKB()
    web = open_web(ScriptedChannel(), port=0, keyboard=False, kb=kb, write=lambda text: None)
    streams = [Stream(web.server.port) for _ in range(args.pages)]
    client = httpx.Client(base_url=f"http://127.0.0.1:{web.server.port}")
    shown, round_trip, answered = [], [], []
    question = Question("kitchen", "walk", "P")
    previous = None
    try:
        for _ in range(args.questions):
            done: dict[str, float] = {}
            opened = time.perf_counter()
            # the robot has the answer, then says it is on disk (the dialogue's `recorded`): the 200 waits for it
            asker = threading.Thread(target=lambda: (web.ask_about(question.text, question),
                                                     done.setdefault("t", time.perf_counter()), web.recorded()))
            asker.start()
            while web.board.current is None or web.board.current.id == previous:  # the question is open
                time.sleep(0.0002)
            qid = previous = web.board.current.id
            shown.append(max(s.wait(qid) for s in streams) - opened)
            sent = time.perf_counter()
            assert client.post("/api/answer", json={"id": qid, "reply": "yes"}).status_code == 200
            round_trip.append(time.perf_counter() - sent)
            asker.join()
            answered.append(done["t"] - sent)
    finally:
        client.close()
        web.close()
    print(f"web channel latency, {args.questions} questions, {args.pages} page(s), loopback; {describe()}")
    for name, values in (("ask -> question on every page", shown), ("POST /api/answer round trip", round_trip),
                         ("POST sent -> ask returned", answered)):
        ms = [1000 * v for v in values]
        print(f"  {name:<32} median {statistics.median(ms):6.2f} ms   p95 {pct(ms, 0.95):6.2f} ms")


if __name__ == "__main__":
    main()
