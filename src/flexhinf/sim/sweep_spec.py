r"""Sweep specifications: a grid or a Monte-Carlo design over named parameters.

TOML form (all tables but ``[sweep]`` optional)::

    [sweep]
    name = "ch5-steps"           # rows are tagged with it
    task = "arm_step"            # a registered task (see registered_tasks())
    design = "grid"              # "grid" or "montecarlo"
    samples = 100                # montecarlo: draws per grid point
    seed = 1                     # montecarlo: generator seed

    [fixed]                      # values shared by every run
    modes = 6

    [grid]                       # cartesian product of the lists
    amplitude = [0.5, 1.0, 2.0]
    order = [1, 3]

    [random]                     # montecarlo: one distribution per parameter
    payload = { uniform = [0.03, 0.06] }
    gamma = { normal = [1.0, 0.1] }
    controller = { choice = ["lqr", "cubic"] }

    [arm]                        # optional: the arm (tasks with an ``arm`` parameter)
    payload_mass = 0.06          # same sections / keys as ``flexhinf model --config``

Tasks are *named*: those registered with :func:`register_tasks` (the built-ins of
:data:`flexhinf.experiments.sweep_tasks.TASKS`, registered when that module is imported, as
``flexhinf sweep`` does: this layer names no task of a higher one) plus the entry points
that installed packages declare in the group :data:`ENTRY_POINT_GROUP`
(``flexhinf.sweep_tasks``).  A spec is data: a ``"module:function"`` reference imports a
module and calls a function with the parameters, i.e. runs code, and is refused unless
``allow_code=True`` (``--allow-code`` on the command line); see ``docs/sim.md``.

The arm of a task that declares an ``arm`` parameter (``max_step``, ``arm_step``) is given by
``[arm]`` / ``[damping]`` / ``[model]`` tables (the sections of a ``flexhinf model --config``
file) or by ``[sweep] arm = "FILE.toml"`` (relative to the spec); it is validated when the
spec is read and passed to every run as canonical JSON (:func:`arm_config`), so the stored
parameters (and the run keys) hold the whole arm.

The number of runs is computed from the spec (:meth:`SweepSpec.count`) before any run is
generated, and runs are generated lazily (:meth:`SweepSpec.iter_runs`); more than
``max_runs`` (default :data:`DEFAULT_MAX_RUNS`) raise
:class:`~flexhinf.exceptions.SweepSpecError` naming the count and the cap.

Every parameter name must be one the task declares (its ``PARAMS`` mapping of defaults);
unknown names, unknown tables / keys, an empty grid list or an empty design raise
:class:`~flexhinf.exceptions.SweepSpecError` before anything is run or written.  Each run
receives the task's defaults overridden by ``fixed``, the grid point and the draws (plus an
integer ``seed`` per Monte-Carlo run), so the stored parameters are the run's full input.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import itertools
import json
import math
import tomllib
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError, PhysicalParameterError, SweepSpecError

#: task names -> "module:function" registered by the layers that own the tasks
#: (:func:`register_tasks`; the built-ins: :data:`flexhinf.experiments.sweep_tasks.TASKS`)
_REGISTERED: dict[str, str] = {}

#: entry-point group in which installed packages declare more named tasks
ENTRY_POINT_GROUP = "flexhinf.sweep_tasks"

#: default cap on the number of runs of one sweep (override: ``max_runs=`` / ``--max-runs``)
DEFAULT_MAX_RUNS = 100_000

_ARM_TABLES = ("arm", "damping", "model")
_TABLES = {"sweep", "fixed", "grid", "random", *_ARM_TABLES}
_SWEEP_KEYS = {"name", "task", "design", "samples", "seed", "task_version", "arm"}
_MAX_SPEC_BYTES = 1 << 20


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep: task reference, the declared parameters and the list of runs."""

    name: str
    task: str
    design: str
    fixed: dict[str, Any]
    grid: dict[str, list[Any]]
    random: dict[str, dict[str, Any]]
    samples: int = 1
    seed: int = 0
    task_version: str = "1"
    defaults: dict[str, Any] = field(default_factory=dict)

    def count(self) -> int:
        """Number of runs, computed from the design (nothing is generated)."""
        n = math.prod(len(v) for v in self.grid.values())
        return n * self.samples if self.design == "montecarlo" else n

    def check_size(self, max_runs: int | None = DEFAULT_MAX_RUNS) -> int:
        """The number of runs; :class:`SweepSpecError` if it exceeds ``max_runs``."""
        return check_run_count(self.count(), max_runs)

    def iter_runs(self) -> Iterator[dict[str, Any]]:
        """Full parameter dict of every run, in a deterministic order, generated lazily."""
        names = list(self.grid)
        points = itertools.product(*[self.grid[k] for k in names]) if names else iter([()])
        rng = np.random.default_rng(self.seed)
        for pt in points:
            base = dict(self.defaults)
            base.update(self.fixed)
            base.update(dict(zip(names, pt)))
            if self.design == "grid":
                yield base
                continue
            for _ in range(self.samples):
                run = dict(base)
                for k, dist in self.random.items():
                    run[k] = _draw(rng, k, dist)
                if "seed" in self.defaults:
                    run["seed"] = int(rng.integers(0, 2**31 - 1))
                yield run

    def runs(self, *, max_runs: int | None = DEFAULT_MAX_RUNS) -> list[dict[str, Any]]:
        """All runs as a list (refused above ``max_runs``, checked before allocating)."""
        self.check_size(max_runs)
        return list(self.iter_runs())


def check_run_count(n: int, max_runs: int | None = DEFAULT_MAX_RUNS) -> int:
    """Return ``n``, or raise :class:`SweepSpecError` if it exceeds ``max_runs`` (None: no cap)."""
    if max_runs is not None and n > max_runs:
        raise SweepSpecError(
            f"the sweep has {n:,} runs, more than the cap of {max_runs:,}; reduce the grid / "
            f"samples, or raise the cap with --max-runs N on the command line (max_runs=N "
            "in Python)")
    return n


def _draw(rng: np.random.Generator, name: str, dist: Mapping[str, Any]) -> Any:
    (kind, args), = dist.items()
    if kind == "uniform":
        return float(rng.uniform(args[0], args[1]))
    if kind == "normal":
        return float(rng.normal(args[0], args[1]))
    if kind == "choice":
        return args[int(rng.integers(0, len(args)))]
    raise SweepSpecError(f"random.{name}: unknown distribution {kind!r}")


def register_tasks(tasks: Mapping[str, str]) -> None:
    """Register named tasks (name -> ``"module:function"``, imported only when used).

    Called by the layer that owns the tasks (the built-ins: importing
    ``flexhinf.experiments.sweep_tasks``); a name registered twice must name the same
    function (:class:`SweepSpecError` otherwise).
    """
    for name, ref in tasks.items():
        if not isinstance(name, str) or not isinstance(ref, str) or ":" not in ref:
            raise SweepSpecError(f"register_tasks: expected name -> 'module:function' "
                                 f"strings, got {name!r} -> {ref!r}")
        if _REGISTERED.get(name, ref) != ref:
            raise SweepSpecError(f"register_tasks: task {name!r} is already registered as "
                                 f"{_REGISTERED[name]!r}, not {ref!r}")
        _REGISTERED[name] = ref


def registered_tasks() -> dict[str, str]:
    """Named tasks: those registered with :func:`register_tasks` (the built-ins, once
    ``flexhinf.experiments.sweep_tasks`` is imported) and the entry points of the group
    :data:`ENTRY_POINT_GROUP` declared by installed packages (a registered name wins)."""
    out = dict(_REGISTERED)
    eps: Iterable[importlib.metadata.EntryPoint]
    try:
        eps = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception:  # a broken installed distribution must not break the built-ins
        eps = ()
    for ep in eps:
        out.setdefault(ep.name, ep.value)
    return out


def resolve_task(task: str | Callable[..., Any], *, allow_code: bool = False
                 ) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """A task function from a registered name or a callable.

    A ``"module:function"`` string imports ``module`` and runs ``function``: it is accepted
    only with ``allow_code=True`` (``--allow-code``), since a spec file is otherwise data.
    """
    if callable(task):
        return task
    if not isinstance(task, str):
        raise SweepSpecError(f"sweep.task: must be a task name (a string), got "
                             f"{type(task).__name__}")
    tasks = registered_tasks()
    if task in tasks:
        ref = tasks[task]
    elif ":" in task and allow_code:
        ref = task
    elif ":" in task:
        raise SweepSpecError(
            f"sweep.task: {task!r} is not a registered task (registered: {sorted(tasks)}); "
            "a 'module:function' reference imports and runs arbitrary code, and is refused "
            "unless you pass --allow-code (allow_code=True in Python); see docs/sim.md")
    else:
        raise SweepSpecError(f"sweep.task: unknown task {task!r}; registered tasks: "
                             f"{sorted(tasks)}" + ("" if tasks else
                             " (the built-in tasks are registered by importing "
                             "flexhinf.experiments.sweep_tasks, as `flexhinf sweep` does)"))
    mod, _, fn = ref.partition(":")
    try:
        f = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError, ValueError) as exc:
        raise SweepSpecError(f"sweep.task: cannot import {ref!r} ({exc})") from None
    if not callable(f):
        raise SweepSpecError(f"sweep.task: {ref!r} is not callable")
    return f


def arm_config(data: Mapping[str, Any], *, source: str = "arm") -> str:
    """Validate an arm configuration (the sections ``arm`` / ``damping`` / ``model`` of a
    ``flexhinf model --config`` file) and return it as canonical JSON (the task parameter)."""
    from ..params import from_mapping

    try:
        from_mapping(data)
    except (PhysicalParameterError, ConfigError) as exc:
        raise SweepSpecError(f"{source}: invalid arm configuration: {exc}") from None
    return json.dumps(dict(data), sort_keys=True, separators=(",", ":"))


def arm_parameters(config: str) -> Any:
    """The :class:`~flexhinf.params.ArmParameters` of an :func:`arm_config` string
    (``""``: the default arm)."""
    from ..params import ArmParameters, from_mapping

    if not config:
        return ArmParameters()
    try:
        data = json.loads(config)
    except (TypeError, ValueError) as exc:
        raise SweepSpecError(f"arm: not an arm configuration (JSON) ({exc})") from None
    return from_mapping(data)


def task_defaults(func: Callable[..., Any]) -> dict[str, Any]:
    """The task's declared parameters (its ``PARAMS`` attribute), or {} if none."""
    return dict(getattr(func, "PARAMS", {}))


def parse_spec(data: Mapping[str, Any], *, source: str = "spec", allow_code: bool = False,
               base_dir: str | Path | None = None) -> SweepSpec:
    """Validate a spec mapping (as loaded from TOML) and return a :class:`SweepSpec`.

    ``allow_code`` admits a ``"module:function"`` task (runs code); ``base_dir`` is the
    folder a relative ``[sweep] arm`` path is read from (default: the current folder).
    Nothing is generated: the run count is computed (:meth:`SweepSpec.count`).
    """
    if not isinstance(data, Mapping):
        raise SweepSpecError(f"{source}: expected a table, got {type(data).__name__}")
    bad = set(data) - _TABLES
    if bad:
        raise SweepSpecError(f"{source}: unknown table(s) {sorted(bad)}; allowed "
                             f"{sorted(_TABLES)}")
    sw = data.get("sweep")
    if not isinstance(sw, Mapping) or "task" not in sw:
        raise SweepSpecError(f"{source}: a [sweep] table with 'task' is required")
    badk = set(sw) - _SWEEP_KEYS
    if badk:
        raise SweepSpecError(f"{source}: unknown key(s) in [sweep]: {sorted(badk)}; allowed "
                             f"{sorted(_SWEEP_KEYS)}")
    design = sw.get("design", "grid")
    if design not in ("grid", "montecarlo"):
        raise SweepSpecError(f"sweep.design: must be 'grid' or 'montecarlo', got {design!r}")
    for table in ("fixed", "grid", "random", *_ARM_TABLES):
        if table in data and not isinstance(data[table], Mapping):
            raise SweepSpecError(f"{source}: [{table}] must be a table, got "
                                 f"{type(data[table]).__name__}")
    func = resolve_task(sw["task"], allow_code=allow_code)
    defaults = task_defaults(func)
    fixed = dict(data.get("fixed", {}))
    grid = dict(data.get("grid", {}))
    random = dict(data.get("random", {}))
    allowed = set(defaults)
    arm_tables = {t: data[t] for t in _ARM_TABLES if t in data}
    if "arm" in fixed or "arm" in grid or "arm" in random:
        raise SweepSpecError(f"{source}: give the arm as an [arm] table or as [sweep] arm = "
                             "'FILE.toml', not as a parameter")
    if arm_tables or "arm" in sw:
        if "arm" not in defaults:
            raise SweepSpecError(f"{source}: task {sw['task']!r} takes no arm configuration "
                                 f"(its parameters: {sorted(defaults)})")
        if arm_tables and "arm" in sw:
            raise SweepSpecError(f"{source}: give the arm either as [arm] / [damping] / "
                                 "[model] tables or as [sweep] arm = 'FILE.toml', not both")
        if arm_tables:
            fixed["arm"] = arm_config(arm_tables, source=f"{source}: [arm]")
        else:
            fixed["arm"] = _arm_file(sw["arm"], base_dir, source)
    if allowed:
        for table, keys in (("fixed", fixed), ("grid", grid), ("random", random)):
            unknown = sorted(set(keys) - allowed)
            if unknown:
                raise SweepSpecError(
                    f"{table}: unknown parameter(s) {unknown} for task {sw['task']!r}; "
                    f"allowed: {sorted(allowed)}")
    for k, v in grid.items():
        if not isinstance(v, list):
            raise SweepSpecError(f"grid.{k}: expected a list of values, got {v!r}")
        if not v:
            raise SweepSpecError(f"grid.{k}: empty list: the grid would have no runs")
    for k, v in random.items():
        if not isinstance(v, Mapping) or len(v) != 1:
            raise SweepSpecError(f"random.{k}: expected one of {{uniform=[lo, hi]}}, "
                                 f"{{normal=[mu, sigma]}}, {{choice=[...]}}, got {v!r}")
        (kind, args), = v.items()
        if kind not in ("uniform", "normal", "choice") or not isinstance(args, list):
            raise SweepSpecError(f"random.{k}: unknown distribution {kind!r} (uniform, "
                                 "normal, choice with a list of arguments)")
        if kind in ("uniform", "normal"):
            if len(args) != 2 or not all(
                    isinstance(a, int | float) and not isinstance(a, bool)
                    and math.isfinite(a) for a in args):
                raise SweepSpecError(f"random.{k}: {kind} needs two finite numbers, got "
                                     f"{args!r}")
            if kind == "normal" and args[1] < 0:
                raise SweepSpecError(f"random.{k}: normal sigma must be >= 0, got "
                                     f"{args[1]!r}")
            if kind == "uniform" and args[0] > args[1]:
                raise SweepSpecError(f"random.{k}: uniform needs lo <= hi, got {args!r}")
        if kind == "choice" and not args:
            raise SweepSpecError(f"random.{k}: empty choice list")
    if design == "grid" and random:
        raise SweepSpecError("random: only allowed with design = 'montecarlo'")
    samples = sw.get("samples", 1)
    if design == "montecarlo":
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise SweepSpecError(f"sweep.samples: must be a positive integer, got {samples!r}")
    else:
        samples = 1
    seed = sw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise SweepSpecError(f"sweep.seed: must be an integer, got {seed!r}")
    spec = SweepSpec(name=str(sw.get("name", "sweep")), task=str(sw["task"]), design=design,
                     fixed=fixed, grid=grid, random=random, samples=int(samples),
                     seed=int(seed), task_version=str(sw.get("task_version", "1")),
                     defaults=defaults)
    if spec.count() == 0:
        raise SweepSpecError(f"{source}: the design has no runs")
    return spec


def _read_toml(p: Path, what: str) -> dict[str, Any]:
    """A small TOML file as a dict, with one clear error per way reading it can fail."""
    if p.is_dir():
        raise SweepSpecError(f"{what}: {p} is a directory, not a TOML file")
    try:
        with open(p, "rb") as fh:
            raw = fh.read(_MAX_SPEC_BYTES + 1)
    except FileNotFoundError:
        raise SweepSpecError(f"{what}: file not found: {p}") from None
    except OSError as exc:
        raise SweepSpecError(f"{what}: cannot read {p} ({exc.strerror})") from None
    if len(raw) > _MAX_SPEC_BYTES:
        raise SweepSpecError(f"{what}: {p} is larger than {_MAX_SPEC_BYTES:,} bytes; a "
                             "sweep spec is a small TOML file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SweepSpecError(f"{what}: {p} is not a UTF-8 text file (byte {exc.start}); "
                             "expected a TOML file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepSpecError(f"{what} {p}: TOML syntax error: {exc}") from None


def _arm_file(ref: Any, base_dir: str | Path | None, source: str) -> str:
    if not isinstance(ref, str) or not ref:
        raise SweepSpecError(f"sweep.arm: must be the path of an arm TOML file, got {ref!r}")
    p = Path(ref)
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    return arm_config(_read_toml(p, "sweep.arm"), source=str(p))


def load_spec(path: str | Path, *, allow_code: bool = False) -> SweepSpec:
    """Read and validate a TOML sweep spec (see :func:`parse_spec`)."""
    p = Path(path)
    data = _read_toml(p, "spec")
    return parse_spec(data, source=str(p), allow_code=allow_code, base_dir=p.parent)
