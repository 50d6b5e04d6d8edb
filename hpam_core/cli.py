"""The ``hpam`` command line: one sub-command per module in ``hpam_core.commands``."""

from __future__ import annotations

import argparse
import importlib
import sys

# each module defines add_parser(subparsers) and sets a ``func`` default on its parser
COMMANDS = (
    "hpam_core.commands.solve",
    "hpam_core.commands.table",
    "hpam_core.commands.plot",
    "hpam_core.commands.replay",
    "hpam_core.commands.map",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hpam", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(name).add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:  # bad input: a clear message, not a traceback
        print(f"hpam {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
