"""What issue 29's Pepper handling costs a session, against sim-pepper over the real libqi.

    python bench/pepper_session_cost.py [--places 3 300] [--runs 5]

Prints (1) the start-up and the end of a session, `PepperRobot.setup()` + `close()` with the
state folder's record (robot.json written, then removed), the median of --runs; and (2) per
place, at a small and a large number of places in one session, the seconds and the NAOqi calls
of one place's robot work: arrive (the tablet watch), a 0.4 s capture at 5 fps (the safety
watch checked at each frame, the head levelled), a quiet say, a spoken answer, a walk (MoveFailed
watched, the odometry read). Flat in history: the per-place figures stay the same as places
accumulate. sim-pepper runs with time_scale 0 (no simulated waiting): the figures are normbot's
own work and the qi round trips on this machine, not a robot's motion.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--places", type=int, nargs=2, default=[3, 300], metavar=("FEW", "MANY"))
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    from agent.robots.naoqi_sim import SimPepperServer
    from agent.robots.pepper import PepperRobot

    print(describe())
    with tempfile.TemporaryDirectory() as tmp, SimPepperServer(listen_url="tcp://127.0.0.1:0",
                                                               time_scale=0.0) as server:
        keep = Path(tmp) / "robot.json"
        starts = []
        for _ in range(args.runs):
            t0 = time.perf_counter()
            robot = PepperRobot(server.url, keep=keep, autonomous_life="keep")
            robot.setup()
            robot.close()
            starts.append(time.perf_counter() - t0)
        print(f"setup + close (robot.json written and removed): median {statistics.median(starts) * 1000:.0f} ms "
              f"of {args.runs} ({', '.join(f'{s * 1000:.0f}' for s in starts)})")

        def hear_yes(entry: dict) -> None:
            if (entry["service"], entry["method"]) == ("ALSpeechRecognition", "subscribe"):
                threading.Timer(0.01, server.hear, ("yes",)).start()

        server.on_record = hear_yes
        robot = PepperRobot(server.url, keep=keep, autonomous_life="keep")
        robot.setup()
        try:
            done = 0
            for count in args.places:
                seconds, calls = [], []
                while done < count:
                    before = len(server.calls)
                    t0 = time.perf_counter()
                    robot.arrive(f"loc-{done + 1}")
                    robot.capture(0.4, 5.0)
                    robot.say("Am I allowed to walk here?", volume=0.35)
                    robot.recognize(["yes", "no"], 2.0)
                    robot.walk(0.3, 0.0)
                    seconds.append(time.perf_counter() - t0)
                    calls.append(len(server.calls) - before)
                    done += 1
                last = seconds[-min(len(seconds), 3):]
                print(f"places 1..{count}: last places {statistics.median(last) * 1000:.0f} ms and "
                      f"{calls[-1]} NAOqi calls each (median of the last {len(last)})")
        finally:
            robot.close()


if __name__ == "__main__":
    main()
