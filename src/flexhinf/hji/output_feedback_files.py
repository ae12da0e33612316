r"""Coefficients of an observer-based controller written to ``.npz`` / ``.mat`` / ``.json``.

``flexhinf hji SPEC --measure ... --output FILE [--convention monomial|kronecker]``.  The
file holds ``format`` (``"flexhinf-hji-observer-controller/1"``), ``convention``, ``gamma``,
``order``, ``value_scale``, ``status``, the names (``state_names``, ``control_names``,
``disturbance_names``, ``measurement_names``) and, in the ``"monomial"`` convention (default),

* the controller, the simulator's interface
  (:meth:`flexhinf.hji.output_feedback.ObserverController.polynomials`):
  ``F_exponents`` (K1, n + ny) / ``F_coefficients`` (K1, n) with
  ``xi' = sum_k F_coefficients[k] prod_i v_i ** F_exponents[k, i]``, ``v = (xi, y)``, and
  ``H_exponents`` (K2, n) / ``H_coefficients`` (K2, m) with ``u = H(xi)``, ``xi(0) = 0``;
* the pieces: ``value_*`` (V), ``control_*`` (u*), ``disturbance_*`` (w*), ``filter_value_*``
  (Q), ``gain_exponents`` (K, n) / ``gain_coefficients`` (K, n * ny) (G, row-major n x ny),
  each an exponent / coefficient pair in the monomial convention of
  :mod:`flexhinf.hji.solution_files`.

In the ``"kronecker"`` convention (PPR-style MATLAB code, :mod:`flexhinf.series.kronecker`:
symmetric coefficients over ``x^(k) = kron(x, kron(x, ...))``, ``n^k`` entries, and
``x^(0) = 1``):

* the controller ``xi' = sum_k drift{k} xi^(k) + sum_k gain{k} kron(y, xi^(k))``,
  ``u = sum_k u{k} xi^(k)``, ``xi(0) = 0``: ``drift1, drift2, ...`` (n, n^k) are the terms
  of the controller field free of y (``F`` at ``y = 0``) and ``gain0, gain1, ...``
  (n, ny n^k) those linear in y, ``gain{k} = [G_k^(1), ..., G_k^(ny)]`` with
  ``G(xi)(:, j) = sum_k G_k^(j) xi^(k)`` the output-injection gain (so
  ``G(xi) y = sum_k gain{k} kron(y, xi^(k))``, MATLAB ``kron(y, xk)`` with y a column);
* the pieces: ``v2, v3, ...`` (V = value_factor sum_k v{k} xi^(k)), ``u1, u2, ...`` (u*,
  the same as the controller's u{k}), ``w1, w2, ...`` (w*) exactly as in the Kronecker
  state-feedback file of :mod:`flexhinf.hji.solution_files`, and ``q2, q3, ...`` (1, n^k),
  the filter value function ``Q = sum_k q{k} x^(k)`` (flexhinf's scale, not multiplied by
  ``value_factor``).

Degrees whose coefficients all vanish are left out (a missing ``drift{k}`` is zero).

Written atomically (temporary file in the target folder, then :func:`os.replace`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..series.kronecker import series_to_kronecker
from .output_feedback import ObserverController
from .solution_files import OutputConvention, solution_arrays, write_arrays

__all__ = ["FORMAT", "observer_arrays", "write_observer_controller"]

FORMAT = "flexhinf-hji-observer-controller/1"


def observer_arrays(oc: ObserverController, *, description: str = "",
                    convention: OutputConvention = "monomial", value_scale: float = 1.0
                    ) -> dict[str, object]:
    """The named arrays and metadata of an observer-controller file (module docstring).

    Raises
    ------
    ArgumentError
        ``convention`` not one of ``OUTPUT_CONVENTIONS`` or a bad ``value_scale``
        (:func:`~flexhinf.hji.solution_files.solution_arrays`).
    """
    out = solution_arrays(oc.state_feedback, convention=convention, value_scale=value_scale,
                          description=description)
    out["format"] = FORMAT
    out["measurement_names"] = list(oc.measurement_names)
    out["status"] = oc.status
    if convention == "kronecker":
        n, ny = len(oc.state_names), oc.measurement.ny
        for k, a in series_to_kronecker(oc.drift).items():
            out[f"drift{k}"] = a
        cols = [series_to_kronecker(oc.gain[:, j]) for j in range(ny)]
        for k in sorted(set().union(*cols)):
            out[f"gain{k}"] = np.hstack([c.get(k, np.zeros((n, n ** k))) for c in cols])
        for k, q in series_to_kronecker(oc.filter.value).items():
            out[f"q{k}"] = q
        return out
    Fe, Fc, He, Hc = oc.polynomials()
    out["F_exponents"], out["F_coefficients"] = Fe, Fc
    out["H_exponents"], out["H_coefficients"] = He, Hc
    e, c = oc.filter.value.to_monomials()
    out["filter_value_exponents"], out["filter_value_coefficients"] = e, c[:, 0]
    out["gain_exponents"], out["gain_coefficients"] = oc.gain.to_monomials()
    return out


def write_observer_controller(path: str | Path, oc: ObserverController, *,
                              description: str = "", convention: OutputConvention = "monomial",
                              value_scale: float = 1.0) -> Path:
    """Write :func:`observer_arrays` to ``path`` (.npz / .mat / .json) atomically.

    Raises
    ------
    OutputPathError
        See :func:`~flexhinf.hji.solution_files.check_output_path`.
    """
    return write_arrays(path, observer_arrays(oc, description=description,
                                              convention=convention, value_scale=value_scale))
