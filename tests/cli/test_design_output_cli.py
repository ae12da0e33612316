"""``flexhinf design --feedback output`` / ``simulate --noise-seed``, and the tutorial's
"Only the sensors you have" section run command by command.

References: the library calls the commands wrap (``design_output_controller``,
``step_response``); the bad-input cases are the library's own checks (sensor names,
detectability by the PBH test, gamma below the output-feedback optimum), which the CLI must
report with exit status 2 and their message.
"""

import json
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flexhinf.cli import main
from flexhinf.export import load_controller

TUTORIAL = Path(__file__).resolve().parents[2] / "docs" / "tutorial.md"
ARM = """
[arm]
length = 1.0
[model]
modes = 2
"""


def _section() -> str:
    text = TUTORIAL.read_text()
    start = text.index("## 6. Only the sensors you have")
    return text[start:]


def _toml(tmp_path, sensors: str) -> str:
    f = tmp_path / "arm.toml"
    f.write_text(ARM + sensors)
    return str(f)


def _err(capsys) -> str:
    return capsys.readouterr().err


def test_no_sensor_tables(tmp_path, capsys):
    cfg = _toml(tmp_path, "")
    assert main(["design", "--config", cfg, "--feedback", "output", "--kind", "linear",
                 "--out", str(tmp_path / "c.json")]) == 2
    assert "declares no [[sensor]] tables" in _err(capsys)
    assert not (tmp_path / "c.json").exists()


def test_sensor_name_not_in_model(tmp_path, capsys):
    cfg = _toml(tmp_path, '[[sensor]]\nname = "hub_angel"\nnoise = 1e-3\n')
    assert main(["design", "--config", cfg, "--feedback", "output", "--kind", "linear",
                 "--out", str(tmp_path / "c.json")]) == 2
    assert "unknown sensor 'hub_angel'" in _err(capsys)


@pytest.mark.parametrize("kind", ["linear", "hji"])
def test_unobservable_sensor_set(tmp_path, capsys, kind):
    # hub velocity alone cannot observe the rigid-body angle (eigenvalue 0)
    cfg = _toml(tmp_path, '[[sensor]]\nname = "hub_velocity"\nnoise = 1e-2\n')
    assert main(["design", "--config", cfg, "--feedback", "output", "--kind", kind,
                 "--out", str(tmp_path / "c.json")]) == 2
    assert "not detectable" in _err(capsys)


def test_gamma_below_output_feedback_optimum(tmp_path, capsys):
    cfg = _toml(tmp_path, '[[sensor]]\nname = "hub_angle"\nnoise = 1e-3\n'
                          '[[sensor]]\nname = "tip_position"\nnoise = 1e-3\n')
    assert main(["design", "--config", cfg, "--feedback", "output", "--kind", "linear",
                 "--weight", "1", "--gamma", "0.5", "--out", str(tmp_path / "c.json")]) == 2
    err = _err(capsys)
    assert "InfeasibleGammaError" in err and "0.5" in err


def test_thm63_and_state_options_refused(tmp_path, capsys):
    cfg = _toml(tmp_path, '[[sensor]]\nname = "tip_position"\nnoise = 1e-3\n')
    assert main(["design", "--config", cfg, "--feedback", "output", "--kind", "thm63",
                 "--out", str(tmp_path / "c.json")]) == 2
    assert "state-feedback regulator" in _err(capsys)
    assert main(["design", "--config", cfg, "--feedback", "output", "--kind", "linear",
                 "--plant-modes", "2", "--out", str(tmp_path / "c.json")]) == 2
    assert "--plant-modes" in _err(capsys)


def test_tutorial_section_runs(tmp_path, monkeypatch, capsys):
    """Every command of the tutorial's section, in order, in a fresh folder."""
    sec = _section()
    toml = re.search(r"```toml\n(.*?)```", sec, re.S).group(1)
    cmds = re.search(r"```\n(flexhinf design.*?)```", sec, re.S).group(1).strip().splitlines()
    monkeypatch.chdir(tmp_path)
    Path("sensed-arm.toml").write_text(toml)
    for line in cmds:
        argv = shlex.split(line)
        if argv[0] == "flexhinf":
            assert main(argv[1:]) == 0, line
        elif argv[0] == "cc":
            cc = shutil.which("cc") or shutil.which("gcc")
            if cc is None:
                continue  # no compiler: the C is compiled in tests/export when there is one
            r = subprocess.run([cc] + argv[1:], capture_output=True, text=True, timeout=300)
            assert r.returncode == 0, r.stderr[-2000:]
            p = subprocess.run(["./step"], input="0.001\n0.5 0 0 0\n0.5 0.01 0.1 0.02\n",
                               capture_output=True, text=True, timeout=60)
            assert len(p.stdout.split()) == 2
        else:
            raise AssertionError(f"unexpected command in the tutorial: {line}")
    capsys.readouterr()
    c = load_controller("hji-of.npz")
    assert c.kind == "hji-output" and c.order == 3
    assert [t["name"] for t in c.sensors] == ["hub_angle", "hub_velocity", "tip_position"]
    assert Path("code/hji_of_step_driver.c").exists() and Path("code/lin_of.py").exists()
    # simulate with the sensors' noise: seeded (same seed, same run) and noise changes it
    runs = []
    for extra in (["--noise-seed", "0"], ["--noise-seed", "0"], []):
        assert main(["simulate", "--config", "sensed-arm.toml", "--controller", "lin-of.json",
                     "--step", "0.5", "--t-final", "3", "--format", "json"] + extra) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0]["final_tip_rad"] == runs[1]["final_tip_rad"]
    assert runs[0]["noise_seed"] == 0 and runs[2]["noise_seed"] is None
    assert runs[0]["final_tip_rad"] != runs[2]["final_tip_rad"]
    assert np.isfinite(runs[2]["final_tip_rad"])


def test_design_json_states_the_sensors(tmp_path, capsys):
    cfg = tmp_path / "arm08.toml"
    cfg.write_text(ARM.replace("length = 1.0", "length = 0.8")
                   + '[[sensor]]\nname = "hub_angle"\nnoise = 1e-3\n'
                   '[[sensor]]\nname = "tip_position"\nunit = "m"\nnoise = 1e-3\n')
    f = tmp_path / "c.json"
    assert main(["design", "--config", str(cfg), "--modes", "1", "--feedback", "output",
                 "--kind", "linear", "--weight", "1", "--out", str(f), "--format",
                 "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["feedback"] == "output" and d["kind"] == "linear-output"
    assert [s["name"] for s in d["sensors"]] == ["hub_angle", "tip_position"]
    # s = y - r reference_gain: 1 on the hub angle [rad], L0 = 0.8 m on the tip [m]
    assert d["reference_gain"] == [1.0, 0.8]
    assert d["gamma"] > d["residuals"]["gamma_opt"] > 0
    assert load_controller(f).n_states == d["n_states"]
