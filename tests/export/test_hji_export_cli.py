"""``flexhinf hji SPEC --export-c DIR``: state order as in the spec, controls in the order of
``controls``.

Reference: the LQR gain of the linear part from SciPy's ``solve_continuous_are`` (u1 =
-R^-1 B' P x with Q = H'H, R = I: the degree-1 part of the HJB solution, gamma = inf), and
the series' own PolyMap evaluation (1e-12 relative) at random points.
"""

import shutil
import subprocess

import numpy as np
import pytest
import scipy.linalg as sla

from flexhinf.cli import main
from flexhinf.hji import load_spec, solve_hji

SPEC = '''states = ["x1", "x2"]
controls = ["b", "a"]
f = ["x2 + a", "-x1 + x1**2 + 2*b + x2**3"]
h = ["x1", "x2"]
'''

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")


def test_hji_export_c_orders(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    out = tmp_path / "code"
    assert main(["hji", str(spec), "--order", "3", "--export-c", str(out)]) == 0
    exe = tmp_path / "drv"
    subprocess.run(["gcc", "-std=c99", "-O1", "-o", str(exe), str(out / "flexhinf.c"),
                    str(out / "flexhinf_driver.c")], check=True, timeout=300)
    X = np.random.default_rng(0).uniform(-0.5, 0.5, (12, 2))
    txt = "\n".join(" ".join(repr(float(v)) for v in x) for x in X) + "\n"
    r = subprocess.run([str(exe)], input=txt, capture_output=True, text=True, check=True)
    got = np.array([[float(v) for v in ln.split()] for ln in r.stdout.splitlines()])
    res = solve_hji(load_spec(spec), gamma=float("inf"), order=3)
    np.testing.assert_allclose(got[:, :2], res.control_map().batch(X), rtol=1e-12)
    np.testing.assert_allclose(got[:, 2], res.value_map().batch(X)[:, 0], rtol=1e-12)
    # linear part vs SciPy's LQR, controls in the spec's order [b, a]
    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    B = np.array([[0.0, 1.0], [2.0, 0.0]])  # columns: b, a
    P = sla.solve_continuous_are(A, B, np.eye(2), np.eye(2))
    K = -B.T @ P
    x = np.array([1e-6, -2e-6])
    r = subprocess.run([str(exe)], input=f"{float(x[0])!r} {float(x[1])!r}\n", capture_output=True,
                       text=True, check=True)
    u = np.array([float(v) for v in r.stdout.split()[:2]])
    np.testing.assert_allclose(u, K @ x, rtol=1e-5)
    h = (out / "flexhinf.h").read_text()
    assert "0: x1, 1: x2" in h and "Controls u (2): b, a." in h


def test_hji_export_m_and_py(tmp_path):
    """--export-m / --export-py / --prefix of the state-feedback path: the generated Python
    against the series' own evaluation; the MATLAB files are those of export_matlab (run in
    Octave by tests/export/test_codegen.py)."""
    import importlib.util

    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    out = tmp_path / "code"
    assert main(["hji", str(spec), "--order", "3", "--export-m", str(out), "--export-py",
                 str(out), "--prefix", "sf"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["sf.py", "sf_V.m", "sf_u.m"]
    mspec = importlib.util.spec_from_file_location("sf_generated", out / "sf.py")
    mod = importlib.util.module_from_spec(mspec)
    mspec.loader.exec_module(mod)
    X = np.random.default_rng(3).uniform(-0.5, 0.5, (10, 2))
    res = solve_hji(load_spec(spec), gamma=float("inf"), order=3)
    np.testing.assert_allclose([mod.u(list(x)) for x in X], res.control_map().batch(X),
                               rtol=1e-12)
    np.testing.assert_allclose([mod.V(list(x)) for x in X], res.value_map().batch(X)[:, 0],
                               rtol=1e-12)
