r"""Problems in Kronecker form read from ``.mat`` / ``.npz`` files (flexhinf's and PPR's names).

A Kronecker spec describes ``x' = A x + F2 x^(2) + F3 x^(3) + ... + B u + K w`` with
``x^(k) = x (x) ... (x) x`` (``n^k`` entries, MATLAB ``kron`` order) and the running cost
of one of two conventions:

``"flexhinf"`` (default)
    ``x'Qx + u'Ru - gamma^2 |w|^2`` (thesis 3.5); V is the value of that cost.
``"ppr"``
    PPR / NLbalancing (Corbin & Kramer, ``ppr.m``): ``J = 1/2 int x'Qx + u'Ru dt``.  The
    optimal feedback is the same; the value is half of flexhinf's, ``V_ppr = V / 2``
    (``value_scale = 0.5``).  PPR's own input forms are accepted: ``Q`` as the vector
    ``q{2} = Q(:)`` (n^2 entries), ``R`` as a scalar (``r * eye(m)``) and ``N2, N3, ...``
    for ``F2, F3, ...``.  PPR's bilinear input terms ``G1, G2, ...`` (``g{2}, g{3}, ...``)
    and state-dependent costs ``q3, q4, ...`` are outside the problem class here and
    refused by name.

QQR (Borggaard & Zietsman, ``pqr.m``) has PPR's dynamics with ``N2, N3, ...`` for ``F2,
F3, ...`` but no 1/2 in its cost (docs/hji.md section 4.2): it is the default convention,
read with ``--var F2=N2 --var F3=N3``; in the default convention a file holding ``Nk`` and
no ``Fk`` is refused with that hint rather than solved without its drift terms.

Variables are picked by name: everything else in the file is ignored and listed in
:attr:`LoadedSpec.ignored` (never loaded).  ``variables`` maps our names to the file's
(``{"A": "Amat"}``, the CLI's ``--var A=Amat``).  MATLAB cell arrays (PPR's ``f = {A, F2}``),
matrices stored transposed and wrong shapes are refused naming the variable and the shape
expected.  Sizes are checked from the file headers first (:mod:`flexhinf.hji.spec_files`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..exceptions import ArgumentError, SpecError
from .problem import HJIProblem, from_kronecker
from .spec_files import read_arrays

__all__ = ["SPEC_CONVENTIONS", "LoadedSpec", "SpecConvention", "load_kronecker_file",
           "problem_from_arrays"]

SpecConvention = Literal["flexhinf", "ppr"]
SPEC_CONVENTIONS: tuple[str, ...] = ("flexhinf", "ppr")
#: value of the spec's cost per unit of flexhinf's ``x'Qx + u'Ru - gamma^2|w|^2``
VALUE_SCALE = {"flexhinf": 1.0, "ppr": 0.5}
_OURS = re.compile(r"^(A|B|Q|R|K|F[2-9]|F[1-9][0-9]+)$")
_PPR_EXTRA = re.compile(r"^(N[2-9]|N[1-9][0-9]+|G[1-9][0-9]*|q[3-9]|q[1-9][0-9]+)$")
_CELL_HINT = ("save each coefficient as its own numeric matrix, e.g. in MATLAB "
              "A = f{1}; F2 = f{2}; F3 = f{3}; B = g{1}; save('spec.mat', 'A', 'F2', 'F3', "
              "'B', 'Q', 'R')")


@dataclass(frozen=True)
class LoadedSpec:
    """A Kronecker spec file as read.

    Attributes
    ----------
    problem : HJIProblem
    convention : {"flexhinf", "ppr"}
        Cost convention of the file (module docstring).
    value_scale : float
        The file's value function per unit of flexhinf's V (1 or 1/2).
    variables : dict of str to str
        Our name -> the file's variable used for it.
    ignored : tuple of str
        Variables of the file that were not used (not loaded).
    """

    problem: HJIProblem
    convention: SpecConvention
    value_scale: float
    variables: dict[str, str] = field(default_factory=dict)
    ignored: tuple[str, ...] = ()

    @property
    def notes(self) -> list[str]:
        """Human-readable notes (ignored variables, renamed ones)."""
        out = []
        if self.ignored:
            out.append(f"ignored variable(s) of the spec file: {', '.join(self.ignored)}")
        ren = [f"{k}={v}" for k, v in self.variables.items() if k != v]
        if ren:
            out.append(f"variables read under other names: {', '.join(ren)}")
        return out


def _check_mapping(variables: Mapping[str, str] | None, convention: str) -> dict[str, str]:
    if convention not in SPEC_CONVENTIONS:
        raise ArgumentError(f"spec convention: {convention!r} is not one of "
                            f"{', '.join(SPEC_CONVENTIONS)}")
    out: dict[str, str] = {}
    for ours, theirs in (variables or {}).items():
        if not (_OURS.match(ours) or (convention == "ppr" and _PPR_EXTRA.match(ours))):
            raise ArgumentError(f"--var {ours}={theirs}: {ours!r} is not a variable of a "
                                f"Kronecker spec; allowed are A, B, F2, F3, ..., Q, R, K")
        if not isinstance(theirs, str) or not theirs:
            raise ArgumentError(f"--var {ours}={theirs!r}: the file's name must be a "
                                f"non-empty string")
        if theirs in out.values():
            raise ArgumentError(f"--var {ours}={theirs}: {theirs!r} is already mapped to "
                                f"another variable")
        out[ours] = theirs
    return out


def load_kronecker_file(path: str | Path, *, variables: Mapping[str, str] | None = None,
                        convention: SpecConvention = "flexhinf") -> LoadedSpec:
    """Read a ``.mat`` / ``.npz`` Kronecker spec (module docstring for the conventions).

    Raises
    ------
    SpecError
        A needed variable missing, a ``variables`` target not in the file, a cell array,
        a wrong or transposed shape, non-finite entries, unsupported PPR terms.
    ArgumentError
        A mapping key that is not a Kronecker-spec name, or an unknown convention.
    """
    p = Path(path)
    mapping = _check_mapping(variables, convention)
    rev = {v: k for k, v in mapping.items()}

    def ours_of(name: str) -> str | None:
        if name in rev:
            return rev[name]
        if name in mapping:  # replaced by another variable of the file
            return None
        if _OURS.match(name) or (convention == "ppr" and _PPR_EXTRA.match(name)):
            return name
        return None

    f = read_arrays(p, lambda name: ours_of(name) is not None)
    present = set(f.arrays) | set(f.ignored) | set(f.unsupported)
    for ours, theirs in mapping.items():
        if theirs not in present:
            raise SpecError(f"{p.name}: --var {ours}={theirs}: the file has no variable "
                            f"{theirs!r} (it holds {', '.join(sorted(present)) or 'none'})")
    # every name read was accepted by ours_of, so it maps to one of ours (never None)
    arrs = {_ours(ours_of, k): v for k, v in f.arrays.items()}
    if convention == "flexhinf":  # QQR's N2, N3, ... would otherwise be dropped silently
        for name in sorted(f.ignored):
            if re.fullmatch(r"N[2-9]\d*", name) and "F" + name[1:] not in arrs \
                    and name not in mapping.values():
                k = name[1:]
                raise SpecError(
                    f"{p.name}: variable {name!r} looks like QQR's N{{{k}}} (the degree-{k} "
                    f"drift term, flexhinf's F{k}) and would be ignored: read it with "
                    f"--var F{k}={name} (QQR's cost x'Qx + u'Ru has no 1/2, so keep the "
                    f"default --spec-convention flexhinf), or with --spec-convention ppr if "
                    f"the file follows PPR's 1/2 convention")
    unsupported = {_ours(ours_of, k): c for k, c in f.unsupported.items()}
    used = {_ours(ours_of, k): k for k in (*f.arrays, *f.unsupported)}
    problem = problem_from_arrays(arrs, p.name, convention=convention,
                                  unsupported=unsupported, file_names=used,
                                  ignored=f.ignored)
    return LoadedSpec(problem, convention, VALUE_SCALE[convention],
                      {k: used[k] for k in sorted(used)}, tuple(sorted(f.ignored)))


def _ours(ours_of: Callable[[str], str | None], name: str) -> str:
    """Our name of the file's variable ``name`` (read only when ``ours_of`` accepted it)."""
    ours = ours_of(name)
    assert ours is not None, name
    return ours


def problem_from_arrays(arrs: Mapping[str, object], source: str, *,
                        convention: SpecConvention = "flexhinf",
                        unsupported: Mapping[str, str] | None = None,
                        file_names: Mapping[str, str] | None = None,
                        ignored: tuple[str, ...] = ()) -> HJIProblem:
    """Build the problem from arrays named ``A, B, F2, ..., Q, R, K`` (module docstring).

    ``unsupported`` lists wanted variables of a non-numeric MATLAB class (refused with the
    expected shape); ``file_names`` gives the file's name of each variable (messages).
    """
    unsupported = dict(unsupported or {})
    names = dict(file_names or {})
    keys = [k for k in arrs if not str(k).startswith("__")]

    def label(k: str) -> str:
        fn = names.get(k, k)
        return k if fn == k else f"{k} (file variable {fn!r})"

    if convention == "ppr":
        bad = sorted(k for k in (*keys, *unsupported) if re.match(r"^(G\d+|q\d+)$", k))
        if bad:
            raise SpecError(f"{source}: {', '.join(bad)}: PPR's bilinear input terms "
                            f"G1, G2, ... and state-dependent costs q3, q4, ... are not "
                            f"supported (the input matrix is B, the state cost x'Qx)")
        for k in [k for k in (*keys, *unsupported) if k.startswith("N")]:
            fname = "F" + k[1:]
            if fname in arrs or fname in unsupported:
                raise SpecError(f"{source}: both {k} and {fname} given; they name the same "
                                f"coefficient (QQR's N{k[1:]} is PPR's F{k[1:]})")
        arrs = {("F" + k[1:] if k.startswith("N") else k): v for k, v in arrs.items()}
        unsupported = {("F" + k[1:] if k.startswith("N") else k): v
                       for k, v in unsupported.items()}
        names = {("F" + k[1:] if k.startswith("N") else k): v for k, v in names.items()}
        keys = [k for k in arrs if not str(k).startswith("__")]

    held = sorted({names.get(k, k) for k in (*keys, *unsupported)} | set(ignored))

    def shape_of(k: str, n: int | None, m: int | None) -> str:
        nn = "n" if n is None else str(n)
        mm = "m" if m is None else str(m)
        if k == "A" or k == "Q":
            return f"({nn}, {nn})"
        if k == "B":
            return f"({nn}, {mm})"
        if k == "R":
            return f"({mm}, {mm})"
        if k == "K":
            return f"({nn}, r)"
        d = int(k[1:])
        return f"({nn}, {nn}^{d})" if n is None else f"({n}, {n**d})"

    n_known: list[int | None] = [None, None]

    def get(name: str) -> np.ndarray:
        if name in unsupported:
            raise SpecError(f"{source}: {label(name)} is a MATLAB {unsupported[name]}; "
                            f"expected a real numeric matrix of shape "
                            f"{shape_of(name, *n_known)}; {_CELL_HINT}")
        a = np.asarray(arrs[name])
        if a.dtype == object or not np.issubdtype(a.dtype, np.number):
            raise SpecError(f"{source}: {label(name)} must be a numeric array, got dtype "
                            f"{a.dtype}")
        if np.iscomplexobj(a):
            raise SpecError(f"{source}: {label(name)} must be real")
        a = np.atleast_2d(a.astype(float))
        if a.ndim != 2:
            raise SpecError(f"{source}: {label(name)} must be a matrix of shape "
                            f"{shape_of(name, *n_known)}, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
            raise SpecError(f"{source}: {label(name)} has non-finite entries (first at index "
                            f"{bad}: {a[bad]}); all entries must be finite numbers")
        return a

    def transposed(name: str, a: np.ndarray, want: tuple[int, int]) -> str:
        return (f"; it looks stored transposed (its transpose has the expected shape; save "
                f"{names.get(name, name)}.' instead)"
                if a.shape[::-1] == want and a.shape != want else "")

    for req in ("A", "B"):
        if req not in arrs and req not in unsupported:
            raise SpecError(f"{source}: missing required variable {req!r} (the file holds "
                            f"{', '.join(held) or 'no variables'}); use --var {req}=NAME to "
                            f"read it from a variable of another name"
                            + (f"; PPR's cell arrays f, g: {_CELL_HINT}"
                               if {"f", "g"} & set(held) else ""))
    A = get("A")
    n = A.shape[0]
    if A.shape != (n, n):
        raise SpecError(f"{source}: {label('A')} must be square (n, n), got shape {A.shape}")
    if n == 0:
        raise SpecError(f"{source}: A is empty (shape {A.shape}); at least one state is "
                        f"required (A must be n x n with n >= 1)")
    n_known[0] = n
    B = get("B")
    if B.shape[0] != n:
        raise SpecError(f"{source}: {label('B')} must have {n} rows (A is {n} x {n}), i.e. "
                        f"shape ({n}, m), got shape {B.shape}"
                        + transposed("B", B, (n, B.shape[0])))
    if B.shape[1] == 0:
        raise SpecError(f"{source}: B has no columns (shape {B.shape}); at least one control "
                        f"input is required (B must be {n} x m with m >= 1)")
    m = B.shape[1]
    n_known[1] = m
    fk = sorted((int(k[1:]), k) for k in (*keys, *unsupported) if k.startswith("F"))
    degs = [d for d, _ in fk]
    if degs and degs != list(range(2, 2 + len(degs))):
        missing = sorted(set(range(2, max(degs) + 1)) - set(degs))
        raise SpecError(f"{source}: F-matrices must be consecutive from F2; missing "
                        f"{', '.join('F' + str(d) for d in missing)} (use zeros)")
    Fs = []
    for d, k in fk:
        M = get(k)
        if M.shape != (n, n**d):
            raise SpecError(f"{source}: {label(k)} must have shape ({n}, {n**d}) (n x n^{d}), "
                            f"got {M.shape}" + transposed(k, M, (n, n**d)))
        Fs.append(M)
    Q = get("Q") if "Q" in arrs or "Q" in unsupported else np.eye(n)
    if convention == "ppr" and Q.size == n * n and 1 in Q.shape and n > 1:
        Q = Q.reshape((n, n), order="F")  # PPR's q{2} = Q(:)
    R = get("R") if "R" in arrs or "R" in unsupported else np.eye(m)
    if convention == "ppr" and R.shape == (1, 1) and m > 1:
        R = R[0, 0] * np.eye(m)  # PPR's scalar r means r * eye(m)
    if Q.shape != (n, n) or not np.allclose(Q, Q.T, atol=1e-12 * max(1, np.abs(Q).max())):
        raise SpecError(f"{source}: {label('Q')} must be a symmetric {n} x {n} matrix, got "
                        f"shape {Q.shape}"
                        + (" (PPR's vector Q(:) is read with --spec-convention ppr)"
                           if Q.size == n * n and 1 in Q.shape and convention != "ppr" else ""))
    if np.linalg.eigvalsh(0.5 * (Q + Q.T))[0] < -1e-10 * max(1.0, np.abs(Q).max()):
        raise SpecError(f"{source}: Q must be positive semi-definite")
    if R.shape != (m, m) or not np.allclose(R, R.T) or np.linalg.eigvalsh(
            0.5 * (R + R.T))[0] <= 0:
        raise SpecError(f"{source}: {label('R')} must be a symmetric positive definite "
                        f"{m} x {m} matrix, got shape {R.shape}")
    K = get("K") if "K" in arrs or "K" in unsupported else None
    if K is not None and K.shape[0] != n:
        raise SpecError(f"{source}: {label('K')} must have {n} rows, i.e. shape ({n}, r), "
                        f"got shape {K.shape}" + transposed("K", K, (n, K.shape[0])))
    cost = ("1/2 (x'Qx + u'Ru - gamma^2|w|^2), PPR convention" if convention == "ppr"
            else "x'Qx + u'Ru - gamma^2|w|^2")
    return from_kronecker(A, Fs, B, Q=Q, R=R, K=K,
                          description=f"polynomial system in Kronecker form ({source}; "
                                      f"cost {cost})")
