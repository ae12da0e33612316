"""The ``flexhinf`` command.

Each command group lives in its own module of this package and registers itself through
``register(subparsers)``; this keeps command groups independent of one another.  Only the
module of the command that runs is imported (:data:`COMMANDS` holds the one-line help of
every command for ``flexhinf --help``), and the command modules import the numerical
packages inside their ``run`` functions, so start-up costs only what the command needs.

Exit status (see :data:`EXIT_STATUS_HELP`): 0 success, 1 failure of a well-posed request,
2 usage or input error, 130 interrupted.  Every error is reported as one
``flexhinf: error: ...`` line (plus detail lines); an unexpected exception (a bug, or an
input no check caught) is reported the same way with a hint to rerun with ``--debug``,
which prints the full traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Iterable, Sequence

from .._version import __version__
from ..exceptions import FlexhinfError

#: modules of this package that provide commands (each defines ``register``)
COMMAND_MODULES = ("model", "hinf", "hji", "sweep", "reproduce", "design", "simulate")

#: every command, in the order of ``flexhinf --help``: name -> (module of this package that
#: registers it, its one-line help).  The top-level parser lists the commands from this
#: table, so ``flexhinf --help`` and ``flexhinf CMD ...`` import only the module of CMD;
#: ``tests/cli/test_startup.py`` checks that each module registers the same help.
COMMANDS: dict[str, tuple[str, str]] = {
    "model": ("model", "assumed modes, frequencies and modal constants of the arm"),
    "hinf": ("hinf", "linear H-infinity tools of Ch. 3.5 and 6 on the arm"),
    "appendix-d": ("hinf", "evaluate the printed Appendix D system and controllers"),
    "hji": ("hji", "power-series HJI/HJB solution (nonlinear H-infinity state feedback)"),
    "sweep": ("sweep", "run a parameter sweep (grid / Monte-Carlo) into an SQLite database"),
    "reproduce": ("reproduce", "regenerate every figure and claim of the thesis"),
    "design": ("design", "design a controller for an arm configuration and write it to a "
                         "file"),
    "simulate": ("simulate", "step response of a controller file on the nonlinear arm"),
}

#: the exit statuses, as shown at the end of ``flexhinf --help``
EXIT_STATUS_HELP = """exit status:
  0    success
  1    failure: the request was well posed but has no answer or a solver did not verify
       (e.g. gamma below the optimum, not stabilizable, a resonance, a failed sweep run)
  2    usage or input error: a bad option or argument, or a malformed, unsafe or too
       large input file (configs, specs, .mat / .npz, sweep files)
  130  interrupted (Ctrl-C)

Errors are reported as 'flexhinf: error: ...'; rerun with --debug to see the traceback
of an unexpected error."""

#: longest message printed for an unexpected exception
_MAX_UNEXPECTED = 300


def _help_width() -> int:
    """Width of the help text: what :class:`argparse.HelpFormatter` computes (COLUMNS, else
    the terminal's width, else 80; minus 2), without importing :mod:`shutil` (which imports
    bz2, lzma, fnmatch: a few ms of every command's start-up)."""
    try:
        columns = int(os.environ.get("COLUMNS", "0"))
    except ValueError:
        columns = 0
    if columns <= 0:
        try:
            columns = os.get_terminal_size(sys.__stdout__.fileno()).columns  # type: ignore[union-attr]
        except (AttributeError, ValueError, OSError):
            columns = 0
    return (columns or 80) - 2


class _HelpFormatter(argparse.HelpFormatter):
    """:class:`argparse.HelpFormatter` with the width of :func:`_help_width`."""

    def __init__(self, prog: str, indent_increment: int = 2, max_help_position: int = 24,
                 width: int | None = None) -> None:
        super().__init__(prog, indent_increment, max_help_position,
                         _help_width() if width is None else width)


class _RawDescriptionHelpFormatter(_HelpFormatter, argparse.RawDescriptionHelpFormatter):
    """:class:`argparse.RawDescriptionHelpFormatter` with the width of :func:`_help_width`."""


class _Parser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose default formatter is :class:`_HelpFormatter`
    (the sub-command parsers are made with this class too)."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The top-level argument parser.

    ``commands``: the commands whose full parsers are built (their modules imported);
    the others are listed with their help line only.  None (default): every command.
    """
    parser = _Parser(
        prog="flexhinf",
        description="Flexible-link manipulator models and linear / nonlinear H-infinity control.",
        epilog=EXIT_STATUS_HELP,
        formatter_class=_RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"flexhinf {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="on an error, print the full Python traceback")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    wanted = set(COMMANDS) if commands is None else set(commands)
    modules = {COMMANDS[c][0] for c in wanted if c in COMMANDS}
    full = {c for c, (m, _) in COMMANDS.items() if m in modules}  # a module registers all
    registered: set[str] = set()
    for name, (module, help_text) in COMMANDS.items():
        if name in registered:  # registered by the module of an earlier command
            continue
        if name not in full:
            sub.add_parser(name, help=help_text)
            registered.add(name)
            continue
        try:
            mod = importlib.import_module(f"{__name__}.{module}")
        except ModuleNotFoundError as exc:  # command group not built yet
            if exc.name != f"{__name__}.{module}":
                raise
            continue
        before = set(sub.choices)
        mod.register(sub)
        registered |= set(sub.choices) - before
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The command named in ``argv`` (the first argument that is not a top-level option)."""
    for arg in argv:
        if arg == "--":
            continue
        if not arg.startswith("-"):
            return arg if arg in COMMANDS else None
    return None


def _unexpected(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or "(no message)"
    if len(text) > _MAX_UNEXPECTED:
        text = text[:_MAX_UNEXPECTED] + " ..."
    return (f"flexhinf: error: unexpected {type(exc).__name__}: {text}\n"
            f"flexhinf: this is a bug or an input no check caught; rerun with --debug for "
            f"the traceback")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status.

    Returns 0 on success, the exception's ``exit_status`` (1 failure, 2 input error) for a
    :class:`~flexhinf.exceptions.FlexhinfError`, 2 for usage errors found by the argument
    parser, 1 for any other exception (reported in one line unless ``--debug``) and 130
    on Ctrl-C.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _command_of(argv)
    parser = build_parser(() if command is None else (command,))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help / --version (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    debug = bool(getattr(args, "debug", False))
    try:
        return int(args.func(args) or 0)
    except FlexhinfError as exc:
        if debug:
            import traceback

            traceback.print_exc()
        print(f"flexhinf: error: {exc}", file=sys.stderr)
        return int(getattr(exc, "exit_status", 1))
    except BrokenPipeError:  # e.g. piped into `head`
        return 0
    except KeyboardInterrupt:
        print("flexhinf: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last line of defence of the command
        if debug:
            import traceback

            traceback.print_exc()
        print(_unexpected(exc), file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
