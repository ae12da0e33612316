r"""Truncated multivariate power series stored as homogeneous-degree blocks.

A :class:`Series` in ``n`` variables, truncated at total degree ``order``, holds for each
degree ``d = 0..order`` either ``None`` (the zero block) or an array of shape
``(N_d(n), *shape)``: one coefficient per monomial of degree ``d`` (lex-descending, see
:mod:`flexhinf.series.monomials`) for each component.  ``shape`` is the component shape:
``()`` for a scalar series, ``(p,)`` for a vector field or polynomial map, ``(p, q)`` for a
matrix of series.

Products of homogeneous blocks are the hot path: the coefficients of every pair of
monomials are formed at once (an outer product, or a BLAS matrix product when component
axes are contracted) and scattered into the product's basis through a cached index
table (:func:`flexhinf.series.monomials.product_table`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeAlias, Union

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

from . import _kernels as K
from .monomials import (
    MAX_DEGREE,
    count,
    derivative_table,
    exponents,
    parent_table,
    product_table,
    rank,
)

#: einsum subscripts (``string.ascii_lowercase``, without importing :mod:`string`)
_LETTERS = "abcdefghijklmnopqrstuvwxyz"

Block = np.ndarray | None
#: what arithmetic with a :class:`Series` accepts: another series or a constant array / number
Operand: TypeAlias = Union["Series", ArrayLike]  # noqa: UP007 (a string member)
#: ``kernel(n, A, a, B, b, out)`` of :meth:`Series._pairwise`: adds block a x block b into out
_PairKernel: TypeAlias = Callable[[int, np.ndarray, int, np.ndarray, int, np.ndarray],
                                  np.ndarray]

#: largest number of coefficient products formed at once by :func:`block_contract` (the
#: GEMM temporaries are chunked over monomials to stay below 8 * CHUNK_ELEMENTS bytes)
CHUNK_ELEMENTS = 1 << 20
#: products above which the scatters run on numba's threads (private output buffers per
#: thread, summed afterwards); ``None``: never (the default: on the shared 2-core machine of
#: bench/results/hji_scale.md the threads did not pay, see there)
THREAD_MIN_PAIRS: int | None = None


# ------------------------------------------------------------------ block primitives
def _scatter(n: int, a: int, b: int, vals: np.ndarray, out: np.ndarray) -> None:
    """out += table(a, b)-scatter of vals (Na, Nb, *comp) into (N_{a+b}, *comp), a <= b."""
    table = product_table(n, a, b)
    Na, Nb = table.shape
    o2 = out.reshape(out.shape[0], -1)
    v2 = vals.reshape(Na * Nb, -1)
    K.scatter_add(o2, table.reshape(-1), v2)


def _threads_for(pairs: int) -> int:
    """Threads for a scatter of ``pairs`` products (1 below THREAD_MIN_PAIRS)."""
    if THREAD_MIN_PAIRS is None or pairs < THREAD_MIN_PAIRS:
        return 1
    from . import _kernels_threads as KT

    return KT.n_threads()


def block_mul(n: int, A: np.ndarray, a: int, B: np.ndarray, b: int,
              out: np.ndarray | None = None) -> np.ndarray:
    """Elementwise (broadcast) product of a degree-a block and a degree-b block."""
    sa, sb = A.shape[1:], B.shape[1:]
    so = np.broadcast_shapes(sa, sb)
    dtype = np.result_type(A.dtype, B.dtype)
    if out is None:
        out = np.zeros((count(n, a + b),) + so, dtype=dtype)
    if a > b:  # tables are stored for a <= b; the product is symmetric
        A, a, B, b, sa, sb = B, b, A, a, sb, sa
    if so == () and A.ndim == 1 and B.ndim == 1 and a > 0:
        K.outer_scatter(out, product_table(n, a, b), A, B)
        return out
    Ab = A.reshape(A.shape[:1] + (1,) * (len(so) - len(sa)) + sa)
    Bb = B.reshape(B.shape[:1] + (1,) * (len(so) - len(sb)) + sb)
    if a == 0:
        out += Ab[0] * Bb
        return out
    Ab = np.broadcast_to(Ab, A.shape[:1] + so)
    Bb = np.broadcast_to(Bb, B.shape[:1] + so)
    vals = Ab[:, None] * Bb[None, :]
    _scatter(n, a, b, vals, out)
    return out


def block_contract(n: int, A: np.ndarray, a: int, B: np.ndarray, b: int, subscripts: str,
                   out: np.ndarray | None = None) -> np.ndarray:
    """Product of two blocks contracting component axes, ``subscripts`` like ``"ij,j->i"``
    (lower-case letters only; the block axes are handled internally).

    Contractions go through BLAS (``np.tensordot`` / ``np.einsum``) followed by the scatter
    into the product basis; the dot product of two vector blocks (``"k,k->"``) with few
    components uses a fused compiled loop without temporary.
    """
    lhs, res = subscripts.split("->")
    la, lb = lhs.split(",")
    if out is None:
        shp = {}
        for c, s in zip(la, A.shape[1:]):
            shp[c] = s
        for c, s in zip(lb, B.shape[1:]):
            shp[c] = s
        out = np.zeros((count(n, a + b),) + tuple(shp[c] for c in res),
                       dtype=np.result_type(A.dtype, B.dtype))
    if a == 0:
        out += np.einsum(f"{la},T{lb}->T{res}", A[0], B, optimize=True)
        return out
    if b == 0:
        out += np.einsum(f"S{la},{lb}->S{res}", A, B[0], optimize=True)
        return out
    if a > b:  # tables are stored for a <= b
        A, a, B, b, la, lb = B, b, A, a, lb, la
    if la == lb and len(la) == 1 and res == "" and A.shape[1] <= 4:
        # dot product of two vector blocks with few components: fused compiled loop, no
        # temporary (more components: one GEMM per chunk below, which is faster)
        table = product_table(n, a, b)
        Ac, Bc = np.ascontiguousarray(A), np.ascontiguousarray(B)
        P = _threads_for(table.size)
        if P > 1:
            buf = np.zeros((P, out.shape[0]), dtype=out.dtype)
            from . import _kernels_threads as KT

            KT.dot_scatter_threads(buf, table, Ac, Bc)
            KT.reduce_buffers(out.reshape(-1, 1), buf.reshape(P, -1, 1))
        else:
            K.dot_scatter(out, table, Ac, Bc)
        return out
    first = len(la) == 1 and lb.startswith(la) and res == lb[1:]
    if first or (len(lb) == 1 and la.startswith(lb) and res == la[1:]):
        # one contracted axis: GEMMs over chunks of B's monomials (temporaries of at most
        # CHUNK_ELEMENTS numbers), scattered from the GEMM's own layout (no copy)
        table = product_table(n, a, b)
        Na, Nb = table.shape
        o2 = out.reshape(out.shape[0], -1)
        width = max(1, o2.shape[1])
        step = max(1, CHUNK_ELEMENTS // max(1, Na * width))
        P = _threads_for(table.size * width)
        tbuf = np.zeros((P,) + o2.shape, dtype=o2.dtype) if P > 1 else None
        for t0 in range(0, Nb, step):
            t1 = min(Nb, t0 + step)
            if first:  # (Na, chunk, *rest_b)
                vals = np.tensordot(A, B[t0:t1], axes=([1], [1]))
                v3 = vals.reshape(Na, t1 - t0, -1)
            else:  # (Na, *rest_a, chunk) -> view (Na, chunk, rest_a)
                vals = np.tensordot(A, B[t0:t1], axes=([1], [1]))
                v3 = np.moveaxis(vals.reshape(Na, -1, t1 - t0), 2, 1)
            if tbuf is not None:
                from . import _kernels_threads as KT

                KT.scatter_table_threads(tbuf, table[:, t0:t1], v3)
            else:
                K.scatter_table(o2, table[:, t0:t1], v3)
        if tbuf is not None:
            from . import _kernels_threads as KT

            KT.reduce_buffers(o2, tbuf)
        return out
    vals = np.einsum(f"S{la},T{lb}->ST{res}", A, B, optimize=True)
    _scatter(n, a, b, np.ascontiguousarray(vals), out)
    return out


def block_gradient(n: int, C: np.ndarray, d: int) -> np.ndarray:
    """Gradient of a degree-d block ``(N_d, *comp) -> (N_{d-1}, *comp, n)``."""
    src, fac = derivative_table(n, d)
    g = C[src]  # (N_{d-1}, n, *comp)
    g = g * fac.reshape(fac.shape + (1,) * (C.ndim - 1))
    return np.moveaxis(g, 1, -1)


def block_derivative(n: int, C: np.ndarray, d: int, i: int) -> np.ndarray:
    """d/dx_i of a degree-d block -> degree d-1."""
    src, fac = derivative_table(n, d)
    return C[src[:, i]] * fac[:, i].reshape((-1,) + (1,) * (C.ndim - 1))


def monomial_values(X: np.ndarray, n: int, order: int) -> list[np.ndarray]:
    """Values of all monomials of degree 0..order at points X (P, n): list of (P, N_d)."""
    P = X.shape[0]
    vals = [np.ones((P, 1), dtype=X.dtype)]
    for d in range(1, order + 1):
        par, var = parent_table(n, d)
        vals.append(vals[d - 1][:, par] * X[:, var])
    return vals


# -------------------------------------------------------------------------- Series
class Series:
    """Truncated power series in ``nvars`` variables with component shape ``shape``.

    Parameters
    ----------
    nvars
        Number of variables.
    order
        Truncation degree (terms of degree > order are dropped by every operation).
    blocks
        ``blocks[d]`` is ``None`` or an array of shape ``(N_d(nvars), *shape)``; missing
        trailing entries are zero.
    shape
        Component shape (required when every block is ``None``).
    """

    __slots__ = ("nvars", "order", "shape", "blocks", "dtype")

    def __init__(self, nvars: int, order: int, blocks: Sequence[Block] = (),
                 shape: tuple[int, ...] | None = None, dtype: DTypeLike | None = None):
        self.nvars = int(nvars)
        self.order = int(order)
        bl: list[Block] = [None] * (self.order + 1)
        found_shape = None
        found_dtype = None
        for d, b in enumerate(blocks):
            if d > self.order or b is None:
                continue
            arr = np.asarray(b)
            if arr.shape[0] != count(self.nvars, d):
                raise ValueError(f"block {d}: expected {count(self.nvars, d)} rows, "
                                 f"got {arr.shape[0]}")
            if found_shape is None:
                found_shape = arr.shape[1:]
            elif arr.shape[1:] != found_shape:
                raise ValueError("blocks have different component shapes")
            found_dtype = arr.dtype if found_dtype is None else np.result_type(found_dtype,
                                                                                arr.dtype)
            bl[d] = arr
        if shape is None:
            shape = found_shape if found_shape is not None else ()
        elif found_shape is not None and tuple(shape) != found_shape:
            raise ValueError(f"blocks have shape {found_shape}, expected {tuple(shape)}")
        self.shape = tuple(shape)
        if dtype is None:
            dtype = found_dtype if found_dtype is not None else np.float64
        self.dtype = np.dtype(dtype)
        self.blocks = bl

    # ----------------------------------------------------------- construction
    @classmethod
    def zeros(cls, nvars: int, order: int, shape: tuple[int, ...] = (),
              dtype: DTypeLike = np.float64) -> Series:
        """The zero series."""
        return cls(nvars, order, (), shape=shape, dtype=dtype)

    @classmethod
    def constant(cls, value: ArrayLike, nvars: int, order: int) -> Series:
        """A constant (degree-0) series with the shape of ``value``."""
        v = np.asarray(value)
        if not np.issubdtype(v.dtype, np.complexfloating):
            v = v.astype(np.float64)
        return cls(nvars, order, [v[None, ...]])

    @classmethod
    def variable(cls, nvars: int, i: int, order: int, *, scale: float = 1.0,
                 offset: float = 0.0) -> Series:
        """The series ``offset + scale * x_i``."""
        b1 = np.zeros(nvars)
        b1[i] = scale
        blocks: list[Block] = [np.array([float(offset)]) if offset else None]
        if order >= 1:
            blocks.append(b1)
        return cls(nvars, order, blocks, shape=())

    @classmethod
    def variables(cls, nvars: int, order: int) -> Series:
        """The vector series x (shape (nvars,)) -- the identity map."""
        return cls(nvars, order, [None, np.eye(nvars)] if order >= 1 else [], shape=(nvars,))

    @classmethod
    def linear(cls, M: ArrayLike, order: int, *, offset: ArrayLike | None = None) -> Series:
        """The vector series ``offset + M x`` (M of shape (p, nvars))."""
        M = np.asarray(M, dtype=float)
        b0 = None if offset is None else np.asarray(offset, dtype=float)[None, :]
        return cls(M.shape[1], order, [b0, M.T.copy()] if order >= 1 else [b0],
                   shape=(M.shape[0],))

    @classmethod
    def stack(cls, items: Sequence[Series], axis: int = 0) -> Series:
        """Stack series of equal shape along a new component axis ``axis``."""
        if not items:
            raise ValueError("stack needs at least one series")
        s0 = items[0]
        order = min(s.order for s in items)
        blocks: list[Block] = []
        for d in range(order + 1):
            if all(s.blocks[d] is None for s in items):
                blocks.append(None)
                continue
            arrs = [s.block(d) for s in items]
            blocks.append(np.stack(arrs, axis=axis + 1))
        shape = list(s0.shape)
        shape.insert(axis, len(items))
        return cls(s0.nvars, order, blocks, shape=tuple(shape),
                   dtype=np.result_type(*[s.dtype for s in items]))

    @classmethod
    def concat(cls, items: Sequence[Series]) -> Series:
        """Concatenate scalar and vector series into one vector series."""
        if not items:
            raise ValueError("concat needs at least one series")
        parts = [s.reshape((1,)) if s.shape == () else s for s in items]
        order = min(s.order for s in parts)
        blocks: list[Block] = []
        for d in range(order + 1):
            if all(s.blocks[d] is None for s in parts):
                blocks.append(None)
            else:
                blocks.append(np.concatenate([s.block(d) for s in parts], axis=1))
        return cls(parts[0].nvars, order, blocks, shape=(sum(s.shape[0] for s in parts),),
                   dtype=np.result_type(*[s.dtype for s in parts]))

    # ----------------------------------------------------------------- access
    def block(self, d: int) -> np.ndarray:
        """Block of degree ``d`` as an array (zeros if absent)."""
        b = self.blocks[d] if 0 <= d <= self.order else None
        if b is None:
            return np.zeros((count(self.nvars, d),) + self.shape, dtype=self.dtype)
        return b

    @property
    def mindeg(self) -> int:
        """Lowest degree with a non-``None`` block (order + 1 if the series is zero)."""
        for d, b in enumerate(self.blocks):
            if b is not None:
                return d
        return self.order + 1

    @property
    def maxdeg(self) -> int:
        """Highest degree with a non-``None`` block (-1 if zero)."""
        for d in range(self.order, -1, -1):
            if self.blocks[d] is not None:
                return d
        return -1

    def constant_term(self) -> np.ndarray:
        """Value at the origin."""
        return self.block(0)[0]

    def copy(self) -> Series:
        """Deep copy."""
        return Series(self.nvars, self.order, [None if b is None else b.copy()
                                               for b in self.blocks], shape=self.shape,
                      dtype=self.dtype)

    def truncate(self, order: int) -> Series:
        """Drop terms of degree > order."""
        order = min(order, self.order)
        return Series(self.nvars, order, self.blocks[:order + 1], shape=self.shape,
                      dtype=self.dtype)

    def with_order(self, order: int) -> Series:
        """Same coefficients with truncation degree ``order`` (extends with zeros)."""
        return Series(self.nvars, order, self.blocks[:order + 1], shape=self.shape,
                      dtype=self.dtype)

    def homogeneous(self, d: int) -> Series:
        """The degree-d part only."""
        bl: list[Block] = [None] * (self.order + 1)
        if 0 <= d <= self.order:
            bl[d] = self.blocks[d]
        return Series(self.nvars, self.order, bl, shape=self.shape, dtype=self.dtype)

    def __getitem__(self, key: object) -> Series:
        """Component indexing (``s[i]``, ``s[:, 2]``, ...)."""
        k = key if isinstance(key, tuple) else (key,)
        sel = (slice(None),) + k
        blocks = [None if b is None else b[sel] for b in self.blocks]
        shape = np.empty(self.shape)[k].shape
        return Series(self.nvars, self.order, blocks, shape=shape, dtype=self.dtype)

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("a scalar series has no length")
        return self.shape[0]

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    @property
    def real(self) -> Series:
        """Real part."""
        return Series(self.nvars, self.order, [None if b is None else b.real.copy()
                                               for b in self.blocks], shape=self.shape)

    def map_components(self, M: np.ndarray) -> Series:
        """Constant linear map on the (vector) components: out = M @ self."""
        M = np.asarray(M)
        blocks = [None if b is None else b @ M.T for b in self.blocks]
        return Series(self.nvars, self.order, blocks, shape=(M.shape[0],) + self.shape[1:],
                      dtype=np.result_type(self.dtype, M.dtype))

    def reshape(self, shape: tuple[int, ...]) -> Series:
        """Reshape the components."""
        blocks = [None if b is None else b.reshape((b.shape[0],) + tuple(shape))
                  for b in self.blocks]
        return Series(self.nvars, self.order, blocks, shape=tuple(shape), dtype=self.dtype)

    # ------------------------------------------------------------- arithmetic
    def _coerce(self, other: Operand) -> Series | None:
        if isinstance(other, Series):
            if other.nvars != self.nvars:
                raise ValueError(f"series in {self.nvars} and {other.nvars} variables")
            return other
        return None

    def __add__(self, other: Operand) -> Series:
        blocks: list[Block]
        o = self._coerce(other)
        if o is None:
            c = np.asarray(other)
            shape = np.broadcast_shapes(self.shape, c.shape)
            cblocks: list[Block] = [
                None if b is None else np.broadcast_to(_align(b, shape), b.shape[:1] + shape)
                for b in self.blocks]
            b0 = _align(self.block(0), shape) + c
            cblocks[0] = np.broadcast_to(b0, (1,) + shape).copy()
            return Series(self.nvars, self.order, cblocks, shape=shape,
                          dtype=np.result_type(self.dtype, c.dtype))
        order = min(self.order, o.order)
        shape = np.broadcast_shapes(self.shape, o.shape)
        blocks = []
        for d in range(order + 1):
            a, b = self.blocks[d], o.blocks[d]
            if a is None:
                blocks.append(None if b is None else
                              np.broadcast_to(_align(b, shape), b.shape[:1] + shape).copy())
            elif b is None:
                blocks.append(np.broadcast_to(_align(a, shape), a.shape[:1] + shape).copy())
            else:
                blocks.append(_align(a, shape) + _align(b, shape))
        return Series(self.nvars, order, blocks, shape=shape,
                      dtype=np.result_type(self.dtype, o.dtype))

    __radd__ = __add__

    def __neg__(self) -> Series:
        return Series(self.nvars, self.order, [None if b is None else -b for b in self.blocks],
                      shape=self.shape, dtype=self.dtype)

    def __sub__(self, other: Operand) -> Series:
        o = self._coerce(other)
        if o is None:
            return self + (-np.asarray(other))
        return self + (-o)

    def __rsub__(self, other: Operand) -> Series:
        return (-self) + other

    def scale(self, c: ArrayLike) -> Series:
        """Multiply by a constant (scalar or array broadcast against the components)."""
        c = np.asarray(c)
        shape = np.broadcast_shapes(self.shape, c.shape)
        blocks = [None if b is None else _align(b, shape) * c for b in self.blocks]
        return Series(self.nvars, self.order, blocks, shape=shape,
                      dtype=np.result_type(self.dtype, c.dtype))

    def __mul__(self, other: Operand) -> Series:
        if not isinstance(other, Series):
            return self.scale(other)
        self._coerce(other)  # raises for a different number of variables
        o = other
        order = min(self.order, o.order)
        shape = np.broadcast_shapes(self.shape, o.shape)
        dtype = np.result_type(self.dtype, o.dtype)
        return self._pairwise(o, order, shape, dtype,
                              lambda n, A, a, B, b, out: block_mul(n, A, a, B, b, out=out))

    __rmul__ = __mul__

    def contract(self, other: Series, subscripts: str) -> Series:
        """Product contracting component axes, e.g. ``a.contract(b, "ij,j->i")``."""
        o = self._coerce(other)
        if o is None:
            raise TypeError("contract needs a Series")
        order = min(self.order, o.order)
        lhs, res = subscripts.split("->")
        la, lb = lhs.split(",")
        if len(la) != len(self.shape) or len(lb) != len(o.shape):
            raise ValueError(f"subscripts {subscripts!r} do not match shapes {self.shape}, "
                             f"{o.shape}")
        dims = dict(zip(la, self.shape))
        dims.update(zip(lb, o.shape))
        shape = tuple(dims[c] for c in res)
        dtype = np.result_type(self.dtype, o.dtype)
        return self._pairwise(
            o, order, shape, dtype,
            lambda n, A, a, B, b, out: block_contract(n, A, a, B, b, subscripts, out=out))

    def _pairwise(self, o: Series, order: int, shape: tuple[int, ...], dtype: DTypeLike,
                  kernel: _PairKernel) -> Series:
        """Cauchy product of the homogeneous blocks: ``kernel`` adds block a x block b into
        the degree-(a + b) block of the result (truncated at ``order``)."""
        out: list[Block] = [None] * (order + 1)
        n = self.nvars
        for a, A in enumerate(self.blocks):
            if A is None or a > order:
                continue
            for b in range(0, order - a + 1):
                B = o.blocks[b]
                if B is None:
                    continue
                d = a + b
                od = out[d]
                if od is None:
                    od = out[d] = np.zeros((count(n, d),) + shape, dtype=dtype)
                kernel(n, A, a, B, b, od)
        return Series(n, order, out, shape=shape, dtype=dtype)

    def dot(self, other: Series) -> Series:
        """Sum over the last component axis of the elementwise product."""
        if self.shape[-1:] != other.shape[-1:]:
            raise ValueError(f"dot of shapes {self.shape} and {other.shape}")
        letters = _LETTERS
        la = letters[:len(self.shape) - 1] + "z"
        lb = letters[len(self.shape) - 1:len(self.shape) - 1 + len(other.shape) - 1] + "z"
        return self.contract(other, f"{la},{lb}->{la[:-1]}{lb[:-1]}")

    def matvec(self, other: Series) -> Series:
        """Matrix series (p, q) times vector series (q,)."""
        return self.contract(other, "ij,j->i")

    def __matmul__(self, other: Series) -> Series:
        if len(self.shape) == 2 and len(other.shape) == 1:
            return self.contract(other, "ij,j->i")
        if len(self.shape) == 2 and len(other.shape) == 2:
            return self.contract(other, "ij,jk->ik")
        if len(self.shape) == 1 and len(other.shape) == 1:
            return self.contract(other, "i,i->")
        raise ValueError(f"matmul of shapes {self.shape} and {other.shape}")

    def __pow__(self, k: int) -> Series:
        if not isinstance(k, int | np.integer) or k < 0:
            raise ValueError("only non-negative integer powers are supported by **; use "
                             "flexhinf.series.jets.power for others")
        result = Series.constant(np.ones(self.shape), self.nvars, self.order)
        base = self
        k = int(k)
        while k:
            if k & 1:
                result = result * base
            k >>= 1
            if k:
                base = base * base
        return result

    def __truediv__(self, other: Operand) -> Series:
        if isinstance(other, Series):
            from .jets import reciprocal
            return self * reciprocal(other)
        return self.scale(1.0 / np.asarray(other))

    def __rtruediv__(self, other: Operand) -> Series:
        from .jets import reciprocal
        return reciprocal(self) * other

    # ------------------------------------------------------------ calculus
    def derivative(self, i: int) -> Series:
        """Partial derivative with respect to variable ``i``."""
        blocks: list[Block] = [None] * (self.order + 1)
        for d in range(1, self.order + 1):
            b = self.blocks[d]
            if b is not None:
                blocks[d - 1] = block_derivative(self.nvars, b, d, i)
        return Series(self.nvars, self.order, blocks, shape=self.shape, dtype=self.dtype)

    def gradient(self) -> Series:
        """Gradient (Jacobian for vector series): component shape ``shape + (nvars,)``."""
        blocks: list[Block] = [None] * (self.order + 1)
        for d in range(1, self.order + 1):
            b = self.blocks[d]
            if b is not None:
                blocks[d - 1] = block_gradient(self.nvars, b, d)
        return Series(self.nvars, self.order, blocks, shape=self.shape + (self.nvars,),
                      dtype=self.dtype)

    jacobian = gradient

    # ---------------------------------------------------------- evaluation
    def evaluate(self, X: ArrayLike) -> np.ndarray:
        """Values at points X ``(P, nvars) -> (P, *shape)``; a single point (nvars,) -> shape."""
        Xa = np.asarray(X)
        single = Xa.ndim == 1
        Xa = np.atleast_2d(Xa)
        if Xa.shape[1] != self.nvars:
            raise ValueError(f"points must have {self.nvars} coordinates, got {Xa.shape[1]}")
        dt = np.result_type(Xa.dtype, self.dtype, np.float64)
        Xa = Xa.astype(dt, copy=False)
        top = self.maxdeg
        out = np.zeros((Xa.shape[0],) + self.shape, dtype=dt)
        if top < 0:
            return out[0] if single else out
        vals = monomial_values(Xa, self.nvars, top)
        for d in range(top + 1):
            b = self.blocks[d]
            if b is not None:
                out += np.tensordot(vals[d], b, axes=(1, 0))
        return out[0] if single else out

    __call__ = evaluate

    # -------------------------------------------------------- conversions
    def to_monomials(self, *, drop_zeros: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Plain-data polynomial map ``(exponents (K, n) int64, coefficients (K, p) float64)``.

        ``out_j(x) = sum_k coefficients[k, j] * prod_i x_i ** exponents[k, i]``; a scalar
        series gives ``p = 1``; matrix-shaped components are flattened (row-major).
        """
        exps, coefs = [], []
        p = int(np.prod(self.shape)) if self.shape else 1
        for d, b in enumerate(self.blocks):
            if b is None:
                continue
            c = np.asarray(b).reshape(b.shape[0], p)
            e = exponents(self.nvars, d).astype(np.int64)
            if drop_zeros:
                keep = np.any(c != 0, axis=1)
                c, e = c[keep], e[keep]
            exps.append(e)
            coefs.append(c)
        if not exps:
            return np.zeros((0, self.nvars), np.int64), np.zeros((0, p))
        C = np.vstack(coefs)
        if np.iscomplexobj(C):
            C = C.real
        return np.vstack(exps), np.ascontiguousarray(C, dtype=np.float64)

    @classmethod
    def from_monomials(cls, exps: ArrayLike, coefs: ArrayLike, order: int | None = None, *,
                       nvars: int | None = None, shape: tuple[int, ...] | None = None
                       ) -> Series:
        """Inverse of :meth:`to_monomials` (repeated monomials are summed)."""
        E = np.asarray(exps, dtype=np.int64)
        C = np.asarray(coefs)
        if E.ndim != 2:
            raise ValueError("exponents must be a 2-D array (K, n)")
        if C.ndim == 1:
            C = C[:, None]
        if C.shape[0] != E.shape[0]:
            raise ValueError("exponents and coefficients have different numbers of rows")
        n = E.shape[1] if nvars is None else nvars
        if np.any(E < 0):
            raise ValueError("exponents must be non-negative")
        degs = E.sum(axis=1)
        if order is None:
            order = int(degs.max()) if degs.size else 0
        p = C.shape[1]
        shp = (p,) if shape is None else tuple(shape)
        blocks: list[Block] = [None] * (order + 1)
        # the distinct degrees; bincount rather than np.unique, whose first call imports
        # numpy.ma (tens of ms of a whole-process command)
        small = degs.size and int(degs.max()) <= 4 * MAX_DEGREE
        for d in np.flatnonzero(np.bincount(degs)) if small else np.unique(degs):
            if d > order:
                continue
            sel = degs == d
            r = rank(E[sel])
            b = np.zeros((count(n, int(d)), p), dtype=np.result_type(C.dtype, np.float64))
            np.add.at(b, r, C[sel])
            blocks[int(d)] = b.reshape((b.shape[0],) + shp)
        return cls(n, order, blocks, shape=shp)

    def norms(self) -> np.ndarray:
        """Max-abs coefficient per degree (0 for absent blocks)."""
        return np.array([0.0 if b is None else float(np.max(np.abs(b), initial=0.0))
                         for b in self.blocks])

    def __repr__(self) -> str:
        degs = [d for d, b in enumerate(self.blocks) if b is not None]
        return (f"Series(nvars={self.nvars}, order={self.order}, shape={self.shape}, "
                f"degrees={degs})")

    def embed(self, nvars: int, positions: Sequence[int]) -> Series:
        """The same series in ``nvars`` variables; old variable i becomes ``positions[i]``."""
        pos = np.asarray(positions, dtype=np.int64)
        if pos.shape != (self.nvars,) or len(set(pos.tolist())) != self.nvars or (
                pos.size and (pos.min() < 0 or pos.max() >= nvars)):
            raise ValueError("positions must be distinct indices into the new variables")
        blocks: list[Block] = []
        for d, b in enumerate(self.blocks):
            if b is None:
                blocks.append(None)
                continue
            e_old = exponents(self.nvars, d).astype(np.int64)
            e_new = np.zeros((e_old.shape[0], nvars), dtype=np.int64)
            e_new[:, pos] = e_old
            r = rank(e_new) if d else np.zeros(1, dtype=np.int64)
            nb = np.zeros((count(nvars, d),) + self.shape, dtype=self.dtype)
            nb[r] = b
            blocks.append(nb)
        return Series(nvars, self.order, blocks, shape=self.shape, dtype=self.dtype)

    # ------------------------------------------------------------ composition
    def compose(self, inner: Series) -> Series:
        """Substitute the vector series ``inner`` (shape (nvars,), in new variables) for the
        variables: ``self(inner(y))``.  ``inner`` must vanish at the origin unless ``self``
        is a polynomial (then any constant term is allowed; the result is exact up to the
        truncation of ``inner``)."""
        if inner.shape != (self.nvars,):
            raise ValueError(f"inner must have shape ({self.nvars},), got {inner.shape}")
        order = inner.order
        c0 = inner.constant_term()
        if np.any(c0 != 0) and self.maxdeg > order:
            raise ValueError("inner has a constant term and self is truncated: composition "
                             "is not defined")
        comps = [inner[i] for i in range(self.nvars)]
        result = Series.zeros(inner.nvars, order, self.shape,
                              dtype=np.result_type(self.dtype, inner.dtype))
        top = self.maxdeg
        powers: list[list[Series]] = [[Series.constant(1.0, inner.nvars, order)]]
        for d in range(0, top + 1):
            if d > 0:
                par, var = parent_table(self.nvars, d)
                powers.append([powers[d - 1][int(p)] * comps[int(v)] for p, v in zip(par, var)])
            b = self.blocks[d]
            if b is None:
                continue
            for t, pw in enumerate(powers[d]):
                coef = b[t]
                if np.all(coef == 0):
                    continue
                result = result + pw.scale(coef)
        return result


def _align(b: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Reshape block b (N, *s) so that its components broadcast against ``shape``."""
    s = b.shape[1:]
    return b.reshape(b.shape[:1] + (1,) * (len(shape) - len(s)) + s)


def zeros_like_blocks(order: int) -> list[Block]:
    """A list of ``order + 1`` empty blocks."""
    return [None] * (order + 1)
