"""A parser of plain command lines that needs no :mod:`argparse` (start-up, issue 13).

``flexhinf hji SPEC --order K --format json`` is what scripts and MATLAB-style loops call
over and over; importing :mod:`argparse` (with :mod:`gettext`, :mod:`locale`), its
translation look-ups and building the parsers cost about 10 ms of each such process, more
than a small solve.  :func:`fast_parse` reads such a command line itself, from the very
``register`` function that builds the command's :mod:`argparse` parser (recorded by
:class:`_Recorder`, so the option table has one source), and gives the namespace that
:mod:`argparse` would give.  It accepts only what it can read with certainty:

* leading ``--debug`` flags, then the name of a command of :data:`FAST_COMMANDS`;
* the command's options by their exact names (``--order 4`` or ``--order=4``), with
  ``store`` (one value that does not start with ``-``), ``store_true`` and ``append``
  actions, values converted by the option's ``type`` and checked against its ``choices``;
* its positional arguments (one value each, not starting with ``-``).

Anything else -- ``-h`` / ``--help``, abbreviated or unknown options, ``--``, values that
start with ``-`` (negative numbers), options with ``nargs``, a bad value, a missing
required option or an extra argument -- returns ``None``, and :func:`flexhinf.cli.main`
hands the command line to :mod:`argparse`, which gives its usual help or error.  So the
fast path never changes what a command line means; ``tests/cli/test_startup.py`` compares
its namespaces with :mod:`argparse`'s.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from types import SimpleNamespace

TYPE_CHECKING = False  # (without importing typing: see flexhinf.cli)
if TYPE_CHECKING:
    from typing import Any

#: commands whose plain command lines are parsed here: name -> module of :mod:`flexhinf.cli`
FAST_COMMANDS = {"hji": "hji"}


class _Option:
    """One recorded ``add_argument`` call."""

    __slots__ = ("flags", "dest", "action", "type", "choices", "default", "required",
                 "nargs", "positional")

    def __init__(self, flags: tuple[str, ...], kwargs: dict[str, Any]) -> None:
        self.flags = flags
        self.positional = not flags[0].startswith("-")
        long = [f for f in flags if f.startswith("--")]
        name = flags[0] if self.positional else (long[0][2:] if long else flags[0][1:])
        self.dest: str = kwargs.get("dest") or name.replace("-", "_")
        self.action = kwargs.get("action", "store")
        self.type: Callable[[str], Any] | None = kwargs.get("type")
        self.choices = kwargs.get("choices")
        self.default = kwargs.get("default", False if self.action == "store_true" else None)
        self.required = bool(kwargs.get("required", False))
        self.nargs = kwargs.get("nargs")
        supported = {"store", "store_true", "append"}
        if self.action not in supported or kwargs.keys() - {
                "dest", "action", "type", "choices", "default", "required", "nargs", "help",
                "metavar", "const"}:
            self.nargs = "unsupported"  # never taken by the fast path


class _Recorder:
    """Stands for both :mod:`argparse`'s sub-parsers action and a sub-parser: records what
    a command module's ``register(sub)`` asks for."""

    def __init__(self) -> None:
        self.options: list[_Option] = []
        self.defaults: dict[str, Any] = {}
        self.names: list[str] = []

    def add_parser(self, name: str, **kwargs: Any) -> _Recorder:
        self.names.append(name)
        return self

    def add_argument(self, *flags: str, **kwargs: Any) -> None:
        self.options.append(_Option(flags, kwargs))

    def set_defaults(self, **kwargs: Any) -> None:
        self.defaults.update(kwargs)


_TABLES: dict[str, _Recorder | None] = {}


def _table(command: str) -> _Recorder | None:
    """The recorded option table of ``command`` (None: the fast path cannot stand in for
    its parser -- its module registers several commands, or uses what the recorder does
    not provide, e.g. argument groups -- so argparse always parses it)."""
    if command in _TABLES:
        return _TABLES[command]
    mod = importlib.import_module(f"{__package__}.{FAST_COMMANDS[command]}")
    hit: _Recorder | None = _Recorder()
    try:
        mod.register(hit)
    except Exception:  # noqa: BLE001 - argparse builds (or fails on) this parser itself
        hit = None
    if hit is not None and hit.names != [command]:
        hit = None
    _TABLES[command] = hit
    return hit


class _Fallback(Exception):
    """The command line is not one the fast path reads with certainty."""


def _convert(opt: _Option, text: str) -> Any:
    if text.startswith("-"):
        raise _Fallback
    try:
        value = opt.type(text) if opt.type is not None else text
    except Exception:  # noqa: BLE001 - argparse reports the bad value
        raise _Fallback from None
    if opt.choices is not None and value not in opt.choices:
        raise _Fallback
    return value


def fast_parse(argv: Sequence[str], command: str | None) -> SimpleNamespace | None:
    """The namespace :mod:`argparse` would give for ``argv``, or ``None`` when the command
    line is not a plain one of a command of :data:`FAST_COMMANDS` (see the module
    docstring); ``command`` is :func:`flexhinf.cli._command_of` of ``argv``."""
    if command not in FAST_COMMANDS:
        return None
    args = list(argv)
    debug = False
    while args and args[0] == "--debug":
        debug = True
        args.pop(0)
    if not args or args[0] != command:
        return None
    table = _table(command)
    if table is None:
        return None
    by_flag = {f: o for o in table.options if not o.positional for f in o.flags}
    positionals = [o for o in table.options if o.positional]
    if any(o.nargs is not None for o in table.options if o.positional):
        return None
    values: dict[str, Any] = {}
    seen: set[str] = set()
    try:
        rest = args[1:]
        i = 0
        while i < len(rest):
            tok = rest[i]
            i += 1
            if not tok.startswith("-"):
                if len(seen & {o.dest for o in positionals}) == len(positionals):
                    raise _Fallback  # an extra argument
                opt = next(o for o in positionals if o.dest not in seen)
                values[opt.dest] = _convert(opt, tok)
                seen.add(opt.dest)
                continue
            name, eq, inline = tok.partition("=")
            opt_ = by_flag.get(name)
            if opt_ is None or opt_.nargs is not None:
                raise _Fallback  # -h, --help, --, abbreviations, unknown, nargs, ...
            if opt_.action == "store_true":
                if eq:
                    raise _Fallback
                values[opt_.dest] = True
            else:
                if eq:
                    text = inline
                elif i < len(rest):
                    text = rest[i]
                    i += 1
                else:
                    raise _Fallback  # a missing value
                if eq and text.startswith("-"):
                    raise _Fallback
                value = _convert(opt_, text)
                if opt_.action == "append":  # (argparse appends to a copy of the default)
                    if opt_.dest not in values:
                        values[opt_.dest] = list(opt_.default or ())
                    values[opt_.dest].append(value)
                else:
                    values[opt_.dest] = value
            seen.add(opt_.dest)
    except _Fallback:
        return None
    if any(o.dest not in seen for o in positionals):
        return None
    if any(o.required and o.dest not in seen for o in table.options if not o.positional):
        return None
    ns: dict[str, Any] = {"debug": debug, "command": command}
    for o in table.options:  # what is not given: the parser's default, else the action's
        if o.dest in values:
            ns[o.dest] = values[o.dest]
            continue
        default = table.defaults.get(o.dest, o.default)
        if isinstance(default, str) and o.type is not None:
            try:  # argparse converts a string default as it converts a value
                default = o.type(default)
            except Exception:  # noqa: BLE001 - argparse reports it
                return None
        ns[o.dest] = default
    for k, v in table.defaults.items():
        ns.setdefault(k, v)
    return SimpleNamespace(**ns)
