r"""Resumable sweeps: run a list of run specs through a function, store each result in SQLite.

:func:`run_sweep` is the Python API (used by ``flexhinf sweep`` and reusable from
``flexhinf reproduce``)::

    res = run_sweep(list_of_param_dicts, func, db="runs.sqlite", workers=2)

* ``func(params: dict) -> dict`` returns ``{"status": str, "metrics": {...}, "message": str}``
  (missing keys default to ``"converged"``, ``{}``, ``""``); an exception inside ``func`` is
  recorded as status ``"error"`` with its message (it does not stop the sweep).
* Every run is keyed by :func:`flexhinf.sim.store.run_key` of (sweep name, task name, task
  version, params): two sweeps over the same parameters own their own rows.  Runs already in
  the database are skipped, so an interrupted sweep (even by SIGKILL) resumes where it
  stopped, with every run present exactly once.
* The run count is checked against ``max_runs`` before the run list is built (a spec is
  expanded lazily; a generator of runs is read at most ``max_runs + 1`` items far).
* Tasks are named (:func:`flexhinf.sim.sweep_spec.registered_tasks`); a ``"module:function"``
  string runs arbitrary code and needs ``allow_code=True``.
* Executors: ``"serial"`` (in process), ``"process"`` (a local process pool, default) or
  ``"dask"`` (``dask.distributed``: a ``LocalCluster`` of ``workers`` processes, or an
  existing scheduler at ``scheduler="tcp://host:port"``, reached within
  ``connect_timeout`` seconds or :class:`~flexhinf.exceptions.ExecutorError`).  Only the
  calling process writes to the database, one transaction per finished run.
* Process-pool workers die with their parent: each sets ``PR_SET_PDEATHSIG`` (Linux) and
  polls its parent pid, so a SIGKILLed sweep leaves no worker (nor, once the workers are
  gone, multiprocessing's resource tracker) behind.
"""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sized
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Literal, get_args

from ..exceptions import ArgumentError, ExecutorError, SweepSpecError
from .store import RunRow, RunStore, run_key, versions
from .sweep_spec import DEFAULT_MAX_RUNS, SweepSpec, check_run_count, resolve_task

#: seconds between two checks of a pool worker that its parent is alive
PARENT_POLL = 0.5

#: where the runs execute (:func:`run_sweep`)
Executor = Literal["serial", "process", "dask"]
EXECUTORS: tuple[str, ...] = get_args(Executor)
#: status recorded for a run whose task raised.  The other row statuses are the task's own
#: (an open set: the built-in tasks return a :data:`~flexhinf.sim.status.RunStatus`)
ERROR_STATUS: Final = "error"


@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    ``rows`` are the stored runs of the given specs (in the order of the specs); ``skipped``
    were already present; ``ran`` were executed now; ``errors`` counts status "error".
    """

    rows: list[RunRow]
    total: int
    skipped: int
    ran: int
    errors: int
    wall_time: float
    db: str

    def by_status(self) -> dict[str, int]:
        """Counts per status."""
        out: dict[str, int] = {}
        for r in self.rows:
            out[r.status] = out.get(r.status, 0) + 1
        return out


def _call(func: Callable[[dict[str, Any]], Mapping[str, Any]], params: dict[str, Any]
          ) -> tuple[str, dict[str, Any], str, float, float]:
    t0 = time.time()
    try:
        out = func(dict(params)) or {}
        status = str(out.get("status", "converged"))
        metrics = dict(out.get("metrics", {}))
        msg = str(out.get("message", ""))
    except Exception as exc:  # recorded, the sweep goes on
        status, metrics = ERROR_STATUS, {}
        msg = f"{type(exc).__name__}: {exc} | " + traceback.format_exc(limit=3).replace(
            "\n", " ")[-400:]
    return status, metrics, msg, t0, time.time()


def _call_chunk(func: Callable[[dict[str, Any]], Mapping[str, Any]],
                chunk: list[tuple[str, dict[str, Any]]]
                ) -> list[tuple[str, tuple[str, dict[str, Any], str, float, float]]]:
    return [(k, _call(func, p)) for k, p in chunk]


def _chunks(items: list[Any], size: int) -> Iterator[list[Any]]:
    for i in range(0, len(items), size):
        yield items[i:i + size]


def run_sweep(specs: Iterable[Mapping[str, Any]] | SweepSpec,
              func: Callable[[dict[str, Any]], Mapping[str, Any]] | str | None = None, *,
              db: str | Path, sweep: str | None = None, task: str | None = None,
              task_version: str = "1", workers: int = 2, executor: Executor = "process",
              scheduler: str | None = None, chunk_size: int | None = None,
              progress: bool = True, retry_errors: bool = False, allow_code: bool = False,
              max_runs: int | None = DEFAULT_MAX_RUNS, connect_timeout: float = 5.0
              ) -> SweepResult:
    """Run every spec not yet in ``db`` and return all their stored rows.

    Parameters
    ----------
    specs
        Parameter dicts (JSON-serialisable; a list or any iterable), or a parsed
        :class:`SweepSpec` (then ``func``, ``sweep``, ``task`` and ``task_version`` come
        from it).
    func
        ``func(params) -> {"status", "metrics", "message"}``: a module-level callable
        (picklable) or a registered task name; a "module:function" string only with
        ``allow_code``.
    db
        SQLite file (created if missing).
    sweep, task, task_version
        Labels stored with each row; ``sweep`` (default ``"sweep"``), ``task`` (default: the
        function's qualified name) and ``task_version`` enter the run key.
    workers
        Worker processes (process pool / LocalCluster).
    executor
        ``"serial"``, ``"process"`` or ``"dask"``.
    scheduler
        Address of an existing Dask scheduler (implies ``executor="dask"``).
    chunk_size
        Runs per submitted task (default: balances overhead and progress).
    progress
        Show a tqdm progress bar on stderr.
    retry_errors
        Re-run stored runs whose status is ``"error"``.
    allow_code
        Accept a ``"module:function"`` task string (imports the module and runs the
        function: only for specs you trust).
    max_runs
        Refuse sweeps with more runs (checked before the run list is built); ``None``: no cap.
    connect_timeout
        Seconds to reach ``scheduler``.

    Raises
    ------
    SweepSpecError
        Empty run list, more than ``max_runs`` runs, non-serialisable parameters, unknown
        task or a code reference without ``allow_code``.
    DatabaseSchemaError
        ``db`` was written by another schema or is damaged (nothing is written then).
    OutputPathError
        ``db`` cannot be created or written (read-only file or folder, a directory).
    ExecutorError
        The Dask scheduler cannot be reached within ``connect_timeout``.
    """
    if max_runs is not None and (isinstance(max_runs, bool) or not isinstance(max_runs, int)
                                 or max_runs < 1):
        raise ArgumentError(f"max_runs: must be a positive integer or None (no cap), got "
                            f"{max_runs!r}")
    source: Iterable[Mapping[str, Any]]
    if isinstance(specs, SweepSpec):
        spec = specs
        spec.check_size(max_runs)
        source = spec.iter_runs()
        func = func or spec.task
        sweep = sweep or spec.name
        task = task or spec.task
        task_version = spec.task_version
    else:
        source = specs
    if func is None:
        raise ArgumentError("func: a task function (or task name) is required")
    fn = resolve_task(func, allow_code=allow_code)
    task = task or (func if isinstance(func, str) else
                    f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', '?')}")
    sweep = sweep or "sweep"
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ArgumentError(f"workers: must be a positive integer, got {workers!r}")
    if scheduler:
        executor = "dask"
    if executor not in EXECUTORS:
        raise ArgumentError(f"executor: must be 'serial', 'process' or 'dask', got "
                            f"{executor!r}")
    if not isinstance(connect_timeout, int | float) or not connect_timeout > 0:
        raise ArgumentError(f"connect_timeout: must be a positive number of seconds, got "
                            f"{connect_timeout!r}")
    if isinstance(source, Sized):
        check_run_count(len(source), max_runs)
    it = iter(source)
    runs = [dict(p) for p in (it if max_runs is None else itertools.islice(it, max_runs))]
    if max_runs is not None and len(runs) == max_runs and next(it, None) is not None:
        check_run_count(max_runs + 1, max_runs)
    if not runs:
        raise SweepSpecError("specs: the sweep has no runs")
    try:
        keyed = [(run_key(task, p, task_version, sweep=sweep), p) for p in runs]
    except TypeError as exc:
        raise SweepSpecError(f"specs: parameters must be JSON-serialisable ({exc})") from None
    order = list(dict.fromkeys(k for k, _ in keyed))
    unique = dict(keyed)
    t0 = time.perf_counter()
    # reach the scheduler before the database is created or opened (fail fast, write nothing)
    client = (connect_scheduler(scheduler, timeout=connect_timeout)
              if executor == "dask" and scheduler else None)
    try:
        store = RunStore(db)
    except BaseException:
        if client is not None:
            client.close()
        raise
    with store:
        if retry_errors:
            store.delete(r.key for r in store.rows(keys=order) if r.status == ERROR_STATUS)
        done = store.done_keys(order)
        pending = [(k, unique[k]) for k in order if k not in done]
        vers = versions()
        n_ran = 0
        bar = _bar(len(order), len(done), progress, sweep)
        try:
            def record(k: str, res: tuple[str, dict[str, Any], str, float, float]) -> None:
                nonlocal n_ran
                status, metrics, msg, ts, tf = res
                store.write(key=k, sweep=sweep, task=task, params=unique[k], status=status,
                            metrics=metrics, message=msg, started=ts, finished=tf,
                            run_versions=vers)
                n_ran += 1
                if bar is not None:
                    bar.update(1)

            if pending:
                size = chunk_size or max(1, min(8, len(pending) // (4 * workers) or 1))
                if executor == "serial":
                    for k, p in pending:
                        record(k, _call(fn, p))
                elif executor == "process":
                    _run_pool(fn, pending, size, workers, record)
                else:
                    _run_dask(fn, pending, size, workers, client, record)
        finally:
            if bar is not None:
                bar.close()
            if client is not None:
                client.close()
        rows = {r.key: r for r in store.rows(keys=order)}
    out = [rows[k] for k in order if k in rows]
    return SweepResult(rows=out, total=len(order), skipped=len(done), ran=n_ran,
                       errors=sum(r.status == ERROR_STATUS for r in out),
                       wall_time=time.perf_counter() - t0, db=str(db))


def _bar(total: int, initial: int, progress: bool, name: str) -> Any:
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=name, unit="run", file=sys.stderr,
                smoothing=0.05)


def die_with_parent(parent_pid: int, poll: float = PARENT_POLL) -> None:
    """Make the calling (worker) process exit when process ``parent_pid`` is gone.

    A process-pool initializer: on Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` has the kernel
    kill the worker when its parent dies; everywhere a daemon thread also polls
    ``os.getppid()`` every ``poll`` seconds (an orphan is re-parented, so its parent pid
    changes) and exits the process.  A worker started after its parent died exits at once.
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no libc / prctl
            pass
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(poll)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="flexhinf-parent-watch", daemon=True).start()


def _run_pool(fn: Callable[..., Any], pending: list[tuple[str, dict[str, Any]]], size: int,
              workers: int, record: Callable[..., None]) -> None:
    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                initializer=die_with_parent,
                                initargs=(os.getpid(),)) as pool:
        futs = [pool.submit(_call_chunk, fn, ch) for ch in _chunks(pending, size)]
        try:
            for fut in cf.as_completed(futs):
                for k, res in fut.result():
                    record(k, res)
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def connect_scheduler(address: str, *, timeout: float = 5.0) -> Any:
    """A ``dask.distributed.Client`` connected to the scheduler at ``address``.

    Raises
    ------
    ExecutorError
        The scheduler does not answer within ``timeout`` seconds (or the address is
        malformed); the message names the address.
    """
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise ExecutorError(f"--scheduler {address!r}: dask.distributed is not installed "
                            f"({exc}); it is the optional extra 'cluster': "
                            f"pip install 'flexhinf[cluster]'") from None
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ExecutorError(
            f"--scheduler {address!r}: cannot reach a Dask scheduler within {timeout:g} s "
            f"({type(exc).__name__}: {exc}); check the address (tcp://HOST:PORT) and that "
            "the scheduler is running") from None


def check_scheduler(address: str, *, timeout: float = 5.0) -> None:
    """Connect to the Dask scheduler at ``address`` and disconnect (fail fast before any
    computation); :class:`~flexhinf.exceptions.ExecutorError` if it cannot be reached."""
    connect_scheduler(address, timeout=timeout).close()


def _run_dask(fn: Callable[..., Any], pending: list[tuple[str, dict[str, Any]]], size: int,
              workers: int, client: Any, record: Callable[..., None]) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise ExecutorError(f"executor 'dask': dask.distributed is not installed ({exc}); it "
                            f"is the optional extra 'cluster': pip install 'flexhinf[cluster]'"
                            ) from None

    cluster = None
    own = client is None  # a given client (an external scheduler) is closed by the caller
    if own:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    try:
        futs = [client.submit(_call_chunk, fn, ch, pure=False) for ch in _chunks(pending, size)]
        for fut in as_completed(futs):
            for k, res in fut.result():
                record(k, res)
    finally:
        if own:
            client.close()
        if cluster is not None:
            cluster.close()
