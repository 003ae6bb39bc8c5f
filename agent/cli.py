"""The `normbot` command line: argparse with one subcommand per task.

Each module in COMMAND_MODULES has `register(subparsers)`, which adds its subcommand(s) and sets
`func(args) -> int` as the handler. Modules are imported lazily enough that `normbot kb ...`
starts in milliseconds (heavy imports live inside the handlers).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from normbot.errors import NormbotError

COMMAND_MODULES = [
    "agent.commands.demo",
    "agent.commands.eval",
    "agent.commands.kb",
    "agent.commands.run",
    "agent.commands.scenario",
    "agent.commands.sim_pepper",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="normbot",
        description="A norm-aware robot agent: learns scenes online, asks about norms, "
        "keeps them as Dempster-Shafer intervals and filters its actions through them.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except NormbotError as exc:
        print(f"normbot: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("normbot: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
