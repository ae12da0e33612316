"""flexhinf.export: design -> controller file -> simulation / code, and bad input.

Reference values: the regulators' own polynomial (``Regulator.control``, evaluated by
flexhinf.series, independent of the file layer and the code generator); the simulator's
recorded torque at recorded samples (u(t) = p([s(t), eta(t)]) by construction of the loop).
"""

import json
import os
import shutil
import subprocess
import warnings

import numpy as np
import pytest

from flexhinf.exceptions import (
    ArgumentError,
    ControllerFileError,
    ModelMismatchError,
    SeriesValidityWarning,
)
from flexhinf.export import export_c, export_python, load_controller, save_controller
from flexhinf.export.design import design_controller
from flexhinf.export.run import step_response
from flexhinf.params import ArmParameters


@pytest.fixture(scope="module")
def ch7():
    return design_controller(ArmParameters(), kind="hji", order=3)


@pytest.fixture(scope="module")
def ch5_linear():
    return design_controller(ArmParameters(), kind="linear", modes=1)


@pytest.mark.parametrize("suffix", [".json", ".npz", ".mat"])
def test_roundtrip(tmp_path, ch7, suffix):
    c = ch7.controller
    p = save_controller(c, tmp_path / f"ctrl{suffix}")
    d = load_controller(p)
    for k in ("u_exponents", "u_coefficients", "v_exponents", "v_coefficients", "F", "G",
              "measurement_matrix"):
        np.testing.assert_array_equal(getattr(d, k), getattr(c, k), err_msg=k)
    assert d.input_names == c.input_names and d.model_hash == c.model_hash
    assert d.gamma == c.gamma and d.kind == "hji" and d.order == 3
    assert d.residuals["hji_residual"]["expected_lowest_degree"] == 5


def test_mat_controller_file_read_by_scipy_and_bad_mat_files(tmp_path, ch7):
    """The .mat controller file (flexhinf.matv5's writer) as scipy.io.loadmat reads it (an
    independent reader: the same arrays and meta text), and malformed .mat files:
    truncated, a struct where an array belongs, a numeric meta."""
    import scipy.io

    c = ch7.controller
    p = save_controller(c, tmp_path / "c.mat")
    ref = scipy.io.loadmat(p)
    np.testing.assert_array_equal(ref["F"], c.F)
    np.testing.assert_array_equal(ref["u_coefficients"], c.u_coefficients)
    assert json.loads(str(ref["meta"][0]))["model_hash"] == c.model_hash
    raw = p.read_bytes()
    (tmp_path / "t.mat").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ControllerFileError, match=r"not a readable \.mat controller file "
                                                  r"\(MatFileError: .*truncated"):
        load_controller(tmp_path / "t.mat")
    arrays = {k: v for k, v in ref.items() if not k.startswith("__")}
    scipy.io.savemat(tmp_path / "s.mat", {**arrays, "F": {"a": 1.0}})
    with pytest.raises(ControllerFileError, match="'F' must be numeric, got struct"):
        load_controller(tmp_path / "s.mat")
    scipy.io.savemat(tmp_path / "m.mat", {**arrays, "meta": np.ones((1, 2))})
    with pytest.raises(ControllerFileError, match="'meta' must be text"):
        load_controller(tmp_path / "m.mat")


def test_file_mode_honours_umask(tmp_path, ch5_linear):
    old = os.umask(0o022)
    try:
        p = save_controller(ch5_linear.controller, tmp_path / "c.npz")
    finally:
        os.umask(old)
    assert (p.stat().st_mode & 0o777) == 0o644


def test_design_model_stated_and_defaults(ch7, ch5_linear):
    assert "without Coulomb friction" in ch7.design_model and "plant = modes 1..3" in \
        ch7.design_model
    assert ch7.controller.settings["weight"] == 5.0 and ch7.plant_modes == 3
    assert ch5_linear.formulation == "ch5" and ch5_linear.controller.gamma == 10.0
    assert ch7.controller.input_names[-1] == "eta"


def test_controller_polynomial_is_the_regulators(ch7):
    # reference: ch7_regulator's own control law evaluated by flexhinf.series
    from flexhinf.hji.regulators import ch7_regulator
    from flexhinf.models.arm import ArmModel

    reg = ch7_regulator(ArmModel.from_params(ArmParameters(), friction=False), order=3,
                        i=4, weight=5.0, eta_weight=5.0, friction=False)
    Z = np.random.default_rng(0).uniform(-0.3, 0.3, (10, ch7.controller.n_inputs))
    np.testing.assert_allclose(ch7.controller.u(Z)[:, 0], reg.u_batch(Z), rtol=1e-12)


def test_coulomb_sigmoid_refused_without_force():
    with pytest.raises(ArgumentError, match="pi/kappa = 0.209"):
        design_controller(ArmParameters(), kind="linear", modes=1, design_friction=True)
    with pytest.warns(SeriesValidityWarning, match="Taylor series"):
        r = design_controller(ArmParameters(), kind="linear", modes=1, design_friction=True,
                              force=True)
    assert r.controller.design_friction and r.warnings


def test_regulator_default_friction_warns():
    from flexhinf.hji.regulators import ch5_regulator

    with pytest.warns(SeriesValidityWarning, match="friction=False"):
        ch5_regulator(order=1, gamma=10)  # default arm: friction on
    with warnings.catch_warnings():
        warnings.simplefilter("error", SeriesValidityWarning)
        ch5_regulator(order=1, gamma=10, friction=True)  # deliberate: no warning
        ch5_regulator(order=1, gamma=10, friction=False)


@pytest.mark.parametrize("kw, match", [
    (dict(kind="hji", order=0), "order >= 1"),
    (dict(kind="linear", order=3), "has order 1"),
    (dict(kind="thm63", modes=1), ">= 2 modes"),
    (dict(kind="hji", plant_modes=6), "plant_modes: must be in 1..5"),
    (dict(kind="pid"), "kind"),
])
def test_design_bad_input(kw, match):
    with pytest.raises(ArgumentError, match=match):
        design_controller(ArmParameters(), **kw)


def test_hash_mismatch_refused_then_allowed(ch5_linear):
    other = ArmParameters().with_(payload_mass=0.2)
    with pytest.raises(ModelMismatchError, match="arm.payload_mass: controller 0.045"):
        step_response(ch5_linear.controller, other, amplitude=1.0, t_final=1.0, modes=1)
    r = step_response(ch5_linear.controller, other, amplitude=1.0, t_final=1.0, modes=1,
                      allow_other_model=True)
    assert r.model_differences


def test_simulated_torque_matches_exported_code(tmp_path, ch7):
    # the loop's recorded torque u(t) = p([s(t), eta(t)]) (by construction of the
    # simulator), re-evaluated by the generated Python and C code at the recorded samples
    c = ch7.controller
    run = step_response(c, ArmParameters(), amplitude=0.5, t_final=2.0)
    r = run.result
    Z = np.column_stack([r.measurement, r.eta])[::20]
    U = r.u[::20]
    ns: dict = {}
    p = export_python(c, tmp_path, prefix="arm")["python"]
    exec(compile(p.read_text(), str(p), "exec"), ns)  # noqa: S102 - generated here
    got = np.array([ns["u"](list(z))[0] for z in Z])
    np.testing.assert_allclose(got, U, rtol=1e-9, atol=1e-9)
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("no C compiler")
    out = export_c(c, tmp_path / "c", prefix="arm")
    exe = tmp_path / "drv"
    subprocess.run([gcc, "-std=c99", "-O1", "-o", str(exe), str(out["source"]),
                    str(out["driver"])], check=True, timeout=300)
    txt = "\n".join(" ".join(repr(float(v)) for v in z) for z in Z) + "\n"
    res = subprocess.run([str(exe)], input=txt, capture_output=True, text=True, check=True)
    vals = np.array([[float(v) for v in ln.split()] for ln in res.stdout.splitlines()])
    # C vs the regulator polynomial: 1e-12 relative
    np.testing.assert_allclose(vals[:, 0], c.u(Z)[:, 0], rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(vals[:, 1], c.V(Z), rtol=1e-12)


def test_controller_file_bad_input(tmp_path, ch5_linear):
    p = save_controller(ch5_linear.controller, tmp_path / "c.json")
    doc = json.loads(p.read_text())
    # a state ordering that does not fit
    bad = dict(doc, input_names=doc["input_names"][:-1])
    (tmp_path / "b1.json").write_text(json.dumps(bad))
    with pytest.raises(ControllerFileError, match="state ordering has 4 names"):
        load_controller(tmp_path / "b1.json")
    # unknown keys are refused (data only)
    (tmp_path / "b2.json").write_text(json.dumps(dict(doc, __class__="os.system")))
    with pytest.raises(ControllerFileError, match="unknown keys"):
        load_controller(tmp_path / "b2.json")
    # coefficient block of the wrong size
    bad = dict(doc, u_coefficients=doc["u_coefficients"][:-1])
    bad["shapes"] = dict(doc["shapes"], u_coefficients=[len(doc["u_coefficients"]) - 1, 1])
    (tmp_path / "b3.json").write_text(json.dumps(bad))
    with pytest.raises(ControllerFileError, match="u_coefficients: expected shape"):
        load_controller(tmp_path / "b3.json")
    # edited parameters no longer match the stored hash
    bad = json.loads(p.read_text())
    bad["model_params"]["arm"]["payload_mass"] = 1.0
    (tmp_path / "b4.json").write_text(json.dumps(bad))
    with pytest.raises(ControllerFileError, match="model_hash"):
        step_response(load_controller(tmp_path / "b4.json"), ArmParameters(), amplitude=1.0,
                      t_final=0.5, modes=1)
    (tmp_path / "b5.txt").write_text("{}")
    with pytest.raises(ControllerFileError, match="ending in one of"):
        load_controller(tmp_path / "b5.txt")
    (tmp_path / "b6.npz").write_bytes(b"not a zip")
    with pytest.raises(ControllerFileError, match="not a readable .npz"):
        load_controller(tmp_path / "b6.npz")


def test_npz_with_object_array_refused(tmp_path):
    np.savez(tmp_path / "o.npz", meta=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ControllerFileError):
        load_controller(tmp_path / "o.npz")


def test_plant_modes_auto_takes_the_first_feasible_plant():
    # reference: the explicit designs -- one plant mode is infeasible for the Ch. 7 problem
    # (gamma_opt > 1/gamma_v), two are feasible
    from flexhinf.exceptions import InfeasibleGammaError

    with pytest.raises(InfeasibleGammaError):
        design_controller(ArmParameters(), kind="linear", plant_modes=1)
    design_controller(ArmParameters(), kind="linear", plant_modes=2)
    d = design_controller(ArmParameters(), kind="linear", plant_modes="auto")
    assert d.plant_modes == 2 and "infeasible" in d.warnings[0]
