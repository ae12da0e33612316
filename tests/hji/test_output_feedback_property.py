"""Property test: both equations of the observer-based controller are solved exactly through
degree order + 1, so the lowest non-zero residual degree is order + 2 (the convention of
docs/hji.md 2.4: u*, G (y - y_hat) to degree k, V and Q to degree k + 1), and the
output-injection identity Q_x G = 2 gamma^2 h2' holds to round-off."""

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from flexhinf.exceptions import FlexhinfError
from flexhinf.hji.measurement import measurement_from_sympy
from flexhinf.hji.output_feedback import design_observer_controller
from flexhinf.hji.spec import from_sympy

sp = pytest.importorskip("sympy")
x1, x2, u, w, v = sp.symbols("x1 x2 u w v", real=True)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), order=st.integers(1, 4))
def test_residual_orders_two_state(seed, order):
    rng = np.random.default_rng(seed)
    c = np.round(rng.normal(size=12), 3)
    f = [c[0] * x1 + x2 + c[1] * x1**2 + c[2] * x1 * x2 + (1 + c[3] * x2) * w,
         c[4] * x1 + c[5] * x2 + c[6] * x2**2 * x1 + u + c[7] * x1 * u]
    prob = from_sympy([x1, x2], [u], [w, v], f, [x1, x2])
    meas = measurement_from_sympy([x1, x2], [w, v], [x1 + c[8] * x2**2 + c[9] * x1 * x2],
                                  [[0, 1]])
    gamma = 20.0
    try:
        oc = design_observer_controller(prob, meas, gamma=gamma, order=order)
    except FlexhinfError:  # an infeasible random draw (none in seeds 0..14 at gamma 20)
        return
    d = oc.to_dict()
    for key in ("state_feedback_residual", "filter_residual"):
        rel = np.array(d[key]["relative"])
        assert np.all(rel[:-1] < 1e-9), (key, rel)
        assert d[key]["lowest_degree"] == order + 2  # generic draws: nothing vanishes
    assert d["injection_identity_residual"] < 1e-9
    assert oc.status == "ok"


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), order=st.integers(1, 4))
# a draw CI-style runs found: P_Q close to singular, gain coefficients up to 1e9; the identity
# residual must be measured against the cancelling terms (flexhinf.hji.filter_hj.injection_gain)
@example(seed=3, order=3)
def test_residual_orders_two_state_nonaffine(seed, order):
    """The general (Isidori-Kang) filter equation: random two-state plants with terms of
    degree 2 and 3 in u and w; same law (lowest non-zero degree order + 2)."""
    rng = np.random.default_rng(seed)
    c = np.round(rng.normal(size=12), 3)
    f = [c[0] * x1 + x2 + c[1] * x1**2 + (1 + c[2] * x2) * w + c[3] * w**2 + c[4] * x1 * w**3,
         c[5] * x1 + c[6] * x2 + u + c[7] * u**2 + c[8] * x2 * u * w]
    prob = from_sympy([x1, x2], [u], [w, v], f, [x1, x2])
    meas = measurement_from_sympy([x1, x2], [w, v], [x1 + c[9] * x2**2 + c[10] * x1 * x2],
                                  [[0, 1]])
    try:
        oc = design_observer_controller(prob, meas, gamma=20.0, order=order)
    except FlexhinfError:  # an infeasible random draw
        return
    assert oc.filter.form == "general"
    d = oc.to_dict()
    for key in ("state_feedback_residual", "filter_residual"):
        rel = np.array(d[key]["relative"])
        assert np.all(rel[:-1] < 1e-9), (key, rel)
        assert d[key]["lowest_degree"] == order + 2
    assert d["injection_identity_residual"] < 1e-9
    assert oc.status == "ok"


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), order=st.integers(1, 4))
def test_general_form_reduces_to_the_affine_form(seed, order):
    """An affine plant through filter_form="general" gives the affine result to rounding."""
    rng = np.random.default_rng(seed)
    c = np.round(rng.normal(size=12), 3)
    f = [c[0] * x1 + x2 + c[1] * x1**2 + c[2] * x1 * x2 + (1 + c[3] * x2) * w,
         c[4] * x1 + c[5] * x2 + c[6] * x2**2 * x1 + u + c[7] * x1 * u]
    prob = from_sympy([x1, x2], [u], [w, v], f, [x1, x2])
    meas = measurement_from_sympy([x1, x2], [w, v], [x1 + c[8] * x2**2 + c[9] * x1 * x2],
                                  [[0, 1]])
    try:
        a = design_observer_controller(prob, meas, gamma=20.0, order=order)
    except FlexhinfError:
        return
    b = design_observer_controller(prob, meas, gamma=20.0, order=order, filter_form="general")
    assert (a.filter.form, b.filter.form) == ("affine", "general")
    for s_a, s_b in ((a.filter.value, b.filter.value), (a.gain, b.gain), (a.drift, b.drift)):
        ref = max(float(np.max(s_a.norms())), 1.0)
        assert float(np.max((s_a - s_b).norms())) <= 1e-10 * ref
