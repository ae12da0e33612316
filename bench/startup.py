"""Benchmark: whole-process start-up of the ``flexhinf`` command (issue 13 item 1).

Whole processes (``python -m flexhinf ...`` in a subprocess), warm caches (one unmeasured
run of each command first, which also fills numba's on-disk cache when a kernel is
compiled), median of ``--repeat`` (>= 5) runs of

* ``flexhinf --help``;
* ``flexhinf hji SPEC --order D-1 --format json`` on the random problems of
  ``bench/hji.py`` (``random_problem(n, seed=0)``: A, F2, F3, B; Q = I, R = 1) written as
  ``.npz`` specs, n = 4, 8, 12, 18 and V degree D = 4, 5, 6;

for this checkout ("after") and, with ``--before REV`` (default: the merge base with
``main``), for the source tree of git revision REV extracted into a temporary folder
("before"), the two interleaved run by run so that both see the same machine load.  Wall
time and the CPU time of the child (user + system, ``getrusage``) are recorded; the CPU
time is much less sensitive to the load of a shared machine.

PPR's whole-process times are the measurements quoted in the text of issue 13 (Octave 7.3,
OpenBLAS, PPR's Bartels-Stewart solver, "this kind of machine (2 cores)"): n = 4, degree 4:
0.17 s; n = 12, degree 4: 0.47 s; n = 18, degree 4: 1.02 s; for n = 18, degree 6 the issue
quotes PPR's in-process solve, 478.6 s (a lower bound of its whole process).  The issue
quotes no PPR figure for the other cases; they are left empty, not estimated.

Both source trees are byte-compiled first (``python -m compileall``), as an installed
package is: with ``PYTHONDONTWRITEBYTECODE`` set (it is on the shared machine) or a fresh
``git archive`` tree, every process would otherwise compile every module from source
(tens of ms).  The floor of the machine is measured beside: ``python -c "import numpy"``
(OpenBLAS and NumPy's own import), which no NumPy program can beat, with the two rows
below it: ``python -c pass`` (the interpreter alone) and ``python -S -c "import numpy"``
(NumPy without the ``site`` start-up; the site-packages folder put on ``sys.path`` by
hand).  Each case's distance above the floor (its median minus the floor's) is tabled.

Writes bench/results/startup.json and startup.md (bench/_common.py).

    python bench/startup.py                     # full grid, before = merge base with main
    python bench/startup.py --quick             # --help and n = 4, 8 (degree 4, 5)
    python bench/startup.py --before none       # this checkout only
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from _common import environment, run_header, summarise_runs, write_results  # noqa: E402
from hji import random_problem  # noqa: E402

#: PPR whole-process seconds quoted in issue 13, (n, V degree) -> seconds
PPR_WHOLE_PROCESS = {(4, 4): 0.17, (12, 4): 0.47, (18, 4): 1.02}
#: label of the floor row: a process that only imports NumPy
FLOOR = "python -c 'import numpy' (floor)"
#: the rows below the floor: an empty interpreter, and NumPy's import without ``site``
#: (``-S``; the venv's site-packages put on ``sys.path`` by hand, as site would)
PASS_FLOOR = "python -c pass"
NOSITE_FLOOR = "python -S -c 'import numpy'"
FLOORS = (PASS_FLOOR, NOSITE_FLOOR, FLOOR)
#: PPR in-process solve quoted in issue 13 (a lower bound of its whole process)
PPR_IN_PROCESS = {(18, 6): 478.6}
ISSUE_SOURCE = ("issue 13 ('The HJI solver as a product'), section 'Why': PPR (Octave 7.3, "
                "OpenBLAS, Bartels-Stewart) whole-process times on a 2-core machine")


def run_once(cmd: list[str], env: dict) -> tuple[float, float, str]:
    """(wall s, child CPU s, stdout) of one whole process."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr[-2000:]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, out.stdout


def extract(rev: str, dest: Path) -> Path:
    """The ``src`` tree of git revision ``rev`` in ``dest`` (git archive)."""
    arch = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], capture_output=True,
                          check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=arch, check=True)
    return dest / "src"


def imported(src: Path, args: list[str], env: dict) -> list[str]:
    """Heavy packages imported by ``flexhinf ARGS`` (a probe process)."""
    probe = ("import contextlib, io, sys\nfrom flexhinf.cli import main\n"
             "with contextlib.redirect_stdout(io.StringIO()):\n"
             f"    main({args!r})\n"
             "heavy = ('numba', 'scipy', 'sympy', 'matplotlib', 'control', 'cvxpy', 'dask')\n"
             "print(','.join(h for h in heavy if h in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         env=env, check=True)
    return [h for h in out.stdout.strip().split(",") if h]


#: instrumented whole process for --phases: the stages of ``flexhinf hji SPEC --order K
#: --format json`` timed one after the other (wall and CPU of this process, threads included)
PHASES_DRIVER = r"""
import gc, json, sys, time
gc.disable()  # as flexhinf.cli.main does for a command-line hji run, until the imports
w, c = time.perf_counter, time.process_time
marks = [("start", w(), c())]
def mark(name):
    marks.append((name, w(), c()))
import numpy as np
mark("import numpy")
spec, order = sys.argv[1], sys.argv[2]
argv = ["hji", spec, "--order", order, "--format", "json"]
from flexhinf.cli import _command_of
from flexhinf.cli._fastargs import fast_parse  # as flexhinf.cli.main reads a plain line
args = fast_parse(argv, _command_of(argv))
assert args is not None
mark("cli import + argument parsing")
from flexhinf.hji.solver import solve_hji
from flexhinf.hji.spec import read_spec
gc.freeze()
gc.enable()  # (flexhinf.cli._common.imports_done)
mark("import of the hji modules")
loaded = read_spec(spec)
mark("read the .npz spec")
res = solve_hji(loaded.problem, gamma=args.gamma, order=args.order)
mark("solve_hji (first call)")
from flexhinf.cli._common import dump_json
terms = sum(int(np.count_nonzero(np.real(b))) for s in (res.value, res.control)
            for b in s.blocks if b is not None)  # as flexhinf.cli.hji counts them
text = dump_json({"residual": res.residual.to_dict(), "timings": res.timings,
                  "eigs": res.closed_loop_eigs, "terms": terms})
mark("JSON summary")
numba_loaded = "numba" in sys.modules
res2 = solve_hji(loaded.problem, gamma=args.gamma, order=args.order)
mark("solve_hji again (same process)")
print(json.dumps({"marks": marks, "timings_first": res.timings, "timings_second": res2.timings,
                  "numba": numba_loaded, "scipy": "scipy" in sys.modules}))
"""

#: a process that imports numba and loads one cached flexhinf kernel (numba's fixed price)
NUMBA_DRIVER = r"""
import json, time
import numpy as np
w, c = time.perf_counter, time.process_time
t0, c0 = w(), c()
import numba
t1, c1 = w(), c()
import flexhinf._jit as J
from flexhinf.series import _kernels as K
J.NUMPY_PATHS = False
K.scatter_add(np.zeros((4, 1)), np.zeros(2, np.int64), np.ones((2, 1)))
t2, c2 = w(), c()
print(json.dumps({"import_wall": t1 - t0, "import_cpu": c1 - c0, "first_kernel_wall": t2 - t1,
                  "first_kernel_cpu": c2 - c1}))
"""


def phases(args: argparse.Namespace) -> int:
    """--phases: where the time of a whole-process ``flexhinf hji`` goes."""
    import json

    env_start = environment()
    cases = [(4, 4), (8, 5), (12, 4), (18, 4), (18, 6)]
    tmp = tempfile.TemporaryDirectory(prefix="flexhinf-phases-")
    src = ROOT / "src"
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)], check=True,
                   capture_output=True)
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src)
    rows = []
    for n, deg in cases:
        A, F, B = random_problem(n, seed=0)
        spec = Path(tmp.name) / f"n{n}_d{deg}.npz"
        np.savez(spec, A=A, F2=F[0], F3=F[1], B=B, Q=np.eye(n), R=np.eye(1))
        cmd = [sys.executable, "-c", PHASES_DRIVER, str(spec), str(deg - 1)]
        runs = []
        for i in range(args.repeat + 1):  # the first run warms the caches (numba, files)
            out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
            if i:
                runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
        names = [m[0] for m in runs[0]["marks"][1:]]
        stages = {}
        for j, name in enumerate(names, start=1):
            stages[name] = {
                "wall_s": statistics.median(r["marks"][j][1] - r["marks"][j - 1][1] for r in runs),
                "cpu_s": statistics.median(r["marks"][j][2] - r["marks"][j - 1][2] for r in runs)}
        solve_parts = {k: statistics.median(r["timings_first"][k] for r in runs)
                       for k in runs[0]["timings_first"]}
        rows.append({"n": n, "degree": deg, "stages": stages, "solve_parts_wall_s": solve_parts,
                     "numba": runs[0]["numba"], "scipy": runs[0]["scipy"]})
        print(f"n={n} degree {deg}", {k: round(v["wall_s"], 3) for k, v in stages.items()},
              flush=True)
    nb = []
    for i in range(args.repeat + 1):
        out = subprocess.run([sys.executable, "-c", NUMBA_DRIVER], capture_output=True,
                             text=True, env=env, check=True)
        if i:
            nb.append(json.loads(out.stdout.strip().splitlines()[-1]))
    numba_cost = {k: statistics.median(r[k] for r in nb) for k in nb[0]}
    tmp.cleanup()
    env_start["load_average_at_end"] = os.getloadavg()
    payload = {"benchmark": "startup_phases", "environment": env_start,
               "repeat": args.repeat, "cases": rows, "numba_fixed_price": numba_cost,
               "notes": ("stages of one instrumented whole process (the cli's own steps, "
                         "timed one after the other), medians over the runs after one "
                         "warm-up; 'solve_hji again' is a second solve in the same process "
                         "(first minus second = one-time costs: index tables, numba import "
                         "and cache loading if the first solve needed them -- but when the "
                         "first solve used up the NumPy-path budget of flexhinf._jit, the "
                         "second one runs compiled and pays numba's import itself); CPU "
                         "includes BLAS threads")}
    write_results("startup_phases", payload, phases_markdown(payload))
    return 0


def phases_markdown(rep: dict) -> str:
    env = rep["environment"]
    lines = ["# Start-up: where the time of a whole-process `flexhinf hji` goes", "",
             *run_header(env), "",
             f"{rep['notes']}.  Median of {rep['repeat']} runs; seconds, wall / CPU.", ""]
    names = list(rep["cases"][0]["stages"])
    lines.append("| stage | " + " | ".join(f"n={r['n']}, V degree {r['degree']}"
                                           for r in rep["cases"]) + " |")
    lines.append("|---|" + "---:|" * len(rep["cases"]))
    for name in names:
        cells = [f"{r['stages'][name]['wall_s']:.3f} / {r['stages'][name]['cpu_s']:.3f}"
                 for r in rep["cases"]]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("| numba imported | " + " | ".join("yes" if r["numba"] else "no"
                                                     for r in rep["cases"]) + " |")
    lines += ["", "Inside the first solve (wall, `HJIResult.timings`):", "",
              "| case | " + " | ".join(rep["cases"][-1]["solve_parts_wall_s"]) + " |",
              "|---|" + "---:|" * len(rep["cases"][-1]["solve_parts_wall_s"])]
    for r in rep["cases"]:
        parts = r["solve_parts_wall_s"]
        lines.append(f"| n={r['n']}, V degree {r['degree']} | " + " | ".join(
            f"{parts[k]:.3f}" if k in parts else "" for k in rep["cases"][-1]["solve_parts_wall_s"])
            + " |")
    nb = rep["numba_fixed_price"]
    lines += ["", f"numba's fixed price in a separate process: `import numba` "
                  f"{nb['import_wall']:.3f} s wall / {nb['import_cpu']:.3f} s CPU, then loading "
                  f"the first cached kernel {nb['first_kernel_wall']:.3f} / "
                  f"{nb['first_kernel_cpu']:.3f} s.", ""]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per case (median; >= 5)")
    ap.add_argument("--quick", action="store_true", help="--help and n = 4, 8, degree 4, 5")
    ap.add_argument("--before-cases", default="all", metavar="LIST",
                    help="cases also run on the 'before' tree: 'all' or 'ppr' (--help and "
                         "the cases with a PPR figure; the old tree needs seconds per "
                         "process on a loaded machine)")
    ap.add_argument("--before", default="auto",
                    help="git revision to compare with ('auto': merge base with main; "
                         "'none': no comparison)")
    ap.add_argument("--phases", action="store_true",
                    help="instead: the stages of whole-process hji runs (n = 4 .. 18) into "
                         "bench/results/startup_phases.{json,md}")
    args = ap.parse_args()
    if args.phases:
        return phases(args)
    ns, degs = ((4, 8), (4, 5)) if args.quick else ((4, 8, 12, 18), (4, 5, 6))
    env_start = environment()  # load average at the start
    versions: dict[str, Path] = {"after": ROOT / "src"}
    tmp = tempfile.TemporaryDirectory(prefix="flexhinf-startup-")
    before_rev = None
    if args.before != "none":
        before_rev = args.before
        if before_rev == "auto":
            before_rev = subprocess.run(["git", "-C", str(ROOT), "merge-base", "HEAD", "main"],
                                        capture_output=True, text=True,
                                        check=True).stdout.strip()
        versions["before"] = extract(before_rev, Path(tmp.name))
    specs = Path(tmp.name) / "specs"
    specs.mkdir()
    cases: list[tuple[str, list[str], tuple[int, int] | None]] = [
        (f, [], None) for f in FLOORS] + [("--help", ["--help"], None)]
    for n in ns:
        for deg in degs:
            A, F, B = random_problem(n, seed=0)
            p = specs / f"n{n}_d{deg}.npz"
            np.savez(p, A=A, F2=F[0], F3=F[1], B=B, Q=np.eye(n), R=np.eye(1))
            cases.append((f"hji n={n} degree {deg}",
                          ["hji", str(p), "--order", str(deg - 1), "--format", "json"],
                          (n, deg)))
    for src in versions.values():  # byte-compile, as an installed package is
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)], check=True,
                       capture_output=True)
    envs = {}
    for name, src in versions.items():
        env = dict(os.environ)
        env["PYTHONPATH"] = str(src)
        envs[name] = env
    site_dir = str(Path(np.__file__).resolve().parent.parent)  # where site finds NumPy
    floor_cmds = {PASS_FLOOR: [sys.executable, "-c", "pass"],
                  NOSITE_FLOOR: [sys.executable, "-S", "-c",
                                 f"import sys; sys.path.append({site_dir!r}); import numpy"],
                  FLOOR: [sys.executable, "-c", "import numpy"]}
    rows = []
    for label, cli_args, nd in cases:
        cmd = floor_cmds.get(label) or [sys.executable, "-m", "flexhinf", *cli_args]
        row: dict = {"case": label, "args": cli_args[:1] + cli_args[2:]}
        if nd:
            row.update(n=nd[0], degree=nd[1],
                       ppr_whole_process_s=PPR_WHOLE_PROCESS.get(nd),
                       ppr_in_process_s=PPR_IN_PROCESS.get(nd))
        here = [k for k in versions
                if k == "after" or (label not in FLOORS and (
                    args.before_cases == "all" or nd is None
                    or nd in PPR_WHOLE_PROCESS or nd in PPR_IN_PROCESS))]
        for name in here:  # warm-up (numba cache, OS file cache)
            run_once(cmd, envs[name])
            row[f"{name}_heavy_imports"] = (imported(versions[name], cli_args, envs[name])
                                            if cli_args else [])
        walls: dict[str, list[float]] = {k: [] for k in here}
        cpus: dict[str, list[float]] = {k: [] for k in here}
        fw: list[float] = []
        fc: list[float] = []
        for _ in range(args.repeat):
            for name in here:  # interleaved: both versions under the same load
                w, c, _ = run_once(cmd, envs[name])
                walls[name].append(w)
                cpus[name].append(c)
            if nd:  # the NumPy floor, interleaved too: the distance above it, same load
                w, c, _ = run_once(floor_cmds[FLOOR], envs["after"])
                fw.append(w)
                fc.append(c)
        if nd:
            row["floor_wall_median_s"] = statistics.median(fw)
            row["floor_cpu_median_s"] = statistics.median(fc)
            row["after_minus_floor_wall_s"] = (statistics.median(walls["after"])
                                               - row["floor_wall_median_s"])
            row["after_minus_floor_cpu_s"] = (statistics.median(cpus["after"])
                                              - row["floor_cpu_median_s"])
        summarise_runs(row, walls, cpus, here)
        rows.append(row)
        print(label, {k: round(v, 3) for k, v in row.items()
                      if k.endswith("median_s") or k.startswith("ppr")
                      if isinstance(v, float)}, flush=True)
    env = env_start
    env["load_average_at_end"] = os.getloadavg()
    payload = {"benchmark": "startup", "environment": env, "before_revision": before_rev,
               "before_cases": args.before_cases,
               "repeat": args.repeat, "ppr_source": ISSUE_SOURCE, "cases": rows,
               "notes": ("whole processes `python -m flexhinf ...`, warm caches (one "
                         "unmeasured run first), medians of interleaved runs; CPU = "
                         "user + system time of the child")}
    write_results("startup_quick" if args.quick else "startup", payload,
                  markdown(payload, versions))
    tmp.cleanup()
    return 0


def _f(v: float | None, digits: int = 2) -> str:
    return "" if v is None else f"{v:.{digits}f}"


def markdown(rep: dict, versions: dict) -> str:
    env = rep["environment"]
    has_before = "before" in versions
    lines = [
        "# Start-up: whole-process `flexhinf` times", "",
        *run_header(env), "",
        (f"Median of {rep['repeat']} whole processes each (warm caches; before / after "
         f"interleaved).  'before' = revision {rep['before_revision']}, 'after' = this "
         f"checkout.  " if has_before else
         f"Median of {rep['repeat']} whole processes each (warm caches), this checkout "
         f"only.  ")
        + f"CPU = user + system of the process (less load-sensitive than wall).  "
        f"{'Both trees' if has_before else 'The tree is'} byte-compiled first (as "
        f"installed).  The first three rows are the floors of the machine: the "
        f"interpreter alone, NumPy's import without and with `site` (the last, a "
        f"process that only imports NumPy, is what no NumPy program can beat).  "
        f"PPR: {rep['ppr_source']}; blank = not quoted in the issue."
        + ("  'before' ran " + ("every case" if rep["before_cases"] == "all"
                                 else "--help and the PPR cases") + "." if has_before else ""),
        "",
    ]
    hdr = "| case | PPR whole process [s] |"
    sep = "|---|---:|"
    if has_before:
        hdr += " before wall [s] | before CPU [s] |"
        sep += "---:|---:|"
    hdr += " after wall [s] | after CPU [s] |"
    sep += "---:|---:|"
    if has_before:
        hdr += " before / after (wall) | before / after (CPU) |"
        sep += "---:|---:|"
    hdr += " after - floor wall [s] | after - floor CPU [s] |"
    sep += "---:|---:|"
    hdr += " heavy imports (after) |"
    sep += "---|"
    lines += [hdr, sep]
    for r in rep["cases"]:
        ppr = _f(r.get("ppr_whole_process_s"))
        if r.get("ppr_in_process_s"):
            ppr = f">= {r['ppr_in_process_s']:.1f} (in-process solve)"
        cells = [r["case"], ppr]
        if has_before:
            cells += [_f(r.get("before_wall_median_s")), _f(r.get("before_cpu_median_s"))]
        cells += [_f(r["after_wall_median_s"]), _f(r["after_cpu_median_s"])]
        if has_before:
            for key in ("wall_ratio_before_over_after", "cpu_ratio_before_over_after"):
                ratio = r.get(key)
                cells.append("" if ratio is None else f"{ratio:.1f}x")
        if "after_minus_floor_wall_s" not in r:  # (--help does not import NumPy)
            cells += ["", ""]
        else:
            cells += [f"{r['after_minus_floor_wall_s']:+.3f}",
                      f"{r['after_minus_floor_cpu_s']:+.3f}"]
        cells.append(", ".join(r["after_heavy_imports"]) or "none")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "'after - floor': the case's median minus the median of "
                  f"`{FLOOR.split(' (')[0]}` run interleaved with it (one floor process "
                  "after each repetition of the case, so both see the same load).", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
