"""Shared helpers for the benchmarks: timing with medians, machine/version info, result files."""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from importlib import metadata
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def median_time(fn: Callable[[], object], *, repeat: int = 7, number: int = 1) -> float:
    """Median over ``repeat`` runs of the time per call (``number`` calls per run), seconds."""
    fn()  # warm-up (JIT compilation, caches)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t) / number)
    return statistics.median(times)


def times(fn: Callable[[], object], repeat: int) -> list[float]:
    """Wall times [s] of ``repeat`` single calls (no warm-up; take the median)."""
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def environment() -> dict:
    """Machine, load and package versions for the result file."""
    pkgs = {}
    for name in ("numpy", "scipy", "sympy", "control", "numba", "slycot", "cvxpy", "dask",
                 "flexhinf"):
        try:
            pkgs[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    try:
        load = os.getloadavg()
    except OSError:  # pragma: no cover
        load = None
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh
                        if ln.startswith("model name")), cpu)
    except OSError:  # pragma: no cover
        pass
    return {
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "cpu": cpu,
        "command": " ".join([sys.executable.split("/")[-1]] + sys.argv),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_at_start": load,
        "packages": pkgs,
        "note": "shared, noisy machine: medians over repeats; compare ratios, not absolute times",
    }


def write_results(name: str, payload: dict, markdown: str) -> None:
    """Write ``bench/results/<name>.json`` and ``.md``."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(payload, indent=2) + "\n")
    (RESULTS / f"{name}.md").write_text(markdown)


def summarise_runs(row: dict, walls: dict[str, list[float]], cpus: dict[str, list[float]],
                   names: Iterable[str]) -> None:
    """Put the wall / CPU medians and runs of each tree in ``names`` into ``row``, and the
    before / after ratios when a "before" tree was run (bench/startup.py, bench/matfile.py)."""
    names = list(names)
    for name in names:
        row[f"{name}_wall_median_s"] = statistics.median(walls[name])
        row[f"{name}_cpu_median_s"] = statistics.median(cpus[name])
        row[f"{name}_wall_runs_s"] = walls[name]
        row[f"{name}_cpu_runs_s"] = cpus[name]
    if "before" in names:
        row["wall_ratio_before_over_after"] = (row["before_wall_median_s"]
                                               / row["after_wall_median_s"])
        row["cpu_ratio_before_over_after"] = (row["before_cpu_median_s"]
                                              / row["after_cpu_median_s"])


def run_header(env: dict) -> list[str]:
    """The Command / Date / Machine / Python lines that head a result file (the last without
    its Markdown line break), from :func:`environment` plus the load average at the end."""
    return [f"Command: `{env['command']}`  ", f"Date: {env['date']}  ",
            f"Machine: {env['cpu']}, {env['cpus']} cores (shared; load average "
            f"{env['load_average_at_start']} at start, {env['load_average_at_end']} at end)  ",
            f"Python {env['python']}; "
            + ", ".join(f"{k} {v}" for k, v in env["packages"].items())]
