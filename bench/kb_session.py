"""What a session pays for a large KB, start-up and place by place (flat in history): a KB of
`--answers` answers (three people wrong 5%, 10%, 20% of the time; 30% of the questions about
obligations) over `--contexts` contexts is built and saved; then, in a fresh process, a session
opens it as `normbot run` does (load, its check, `write_ahead`) and visits six places (known
ones and two new ones), then `--newcomer` (3) known places with a person it has never heard, each: three questions chosen by the default policy and answered by a
simulated person (dialogue.OracleChannel, wrong 10% of the time), the refit, the decisions, the
save when due. Prints the start-up and each place's wall seconds, how many of the snapshot's
contexts are still unread after it (knowledge/shards.py; "-": a build that reads them all at
the load), and how many full refits and local refits (incremental.FitStats.local: one
person's rate over their own pairs) ran.

    python bench/kb_session.py [--answers 100000] [--contexts 5000] [--rule adaptive|dempster|paper] [--newcomer 3]
                               [--kb-answer N]

`--kb-answer N` then times N calls of `normbot kb answer` (each a fresh process that loads the KB,
records one answer by `human`, refits and saves): a person with few answers returning after a
start-up at every call (the head's `fit.places`, round 49).

To compare two versions, run it in both checkouts, in turns.
"""

from __future__ import annotations

import argparse
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
from machine import describe  # noqa: E402

from knowledge import NormKB, PEPPER_ACTIONS  # noqa: E402

_SESSION = """
import random, sys, time
from knowledge import NormKB, PEPPER_ACTIONS
from knowledge.store import check_consistent
from dialogue import OracleChannel, TruthTable, ask_norms, make_policy
from agent.thresholds import default_thresholds, policy_thresholds
from agent.reasoner import decide
path, n_contexts = sys.argv[1], int(sys.argv[2])
t0 = time.perf_counter()
kb = NormKB.load(path)
check_consistent(kb, path)
kb.write_ahead(path)
print(f"start-up|{time.perf_counter() - t0:.3f}|", flush=True)
rng = random.Random(0)
norms = {}
for c in [f"ctx{i}" for i in range(n_contexts)] + ["new place", "new room 2"]:
    row = {}
    for a in PEPPER_ACTIONS:
        p = rng.random() < 0.8
        row[a] = {"P": p, "O": p and rng.random() < 0.25, "F": not p}
    norms[c] = row
truth = TruthTable(norms)
policy = make_policy("uncertainty", seed=0, thresholds=policy_thresholds(default_thresholds()))
visits = [("ann", "ctx3"), ("bob", "ctx77"), ("cat", "new place"), ("ann", "ctx3"), ("bob", "new room 2"), ("ann", "ctx900")]
visits += [("dan", c) for c in ("ctx12", "ctx345", "ctx2222")][:int(sys.argv[3])]  # --newcomer: a person never heard before
for i, (who, c) in enumerate(visits):
    t = time.perf_counter()
    kb.add_context(c)
    person = OracleChannel(truth, error_rate=0.1, seed=i)
    person.set_scene(c)
    ask_norms(person, kb, c, policy, budget=3, location=f"{c}-s{i}", source=who)
    decide(kb, {c: 1.0})
    kb.save(path, when_due=True)
    shards = getattr(kb.read.view, "shards", None)
    unread = len(shards.raw) if shards is not None else "-"
    print(f"{c} ({who})|{time.perf_counter() - t:.3f}|{unread}|{kb.view.full_fits}|{getattr(kb.view, 'local_fits', '-')}", flush=True)
"""


def build(n: int, contexts: int, path: Path, rule: str = "adaptive") -> None:
    rng = random.Random(0)
    kb = NormKB(rule)
    truth: dict[tuple[str, str], tuple[bool, bool]] = {}
    for i in range(n):
        c, a = f"ctx{rng.randrange(contexts)}", rng.choice(PEPPER_ACTIONS)
        if (c, a) not in truth:
            p = rng.random() < 0.8
            truth[(c, a)] = (p, p and rng.random() < 0.25)
        p, o = truth[(c, a)]
        op = "O" if rng.random() < 0.3 else "P"
        said = o if op == "O" else p
        if rng.random() < (0.05, 0.1, 0.2)[i % 3]:
            said = not said
        kb.add_answer(c, a, op, said, source=("ann", "bob", "cat")[i % 3], evidence_id=f"e{i}", location=f"{c}-{i // 3}")
    kb.save(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--answers", type=int, default=100000)
    ap.add_argument("--contexts", type=int, default=5000)
    ap.add_argument("--rule", default="adaptive", help="the KB's combination rule (default adaptive)")
    ap.add_argument("--newcomer", type=int, default=3, choices=range(4),
                    help="places visited after the six by a person the KB has never heard (default 3)")
    ap.add_argument("--kb-answer", type=int, default=0, metavar="N",
                    help="then N answers by `normbot kb answer` (a fresh process each, source `human`, each in "
                         "a context of its own), each timed whole (default 0)")
    args = ap.parse_args()
    print(describe())
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "kb.yaml"
        build(args.answers, args.contexts, path, args.rule)
        out = subprocess.run([sys.executable, "-c", _SESSION, str(path), str(args.contexts), str(args.newcomer)], check=True,
                             capture_output=True, text=True, cwd=ROOT).stdout
        cli = Path(sys.executable).with_name("normbot")
        for i in range(args.kb_answer):
            c = f"ctx{(97 * i + 11) % args.contexts}"
            t = time.perf_counter()
            subprocess.run([str(cli), "kb", "answer", str(path), c, "walk", "yes"], check=True, capture_output=True, cwd=ROOT)
            out += f"kb answer {c} (human)|{time.perf_counter() - t:.3f}|||\n"
    print("| step | wall s | contexts unread after | full refits so far | local refits so far |")
    print("| --- | --- | --- | --- | --- |")
    for line in out.splitlines():
        step, secs, *rest = line.split("|")
        unread, fulls, local = (rest + ["", "", ""])[:3]
        print(f"| {step} | {secs} | {unread} | {fulls} | {local} |")


if __name__ == "__main__":
    main()
