"""``flexhinf sweep``: run a TOML sweep spec into an SQLite database; status; CSV export.

Usage::

    flexhinf sweep SPEC.toml [--workers N] [--scheduler ADDR] [--db FILE] [--executor E]
                             [--max-runs N] [--allow-code]
    flexhinf sweep status --db FILE
    flexhinf sweep export --db FILE --csv OUT.csv [--sweep NAME]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    """Register the ``sweep`` command."""
    p = sub.add_parser(
        "sweep", help="run a parameter sweep (grid / Monte-Carlo) into an SQLite database",
        description="Run SPEC.toml (resumable: runs already in --db are skipped), or "
                    "'status' / 'export' an existing database.")
    p.add_argument("target", metavar="SPEC.toml|status|export",
                   help="sweep spec to run, or 'status' / 'export'")
    p.add_argument("--db", default=None, metavar="FILE",
                   help="SQLite results file (default: SPEC with suffix .sqlite)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="local worker processes (default 2)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="address of an existing Dask scheduler (implies --executor dask)")
    p.add_argument("--executor", default="process", choices=("process", "dask", "serial"),
                   help="local process pool (default), Dask LocalCluster, or in-process")
    p.add_argument("--csv", default=None, metavar="OUT", help="export: CSV file to write")
    p.add_argument("--sweep", default=None, metavar="NAME", help="export: only this sweep")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--retry-errors", action="store_true",
                   help="re-run stored runs whose status is 'error'")
    p.add_argument("--max-runs", type=int, default=None, metavar="N",
                   help="refuse sweeps with more than N runs (default "
                        f"{_default_max_runs():,}); 0: no cap")
    p.add_argument("--allow-code", action="store_true",
                   help="RUNS CODE: accept task = 'module:function' in the spec (imports "
                        "the module and calls the function); only for specs you trust")
    p.set_defaults(func=run)


def _default_max_runs() -> int:
    from ..sim.sweep_spec import DEFAULT_MAX_RUNS

    return DEFAULT_MAX_RUNS


def run(args: argparse.Namespace) -> int:
    """Execute ``flexhinf sweep``."""
    from ..exceptions import ArgumentError
    from ..sim.store import RunStore

    if args.target in ("status", "export"):
        if not args.db:
            raise ArgumentError(f"--db: required for 'sweep {args.target}'")
        if not Path(args.db).exists():
            raise ArgumentError(f"--db: no such file {args.db}")
        with RunStore(args.db, readonly=True) as store:
            if args.target == "status":
                counts = store.status_counts()
                total = sum(sum(c.values()) for c in counts.values())
                print(f"{args.db}: {total} run(s)")
                for sw, c in sorted(counts.items()):
                    parts = ", ".join(f"{k}: {v}" for k, v in sorted(c.items()))
                    print(f"  {sw}: {sum(c.values())} ({parts})")
                return 0
            if not args.csv:
                raise ArgumentError("--csv: required for 'sweep export'")
            n = store.export_csv(args.csv, sweep=args.sweep)
            print(f"wrote {n} run(s) to {args.csv}")
            return 0
    from ..experiments import sweep_tasks  # noqa: F401  (registers the built-in tasks)
    from ..sim.sweep import run_sweep
    from ..sim.sweep_spec import load_spec

    if args.workers < 1:
        raise ArgumentError(f"--workers: must be >= 1, got {args.workers}")
    if args.max_runs is not None and args.max_runs < 0:
        raise ArgumentError(f"--max-runs: must be >= 0 (0: no cap), got {args.max_runs}")
    max_runs = _default_max_runs() if args.max_runs is None else (args.max_runs or None)
    spec = load_spec(args.target, allow_code=args.allow_code)
    spec.check_size(max_runs)
    db = args.db or str(Path(args.target).with_suffix(".sqlite"))
    res = run_sweep(spec, db=db, workers=args.workers, executor=args.executor,
                    scheduler=args.scheduler,
                    progress=not args.no_progress and sys.stderr.isatty(),
                    retry_errors=args.retry_errors, allow_code=args.allow_code,
                    max_runs=max_runs)
    per_status = ", ".join(f"{k}: {v}" for k, v in sorted(res.by_status().items()))
    print(f"sweep {spec.name!r}: {res.total} run(s), {res.skipped} already done, {res.ran} run "
          f"now in {res.wall_time:.1f} s ({per_status}); db: {db}")
    return 0
