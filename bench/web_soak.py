"""A long tour answered entirely on the page: no answer lost or doubled, every 200 durable, memory flat.

    python bench/web_soak.py [--duration 600] [--pages 5] [--rate 10] [--contexts 20] [--json FILE]

The robot's side is `normbot run`'s, in this process: the agent's loop (agent.loop.Agent) with a
state folder (the KB writes ahead: every answer fsynced in its evidence log before the page gets
its 200), the web channel on a free loopback port, and the page's view of the agent
(agent.webview.WebView: decisions, norm table, learning curve, summary). The tour goes through
`--contexts` of the indoor room types (dialogue/room_types.txt) again and again; at each place the robot says
what it thinks the place is ("I think this is a kitchen. Am I right?") and asks three norm
questions, for as long as `--duration` lasts.

`--pages` pages, in a process of their own (their memory is not the robot's), each hold the
event stream open as a browser does and answer every open question as it arrives; all of them
answer each question, at most `--rate` questions a second in all, so each question is a race the
board must settle (one 200, the others 409). After each 200 for a norm answer the page checks
that the evidence log on disk has grown (durable before acknowledged).

At the end the KB is read back from disk and compared with what the pages were told: every
question taken (one 200 each) is in the evidence log once, in order, with the reply that won;
none is missing, none is there twice. The robot's resident memory (RSS) is sampled every
`--sample` seconds. Prints the figures and the machine; exit status 1 when an answer was lost,
doubled or acknowledged before it was on disk.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Iterator

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402

REPLIES = ("yes", "no", "I don't know")


def rss_mb(pid: int | None = None) -> float:
    """Resident memory of a process (this one by default), in MiB, from /proc."""
    with open(f"/proc/{pid or 'self'}/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


# -- the pages (a process of their own) -----------------------------------------------------------
class Pacer:
    """At most `rate` questions a second in all: each question's answers wait for its slot."""

    def __init__(self, rate: float) -> None:
        self.gap, self.lock, self.slots, self.last = 1.0 / rate, threading.Lock(), {}, 0.0

    def slot(self, qid: str) -> float:
        with self.lock:
            if qid not in self.slots:
                self.last = self.slots[qid] = max(time.monotonic(), self.last + self.gap)
                if len(self.slots) > 64:  # only the latest questions are answered
                    for old in list(self.slots)[:-32]:
                        del self.slots[old]
            return self.slots[qid]


def page(n: int, port: int, log_glob: str, pacer: Pacer, out: list[dict[str, Any]], errors: list[str]) -> None:
    """One page: reads the event stream, answers each new open question once (POST /api/answer)."""
    import glob
    import http.client
    import random

    rng = random.Random(n)
    client = f"page-{n}"
    answered: set[str] = set()
    last_size = [0]
    sock = socket.create_connection(("127.0.0.1", port))
    sock.sendall(f"GET /api/events HTTP/1.0\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())  # 1.0: not chunked
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)

    def post(q: dict[str, Any]) -> None:
        about = q.get("about") or {}
        if about.get("type") == "scene":  # the robot's guess is right (the tour's places are what it thinks)
            reply = "yes" if q["kind"] == "yesno" else str(about.get("label") or "kitchen")
        else:
            reply = rng.choice(REPLIES)
        body = json.dumps({"id": q["id"], "reply": reply, "client": client})
        conn.request("POST", "/api/answer", body, {"Content-Type": "application/json", "Host": f"127.0.0.1:{port}"})
        response = conn.getresponse()
        data = json.loads(response.read() or b"{}")
        if response.status == 200:
            if about.get("type") == "norm":  # durable before acknowledged: on disk before this 200
                files = glob.glob(log_glob)
                size = max((os.path.getsize(f) for f in files), default=0)
                if size <= last_size[0]:
                    errors.append(f"{q['id']}: 200 while the evidence log had not grown ({size} bytes)")
                last_size[0] = size
            out.append({"id": q["id"], "reply": reply, "about": about, "page": n})
        elif response.status == 202:
            errors.append(f"{q['id']}: 202 (taken, not recorded within the settle time)")
        elif response.status != 409:
            errors.append(f"{q['id']}: {response.status} {data}")

    for raw in sock.makefile("rb"):
        line = raw.decode().strip()
        if not line.startswith("data:"):
            continue
        message = json.loads(line[5:])
        if message["part"] == "end":
            break
        q = message["data"] if message["part"] == "question" else None
        if not q or not q["open"] or q["id"] in answered:
            continue
        answered.add(q["id"])
        if len(answered) > 64:
            answered = set(list(answered)[-32:])
        wait = pacer.slot(q["id"]) - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        try:
            post(q)
        except (OSError, http.client.HTTPException) as exc:
            errors.append(f"{q['id']}: {exc}")
            conn.close()
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    sock.close()


def pages_main(pages: int, port: int, log_glob: str, rate: float, results: Any) -> None:
    """The pages' process: `pages` threads; puts {"taken": [...], "errors": [...]} on `results`."""
    pacer, taken, errors = Pacer(rate), [], []
    threads = [threading.Thread(target=page, args=(n, port, log_glob, pacer, taken, errors), daemon=True)
               for n in range(pages)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    results.put({"taken": taken, "errors": errors})


# -- the robot's side ---------------------------------------------------------------------------
class Rotating:
    """A question policy that asks each place three norms, rotating over every (action, operator)
    pair, so a context visited again is asked again (answers pile up as in a long use)."""

    name = "rotating"

    def __init__(self, actions: tuple[str, ...]) -> None:
        self.pairs = [(a, op) for op in ("P", "O") for a in actions]
        self.turn = 0

    def next_question(self, kb: Any, context: str, *, asked: Any, planned: Any = ()) -> Any:
        from dialogue import Question

        for _ in range(len(self.pairs)):
            action, op = self.pairs[self.turn % len(self.pairs)]
            self.turn += 1
            q = Question(context, action, op)
            if q not in asked:
                return q
        return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=600.0, help="seconds of touring (default 600)")
    ap.add_argument("--pages", type=int, default=5, help="pages open at once (default 5)")
    ap.add_argument("--rate", type=float, default=10.0, help="answers a second, at most (default 10)")
    ap.add_argument("--contexts", type=int, default=20,
                    help="how many room types the tour goes round (default 20: a home's or an office floor's; "
                         "161: all of dialogue/room_types.txt, a page with a large norm table)")
    ap.add_argument("--sample", type=float, default=10.0, help="seconds between memory samples (default 10)")
    ap.add_argument("--state", type=Path, help="the session's state folder (default: a temporary one)")
    ap.add_argument("--json", type=Path, help="also write the figures here")
    args = ap.parse_args(argv)

    from agent.loop import Agent, AgentConfig, Visit
    from agent.session import Place, Session
    from agent.state import StateDir
    from agent.webview import WebView
    from dialogue.answers import Reply, parse_reply
    from dialogue.web import open_web
    from dialogue.web.summary import room_types
    from knowledge import PEPPER_ACTIONS, NormKB
    from dialogue.labels import normalise_label

    print(describe())
    tmp = tempfile.TemporaryDirectory(prefix="normbot-soak-") if args.state is None else None
    folder = args.state or Path(tmp.name) / "session"  # type: ignore[union-attr]
    rooms = [normalise_label(r) for r in room_types()][: max(1, args.contexts)]
    web = open_web(port=0, keyboard=False, write=lambda text: None)
    results: Any = mp.get_context("spawn").Queue()
    with StateDir(folder) as state:
        kb = state.load_kb("adaptive")
        for action in PEPPER_ACTIONS:
            if action not in kb.read.actions:
                kb.add_action(action)
        view = WebView(web.page, kb, questions=lambda: web.channel.answered)
        agent = Agent(None, web, kb, Rotating(tuple(kb.read.actions)), config=AgentConfig(budget=3), state=state,
                      notify=lambda text: None)
        pages = mp.get_context("spawn").Process(
            target=pages_main, args=(args.pages, web.server.port, str(folder / "kb.yaml.*.log"), args.rate, results))
        pages.start()
        while web.view.watchers < args.pages:
            time.sleep(0.05)
        samples: list[tuple[float, float]] = []
        t0 = time.monotonic()
        stop_sampling = threading.Event()

        def sample() -> None:
            while True:
                samples.append((time.monotonic() - t0, rss_mb()))
                if stop_sampling.wait(args.sample):
                    samples.append((time.monotonic() - t0, rss_mb()))
                    return

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        places = 0

        def tour() -> Iterator[Place]:  # places until the soak's time is up
            nonlocal places
            while time.monotonic() - t0 < args.duration:
                context = rooms[places % len(rooms)]
                yield Place(Visit(f"{places + 1:05d}-{context}", belief={context: 1.0}))
                places += 1

        try:
            Session(agent, [view]).run(tour(), keep_reports=False)  # the page's listener; saved and stopped at the end
        finally:
            elapsed = time.monotonic() - t0
            stop_sampling.set()
            sampler.join()
            web.close()
        got = results.get(timeout=120)
        pages.join(60)

    # what the pages were told against what is on disk
    taken = got["taken"]
    by_id: dict[str, list[dict[str, Any]]] = {}
    for t in taken:
        by_id.setdefault(t["id"], []).append(t)
    doubled = {qid: ts for qid, ts in by_id.items() if len(ts) > 1}
    order = sorted(by_id, key=lambda qid: int(qid.rsplit(".", 1)[1]))
    asked = web.board.current.id if web.board.current is not None else "x.0"
    opened = int(asked.rsplit(".", 1)[1])
    expected = []
    for qid in order:
        t = by_id[qid][0]
        if t["about"].get("type") == "norm":
            answer = {Reply.YES: True, Reply.NO: False}.get(parse_reply(t["reply"]))
            a = t["about"]
            expected.append((a["context"], a["action"], a["operator"], answer))
    on_disk = [(e.context, e.action, e.operator, e.answer) for e in NormKB.load(folder / "kb.yaml").read.evidence]
    lost = len(expected) - sum(1 for x, y in zip(expected, on_disk) if x == y)
    if tmp is not None:
        tmp.cleanup()
    first = [m for t, m in samples if t <= 60.0] or [samples[0][1]]
    last = [m for t, m in samples if t >= elapsed - 60.0] or [samples[-1][1]]
    figures = {
        "duration_s": round(elapsed, 1), "pages": args.pages, "rate_limit": args.rate, "contexts": len(rooms),
        "places": places,
        "questions_opened": opened, "answers_taken": len(by_id), "answers_per_s": round(len(by_id) / elapsed, 2),
        "norm_answers": len(expected), "evidence_records": len(on_disk),
        "in_order_and_equal": on_disk == expected, "lost_or_different": lost + abs(len(on_disk) - len(expected)),
        "doubled": len(doubled), "errors": got["errors"][:20], "error_count": len(got["errors"]),
        "rss_mb_first_minute": round(sum(first) / len(first), 1), "rss_mb_last_minute": round(sum(last) / len(last), 1),
        "rss_mb_max": round(max(m for _, m in samples), 1), "rss_samples": [(round(t), round(m, 1)) for t, m in samples],
    }
    print(f"pages open: {args.pages}; answers at most {args.rate:g}/s; {len(rooms)} contexts; {elapsed:.0f} s of touring")
    print(f"places: {places}; questions opened: {opened}; answers taken (one 200 each): {len(by_id)} "
          f"({figures['answers_per_s']}/s); norm answers: {len(expected)}; evidence records read back: {len(on_disk)}")
    print(f"lost or different: {figures['lost_or_different']}; doubled: {len(doubled)}; "
          f"page errors (202, 5xx, 200 before on disk): {len(got['errors'])}")
    print(f"robot RSS: first minute {figures['rss_mb_first_minute']} MiB, last minute {figures['rss_mb_last_minute']} MiB, "
          f"max {figures['rss_mb_max']} MiB")
    print("RSS over time (s, MiB): " + ", ".join(f"{t:.0f}: {m:.1f}" for t, m in samples))
    for e in got["errors"][:5]:
        print(f"  error: {e}")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1))
    ok = on_disk == expected and not doubled and not got["errors"] and len(by_id) == opened
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
