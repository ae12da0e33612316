"""``flexhinf hji SPEC --measure --export-c / --export-m / --export-py`` and
``--output FILE --convention kronecker`` for observer-based controllers.

References (independent of the code under test):
* the controller's own monomial arrays (:meth:`ObserverController.polynomials`, variables
  (xi, y)) evaluated by a plain monomial sum written here, and a sampled controller (RK4,
  ``ceil(dt / h_max)`` substeps, u held) written here on those arrays: it checks the
  exporter's reordering z = [y, xi] and the library's :class:`DiscreteController`;
* generated C compiled with the system compiler, generated MATLAB run in GNU Octave (one
  Octave process for the module) and generated Python imported, each on the same measured
  sequence, against the library's sampled controller to 1e-12 of the control's range;
* the Kronecker file read back with NumPy and with Octave (``load`` of the .mat file, the
  formulas of the module docstring of flexhinf.hji.output_feedback_files written with
  ``kron``) against the monomial sum.
"""

import importlib.util
import json
import math
import shutil
import subprocess

import numpy as np
import pytest
import scipy.io

from flexhinf.cli import main
from flexhinf.exceptions import ControllerTypeError
from flexhinf.export import DiscreteController, from_observer
from flexhinf.export.discrete import max_substep
from flexhinf.hji.output_feedback import design_observer_controller
from flexhinf.hji.spec import load_spec, read_measurement

cc = shutil.which("cc") or shutil.which("gcc")

SPEC = '''states = ["x1", "x2"]
controls = ["u"]
disturbances = ["w1", "w2", "v1", "v2"]
f = ["x2 + x1**2/4 + w1", "-x1 + x1*x2/2 + x2**3/3 + u + (1 + x1/3)*w2"]
h = ["x1", "x2"]

[measurement]
outputs = ["ya", "yb"]
h2 = ["x1 + x2**2/5", "x2 - x1**3/6"]
k21 = [[0, 0, 1, 0], [0, 0, 0, 0.5]]
'''
GAMMA, ORDER, DT, N = 4.0, 3, 2e-3, 200


def _mono(E, C, V):
    """sum_k C[k] prod_i V[:, i] ** E[k, i] (plain monomial sum)."""
    return np.array([[sum(C[k, j] * math.prod(v[i] ** int(E[k, i]) for i in range(len(v)))
                          for k in range(E.shape[0])) for j in range(C.shape[1])] for v in V])


def _sequence():
    t = np.arange(N) * DT
    rng = np.random.default_rng(11)
    Y = np.c_[0.3 * np.sin(5 * t + 0.2), 0.2 * np.cos(9 * t)] + 1e-3 * rng.standard_normal((N, 2))
    R = np.where(t > 0.1, 0.7, 0.0)  # r is ignored: a spec controller has reference_gain 0
    return Y, R


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("hji_measure_export")
    spec = d / "s.toml"
    spec.write_text(SPEC)
    code = d / "code"
    rc = main(["hji", str(spec), "--gamma", repr(GAMMA), "--order", str(ORDER), "--measure",
               "--export-c", str(code), "--export-m", str(code), "--export-py", str(code),
               "--prefix", "obs", "--output", str(d / "k.mat"), "--convention", "kronecker"])
    assert rc == 0
    rc = main(["hji", str(spec), "--gamma", repr(GAMMA), "--order", str(ORDER), "--measure",
               "--output", str(d / "k.npz"), "--convention", "kronecker"])
    assert rc == 0
    prob = load_spec(spec)
    meas = read_measurement(spec, states=prob.state_names, disturbances=prob.disturbance_names)
    oc = design_observer_controller(prob, meas, gamma=GAMMA, order=ORDER)
    return d, code, oc


def test_library_sampled_controller_against_a_direct_rk4(exported):
    """DiscreteController of from_observer(oc) against an RK4 written here on the arrays of
    oc.polynomials() (variables (xi, y), xi first): same u_k and xi_k."""
    _, _, oc = exported
    Fe, Fc, He, Hc = oc.polynomials()
    c = from_observer(oc, description="s.toml")
    assert c.kind == "hji-spec-output" and c.measurement == "outputs"
    assert c.input_names == ("ya", "yb", "xi_x1", "xi_x2")
    assert np.all(c.reference_gain == 0)
    dc = DiscreteController(c)
    Y, R = _sequence()
    n = math.ceil(DT / max_substep(c))
    h = DT / n
    xi = np.zeros(2)
    for k in range(40):
        u = _mono(He, Hc, [xi])[0]
        assert np.allclose(dc.step(Y[k], R[k], DT), u, rtol=1e-13, atol=1e-15)
        f = lambda x, y=Y[k]: _mono(Fe, Fc, [np.r_[x, y]])[0]  # noqa: E731
        for _ in range(n):
            k1 = f(xi)
            k2 = f(xi + 0.5 * h * k1)
            k3 = f(xi + 0.5 * h * k2)
            k4 = f(xi + h * k3)
            xi = xi + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
        np.testing.assert_allclose(dc.eta, xi, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(xi)) > 1e-3  # the sequence drives the observer


@pytest.fixture(scope="module")
def generated_runs(exported):
    """u_k of the compiled C, of Octave (MATLAB step) and of the generated Python, and the
    Kronecker file evaluated in Octave at the points P = [xi, y]."""
    from tests.export._octave import octave_executable, run_octave

    d, code, oc = exported
    Y, R = _sequence()
    runs = {}
    exe = octave_executable()
    P = np.random.default_rng(5).uniform(-0.8, 0.8, (15, 4))  # [xi1, xi2, ya, yb]
    np.savetxt(code / "seq.txt", np.c_[R, Y], fmt="%.17g")
    np.savetxt(code / "pts.txt", P, fmt="%.17g")
    script = f"""
D = load('-ascii', 'seq.txt'); st = obs_init(); U = zeros(rows(D), 1);
for k = 1:rows(D)
  [u, st] = obs_step(st, D(k, 2:end), D(k, 1), {DT!r});
  U(k) = u;
end
fid = fopen('u_octave.txt', 'w'); fprintf(fid, '%.17g\\n', U); fclose(fid);
S = load('{d / 'k.mat'}');
P = load('-ascii', 'pts.txt'); fid = fopen('kron_octave.txt', 'w');
for i = 1:rows(P)
  xi = P(i, 1:2)'; y = P(i, 3:4)'; xk = 1; xd = zeros(2, 1); u = 0;
  for k = 0:{ORDER}
    if isfield(S, sprintf('drift%d', k)), xd = xd + S.(sprintf('drift%d', k)) * xk; end
    if isfield(S, sprintf('gain%d', k)), xd = xd + S.(sprintf('gain%d', k)) * kron(y, xk); end
    if isfield(S, sprintf('u%d', k)), u = u + S.(sprintf('u%d', k)) * xk; end
    xk = kron(xi, xk);
  end
  fprintf(fid, '%.17g ', xd, u); fprintf(fid, '\\n');
end
fclose(fid);
"""
    run_octave(exe, code, script)
    runs["octave"] = np.loadtxt(code / "u_octave.txt")
    kron_octave = np.loadtxt(code / "kron_octave.txt")
    if cc is not None:
        exe_c = code / "step"
        r = subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                            "-o", str(exe_c), str(code / "obs.c"),
                            str(code / "obs_step_driver.c")],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        text = f"{DT!r}\n" + "\n".join(" ".join(repr(float(v)) for v in (R[k], *Y[k]))
                                       for k in range(N))
        p = subprocess.run([str(exe_c)], input=text, capture_output=True, text=True,
                           timeout=120)
        runs["c"] = np.array([float(ln.split()[0]) for ln in p.stdout.splitlines()
                              if ln.strip()])
    spec = importlib.util.spec_from_file_location("obs_generated", code / "obs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    k = mod.Controller()
    runs["python"] = np.array([k.step(list(Y[j]), float(R[j]), DT)[0] for j in range(N)])
    return runs, P, kron_octave


@pytest.mark.parametrize("lang", ["c", "octave", "python"])
def test_generated_step_matches_the_library(exported, generated_runs, lang):
    if lang == "c" and cc is None:
        pytest.skip("no C compiler (cc / gcc) on PATH")
    _, _, oc = exported
    Y, R = _sequence()
    dc = DiscreteController(from_observer(oc))
    ref = np.array([dc.step(Y[k], R[k], DT)[0] for k in range(N)])
    got = generated_runs[0][lang]
    scale = np.max(np.abs(ref))
    assert scale > 1e-3 and got.shape == ref.shape
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * scale)


def test_kronecker_file_round_trip(exported, generated_runs):
    """The Kronecker file (.npz with NumPy, .mat with Octave) gives the controller field
    and control law of the monomial arrays; V, u*, Q as in the monomial pieces."""
    d, _, oc = exported
    Fe, Fc, He, Hc = oc.polynomials()
    _, P, kron_octave = generated_runs
    ref_f = _mono(Fe, Fc, P)          # (xi, y) order
    ref_u = _mono(He, Hc, P[:, :2])
    with np.load(d / "k.npz") as z:
        assert str(z["convention"]) == "kronecker" and str(z["status"]) == "ok"
        assert list(z["measurement_names"]) == ["ya", "yb"]
        blocks = {k: z[k] for k in z.files}
    for i, p in enumerate(P):
        xi, y = p[:2], p[2:]
        xd, u, xk = np.zeros(2), np.zeros(1), np.ones(1)
        V = Q = 0.0
        for k in range(ORDER + 2):
            xd += blocks.get(f"drift{k}", np.zeros((2, xk.size))) @ xk
            xd += blocks.get(f"gain{k}", np.zeros((2, 2 * xk.size))) @ np.kron(y, xk)
            u += blocks.get(f"u{k}", np.zeros((1, xk.size))) @ xk
            V += float((blocks.get(f"v{k}", np.zeros((1, xk.size))) @ xk)[0])
            Q += float((blocks.get(f"q{k}", np.zeros((1, xk.size))) @ xk)[0])
            xk = np.kron(xi, xk)
        np.testing.assert_allclose(xd, ref_f[i], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(u, ref_u[i], rtol=1e-12, atol=1e-14)
        Ve, Vc = oc.state_feedback.value.to_monomials()
        Qe, Qc = oc.filter.value.to_monomials()
        assert V == pytest.approx(_mono(Ve, Vc, [xi])[0, 0], rel=1e-12)
        assert Q == pytest.approx(_mono(Qe, Qc, [xi])[0, 0], rel=1e-12)
    np.testing.assert_allclose(kron_octave, np.c_[ref_f, ref_u], rtol=1e-12, atol=1e-14)
    # (the .mat and .npz files come from two runs of the design: equal to round-off)
    mat = scipy.io.loadmat(d / "k.mat")
    for key in ("gain0", "gain1", "drift1", "u1", "q2"):
        np.testing.assert_allclose(mat[key], blocks[key], rtol=1e-12, atol=1e-15)


def test_json_summary_lists_the_code(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    assert main(["hji", str(spec), "--gamma", "4", "--order", "2", "--measure", "--format",
                 "json", "--export-py", str(tmp_path / "py")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["exported"] == {"export_py": [str(tmp_path / "py" / "flexhinf.py")]}


EXAMPLE_ARGS = ["--gamma", "3", "--order", "2", "--measure"]


@pytest.mark.parametrize("extra, match", [
    (["--export-c", "{file}"], "--export-c .*: exists and is not a folder"),
    (["--export-m", "{file}"], "--export-m .*: exists and is not a folder"),
    (["--export-m", "{dir}", "--prefix", "_obs"], "MATLAB function name must start with a"),
    (["--export-c", "{dir}", "--prefix", "1obs"], "prefix: must be a C identifier"),
    (["--export-py", "{dir}", "--prefix", "lambda"], "Python keyword"),
    (["--prefix", "obs"], "--prefix obs: names the generated functions"),
])
def test_bad_export_options(tmp_path, capsys, extra, match):
    """Refused before the design (exit 2), nothing written."""
    from tests.hji.test_output_feedback_cli import EXAMPLE

    f = tmp_path / "afile"
    f.write_text("x")
    args = [a.format(file=f, dir=tmp_path / "code") for a in extra]
    assert main(["hji", str(EXAMPLE), *EXAMPLE_ARGS, *args]) == 2
    err = capsys.readouterr().err
    assert __import__("re").search(match, err), err
    assert not (tmp_path / "code").exists()


def test_no_code_for_a_failed_coupling_condition(tmp_path, capsys):
    """gamma 2.72 is below this example's output-feedback optimum 1 + sqrt(3) (derived in
    tests/hji/test_output_feedback.py): with --allow-coupling-failure the series is
    reported, but a controller is not exported (exit 2, no files)."""
    from tests.hji.test_output_feedback_cli import EXAMPLE

    out = tmp_path / "code"
    assert main(["hji", str(EXAMPLE), "--gamma", "2.72", "--order", "2", "--measure",
                 "--allow-coupling-failure", "--export-c", str(out)]) == 2
    assert "coupling condition fails (status 'coupling_failed'" in capsys.readouterr().err
    assert not out.exists()
    prob = load_spec(EXAMPLE)
    meas = read_measurement(EXAMPLE, states=prob.state_names,
                            disturbances=prob.disturbance_names)
    oc = design_observer_controller(prob, meas, gamma=2.72, order=2,
                                    allow_coupling_failure=True)
    with pytest.raises(ControllerTypeError, match="status 'coupling_failed'"):
        from_observer(oc)
