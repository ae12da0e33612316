"""Benchmark: `.mat` specs without SciPy's import cost (issue 13 items 1/3, flexhinf.matv5).

1. Whole processes ``python -m flexhinf hji SPEC --order 3 --format json`` (V degree 4) on
   the random problems of ``bench/hji.py`` (``random_problem(n, seed=0)``: A, F2, F3, B;
   Q = I, R = 1), the same problem as ``SPEC.mat`` (``scipy.io.savemat``, compressed as
   MATLAB's default ``-v7`` is) and as ``SPEC.npz``, for this checkout ("after") and for
   the source tree of git revision ``--before`` (default: the merge base with ``main``,
   whose ``.mat`` reader is ``scipy.io``) extracted with ``git archive`` ("before"), warm
   caches (one unmeasured run each), medians of ``--repeat`` (>= 5) interleaved runs, wall
   and child CPU (``getrusage``).  Helpers shared with ``bench/startup.py``.
2. In-process read time of a large ``.mat`` spec: n = 18 with F2, F3, F4 (quartic
   dynamics; F4 is 18 x 104976, 15 MB of doubles), compressed and uncompressed:
   :func:`flexhinf.matv5.read_variables` against ``scipy.io.loadmat`` (the reader the
   "before" tree used; SciPy already imported) and ``list_variables`` against
   ``scipy.io.whosmat``, medians of ``--repeat`` interleaved calls after one warm-up, and
   the two results compared bit for bit.

Writes bench/results/matfile.json and matfile.md (bench/_common.py).

    python bench/matfile.py [--repeat 7] [--before REV|none]
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from _common import environment, run_header, summarise_runs, times, write_results  # noqa: E402
from hji import random_problem  # noqa: E402
from startup import extract, imported, run_once  # noqa: E402


def whole_process(args: argparse.Namespace, tmp: Path) -> tuple[list[dict], str | None]:
    import scipy.io

    versions: dict[str, Path] = {"after": ROOT / "src"}
    before = None
    if args.before != "none":
        before = args.before
        if before == "auto":
            before = subprocess.run(["git", "-C", str(ROOT), "merge-base", "HEAD", "main"],
                                    capture_output=True, text=True, check=True).stdout.strip()
        (tmp / "before").mkdir()
        versions["before"] = extract(before, tmp / "before")
    envs = {}
    for name, src in versions.items():
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)], check=True,
                       capture_output=True)
        envs[name] = dict(os.environ, PYTHONPATH=str(src))
    rows = []
    for n in args.n:
        A, F, B = random_problem(n, seed=0)
        arrays = dict(A=A, F2=F[0], F3=F[1], B=B, Q=np.eye(n), R=np.eye(1))
        for suffix in (".mat", ".npz"):
            p = tmp / f"n{n}{suffix}"
            if suffix == ".mat":
                scipy.io.savemat(p, arrays, do_compression=True)
            else:
                np.savez(p, **arrays)
            cmd = [sys.executable, "-m", "flexhinf", "hji", str(p), "--order", "3",
                   "--format", "json"]
            row: dict = {"n": n, "degree": 4, "spec": suffix, "bytes": p.stat().st_size}
            outs = {}
            for name in versions:  # warm-up (numba cache, OS file cache)
                outs[name] = run_once(cmd, envs[name])[2]
                row[f"{name}_heavy_imports"] = imported(versions[name], cmd[3:], envs[name])
            walls: dict[str, list[float]] = {k: [] for k in versions}
            cpus: dict[str, list[float]] = {k: [] for k in versions}
            for _ in range(args.repeat):
                for name in versions:  # interleaved: both trees under the same load
                    w, c, _ = run_once(cmd, envs[name])
                    walls[name].append(w)
                    cpus[name].append(c)
            summarise_runs(row, walls, cpus, versions)
            rows.append(row)
            print(n, suffix, {k: round(v, 3) for k, v in row.items()
                              if k.endswith("median_s")}, flush=True)
    return rows, before


def read_times(args: argparse.Namespace) -> list[dict]:
    import scipy.io

    from flexhinf import matv5

    n = 18
    A, F, B = random_problem(n, seed=0)
    rng = np.random.default_rng(1)
    F4 = rng.standard_normal((n, n**4)) / n**2
    arrays = dict(A=A, F2=F[0], F3=F[1], F4=F4, B=B, Q=np.eye(n), R=np.eye(1))
    rows = []
    for compress in (True, False):
        buf = io.BytesIO()
        scipy.io.savemat(buf, arrays, do_compression=compress)
        raw = buf.getvalue()
        ours = matv5.read_variables(raw)
        ref = scipy.io.loadmat(io.BytesIO(raw))
        same = all(np.array_equal(ours[k], ref[k]) and ours[k].shape == ref[k].shape
                   for k in arrays)
        fns = {"ours": lambda raw=raw: matv5.read_variables(raw),
               "scipy": lambda raw=raw: scipy.io.loadmat(io.BytesIO(raw)),
               "list": lambda raw=raw: matv5.list_variables(raw),
               "who": lambda raw=raw: scipy.io.whosmat(io.BytesIO(raw))}
        runs: dict[str, list[float]] = {k: [] for k in fns}
        for fn in fns.values():  # warm-up
            fn()
        for _ in range(args.repeat):  # interleaved: the four under the same load
            for k, fn in fns.items():
                runs[k].append(times(fn, 1)[0])
        t_ours, t_scipy, t_list, t_who = (statistics.median(runs[k]) for k in fns)
        rows.append({"n": n, "variables": list(arrays), "compressed": compress,
                     "bytes": len(raw), "elements": int(sum(a.size for a in arrays.values())),
                     "ours_read_s": t_ours, "scipy_loadmat_s": t_scipy,
                     "ratio_scipy_over_ours": t_scipy / t_ours, "ours_list_s": t_list,
                     "scipy_whosmat_s": t_who, "bit_identical": same})
        print("read", compress, round(t_ours, 4), round(t_scipy, 4), same, flush=True)
    return rows


def markdown(rep: dict) -> str:
    env = rep["environment"]
    has_before = rep["before_revision"] is not None
    lines = ["# `.mat` specs without scipy.io: whole-process `flexhinf hji` and read times", "",
             *run_header(env), "",
             "## Whole process: `python -m flexhinf hji SPEC --order 3 --format json`", "",
             f"Median of {rep['repeat']} runs after one warm-up, "
             + (f"'before' = revision {rep['before_revision']} (`.mat` through scipy.io), "
                "'after' = this checkout (flexhinf.matv5), interleaved run by run; "
                if has_before else "this checkout only; ")
             + "CPU = user + system of the process.  The `.mat` spec is written by "
             "scipy.io.savemat (compressed, as MATLAB's -v7), the `.npz` by numpy.savez; same "
             "arrays.", ""]
    hdr = "| n | spec | bytes |"
    sep = "|---:|---|---:|"
    if has_before:
        hdr += " before wall [s] | before CPU [s] |"
        sep += "---:|---:|"
    hdr += " after wall [s] | after CPU [s] |"
    sep += "---:|---:|"
    if has_before:
        hdr += " before / after (wall) | before / after (CPU) | heavy imports before |"
        sep += "---:|---:|---|"
    hdr += " heavy imports after |"
    sep += "---|"
    lines += [hdr, sep]
    for r in rep["whole_process"]:
        cells = [str(r["n"]), f"`{r['spec']}`", str(r["bytes"])]
        if has_before:
            cells += [f"{r['before_wall_median_s']:.3f}", f"{r['before_cpu_median_s']:.3f}"]
        cells += [f"{r['after_wall_median_s']:.3f}", f"{r['after_cpu_median_s']:.3f}"]
        if has_before:
            cells += [f"{r['wall_ratio_before_over_after']:.2f}x",
                      f"{r['cpu_ratio_before_over_after']:.2f}x",
                      ", ".join(r["before_heavy_imports"]) or "none"]
        cells.append(", ".join(r["after_heavy_imports"]) or "none")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Reading a large `.mat` spec in process (SciPy already imported)", "",
              f"n = 18, variables A, F2, F3, F4, B, Q, R; median of {rep['repeat']} interleaved "
              "calls after one warm-up; ours returns C-ordered arrays (one transposing copy, "
              "about 20 ms for F4), loadmat Fortran-ordered arrays; `bit identical`: every "
              "array of ours equals scipy.io.loadmat's (values and shapes).", "",
              "| compressed | bytes | elements | ours read [s] | scipy.io.loadmat [s] | "
              "loadmat / ours | ours list [s] | scipy.io.whosmat [s] | bit identical |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rep["read"]:
        lines.append(f"| {'yes' if r['compressed'] else 'no'} | {r['bytes']} | "
                     f"{r['elements']} | {r['ours_read_s']:.4f} | {r['scipy_loadmat_s']:.4f} | "
                     f"{r['ratio_scipy_over_ours']:.2f}x | {r['ours_list_s']:.5f} | "
                     f"{r['scipy_whosmat_s']:.5f} | {'yes' if r['bit_identical'] else 'NO'} |")
    lines.append("")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="runs per case (median; >= 5)")
    ap.add_argument("--before", default="auto",
                    help="git revision to compare with ('auto': merge base with main; "
                         "'none': no comparison)")
    ap.add_argument("--n", type=int, nargs="+", default=[4, 8], help="state dimensions")
    args = ap.parse_args()
    env = environment()
    with tempfile.TemporaryDirectory(prefix="flexhinf-matfile-") as tmp:
        rows, before = whole_process(args, Path(tmp))
    read = read_times(args)
    env["load_average_at_end"] = os.getloadavg()
    payload = {"benchmark": "matfile", "environment": env, "before_revision": before,
               "repeat": args.repeat, "whole_process": rows, "read": read}
    write_results("matfile", payload, markdown(payload))
    return 0


if __name__ == "__main__":
    sys.exit(main())
