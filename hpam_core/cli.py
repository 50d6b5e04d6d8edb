"""The ``hpam`` command line (also ``python -m hpam_core``).

Each sub-command is one module of ``hpam_core.commands`` that defines ``add_parser(subparsers)``
and sets a ``func`` default on its parser. A user error (bad input, a path that cannot be
written, a solve that does not converge, Ctrl-C) ends in one line on stderr and a non-zero exit
status: 2 for bad input, 1 for a failed solve or a file-system error, 130 for Ctrl-C.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from importlib.metadata import entry_points

from . import __version__
from .solver import ConvergenceError

COMMANDS = (
    "hpam_core.commands.solve",
    "hpam_core.commands.table",
    "hpam_core.commands.plot",
    "hpam_core.commands.replay",
    "hpam_core.commands.map",
    "hpam_core.commands.design",
)

DESCRIPTION = (
    "Hyperboloidal pneumatic artificial muscles (h-PAM): solve one muscle, build and inspect "
    "force tables, map the design space and search it, draw the paper's figures, view the "
    "robots, replay recordings. "
    "'hpam COMMAND --help' describes each command."
)

EXIT_BAD_INPUT = 2  # argparse's own status for a usage error
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it


class HelpFormatter(argparse.HelpFormatter):
    """Appends ``(default: X)`` to an option's help when it has a default worth showing (not
    None, not a flag's False, not an empty list of a repeatable option, not already written in
    the help)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        help_ = action.help or ""
        d = action.default
        # identity, not ==: a default of 0 (a seed) equals False and is worth showing
        unset = d is None or d is False or d is argparse.SUPPRESS or (isinstance(d, list) and not d)
        if (
            action.option_strings
            and not unset
            and "default" not in help_
            and not isinstance(action, argparse._HelpAction)
        ):
            help_ += " (default: %(default)s)"
        return help_


class RawDescriptionHelpFormatter(argparse.RawDescriptionHelpFormatter, HelpFormatter):
    """:class:`HelpFormatter` that keeps the description's own line breaks (a module docstring
    with paragraphs); a sub-parser given argparse's own RawDescriptionHelpFormatter would drop
    the defaults."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser with :class:`HelpFormatter`; sub-parsers inherit the class."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hpam", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"hpam {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).add_parser(sub)
    # sub-commands of other packages (hpam_robot's ``view``): entry points "module:add_parser"
    for ep in entry_points(group="hpam.commands"):
        ep.load()(sub)
    return parser


def _command_name(args: argparse.Namespace) -> str:
    """``hpam table build``, ``hpam map plot``: a sub-command's own sub-parsers store their
    choice in ``<command>_command``."""
    sub = getattr(args, f"{args.command}_command", None)
    return f"hpam {args.command}" + (f" {sub}" if sub else "")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    name = _command_name(args)
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:  # bad input: a clear message, not a traceback
        print(f"{name}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ConvergenceError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:  # what the up-front path checks could not foresee (a full disk)
        print(f"{name}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
