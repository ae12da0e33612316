r"""Controller protocol of the simulator: plain data, evaluated by compiled code.

Every controller is reduced to one normal form over its measurement vector ``s`` (what its
:class:`Measurement` produces) and its own states ``eta``::

    eta' = F eta + G s + q([s, eta])
    u    = Cc eta + Dc s + p([s, eta])

with ``p`` a polynomial given as ``(exponents (K, n_s + n_eta), coefficients (K, 1))`` and
``q`` one with ``n_eta`` outputs (zero except for kind (d)).
The three kinds of the protocol map onto it:

(a) :class:`LinearController` -- a linear controller with its own states (a
    ``control.StateSpace`` or matrices Ac, Bc, Cc, Dc) driven by the measurement, e.g. the
    Theorem 6.3 regulator (6.23) with input x - x_ref in modal coordinates (6.7);
(b) :class:`PolynomialFeedback` -- u = p(s), no states (Ch. 5 power-series controllers);
(c) :class:`PolynomialRegulator` -- integrator / internal model eta' = F eta + G e with
    e = y - y_ref (chosen rows of s) and u = p([s, eta]) (Ch. 5 / Ch. 7 regulators);
(d) :class:`PolynomialDynamicController` -- eta' = q([s, eta]), u = p([s, eta]), both
    polynomial (observer-based output feedback, Isidori & Astolfi 1992); the normal form
    carries q as ``dpoly`` (eta' = F eta + G s + q([s, eta])).

Measurements (:class:`Measurement`) say which coordinates the controller expects:

* ``physical(n)`` -- the plant state (physical arm state [theta, delta, theta', delta'],
  or the state of a linear plant);
* ``design(arm_d)`` -- design coordinates (5.3) ``[y, delta, p_theta, p_delta]`` of the design
  arm ``arm_d`` (m_d modes) computed from the first m_d modes of the simulated arm
  (nonlinear: p = M_d(delta) qdot, y = theta + K_tip,d delta);
* ``modal(mm)`` -- modal coordinates (6.7) X = T x of a design modal model ``mm`` (linear),
  from the first m_d modes of the simulated arm.

Each may select rows (``select``: indices or a matrix), e.g. the plant part x of the split
(6.8)-(6.11).  The reference enters as ``s = Sel c - r(t) e_r - r'(t) e_rd``; by default
``e_r`` is the first selected coordinate (y or theta), so the first entry of s is y - y_ref.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ArgumentError, ControllerTypeError, ShapeError, SimulationSetupError
from ..validation import as_float_array, check_matrix
from .polynomial import PackedPolynomial, empty_polynomial, pack_polynomial

MEASUREMENT_KINDS = ("physical", "design", "modal")


# --------------------------------------------------------------------------- measurements
@dataclass(frozen=True, eq=False)
class Measurement:
    """Coordinates a controller is driven by (see the module docstring).

    Attributes
    ----------
    kind : str
        ``"physical"``, ``"design"`` or ``"modal"``.
    n_coords : int
        Length of the full coordinate vector c before selection.
    select : ndarray (n_meas, n_coords)
        Selection / combination matrix Sel.
    e_ref, e_ref_rate : ndarray (n_meas,)
        Where r(t) and r'(t) are subtracted.
    design_modes : int
        m_d for design / modal measurements (0 for physical).
    names : tuple of str
        Names of the entries of s.
    """

    kind: str
    n_coords: int
    select: np.ndarray
    e_ref: np.ndarray
    e_ref_rate: np.ndarray
    design_modes: int = 0
    names: tuple[str, ...] = ()
    design_arm: object = None
    modal_model: object = None

    @property
    def n_meas(self) -> int:
        """Length of the measurement vector s."""
        return int(self.select.shape[0])


def _selection(name: str, select: object, n: int, base_names: list[str]) -> tuple[np.ndarray,
                                                                                   list[str]]:
    if select is None:
        return np.eye(n), list(base_names)
    a = np.asarray(select)
    if a.ndim == 1:
        if a.dtype.kind not in "iu" or (a.size and (a.min() < 0 or a.max() >= n)):
            raise ArgumentError(f"{name}: row indices must be integers in 0..{n - 1}, "
                                f"got {a.tolist()}")
        S = np.zeros((a.size, n))
        S[np.arange(a.size), a] = 1.0
        return S, [base_names[i] for i in a]
    S = check_matrix(name, a, shape=(None, n))
    return S, [f"s{i}" for i in range(S.shape[0])]


def _ref_vectors(n_meas: int, e_ref: object, e_ref_rate: object) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    er = np.zeros(n_meas)
    if e_ref is None:
        er[0] = 1.0
    else:
        er = check_matrix("e_ref", e_ref, shape=(n_meas,))
    erd = (np.zeros(n_meas) if e_ref_rate is None
           else check_matrix("e_ref_rate", e_ref_rate, shape=(n_meas,)))
    return er, erd


def physical(n: int, *, select: object = None, e_ref: object = None,
             e_ref_rate: object = None, names: list[str] | None = None) -> Measurement:
    """The plant state (dimension ``n``) minus the reference (on theta / the first state)."""
    base = names or _physical_names(n)
    S, nm = _selection("select", select, n, base)
    er, erd = _ref_vectors(S.shape[0], e_ref, e_ref_rate)
    if er[0] == 1.0 and nm and e_ref is None:
        nm[0] = nm[0] + "-ref"
    return Measurement("physical", n, S, er, erd, 0, tuple(nm))


def _physical_names(n: int) -> list[str]:
    m = n // 2 - 1
    if n % 2 or m < 0:
        return [f"x{i}" for i in range(n)]
    return (["theta"] + [f"delta_{i + 1}" for i in range(m)] + ["theta'"]
            + [f"delta_{i + 1}'" for i in range(m)])


def design(design_arm: object, *, select: object = None, e_ref: object = None,
           e_ref_rate: object = None) -> Measurement:
    """Design coordinates (5.3) [y, delta, p_theta, p_delta] of ``design_arm`` (an ArmModel)."""
    from ..models.arm import ArmModel

    if not isinstance(design_arm, ArmModel):
        raise ArgumentError(f"design_arm: expected an ArmModel, got {type(design_arm).__name__}")
    md = design_arm.m
    base = (["y"] + [f"delta_{i + 1}" for i in range(md)] + ["p_theta"]
            + [f"p_delta_{i + 1}" for i in range(md)])
    S, nm = _selection("select", select, 2 * (md + 1), base)
    er, erd = _ref_vectors(S.shape[0], e_ref, e_ref_rate)
    if e_ref is None and nm:
        nm[0] = nm[0] + "-y_ref"
    return Measurement("design", 2 * (md + 1), S, er, erd, md, tuple(nm), design_arm=design_arm)


def modal(modal_model: object, *, select: object = None, e_ref: object = None,
          e_ref_rate: object = None) -> Measurement:
    """Modal coordinates (6.7) X = T x_d of a design ModalModel (first m_d modes of the arm)."""
    from ..models.modal import ModalModel

    if not isinstance(modal_model, ModalModel):
        raise ArgumentError(
            f"modal_model: expected a ModalModel, got {type(modal_model).__name__}")
    md = modal_model.m
    base = ["y", "theta_r'"]
    for i in range(md):
        base += [f"delta_{i + 1}", f"delta_{i + 1}'"]
    S, nm = _selection("select", select, 2 * (md + 1), base)
    er, erd = _ref_vectors(S.shape[0], e_ref, e_ref_rate)
    if e_ref is None and nm:
        nm[0] = nm[0] + "-y_ref"
    return Measurement("modal", 2 * (md + 1), S, er, erd, md, tuple(nm),
                       modal_model=modal_model)


# ----------------------------------------------------------------------------- controllers
@dataclass(frozen=True, eq=False)
class ControllerForm:
    """The normal form eta' = F eta + G s + q([s, eta]), u = Cc eta + Dc s + p([s, eta]).

    ``poly`` is p (one output), ``dpoly`` is q (n_states outputs; zero when None).
    """

    F: np.ndarray
    G: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    poly: PackedPolynomial
    n_inputs: int
    n_states: int
    kind: str
    measurement: Measurement | None = None
    input_names: tuple[str, ...] = field(default=())
    dpoly: PackedPolynomial | None = None

    def __post_init__(self) -> None:
        if self.dpoly is None:  # no polynomial part in eta'
            object.__setattr__(self, "dpoly", empty_polynomial(self.n_inputs + self.n_states,
                                                               max(self.n_states, 1)))


@dataclass(frozen=True, eq=False)
class LinearController:
    """(a) Linear controller eta' = A eta + B s, u = C eta + D s (single output)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    measurement: Measurement | None = None

    @classmethod
    def from_statespace(cls, sys: object, *, measurement: Measurement | None = None
                        ) -> LinearController:
        """From a ``control.StateSpace`` (one output = the torque)."""
        return cls(np.asarray(sys.A, float), np.asarray(sys.B, float),  # type: ignore[attr-defined]
                   np.asarray(sys.C, float), np.asarray(sys.D, float),  # type: ignore[attr-defined]
                   measurement)

    @classmethod
    def state_feedback(cls, gain: object, *, measurement: Measurement | None = None
                       ) -> LinearController:
        """u = -gain s (no states)."""
        k = np.atleast_2d(as_float_array("gain", gain))
        return cls(np.zeros((0, 0)), np.zeros((0, k.shape[1])), np.zeros((1, 0)), -k,
                   measurement)

    def form(self) -> ControllerForm:
        """Normal form."""
        A0 = np.asarray(self.A, np.float64)
        A = A0 if A0.ndim == 2 else A0.reshape(0, 0)
        nc = A.shape[0]
        D = check_matrix("D", np.atleast_2d(self.D))
        if D.shape[0] != 1:
            raise ShapeError(f"D: the controller must have one output (the hub torque), "
                             f"got {D.shape[0]} outputs")
        ni = D.shape[1]
        A = check_matrix("A", A, shape=(nc, nc))
        B = check_matrix("B", np.reshape(self.B, (nc, ni)) if nc else np.zeros((0, ni)),
                         shape=(nc, ni))
        C = check_matrix("C", np.reshape(self.C, (1, nc)) if nc else np.zeros((1, 0)),
                         shape=(1, nc))
        return ControllerForm(A, B, C[0].copy(), D[0].copy(), empty_polynomial(ni + nc),
                              ni, nc, "linear", self.measurement)


@dataclass(frozen=True, eq=False)
class PolynomialFeedback:
    """(b) Polynomial state feedback u = p(s) (no controller states)."""

    exponents: np.ndarray
    coefficients: np.ndarray
    measurement: Measurement | None = None

    def form(self) -> ControllerForm:
        """Normal form."""
        P = pack_polynomial(self.exponents, self.coefficients, name="feedback")
        if P.n_out != 1:
            raise ShapeError(f"coefficients: the feedback must have one output column, got "
                             f"{P.n_out}")
        ni = P.n_vars
        return ControllerForm(np.zeros((0, 0)), np.zeros((0, ni)), np.zeros(0), np.zeros(ni),
                              P, ni, 0, "polynomial", self.measurement)


@dataclass(frozen=True, eq=False)
class PolynomialRegulator:
    """(c) Regulator: eta' = F eta + G e, e = rows ``error_rows`` of s; u = p([s, eta]).

    With ``F = 0, G = 1`` and ``error_rows = (0,)`` this is an integrator of y - y_ref.
    """

    F: np.ndarray
    G: np.ndarray
    exponents: np.ndarray
    coefficients: np.ndarray
    measurement: Measurement | None = None
    error_rows: tuple[int, ...] = (0,)

    def form(self) -> ControllerForm:
        """Normal form."""
        F = check_matrix("F", np.atleast_2d(self.F), square=True)
        ne = F.shape[0]
        G = check_matrix("G", np.reshape(self.G, (ne, -1)), shape=(ne, len(self.error_rows)))
        P = pack_polynomial(self.exponents, self.coefficients, name="regulator")
        ni = P.n_vars - ne
        if ni <= 0:
            raise ShapeError(f"exponents: {P.n_vars} columns cannot hold the measurement and "
                             f"{ne} controller state(s)")
        if any(not 0 <= r < ni for r in self.error_rows):
            raise ArgumentError(f"error_rows: must index the {ni} measurement entries, got "
                                f"{self.error_rows}")
        Gfull = np.zeros((ne, ni))
        Gfull[:, list(self.error_rows)] = G
        return ControllerForm(F, Gfull, np.zeros(ne), np.zeros(ni), P, ni, ne, "regulator",
                              self.measurement)


@dataclass(frozen=True, eq=False)
class PolynomialDynamicController:
    """(d) Polynomial dynamic (output-feedback) controller eta' = q([s, eta]), u = p([s, eta]).

    Both maps are monomial-convention polynomials over the variables ``[s, eta]`` (the
    measurement first, then the ``n_states`` controller states): ``state_exponents``
    (K1, n_s + n_states) int64 with ``state_coefficients`` (K1, n_states), and
    ``output_exponents`` (K2, n_s + n_states) with ``output_coefficients`` (K2, 1).  Linear
    terms are ordinary degree-1 monomials; :func:`flexhinf.sim.regulator.observer_controller`
    builds one from an observer-based H-infinity controller.
    """

    state_exponents: np.ndarray
    state_coefficients: np.ndarray
    output_exponents: np.ndarray
    output_coefficients: np.ndarray
    n_states: int
    measurement: Measurement | None = None

    def form(self) -> ControllerForm:
        """Normal form (F, G, Cc, Dc zero; everything in the two polynomials).

        Raises
        ------
        ShapeError
            If the column counts disagree, the state map does not have ``n_states``
            outputs, or the output map more than one output.
        """
        ne = int(self.n_states)
        if ne < 1:
            raise ShapeError(f"n_states: a dynamic controller needs >= 1 state, got {ne}")
        Q = pack_polynomial(self.state_exponents, self.state_coefficients, name="state map")
        P = pack_polynomial(self.output_exponents, self.output_coefficients,
                            n_vars=Q.n_vars, name="output map")
        if Q.n_out != ne:
            raise ShapeError(f"state map coefficients: expected {ne} columns (one per "
                             f"controller state), got {Q.n_out}")
        if P.n_out != 1:
            raise ShapeError(f"output map coefficients: the controller must have one output "
                             f"(the hub torque), got {P.n_out} columns")
        ni = Q.n_vars - ne
        if ni < 1:
            raise ShapeError(f"state map exponents: {Q.n_vars} columns cannot hold the "
                             f"measurement and {ne} controller state(s)")
        return ControllerForm(np.zeros((ne, ne)), np.zeros((ne, ni)), np.zeros(ne),
                              np.zeros(ni), P, ni, ne, "polynomial_dynamic", self.measurement,
                              dpoly=Q)


def as_controller(obj: object, *, measurement: Measurement | None = None) -> ControllerForm:
    """Reduce a controller of the protocol to its normal form.

    Accepts a :class:`LinearController`, :class:`PolynomialFeedback`,
    :class:`PolynomialRegulator`, a ``control.StateSpace`` or a pair
    ``(exponents, coefficients)``.  ``measurement`` overrides the controller's own.

    Raises
    ------
    ControllerTypeError
        For any other object.
    """
    import control

    if isinstance(obj, control.StateSpace):
        obj = LinearController.from_statespace(obj)
    elif isinstance(obj, tuple) and len(obj) == 2:
        obj = PolynomialFeedback(np.asarray(obj[0]), np.asarray(obj[1]))
    if isinstance(obj, ControllerForm):  # already in normal form (e.g. from another loop)
        f = obj
    elif not isinstance(obj, LinearController | PolynomialFeedback | PolynomialRegulator
                        | PolynomialDynamicController):
        raise ControllerTypeError(
            f"controller: unsupported type {type(obj).__name__}; expected LinearController, "
            "PolynomialFeedback, PolynomialRegulator, PolynomialDynamicController, "
            "control.StateSpace or a pair "
            "(exponents (K, n) int64, coefficients (K, 1) float64)")
    else:
        f = obj.form()
    meas = measurement if measurement is not None else f.measurement
    if meas is None:
        raise SimulationSetupError(
            f"controller: no measurement declared for the {f.kind} controller with "
            f"{f.n_inputs} input(s); pass measurement=sim.controllers.physical(n) / design(arm) "
            "/ modal(model)")
    if meas.n_meas != f.n_inputs:
        raise SimulationSetupError(
            f"controller/measurement dimension mismatch: the {f.kind} controller expects "
            f"{f.n_inputs} input(s) but the {meas.kind} measurement provides {meas.n_meas} "
            f"({', '.join(meas.names)})")
    return ControllerForm(f.F, f.G, f.Cc, f.Dc, f.poly, f.n_inputs, f.n_states, f.kind, meas,
                          meas.names, f.dpoly)
