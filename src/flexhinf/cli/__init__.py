"""The ``flexhinf`` command.

Each command group lives in its own module of this package and registers itself through
``register(subparsers)``; this keeps command groups independent of one another.  Only the
module of the command that runs is imported (:data:`COMMANDS` holds the one-line help of
every command for ``flexhinf --help``), and the command modules import the numerical
packages inside their ``run`` functions, so start-up costs only what the command needs.
A plain command line of a command of :data:`flexhinf.cli._fastargs.FAST_COMMANDS`
(``flexhinf hji SPEC --order K ...``) is read without :mod:`argparse`
(:mod:`flexhinf.cli._fastargs`); every other one goes to the :mod:`argparse` parser of
:mod:`flexhinf.cli._parser`.

Exit status (see :data:`EXIT_STATUS_HELP`): 0 success, 1 failure of a well-posed request,
2 usage or input error, 130 interrupted.  Every error is reported as one
``flexhinf: error: ...`` line (plus detail lines); an unexpected exception (a bug, or an
input no check caught) is reported the same way with a hint to rerun with ``--debug``,
which prints the full traceback instead.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from ..exceptions import FlexhinfError

#: (``typing.TYPE_CHECKING`` without importing :mod:`typing`, which ``flexhinf --help``
#: does not otherwise need: a few ms; type checkers treat the name as true)
TYPE_CHECKING = False
if TYPE_CHECKING:
    from typing import Any

    from ._parser import build_parser as build_parser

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

#: commands whose ``run`` calls :func:`flexhinf.cli._common.imports_done` once its imports
#: are done: in a command-line process the cyclic garbage collector stays off until then
#: (see :func:`main`)
GC_AFTER_IMPORTS = frozenset({"hji"})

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


def __getattr__(name: str) -> Any:
    """``build_parser`` and the help formatters live in :mod:`flexhinf.cli._parser`
    (imported on first use: a command line parsed by :mod:`flexhinf.cli._fastargs` needs
    no :mod:`argparse`)."""
    if name in ("build_parser", "_HelpFormatter", "_RawDescriptionHelpFormatter", "_Parser"):
        from . import _parser

        return getattr(_parser, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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

    Called as the process's entry point (``argv`` None: the console script, ``python -m
    flexhinf``) for a command of :data:`GC_AFTER_IMPORTS`, the cyclic garbage collector is
    paused until the command's imports are done (:func:`flexhinf.cli._common.imports_done`
    freezes the imported objects and resumes it): importing NumPy and the solver creates
    tens of thousands of long-lived objects, and the collections they trigger, and those
    of the solve that traverse them again, cost 25-50 ms of a small ``flexhinf hji`` run.
    Called with ``argv`` (tests, scripts) nothing about the collector changes.
    """
    entry = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _command_of(argv)
    import gc

    paused = entry and command in GC_AFTER_IMPORTS and gc.isenabled()
    if not paused:
        return _main(argv, command)
    from . import _common

    gc.disable()
    _common.gc_paused = True
    try:
        return _main(argv, command)
    finally:
        if _common.gc_paused:  # the command ended before imports_done
            _common.gc_paused = False
            gc.enable()


def _main(argv: list[str], command: str | None) -> int:
    """Parse ``argv`` and run the command (the body of :func:`main`)."""
    from ._fastargs import fast_parse

    args: Any = fast_parse(argv, command)
    if args is None:  # anything but a plain command line of a fast command: argparse
        from ._parser import build_parser

        parser = build_parser(() if command is None else (command,),
                              stubs=command is None)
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
