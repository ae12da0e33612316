"""``flexhinf reproduce``: regenerate the thesis's figures and claims with a verdict report."""

from __future__ import annotations

import argparse
import datetime as _dt
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._version import __version__
from ..provenance import versions

if TYPE_CHECKING:
    from ..experiments.base import ChapterResult, Mode

    #: the chapters and meta record of an existing claims.json
    Loaded = tuple[list[ChapterResult], dict[str, Any]]


def register(sub: argparse._SubParsersAction) -> None:
    """Register the ``reproduce`` command."""
    p = sub.add_parser("reproduce", help="regenerate every figure and claim of the thesis",
                       description="Run the experiments of every chapter and write claims.json, "
                                   "figures and report.md / report.html to --out.")
    p.add_argument("--out", default="flexhinf-results", metavar="DIR",
                   help="output folder (default ./flexhinf-results)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--fast", action="store_true", help="smoke run at coarse resolution")
    g.add_argument("--full", action="store_true", help="refined searches and sweeps")
    p.add_argument("--only", default=None, metavar="CHAPTERS",
                   help="comma-separated chapter keys, e.g. ch2,ch4")
    p.add_argument("--jobs", type=int, default=2, metavar="N", help="local worker processes")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="address of an existing Dask scheduler")
    p.add_argument("--replace", action="store_true",
                   help="with --only: replace an existing report / claims.json by the chapters "
                        "run now (default: merge them into it)")
    p.set_defaults(func=run)


def _git_commit() -> str | None:
    """HEAD of the checkout the package runs from (``-dirty`` if it has local changes);
    None when it is not a git checkout (the report then states the installed version)."""
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        if out.returncode != 0 or not out.stdout.strip():
            return None
        head = out.stdout.strip()
        st = subprocess.run(["git", "-C", str(here), "status", "--porcelain",
                             "--untracked-files=no"], capture_output=True, text=True, timeout=5)
        return head + ("-dirty" if st.returncode == 0 and st.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _numba_cache_empty() -> bool:
    """True when no compiled kernel of flexhinf is cached yet (first run compiles them)."""
    root = Path(__file__).resolve().parents[1]
    return not any(root.glob("*/__pycache__/*.nbi"))


def install_interrupt_handler(grace: float = 2.0):
    """Make Ctrl-C stop a run within about ``grace`` seconds.

    On SIGINT the main thread gets ``KeyboardInterrupt`` as usual (so every ``finally`` /
    transaction in progress is unwound and nothing half-written is published: outputs are
    written atomically at the end, the sweep store commits row by row); worker processes
    still busy after ``grace`` seconds (a compiled simulation does not see the signal until
    it returns, and a process pool waits for its running tasks on shutdown) are terminated.
    Returns a function that restores the previous handler.
    """
    import multiprocessing as mp
    import signal
    import threading

    def _reap() -> None:
        time.sleep(grace)
        for child in mp.active_children():
            child.terminate()

    def handler(signum, frame):  # noqa: ARG001 - signal handler signature
        print("flexhinf reproduce: interrupted, stopping workers", file=sys.stderr, flush=True)
        threading.Thread(target=_reap, daemon=True).start()
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    old = signal.signal(signal.SIGINT, handler)
    return lambda: signal.signal(signal.SIGINT, old)


class _Progress:
    """Progress for a log file: plain lines, at most one per ``interval`` seconds, and a
    heartbeat line every ``interval`` seconds while a chapter runs (stderr not a terminal)."""

    def __init__(self, interval: float = 30.0):
        import threading

        self.interval = interval
        self.t0 = time.perf_counter()
        self.key = ""
        self.last = ""
        self.last_t = -math.inf
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._beat, daemon=True)
        self._thread.start()

    def _line(self, text: str) -> None:
        el = time.perf_counter() - self.t0
        print(f"flexhinf reproduce [{el:7.0f} s] {text}", file=sys.stderr, flush=True)
        self.last_t = time.perf_counter()

    def chapter(self, key: str) -> None:
        with self._lock:
            self.key, self.last = key, ""
            self._line(f"{key}: started")

    def message(self, msg: str) -> None:
        with self._lock:
            self.last = msg
            if time.perf_counter() - self.last_t >= self.interval:
                self._line(f"{self.key}: {msg}")

    def _beat(self) -> None:
        while not self._stop.wait(self.interval):
            with self._lock:
                if self.key and time.perf_counter() - self.last_t >= self.interval:
                    self._line(f"{self.key}: still running" + (f" ({self.last})" if self.last
                                                               else ""))

    def close(self) -> None:
        self._stop.set()


def prepare_out(out: Path) -> None:
    """Create ``out`` (if needed) and check that files can be written in it, before any
    computation; :class:`~flexhinf.exceptions.OutputPathError` names the cause otherwise."""
    import tempfile

    from ..exceptions import OutputPathError

    if out.exists() and not out.is_dir():
        raise OutputPathError(f"--out {out}: exists and is not a folder; give a folder "
                              "(it is created if missing)")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise OutputPathError(f"--out {out}: cannot write in this folder ({exc.strerror}); "
                              "choose a writable folder") from None


def run(args: argparse.Namespace) -> int:
    """Execute ``flexhinf reproduce``."""
    import matplotlib
    matplotlib.use("Agg")
    from tqdm import tqdm

    from ..exceptions import ArgumentError
    from ..experiments import CHAPTERS, RunContext, available
    from ..report import write_outputs
    from ..report.render import load_results, save_figures

    mode: Mode = "fast" if args.fast else "full" if args.full else "default"
    mods = available()
    keys = list(mods)
    if args.only:
        want = [k.strip() for k in args.only.split(",") if k.strip()]
        unknown = [k for k in want if k not in CHAPTERS]
        if unknown:
            raise ArgumentError(f"--only: unknown chapter(s) {unknown}; known: {list(CHAPTERS)}")
        missing = [k for k in want if k not in mods]
        if missing:
            print(f"flexhinf reproduce: not available in this version: {missing}",
                  file=sys.stderr)
        keys = [k for k in want if k in mods]
    if args.jobs < 1:
        raise ArgumentError(f"--jobs: must be >= 1, got {args.jobs}")
    out = Path(args.out)
    prepare_out(out)  # before any computation
    if args.scheduler:
        from ..sim.sweep import check_scheduler

        check_scheduler(args.scheduler)  # fail fast, not after the first chapters
    kept = _previous(out, keys, mode, args, load_results)
    t0 = time.perf_counter()
    results = []
    pngs: dict[str, bytes] = {}
    tty = sys.stderr.isatty()
    if _numba_cache_empty():
        print("flexhinf reproduce: first run -- compiling the numba kernels (cached afterwards; "
              "this can take a few minutes)", file=sys.stderr, flush=True)
    log = None if tty else _Progress()
    bar = tqdm(keys, desc="experiments", unit="chapter", file=sys.stderr, disable=not tty)
    runs: dict[str, dict] = {}
    restore = install_interrupt_handler()
    try:
        for key in bar:
            bar.set_postfix_str(key)
            if log is not None:
                log.chapter(key)

            def on_tty(msg: str, key: str = key) -> None:
                bar.set_postfix_str(f"{key}: {msg}")

            # log is None exactly on a terminal
            prog: Callable[[str], None] = log.message if log is not None else on_tty
            ctx = RunContext(mode=mode, out_dir=out, jobs=args.jobs, scheduler=args.scheduler,
                             progress=prog, show_progress=tty)
            t = time.perf_counter()
            results.append(mods[key].run(ctx))
            pngs.update(save_figures(results[-1], out))
            runs[key] = {"mode": mode, "date": _dt.datetime.now(_dt.UTC).isoformat(
                timespec="seconds"), "git_commit": _git_commit(), "version": __version__,
                "duration_s": round(time.perf_counter() - t, 2)}
            print(f"  {key}: {len(results[-1].claims)} claims, {len(results[-1].figures)} "
                  f"figures in {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    finally:
        restore()
        if log is not None:
            log.close()
    if kept:
        old_results, old_meta = kept
        for r in old_results:
            runs[r.chapter] = (old_meta.get("chapter_runs") or {}).get(r.chapter, {})
        order = {k: i for i, k in enumerate(CHAPTERS)}
        results = sorted(old_results + results, key=lambda r: order.get(r.chapter, 99))
        print(f"flexhinf reproduce: merged into the existing report (kept "
              f"{', '.join(r.chapter for r in old_results)}; --replace to drop them)",
              file=sys.stderr)
    meta = {
        "package": "flexhinf", "version": __version__, "git_commit": _git_commit(),
        "command": " ".join([os.path.basename(sys.argv[0])] + sys.argv[1:]),
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "mode": mode, "chapters": [r.chapter for r in results], "chapters_run": keys,
        "chapter_runs": runs, "machine": {"platform": platform.platform(),
                                                    "processor": platform.machine(),
                                                    "cpus": os.cpu_count()},
        "versions": versions(), "duration_s": round(time.perf_counter() - t0, 2),
    }
    summary = write_outputs(results, out, meta, pngs)
    print(f"\nflexhinf reproduce ({mode}, {meta['duration_s']:.0f} s)")
    print(f"{'chapter':<8} {'claims':>6} {'hold':>5} {'not':>5} {'n/d':>5} {'figures':>8}")
    for ch, s in summary["by_chapter"].items():
        print(f"{ch:<8} {s['claims']:>6} {s['hold']:>5} {s['not_hold']:>5} "
              f"{s['undetermined']:>5} {s['figures']:>8}")
    print(f"{'total':<8} {summary['claims']:>6} {summary['hold']:>5} {summary['not_hold']:>5} "
          f"{summary['undetermined']:>5}")
    print(f"report: {out / 'report.html'} (also report.md, claims.json, figures as PNG/SVG)")
    return 0


def _previous(out: Path, keys: list[str], mode: Mode, args: argparse.Namespace,
              load_results: Callable[[Path], Loaded | None]) -> Loaded | None:
    """Chapters of an existing report in ``out`` that an ``--only`` run keeps (merge).

    Refuses (before anything runs) when the existing claims.json cannot be merged with or
    was produced in another mode, unless ``--replace``.
    """
    from ..exceptions import ArgumentError

    if not args.only or args.replace:
        return None
    try:
        prev = load_results(out)
    except ValueError as exc:
        raise ArgumentError(f"--only: {exc}; cannot merge the chapters {keys} into it -- pass "
                            f"--replace to overwrite the report with only them, or use "
                            f"another --out") from None
    if prev is None:
        return None
    old, meta = prev
    others = [r for r in old if r.chapter not in keys]
    if not others:
        return None
    modes = {(meta.get("chapter_runs") or {}).get(r.chapter, {}).get("mode", meta.get("mode"))
             for r in others}
    if modes != {mode}:
        raise ArgumentError(f"--only: the existing report in {out} has chapters "
                            f"{[r.chapter for r in others]} run in mode {sorted(modes)}, this "
                            f"run is {mode!r}: a merged report would mix resolutions -- run "
                            f"in the same mode, pass --replace, or use another --out")
    return others, meta
