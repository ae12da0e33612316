"""Numba kernels compiled on first use, and imported only then.

``from numba import njit`` costs about half a second of CPU (LLVM bindings, typing
registries) even when every kernel is already in numba's on-disk cache, so a module that
only *defines* kernels should not pay it.  :func:`njit` here takes the options of
:func:`numba.njit` (``cache=True`` ...) and returns a :class:`LazyKernel`: numba is imported
and the function compiled (or loaded from the cache) at its first call, never at import.

A kernel may also have a NumPy path for small arguments (:meth:`LazyKernel.numpy_path`):
then calls whose arguments the path's ``use`` predicate accepts run in NumPy and never
import numba (a small HJI problem solves without it).  The NumPy paths of the kernels of
module ``pkg.mod`` live in the module ``pkg.mod_numpy`` (imported with the first call of
one of them), so kernel modules hold only kernels.

When to stop taking the NumPy paths is a rent-or-buy decision: a NumPy path is up to a
few times slower per call than the compiled loop (the scatters are as fast, the
triangular solve 3x slower), but compiling costs a fixed price once per process
(importing numba, which also imports SciPy, and loading the first kernel from the cache,
which sets up numba's typing context: 1.3-2.5 s of CPU on the benchmark machine).  So a
process takes the NumPy paths until the *extra* work done in them -- what each call costs
beyond the compiled kernel, estimated per kernel by its ``work`` function -- reaches
:data:`NUMPY_BUDGET` (about 1 s, below that fixed price), and the compiled kernels from
then on, or as soon as numba is imported anyway (by a simulation).  A process therefore
pays at most about twice the better of the two choices (the classic ski-rental bound): a
one-shot solve up to n = 18 with V of degree 6 never imports numba, a long loop of solves
runs compiled after its first second or so of extra work.  The work is counted in
elements, not timed, so which path a call takes does not depend on the machine's load.
Results agree to rounding, most of them to the bit
(``tests/series/test_kernels_numpy.py``).

Limitation: a lazy kernel is a Python object, not a numba dispatcher, so other compiled
code cannot call it; kernels that compiled code calls use :func:`numba.njit` directly (the
simulation kernels of :mod:`flexhinf.models` and :mod:`flexhinf.sim`).
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import sys
import threading
from collections.abc import Callable
from typing import Any

#: "auto" (default): the rule below; True: every call a NumPy path accepts takes it;
#: False: every call goes to numba (tests and benchmarks compare the two)
NUMPY_PATHS: bool | str = "auto"
#: extra work (in element-equivalents of about 67 ns, see :meth:`LazyKernel.numpy_path`
#: and the weights of :mod:`flexhinf.series._kernels_numpy`) a process may do in NumPy
#: paths before it switches to the compiled kernels: about 1 s on the benchmark machine,
#: below the price of importing numba and loading its cached kernels there (1.3-2.5 s of
#: CPU measured beside 0.2 s for NumPy alone)
NUMPY_BUDGET = 15_000_000
#: element-equivalents charged per NumPy-path call (its fixed overhead)
CALL_COST = 2_000

_numpy_work = 0

_lock = threading.Lock()
_loaded_fallbacks: set[str] = set()


class LazyKernel:
    """A numba kernel compiled at its first call (see the module docstring)."""

    def __init__(self, func: Callable[..., Any], options: dict[str, Any]) -> None:
        functools.update_wrapper(self, func)
        self.py_func = func
        self.options = dict(options)
        self._dispatcher: Any = None
        self._numpy: Callable[..., Any] | None = None
        self._use: Callable[..., bool] | None = None
        self._work: Callable[..., int] | None = None
        self._paths_loaded = False

    # -- NumPy path -----------------------------------------------------------------
    def numpy_path(self, use: Callable[..., bool], work: Callable[..., int] | None = None
                   ) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
        """Decorator: register ``impl`` (same signature and results as the kernel) for the
        calls where ``use(*args)`` is true; ``work(*args)`` is what the call costs beyond
        the compiled kernel, in element-equivalents (charged to :data:`NUMPY_BUDGET` with
        :data:`CALL_COST` per call)."""
        def register(impl: Callable[..., Any]) -> Callable[..., Any]:
            self._numpy, self._use, self._work = impl, use, work
            return impl
        return register

    def _load_numpy_paths(self) -> None:
        mod = f"{self.py_func.__module__}_numpy"
        with _lock:
            if mod not in _loaded_fallbacks:
                if importlib.util.find_spec(mod) is not None:
                    importlib.import_module(mod)
                _loaded_fallbacks.add(mod)
        self._paths_loaded = True

    # -- numba ------------------------------------------------------------------------
    @property
    def dispatcher(self) -> Any:
        """The numba dispatcher (imports numba and compiles / loads from the cache)."""
        if self._dispatcher is None:
            with _lock:
                if self._dispatcher is None:
                    from numba import njit as _njit

                    self._dispatcher = _njit(**self.options)(self.py_func)
        return self._dispatcher

    @property
    def compiled(self) -> bool:
        """True once numba has been set up for this kernel."""
        return self._dispatcher is not None

    def __call__(self, *args: Any) -> Any:
        global _numpy_work
        if not self._paths_loaded:
            self._load_numpy_paths()
        if self._numpy is not None and numpy_paths_active() and self._use(*args):  # type: ignore[misc]
            _numpy_work += CALL_COST + (int(self._work(*args)) if self._work else 0)
            return self._numpy(*args)
        return self.dispatcher(*args)

    def __repr__(self) -> str:
        return f"<lazy numba kernel {self.py_func.__module__}.{self.py_func.__qualname__}>"


def numpy_paths_active() -> bool:
    """Whether a kernel call now takes its NumPy path (when it has one and its ``use``
    predicate accepts the arguments): the rule of the module docstring.  Code that can
    compute a batch of kernel results at once in NumPy uses it to stay consistent (to
    the bit) with the per-call results."""
    return NUMPY_PATHS is not False and (
        NUMPY_PATHS is True or (_numpy_work < NUMPY_BUDGET and "numba" not in sys.modules))


def njit(*args: Any, **options: Any) -> Any:
    """Drop-in for :func:`numba.njit` (``@njit`` or ``@njit(cache=True, ...)``) that defers
    importing numba and compiling to the first call; returns a :class:`LazyKernel`."""
    if args and callable(args[0]) and len(args) == 1 and not options:
        return LazyKernel(args[0], {})
    if args:
        raise TypeError("flexhinf._jit.njit: explicit signatures would compile at import; "
                        "pass options only (cache=True, ...)")
    return lambda func: LazyKernel(func, options)
