"""Lazy re-exports for package ``__init__`` modules (PEP 562).

A package lists its public names and the submodule that defines each; a name is imported
from its submodule the first time it is used (``from flexhinf.hji import solve_hji`` or
``flexhinf.hji.solve_hji``), so importing a package costs only what is used from it.
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(package: str, exports: Mapping[str, str]
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Module ``__getattr__`` and ``__dir__`` for ``package``.

    Parameters
    ----------
    package
        ``__name__`` of the package.
    exports
        public name -> submodule (relative to ``package``, without the dot) that defines it.

    Returns
    -------
    (__getattr__, __dir__)
        Assign both in the package: ``__getattr__, __dir__ = lazy_exports(__name__, ...)``.
        A resolved name is stored in the package namespace (later lookups are plain).
    """
    table = dict(exports)

    def __getattr__(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        importlib.import_module(package).__dict__[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(importlib.import_module(package).__dict__) | set(table))

    return __getattr__, __dir__


class _ShadowGuard(types.ModuleType):
    """Module type of a package whose public function ``name`` lives in the submodule of
    the same name (see :func:`guard_shadowed`)."""

    _shadowed: frozenset[str] = frozenset()

    def __setattr__(self, attr: str, value: Any) -> None:
        if (attr in self._shadowed and isinstance(value, types.ModuleType)
                and value.__name__ == f"{self.__name__}.{attr}"):
            value = getattr(value, attr)  # the function, not its module
        super().__setattr__(attr, value)


def guard_shadowed(package: str, names: tuple[str, ...]) -> None:
    """Keep the lazily re-exported functions ``names`` of ``package`` from being shadowed
    by the submodules of the same name.

    Importing submodule ``package.name`` makes the import system bind the *module* as
    attribute ``name`` of the package (``setattr(package, name, module)``), which would hide
    the function ``package.name.name`` that the package re-exports under that name.  The
    package's module type is switched to one whose ``__setattr__`` binds the function
    instead, so the function stays the package attribute whichever is imported first, and
    the submodule need not be imported with the package (it was, eagerly, to win that
    race).  ``import package.name as m`` then gives the function too, as it did when the
    package bound the function eagerly; ``sys.modules["package.name"]`` is the module.
    """
    mod = sys.modules[package]
    mod.__class__ = _ShadowGuard
    mod._shadowed = frozenset(names)  # type: ignore[attr-defined]


class _DeferredModule:
    """Stands for a module until an attribute is used, then imports it (see
    :func:`deferred_module`)."""

    __slots__ = ("_name",)

    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, attr: str) -> Any:
        return getattr(importlib.import_module(self._name), attr)

    def __repr__(self) -> str:
        return f"<deferred module {self._name!r}>"


def deferred_module(name: str) -> Any:
    """A stand-in for ``import name as alias`` that imports ``name`` on first attribute use.

    ``sp = deferred_module("sympy")`` at module level lets the module's functions write
    ``sp.Symbol(...)`` as usual while importing the module costs nothing until then (the
    module is imported by the first attribute access; :mod:`importlib` caches it).
    """
    return _DeferredModule(name)


class DeferredNames(Mapping[str, Any]):
    """A read-only mapping ``name -> getattr(module, name)`` over fixed names that imports
    ``module`` only when a value is looked up (membership and iteration do not)."""

    def __init__(self, module: str, names: tuple[str, ...]) -> None:
        self._module = module
        self._names = tuple(names)

    def __getitem__(self, key: str) -> Any:
        if key not in self._names:
            raise KeyError(key)
        return getattr(importlib.import_module(self._module), key)

    def __contains__(self, key: object) -> bool:
        return key in self._names

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)
