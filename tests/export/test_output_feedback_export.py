"""Output-feedback controllers as data (format 2) and as code (sampled init / step).

References (independent of the code under test):
* the controllers themselves come from the library's designs
  (:func:`flexhinf.linear.measured.measured_regulator`,
  :func:`flexhinf.hji.arm_output_feedback.arm_observer_controller`) and are simulated through
  the simulator's own forms (``LinearController``, ``sim.regulator.observer_controller``),
  as the reproduction's fb.* claims do: a file must give the same closed loop bit for bit;
* the exact ZOH discretisation ``expm`` of SciPy for the linear controller (RK4 is checked
  against it);
* the continuous closed loop (the compiled simulator, Dormand-Prince) for the sampled loop;
* generated C compiled with the system compiler, generated Python imported and generated
  MATLAB run in GNU Octave (one Octave process for the module), each against
  :class:`flexhinf.export.discrete.DiscreteController` on the same measured sequence.
"""

import importlib.util
import io
import json
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
import scipy.linalg

from flexhinf.exceptions import ControllerFileError, ControllerTypeError
from flexhinf.export import (
    export_c,
    export_matlab,
    export_python,
    load_controller,
    save_controller,
)
from flexhinf.export.data import FORMAT, FORMAT_V1, from_measured, from_observer
from flexhinf.export.discrete import DiscreteController, max_substep, substeps
from flexhinf.export.run import sim_controller
from flexhinf.models.arm import ArmModel
from flexhinf.params import ArmParameters

cc = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(cc is None, reason="no C compiler (cc / gcc) on PATH")

SENSORS = [{"name": "hub_angle", "noise": 1e-3}, {"name": "hub_velocity", "noise": 1e-2},
           {"name": "tip_position", "noise": 1e-3}]


@pytest.fixture(scope="module")
def designs():
    from flexhinf.hji.arm_output_feedback import arm_observer_controller
    from flexhinf.linear.measured import measured_regulator

    arm = ArmModel.from_params(ArmParameters(), modes=2, friction=False)
    reg = measured_regulator(arm, SENSORS, weight=1.0)
    obs = arm_observer_controller(arm, order=3, sensors=SENSORS, modes=2, weight=1.0,
                                  integral_weight=1.0)
    return {"linear": (reg, from_measured(reg)), "hji": (obs, from_observer(obs))}


def _same(a, b):
    for k in ("F", "G", "u_exponents", "u_coefficients", "eta_exponents", "eta_coefficients",
              "reference_gain"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.sensors == b.sensors and a.input_names == b.input_names
    assert a.kind == b.kind and a.gamma == b.gamma and a.model_hash == b.model_hash


@pytest.mark.parametrize("which", ["linear", "hji"])
@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_round_trip(designs, which, suffix, tmp_path):
    c = designs[which][1]
    f = save_controller(c, tmp_path / f"c{suffix}")
    _same(load_controller(f), c)
    if suffix == ".json":
        assert json.loads(f.read_text())["format"] == FORMAT


def test_static_controllers_stay_format_1(tmp_path):
    from tests.export.test_codegen import _random_ctrl

    f = save_controller(_random_ctrl(), tmp_path / "s.json")
    doc = json.loads(f.read_text())
    assert doc["format"] == FORMAT_V1 and "eta_exponents" not in doc


def test_newer_or_mixed_formats_refused(designs, tmp_path):
    c = designs["linear"][1]
    f = save_controller(c, tmp_path / "c.json")
    doc = json.loads(f.read_text())
    doc["format"] = "flexhinf-controller/3"
    g = tmp_path / "newer.json"
    g.write_text(json.dumps(doc))
    with pytest.raises(ControllerFileError, match="newer flexhinf"):
        load_controller(g)
    doc["format"] = FORMAT_V1  # format-1 tag with format-2 keys
    g.write_text(json.dumps(doc))
    with pytest.raises(ControllerFileError, match="unknown keys.*eta_coefficients"):
        load_controller(g)


def test_bad_sensor_tables_refused(designs, tmp_path):
    c = designs["linear"][1]
    doc = json.loads(save_controller(c, tmp_path / "c.json").read_text())
    doc["sensors"][0]["name"] = "hub_angel"
    g = tmp_path / "bad.json"
    g.write_text(json.dumps(doc))
    with pytest.raises(ControllerFileError, match="unknown sensor 'hub_angel'"):
        load_controller(g)
    doc["sensors"] = doc["sensors"][:2]
    g.write_text(json.dumps(doc))
    with pytest.raises(ControllerFileError, match="expected 3 sensor tables"):
        load_controller(g)


def test_npz_sizes_checked_before_loading(tmp_path):
    # an .npy header that declares 1e10 doubles (80 GB) over a few bytes of data
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        member = io.BytesIO()
        np.lib.format.write_array_header_1_0(member, {"descr": "<f8", "fortran_order": False,
                                                      "shape": (100000, 100000)})
        zf.writestr("F.npy", member.getvalue() + b"\0" * 64)
    f = tmp_path / "huge.npz"
    f.write_bytes(buf.getvalue())
    with pytest.raises(ControllerFileError, match="larger than a controller file may hold"):
        load_controller(f)


def test_constructors_check_their_input():
    with pytest.raises(ControllerTypeError, match="MeasuredRegulator"):
        from_measured(object())
    with pytest.raises(ControllerTypeError, match="ArmObserverDesign"):
        from_observer(object())


@pytest.mark.parametrize("which", ["linear", "hji"])
def test_file_gives_the_simulators_own_loop(designs, which, tmp_path):
    """The controller read back from a file closes the same loop as the design object
    through the simulator's own adapters (bit for bit)."""
    from flexhinf.models.sensors import sensor_set
    from flexhinf.sim import signals as S
    from flexhinf.sim.closed_loop import ClosedLoop, simulate
    from flexhinf.sim.controllers import LinearController, physical
    from flexhinf.sim.regulator import observer_controller

    obj, c = designs[which]
    c = load_controller(save_controller(c, tmp_path / "c.npz"))
    arm = ArmModel.from_params(ArmParameters(), modes=4, friction=False)
    Cs = sensor_set(SENSORS).linear(arm)[0]
    if which == "linear":
        ref = LinearController(obj.A, obj.B, obj.C, obj.D,
                               measurement=physical(arm.n, select=Cs, e_ref=obj.e_ref))
    else:
        ref = observer_controller(obj.simulator_controller, measurement=physical(
            arm.n, select=Cs, e_ref=c.reference_gain))
    runs = [simulate(ClosedLoop.build(arm, k, reference=S.step(0.2)), t_final=2.0,
                     dt_out=0.01) for k in (ref, sim_controller(c, arm))]
    assert runs[0].status == runs[1].status
    np.testing.assert_allclose(runs[1].tip_rad, runs[0].tip_rad, rtol=0, atol=1e-12)


def _measured_sequence(n_meas, N=300, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(N) * 1e-3
    Y = 0.2 * np.sin(np.outer(t, [3.0, 7.0, 11.0][:n_meas]) + 0.3) + 1e-3 * rng.standard_normal(
        (N, n_meas))
    R = np.where(t > 0.05, 0.5, 0.0)
    return Y, R


def _library(c, Y, R, dt):
    dc = DiscreteController(c)
    dc.init()
    return np.array([dc.step(Y[k], R[k], dt)[0] for k in range(len(R))])


@needs_cc
@pytest.mark.parametrize("which", ["linear", "hji"])
@pytest.mark.parametrize("dt", [1e-3, 4e-3])
def test_generated_c_and_python_match_the_library(designs, which, dt, tmp_path):
    c = designs[which][1]
    Y, R = _measured_sequence(c.n_meas)
    ref = _library(c, Y, R, dt)
    out = export_c(c, tmp_path / "c", prefix="ctl")
    exe = tmp_path / "step"
    r = subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                        "-o", str(exe), str(out["source"]), str(out["step_driver"])],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    text = f"{dt!r}\n" + "\n".join(" ".join(repr(float(v)) for v in (R[k], *Y[k]))
                                   for k in range(len(R)))
    p = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=120)
    uc = np.array([float(ln.split()[0]) for ln in p.stdout.splitlines() if ln.strip()])
    py = export_python(c, tmp_path / "py", prefix="ctl")["python"]
    spec = importlib.util.spec_from_file_location("ctl_generated", py)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    k = mod.Controller()
    up = np.array([k.step(list(Y[j]), float(R[j]), dt)[0] for j in range(len(R))])
    scale = np.max(np.abs(ref))
    assert scale > 1e-3  # the sequence drives the controller
    assert uc.shape == ref.shape
    np.testing.assert_allclose(uc, ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(up, ref, rtol=0, atol=1e-12 * scale)
    assert substeps(dt, max_substep(c)) >= 1


#: samples per Octave run (see octave_steps)
OCTAVE_SAMPLES = {("linear", 1e-3): 200, ("linear", 4e-3): 200, ("hji", 1e-3): 40,
                  ("hji", 4e-3): 20}


@pytest.fixture(scope="module")
def octave_steps(designs, tmp_path_factory):
    """Generated MATLAB init / step of both designs run in Octave (one process) at
    dt = 1 ms and 4 ms: {(which, dt): (u_octave, u_library, u_python)}.

    Octave interprets the order-3 observer's field (850 straight-line statements) at about
    10 ms per call (4 calls per RK4 substep): that design runs 40 samples at 1 ms and 20 at
    4 ms (3 substeps each), the linear one 200 at both (about 5 s of Octave in all); the
    reference steps to 0.5 a third of the way through each run."""
    from tests.export._octave import octave_executable, run_octave

    exe = octave_executable()
    d = tmp_path_factory.mktemp("octave_steps")
    cases, script = {}, ["format long;"]
    for which in ("linear", "hji"):
        c = designs[which][1]
        files = export_matlab(c, d, prefix=f"{which}_of")
        assert set(files) == {"u", "eta_dot", "init", "step"}
        py = export_python(c, d / "py", prefix=f"{which}_of")["python"]
        spec = importlib.util.spec_from_file_location(f"{which}_of_generated", py)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        Y0, _ = _measured_sequence(c.n_meas, N=200)
        for dt in (1e-3, 4e-3):
            N = OCTAVE_SAMPLES[(which, dt)]
            Y, R = Y0[:N], np.where(np.arange(N) >= N // 3, 0.5, 0.0)
            tag = f"{which}_{int(dt * 1e3)}"
            np.savetxt(d / f"{tag}_in.txt", np.c_[R, Y], fmt="%.17g")
            script += [f"D = load('-ascii', '{tag}_in.txt'); st = {which}_of_init();",
                       f"fid = fopen('{tag}_out.txt', 'w');",
                       "for k = 1:rows(D)",
                       f"  [u, st] = {which}_of_step(st, D(k, 2:end), D(k, 1), {dt!r});",
                       "  fprintf(fid, '%.17g\\n', u);", "end", "fclose(fid);"]
            k = mod.Controller()
            up = np.array([k.step(list(Y[j]), float(R[j]), dt)[0] for j in range(len(R))])
            cases[(which, dt)] = (tag, _library(c, Y, R, dt), up)
    # the step's own input checks (an error() with the prefix's identifier)
    script += ["st = linear_of_init();",
               "try; linear_of_step(st, [1 2], 0, 1e-3); catch e; disp(e.identifier); end",
               "try; linear_of_step(st, [1 2 3], 0, -1); catch e; disp(e.identifier); end"]
    out = run_octave(exe, d, "\n".join(script) + "\n")
    res = {key: (np.loadtxt(d / f"{tag}_out.txt"), ref, up)
           for key, (tag, ref, up) in cases.items()}
    return res, out


@pytest.mark.parametrize("which", ["linear", "hji"])
@pytest.mark.parametrize("dt", [1e-3, 4e-3])
def test_generated_matlab_step_in_octave(octave_steps, which, dt):
    """The generated MATLAB ``init`` / ``step`` (run in GNU Octave) agree with the library's
    sampled controller and with the generated Python to 1e-12 of the control's range."""
    res, _ = octave_steps
    uo, ref, up = res[(which, dt)]
    scale = np.max(np.abs(ref))
    assert scale > 1e-3 and uo.shape == ref.shape == (OCTAVE_SAMPLES[(which, dt)],)
    np.testing.assert_allclose(uo, ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(uo, up, rtol=0, atol=1e-12 * scale)


def test_generated_matlab_step_checks_its_input(octave_steps):
    _, out = octave_steps
    assert "linear_of_step:y" in out and "linear_of_step:dt" in out


def test_rk4_against_exact_zoh(designs):
    """Linear controller: the sampled RK4 state equals the exact ZOH discretisation
    (SciPy expm of [[A, B], [0, 0]] dt) to the accuracy RK4 gives at |lambda h| <= 0.5."""
    c = designs["linear"][1]
    dt = 2e-3
    Y, R = _measured_sequence(c.n_meas)
    A, B = np.array(c.F), np.array(c.G)
    ne, nm = B.shape
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((nm, ne + nm))]]) * dt)
    Ad, Bd = M[:ne, :ne], M[:ne, ne:]
    dc = DiscreteController(c)
    eta = np.zeros(ne)
    err = 0.0
    for k in range(len(R)):
        s = Y[k] - R[k] * c.reference_gain
        dc.step(Y[k], R[k], dt)
        eta = Ad @ eta + Bd @ s
        err = max(err, float(np.max(np.abs(dc.eta - eta)) / max(1.0, np.max(np.abs(eta)))))
    # RK4 local error (lambda h)^5 / 120 <= 2.6e-4 on the fastest (heavily damped) mode
    assert err < 1e-4


@pytest.mark.parametrize("which", ["linear", "hji"])
def test_sampled_loop_matches_continuous(designs, which):
    """The sampled controller (dt = 1 ms, u held) on the arm (integrated here by RK4 with
    0.25 ms steps) against the compiled continuous loop, 0.2 rad step, 3 s, no friction."""
    from flexhinf.export.run import step_response

    c = designs[which][1]
    params = ArmParameters().with_(modes=2)
    cont = step_response(c, params, amplitude=0.2, t_final=3.0, friction=False, dt_out=1e-3)
    arm = ArmModel.from_params(params, friction=False)
    Cs = c.sensor_set().linear(arm)[0]
    dc = DiscreteController(c)
    dt, sub = 1e-3, 4
    h = dt / sub
    x = np.zeros(arm.n)
    tips = []
    for _ in range(3000):
        tips.append(float(arm.tip(x)))
        u = float(dc.step(Cs @ x, 0.2, dt)[0])
        for _ in range(sub):
            k1 = arm.rhs(x, u)
            k2 = arm.rhs(x + 0.5 * h * k1, u)
            k3 = arm.rhs(x + 0.5 * h * k2, u)
            k4 = arm.rhs(x + h * k3, u)
            x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    tc = cont.result.tip_rad[:3000]
    assert cont.result.status in ("settled", "not_settled")
    # the hold delays u by ~dt/2: the difference is O(dt) of the 0.2 rad step
    assert np.max(np.abs(np.array(tips) - tc)) < 0.01 * 0.2


def _tiny_output_ctrl(sensors):
    """A one-state output-feedback controller written by hand (u = -s - eta, eta' = s)."""
    from flexhinf.export import ControllerData

    n = len(sensors)
    return ControllerData(
        kind="linear-output", description="hand-written", input_names=tuple(
            [t["name"] for t in sensors] + ["xi"]), control_names=("u",), n_meas=n,
        n_states=1, F=np.zeros((1, 1)), G=np.ones((1, n)), u_exponents=np.eye(n + 1,
                                                                          dtype=np.int64),
        u_coefficients=-np.ones((n + 1, 1)), v_exponents=np.zeros((0, n + 1), np.int64),
        v_coefficients=np.zeros((0, 1)), gamma=2.0, order=1, measurement="sensors",
        measurement_matrix=np.zeros((0, 0)), design_modes=1, design_friction=False,
        sensors=tuple(sensors))


def test_tip_acceleration_cannot_be_simulated():
    from flexhinf.exceptions import SimulationSetupError

    c = _tiny_output_ctrl([{"name": "tip_acceleration", "noise": 1e-2}])
    arm = ArmModel.from_params(ArmParameters(), modes=1, friction=False)
    with pytest.raises(SimulationSetupError, match="tip_acceleration"):
        sim_controller(c, arm)


def test_noise_needs_an_output_feedback_controller():
    from flexhinf.exceptions import SimulationSetupError
    from flexhinf.export.run import step_response
    from tests.export.test_codegen import _random_ctrl

    with pytest.raises(SimulationSetupError, match="reads no sensors"):
        step_response(_random_ctrl(), ArmParameters(), amplitude=1.0, noise_seed=0)


def test_discrete_step_checks_its_input():
    from flexhinf.exceptions import ArgumentError, ShapeError

    dc = DiscreteController(_tiny_output_ctrl([{"name": "hub_angle", "noise": 1e-3}]))
    with pytest.raises(ShapeError, match="expected 1 sensor readings"):
        dc.step([0.0, 1.0], 0.0, 1e-3)
    with pytest.raises(ArgumentError, match="dt: the sample period"):
        dc.step([0.0], 0.0, 0.0)
    # u_0 = -(y - r) - 0 (eta = 0), then eta_1 = dt (y - r) exactly (RK4 of a constant)
    assert dc.step([0.25], 1.0, 0.5)[0] == pytest.approx(0.75, abs=1e-15)
    assert dc.eta[0] == pytest.approx(0.5 * -0.75, abs=1e-15)
