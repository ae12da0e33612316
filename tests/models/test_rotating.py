"""Rotating-beam frequencies and the spin-up manoeuvre against published results."""

import functools

import numpy as np
import pytest

from flexhinf.exceptions import ArgumentError, NonFiniteError
from flexhinf.models import ArmModel, stiffened_arm
from flexhinf.models.rotating import (
    prescribed_hub_response,
    spin_frequencies,
    spinup_motion,
    spinup_profile,
)
from flexhinf.params import ArmParameters, DampingSpec

# Uniform cantilever, zero hub radius, no tip mass: out-of-plane (flapwise) bending
# frequencies omega sqrt(rho L^4 / EI) at lambda = Omega sqrt(rho L^4 / EI) =
# 0, 1, 2, 4, 10.  Wright, Smith, Thompson & Worley, "Vibration modes of centrifugally
# stiffened beams", J. Appl. Mech. 49 (1982), as quoted in issue 10 (the papers were not
# available here; the same values appear in Hodges & Rutkowski, AIAA J. 19 (1981)).
LAMBDA = (0.0, 1.0, 2.0, 4.0, 10.0)
WRIGHT_MODE1 = (3.5160, 3.6816, 4.1373, 5.5850, 11.2023)
WRIGHT_MODE2 = (22.0345, 22.1810, 22.6149, 24.2733, 33.6404)


@functools.cache
def _unit_beam(modes):
    # rho = L = EI = 1: frequencies and spin rate are already in the table's scaling
    p = ArmParameters(length=1.0, mass_per_length=1.0, link_mass=1.0, link_inertia=1.0 / 3.0,
                      flexural_rigidity=1.0, payload_mass=0.0, payload_inertia=0.0)
    return stiffened_arm(p, modes=modes)


@pytest.mark.parametrize("k", range(5))
def test_out_of_plane_matches_wright_table(k):
    f = spin_frequencies(_unit_beam(12), LAMBDA[k], plane="out").frequencies
    assert f[0] == pytest.approx(WRIGHT_MODE1[k], rel=1e-4)
    assert f[1] == pytest.approx(WRIGHT_MODE2[k], rel=1e-4)


def test_in_plane_is_out_of_plane_minus_spin_squared():
    # Derived (docs/models.md): with J_L = 0, M3 = rho L0 G + M_L phi phi', so the
    # in-plane operator K - W^2 N = (K + W^2 S) - W^2 M3: omega_in^2 = omega_out^2 - W^2
    # for every mode; with the table: sqrt(5.5850^2 - 16) = 3.8978 at lambda = 4.
    arm = _unit_beam(12)
    for lam, w1 in zip(LAMBDA, WRIGHT_MODE1):
        fi = spin_frequencies(arm, lam).frequencies
        fo = spin_frequencies(arm, lam, plane="out").frequencies
        np.testing.assert_allclose(fi**2, fo**2 - lam**2, rtol=1e-10, atol=1e-9)
        assert fi[0] == pytest.approx(np.sqrt(w1**2 - lam**2), rel=1e-4)
    # with a tip mass (and J_L = 0) the relation still holds exactly
    p = ArmParameters(payload_mass=0.3, payload_inertia=0.0)
    a = stiffened_arm(p, modes=6)
    fi, fo = spin_frequencies(a, 5.0).frequencies, spin_frequencies(a, 5.0, plane="out").frequencies
    np.testing.assert_allclose(fi**2, fo**2 - 25.0, rtol=1e-10)


def test_error_decreases_with_modes():
    # convergence in the number of assumed (clamped-free) modes at lambda = 10
    errs = []
    for m in (2, 4, 6, 10):
        f = spin_frequencies(_unit_beam(m), 10.0, plane="out").frequencies
        errs.append(abs(f[0] - WRIGHT_MODE1[4]) / WRIGHT_MODE1[4])
    assert all(b < a for a, b in zip(errs, errs[1:]))
    assert errs[0] > 1e-3 and errs[-1] < 1e-4


def test_thesis_model_softens_and_diverges():
    # thesis model with the link's centrifugal term but no stiffening ("conventional"):
    # K - W^2 M3 for M_L = 0, so omega_in^2 = omega_0^2 - W^2: first mode divergent for
    # lambda > 3.5160 (the clamped-free beta_1^2)
    p = _unit_beam(4).params.with_(kind="thesis")
    a = ArmModel.from_params(p, link_centrifugal=True)
    r = spin_frequencies(a, 3.0)
    assert r.status == "stable" and r.stiffening is False
    assert r.frequencies[0] == pytest.approx(np.sqrt(3.5160**2 - 9.0), rel=1e-4)
    r = spin_frequencies(a, 4.0)
    assert r.status == "divergent" and r.frequencies[0] < 0
    assert r.residual < 1e-10


def test_spin_frequency_bad_input():
    a = _unit_beam(2)
    with pytest.raises(ArgumentError, match="omega: must be >= 0"):
        spin_frequencies(a, -1.0)
    with pytest.raises(NonFiniteError, match="omega"):
        spin_frequencies(a, float("inf"))
    with pytest.raises(ArgumentError, match="plane"):
        spin_frequencies(a, 1.0, plane="up")


# ----------------------------------------------------------------------------- spin-up
# Spin-up of a cantilever (Kane, Ryan & Banerjee, J. Guidance 10(2), 1987): L = 10 m,
# rho A = 1.2 kg/m, EI = 14000 N m^2, Ts = 15 s, no tip mass.  Parameters and the profile
# theta(t) as used by the AeroBeams.jl example test/examples/spinupRobotArm.jl
# (luizpancini/AeroBeams.jl, Os = 6 rad/s); the first clamped frequency is
# 3.516 sqrt(EI / (rho A L^4)) = 3.80 rad/s, so a model with centrifugal softening and no
# stiffening diverges once Os exceeds it.
def _krb_beam():
    return ArmParameters(length=10.0, mass_per_length=1.2, link_mass=12.0,
                         link_inertia=1.2 * 10.0**3 / 3.0, flexural_rigidity=14000.0,
                         payload_mass=0.0, payload_inertia=0.0, hub_inertia=0.0,
                         damping=DampingSpec(coefficient=0.0))


def test_spinup_profile():
    # theta' rises from 0 to Os with zero acceleration at both ends; theta continuous
    th, thd, thdd = spinup_profile([0.0, 7.5, 15.0 - 1e-12, 15.0, 20.0], 4.0, 15.0)
    np.testing.assert_allclose(thd, [0.0, 2.0, 4.0, 4.0, 4.0], atol=1e-9)
    np.testing.assert_allclose(thdd[[0, 2, 3]], 0.0, atol=1e-9)
    assert th[2] == pytest.approx(th[3], abs=1e-9) and th[3] == pytest.approx(30.0)
    hub = spinup_motion(4.0, 15.0)
    for t in (3.0, 16.0):
        np.testing.assert_allclose(hub(t), [x[()] for x in spinup_profile(t, 4.0, 15.0)],
                                   rtol=1e-14)


@pytest.mark.slow
def test_spinup_bounded_and_converged_vs_conventional_divergent():
    p = _krb_beam()
    te = np.linspace(0.0, 25.0, 251)
    peaks = {}
    for m in (2, 3, 5):
        a = ArmModel.from_params(p, modes=m, kind="stiffened", friction=False)
        r = prescribed_hub_response(a, spinup_motion(6.0, 15.0), te, rtol=1e-9, atol=1e-11)
        assert r.status == "completed"
        peaks[m] = np.abs(r.tip_deflection).max()
        # after the spin-up the deflection stays small (no steady load at constant rate)
        assert np.abs(r.tip_deflection[te > 16.0]).max() < 0.02 * peaks[m]
    assert abs(peaks[3] - peaks[5]) < abs(peaks[2] - peaks[5])
    assert abs(peaks[3] - peaks[5]) < 2e-4 * peaks[5]
    assert 0.02 < peaks[5] / 10.0 < 0.1  # a few per cent of L: moderate deflection
    conv = ArmModel.from_params(p, modes=3, link_centrifugal=True, friction=False)
    r = prescribed_hub_response(conv, spinup_motion(6.0, 15.0), te, rtol=1e-9, atol=1e-11)
    assert np.abs(r.tip_deflection[-1]) > 1e3 * peaks[5]  # grows exponentially
    # below the first frequency (Os = 2 rad/s) the conventional model stays bounded
    r2 = prescribed_hub_response(conv, spinup_motion(2.0, 15.0), te, rtol=1e-9, atol=1e-11)
    assert np.abs(r2.tip_deflection).max() < 1.0


def test_quasi_static_spinup_matches_cantilever_formula():
    # Slow spin-up at a low rate: the link deflects quasi-statically under the inertial
    # load -rho x theta'' (triangular, q0 = rho L theta'' at the tip); the static tip
    # deflection of a cantilever under a triangular load growing to the tip is
    # 11 q0 L^4 / (120 EI) (Roark, Table 8.1 case 2e).  At Os = 0.05 rad/s stiffening is
    # negligible (lambda <= 0.05) and with Ts = 60 s the forcing is 1/70 of omega_1, so
    # the dynamic amplification is ~2e-4.
    p = _krb_beam()
    a = stiffened_arm(p, modes=4, friction=False)
    Os, Ts = 0.05, 60.0
    te = np.array([0.0, 29.0, 30.0])
    r = prescribed_hub_response(a, spinup_motion(Os, Ts), te, rtol=1e-10, atol=1e-14)
    thdd = Os / Ts * 2.0  # at t = Ts / 2
    ref = -11.0 * 1.2 * 10.0 * thdd * 10.0**4 / (120.0 * 14000.0)
    assert r.tip_deflection[-1] == pytest.approx(ref, rel=3e-3)


def test_prescribed_response_bad_input():
    a = stiffened_arm(modes=1)
    with pytest.raises(ArgumentError, match="t_eval"):
        prescribed_hub_response(a, spinup_motion(1.0, 1.0), [0.0, 0.0])
    with pytest.raises(ArgumentError, match="omega_s"):
        spinup_motion(-1.0, 1.0)
    # an unknown integrator is named with the allowed ones (it used to reach solve_ivp)
    with pytest.raises(ArgumentError, match=r"method: must be one of RK45, .*'Euler'"):
        prescribed_hub_response(a, spinup_motion(1.0, 1.0), [0.0, 1.0],
                                method="Euler")
