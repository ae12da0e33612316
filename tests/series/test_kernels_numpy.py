"""The NumPy paths of the series kernels (flexhinf.series._kernels_numpy) against the
kernels' own loops run as plain Python (``LazyKernel.py_func``, the reference: the code
numba compiles, executed by the interpreter) on small random inputs, and the dispatch rule
(small calls never import numba)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from flexhinf import _jit
from flexhinf.series import _kernels as K
from flexhinf.series import _kernels_numpy as KN
from flexhinf.series.linsub import _heads
from flexhinf.series.monomials import down_table, exponents, product_table, term_table


def _both(kernel, numpy_impl, make_args):
    """Run the Python reference and the NumPy path on identical copies of the inputs."""
    a_ref, a_np = make_args(), make_args()
    r_ref = kernel.py_func(*a_ref)
    r_np = numpy_impl(*a_np)
    return a_ref, a_np, r_ref, r_np


@pytest.mark.parametrize("cplx", [False, True])
def test_scatters(cplx):
    rng = np.random.default_rng(0)
    dt = complex if cplx else float

    def rnd(*shape):
        x = rng.standard_normal(shape)
        return (x + 1j * rng.standard_normal(shape)) if cplx else x

    out0 = rnd(15, 3)
    idx = rng.integers(0, 15, 40)  # repeated indices: the adds must accumulate
    vals = rnd(40, 3)
    a, b, _, _ = _both(K.scatter_add, KN.scatter_add,
                       lambda: (out0.copy(), idx, vals))
    np.testing.assert_allclose(b[0], a[0], rtol=1e-14, atol=1e-14)
    o1 = rnd(15)
    a, b, _, _ = _both(K.scatter_add_1d, KN.scatter_add_1d,
                       lambda: (o1.copy(), idx, vals[:, 0].copy()))
    np.testing.assert_allclose(b[0], a[0], rtol=1e-14, atol=1e-14)
    table = product_table(3, 2, 2).astype(np.int64)
    n_out = int(table.max()) + 1
    A, B = rnd(table.shape[0]), rnd(table.shape[1])
    A[1] = 0  # the kernel skips zero rows; the result must not depend on it
    a, b, _, _ = _both(K.outer_scatter, KN.outer_scatter,
                       lambda: (np.zeros(n_out, dtype=dt), table, A, B))
    np.testing.assert_allclose(b[0], a[0], rtol=1e-13, atol=1e-14)
    A2, B2 = rnd(table.shape[0], 2), rnd(table.shape[1], 2)
    a, b, _, _ = _both(K.dot_scatter, KN.dot_scatter,
                       lambda: (np.zeros(n_out, dtype=dt), table, A2, B2))
    np.testing.assert_allclose(b[0], a[0], rtol=1e-13, atol=1e-14)
    # scatter_table on a column slice of the table and a strided (moved-axes) view of vals,
    # as block_contract calls it; reference: the kernel's own loop run as Python
    V = np.moveaxis(rnd(table.shape[0], 3, table.shape[1]), 2, 1)[:, 1:4]
    a, b, _, _ = _both(K.scatter_table, KN.scatter_table,
                       lambda: (np.zeros((n_out, 3), dtype=dt), table[:, 1:4], V))
    np.testing.assert_allclose(b[0], a[0], rtol=1e-13, atol=1e-14)


def test_binary_forms_and_rotation():
    rng = np.random.default_rng(1)
    g = rng.standard_normal(4) + 1j * rng.standard_normal(4)
    d = 5
    a, b, _, _ = _both(K.binary_form_matrices, KN.binary_form_matrices,
                       lambda: (*map(complex, g), d, np.zeros((d + 1,) * 3, dtype=complex)))
    np.testing.assert_allclose(b[-1], a[-1], rtol=1e-13, atol=1e-14)
    # (x + 2y)^1 (3x + 4y)^1 = 3x^2 + 10xy + 8y^2: s = 2, p = 1 (independent by hand)
    sm = np.zeros((3, 3, 3), dtype=complex)
    KN.binary_form_matrices(1.0, 2.0, 3.0, 4.0, 2, sm)
    np.testing.assert_allclose(sm[2, :, 1], [3, 10, 8])
    smats = a[-1]
    n = 4
    for r in range(n - 1):
        heads, sums = _heads(n, d, r)
        block = rng.standard_normal((exponents(n, d).shape[0], 2)) + 0j
        a, b, _, _ = _both(K.rotate_pairs, KN.rotate_pairs,
                           lambda block=block, heads=heads, sums=sums, r=r:
                           (block.copy(), heads, sums, down_table(n, d)[r], smats))
        np.testing.assert_allclose(b[0], a[0], rtol=1e-12, atol=1e-13)
        assert np.array_equal(b[0], a[0])  # einsum sums in the loop's order


@pytest.mark.parametrize("n,d", [(2, 3), (4, 4), (5, 3)])
def test_lie_triangular_solve(n, d):
    rng = np.random.default_rng(n * 10 + d)
    T = np.triu(rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n)))
    T[np.diag_indices(n)] = -1.0 - rng.random(n) + 1j * rng.standard_normal(n)
    T[0, n - 1] = 0.0  # a zero coupling (the kernel skips it)
    N = exponents(n, d).shape[0]
    rhs = rng.standard_normal(N) + 1j * rng.standard_normal(N)
    args = lambda: (exponents(n, d), term_table(n, d), T, rhs, np.zeros(N, dtype=complex))  # noqa: E731
    a, b, m_ref, m_np = _both(K.lie_triangular_solve, KN.lie_triangular_solve, args)
    np.testing.assert_allclose(b[-1], a[-1], rtol=1e-12, atol=1e-13)
    assert m_np == pytest.approx(m_ref, rel=1e-14)


def test_eval_monomials():
    rng = np.random.default_rng(3)
    X = rng.standard_normal((6, 3))
    E = rng.integers(0, 4, (10, 3))
    C = rng.standard_normal((10, 2))
    a, b, _, _ = _both(K.eval_monomials, KN.eval_monomials,
                       lambda: (X, E, C, np.empty((6, 2))))
    np.testing.assert_allclose(b[-1], a[-1], rtol=1e-13, atol=1e-14)
    # by hand: x0^2 x2 at (2, 5, -1) is -4
    out = np.empty((1, 1))
    KN.eval_monomials(np.array([[2.0, 5.0, -1.0]]), np.array([[2, 0, 1]]),
                      np.array([[1.0]]), out)
    assert out[0, 0] == -4.0


def test_dispatch_rule():
    """Scatters take their NumPy path at every size (bit-identical to the loop); the
    polynomial evaluation only below EVAL_MAX."""
    kern = K.scatter_add
    kern._load_numpy_paths()
    big = (np.zeros((4, 1)), np.zeros(300_000, dtype=np.int64), np.ones((300_000, 1)))
    assert kern._use(*big)
    ev = K.eval_monomials
    ev._load_numpy_paths()
    X = np.zeros((KN.EVAL_MAX + 1, 1))
    assert not ev._use(X, np.zeros((1, 1), dtype=np.int64), np.ones((1, 1)), np.empty((1, 1)))
    assert isinstance(kern, _jit.LazyKernel)


def test_large_scatters_bit_identical():
    """The NumPy scatters add in the loop's order: equal to the bit to the kernel's own
    loop run as Python (2-D targets, column slices of a product table, complex values)."""
    rng = np.random.default_rng(7)
    table = product_table(6, 2, 3)  # (21, 56), into 252 monomials of degree 5
    n_out = int(table.max()) + 1
    for cplx in (False, True):
        V = rng.standard_normal((table.shape[0], table.shape[1], 2))
        out0 = rng.standard_normal((n_out, 2))
        if cplx:
            V = V + 1j * rng.standard_normal(V.shape)
            out0 = out0 + 1j * rng.standard_normal(out0.shape)
        a, b, _, _ = _both(K.scatter_table, KN.scatter_table,
                           lambda out0=out0, V=V: (out0.copy(), table[:, 5:40], V[:, 5:40]))
        assert np.array_equal(a[0], b[0])
        idx = rng.integers(0, n_out, 5000)
        vals = rng.standard_normal((5000, 2)) * (1 + 1j if cplx else 1)
        a, b, _, _ = _both(K.scatter_add, KN.scatter_add,
                           lambda out0=out0, idx=idx, vals=vals: (out0.copy(), idx, vals))
        assert np.array_equal(a[0], b[0])


@pytest.mark.parametrize("n,d", [(9, 5), (7, 6)])
def test_large_block_paths(n, d, monkeypatch):
    """Blocks above BLOCK_MAX (here lowered to 100): the per-chain products of
    rotate_pairs and the per-level gathers of the triangular solve, against the kernels'
    loops run as Python (reference) and against the small-block forms."""
    rng = np.random.default_rng(n + d)
    N = exponents(n, d).shape[0]
    assert N > 100
    sm = np.zeros((d + 1,) * 3, dtype=complex)
    g = rng.standard_normal(4) + 1j * rng.standard_normal(4)
    K.binary_form_matrices.py_func(*map(complex, g), d, sm)
    block0 = rng.standard_normal((N, 1)) + 1j * rng.standard_normal((N, 1))
    T = np.triu(rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n)))
    T[np.diag_indices(n)] = -1.0 - rng.random(n) + 1j * rng.standard_normal(n)
    T[0, n - 1] = 0.0
    rhs = rng.standard_normal(N) + 1j * rng.standard_normal(N)
    res = {}
    for bmax in (10**9, 100):
        monkeypatch.setattr(KN, "BLOCK_MAX", bmax)
        for r in range(n - 1):
            heads, sums = _heads(n, d, r)
            a, b, _, _ = _both(K.rotate_pairs, KN.rotate_pairs,
                               lambda heads=heads, sums=sums, r=r:
                               (block0.copy(), heads, sums, down_table(n, d)[r], sm))
            # einsum sums in the loop's order: the same numbers
            assert np.array_equal(b[0], a[0])
        args = lambda: (exponents(n, d), term_table(n, d), T, rhs,  # noqa: E731
                        np.zeros(N, dtype=complex))
        a, b, m_ref, m_np = _both(K.lie_triangular_solve, KN.lie_triangular_solve, args)
        np.testing.assert_allclose(b[-1], a[-1], rtol=1e-12, atol=1e-13)
        assert m_np == pytest.approx(m_ref, rel=1e-14)
        res[bmax] = b[-1]
    np.testing.assert_allclose(res[100], res[10**9], rtol=1e-12, atol=1e-13)


def test_rotation_matrices_stack_bit_identical():
    """linsub.rotation_matrices (all rotations at once) equals the NumPy path of
    binary_form_matrices rotation by rotation to the bit, for every truncation degree."""
    from flexhinf.series.linsub import rotation_matrices

    rng = np.random.default_rng(11)
    G = rng.standard_normal((9, 2, 2)) + 1j * rng.standard_normal((9, 2, 2))
    S = rotation_matrices(G, 7)
    for k in range(9):
        for smax in (3, 7):
            o = np.zeros((smax + 1,) * 3, dtype=complex)
            KN.binary_form_matrices(*map(complex, G[k].ravel()), smax, o)
            assert np.array_equal(o, S[k, :smax + 1, :smax + 1, :smax + 1])
    # and to rounding the kernel's recurrence (reference: its loop run as Python)
    o = np.zeros((8, 8, 8), dtype=complex)
    K.binary_form_matrices.py_func(*map(complex, G[0].ravel()), 7, o)
    np.testing.assert_allclose(S[0], o, rtol=1e-13, atol=1e-14)


def test_budget_rule(monkeypatch):
    """'auto': NumPy paths until NUMPY_BUDGET elements of work were done in them (or numba
    is loaded), then the compiled kernel -- seen on which function runs."""
    calls = []
    kern = _jit.njit(cache=False)(lambda x: calls.append("numba") or x)
    kern._paths_loaded = True
    kern.numpy_path(lambda x: True)(lambda x: calls.append("numpy") or x)
    monkeypatch.setattr(_jit, "NUMPY_PATHS", "auto")
    monkeypatch.setattr(_jit, "_numpy_work", 0)
    monkeypatch.setattr(_jit, "NUMPY_BUDGET", 10**9)
    monkeypatch.delitem(sys.modules, "numba", raising=False)
    kern.__dict__["_dispatcher"] = kern.py_func  # stands for the compiled kernel
    kern(1)
    assert calls == ["numpy"]
    assert _jit._numpy_work == _jit.CALL_COST  # no work function: the call cost only
    monkeypatch.setattr(_jit, "NUMPY_BUDGET", _jit.CALL_COST)  # budget spent
    kern(1)
    assert calls == ["numpy", "numba"]
    monkeypatch.setattr(_jit, "NUMPY_PATHS", True)
    kern(1)
    monkeypatch.setattr(_jit, "NUMPY_PATHS", False)
    kern(1)
    assert calls == ["numpy", "numba", "numpy", "numba"]


def test_small_solve_does_not_import_numba():
    code = ("import sys, numpy as np\n"
            "from flexhinf.hji import from_kronecker, solve_hji\n"
            "A = np.array([[-1.0, 0.3], [0.0, -2.0]]); F2 = np.ones((2, 4)) * 0.1\n"
            "B = np.array([[0.0], [1.0]])\n"
            "r = solve_hji(from_kronecker(A, [F2], B), gamma=None, order=3)\n"
            "assert r.residual.lowest_degree == 5, r.residual\n"
            "print('numba' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_solve_same_with_and_without_numpy_paths(monkeypatch):
    """The whole HJB solve (bench/hji.py-style random problem, n = 4, V degree 5) with
    every kernel compiled equals the one through the NumPy paths."""
    from flexhinf.hji import from_kronecker, solve_hji

    rng = np.random.default_rng(0)
    n = 4
    A = rng.standard_normal((n, n)) / 2 - 1.5 * np.eye(n)
    F = [rng.standard_normal((n, n**2)) / n, rng.standard_normal((n, n**3)) / n**1.5]
    B = rng.standard_normal((n, 1))
    prob = from_kronecker(A, F, B)
    monkeypatch.setattr(_jit, "NUMPY_PATHS", True)
    r_np = solve_hji(prob, gamma=None, order=4)
    monkeypatch.setattr(_jit, "NUMPY_PATHS", False)
    r_nb = solve_hji(prob, gamma=None, order=4)
    for d in range(2, 6):
        np.testing.assert_allclose(r_np.value.block(d), r_nb.value.block(d), rtol=1e-11,
                                   atol=1e-13)
    assert r_np.residual.lowest_degree == r_nb.residual.lowest_degree == 6
