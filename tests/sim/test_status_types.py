"""The closed sets of sim: run statuses and signal kinds are checked at run time too."""

import pytest

from flexhinf.exceptions import ArgumentError, InputError
from flexhinf.sim import signals
from flexhinf.sim.status import RUN_STATUSES, is_run_status, run_status


def test_run_status_accepts_each_member_of_the_closed_set():
    # the set is the table of flexhinf.sim.status (six statuses)
    assert len(RUN_STATUSES) == 6
    for s in RUN_STATUSES:
        assert run_status(s) == s
        assert is_run_status(s)


def test_run_status_rejects_a_free_string_naming_the_allowed_ones():
    with pytest.raises(ArgumentError, match="converged") as e:
        run_status("converged", "beam status")
    msg = str(e.value)
    assert msg.startswith("beam status:")
    assert all(s in msg for s in RUN_STATUSES)
    assert not is_run_status("error")
    assert not is_run_status(3)


def test_signal_kind_outside_the_set_is_an_input_error():
    with pytest.raises(InputError, match="'ramp'") as e:
        signals.Signal(kind="ramp")  # type: ignore[arg-type]
    assert "zero, step, sine, table, pulse" in str(e.value)


def test_signals_built_by_keyword_evaluate_as_their_formulas():
    # r(t) = A for t >= t0 (module docstring), offset + A sin(w t + phase)
    assert signals.step(2.0, t0=1.0)(0.5) == 0.0
    assert signals.step(2.0, t0=1.0)(1.5) == 2.0
    assert signals.sine(1.0, 2.0, offset=0.5)(0.0) == pytest.approx(0.5)
    tab = signals.table([0.0, 1.0], [0.0, 2.0]).scaled(2.0)
    assert tab(0.25) == pytest.approx(1.0)  # linear interpolation of (0, 0) - (1, 4)


def _task(params):
    return {"status": "settled", "metrics": {}}


def test_unknown_executor_names_the_allowed_ones(tmp_path):
    from flexhinf.sim.sweep import EXECUTORS, run_sweep

    assert EXECUTORS == ("serial", "process", "dask")
    with pytest.raises(ArgumentError, match="'thread'") as e:
        run_sweep([{"i": 1}], _task, db=tmp_path / "s.sqlite",
                  executor="thread")  # type: ignore[arg-type]
    assert "'serial', 'process' or 'dask'" in str(e.value)
    assert not (tmp_path / "s.sqlite").exists()  # refused before the database is made


def test_a_task_that_raises_is_recorded_with_the_error_status(tmp_path):
    from flexhinf.sim.sweep import ERROR_STATUS, run_sweep

    res = run_sweep([{"i": 1}, {"i": 2}], _failing, db=tmp_path / "s.sqlite",
                    executor="serial", progress=False)
    assert ERROR_STATUS == "error"
    assert res.errors == 2 and res.by_status() == {"error": 2}


def _failing(params):
    raise RuntimeError(f"boom {params['i']}")
