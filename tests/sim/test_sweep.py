"""Sweeps: spec validation, SQLite store, resume after SIGKILL (real subprocess), executors."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flexhinf.cli import main
from flexhinf.exceptions import DatabaseSchemaError, SweepSpecError
from flexhinf.sim.store import SCHEMA_VERSION, RunStore, run_key
from flexhinf.sim.sweep import run_sweep
from flexhinf.sim.sweep_spec import load_spec, parse_spec

N_SLEEP = 40


def _spec(tmp: Path, n: int = N_SLEEP, sleep: float = 0.05) -> Path:
    p = tmp / "spec.toml"
    p.write_text(f'[sweep]\nname = "kill"\ntask = "sleep"\n[fixed]\nsleep = {sleep}\n'
                 f"[grid]\ni = {list(range(n))}\n")
    return p


def _count(db: Path) -> int:
    if not db.exists():
        return 0
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30)
    try:
        return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:
        return 0
    finally:
        con.close()


def _start(spec: Path, db: Path) -> subprocess.Popen:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[2] / "src")
    return subprocess.Popen([sys.executable, "-m", "flexhinf", "sweep", str(spec), "--db",
                             str(db), "--workers", "2", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, env=env)


def test_sigkill_then_resume_keeps_every_run_exactly_once(tmp_path):
    spec = _spec(tmp_path)
    db = tmp_path / "runs.sqlite"
    # kill the sweep (its whole process group: CLI + pool workers) with SIGKILL twice, at
    # different stages, then resume to completion
    for target in (3, 15):
        proc = _start(spec, db)
        t0 = time.time()
        while _count(db) < target and time.time() - t0 < 60 and proc.poll() is None:
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        assert proc.returncode == -signal.SIGKILL
        n = _count(db)
        assert target <= n < N_SLEEP  # killed mid-sweep
        con = sqlite3.connect(db)
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        con.close()
    proc = _start(spec, db)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err.decode()
    con = sqlite3.connect(db)
    rows = con.execute("SELECT key, params, status FROM runs").fetchall()
    con.close()
    assert len(rows) == N_SLEEP
    assert len({r[0] for r in rows}) == N_SLEEP
    import json
    assert sorted(json.loads(r[1])["i"] for r in rows) == list(range(N_SLEEP))
    assert {r[2] for r in rows} == {"converged"}
    assert "already done" in out.decode()


def test_rerun_skips_done_runs_and_errors_are_recorded(tmp_path):
    from flexhinf.experiments.sweep_tasks import sleep_task

    db = tmp_path / "a.sqlite"
    specs = [{"i": i, "sleep": 0.0, "fail": i == 2} for i in range(5)]
    r1 = run_sweep(specs, sleep_task, db=db, executor="serial", progress=False)
    assert (r1.ran, r1.skipped, r1.errors) == (5, 0, 1)
    bad = [r for r in r1.rows if r.status == "error"][0]
    assert "requested failure for i=2" in bad.message
    r2 = run_sweep(specs + specs[:2], sleep_task, db=db, executor="serial", progress=False)
    assert (r2.total, r2.ran, r2.skipped) == (5, 0, 5)
    r3 = run_sweep(specs, sleep_task, db=db, executor="serial", progress=False,
                   retry_errors=True)
    assert r3.ran == 1
    assert r1.rows[0].key == run_key(r1.rows[0].task, specs[0], sweep=r1.rows[0].sweep)


def test_process_pool_and_dask_give_the_same_rows(tmp_path):
    from flexhinf.experiments.sweep_tasks import sleep_task

    specs = [{"i": i} for i in range(6)]
    a = run_sweep(specs, sleep_task, db=tmp_path / "p.sqlite", workers=2, progress=False)
    b = run_sweep(specs, sleep_task, db=tmp_path / "d.sqlite", workers=2, executor="dask",
                  progress=False)
    assert [r.key for r in a.rows] == [r.key for r in b.rows]
    assert [r.metrics["i"] for r in b.rows] == list(range(6))


def test_spec_errors(tmp_path):
    base = {"sweep": {"task": "sleep"}, "grid": {"i": [1, 2]}}
    assert len(parse_spec(base).runs()) == 2
    with pytest.raises(SweepSpecError, match=r"unknown parameter\(s\) \['bogus'\]"):
        parse_spec({"sweep": {"task": "sleep"}, "grid": {"bogus": [1]}})
    with pytest.raises(SweepSpecError, match="grid.i: empty list"):
        parse_spec({"sweep": {"task": "sleep"}, "grid": {"i": []}})
    with pytest.raises(SweepSpecError, match="unknown table"):
        parse_spec({"sweep": {"task": "sleep"}, "grd": {"i": [1]}})
    with pytest.raises(SweepSpecError, match="unknown task"):
        parse_spec({"sweep": {"task": "nope"}})
    with pytest.raises(SweepSpecError, match="random.i"):
        parse_spec({"sweep": {"task": "sleep", "design": "montecarlo"},
                    "random": {"i": {"poisson": [1]}}})
    mc = parse_spec({"sweep": {"task": "arm_step", "design": "montecarlo", "samples": 4,
                               "seed": 3},
                     "random": {"payload": {"uniform": [0.03, 0.06]}}})
    runs = mc.runs()
    assert len(runs) == 4 and all(0.03 <= r["payload"] <= 0.06 for r in runs)
    assert runs == mc.runs()  # reproducible draws
    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep\n")
    with pytest.raises(SweepSpecError, match="TOML syntax"):
        load_spec(bad)


def test_bad_spec_never_touches_the_database(tmp_path, capsys):
    db = tmp_path / "keep.sqlite"
    spec = _spec(tmp_path, n=3, sleep=0.0)
    assert main(["sweep", str(spec), "--db", str(db), "--executor", "serial",
                 "--no-progress"]) == 0
    before = db.read_bytes()
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\ntask = "sleep"\n[grid]\ni = []\n')
    assert main(["sweep", str(bad), "--db", str(db)]) == 2  # input error
    assert "empty list" in capsys.readouterr().err
    assert db.read_bytes() == before and _count(db) == 3


def test_incompatible_schema_is_refused(tmp_path):
    db = tmp_path / "old.sqlite"
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    con.execute("CREATE TABLE runs (key TEXT PRIMARY KEY, result TEXT)")
    con.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION + 1),))
    con.commit()
    con.close()
    before = db.read_bytes()
    with pytest.raises(DatabaseSchemaError, match="schema version"):
        RunStore(db)
    assert db.read_bytes() == before
    other = tmp_path / "other.sqlite"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE foo (x)")
    con.commit()
    con.close()
    with pytest.raises(DatabaseSchemaError, match="not a flexhinf results database"):
        RunStore(other)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not sqlite at all" * 100)
    with pytest.raises(DatabaseSchemaError, match="not an SQLite database"):
        RunStore(junk)


def test_cli_status_and_export(tmp_path, capsys):
    db = tmp_path / "s.sqlite"
    spec = _spec(tmp_path, n=4, sleep=0.0)
    assert main(["sweep", str(spec), "--db", str(db), "--executor", "serial",
                 "--no-progress"]) == 0
    assert main(["sweep", "status", "--db", str(db)]) == 0
    assert "kill: 4 (converged: 4)" in capsys.readouterr().out
    out = tmp_path / "o.csv"
    assert main(["sweep", "export", "--db", str(db), "--csv", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 5 and "param.i" in lines[0] and "metric.i" in lines[0]
