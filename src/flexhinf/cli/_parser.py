"""The argument parser of the ``flexhinf`` command (:mod:`argparse`).

Kept apart from :mod:`flexhinf.cli` so that a command line that
:mod:`flexhinf.cli._fastargs` parses by itself (the common ``flexhinf hji SPEC ...``)
imports no :mod:`argparse` (its import, its gettext look-ups and building the parsers cost
about 10 ms of every such process).
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Iterable

from .._version import __version__
from . import COMMANDS, EXIT_STATUS_HELP, _help_width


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


def build_parser(commands: Iterable[str] | None = None, *,
                 stubs: bool = True) -> argparse.ArgumentParser:
    """The top-level argument parser.

    ``commands``: the commands whose full parsers are built (their modules imported);
    the others are listed with their help line only (``stubs=False``: not at all -- enough
    to parse a command line that names one of ``commands``, not for ``flexhinf --help``).
    None (default): every command.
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
            if stubs:
                sub.add_parser(name, help=help_text)
            registered.add(name)
            continue
        try:
            mod = importlib.import_module(f"{__package__}.{module}")
        except ModuleNotFoundError as exc:  # command group not built yet
            if exc.name != f"{__package__}.{module}":
                raise
            continue
        before = set(sub.choices)
        mod.register(sub)
        registered |= set(sub.choices) - before
    return parser
