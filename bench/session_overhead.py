"""The session runner's cost per place as places accumulate (issue 33: flat in history).

A live session (agent/session.py, `keep_reports=False` as `normbot run` runs it) on the real
Agent and the simulated robot, each place given its label (no camera, no questions: budget 0)
and one planned step, the events written to a file: what is left is the runner's and the loop's
own per-place work (the name check, the decisions, the events, the listeners). The figures: the
mean time per place over the first and the last tenth of the places, and (--memory) what the
Python heap holds after the run beyond what it held after the first tenth (tracemalloc).

Run: python bench/session_overhead.py [--places 10000] [--state]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any, Iterator

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from machine import describe  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--places", type=int, default=10000)
    parser.add_argument("--state", action="store_true",
                        help="save in a state folder after each place, as `normbot run` does (slower: fsyncs)")
    parser.add_argument("--memory", action="store_true", help="also trace the heap (tracemalloc; slows each place)")
    args = parser.parse_args()

    from agent.behaviour import parse_behaviour
    from agent.loop import Agent, AgentConfig, Visit, VisitReport
    from agent.robots.sim import SimRobot
    from agent.session import Place, Session, SessionListener
    from agent.state import EventLog, StateDir
    from dialogue import ScriptedChannel, ScriptedPolicy
    from knowledge import NormKB

    behaviour = parse_behaviour([{"watch": 1}])
    tenth = max(1, args.places // 10)
    stamps: list[float] = []
    held: dict[str, int] = {}

    class Clock(SessionListener):
        def place_done(self, place: Place, report: VisitReport) -> None:
            stamps.append(time.perf_counter())
            if len(stamps) == tenth and args.memory:
                held["first"] = tracemalloc.get_traced_memory()[0]

    def places() -> Iterator[Place]:
        for n in range(args.places):
            yield Place(Visit(f"loc-{n + 1}", label=f"room{n % 5}", behaviour=behaviour))

    with tempfile.TemporaryDirectory() as tmp:
        state = StateDir(Path(tmp) / "state") if args.state else None
        kb = state.load_kb("adaptive") if state is not None else NormKB("adaptive")
        for c in range(5):
            kb.add_answer(f"room{c}", "watch", "P", True, location="seed")
        # a live session's progress keeps its count, not its ids (tour=set(), as `normbot run`);
        # without a state folder nothing is saved, so the ids done stay in memory
        agent = Agent(SimRobot(), ScriptedChannel([]), kb, ScriptedPolicy([]), config=AgentConfig(budget=0),
                      state=state, tour=set(), events=EventLog(Path(tmp) / "events.jsonl"), notify=lambda text: None)
        agent.robot.actions_log = _Bounded()  # the sim's record of every call is a test's, not the runner's
        if args.memory:
            tracemalloc.start()
        t0 = time.perf_counter()
        result = Session(agent, [Clock()]).run(places(), end="ended", keep_reports=False)
        after = tracemalloc.get_traced_memory()[0] if args.memory else 0
        tracemalloc.stop()
    assert result.outcome == "ended" and len(stamps) == args.places
    gaps = [b - a for a, b in zip([t0, *stamps], stamps)]
    first, last = gaps[:tenth], gaps[-tenth:]
    print(describe())
    print(f"state folder: {'yes (saved after each place)' if args.state else 'no (the ids done stay in memory)'}")
    print(f"places: {args.places}; per place, first tenth: {1e3 * sum(first) / len(first):.3f} ms, "
          f"last tenth: {1e3 * sum(last) / len(last):.3f} ms{' (tracemalloc on)' if args.memory else ''}")
    if args.memory:
        print(f"heap held beyond the first tenth's: {(after - held['first']) / 1024:.1f} KiB")


class _Bounded(list):
    """A list that keeps nothing (SimRobot.actions_log, which records every call for tests)."""

    def append(self, item: Any) -> None:
        pass


if __name__ == "__main__":
    main()
