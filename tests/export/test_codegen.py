"""Generated C / Python / MATLAB code agrees with the polynomial it was generated from.

Reference values: a direct evaluation ``sum_k c_k prod_i x_i^e_ki`` written in this test
(independent of the nested form of the generator); C compiled with the system compiler;
MATLAB run in GNU Octave (one Octave process for the module, see tests/export/_octave.py).
"""

import math
import re
import shutil
import subprocess

import numpy as np
import pytest

from flexhinf.exceptions import ExportError
from flexhinf.export import ControllerData, export_c, export_matlab, export_python
from flexhinf.series.monomials import exponents

gcc = shutil.which("gcc") or shutil.which("cc")
needs_cc = pytest.mark.skipif(gcc is None, reason="no C compiler")


def _direct(E, c, X):
    # independent reference: plain sum of monomials
    return np.array([sum(ck * math.prod(x[i] ** int(e[i]) for i in range(len(x)))
                         for e, ck in zip(E, c)) for x in X])


def _scale(E, c, X):
    return np.array([sum(abs(ck) * math.prod(abs(x[i]) ** int(e[i]) for i in range(len(x)))
                         for e, ck in zip(E, c)) for x in X])


def _random_ctrl(n=5, order=4, n_states=1, m=2, seed=0):
    rng = np.random.default_rng(seed)
    E = np.vstack([exponents(n, d) for d in range(0, order + 1)])
    keep = rng.random(E.shape[0]) < 0.7  # sparse, with a constant term kept
    keep[0] = True
    E = E[keep]
    C = rng.standard_normal((E.shape[0], m)) * 10.0 ** rng.uniform(-6, 3, (E.shape[0], 1))
    Ev = np.vstack([exponents(n, d) for d in range(2, order + 2)])
    Cv = rng.standard_normal((Ev.shape[0], 1))
    nm = n - n_states
    return ControllerData(
        kind="hji-spec", description="random test polynomial */ with a comment end",
        input_names=tuple(f"x{i}" for i in range(n)), control_names=tuple(f"u{j}" for j in
                                                                          range(m)),
        n_meas=nm, n_states=n_states, F=rng.standard_normal((n_states, n_states)),
        G=rng.standard_normal((n_states, nm)), u_exponents=E, u_coefficients=C,
        v_exponents=Ev, v_coefficients=Cv, gamma=3.0, order=order, measurement="state",
        measurement_matrix=np.zeros((0, 0)), design_modes=0, design_friction=False)


def _run_c(ctrl, tmp_path, X, prefix="ctl"):
    out = export_c(ctrl, tmp_path / "c", prefix=prefix)
    exe = tmp_path / "drv"
    r = subprocess.run([gcc, "-std=c99", "-O1", "-Wall", "-Wextra", "-pedantic", "-Werror",
                        "-o", str(exe), str(out["source"]), str(out["driver"])],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    txt = "\n".join(" ".join(repr(float(v)) for v in x) for x in X) + "\n"
    r = subprocess.run([str(exe)], input=txt, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    return np.array([[float(v) for v in ln.split()] for ln in r.stdout.strip().splitlines()])


@needs_cc
def test_c_agrees_with_direct_sum(tmp_path):
    ctrl = _random_ctrl()
    X = np.random.default_rng(1).uniform(-1.5, 1.5, (40, ctrl.n_inputs))
    got = _run_c(ctrl, tmp_path, X)
    for j in range(2):
        ref = _direct(ctrl.u_exponents, ctrl.u_coefficients[:, j], X)
        sc = _scale(ctrl.u_exponents, ctrl.u_coefficients[:, j], X)
        assert np.all(np.abs(got[:, j] - ref) <= 1e-12 * sc)
    refv = _direct(ctrl.v_exponents, ctrl.v_coefficients[:, 0], X)
    scv = _scale(ctrl.v_exponents, ctrl.v_coefficients[:, 0], X)
    assert np.all(np.abs(got[:, 2] - refv) <= 1e-12 * scv)


def test_python_export_agrees_and_has_eta_dot(tmp_path):
    ctrl = _random_ctrl(seed=3)
    p = export_python(ctrl, tmp_path, prefix="ctl")["python"]
    ns: dict = {}
    exec(compile(p.read_text(), str(p), "exec"), ns)  # noqa: S102 - our own generated file
    X = np.random.default_rng(2).uniform(-1, 1, (20, ctrl.n_inputs))
    for x in X:
        u = ns["u"](list(x))
        for j in range(2):
            ref = _direct(ctrl.u_exponents, ctrl.u_coefficients[:, j], [x])[0]
            sc = _scale(ctrl.u_exponents, ctrl.u_coefficients[:, j], [x])[0]
            assert abs(u[j] - ref) <= 1e-12 * sc
        # eta' = F eta + G s, computed here with NumPy
        s, eta = x[:ctrl.n_meas], x[ctrl.n_meas:]
        np.testing.assert_allclose(ns["eta_dot"](list(x)), ctrl.F @ eta + ctrl.G @ s,
                                   rtol=1e-14)
    assert ns["INPUT_NAMES"] == ctrl.input_names


def test_matlab_export_text_evaluates_like_the_polynomial(tmp_path):
    # no MATLAB / Octave here: translate the 1-based function body to Python and evaluate it
    ctrl = _random_ctrl(m=1, seed=5)
    out = export_matlab(ctrl, tmp_path, prefix="ctl")
    assert set(out) == {"u", "V", "eta_dot", "init", "step"}
    text = out["u"].read_text()
    assert text.startswith("function u = ctl_u(x)")
    body = [ln for ln in text.splitlines()[1:] if not ln.startswith("%") and ln != "end"]
    code = "\n".join(body).replace(" ...\n", " ").replace(";", "")
    code = re.sub(r"x\((\d+)\)", lambda m: f"x[{int(m.group(1)) - 1}]", code)
    code = re.sub(r"u\((\d+)\) =", lambda m: f"u[{int(m.group(1)) - 1}] =", code)
    code = code.replace("zeros(1, 1)", "[0.0]")
    x = np.random.default_rng(4).uniform(-1, 1, ctrl.n_inputs)
    lines = [ln.strip() for ln in code.splitlines() if ln.strip()]
    ns = {"x": list(x)}
    exec("\n".join(lines), ns)  # noqa: S102 - translated generated code
    ref = _direct(ctrl.u_exponents, ctrl.u_coefficients[:, 0], [x])[0]
    sc = _scale(ctrl.u_exponents, ctrl.u_coefficients[:, 0], [x])[0]
    assert abs(ns["u"][0] - ref) <= 1e-12 * sc


def test_export_directory_that_is_a_file(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(ExportError, match="is not a directory"):
        export_c(_random_ctrl(), f)
    with pytest.raises(ExportError, match="is not a directory"):
        export_matlab(_random_ctrl(), f)


@pytest.mark.parametrize("prefix", ["1abc", "a-b", "double", "", "x" * 41])
def test_bad_prefix(tmp_path, prefix):
    with pytest.raises(ExportError, match="prefix"):
        export_c(_random_ctrl(), tmp_path, prefix=prefix)


def test_prefix_rules_of_matlab_and_python(tmp_path):
    # MATLAB identifiers start with a letter; a Python module cannot be named by a keyword
    export_c(_random_ctrl(), tmp_path / "c", prefix="_ctl")  # a valid C name
    with pytest.raises(ExportError, match="MATLAB function name must start with a letter"):
        export_matlab(_random_ctrl(), tmp_path / "m", prefix="_ctl")
    with pytest.raises(ExportError, match="Python keyword"):
        export_python(_random_ctrl(), tmp_path / "p", prefix="class")
    assert not (tmp_path / "m").exists() and not (tmp_path / "p").exists()


def test_matlab_files_in_octave(tmp_path):
    """Generated ``PREFIX_u.m``, ``PREFIX_V.m``, ``PREFIX_eta_dot.m`` run in GNU Octave
    against the direct monomial sum: a static controller (no states, two controls) and one
    with a state (u, V and eta' = F eta + G s)."""
    from tests.export._octave import octave_executable, run_octave

    exe = octave_executable()
    static = _random_ctrl(n=4, order=5, n_states=0, m=2, seed=7)
    dyn = _random_ctrl(n=5, order=4, n_states=1, m=2, seed=8)
    X = {"st": np.random.default_rng(1).uniform(-1.2, 1.2, (25, 4)),
         "dy": np.random.default_rng(2).uniform(-1.2, 1.2, (25, 5))}
    script = ["format long;"]
    for tag, c in (("st", static), ("dy", dyn)):
        out = export_matlab(c, tmp_path, prefix=f"{tag}_ctl")
        assert ("init" in out) == (c.n_states > 0)
        np.savetxt(tmp_path / f"{tag}_x.txt", X[tag], fmt="%.17g")
        script += [f"X = load('-ascii', '{tag}_x.txt'); fid = fopen('{tag}_out.txt', 'w');",
                   "for k = 1:rows(X)", "  x = X(k, :)';",
                   f"  fprintf(fid, '%.17g ', {tag}_ctl_u(x), {tag}_ctl_V(x));"]
        if c.n_states:
            script.append(f"  fprintf(fid, '%.17g ', {tag}_ctl_eta_dot(x));")
        script += ["  fprintf(fid, '\\n');", "end", "fclose(fid);"]
    run_octave(exe, tmp_path, "\n".join(script) + "\n")
    for tag, c in (("st", static), ("dy", dyn)):
        got = np.loadtxt(tmp_path / f"{tag}_out.txt")
        for j in range(2):
            ref = _direct(c.u_exponents, c.u_coefficients[:, j], X[tag])
            sc = _scale(c.u_exponents, c.u_coefficients[:, j], X[tag])
            assert np.all(np.abs(got[:, j] - ref) <= 1e-12 * sc), tag
        ref = _direct(c.v_exponents, c.v_coefficients[:, 0], X[tag])
        sc = _scale(c.v_exponents, c.v_coefficients[:, 0], X[tag])
        assert np.all(np.abs(got[:, 2] - ref) <= 1e-12 * sc), tag
        if c.n_states:
            nm = c.n_meas
            ed = X[tag][:, nm:] @ c.F.T + X[tag][:, :nm] @ c.G.T
            np.testing.assert_allclose(got[:, 3:], ed, rtol=1e-13, atol=1e-15)


@needs_cc
def test_prefix_is_used(tmp_path):
    ctrl = _random_ctrl(n=3, order=2)
    out = export_c(ctrl, tmp_path, prefix="arm_ctl")
    h = out["header"].read_text()
    assert "void arm_ctl_u(const double *x, double *u);" in h
    assert "double arm_ctl_V(const double *x);" in h
    assert "void arm_ctl_eta_dot(const double *x, double *eta_dot);" in h
    assert "*/ with" not in out["source"].read_text().split("*/", 1)[0]
