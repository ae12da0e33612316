"""Benchmark: PPR (Corbin & Kramer, MATLAB code in Octave) side by side with flexhinf (issue 13).

The random problems of ``bench/hji.py`` (``random_problem(n, seed=0)``: A, F2, F3 (drift), B;
Q = I, R = 1), n = 4, 8, 12, 18 and value-function degree d = 4, 5, 6, written once to a
``.mat`` file (variables A, F2, F3, B, Q, R) that both tools read:

* PPR: ``octave-cli`` running a small driver (written by this script into a temporary folder
  at run time) that loads the file and calls PPR's public function
  ``[v, K] = ppr({A, F2, F3}, {B}, Q, R, d, struct('solver', 'bartels-stewart'))``
  (KroneckerTools' Bartels-Stewart Kronecker-sum solver; the default 'chen-kressner' needs
  a package that is not public on the same terms), and prints its in-process solve time;
* flexhinf: ``python -m flexhinf hji SPEC.mat --spec-convention ppr --order d-1 --format
  json`` (the summary only), whose ``timings`` give the in-process solve.

For each case the two whole processes are run interleaved (PPR, flexhinf, PPR, ...), median
of ``--repeat`` runs (``--long-repeat`` for cases whose PPR run takes longer than
``--long``), wall and CPU (user + system of the child, ``getrusage``); the load average is
recorded at the start and at the end.  A PPR run longer than ``--cap`` seconds is killed and
recorded as "> cap"; cases whose PPR solve is quoted in issue 13 above the cap are skipped
with that reason unless ``--try-all``.

Agreement (one untimed run of each, which also warms the caches): PPR's ``v{k}.'`` and
``K{k}`` written by the driver against flexhinf's ``--output FILE.mat --convention
kronecker`` (``v_k``, ``u_k``; with ``--spec-convention ppr`` the same cost and the same
symmetric Kronecker coefficients), max relative difference per degree (max |ours - PPR| /
max |PPR| over the degree's coefficients).  The round trip of a MATLAB user: flexhinf's
Kronecker file evaluated in Octave (``V = value_factor * sum_k v_k x^(k)``, ``u = sum_k u_k
x^(k)``, ``x^(k)`` built with ``kron``: the 'standard' branch of KroneckerTools'
``kronPolyEval``, which Octave 7.3 cannot parse itself -- it uses a MATLAB ``arguments``
block with default values) at a few points, against flexhinf's ``--eval`` values, and
PPR's own ``V = 1/2 kronPolyEval(v, x)``, ``u = kronPolyEval(K, x)`` likewise.

Octave 7.3 lacks two MATLAB functions that PPR calls; the driver folder holds two shims:
``icare(A, B, Q, R)`` -> ``care(A, B, Q, R)`` of Octave's control package (the same
equation A'X + XA - XBR^-1B'X + Q = 0; any E or S is refused) and ``memoize(f)`` -> ``f``
(PPR memoises ``g{a+1}.' * reshape(v{b}, n, [])``, an O(n^b) product per call against the
O(n^(k+1)) Kronecker-sum solve; without the cache it is recomputed a few times per degree).
PPR also needs ``tt_ind2sub`` from the Tensor Toolbox (``kronMonomialSymmetrize``).

PPR, KroneckerTools and the Tensor Toolbox are not part of flexhinf: their folders are
arguments (or the environment variables PPR_DIR, KRONECKERTOOLS_DIR, TENSOR_TOOLBOX_DIR);
the commits are recorded (``git -C DIR rev-parse HEAD``, or ``--git-dir NAME=GITDIR`` for
a work tree checked out from a bare repository, with whether the tree differs from it).

Writes bench/results/ppr.json and ppr.md (bench/_common.py).

    python bench/ppr.py --ppr ../PPR --kronecker-tools ../KroneckerTools \\
        --tensor-toolbox ../tensor_toolbox
    python bench/ppr.py ... --quick          # n = 4, 8; degree 4, 5
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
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
from _common import environment, run_header, write_results  # noqa: E402
from hji import random_problem  # noqa: E402

#: PPR figures quoted in issue 13 ("Why"), (n, V degree) -> seconds
ISSUE_PPR_WHOLE_PROCESS = {(4, 4): 0.17, (12, 4): 0.47, (18, 4): 1.02}
ISSUE_PPR_IN_PROCESS = {(18, 6): 478.6}

ICARE_SHIM = """function X = icare(A, B, Q, R, S, E, varargin)
  % bench shim (flexhinf bench/ppr.py): MATLAB's icare through Octave control's care.
  if nargin > 4 && ~isempty(S), error('icare shim: S is not supported'); end
  if nargin > 5 && ~isempty(E), error('icare shim: E is not supported'); end
  if nargin > 6, error('icare shim: options are not supported'); end
  X = care(A, B, Q, R);
end
"""

MEMOIZE_SHIM = """function f = memoize(fh)
  % bench shim (flexhinf bench/ppr.py): Octave 7.3 has no memoize; no caching.
  f = fh;
end
"""

#: argv: spec.mat degree out.mat|- ; prints one JSON line
SOLVE_DRIVER = r"""
args = argv();
spec = args{1}; degree = str2double(args{2}); outfile = args{3};
pkg load control
addpath(getenv('PPR_DIR'));
addpath(fullfile(getenv('KRONECKERTOOLS_DIR'), 'src'));
addpath(fullfile(getenv('KRONECKERTOOLS_DIR'), 'util'));
addpath(getenv('TENSOR_TOOLBOX_DIR'));
addpath(getenv('SHIM_DIR'));
S = load(spec);
f = {S.A, S.F2, S.F3};
t0 = tic;
[v, K] = ppr(f, {S.B}, S.Q, S.R, degree, struct('solver', 'bartels-stewart'));
t = toc(t0);
if ~strcmp(outfile, '-')
  out = struct();
  for k = 2:degree, out.(sprintf('v%d', k)) = v{k}.'; end
  for k = 1:degree-1, out.(sprintf('K%d', k)) = K{k}; end
  out.solve_s = t;
  save('-v7', outfile, '-struct', 'out');
end
printf('{"solve_s": %.17g}\n', t);
"""

#: argv: ours.mat ppr.mat|- points.mat out.mat ; values at the points (rows of X)
EVAL_DRIVER = r"""
args = argv();
S = load(args{1}); P = load(args{3}); X = P.X; np_ = size(X, 1);
Vo = zeros(np_, 1); Uo = zeros(np_, size(S.u1, 1));
Vp = nan(np_, 1); Up = nan(np_, size(S.u1, 1));
have_ppr = ~strcmp(args{2}, '-');
if have_ppr
  T = load(args{2});
  v = {[]}; K = {};
  for k = 2:S.order + 1, v{k} = T.(sprintf('v%d', k)).'; end
  for k = 1:S.order, K{k} = T.(sprintf('K%d', k)); end
end
for j = 1:np_
  x = X(j, :).';
  u = zeros(size(S.u1, 1), 1); V = 0; xk = 1;
  for k = 1:S.order + 1
    xk = kron(xk, x);
    if k <= S.order, u = u + S.(sprintf('u%d', k)) * xk; end
    if k >= 2,       V = V + S.(sprintf('v%d', k)) * xk; end
  end
  Vo(j) = S.value_factor * V; Uo(j, :) = u.';
  if have_ppr
    % kronPolyEval's 'standard' branch: f{1}*x + f{2}*kron(x,x) + ...
    up = K{1} * x; Vq = 0; xk = x;
    for k = 2:S.order + 1
      xk = kron(xk, x);
      if k <= S.order, up = up + K{k} * xk; end
      Vq = Vq + v{k}.' * xk;
    end
    Vp(j) = 0.5 * Vq; Up(j, :) = up.';
  end
end
save('-v7', args{4}, 'Vo', 'Uo', 'Vp', 'Up');
"""

INFO_DRIVER = r"""
p = pkg('list', 'control');
printf('{"octave": "%s", "blas": "%s", "lapack": "%s", "control": "%s"}\n', version(), ...
       version('-blas'), version('-lapack'), p{1}.version);
"""


def run_once(cmd: list[str], env: dict, timeout: float | None = None
             ) -> tuple[float, float, str] | None:
    """(wall s, child CPU s, stdout) of one whole process; None when killed at ``timeout``."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False,
                             timeout=timeout)
    except subprocess.TimeoutExpired:
        return None
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr[-3000:]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, out.stdout


def last_json(stdout: str) -> dict:
    """The last line of ``stdout`` that parses as a JSON object (Octave may print notes)."""
    for line in reversed(stdout.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                continue
    if stdout.lstrip().startswith("{"):
        return json.loads(stdout)
    raise RuntimeError(f"no JSON in output: {stdout[-500:]!r}")


def commit_of(name: str, folder: Path, git_dirs: dict[str, str]) -> dict:
    """Commit (and whether the work tree differs from it) of a checkout of PPR etc."""
    if name in git_dirs:
        base = ["git", f"--git-dir={git_dirs[name]}", f"--work-tree={folder}"]
    else:
        base = ["git", "-C", str(folder)]
    head = subprocess.run(base + ["rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        return {"folder": str(folder), "commit": None, "note": head.stderr.strip()[:200]}
    status = subprocess.run(base + ["status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True)
    date = subprocess.run(base + ["log", "-1", "--format=%cI"], capture_output=True, text=True)
    changed = [ln[3:] for ln in status.stdout.splitlines() if ln.strip()]
    return {"folder": str(folder), "commit": head.stdout.strip(),
            "commit_date": date.stdout.strip(), "tracked_files_differing": changed}


def rel_diff(ours: np.ndarray, ref: np.ndarray) -> float:
    """max |ours - ref| / max |ref| (0 when both are zero)."""
    scale = float(np.max(np.abs(ref))) if ref.size else 0.0
    err = float(np.max(np.abs(ours - ref))) if ref.size else 0.0
    return err / scale if scale > 0 else err


def main() -> int:  # noqa: C901 - one linear script
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ppr", default=os.environ.get("PPR_DIR"), help="PPR folder (PPR_DIR)")
    ap.add_argument("--kronecker-tools", default=os.environ.get("KRONECKERTOOLS_DIR"),
                    help="KroneckerTools folder (KRONECKERTOOLS_DIR)")
    ap.add_argument("--tensor-toolbox", default=os.environ.get("TENSOR_TOOLBOX_DIR"),
                    help="Tensor Toolbox folder, for tt_ind2sub (TENSOR_TOOLBOX_DIR)")
    ap.add_argument("--git-dir", action="append", default=[], metavar="NAME=GITDIR",
                    help="git directory of a work tree checked out from a bare repository "
                         "(NAME: ppr, kronecker_tools, tensor_toolbox); repeatable")
    ap.add_argument("--octave", default="octave-cli")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per case (median)")
    ap.add_argument("--long-repeat", type=int, default=3,
                    help="timed runs for cases whose PPR run takes longer than --long")
    ap.add_argument("--long", type=float, default=20.0, help="seconds (see --long-repeat)")
    ap.add_argument("--cap", type=float, default=120.0, help="PPR run time cap [s]")
    ap.add_argument("--try-all", action="store_true",
                    help="also run the cases that issue 13 quotes above the cap")
    ap.add_argument("--quick", action="store_true", help="n = 4, 8; degree 4, 5")
    ap.add_argument("--points", type=int, default=5, help="evaluation points per case")
    ap.add_argument("--cases", default="",
                    help="only these cases, e.g. '18:5,12:6' (n:degree); default: the grid")
    ap.add_argument("--name", default="",
                    help="result file name (default ppr, or ppr_quick with --quick)")
    ap.add_argument("--again", default="",
                    help="comma-separated n of cases to time a second time at the end "
                         "(e.g. '4,8')")
    args = ap.parse_args()
    folders = {"ppr": args.ppr, "kronecker_tools": args.kronecker_tools,
               "tensor_toolbox": args.tensor_toolbox}
    missing = [k for k, v in folders.items() if not v]
    if missing:
        ap.error(f"missing folder(s): {', '.join(missing)} (options or PPR_DIR, "
                 "KRONECKERTOOLS_DIR, TENSOR_TOOLBOX_DIR)")
    paths = {k: Path(v).resolve() for k, v in folders.items()}  # type: ignore[arg-type]
    if not (paths["ppr"] / "ppr.m").is_file():
        ap.error(f"--ppr {paths['ppr']}: no ppr.m there")
    git_dirs = dict(s.split("=", 1) for s in args.git_dir)
    octave = shutil.which(args.octave)
    if octave is None:
        ap.error(f"--octave {args.octave}: not found")

    env_start = environment()
    tmp = tempfile.TemporaryDirectory(prefix="flexhinf-ppr-")
    work = Path(tmp.name)
    shims = work / "shims"
    shims.mkdir()
    (shims / "icare.m").write_text(ICARE_SHIM)
    (shims / "memoize.m").write_text(MEMOIZE_SHIM)
    solve_m, eval_m, info_m = work / "ppr_solve.m", work / "ppr_eval.m", work / "info.m"
    solve_m.write_text(SOLVE_DRIVER)
    eval_m.write_text(EVAL_DRIVER)
    info_m.write_text(INFO_DRIVER)
    oenv = dict(os.environ, PPR_DIR=str(paths["ppr"]),
                KRONECKERTOOLS_DIR=str(paths["kronecker_tools"]),
                TENSOR_TOOLBOX_DIR=str(paths["tensor_toolbox"]), SHIM_DIR=str(shims))
    ocmd = [octave, "-q", "--norc", "--no-history"]
    info_run = run_once(ocmd + [str(info_m)], oenv)
    assert info_run is not None
    octave_info = last_json(info_run[2])
    src = ROOT / "src"
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)], check=True,
                   capture_output=True)
    fenv = dict(os.environ, PYTHONPATH=str(src))
    fcmd = [sys.executable, "-m", "flexhinf", "hji"]
    import scipy.io as sio

    ns, degs = ((4, 8), (4, 5)) if args.quick else ((4, 8, 12, 18), (4, 5, 6))
    grid = [(n, d) for n in ns for d in degs]
    if args.cases:
        grid = [(int(c.split(":")[0]), int(c.split(":")[1])) for c in args.cases.split(",")]
    rows = []
    timed_specs: dict[tuple[int, int], tuple[list[str], list[str], int]] = {}
    for n, deg in grid:
        if True:
            A, F, B = random_problem(n, seed=0)
            spec = work / f"n{n}_d{deg}.mat"
            sio.savemat(spec, {"A": A, "F2": F[0], "F3": F[1], "B": B, "Q": np.eye(n),
                               "R": np.eye(1)})
            rng = np.random.default_rng(100 + n)
            X = rng.uniform(-0.3, 0.3, size=(args.points, n))
            pts_json, pts_mat = work / f"pts{n}.json", work / f"pts{n}.mat"
            pts_json.write_text(json.dumps(X.tolist()))
            sio.savemat(pts_mat, {"X": X})
            row: dict = {"n": n, "degree": deg, "order": deg - 1,
                         "issue_ppr_whole_process_s": ISSUE_PPR_WHOLE_PROCESS.get((n, deg)),
                         "issue_ppr_in_process_s": ISSUE_PPR_IN_PROCESS.get((n, deg))}
            pcmd = ocmd + [str(solve_m), str(spec), str(deg), "-"]
            qcmd = fcmd + [str(spec), "--spec-convention", "ppr", "--order", str(deg - 1),
                           "--format", "json"]
            # flexhinf, untimed: coefficients and values
            ours_mat = work / f"ours_n{n}_d{deg}.mat"
            r = run_once(qcmd + ["--eval", str(pts_json), "--output", str(ours_mat),
                                 "--convention", "kronecker"], fenv)
            assert r is not None
            ours_json = last_json(r[2])
            ours = sio.loadmat(ours_mat)
            quoted = ISSUE_PPR_IN_PROCESS.get((n, deg))
            ppr_mat = work / f"ppr_n{n}_d{deg}.mat"
            if quoted is not None and quoted > args.cap and not args.try_all:
                row["ppr_skipped"] = (f"issue 13 quotes PPR's in-process solve at {quoted} s "
                                      f"> cap {args.cap:g} s (not run; --try-all runs it)")
                pr = None
            else:
                pr = run_once(pcmd[:-1] + [str(ppr_mat)], oenv, timeout=args.cap)
                if pr is None:
                    row["ppr_skipped"] = f"> cap: PPR run killed after {args.cap:g} s"
            if pr is not None:
                ppr = sio.loadmat(ppr_mat)
                row["ppr_untimed_run_wall_s"] = pr[0]
                row["max_rel_diff_v_by_degree"] = {
                    str(k): rel_diff(ours[f"v{k}"], ppr[f"v{k}"]) for k in range(2, deg + 1)}
                row["max_rel_diff_u_by_degree"] = {
                    str(k): rel_diff(ours[f"u{k}"], ppr[f"K{k}"]) for k in range(1, deg)}
            # the MATLAB user's round trip: our Kronecker file evaluated in Octave
            ev_out = work / f"eval_n{n}_d{deg}.mat"
            er = run_once(ocmd + [str(eval_m), str(ours_mat),
                                  str(ppr_mat) if pr is not None else "-", str(pts_mat),
                                  str(ev_out)], oenv)
            assert er is not None
            ev = sio.loadmat(ev_out)
            v_cli = np.asarray(ours_json["eval"]["value"], dtype=float)
            u_cli = np.asarray(ours_json["eval"]["control"], dtype=float)
            row["octave_eval_of_ours_vs_ours_eval"] = {
                "V": rel_diff(ev["Vo"].ravel(), v_cli), "u": rel_diff(ev["Uo"], u_cli)}
            if pr is not None:
                row["ppr_values_vs_ours_eval"] = {
                    "V": rel_diff(v_cli, ev["Vp"].ravel()), "u": rel_diff(u_cli, ev["Up"])}
            row["eval_points"] = X.tolist()
            # timed, interleaved whole processes
            reps = args.repeat
            single = pr is not None and pr[0] > args.long and args.long_repeat == 0
            if pr is not None and pr[0] > args.long:
                reps = max(args.long_repeat, 1)
            if pr is None:
                reps = max(args.long_repeat, 1)  # flexhinf alone
            if pr is not None and pr[0] < args.long:  # warm-up of the exact commands
                run_once(pcmd, oenv, timeout=args.cap)
            run_once(qcmd, fenv)
            timed_specs[(n, deg)] = (pcmd, qcmd, reps)
            rec = time_case(pcmd if pr is not None and not single else None, qcmd, oenv, fenv,
                            reps, args.cap)
            if single and pr is not None:  # --long-repeat 0: the untimed run is the timing
                sol = float(sio.loadmat(ppr_mat)["solve_s"].ravel()[0])
                rec.update(ppr_wall_median_s=pr[0], ppr_cpu_median_s=pr[1],
                           ppr_solve_median_s=sol, ppr_single_run_with_output=True)
                rec["wall_ratio_ppr_over_ours"] = pr[0] / rec["ours_wall_median_s"]
                rec["cpu_ratio_ppr_over_ours"] = pr[1] / rec["ours_cpu_median_s"]
                rec["solve_ratio_ppr_over_ours"] = sol / rec["ours_solve_median_s"]
            row.update(rec)
            row["ours_timings_s"] = ours_json["timings"]
            row["load_average_after_case"] = os.getloadavg()
            rows.append(row)
            print(json.dumps({k: v for k, v in row.items()
                              if not (k.endswith("runs") or k == "eval_points")}), flush=True)
    again = []
    for n_again in [int(s) for s in args.again.split(",") if s.strip()]:
        for deg in degs:
            if (n_again, deg) in timed_specs:
                pcmd, qcmd, reps = timed_specs[(n_again, deg)]
                rec = time_case(pcmd, qcmd, oenv, fenv, reps, args.cap)
                rec.update(n=n_again, degree=deg, load_average_after_case=os.getloadavg())
                again.append(rec)
                print("again", json.dumps({k: v for k, v in rec.items()
                                           if not k.endswith("runs")}), flush=True)
    env = env_start
    env["load_average_at_end"] = os.getloadavg()
    env["octave"] = octave_info
    env["octave_path"] = octave
    payload = {
        "benchmark": "ppr", "environment": env,
        "baseline": {k: commit_of(k, p, git_dirs) for k, p in paths.items()},
        "ppr_call": "ppr({A, F2, F3}, {B}, Q, R, d, struct('solver', 'bartels-stewart'))",
        "octave_shims": {"icare": "care(A, B, Q, R) of Octave's control package",
                         "memoize": "identity (Octave 7.3 has no memoize)"},
        "flexhinf_command": "python -m flexhinf hji SPEC.mat --spec-convention ppr "
                            "--order d-1 --format json",
        "repeat": args.repeat, "long_repeat": args.long_repeat, "long_s": args.long,
        "cap_s": args.cap, "cases": rows, "again": again,
        "notes": ("whole processes, interleaved PPR / flexhinf run by run, after one "
                  "untimed run of each (agreement check, warm caches); CPU = user + system "
                  "of the child (threads included); PPR in-process = tic/toc around ppr(); "
                  "ours in-process = HJIResult.timings (total includes the residual check, "
                  "which PPR does not do)")}
    write_results(args.name or ("ppr_quick" if args.quick else "ppr"), payload,
                  markdown(payload))
    tmp.cleanup()
    return 0


def time_case(pcmd: list[str] | None, qcmd: list[str], oenv: dict, fenv: dict, reps: int,
              cap: float) -> dict:
    """Interleaved timed runs of PPR (``pcmd``; None: not run) and flexhinf (``qcmd``)."""
    pw: list[float] = []
    pc: list[float] = []
    ps: list[float] = []
    qw: list[float] = []
    qc: list[float] = []
    qs: list[float] = []
    capped = False
    for _ in range(reps):
        if pcmd is not None and not capped:
            r = run_once(pcmd, oenv, timeout=cap)
            if r is None:
                capped = True
            else:
                pw.append(r[0])
                pc.append(r[1])
                ps.append(float(last_json(r[2])["solve_s"]))
        r = run_once(qcmd, fenv)
        assert r is not None
        qw.append(r[0])
        qc.append(r[1])
        t = last_json(r[2])["timings"]
        qs.append(float(t["total"]) - float(t.get("residual", 0.0)))
    out: dict = {"timed_runs": reps,
                 "ours_wall_median_s": statistics.median(qw),
                 "ours_cpu_median_s": statistics.median(qc),
                 "ours_solve_median_s": statistics.median(qs),
                 "ours_wall_runs": qw, "ours_cpu_runs": qc, "ours_solve_runs": qs}
    if pw:
        out.update(ppr_wall_median_s=statistics.median(pw), ppr_cpu_median_s=statistics.median(pc),
                   ppr_solve_median_s=statistics.median(ps), ppr_wall_runs=pw, ppr_cpu_runs=pc,
                   ppr_solve_runs=ps)
        out["wall_ratio_ppr_over_ours"] = out["ppr_wall_median_s"] / out["ours_wall_median_s"]
        out["cpu_ratio_ppr_over_ours"] = out["ppr_cpu_median_s"] / out["ours_cpu_median_s"]
        out["solve_ratio_ppr_over_ours"] = out["ppr_solve_median_s"] / out["ours_solve_median_s"]
    if capped:
        out["ppr_capped_in_timed_runs"] = True
    return out


def _f(v: float | None, digits: int = 2) -> str:
    return "" if v is None else f"{v:.{digits}f}"


def _e(v: float | None) -> str:
    return "" if v is None else f"{v:.1e}"


def markdown(rep: dict) -> str:
    env = rep["environment"]
    oc = env["octave"]
    base = rep["baseline"]
    header = run_header(env)
    lines = [
        "# PPR (Octave) side by side with flexhinf: whole processes and in-process solves", "",
        *header[:-1], header[-1] + "  ",
        f"Octave {oc['octave']} (`{env['octave_path']}`), control package {oc['control']}, "
        f"BLAS: {oc['blas']}; {oc['lapack']}  ",
        "Baseline: " + "; ".join(
            f"{k} {v.get('commit') or '?'} ({v.get('commit_date', '')}"
            + (", work tree differs: " + ", ".join(v["tracked_files_differing"])
               if v.get("tracked_files_differing") else "") + ")"
            for k, v in base.items()) + "  ",
        f"PPR call: `{rep['ppr_call']}`; Octave shims: "
        + "; ".join(f"`{k}` = {v}" for k, v in rep["octave_shims"].items()) + "  ",
        f"flexhinf: `{rep['flexhinf_command']}`", "",
        f"Problems: `bench/hji.py random_problem(n, seed=0)` (A, F2, F3, B; Q = I, R = 1), "
        f"V of degree d.  Median of {rep['repeat']} interleaved whole processes per case "
        + (f"({rep['long_repeat']} when a PPR run takes more than {rep['long_s']:g} s); "
           if rep["long_repeat"] else
           f"(when a PPR run takes more than {rep['long_s']:g} s: that single untimed PPR "
           f"run, which also writes v, K, and one flexhinf run); ")
        + f"PPR "
        f"runs are capped at {rep['cap_s']:g} s.  {rep['notes']}.", "",
        "## Whole processes and in-process solves (seconds, medians)", "",
        "| n | d | PPR wall | PPR CPU | flexhinf wall | flexhinf CPU | wall PPR / ours | "
        "PPR solve | flexhinf solve | solve PPR / ours | issue 13 PPR (whole / solve) | "
        "runs |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|",
    ]
    for r in rep["cases"]:
        skipped = r.get("ppr_skipped")
        ratio_w = r.get("wall_ratio_ppr_over_ours")
        ratio_s = r.get("solve_ratio_ppr_over_ours")
        issue = " / ".join(_f(r.get(k)) or "-" for k in ("issue_ppr_whole_process_s",
                                                          "issue_ppr_in_process_s"))
        lines.append(
            f"| {r['n']} | {r['degree']} | "
            + (f"{_f(r.get('ppr_wall_median_s'))} | {_f(r.get('ppr_cpu_median_s'))}"
               if not skipped else f"{skipped} | ")
            + f" | {_f(r['ours_wall_median_s'])} | {_f(r['ours_cpu_median_s'])} | "
            + (f"{ratio_w:.1f}x" if ratio_w else "") + " | "
            + f"{_f(r.get('ppr_solve_median_s'), 3)} | {_f(r['ours_solve_median_s'], 3)} | "
            + (f"{ratio_s:.0f}x" if ratio_s else "") + f" | {issue} | {r['timed_runs']}"
            + (" (PPR: its one untimed run, incl. writing v, K)"
               if r.get("ppr_single_run_with_output") else "") + " |")
    lines += ["", "flexhinf solve = `HJIResult.timings` total minus the residual check (PPR "
              "computes none); PPR solve = tic/toc around `ppr(...)` in the Octave process.",
              "", "## Agreement", "",
              "Max relative difference per degree (max |ours - PPR| / max |PPR|) of PPR's "
              "`v{k}.'` / `K{k}` and flexhinf's `--output ... --convention kronecker` `v_k` / "
              "`u_k`; values at the points: flexhinf's Kronecker file evaluated in Octave "
              "against flexhinf's `--eval`, and PPR's V = 1/2 sum v{k}.' x^(k), u = sum K{k} "
              "x^(k) against flexhinf's `--eval`.", "",
              "| n | d | v_k, k = 2..d | u_k, k = 1..d-1 | Octave eval of our file: V, u | "
              "PPR's values vs ours: V, u |", "|---:|---:|---|---|---|---|"]
    for r in rep["cases"]:
        dv = r.get("max_rel_diff_v_by_degree")
        du = r.get("max_rel_diff_u_by_degree")
        oe = r["octave_eval_of_ours_vs_ours_eval"]
        pv = r.get("ppr_values_vs_ours_eval")
        lines.append(
            f"| {r['n']} | {r['degree']} | "
            + (", ".join(_e(x) for x in dv.values()) if dv else "PPR not run") + " | "
            + (", ".join(_e(x) for x in du.values()) if du else "") + " | "
            + f"{_e(oe['V'])}, {_e(oe['u'])} | "
            + (f"{_e(pv['V'])}, {_e(pv['u'])}" if pv else "") + " |")
    if rep["again"]:
        lines += ["", "## Small cases timed again at the end (medians, seconds)", "",
                  "| n | d | PPR wall | flexhinf wall | PPR CPU | flexhinf CPU | wall PPR / "
                  "ours |", "|---:|---:|---:|---:|---:|---:|---:|"]
        for r in rep["again"]:
            ratio = r.get("wall_ratio_ppr_over_ours")
            lines.append(f"| {r['n']} | {r['degree']} | {_f(r.get('ppr_wall_median_s'))} | "
                         f"{_f(r['ours_wall_median_s'])} | {_f(r.get('ppr_cpu_median_s'))} | "
                         f"{_f(r['ours_cpu_median_s'])} | "
                         + (f"{ratio:.1f}x" if ratio else "") + " |")
    lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
