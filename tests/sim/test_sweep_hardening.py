"""Issue 9 (hardening) for sweeps and their store: specs are data, runs belong to their
sweep, sizes are checked before allocating, workers die with their parent, files are never
written through a planted symlink, and every fault gives a specific flexhinf error."""

from __future__ import annotations

import itertools
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import pytest

from flexhinf.cli import main
from flexhinf.exceptions import (
    DatabaseSchemaError,
    ExecutorError,
    OutputPathError,
    SweepSpecError,
)
from flexhinf.sim import store as store_mod
from flexhinf.sim.store import RunStore, run_key
from flexhinf.sim.sweep import run_sweep
from flexhinf.sim.sweep_spec import (
    DEFAULT_MAX_RUNS,
    ENTRY_POINT_GROUP,
    load_spec,
    parse_spec,
    registered_tasks,
)

SRC = Path(__file__).resolve().parents[2] / "src"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(SRC)
    return env


# ------------------------------------------------------------- 1. specs are data
def test_code_reference_is_refused_and_creates_nothing(tmp_path, capsys):
    marker = tmp_path / "pwned"
    spec = tmp_path / "evil.toml"
    spec.write_text('[sweep]\ntask = "subprocess:run"\n'
                    f'[fixed]\nargs = ["touch", "{marker}"]\n')
    db = tmp_path / "evil.sqlite"
    assert main(["sweep", str(spec), "--db", str(db), "--executor", "serial",
                 "--no-progress"]) != 0
    err = capsys.readouterr().err
    assert err.startswith("flexhinf: error:")
    assert "'subprocess:run' is not a registered task" in err and "--allow-code" in err
    assert not marker.exists() and not db.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["evil.toml"]
    # the Python API refuses it too (no import happens: subprocess would import fine)
    with pytest.raises(SweepSpecError, match="allow_code=True"):
        parse_spec({"sweep": {"task": "subprocess:run"}, "fixed": {"args": ["true"]}})
    with pytest.raises(SweepSpecError, match="allow_code=True"):
        run_sweep([{"i": 1}], "subprocess:run", db=db, progress=False)
    assert not db.exists()


def test_allow_code_admits_a_module_function_reference(tmp_path):
    ref = "flexhinf.experiments.sweep_tasks:sleep_task"
    spec = parse_spec({"sweep": {"task": ref}, "grid": {"i": [1, 2]}}, allow_code=True)
    res = run_sweep(spec, db=tmp_path / "a.sqlite", executor="serial", progress=False,
                    allow_code=True)
    assert [r.metrics["i"] for r in res.rows] == [1, 2]


def test_entry_point_tasks_are_registered(tmp_path, monkeypatch):
    dist = tmp_path / "flexhinf_demo_tasks-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: flexhinf-demo-tasks\n"
                                   "Version: 0.1\n")
    (dist / "entry_points.txt").write_text(
        f"[{ENTRY_POINT_GROUP}]\ndemo_sleep = flexhinf.experiments.sweep_tasks:sleep_task\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert registered_tasks()["demo_sleep"] == "flexhinf.experiments.sweep_tasks:sleep_task"
    spec = parse_spec({"sweep": {"task": "demo_sleep"}, "grid": {"i": [3]}})  # no flag
    assert spec.runs()[0]["i"] == 3


# ------------------------------------------------- 2. runs belong to their sweep
def test_two_sweeps_over_the_same_parameters_each_own_their_rows(tmp_path, capsys):
    db = tmp_path / "shared.sqlite"
    for name in ("alpha", "beta"):
        (tmp_path / f"{name}.toml").write_text(
            f'[sweep]\nname = "{name}"\ntask = "sleep"\n[grid]\ni = [0, 1, 2, 3, 4]\n')
    for name in ("alpha", "beta"):
        assert main(["sweep", str(tmp_path / f"{name}.toml"), "--db", str(db),
                     "--executor", "serial", "--no-progress"]) == 0
        # each sweep ran its 5 runs (the second did not report the first one's rows)
        assert f"sweep '{name}': 5 run(s), 0 already done, 5 run now" in \
            capsys.readouterr().out
    assert main(["sweep", "status", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert "alpha: 5 (converged: 5)" in out and "beta: 5 (converged: 5)" in out
    for name in ("alpha", "beta"):
        csv = tmp_path / f"{name}.csv"
        assert main(["sweep", "export", "--db", str(db), "--csv", str(csv),
                     "--sweep", name]) == 0
        lines = csv.read_text().splitlines()[1:]
        assert len(lines) == 5 and all(f",{name}," in ln for ln in lines)
    # re-running one sweep skips exactly its own runs
    r = run_sweep(load_spec(tmp_path / "beta.toml"), db=db, executor="serial",
                  progress=False)
    assert (r.total, r.skipped, r.ran) == (5, 5, 0) and {x.sweep for x in r.rows} == {"beta"}


# ------------------------------------------------ 3. workers die with their parent
def _children(pid: int) -> set[int]:
    """All descendants of ``pid`` (from /proc)."""
    parents: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            parents[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    out: set[int] = set()
    todo = [pid]
    while todo:
        p = todo.pop()
        kids = {c for c, pp in parents.items() if pp == p}
        todo.extend(kids - out)
        out |= kids
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
@pytest.mark.parametrize("executor", ["process", pytest.param("dask", marks=pytest.mark.slow)])
def test_sigkill_of_the_sweep_leaves_no_worker_behind(tmp_path, executor):
    if executor == "dask":
        pytest.importorskip("distributed")
    spec = tmp_path / "slow.toml"
    spec.write_text('[sweep]\nname = "orphans"\ntask = "sleep"\n[fixed]\nsleep = 0.3\n'
                    f"[grid]\ni = {list(range(60))}\n")
    db = tmp_path / "slow.sqlite"
    proc = subprocess.Popen([sys.executable, "-m", "flexhinf", "sweep", str(spec), "--db",
                             str(db), "--workers", "2", "--no-progress", "--executor",
                             executor],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env(),
                            start_new_session=True)
    kids: set[int] = set()
    try:
        t0 = time.time()
        # wait until runs are being stored: the pool (2 workers + resource tracker) is up
        while time.time() - t0 < 90 and proc.poll() is None:
            con = sqlite3.connect(f"file:{db}?mode=ro", uri=True) if db.exists() else None
            try:
                n = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] if con else 0
            except sqlite3.OperationalError:
                n = 0
            finally:
                if con:
                    con.close()
            kids = _children(proc.pid)
            if n >= 2 and len(kids) >= 3:
                break
            time.sleep(0.1)
        assert proc.poll() is None and len(kids) >= 3, "the sweep's pool did not start"
        os.kill(proc.pid, signal.SIGKILL)  # the main process only, not its group
        proc.wait(timeout=10)
        t1 = time.time()
        while time.time() - t1 < 10 and any(_alive(k) for k in kids):
            time.sleep(0.1)
        survivors = [k for k in kids if _alive(k)]
        assert not survivors, f"orphans after {time.time() - t1:.1f} s: {survivors}"
    finally:
        for k in kids | {proc.pid}:
            if _alive(k):
                os.kill(k, signal.SIGKILL)


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_sigkill_of_reproduce_leaves_no_worker_behind(tmp_path):
    # ch5 starts its maximum-step sweeps (process pool, --jobs 2) at once
    proc = subprocess.Popen([sys.executable, "-m", "flexhinf", "reproduce", "--fast", "--only",
                             "ch5", "--jobs", "2", "--out", str(tmp_path / "out")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env(),
                            start_new_session=True)
    kids: set[int] = set()
    try:
        t0 = time.time()
        while time.time() - t0 < 120 and proc.poll() is None:
            kids = _children(proc.pid)
            workers = [k for k in kids if "spawn_main" in _cmdline(k)]
            if len(workers) >= 2:
                break
            time.sleep(0.2)
        assert proc.poll() is None and len(workers) >= 2, "reproduce's pool did not start"
        time.sleep(1.0)  # let the workers import and start computing
        kids = _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        t1 = time.time()
        while time.time() - t1 < 10 and any(_alive(k) for k in kids):
            time.sleep(0.1)
        survivors = [(k, _cmdline(k)[:80]) for k in kids if _alive(k)]
        assert not survivors, f"orphans after {time.time() - t1:.1f} s: {survivors}"
    finally:
        for k in kids | {proc.pid}:
            if _alive(k):
                os.kill(k, signal.SIGKILL)


# ------------------------------------------------ 4. sizes checked before allocating
@pytest.mark.parametrize("data, count", [
    ({"sweep": {"task": "sleep", "design": "montecarlo", "samples": 10**9},
      "random": {"sleep": {"uniform": [0.0, 1.0]}}}, "1,000,000,000"),
    ({"sweep": {"task": "sleep"}, "grid": {"i": list(range(2000)),
                                            "sleep": [0.0] * 2000,
                                            "fail": [False] * 2000}}, "8,000,000,000"),
])
def test_huge_designs_are_refused_fast_with_bounded_memory(tmp_path, data, count):
    from flexhinf.sim.sweep_spec import resolve_task

    resolve_task("sleep")  # import the task module first: only the sweep is measured
    tracemalloc.start()
    t0 = time.perf_counter()
    spec = parse_spec(data)  # parsing counts, it does not expand
    assert f"{spec.count():,}" == count
    with pytest.raises(SweepSpecError, match=rf"{count} runs, more than the cap of "
                                             rf"{DEFAULT_MAX_RUNS:,}.*--max-runs"):
        run_sweep(spec, db=tmp_path / "x.sqlite", executor="serial", progress=False)
    with pytest.raises(SweepSpecError, match="--max-runs"):
        spec.runs()
    elapsed = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert elapsed < 5.0 and peak < 20e6  # the 1e9-run list alone would be > 100 GB
    assert not (tmp_path / "x.sqlite").exists()


def test_run_cap_cli_flag_and_generators(tmp_path, capsys):
    spec = tmp_path / "grid.toml"
    spec.write_text('[sweep]\ntask = "sleep"\n[grid]\ni = [0, 1, 2]\nsleep = [0.0, 0.0]\n')
    db = tmp_path / "g.sqlite"
    assert main(["sweep", str(spec), "--db", str(db), "--max-runs", "5", "--executor",
                 "serial", "--no-progress"]) != 0
    err = capsys.readouterr().err
    assert "6 runs, more than the cap of 5" in err and "--max-runs" in err
    assert "force=True" not in err and not db.exists()
    assert main(["sweep", str(spec), "--db", str(db), "--max-runs", "6", "--executor",
                 "serial", "--no-progress"]) == 0
    from flexhinf.experiments.sweep_tasks import sleep_task
    endless = ({"i": i} for i in itertools.count())  # never materialised
    with pytest.raises(SweepSpecError, match="more than the cap of 10"):
        run_sweep(endless, sleep_task, db=tmp_path / "e.sqlite", max_runs=10,
                  executor="serial", progress=False)
    r = run_sweep(({"i": i} for i in range(10)), sleep_task, db=tmp_path / "e.sqlite",
                  max_runs=10, executor="serial", progress=False)
    assert r.total == 10


# ------------------------------------------------------ 5. no symlink is followed
def test_csv_export_does_not_follow_a_planted_symlink(tmp_path):
    db = tmp_path / "s.sqlite"
    run_sweep([{"i": i} for i in range(3)], "sleep", db=db, executor="serial",
              progress=False)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    out = tmp_path / "out.csv"
    (tmp_path / "out.csv.tmp").symlink_to(victim)  # the old predictable temporary name
    with RunStore(db, readonly=True) as st:
        assert st.export_csv(out) == 3
    assert victim.read_text() == "precious\n"
    assert (tmp_path / "out.csv.tmp").is_symlink()
    assert len(out.read_text().splitlines()) == 4 and not out.is_symlink()
    # a symlink at the output name itself is replaced, not written through
    out2 = tmp_path / "out2.csv"
    out2.symlink_to(victim)
    with RunStore(db, readonly=True) as st:
        st.export_csv(out2)
    assert victim.read_text() == "precious\n" and not out2.is_symlink()
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")
                 and not p.is_symlink()]
    assert leftovers == []


# ----------------------------------------------- 6. clear errors naming the cause
def test_new_db_in_a_read_only_folder(tmp_path, monkeypatch, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    real_access = os.access

    def access(path, mode, *a, **k):  # root ignores permission bits: emulate them
        if Path(path) == ro and mode & os.W_OK:
            return False
        return real_access(path, mode, *a, **k)

    monkeypatch.setattr(store_mod.os, "access", access)
    with pytest.raises(OutputPathError, match="folder .* is read-only, so the database "
                                              "cannot be created"):
        RunStore(ro / "new.sqlite")
    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\ntask = "sleep"\n[grid]\ni = [1]\n')
    assert main(["sweep", str(spec), "--db", str(ro / "new.sqlite"), "--executor",
                 "serial", "--no-progress"]) != 0
    err = capsys.readouterr().err
    assert "read-only" in err and "not an SQLite database" not in err
    assert list(ro.iterdir()) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores permission bits")
def test_read_only_folder_and_file_for_real(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputPathError, match="read-only"):
            RunStore(ro / "new.sqlite")
    finally:
        ro.chmod(0o755)
    db = tmp_path / "a.sqlite"
    run_sweep([{"i": 1}], "sleep", db=db, executor="serial", progress=False)
    db.chmod(0o444)
    with pytest.raises(OutputPathError, match="the file is read-only"):
        RunStore(db)


def test_read_only_db_file_is_named_as_such(tmp_path, monkeypatch, capsys):
    db = tmp_path / "done.sqlite"
    run_sweep([{"i": i} for i in range(2)], "sleep", db=db, sweep="s", executor="serial",
              progress=False)
    real_access = os.access
    monkeypatch.setattr(store_mod.os, "access", lambda p, m, *a, **k: False
                        if Path(p) == db and m & os.W_OK else real_access(p, m, *a, **k))
    with pytest.raises(OutputPathError, match="the file is read-only"):
        RunStore(db)
    # reading needs no write access: status / export open it read-only
    assert main(["sweep", "status", "--db", str(db)]) == 0
    assert "s: 2 (converged: 2)" in capsys.readouterr().out


def test_db_with_damaged_pages(tmp_path, capsys):
    db = tmp_path / "big.sqlite"
    run_sweep([{"i": i, "sleep": 0.0} for i in range(400)], "sleep", db=db,
              executor="serial", progress=False)
    con = sqlite3.connect(db)
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    page = con.execute("PRAGMA page_size").fetchone()[0]
    npages = con.execute("PRAGMA page_count").fetchone()[0]
    con.close()
    assert npages > 6
    raw = bytearray(db.read_bytes())
    for k in range(3, npages, 2):  # scribble over every other page after the schema
        raw[k * page + 8:k * page + 200] = os.urandom(192)
    db.write_bytes(bytes(raw))
    with pytest.raises(DatabaseSchemaError, match="damaged"):
        RunStore(db)
    assert main(["sweep", "status", "--db", str(db)]) != 0
    err = capsys.readouterr().err
    assert err.startswith("flexhinf: error:") and "damaged" in err
    assert "Traceback" not in err


def test_binary_directory_and_oversized_specs(tmp_path):
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\x00\xff\xfe\x89PNG\r\n" * 50)
    with pytest.raises(SweepSpecError, match="not a UTF-8 text file"):
        load_spec(binary)
    folder = tmp_path / "dir.toml"
    folder.mkdir()
    with pytest.raises(SweepSpecError, match="is a directory") as e:
        load_spec(folder)
    assert "not found" not in str(e.value) and "does not exist" not in str(e.value)
    with pytest.raises(SweepSpecError, match="file not found"):
        load_spec(tmp_path / "missing.toml")
    huge = tmp_path / "huge.toml"
    huge.write_text("# " + "x" * (2 << 20) + "\n")
    with pytest.raises(SweepSpecError, match="larger than"):
        load_spec(huge)
    with pytest.raises(SweepSpecError, match=r"\[grid\] must be a table"):
        parse_spec({"sweep": {"task": "sleep"}, "grid": [1, 2]})


@pytest.mark.parametrize("dist, match", [
    ({"normal": [0.0, -0.1]}, r"normal sigma must be >= 0, got -0.1"),
    ({"uniform": [1.0, 0.0]}, r"uniform needs lo <= hi"),
    ({"normal": [0.0, "x"]}, r"two finite numbers"),
    ({"uniform": [0.0, float("inf")]}, r"two finite numbers"),
])
def test_bad_distributions(dist, match):
    with pytest.raises(SweepSpecError, match=match):
        parse_spec({"sweep": {"task": "sleep", "design": "montecarlo", "samples": 2},
                    "random": {"sleep": dist}})


def test_unreachable_scheduler_fails_fast(tmp_path):
    pytest.importorskip("distributed")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    with pytest.raises(ExecutorError, match=r"cannot reach a Dask scheduler within 2 s"):
        run_sweep([{"i": 1}], "sleep", db=tmp_path / "d.sqlite",
                  scheduler=f"tcp://127.0.0.1:{port}", progress=False, connect_timeout=2.0)
    assert time.perf_counter() - t0 < 15.0  # was ~30 s before
    assert not (tmp_path / "d.sqlite").exists()  # checked before the database is created


def test_reproduce_checks_the_scheduler_before_computing(monkeypatch, tmp_path, capsys):
    pytest.importorskip("distributed")
    import flexhinf.experiments as experiments
    from flexhinf.sim import sweep as sweep_mod

    def boom(ctx):
        raise AssertionError("an experiment ran before --scheduler was checked")

    monkeypatch.setattr(experiments, "available",
                        lambda: {"ch2": type("M", (), {"run": staticmethod(boom)})})
    real = sweep_mod.check_scheduler
    monkeypatch.setattr(sweep_mod, "check_scheduler",
                        lambda a, timeout=5.0: real(a, timeout=1.0))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert main(["reproduce", "--fast", "--only", "ch2", "--out", str(tmp_path / "o"),
                 "--scheduler", f"tcp://127.0.0.1:{port}"]) != 0
    err = capsys.readouterr().err
    assert err.startswith("flexhinf: error:") and "cannot reach a Dask scheduler" in err


# -------------------------------------------------- 8. max_step takes an arm
def test_arm_tables_and_files_are_validated_and_reach_the_runs(tmp_path):
    arm_file = tmp_path / "arm.toml"
    arm_file.write_text("[arm]\npayload_mass = 0.06\nlength = 0.9\n")
    spec_file = tmp_path / "s.toml"
    spec_file.write_text('[sweep]\ntask = "max_step"\narm = "arm.toml"\n'
                         "[grid]\norder = [1, 3]\n")
    by_file = load_spec(spec_file).runs()
    by_table = parse_spec({"sweep": {"task": "max_step"}, "grid": {"order": [1, 3]},
                           "arm": {"payload_mass": 0.06, "length": 0.9}}).runs()
    assert by_file == by_table
    assert json.loads(by_file[0]["arm"]) == {"arm": {"length": 0.9, "payload_mass": 0.06}}
    with pytest.raises(SweepSpecError, match="arm.length"):
        parse_spec({"sweep": {"task": "max_step"}, "arm": {"length": -1.0}})
    with pytest.raises(SweepSpecError, match="unknown key"):
        parse_spec({"sweep": {"task": "max_step"}, "arm": {"lenght": 1.0}})
    with pytest.raises(SweepSpecError, match="takes no arm configuration"):
        parse_spec({"sweep": {"task": "sleep"}, "arm": {"length": 1.0}})
    with pytest.raises(SweepSpecError, match="not as a parameter"):
        parse_spec({"sweep": {"task": "max_step"}, "fixed": {"arm": "x.toml"}})
    # the default arm is "" and a different arm is a different run (key)
    default = parse_spec({"sweep": {"task": "max_step"}, "grid": {"order": [1, 3]}}).runs()
    assert default[0]["arm"] == ""
    assert run_key("max_step", default[0]) != run_key("max_step", by_file[0])


@pytest.mark.slow
def test_max_step_task_designs_and_simulates_the_given_arm():
    from flexhinf.experiments import steps

    cfg = parse_spec({"sweep": {"task": "max_step"},
                      "arm": {"payload_mass": 0.06, "length": 0.9}}).runs()[0]
    # reference values: the ones written in the [arm] table above
    sim_arm = steps.arm(int(cfg["sim_modes"]), bool(cfg["sim_friction"]), arm=cfg["arm"])
    assert sim_arm.params.payload_mass == 0.06 and sim_arm.params.length == 0.9
    assert steps.link_length(cfg) == 0.9
    reg = steps.regulator(cfg)
    assert reg.arm.params.payload_mass == 0.06 and reg.arm.params.length == 0.9
    assert steps.arm(1, False).params.payload_mass == 0.045  # default: Table A.1 payload


def test_sqlite_write_refusal_is_an_output_path_error(tmp_path, monkeypatch):
    # what SQLite says when the permission pre-check cannot see the cause (e.g. a
    # read-only mount seen through a network file system): still not "not a database"
    real = sqlite3.connect

    class _Conn:
        def __init__(self, *a, **k):
            self._c = real(*a, **k)

        def execute(self, sql, *a):
            if sql.startswith("PRAGMA journal_mode"):
                raise sqlite3.OperationalError("attempt to write a readonly database")
            return self._c.execute(sql, *a)

        def close(self):
            self._c.close()

    monkeypatch.setattr(store_mod.sqlite3, "connect", _Conn)
    with pytest.raises(OutputPathError, match="cannot be written \\(attempt to write a "
                                              "readonly database\\)"):
        RunStore(tmp_path / "x.sqlite")


def test_example_specs_parse_with_their_arm():
    ex = SRC.parent / "examples"
    assert load_spec(ex / "sweep_ch5.toml").runs()[0]["arm"] == ""
    runs = load_spec(ex / "sweep_ch5_payload.toml").runs()
    assert len(runs) == 2
    assert json.loads(runs[0]["arm"]) == {"arm": {"payload_mass": 0.09}}


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10"])
def test_max_runs_must_be_a_positive_integer_or_none(tmp_path, bad):
    from flexhinf.exceptions import ArgumentError

    with pytest.raises(ArgumentError, match=r"max_runs: must be a positive integer or None"):
        run_sweep([{"i": 1}], "sleep", db=tmp_path / "m.sqlite", max_runs=bad,
                  executor="serial", progress=False)
    assert not (tmp_path / "m.sqlite").exists()


def test_db_names_with_uri_characters(tmp_path, capsys):
    db = tmp_path / "odd?name#1.sqlite"
    run_sweep([{"i": 1}], "sleep", db=db, sweep="odd", executor="serial", progress=False)
    assert main(["sweep", "status", "--db", str(db)]) == 0
    assert "odd: 1 (converged: 1)" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".sqlite") == \
        ["odd?name#1.sqlite"]


# --- the task registry lives with the tasks (experiments/sweep_tasks.py, issue 14 item 3) ---

def test_builtin_tasks_are_registered_by_the_layer_that_owns_them():
    from flexhinf.experiments.sweep_tasks import TASKS

    reg = registered_tasks()
    for name, ref in TASKS.items():
        assert reg[name] == ref
    assert set(TASKS) == {"arm_step", "sleep", "max_step"}


@pytest.mark.parametrize(("tasks", "match"), [
    ({"x": "no_colon"}, "module:function"),
    ({"sleep": "other.module:sleep_task"}, "already registered"),
])
def test_register_tasks_rejects_bad_entries(tasks, match):
    from flexhinf.sim.sweep_spec import register_tasks

    with pytest.raises(SweepSpecError, match=match):
        register_tasks(tasks)
