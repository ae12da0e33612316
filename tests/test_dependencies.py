"""Lean install (issue 14 item 7): every imported third-party package is declared in
pyproject.toml; packages of an optional extra are imported lazily (inside a function), so the
base install imports every module; a feature that needs a missing extra says which one."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from pathlib import Path

import pytest

import flexhinf
from flexhinf.exceptions import ExecutorError

SRC = Path(flexhinf.__file__).resolve().parent
# the checkout under test (in CI the package itself is installed in site-packages)
PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"
# import name -> distribution name, where they differ (none today; listed here if one does)
DIST_OF: dict[str, str] = {}


def _project() -> dict:
    return tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["project"]


def _name(req: str) -> str:
    m = re.match(r"[A-Za-z0-9_.-]+", req)
    assert m, req
    return m.group(0).lower().replace("_", "-")


def _third_party_imports() -> dict[str, list[tuple[str, bool]]]:
    """import name -> [(module file, imported at module level?)]."""
    out: dict[str, list[tuple[str, bool]]] = {}
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        top: set[int] = set()
        stack = list(tree.body)  # what runs at import: module level, if / try / class bodies
        while stack:
            node = stack.pop()
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                continue
            top.add(id(node))
            stack.extend(ast.iter_child_nodes(node))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for n in names:
                root = n.split(".")[0]
                if root in sys.stdlib_module_names or root == "flexhinf":
                    continue
                out.setdefault(root, []).append((str(path.relative_to(SRC)), id(node) in top))
    return out


def test_every_imported_package_is_declared():
    proj = _project()
    base = {_name(r) for r in proj["dependencies"]}
    extras = {_name(r) for reqs in proj["optional-dependencies"].values() for r in reqs}
    missing = sorted(m for m in _third_party_imports()
                     if DIST_OF.get(m, m).lower() not in base | extras)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"


def test_optional_extras_are_imported_lazily():
    proj = _project()
    base = {_name(r) for r in proj["dependencies"]}
    eager = sorted((m, f) for m, uses in _third_party_imports().items()
                   if DIST_OF.get(m, m).lower() not in base for f, top in uses if top)
    assert not eager, ("a package of an optional extra is imported at module level (the base "
                       f"install could not import that module): {eager}")


def test_base_install_has_no_dask():
    # the README's two commands (pip install ., flexhinf reproduce --fast) run without Dask
    assert "dask" not in {_name(r) for r in _project()["dependencies"]}
    assert any(_name(r) == "dask" for r in _project()["optional-dependencies"]["cluster"])


@pytest.fixture
def no_dask(monkeypatch):
    # None in sys.modules makes `import dask.distributed` raise ImportError
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)


def test_scheduler_without_the_extra_names_it(no_dask):
    from flexhinf.sim.sweep import connect_scheduler

    with pytest.raises(ExecutorError, match=r"pip install 'flexhinf\[cluster\]'"):
        connect_scheduler("tcp://127.0.0.1:1")


def test_dask_executor_without_the_extra_names_it(no_dask, tmp_path):
    from flexhinf.experiments.sweep_tasks import sleep_task
    from flexhinf.sim.sweep import run_sweep

    with pytest.raises(ExecutorError, match=r"extra 'cluster'"):
        run_sweep([{"i": 1}], sleep_task, db=tmp_path / "d.sqlite", workers=1,
                  executor="dask", progress=False)
