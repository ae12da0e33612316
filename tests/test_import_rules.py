"""Import rules of DESIGN.md: no package imports another package's private names, the
packages of ``flexhinf`` form no import cycle, and no lower layer references a higher one
(data flows params -> models -> (linear | series -> hji) -> sim -> analysis -> experiments
-> report/cli; export beside sim), by an import or by a ``"flexhinf.pkg.module:function"``
string that is imported later (a task registry, a plugin table).

Both are checked on the source text (AST), so lazy imports inside functions count too: a
lazy import hides a cycle from the interpreter, not from the design.

Private: a dotted path component starting with ``_`` (not a dunder).  ``a.b._c`` is private
to the package ``a.b`` (to the package holding it, if ``a.b`` is a module) and may be used by
modules inside that package (and its subpackages) only;
this is Python's own convention, so ``flexhinf._version`` (the root package's version
module) is usable everywhere in ``flexhinf``.
Packages: the first-level subpackages (``flexhinf.linear``, ...) and the top-level modules
(``flexhinf.validation``, ...); the root ``flexhinf/__init__.py`` (the re-export facade) and
``__main__`` are left out, since they import from every package by design.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import flexhinf
import flexhinf.analysis.detectability
import flexhinf.linear.detectability

SRC = Path(flexhinf.__file__).resolve().parent
ROOT = "flexhinf"

# (importing module, private path) -> why it is allowed for now.  Each entry must still occur
# (a stale entry fails the test, so the list shrinks as the code is fixed).
ALLOWED_PRIVATE: dict[tuple[str, str], str] = {
    ("flexhinf.hji.lie", "flexhinf.series._kernels"):
        "the Lie solver's triangular solve is a compiled series kernel; series/* is being "
        "edited (issue 13 item 4, branch scale), so the rename waits for that merge",
}
# package-level cycles allowed (frozenset of packages) -> why.  Empty: none is.
ALLOWED_CYCLES: dict[frozenset[str], str] = {}

#: layer of each first-level package (DESIGN.md "Data flows one way"); a package may use
#: its own and lower layers only.  Top-level modules (params, beam, validation, exceptions,
#: atomic, examples, ...) are layer 0.
LAYERS: dict[str, int] = {
    "flexhinf.models": 1, "flexhinf.linear": 2, "flexhinf.series": 2, "flexhinf.hji": 3,
    "flexhinf.sim": 4, "flexhinf.export": 4, "flexhinf.analysis": 5,
    "flexhinf.experiments": 6, "flexhinf.report": 7, "flexhinf.cli": 7,
}
# (importing module, higher package) -> why it is allowed for now.  Each entry must still
# occur.
ALLOWED_UPWARD: dict[tuple[str, str], str] = {
    ("flexhinf.export.run", "flexhinf.analysis"):
        "running an exported controller reports analysis.metrics.step_metrics; export/* is "
        "being edited (branch ofdesign), so where export.run belongs waits for that merge",
}
#: a string naming a module's function, imported later by whoever reads it
_REF = re.compile(r"^(flexhinf(?:\.\w+)+):\w+$")


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).with_suffix("")
        parts = [ROOT, *rel.parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(mod: str) -> bool:
    return MODULES.get(mod, Path()).name == "__init__.py"


def _resolve(mod: str, node: ast.ImportFrom) -> str:
    """Absolute module named by a (possibly relative) ``from X import`` in module ``mod``."""
    if node.level == 0:
        return node.module or ""
    base = mod.split(".") if _is_package(mod) else mod.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(mod: str) -> list[tuple[str, int]]:
    """Every flexhinf path imported or accessed as ``alias._name`` in ``mod`` (with line)."""
    tree = ast.parse(MODULES[mod].read_text(encoding="utf-8"))
    bound: dict[str, str] = {}
    out: list[tuple[str, int]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == ROOT:
                    out.append((a.name, node.lineno))
                    bound[a.asname or a.name.split(".")[0]] = a.asname and a.name or ROOT
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(mod, node)
            if base.split(".")[0] != ROOT:
                continue
            for a in node.names:
                full = f"{base}.{a.name}"
                out.append((full, node.lineno))
                bound[a.asname or a.name] = full
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in bound and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            out.append((f"{bound[node.value.id]}.{node.attr}", node.lineno))
    return out


def _string_refs(mod: str) -> list[tuple[str, int]]:
    """``"flexhinf.a.b:function"`` string constants of ``mod``, as ``flexhinf.a.b.function``."""
    tree = ast.parse(MODULES[mod].read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            m = _REF.match(node.value.strip())
            if m:
                out.append((node.value.strip().replace(":", "."), node.lineno))
    return out


def _private_violation(importer: str, path: str) -> str | None:
    """The private prefix of ``path`` that ``importer`` may not use, or None."""
    parts = path.split(".")
    for i, p in enumerate(parts):
        if p.startswith("_") and not p.startswith("__"):
            owner = ".".join(parts[:i])
            if owner in MODULES and not _is_package(owner):
                owner = owner.rpartition(".")[0]  # a module's private name: its package's
            if importer != owner and not importer.startswith(owner + "."):
                return ".".join(parts[: i + 1])
            # a private module of one's own package: what it exports is its own business
            return None
    return None


def _package(mod: str) -> str | None:
    parts = mod.split(".")
    if len(parts) < 2 or parts[1] == "__main__":
        return None
    return ".".join(parts[:2])


def test_no_private_name_is_imported_across_packages():
    found: dict[tuple[str, str], int] = {}
    for mod in MODULES:
        for path, line in _imports(mod):
            bad = _private_violation(mod, path)
            if bad is not None:
                found.setdefault((mod, bad), line)
    unexpected = {k: v for k, v in found.items() if k not in ALLOWED_PRIVATE}
    assert not unexpected, "private names imported from another package (make them public " \
        "in the lower package): " + "; ".join(f"{m} line {ln} uses {p}"
                                              for (m, p), ln in sorted(unexpected.items()))
    stale = sorted(set(ALLOWED_PRIVATE) - set(found))
    assert not stale, f"ALLOWED_PRIVATE entries no longer needed (remove them): {stale}"


def _target_package(path: str) -> str | None:
    """The package of the longest prefix of ``path`` that is a module of flexhinf."""
    parts = path.split(".")
    while parts and ".".join(parts) not in MODULES:
        parts.pop()
    return _package(".".join(parts)) if parts else None


def _layer(pkg: str) -> int:
    return LAYERS.get(pkg, 0)


def _upward(importer: str, target: str | None) -> bool:
    src = _package(importer)
    return (src is not None and target is not None and target != src
            and _layer(target) > _layer(src))


def test_no_lower_layer_references_a_higher_one():
    found: dict[tuple[str, str], tuple[int, str]] = {}
    for mod in MODULES:
        for path, line in _imports(mod) + _string_refs(mod):
            dst = _target_package(path)
            if _upward(mod, dst):
                found.setdefault((mod, str(dst)), (line, path))
    unexpected = {k: v for k, v in found.items() if k not in ALLOWED_UPWARD}
    assert not unexpected, "a lower layer references a higher one (move the code up, or " \
        "the shared part down): " + "; ".join(f"{m} line {ln} uses {p}"
                                             for (m, _), (ln, p) in sorted(unexpected.items()))
    stale = sorted(set(ALLOWED_UPWARD) - set(found))
    assert not stale, f"ALLOWED_UPWARD entries no longer needed (remove them): {stale}"


def _package_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for mod in MODULES:
        src = _package(mod)
        if src is None:
            continue
        graph.setdefault(src, set())
        for path, _ in _imports(mod):
            # the longest prefix that is a module of flexhinf
            parts = path.split(".")
            while parts and ".".join(parts) not in MODULES:
                parts.pop()
            dst = _package(".".join(parts)) if parts else None
            if dst is not None and dst != src:
                graph[src].add(dst)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_packages_form_no_import_cycle():
    cycles = [c for c in _cycles(_package_graph()) if c not in ALLOWED_CYCLES]
    assert not cycles, "package-level import cycles: " + "; ".join(
        " <-> ".join(sorted(c)) for c in cycles)


# --- the checker itself catches what it should (synthetic cases, independent of the code) ---

@pytest.mark.parametrize(("importer", "path", "bad"), [
    ("flexhinf.cli.hinf", "flexhinf.linear.regulator._disturbance_matrix",
     "flexhinf.linear.regulator._disturbance_matrix"),
    ("flexhinf.sim._loop", "flexhinf.models._kernels", "flexhinf.models._kernels"),
    ("flexhinf.models.arm", "flexhinf.models._kernels", None),       # own package
    ("flexhinf.hji.regulators", "flexhinf.hji._riccati.solve", None),  # own package
    ("flexhinf.analysis.validity", "flexhinf.analysis.domains._X", None),  # own package
    ("flexhinf.sim.sweep", "flexhinf.analysis.domains._X", "flexhinf.analysis.domains._X"),
    ("flexhinf.cli.reproduce", "flexhinf._version.__version__", None),  # root's module
    ("flexhinf.linear.riccati", "flexhinf.linear.checks.square", None),  # public
    ("flexhinf.hji.solver", "flexhinf.linear.riccati.__all__", None),   # dunder
])
def test_private_rule(importer, path, bad):
    assert _private_violation(importer, path) == bad


@pytest.mark.parametrize(("importer", "path", "up"), [
    # the task registry that sim/sweep_spec.py held before it moved to experiments/
    ("flexhinf.sim.sweep_spec", "flexhinf.analysis.sweep_tasks.arm_step", True),
    ("flexhinf.sim.sweep_spec", "flexhinf.experiments.steps.max_step_task", True),
    ("flexhinf.experiments.sweep_tasks", "flexhinf.sim.sweep_spec.register_tasks", False),
    ("flexhinf.hji.regulators", "flexhinf.linear.riccati", False),
    ("flexhinf.linear.riccati", "flexhinf.series.poly", False),    # same layer
    ("flexhinf.analysis.validity", "flexhinf.examples.scalar.X", False),  # layer 0
    ("flexhinf.models.arm", "flexhinf.cli.main", True),
])
def test_layer_rule(importer, path, up):
    assert _upward(importer, _package(".".join(path.split(".")[:2]))) is up


def test_string_references_are_found():
    refs = {p for m in MODULES for p, _ in _string_refs(m)}
    assert "flexhinf.experiments.sweep_tasks.arm_step" in refs  # experiments.sweep_tasks.TASKS


def test_cycle_finder_finds_a_two_package_cycle_and_ignores_a_chain():
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [frozenset({"a", "b"})]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_detectability_lives_in_linear_and_analysis_re_exports_it():
    lin, ana = flexhinf.linear.detectability, flexhinf.analysis.detectability
    for name in lin.__all__:
        assert getattr(ana, name) is getattr(lin, name)
