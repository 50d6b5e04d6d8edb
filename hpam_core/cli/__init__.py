"""The ``hpam`` command line (also ``python -m hpam_core``).

Each sub-command is one module of ``hpam_core.cli.commands`` that defines ``add_parser(subparsers)``
and sets a ``func`` default on its parser. A user error (bad input, a path that cannot be
written, a solve that does not converge, Ctrl-C) ends in one line on stderr and a non-zero exit
status: 2 for bad input, 1 for a failed solve or a file-system error, 130 for Ctrl-C, 141 when
the reader of the output went away (``hpam map info FILE | head``: nothing more is printed).

Only the chosen command's module is imported (``hpam --version`` and ``hpam solve`` import
neither mujoco nor gymnasium): the others appear in ``hpam --help`` through :data:`COMMANDS`.
Sub-commands of other packages (hpam_robot's ``view``) come from the ``hpam.commands``
entry-point group of installed distributions, loaded only when chosen; a ``.dist-info`` in the
current directory (on ``sys.path`` under ``python -m``) is not an installed distribution and is
never read.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from .. import __version__

# name -> (module, the line ``hpam --help`` shows); each module's add_parser uses the same line
COMMANDS = {
    "solve": ("hpam_core.cli.commands.solve", "solve one muscle: eps_max, r_max, expansion, force"),
    "table": ("hpam_core.cli.commands.table", "build or inspect force lookup tables (.npz)"),
    "plot": ("hpam_core.cli.commands.plot",
             "recompute the paper's figures as PNGs (needs matplotlib)"),
    "replay": ("hpam_core.cli.commands.replay", "open an .rrd recording in the Rerun viewer"),
    "map": ("hpam_core.cli.commands.map", "design-space maps: many designs, one Parquet table"),
    "design": ("hpam_core.cli.commands.design",
               "inverse design: targets and limits -> ranked designs"),
}
ALL = "*"  # build_parser(ALL): every command in full (tests, documentation checks)

DESCRIPTION = (
    "Hyperboloidal pneumatic artificial muscles (h-PAM): solve one muscle, build and inspect "
    "force tables, map the design space and search it, draw the paper's figures, view the "
    "robots, replay recordings. "
    "'hpam COMMAND --help' describes each command."
)

EXIT_BAD_INPUT = 2  # argparse's own status for a usage error
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE: what a C tool killed by the closed pipe reports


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


def add_command(sub, name: str, **kwargs) -> argparse.ArgumentParser:
    """``sub.add_parser(name)`` with the help line of :data:`COMMANDS` (written once)."""
    return sub.add_parser(name, help=COMMANDS[name][1], **kwargs)


def installed_entry_points(group: str) -> dict:
    """Entry points of ``group`` from installed distributions, by name (the first found wins).

    The current directory is left out of the search path: ``python -m`` puts it first on
    ``sys.path``, and a ``.dist-info`` planted there must not run code in this process."""
    import importlib.metadata  # here, not at the top: 0.1 s of hpam --version

    cwd = os.path.realpath(os.getcwd())
    path = [p for p in sys.path if p and os.path.realpath(p) != cwd]
    found: dict = {}
    for dist in importlib.metadata.distributions(path=path):
        for ep in dist.entry_points.select(group=group):
            found.setdefault(ep.name, ep)
    return found


def _chosen(argv: list[str]) -> str | None:
    """The command named on the command line: the first argument that is not an option (the
    top-level parser has no option that takes a value)."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(chosen: str | None = ALL) -> argparse.ArgumentParser:
    """The parser, with command ``chosen`` in full and the others as their help line only
    (``ALL``: every command in full; ``None``: none, enough for --help and --version)."""
    parser = Parser(prog="hpam", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"hpam {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_) in COMMANDS.items():
        if chosen in (ALL, name):
            importlib.import_module(module).add_parser(sub)
        else:
            sub.add_parser(name, help=help_, add_help=False)
    # sub-commands of other packages (hpam_robot's ``view``): entry points "module:add_parser",
    # after ours (a plugin cannot replace a built-in command)
    if chosen is None or chosen in COMMANDS:
        return parser  # --help/--version or a built-in command: no need to look for plugins
    for name, ep in installed_entry_points("hpam.commands").items():
        if name in COMMANDS:
            continue
        if chosen in (ALL, name):
            ep.load()(sub)
        else:
            sub.add_parser(name, add_help=False,
                           help=f"from {ep.module.split('.')[0]} ('hpam {name} --help')")
    return parser


def _command_name(args: argparse.Namespace) -> str:
    """``hpam table build``, ``hpam map plot``: a sub-command's own sub-parsers store their
    choice in ``<command>_command``."""
    sub = getattr(args, f"{args.command}_command", None)
    return f"hpam {args.command}" + (f" {sub}" if sub else "")


def _is_convergence_error(exc: BaseException) -> bool:
    # the solver is imported only if a command used it, and only then can it have raised
    result = sys.modules.get("hpam_core.solver.result")
    return result is not None and isinstance(exc, result.ConvergenceError)


def _stdout_gone() -> int:
    """The reader of stdout has gone (``| head``): no traceback, no error line, and nothing
    more written (Python would try to flush stdout again at exit)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return EXIT_BROKEN_PIPE


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    chosen = _chosen(argv)
    name = f"hpam {chosen}" if chosen in COMMANDS else "hpam"  # a Ctrl-C while it loads
    try:
        args = build_parser(chosen).parse_args(argv)
        name = _command_name(args)
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, inside the handlers below
        return status
    except BrokenPipeError:
        return _stdout_gone()
    except ValueError as exc:  # bad input: a clear message, not a traceback
        print(f"{name}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # what the up-front path checks could not foresee (a full disk)
        print(f"{name}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        if _is_convergence_error(exc):
            print(f"{name}: error: {exc}", file=sys.stderr)
            return EXIT_FAILED
        raise

