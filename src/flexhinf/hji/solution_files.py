r"""Coefficients of an HJI solution written to ``.npz`` / ``.mat`` / ``.json`` files.

Two conventions (``flexhinf hji --output FILE --convention ...``):

``"monomial"`` (default)
    flexhinf's own form: ``value_exponents`` (N, n) and ``value_coefficients`` (N,) with
    ``V(x) = sum_j value_coefficients[j] * prod_i x_i ** value_exponents[j, i]``, likewise
    ``control_exponents`` / ``control_coefficients`` (N, m) for u*(x) and
    ``disturbance_exponents`` / ``disturbance_coefficients`` (N, r) for w*(x) (only when the
    problem has disturbances).  V is the value in the spec's cost convention
    (``value_scale`` times flexhinf's, 1/2 for a PPR spec).
``"kronecker"``
    the form of PPR-style MATLAB code (:mod:`flexhinf.series.kronecker`, symmetric
    coefficients, ``x^(k) = kron(x, kron(x, ...))`` with ``n^k`` entries):
    ``v2, v3, ...`` row vectors (1, n^k), ``u1, u2, ...`` matrices (m, n^k), ``w1, w2, ...``
    (r, n^k), with ``V(x) = value_factor * sum_k v_k x^(k)`` and
    ``u(x) = sum_k u_k x^(k)``.  ``value_factor`` is 1 for a flexhinf spec and 1/2 for a PPR
    spec, where the ``v_k`` are then exactly PPR's ``v{k}.'`` (PPR writes
    ``V = 1/2 sum v{k}.' x^(k)``); the ``u_k`` are PPR's ``K{k}``.

Every file also holds ``format`` (``"flexhinf-hji-solution/1"``), ``convention``, ``gamma``,
``order``, ``value_scale``, ``state_names``, ``control_names``, ``disturbance_names``
(the variable order of x, u, w) and ``description``.  Files are written atomically: a
temporary file in the target folder, then :func:`os.replace`.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Literal

import numpy as np

from ..atomic import write_atomic
from ..exceptions import ArgumentError, OutputPathError
from ..series.kronecker import series_to_kronecker
from .solver import HJIResult

__all__ = ["FORMAT", "OUTPUT_CONVENTIONS", "OUTPUT_SUFFIXES", "OutputConvention",
           "check_output_path", "solution_arrays", "write_arrays", "write_solution"]

FORMAT = "flexhinf-hji-solution/1"
OutputConvention = Literal["monomial", "kronecker"]
OUTPUT_CONVENTIONS: tuple[str, ...] = ("monomial", "kronecker")
OUTPUT_SUFFIXES: tuple[str, ...] = (".npz", ".mat", ".json")


def check_output_path(path: str | Path, option: str = "--output") -> Path:
    """``path`` as a writable file name: suffix .npz/.mat/.json, not a folder, folder exists.

    Raises
    ------
    OutputPathError
        The path is a directory, its folder does not exist or is not a folder, or the
        suffix is not one of :data:`OUTPUT_SUFFIXES`.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputPathError(f"{option} {p}: is a directory; give a file name ending in "
                              f"{', '.join(OUTPUT_SUFFIXES)}")
    if p.suffix.lower() not in OUTPUT_SUFFIXES:
        raise OutputPathError(f"{option} {p}: unknown file type {p.suffix or '(none)'!r}; use "
                              f"{', '.join(OUTPUT_SUFFIXES)}")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.exists():
        raise OutputPathError(f"{option} {p}: the folder {folder} does not exist")
    if not folder.is_dir():
        raise OutputPathError(f"{option} {p}: {folder} is not a folder")
    return p


def solution_arrays(res: HJIResult, *, convention: OutputConvention = "monomial",
                    value_scale: float = 1.0, description: str = "") -> dict[str, object]:
    """The named arrays and metadata of a solution file (module docstring)."""
    if convention not in OUTPUT_CONVENTIONS:
        raise ArgumentError(f"--convention: {convention!r} is not one of "
                            f"{', '.join(OUTPUT_CONVENTIONS)}")
    if not (math.isfinite(value_scale) and value_scale > 0):
        raise ArgumentError(f"value_scale: must be a positive finite number, got {value_scale}")
    out: dict[str, object] = {
        "format": FORMAT, "convention": convention, "gamma": float(res.gamma),
        "order": int(res.order), "value_scale": float(value_scale),
        "state_names": list(res.state_names), "control_names": list(res.control_names),
        "disturbance_names": list(res.disturbance_names), "description": description,
    }
    r = len(res.disturbance_names)
    if convention == "monomial":
        e, c = res.value.to_monomials()
        out["value_exponents"], out["value_coefficients"] = e, value_scale * c[:, 0]
        out["control_exponents"], out["control_coefficients"] = res.control.to_monomials()
        if r:
            (out["disturbance_exponents"],
             out["disturbance_coefficients"]) = res.disturbance.to_monomials()
        return out
    # V_spec = value_scale * V = value_factor * sum_k v_k x^(k), v_k those of flexhinf's V
    out["value_factor"] = float(value_scale)
    for k, v in series_to_kronecker(res.value).items():
        out[f"v{k}"] = v
    for k, u in series_to_kronecker(res.control).items():
        out[f"u{k}"] = u
    if r:
        for k, w in series_to_kronecker(res.disturbance).items():
            out[f"w{k}"] = w
    return out


def _encode(data: dict[str, object], suffix: str) -> bytes:
    if suffix == ".json":
        def js(v: object) -> object:
            return v.tolist() if isinstance(v, np.ndarray) else v
        gamma = float(data["gamma"])  # type: ignore[arg-type]  # a float by construction
        body = {k: js(v) for k, v in data.items()}
        body["gamma"] = gamma if math.isfinite(gamma) else "inf"
        return (json.dumps(body, indent=1) + "\n").encode()
    buf = io.BytesIO()
    if suffix == ".npz":
        arrs = {k: (np.asarray(v) if not isinstance(v, list) else np.array(v, dtype=str))
                for k, v in data.items()}
        np.savez(buf, **arrs)  # type: ignore[arg-type]  # numpy's stub: allow_pickle kw
    else:  # names (lists of str) become MATLAB cell arrays of char
        from ..matv5 import write_mat

        return write_mat(data, compress=True)
    return buf.getvalue()


def write_solution(path: str | Path, res: HJIResult, *,
                   convention: OutputConvention = "monomial", value_scale: float = 1.0,
                   description: str = "") -> Path:
    """Write the coefficients of ``res`` to ``path`` (.npz / .mat / .json) atomically.

    Raises
    ------
    OutputPathError
        See :func:`check_output_path`.
    """
    return write_arrays(path, solution_arrays(res, convention=convention,
                                              value_scale=value_scale,
                                              description=description))


def write_arrays(path: str | Path, arrays: dict[str, object]) -> Path:
    """Write named arrays and metadata (numbers, strings, lists of names) to ``path``
    (.npz / .mat / .json, chosen by the suffix) atomically; ``arrays`` must hold ``gamma``.

    Raises
    ------
    OutputPathError
        See :func:`check_output_path`, or the file cannot be written.
    """
    p = check_output_path(path)
    data = _encode(arrays, p.suffix.lower())
    try:
        write_atomic(p, data, mkdir=False)
    except OSError as exc:
        raise OutputPathError(f"--output {p}: cannot be written in {p.parent} "
                              f"({exc.strerror or exc})") from None
    return p
