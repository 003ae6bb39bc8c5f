"""`normbot scenario run FILE`: run a YAML tour on the simulated robot and check its expectations."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

from agent.commands import plural


def _run(args: argparse.Namespace) -> int:
    from agent.report import EchoChannel, TerminalPrinter, print_table
    from agent.scenario import load_scenario, run_scenario
    from agent.state import StateDir

    sc = load_scenario(args.file)
    sc.settings.setdefault("rule", args.rule)  # a scenario's own settings.rule wins
    quiet = args.json or args.quiet
    out = sys.stderr if args.json else sys.stdout
    wrap = None if quiet else (lambda ch: EchoChannel(ch, out))
    with StateDir(args.state) if args.state else contextlib.nullcontext() as state:  # held while it runs
        result = run_scenario(
            sc, channel_wrap=wrap, state=state, listeners=[] if quiet else [TerminalPrinter(out)],
            notify=(lambda text: None) if quiet else (lambda text: print(f"  {text}", file=out)))
    if args.json:
        print(json.dumps(result.to_dict(), default=str))
    else:
        if not quiet:
            print_table(result.kb, out)
        skipped = f", {len(result.skipped)} done in an earlier run and skipped" if result.skipped else ""
        print(f"\nscenario {sc.name}: {'PASSED' if result.passed else 'FAILED'} "
              f"({plural(len(result.reports), 'location')}{skipped}, "
              f"{plural(len(result.failures), 'failed expectation')})")
        for f in result.failures:
            print(f"  - {f}")
    return 0 if result.passed else 1


def register(sub: argparse._SubParsersAction) -> None:
    from knowledge.rules import DEFAULT_RULE, RULES

    p = sub.add_parser("scenario", help="run YAML tours (scenarios/*.yaml) and check their expectations",
                       description="Scenarios are tours written as data: locations, a human, planned behaviour "
                       "and expectations. See docs/scenarios.md.")
    ssub = p.add_subparsers(dest="scenario_command", metavar="ACTION")
    p.set_defaults(func=lambda a: p.print_help() or 2)
    r = ssub.add_parser("run", help="run one scenario; exit 1 if an expectation fails",
                        description="Run a scenario on the simulated robot, print the dialogue, decisions and the "
                        "learned norms, then check its expectations. The whole file is checked before the tour "
                        "starts. Exit status: 0 passed, 1 an expectation failed, 2 a bad file or option, "
                        "130 Ctrl-C.")
    r.add_argument("file", type=Path, metavar="FILE", help="a scenario YAML file, e.g. scenarios/paper_table2.yaml")
    r.add_argument("--json", action="store_true", help="print the result as JSON on stdout, and nothing else")
    r.add_argument("--quiet", action="store_true", help="print only the verdict")
    r.add_argument("--rule", choices=list(RULES), default=DEFAULT_RULE,
                   help="answer-update rule of the new KB when the scenario names none in its settings "
                   "(default adaptive; paper: the paper's rule)")
    r.add_argument("--state", type=Path, metavar="DIR",
                   help="keep the KB, model, events and transcript in DIR (resumes a stopped run)")
    r.set_defaults(func=_run)
