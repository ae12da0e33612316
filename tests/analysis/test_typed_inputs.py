"""Runtime checks that go with the typed signatures of flexhinf.analysis."""

import numpy as np
import pytest

from flexhinf.exceptions import ArgumentError, SolverError


def test_step_response_figure_rejects_an_unknown_unit():
    from flexhinf.analysis.domains import step_response_figure

    with pytest.raises(ArgumentError, match="'deg'") as e:
        step_response_figure([], [], title="t", unit="deg")  # type: ignore[arg-type]
    assert "'rad'" in str(e.value) and "'m'" in str(e.value)


def test_an_unsolved_sdp_variable_is_a_solver_error_not_an_attribute_error():
    cp = pytest.importorskip("cvxpy")
    from flexhinf.analysis.sos import _solved

    with pytest.raises(SolverError, match="without a value"):
        _solved(cp.Variable(2, name="lam"))
    v = cp.Variable(2)
    v.value = np.array([1.0, 2.0])
    np.testing.assert_array_equal(_solved(v), [1.0, 2.0])

