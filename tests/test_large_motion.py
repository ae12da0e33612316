"""Verdicts of the large-motion (.stiffened) claims: a largest stable step ended by the
model's validity limit (or the scan limit) is a lower bound of the stability boundary,
one ended by an instability is the boundary (interval reasoning, no simulation)."""

import math

import pytest

from flexhinf.experiments import steps
from flexhinf.experiments.maxstep import Bound, at_least, below, close, less, ratio_in


def B(v: float, lim: str, failure: str = "") -> Bound:
    return Bound({"max_stable": v, "limited_by": lim, "failure_status": failure,
                  "peak_deflection_stable_rel": 0.05})


def test_thresholds_read_validity_limits_as_lower_bounds():
    assert at_least(B(7.0, "outside_validity"), 2 * math.pi) is True   # stable up to 7
    assert at_least(B(0.6, "outside_validity"), 2 * math.pi) is None   # boundary unknown
    assert at_least(B(0.6, "instability"), 2 * math.pi) is False       # unstable at 0.6+
    assert at_least(B(7.0, "scan_limit"), 2 * math.pi) is True
    assert at_least(B(math.nan, "none_stable", "outside_validity"), 1.0) is None
    assert at_least(B(math.nan, "none_stable", "diverged"), 1.0) is False
    assert below(B(3.0, "instability"), 2 * math.pi) is True
    assert below(B(0.6, "outside_validity"), 2 * math.pi) is None


def test_comparisons_of_bounds():
    res = 0.01
    assert less(B(1.0, "instability"), B(2.0, "outside_validity"), res) is True
    assert less(B(2.0, "outside_validity"), B(1.0, "instability"), res) is False
    assert less(B(0.6, "outside_validity"), B(0.6, "outside_validity"), res) is None
    assert less(B(1.0, "instability"), B(1.0, "instability"), res) is False
    assert close(B(3.0, "instability"), B(3.2, "instability"), rel=0.1, res=res) is True
    assert close(B(5.0, "outside_validity"), B(3.0, "instability"), rel=0.1, res=res) is False
    assert close(B(0.6, "outside_validity"), B(0.6, "outside_validity"), rel=0.1,
                 res=res) is None
    assert ratio_in(B(2.0, "instability"), B(1.0, "instability"), 1.5, 2.5) is True
    assert ratio_in(B(3.0, "outside_validity"), B(1.0, "instability"), 1.5, 2.5) is False
    assert ratio_in(B(2.0, "outside_validity"), B(1.0, "instability"), 1.5, 2.5) is None
    assert ratio_in(B(2.0, "instability"), B(1.0, "outside_validity"), 1.5, 2.5) is None
    assert "then outside the model's validity" in B(0.6, "outside_validity").text()
    assert B(0.6, "outside_validity").text().startswith(">= 0.600")


def test_config_model_kinds_are_checked():
    assert steps.config(plant_kind="stiffened")["plant_kind"] == "stiffened"
    with pytest.raises(KeyError, match="plant_kind"):
        steps.config(plant_kind="stiffend")
    assert steps.deflection_bound(steps.config()) is None
    assert steps.deflection_bound(steps.config(deflection_bound=0.1)) == 0.1
