"""The ``[measurement]`` table, ``flexhinf hji --measure`` and the controller file."""

import json
from pathlib import Path

import numpy as np
import pytest

from flexhinf.cli import main
from flexhinf.exceptions import SpecError
from flexhinf.hji.output_feedback import design_observer_controller
from flexhinf.hji.spec import load_spec, read_measurement

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "scalar_measured.toml"
BASE = ('states = ["x"]\ncontrols = ["u"]\ndisturbances = ["w", "v"]\n'
        'f = ["x + x**2/2 + (1 + x/2)*w + u"]\nh = ["x"]\n')


def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_example_measurement_table():
    prob = load_spec(EXAMPLE)  # the state-feedback problem ignores the table
    meas = read_measurement(EXAMPLE, states=prob.state_names,
                            disturbances=prob.disturbance_names)
    assert meas.names == ("y",) and meas.k21.tolist() == [[0.0, 1.0]]
    h2 = meas.h2(3)  # x + x^2/3, from the spec text
    assert np.allclose([np.ravel(h2.block(d))[0] for d in (1, 2)], [1.0, 1 / 3])


def test_cli_json_and_output_file(tmp_path, capsys):
    out = tmp_path / "oc.npz"
    assert main(["hji", str(EXAMPLE), "--gamma", "3", "--order", "4", "--measure",
                 "--format", "json", "--output", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "ok" and data["measurement"] == ["y"]
    assert data["filter_residual"]["lowest_degree"] == 6
    assert data["state_feedback_residual"]["lowest_degree"] == 6
    assert 0 < data["coupling"]["ratio"] < 1 and data["coupling"]["holds"]
    # the file holds exactly the arrays of the Python API
    prob = load_spec(EXAMPLE)
    meas = read_measurement(EXAMPLE, states=prob.state_names,
                            disturbances=prob.disturbance_names)
    Fe, Fc, He, Hc = design_observer_controller(prob, meas, gamma=3.0, order=4).polynomials()
    with np.load(out) as z:
        assert str(z["format"]) == "flexhinf-hji-observer-controller/1"
        assert np.array_equal(z["F_exponents"], Fe) and np.allclose(z["F_coefficients"], Fc)
        assert np.array_equal(z["H_exponents"], He) and np.allclose(z["H_coefficients"], Hc)
        assert list(z["measurement_names"]) == ["y"]


def test_cli_text_and_separate_measurement_file(tmp_path, capsys):
    spec = _write(tmp_path, BASE)
    meas = _write(tmp_path, '[measurement]\nh2 = ["x"]\nk21 = [[0, 1]]\n', "m.toml")
    assert main(["hji", str(spec), "--gamma", "3", "--order", "3", "--measure",
                 str(meas)]) == 0
    text = capsys.readouterr().out
    assert "status: ok" in text and "dxi_x/dt" in text


@pytest.mark.parametrize("table, match", [
    ('h2 = ["x"]\nk21 = [[0, 1, 0]]\n', "k21"),  # wrong number of disturbances
    ('h2 = ["x", "x**2"]\nk21 = [[0, 1]]\n', "k21"),  # rows != outputs
    ('h2 = ["x + w"]\nk21 = [[0, 1]]\n', "states only"),
    ('h2 = ["x"]\nk21 = [[0, "x"]]\n', "constant"),
    ('h2 = ["x"]\nk21 = [[0, 1]]\noutputs = ["a", "b"]\n', "outputs"),
    ('h2 = ["__import__(1)"]\nk21 = [[0, 1]]\n', "h2"),
    ('h2 = ["x"]\nk21 = [[0, 1]]\nnoise = 1\n', "unknown key"),
    ('k21 = [[0, 1]]\n', "missing required key 'h2'"),
])
def test_bad_measurement_tables(tmp_path, capsys, table, match):
    spec = _write(tmp_path, BASE + "\n[measurement]\n" + table)
    prob = load_spec(spec)
    with pytest.raises(SpecError, match=match):
        read_measurement(spec, states=prob.state_names, disturbances=prob.disturbance_names)
    assert main(["hji", str(spec), "--gamma", "3", "--order", "2", "--measure"]) == 2


def test_cli_errors(tmp_path, capsys):
    spec = _write(tmp_path, BASE)
    # no [measurement] table: input error
    assert main(["hji", str(spec), "--gamma", "3", "--order", "2", "--measure"]) == 2
    assert "no [measurement] table" in capsys.readouterr().err
    # gamma below the output-feedback optimum (1 + sqrt(3) for this linearisation, derived in
    # test_output_feedback.test_gamma_below_output_feedback_optimum): failure
    assert main(["hji", str(EXAMPLE), "--gamma", "2.5", "--order", "2", "--measure"]) == 1
    assert "gamma_opt = 2.73205" in capsys.readouterr().err
    # ... unless the series is asked for anyway
    assert main(["hji", str(EXAMPLE), "--gamma", "2.72", "--order", "2", "--measure",
                 "--allow-coupling-failure", "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "coupling_failed"
    # HJB (no gamma) makes no sense with a measurement
    assert main(["hji", str(EXAMPLE), "--order", "2", "--measure"]) == 2


def test_cli_undetectable_measurement(tmp_path, capsys):
    # x2 is unstable (x2' = x2 + w2 + u) and y = x1 + v does not see it: failure, exit 1
    spec = _write(tmp_path, 'states = ["x1", "x2"]\ncontrols = ["u"]\n'
                  'disturbances = ["w1", "w2", "v"]\nf = ["-x1 + w1", "x2 + w2 + u"]\n'
                  'h = ["x1", "x2"]\n[measurement]\nh2 = ["x1"]\nk21 = [[0, 0, 1]]\n')
    assert main(["hji", str(spec), "--gamma", "5", "--order", "2", "--measure"]) == 1
    assert "not detectable" in capsys.readouterr().err


def test_cli_kronecker_spec_with_measurement_file(tmp_path, capsys):
    """A .npz Kronecker spec names its variables x1.., w1..; the [measurement] table of a
    separate TOML file uses those names.  Linear plant: gamma and the coupling ratio agree
    with the linear DGKF tool."""
    from flexhinf.linear.output_feedback import hinf_output_feedback

    A = np.array([[0.0, 1.0], [-1.0, -0.2]])
    B = np.array([[0.0], [1.0]])
    K = np.array([[0.3, 0.0], [1.0, 0.0]])
    spec = tmp_path / "p.npz"
    np.savez(spec, A=A, B=B, K=K, Q=np.eye(2), R=np.eye(1))
    meas = _write(tmp_path, '[measurement]\nh2 = ["x1"]\nk21 = [[0, 0.1]]\n', "m.toml")
    plant = (A, np.hstack([K, B]), np.vstack([np.eye(2), np.zeros((1, 2)), [[1.0, 0.0]]]),
             np.array([[0, 0, 0], [0, 0, 0], [0, 0, 1.0], [0, 0.1, 0]]))
    lin = hinf_output_feedback(plant, 1, 1)
    assert main(["hji", str(spec), "--gamma", repr(lin.gamma), "--order", "2", "--measure",
                 str(meas), "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "ok" and data["states"] == ["x1", "x2"]
    assert data["coupling"]["ratio"] == pytest.approx(lin.spectral_radius, rel=1e-6)


def test_cli_non_affine_spec_uses_the_general_filter_equation(tmp_path, capsys):
    # the scalar plant of tests/hji/test_output_feedback_nonaffine.py (validated there
    # against a pointwise mpmath solution); the CLI must give the Python API's controller
    spec = _write(tmp_path, 'states = ["x"]\ncontrols = ["u"]\ndisturbances = ["w", "v"]\n'
                  'f = ["x + x**2/2 + (1 + x/2)*sin(w) + w**2/2 + u + u**2/4"]\nh = ["x"]\n'
                  '[measurement]\nh2 = ["x + x**2/3"]\nk21 = [[0, 1]]\n')
    assert main(["hji", str(spec), "--gamma", "3", "--order", "3", "--measure",
                 "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "ok" and data["filter_form"] == "general"
    assert data["filter_residual"]["lowest_degree"] == 5
    bad = _write(tmp_path, 'states = ["x"]\ncontrols = ["u"]\ndisturbances = ["w", "v"]\n'
                 'f = ["x + sin(w) + u + w*v"]\nh = ["x"]\n'
                 '[measurement]\nh2 = ["x"]\nk21 = [[0, 1]]\n', "bad.toml")
    assert main(["hji", str(bad), "--gamma", "3", "--order", "3", "--measure"]) == 1
    assert "noise channels must not drive the state" in capsys.readouterr().err
