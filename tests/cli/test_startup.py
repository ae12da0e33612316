"""Start-up: lazy command modules and package re-exports (issue 13 item 1).

The heavy numerical packages must not be imported by ``import flexhinf.cli`` nor by
``flexhinf --help``, and the ``hji`` path on a Kronecker (.npz) spec must not import the
plotting / symbolic / control / optimisation / cluster packages.  Checked on
``sys.modules`` in a fresh interpreter (not timed; timings are in ``bench/startup.py``).
Every public name of every package stays importable from the package."""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flexhinf
from flexhinf.cli import COMMANDS, build_parser

HEAVY = ("numba", "scipy", "sympy", "matplotlib", "control", "cvxpy", "dask")
NOT_ON_HJI_PATH = ("matplotlib", "sympy", "control", "cvxpy", "dask")

PACKAGES = ["flexhinf"] + [f"flexhinf.{m.name}" for m in pkgutil.iter_modules(flexhinf.__path__)
                           if m.ispkg]


def _loaded_after(code: str) -> dict:
    """Top-level packages in sys.modules after running ``code`` in a fresh interpreter."""
    probe = (f"{code}\nimport json, sys\n"
             f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    return {"modules": set(json.loads(out.stdout.strip().splitlines()[-1])),
            "stdout": out.stdout, "stderr": out.stderr}


def test_import_cli_is_light():
    mods = _loaded_after("import flexhinf.cli")["modules"]
    assert not mods & set(HEAVY), sorted(mods & set(HEAVY))
    assert "numpy" not in mods


def test_top_level_help_is_light():
    res = _loaded_after("import contextlib, io\nfrom flexhinf.cli import main\n"
                        "buf = io.StringIO()\n"
                        "with contextlib.redirect_stdout(buf):\n"
                        "    assert main(['--help']) == 0\n"
                        "assert 'hji' in buf.getvalue()")
    mods = res["modules"]
    assert not mods & set(HEAVY), sorted(mods & set(HEAVY))


def test_subcommand_help_imports_only_its_module():
    code = ("import contextlib, io, sys\nfrom flexhinf.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert main(['hji', '--help']) == 0\n"
            "print('CLI', sorted(m for m in sys.modules if m.startswith('flexhinf.cli.')))")
    res = _loaded_after(code)
    line = next(ln for ln in res["stdout"].splitlines() if ln.startswith("CLI"))
    assert line == ("CLI ['flexhinf.cli._common', 'flexhinf.cli._fastargs', "
                    "'flexhinf.cli._parser', 'flexhinf.cli.hji']")
    assert not res["modules"] & set(HEAVY)


def test_hji_path_imports(tmp_path):
    """bench/hji.py-style random problem (n = 4, V degree 4) as an .npz spec."""
    rng = np.random.default_rng(0)
    n = 4
    A = rng.standard_normal((n, n)) / 2 - 1.5 * np.eye(n)
    spec = tmp_path / "p.npz"
    np.savez(spec, A=A, F2=rng.standard_normal((n, n**2)) / n,
             F3=rng.standard_normal((n, n**3)) / n**1.5, B=rng.standard_normal((n, 1)),
             Q=np.eye(n), R=np.eye(1))
    code = ("import contextlib, io\nfrom flexhinf.cli import main\nbuf = io.StringIO()\n"
            "with contextlib.redirect_stdout(buf):\n"
            f"    rc = main(['hji', {str(spec)!r}, '--order', '3', '--format', 'json'])\n"
            "assert rc == 0\nimport json as _j\nd = _j.loads(buf.getvalue())\n"
            "assert d['status'] == 'ok' and d['residual']['lowest_degree'] == 5, d")
    mods = _loaded_after(code)["modules"]
    assert not mods & set(NOT_ON_HJI_PATH), sorted(mods & set(NOT_ON_HJI_PATH))
    assert "numba" not in mods  # a small problem takes the NumPy paths of the kernels


#: modules the ``hji`` path on an .npz spec (JSON summary, no --output / --eval) must not
#: import: each cost start-up time and was removed from that path (issue 13 item 1)
NOT_ON_NPZ_PATH = (
    "numpy.ma",  # imported by the first np.unique call (numpy 2.x)
    "scipy", "numba", "sympy", "tomllib",  # .npz needs neither SciPy nor a TOML parser
    "traceback",  # only for --debug
    "flexhinf.hji.solution_files", "flexhinf.atomic", "tempfile",  # only with --output
    "flexhinf.hji.measurement",  # only with --measure / a [measurement] table
    "flexhinf.cli.model", "flexhinf.cli.hinf", "flexhinf.cli.sweep", "flexhinf.cli.reproduce",
    "flexhinf.cli.design", "flexhinf.cli.simulate", "flexhinf.cli.hji_measure",
    # removed in the second start-up pass (startup2):
    "argparse", "gettext", "locale", "flexhinf.cli._parser",  # a plain command line is
    # read by flexhinf.cli._fastargs
    "flexhinf.linear.internal_model",  # was imported by flexhinf.linear's __init__
    "flexhinf.series.polymap",  # only for --eval / --output / the text format
    "string",  # series.series spelled string.ascii_lowercase
)


def test_hji_npz_path_imports_only_what_it_needs(tmp_path):
    """Full module names (not only top-level packages) after ``flexhinf hji p.npz``."""
    rng = np.random.default_rng(1)
    n = 4
    spec = tmp_path / "p.npz"
    np.savez(spec, A=rng.standard_normal((n, n)) / 2 - 1.5 * np.eye(n),
             F2=rng.standard_normal((n, n**2)) / n, B=rng.standard_normal((n, 1)),
             Q=np.eye(n), R=np.eye(1))
    code = ("import contextlib, io, json, sys\nfrom flexhinf.cli import main\n"
            "buf = io.StringIO()\nwith contextlib.redirect_stdout(buf):\n"
            f"    rc = main(['hji', {str(spec)!r}, '--order', '3', '--format', 'json'])\n"
            "assert rc == 0 and json.loads(buf.getvalue())['status'] == 'ok'\n"
            "print('MODULES', json.dumps(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("MODULES"))
    mods = set(json.loads(line.split(" ", 1)[1]))
    found = sorted(m for m in mods for bad in NOT_ON_NPZ_PATH
                   if m == bad or m.startswith(bad + "."))
    assert not found, found


def test_help_width_follows_columns(monkeypatch):
    """The help formatter's width: COLUMNS minus 2, as argparse computes it with shutil
    (argparse.HelpFormatter: ``shutil.get_terminal_size().columns - 2``)."""
    import shutil

    from flexhinf.cli import _help_width

    monkeypatch.setenv("COLUMNS", "97")
    assert _help_width() == shutil.get_terminal_size().columns - 2 == 95
    monkeypatch.setenv("COLUMNS", "not-a-number")
    assert _help_width() >= 0


def test_stub_help_matches_the_modules():
    """flexhinf --help lists the commands from cli.COMMANDS: the same text as the parser
    built from every command module (so the table cannot drift from the modules)."""
    assert build_parser(()).format_help() == build_parser().format_help()
    full = build_parser()
    sub = next(a for a in full._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_importable(package):
    mod = importlib.import_module(package)
    names = getattr(mod, "__all__", [])
    ns: dict = {}
    exec(f"from {package} import *", ns)  # noqa: S102 - our own package
    for name in names:
        assert name in ns, f"from {package} import * misses {name}"
        assert getattr(mod, name) is ns[name]
    # a lazily re-exported name is the object of its submodule, also after every
    # submodule has been imported (a submodule named like a function must not shadow it)
    for info in pkgutil.iter_modules(mod.__path__):
        if info.name == "__main__":
            continue
        try:
            importlib.import_module(f"{package}.{info.name}")
        except ModuleNotFoundError as exc:  # optional dependency missing
            pytest.skip(str(exc))
    fresh: dict = {}
    exec(f"from {package} import *", fresh)  # noqa: S102
    for name in names:
        assert fresh[name] is ns[name], f"{package}.{name} changed after importing submodules"
        assert not isinstance(fresh[name], type(mod)), f"{package}.{name} is a module"


def test_unknown_attribute_is_attribute_error():
    import flexhinf.hji

    with pytest.raises(AttributeError, match="no attribute 'solve_hjb'"):
        flexhinf.hji.solve_hjb  # noqa: B018
    assert "solve_hji" in dir(flexhinf.hji)


def test_hji_large_npz_solves_without_numba(tmp_path):
    """A problem that used to need the compiled kernels (bench/hji.py's random problem,
    n = 12, V degree 6: 1.7 million element-equivalents of NumPy-path work, below
    flexhinf._jit.NUMPY_BUDGET) runs through the NumPy paths of every kernel, including
    the large-block ones, and never imports numba or SciPy; its V and u* equal those of
    the same solve with every kernel compiled to rounding (reference: the numba kernels,
    flexhinf._jit.NUMPY_PATHS = False, in a second process)."""
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "bench" / "hji.py"
    spec_ = importlib.util.spec_from_file_location("_bench_hji_problems", path)
    bench = importlib.util.module_from_spec(spec_)
    sys.path.insert(0, str(path.parent))  # (bench/hji.py imports bench/_common.py)
    try:
        spec_.loader.exec_module(bench)
    finally:
        sys.path.pop(0)
    random_problem = bench.random_problem
    n = 12
    A, F, B = random_problem(n, seed=0)
    spec = tmp_path / "p.npz"
    np.savez(spec, A=A, F2=F[0], F3=F[1], B=B, Q=np.eye(n), R=np.eye(1))
    code = ("import json, sys, numpy as np\nimport flexhinf._jit as J\n"
            "J.NUMPY_PATHS = {mode}\n"
            "from flexhinf.hji.spec import read_spec\n"
            "from flexhinf.hji.solver import solve_hji\n"
            f"r = solve_hji(read_spec({str(spec)!r}).problem, gamma=None, order=5)\n"
            "assert r.status == 'ok' and r.residual.lowest_degree == 7, r.residual\n"
            "np.savez(sys.argv[1], *[r.value.block(d) for d in range(2, 7)],"
            " *[r.control.block(d) for d in range(1, 6)])\n"
            "print('HEAVY', json.dumps(sorted(m for m in ('numba', 'scipy')"
            " if m in sys.modules)))")
    heavy = {}
    for mode in ("'auto'", "False"):
        out = subprocess.run([sys.executable, "-c", code.format(mode=mode),
                              str(tmp_path / f"{mode.strip(chr(39))}.npz")],
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
        line = next(ln for ln in out.stdout.splitlines() if ln.startswith("HEAVY"))
        heavy[mode] = json.loads(line.split(" ", 1)[1])
    assert heavy["'auto'"] == [], heavy
    assert "numba" in heavy["False"]
    a, b = np.load(tmp_path / "auto.npz"), np.load(tmp_path / "False.npz")
    for k in a.files:
        scale = np.max(np.abs(b[k]))
        np.testing.assert_allclose(a[k], b[k], rtol=0, atol=1e-12 * scale)


# -------------------------------------------------------- the argparse-free fast path
#: command lines flexhinf.cli._fastargs reads itself; reference: argparse's namespace for
#: the same command line (build_parser, the parser it stands in for)
FAST_LINES = [
    ["hji", "p.npz", "--order", "4"],
    ["hji", "p.npz", "--order", "3", "--format", "json"],
    ["hji", "--order", "3", "p.npz", "--format", "text"],
    ["hji", "--order=3", "p.npz", "--gamma=2.5", "--max-terms", "7"],
    ["--debug", "hji", "p.mat", "--order", "2", "--gamma", "inf", "--force"],
    ["--debug", "--debug", "hji", "p.npz", "--order", "2", "--gamma", "1e3"],
    ["hji", "p.npz", "--order", "2", "--var", "A=Amat", "--var", "F2=N2",
     "--spec-convention", "ppr"],
    ["hji", "p.npz", "--order", "2", "--output", "o.mat", "--convention", "kronecker",
     "--eval", "pts.json", "--allow-coupling-failure"],
    ["hji", "p.npz", "--order", "2", "--export-c", "c", "--export-m", "m", "--export-py",
     "py", "--prefix", "ctl"],
    ["hji", "p.npz", "--order", "2", "--order", "5", "--format", "json", "--format", "text"],
    ["hji", "", "--order", "1"],
]

#: command lines it must hand to argparse (help, abbreviations, negative values, nargs,
#: bad or missing values, extra arguments, other commands, top-level options)
SLOW_LINES = [
    ["hji", "--help"], ["hji", "-h"], ["hji", "p.npz", "--order", "3", "-h"],
    ["hji", "p.npz", "--ord", "3"], ["hji", "p.npz", "--order", "-3"],
    ["hji", "p.npz", "--order", "3", "--gamma", "-1"], ["hji", "p.npz", "--order=-3"],
    ["hji", "p.npz", "--order", "x"], ["hji", "p.npz", "--order", "3", "--format", "xml"],
    ["hji", "p.npz"], ["hji", "--order", "3"], ["hji", "p.npz", "q.npz", "--order", "3"],
    ["hji", "p.npz", "--order"], ["hji", "p.npz", "--order", "3", "--measure"],
    ["hji", "p.npz", "--order", "3", "--measure", "m.toml"],
    ["hji", "p.npz", "--order", "3", "--", "x"], ["hji", "-", "--order", "3"],
    ["hji", "p.npz", "--order", "3", "--force=1"], ["hji", "p.npz", "--order", "3", "--debug"],
    ["--version", "hji"], ["--debu", "hji", "p.npz", "--order", "3"], ["hji"], [],
    ["model", "--modes", "2"], ["design", "--help"], ["--help"],
]


@pytest.mark.parametrize("argv", FAST_LINES, ids=" ".join)
def test_fast_parse_equals_argparse(argv):
    from flexhinf.cli import _command_of
    from flexhinf.cli._fastargs import fast_parse
    from flexhinf.cli._parser import build_parser as full_parser

    fast = fast_parse(argv, _command_of(argv))
    assert fast is not None, argv
    ref = full_parser().parse_args(argv)  # every command's parser, as before
    assert vars(fast) == vars(ref)
    assert fast.func is ref.func


@pytest.mark.parametrize("argv", SLOW_LINES, ids=lambda a: " ".join(a) or "(empty)")
def test_fast_parse_hands_the_rest_to_argparse(argv):
    from flexhinf.cli import _command_of
    from flexhinf.cli._fastargs import fast_parse

    assert fast_parse(argv, _command_of(argv)) is None


def test_fast_path_help_and_errors_are_argparse_s(capsys):
    """A command line the fast path does not take gets argparse's help / usage error, the
    same as with every command's parser built (exit 0 / 2, same text)."""
    from flexhinf.cli import main
    from flexhinf.cli._parser import build_parser as full_parser

    for argv, code in ((["hji", "--help"], 0), (["hji", "p.npz", "--order", "x"], 2),
                       (["hji", "p.npz", "--ord", "3", "--format", "xml"], 2)):
        assert main(argv) == code
        got = capsys.readouterr()
        with pytest.raises(SystemExit) as exc:
            full_parser().parse_args(argv)
        assert exc.value.code == code
        ref = capsys.readouterr()
        assert (got.out, got.err) == (ref.out, ref.err)


def test_help_output_unchanged_by_the_split():
    """``flexhinf --help`` (stub parsers) equals the full parser's help, and the hji
    sub-parser built alone (no stubs) has the same help as inside the full parser."""
    from flexhinf.cli._parser import build_parser as full_parser

    def hji_help(parser):
        sub = next(a for a in parser._actions if a.dest == "command")
        return sub.choices["hji"].format_help()

    assert hji_help(full_parser(("hji",), stubs=False)) == hji_help(full_parser())


def test_internal_model_not_shadowed_by_its_submodule():
    """flexhinf.linear.internal_model is the function whichever is imported first (the
    package no longer imports the submodule eagerly)."""
    code = ("import sys, types\nimport flexhinf.linear as L\n"
            "assert 'flexhinf.linear.internal_model' not in sys.modules\n"
            "import flexhinf.linear.internal_model\n"
            "from flexhinf.linear.internal_model import internal_model as f\n"
            "assert L.internal_model is f and not isinstance(L.internal_model, types.ModuleType)\n"
            "from flexhinf.linear import internal_model\nassert internal_model is f\n"
            "print('OK')")
    assert _loaded_after(code)["stdout"].startswith("OK")
    code2 = ("import types\nfrom flexhinf.linear.regulator import design_regulator\n"
             "import flexhinf.linear as L\nassert callable(L.internal_model)\n"
             "assert not isinstance(L.internal_model, types.ModuleType)\nprint('OK')")
    assert _loaded_after(code2)["stdout"].startswith("OK")


#: the dataclasses created on the ``flexhinf hji p.npz --format json`` path: the public
#: result / problem objects only (creating one costs about 1 ms; private helpers such as
#: linear.riccati._Attempt and series.linsub.RotationPlan are plain classes)
HJI_PATH_DATACLASSES = {
    "flexhinf.linear.riccati.RiccatiResult", "flexhinf.linear.riccati.GammaResult",
    "flexhinf.hji.problem.HJIProblem", "flexhinf.hji.solver.SizeEstimate",
    "flexhinf.hji.solver.ResidualReport", "flexhinf.hji.solver.HJIResult",
    "flexhinf.hji.spec_files.ArrayFile", "flexhinf.hji.kron_spec.LoadedSpec",
}


def _small_spec(tmp_path, *, seed):
    """A random n = 3 quadratic-drift HJB spec (stable A) as ``tmp_path / "p.npz"``."""
    rng = np.random.default_rng(seed)
    n = 3
    spec = tmp_path / "p.npz"
    np.savez(spec, A=rng.standard_normal((n, n)) - 2 * np.eye(n),
             F2=rng.standard_normal((n, n**2)) / n, B=rng.standard_normal((n, 1)),
             Q=np.eye(n), R=np.eye(1))
    return spec


def test_hji_npz_path_creates_only_public_dataclasses(tmp_path):
    spec = _small_spec(tmp_path, seed=2)
    code = ("import contextlib, dataclasses, io, json, sys\nfrom flexhinf.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    assert main(['hji', {str(spec)!r}, '--order', '3', '--format', 'json']) == 0\n"
            "found = sorted(f'{m}.{k}' for m, mod in list(sys.modules.items())\n"
            "               if m.startswith('flexhinf') and mod is not None\n"
            "               for k, v in vars(mod).items() if isinstance(v, type)\n"
            "               and dataclasses.is_dataclass(v) and v.__module__ == m)\n"
            "print('DC', json.dumps(found))")
    out = _loaded_after(code)["stdout"]
    line = next(ln for ln in out.splitlines() if ln.startswith("DC"))
    found = set(json.loads(line[3:]))
    assert found <= HJI_PATH_DATACLASSES, sorted(found - HJI_PATH_DATACLASSES)
    assert {"flexhinf.hji.solver.HJIResult", "flexhinf.linear.riccati.RiccatiResult"} <= found


def test_fast_path_steps_aside_for_parsers_it_cannot_record(monkeypatch):
    """A register() using what the recorder lacks (an argument group) or registering
    several commands leaves the command to argparse, not to a wrong namespace."""
    import types

    from flexhinf.cli import _fastargs as FA

    def with_group(sub):
        p = sub.add_parser("hji")
        p.add_argument_group("extra").add_argument("--x")

    def two(sub):
        sub.add_parser("hji")
        sub.add_parser("hji2")

    for reg in (with_group, two):
        monkeypatch.setattr(FA, "_TABLES", {})
        fake = types.SimpleNamespace(register=reg)
        monkeypatch.setattr(FA, "importlib",
                            types.SimpleNamespace(import_module=lambda name, m=fake: m))
        assert FA.fast_parse(["hji", "p.npz", "--order", "3"], "hji") is None


def test_gc_paused_only_for_the_imports_of_a_command_line_process(tmp_path):
    """``python -m flexhinf hji`` (main() without argv) pauses the cyclic garbage collector
    for the imports only: it is running again, with the imported objects frozen, when the
    solve starts, and after a command that fails before its imports are done; main(argv)
    (tests, scripts) leaves the collector alone."""
    spec = _small_spec(tmp_path, seed=3)
    probe = ("import contextlib, gc, io, sys\nimport flexhinf.hji.solver as S\n"
             "orig = S.solve_hji\nseen = []\n"
             "def spy(*a, **k):\n"
             "    seen.append((gc.isenabled(), gc.get_freeze_count() > 0))\n"
             "    return orig(*a, **k)\n"
             "S.solve_hji = spy\nfrom flexhinf.cli import main\n"
             "sys.argv = ['flexhinf'] + sys.argv[1:]\n"
             "with contextlib.redirect_stdout(io.StringIO()):\n"
             "    rc = main()\n"
             "print('GC', rc, seen, gc.isenabled())")
    base = ["hji", str(spec), "--order", "3", "--format", "json"]
    for extra, want in (([], "GC 0 [(True, True)] True"),
                        (["--max-terms", "-1"], "GC 2 [] True")):
        out = subprocess.run([sys.executable, "-c", probe, *base, *extra],
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        assert out.stdout.strip().splitlines()[-1] == want
    code = ("import contextlib, gc, io\nfrom flexhinf.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    rc = main({base!r})\n"
            "print('GC', rc, gc.isenabled(), gc.get_freeze_count())")
    assert _loaded_after(code)["stdout"].splitlines()[0] == "GC 0 True 0"


_TOKENS = ["hji", "--debug", "p.npz", "q.mat", "", "3", "-3", "x", "1e3", "inf", "nan",
           "--order", "--order=2", "--ord", "--gamma", "--gamma=-1", "--format", "json",
           "text", "xml", "--eval", "--force", "--force=1", "--max-terms", "--var",
           "A=Amat", "--spec-convention", "ppr", "--output", "--convention", "kronecker",
           "--export-c", "--prefix", "--measure", "m.toml", "--allow-coupling-failure",
           "--", "-h", "--help", "-", "model"]


@settings(max_examples=400, deadline=None)
@given(st.lists(st.sampled_from(_TOKENS), max_size=9))
def test_fast_parse_never_disagrees_with_argparse(argv):
    # law (reference: argparse itself, the parser the fast path stands in for): whenever
    # fast_parse accepts a command line, argparse accepts it too and gives the same namespace
    from flexhinf.cli import _command_of
    from flexhinf.cli._fastargs import fast_parse
    from flexhinf.cli._parser import build_parser as full_parser

    fast = fast_parse(argv, _command_of(argv))
    if fast is None:
        return
    try:
        ref = full_parser().parse_args(argv)
    except SystemExit as exc:  # pragma: no cover - the failure this test exists to catch
        raise AssertionError(f"fast path accepted {argv!r}, argparse refused it") from exc
    assert vars(fast) == vars(ref)
    assert fast.func is ref.func
