r"""Large-deflection truth model: a geometrically exact planar beam on a hub (Exudyn).

The Table A.1 link (:class:`~flexhinf.params.ArmParameters`) is meshed into ``elements``
2-node Simo-Reissner beam elements (default 16; Exudyn's ``ObjectBeamGeometricallyExact2D``,
Simo and Vu-Quoc 1986; nodes ``NodeRigidBody2D`` with coordinates x, y, phi), so that the
kinematics are exact for any deflection and rotation -- no truncation in the deflection, the
centrifugal stiffening and foreshortening come for free.  The first node is the hub: its position is
held by two coordinate constraints, its rotation is the hub angle theta (free, or prescribed
by a coordinate constraint with a user offset), and it carries a rigid body of inertia
``hub_inertia`` (I0); the link's own inertia J0 = rho L0^3 / 3 comes from the elements.
The payload is a rigid body (mass M_L, inertia J_L) on the last node.

Settings the thesis does not fix (stated in ``docs/exact-beam.md``):

* the cross-section.  Table A.1 gives EI and rho only; the beam is made effectively
  inextensible and shear-rigid (the Euler-Bernoulli limit of the assumed-modes models) by a
  thin strip of thickness h (default 3 mm): EA = 12 EI / h^2, GA = (5/12) EA (shear factor
  5/6, nu = 0.2), rho J = rho h^2 / 12;
* structural damping.  The engine has material bending damping d_K (moment d_K kappa'), which
  is stiffness proportional: mode i gets the damping ratio zeta_i = d_K omega_i / (2 EI).
  ``damping="first_mode"`` picks d_K = 2 zeta_1 EI / omega_1 so that the first clamped mode
  has the damping ratio of the assumed-modes model (f_s1 / (2 sqrt(k_1 m_1)), Ch. 2 rule);
  higher modes are then more damped than in that model (zeta_i = zeta_1 omega_i / omega_1);
* hub friction F_h theta' + C_coul tanh(kappa theta' / 2) (the thesis sigmoid) and the
  control torque are evaluated once per time step from the state at the start of the step
  and held over the step (zero-order hold; explicit, stable for h F / J << 1);
* time integration: Exudyn's implicit generalized-alpha with fixed step ``step`` (default
  1 ms) and spectral radius 0.9, modified Newton, dense linear solver.

Sensors (:class:`BeamState`, computed every step from the node coordinates): hub angle and
rate; the transverse deflection of every node in the hub frame, w_j = Y_j (material point
s_j = j L0 / n_e); the tip deflection; and the modal amplitudes delta, delta' of a given
:class:`~flexhinf.beam.ModeSet` (the design model's modes) by a *mass-weighted* least-squares
fit of w on the nodes: delta = argmin sum_j m_j (w_j - phi(s_j / L0) . delta)^2
+ J_L (psi_tip - phi'(1) . delta / L0)^2, with m_j the lumped link mass of node j (rho L0 /
n_e, half at the ends) plus M_L at the tip, and psi_tip the tip cross-section rotation in the
hub frame.  This is the discrete form of the modal projection delta_i = <phi_i, w>_M /
<phi_i, phi_i>_M in the modal-mass inner product in which the clamped-mass modes are
orthogonal, so fitting m_d modes gives (to discretisation accuracy) the first m_d
coefficients of a fit with more modes -- what the assumed-modes simulator passes a
controller designed on fewer modes.

Exudyn is optional (``pip install flexhinf[truth]``); without it, building an
:class:`ExactBeam` raises :class:`~flexhinf.exceptions.MissingDependencyError`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..beam import ModeSet, compute_modes
from ..exceptions import ArgumentError, MissingDependencyError
from ..params import ArmParameters
from ..validation import check_scalar

DampingChoice = Literal["first_mode", "none"]
BeamStatus = Literal["not_settled", "diverged", "limit", "integration_failed"]
#: The beam's run statuses, a subset of the simulator's closed set
#: (:data:`flexhinf.sim.status.RUN_STATUSES`): ``not_settled`` = reached t_final (whether
#: the loop settled is judged by :mod:`flexhinf.sim.exact_loop`, which knows the reference),
#: ``diverged`` = state non-finite or beyond the bound,
#: ``limit`` = the torque limit stopped the run, ``integration_failed`` = the engine's
#: Newton iteration failed even after its step reductions).
BEAM_STATUSES: tuple[str, ...] = ("not_settled", "diverged", "limit", "integration_failed")
DAMPING_CHOICES = ("first_mode", "none")
_VERBOSE = 0
NEWTON_RTOL = 1e-6
NEWTON_ATOL = 1e-6  # residual floor ~1e-8 (N, N m) with the friction user function
MODIFIED_NEWTON = True


def require_exudyn() -> Any:
    """Import and return ``exudyn``, or raise :class:`MissingDependencyError`."""
    try:
        import exudyn
    except ImportError as exc:
        raise MissingDependencyError(
            "the exact-beam truth model needs the Exudyn engine, which is not installed; "
            "install the optional extra with `pip install flexhinf[truth]` (or "
            "`pip install exudyn`)") from exc
    return exudyn


def exudyn_available() -> bool:
    """Whether the optional engine can be imported."""
    try:
        require_exudyn()
    except MissingDependencyError:
        return False
    return True


@dataclass(frozen=True, slots=True)
class BeamState:
    """Sensor values at the start of one time step (see the module docstring).

    ``delta`` / ``delta_dot`` are the projected amplitudes on the run's mode set (empty if
    no mode set was given); ``tip_deflection`` is the tip's transverse deflection in the hub
    frame [m]; ``tip_angle`` the angle of the hub-to-tip chord, theta + atan2(Y, X) [rad].
    """

    t: float
    theta: float
    theta_dot: float
    delta: NDArray[np.float64]
    delta_dot: NDArray[np.float64]
    tip_deflection: float
    tip_angle: float


@dataclass(frozen=True, eq=False)
class ExactBeamResult:
    """One run of the exact beam, sampled every ``dt_out``.

    Attributes
    ----------
    t, theta, theta_dot : ndarray (N,)
        Time, hub angle, hub rate.
    tip_deflection : ndarray (N,)
        Transverse tip deflection in the hub frame [m].
    tip_rad : ndarray (N,)
        theta + tip_deflection / L0, the tip position (2.9) of the assumed-modes models [rad].
    tip_angle : ndarray (N,)
        Exact angle of the hub-to-tip chord [rad].
    delta, delta_dot : ndarray (N, m)
        Projected modal amplitudes (m = modes of the projection basis; 0 columns if none).
    torque : ndarray (N,)
        Control torque applied (after the limit, before friction) [N m].
    friction : ndarray (N,)
        Hub friction torque F_h theta' + F_c(theta') [N m].
    status : str
        One of :data:`BEAM_STATUSES`.
    message : str
        Why the run stopped.
    t_end : float
        Time reached.
    n_steps : int
        Step attempts (fixed step; more when the engine retried steps after a Newton
        failure).
    step : float
        Time step [s].
    elements : int
        Number of beam elements.
    wall_time : float
        Seconds.
    extra : ndarray (N, k)
        Caller's per-step record (e.g. controller states); 0 columns if none.
    """

    t: NDArray[np.float64]
    theta: NDArray[np.float64]
    theta_dot: NDArray[np.float64]
    tip_deflection: NDArray[np.float64]
    tip_rad: NDArray[np.float64]
    tip_angle: NDArray[np.float64]
    delta: NDArray[np.float64]
    delta_dot: NDArray[np.float64]
    torque: NDArray[np.float64]
    friction: NDArray[np.float64]
    status: BeamStatus
    message: str
    t_end: float
    n_steps: int
    step: float
    elements: int
    wall_time: float
    length: float
    extra: NDArray[np.float64]

    @property
    def ok(self) -> bool:
        """The run reached the final time (status ``not_settled``)."""
        return self.status == "not_settled"

    @property
    def peak_deflection_ratio(self) -> float:
        """max |tip deflection| / L0 over the run (NaN if empty)."""
        if not self.tip_deflection.size:
            return math.nan
        return float(np.nanmax(np.abs(self.tip_deflection)) / self.length)


TorqueLaw = Callable[[BeamState], float]
HubMotion = Callable[[float], float]


@dataclass(frozen=True, eq=False)
class ExactBeam:
    """The Table A.1 arm as a geometrically exact beam; build with :func:`exact_beam`.

    Attributes
    ----------
    params : ArmParameters
        Link, hub, payload and friction data.
    elements : int
        Number of beam elements.
    axial_stiffness, shear_stiffness, cross_section_inertia : float
        EA [N], GA [N], rho J [kg m] (from ``thickness``).
    bending_damping : float
        d_K [N m^2 s].
    friction : bool
        Coulomb sigmoid on (hub viscous friction always on).
    first_mode_damping_ratio : float
        Damping ratio zeta_1 of the first clamped mode (what ``bending_damping`` matches).
    """

    params: ArmParameters
    elements: int
    thickness: float
    axial_stiffness: float
    shear_stiffness: float
    cross_section_inertia: float
    bending_damping: float
    friction: bool
    first_mode_damping_ratio: float

    @property
    def length(self) -> float:
        """L0 [m]."""
        return float(self.params.length)

    def modal_damping_ratios(self, modes: ModeSet) -> NDArray[np.float64]:
        """Damping ratios d_K omega_i / (2 EI) of the clamped modes under bending damping."""
        EI = self.params.flexural_rigidity
        return self.bending_damping * np.asarray(modes.omega) / (2.0 * EI)

    def projection(self, modes: ModeSet | None) -> NDArray[np.float64]:
        """Matrix P (m, n_e + 1): delta = P [w_1..w_ne, psi_tip] (mass-weighted fit)."""
        if modes is None:
            return np.zeros((0, self.elements + 1))
        ne, p = self.elements, self.params
        xi = np.arange(1, ne + 1) / ne
        Phi = np.vstack([modes.shape(xi).T, modes.dphi_tip[None, :] / p.length])
        w = np.full(ne + 1, p.mass_per_length * p.length / ne)
        w[ne - 1] = 0.5 * p.mass_per_length * p.length / ne + p.payload_mass
        w[ne] = p.payload_inertia
        G = Phi.T @ (w[:, None] * Phi)
        return np.linalg.solve(G, Phi.T * w[None, :])

    def run(self, *, t_final: float, torque: TorqueLaw | None = None,
            hub_angle: HubMotion | None = None, theta0: float = 0.0, omega0: float = 0.0,
            modes: ModeSet | None = None, dt_out: float = 0.01, step: float = 1e-3,
            torque_limit: float = math.inf, torque_mode: Literal["saturate", "stop"] = "saturate",
            divergence_bound: float = 1e6, record: Callable[[], NDArray[np.float64]] | None = None,
            spectral_radius: float = 0.9) -> ExactBeamResult:
        """Integrate the beam from rest-shape (undeformed) initial conditions.

        Parameters
        ----------
        t_final : float
            Final time [s].
        torque : callable, optional
            Control law ``u = torque(state)`` (N m), evaluated at the start of every step and
            held over it; the hub friction is added by the model.  Ignored if ``hub_angle``.
        hub_angle : callable, optional
            Prescribed hub angle theta(t) (then the torque is the constraint's reaction and
            friction plays no role); e.g. a spin-up or a constant rate.
        theta0, omega0 : float
            Initial hub angle and rate; the undeformed link starts in rigid rotation at
            ``omega0`` (node velocities omega0 x r).
        modes : ModeSet, optional
            Basis on which delta, delta' are projected (the design model's modes).
        dt_out : float
            Output sampling period (a multiple of ``step`` is used).
        step : float
            Fixed time step of the generalized-alpha integrator [s].
        torque_limit, torque_mode
            |u| <= limit: ``saturate`` clips, ``stop`` ends the run with status ``limit``.
        divergence_bound : float
            Status ``diverged`` when |theta'| or |tip deflection| / L0 exceeds it, or a
            coordinate is not finite.
        record : callable, optional
            Called at each output time; its 1-D array is stored in ``result.extra``.

        Returns
        -------
        ExactBeamResult

        Raises
        ------
        ArgumentError
            Non-positive or non-finite times, ``dt_out < step``, an unknown torque mode.
        MissingDependencyError
            If Exudyn is not installed.
        """
        tf = check_scalar("t_final", t_final, positive=True)
        h = check_scalar("step", step, positive=True)
        dto = check_scalar("dt_out", dt_out, positive=True)
        check_scalar("theta0", theta0)
        check_scalar("omega0", omega0)
        check_scalar("spectral_radius", spectral_radius, low=0.0, high=1.0)
        if h > tf:
            raise ArgumentError(f"step: must not exceed t_final = {tf:g} s, got {h:g}")
        if dto < h:
            raise ArgumentError(f"dt_out: must be >= step = {h:g} s, got {dto:g}")
        if torque_mode not in ("saturate", "stop"):
            raise ArgumentError(f"torque_mode: must be 'saturate' or 'stop', got {torque_mode!r}")
        lim = check_scalar("torque_limit", torque_limit, positive=True, allow_inf=True)
        exu = require_exudyn()
        from exudyn import itemInterface as ii
        return _Run(self, exu, ii, tf=tf, h=h, every=max(1, int(round(dto / h))),
                    torque=torque, hub_angle=hub_angle, theta0=float(theta0),
                    omega0=float(omega0), modes=modes, lim=lim, stop=torque_mode == "stop",
                    bound=float(divergence_bound), record=record,
                    rho_inf=float(spectral_radius)).result()


def _first_mode_ratio(params: ArmParameters, modes: ModeSet) -> float:
    from .arm import structural_damping  # the assumed-modes model's damping rule

    fs = structural_damping(params, modes)
    return float(fs[0] / (2.0 * math.sqrt(modes.k[0] * modes.modal_mass[0])))


def exact_beam(params: ArmParameters | None = None, *, elements: int = 16,
               thickness: float = 3e-3, damping: DampingChoice = "first_mode",
               friction: bool = True) -> ExactBeam:
    """The Table A.1 arm (or ``params``) as an Exudyn geometrically exact beam.

    Parameters
    ----------
    params : ArmParameters, optional
        Default: the consistent reading of Table A.1.
    elements : int
        Beam elements (2..200).  The 2-node elements converge at second order: with 16
        (32) elements the first two clamped frequencies are 0.04 % (0.0004 %) and 0.9 %
        (0.2 %) above the Euler-Bernoulli values (tests/models/test_exact_beam.py); the
        run time is dominated by the per-step Python work, not by the mesh.
    thickness : float
        Strip thickness h [m] that sets EA, GA and rho J (module docstring); the bending
        stiffness is always ``params.flexural_rigidity``.
    damping : {"first_mode", "none"}
        Bending damping matching the first mode's damping ratio, or none.
    friction : bool
        Include the Coulomb sigmoid (viscous hub friction is always included).

    Raises
    ------
    ArgumentError
        Bad ``elements``, ``thickness`` or ``damping``.
    """
    p = params or ArmParameters()
    if isinstance(elements, bool) or not isinstance(elements, int | np.integer) \
            or not 2 <= int(elements) <= 200:
        raise ArgumentError(f"elements: must be an integer in 2..200, got {elements!r}")
    hth = check_scalar("thickness", thickness, positive=True)
    if hth > 0.1 * p.length:
        raise ArgumentError(f"thickness: must be < L0 / 10 = {0.1 * p.length:g} m for a "
                            f"slender beam, got {hth:g}")
    if damping not in DAMPING_CHOICES:
        raise ArgumentError(f"damping: must be one of {DAMPING_CHOICES}, got {damping!r}")
    EI = p.flexural_rigidity
    EA = 12.0 * EI / hth**2
    ms = compute_modes(p, 1)
    z1 = _first_mode_ratio(p, ms)
    dK = 2.0 * z1 * EI / float(ms.omega[0]) if damping == "first_mode" else 0.0
    return ExactBeam(params=p, elements=int(elements), thickness=hth, axial_stiffness=EA,
                     shear_stiffness=5.0 / 12.0 * EA,
                     cross_section_inertia=p.mass_per_length * hth**2 / 12.0,
                     bending_damping=dK, friction=bool(friction), first_mode_damping_ratio=z1)


class _Run:
    """One Exudyn system, built, integrated and read (internal)."""

    def __init__(self, beam: ExactBeam, exu: Any, ii: Any, *, tf: float, h: float,
                 every: int, torque: TorqueLaw | None, hub_angle: HubMotion | None,
                 theta0: float, omega0: float, modes: ModeSet | None, lim: float,
                 stop: bool, bound: float, record: Callable[[], NDArray[np.float64]] | None,
                 rho_inf: float):
        self.beam, self.exu = beam, exu
        self.tf, self.h, self.every = tf, h, every
        self.torque, self.hub_angle = torque, hub_angle
        self.lim, self.stop, self.bound, self.record = lim, stop, bound, record
        self.rho_inf = rho_inf
        p = beam.params
        self.P = beam.projection(modes)
        self.m = self.P.shape[0]
        ne = beam.elements
        le = p.length / ne
        self.s = np.arange(ne + 1) * le
        SC = exu.SystemContainer()
        mbs = SC.AddSystem()
        c0, s0 = math.cos(theta0), math.sin(theta0)
        nodes = []
        for j in range(ne + 1):
            x = self.s[j]
            nodes.append(mbs.AddNode(ii.NodeRigidBody2D(
                referenceCoordinates=[x, 0.0, 0.0],
                initialCoordinates=[x * c0 - x, x * s0, theta0],
                initialVelocities=[-omega0 * x * s0, omega0 * x * c0, omega0])))
        for j in range(ne):
            mbs.AddObject(ii.ObjectBeamGeometricallyExact2D(
                nodeNumbers=[nodes[j], nodes[j + 1]], length=le,
                massPerLength=p.mass_per_length, crossSectionInertia=beam.cross_section_inertia,
                bendingStiffness=p.flexural_rigidity, axialStiffness=beam.axial_stiffness,
                shearStiffness=beam.shear_stiffness, bendingDamping=beam.bending_damping))
        # hub: position immaterial (constrained), so its mass is a placeholder
        mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=nodes[0], mass=1.0,
                                           inertia=p.hub_inertia))
        if p.payload_mass > 0 or p.payload_inertia > 0:
            mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=nodes[-1], mass=p.payload_mass,
                                               inertia=p.payload_inertia))
        ng = mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
        mg = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=ng, coordinate=0))
        for c in (0, 1):
            mc = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))
            mbs.AddObject(ii.CoordinateConstraint(markerNumbers=[mg, mc]))
        mth = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=2))
        if hub_angle is not None:
            def offset(mbs_: Any, t: float, item: int, lOffset: float) -> float:
                return float(hub_angle(t))
            mbs.AddObject(ii.CoordinateConstraint(markerNumbers=[mg, mth],
                                                  offsetUserFunction=offset))
        else:
            # hub friction, implicit: evaluated by the engine at every Newton iteration
            mbs.AddObject(ii.CoordinateSpringDamper(
                markerNumbers=[mg, mth], stiffness=0.0, damping=0.0,
                springForceUserFunction=self._friction_uf))
        self.load = mbs.AddLoad(ii.LoadCoordinate(markerNumber=mth, load=0.0))
        mbs.Assemble()
        self.mbs = mbs
        self.ix = np.array([mbs.GetNodeODE2Index(n) for n in nodes], dtype=int)
        self.ref_x = self.s.copy()
        nmax = int(math.floor(tf / (h * every) + 1e-9)) + 1
        self.T = np.full(nmax, np.nan)
        self.Y = np.full((nmax, 6), np.nan)
        self.D = np.full((nmax, 2 * self.m), np.nan)
        self.E: list[NDArray[np.float64]] = []
        self.k = 0
        self.n_out = 0
        self.status: BeamStatus = "not_settled"
        self.message = ""
        self.last_t = 0.0
        self.t_start = 0.0
        self.user_error: Exception | None = None

    def state(self, t: float) -> tuple[BeamState, NDArray[np.float64]]:
        q = self.mbs.systemData.GetODE2Coordinates()
        v = self.mbs.systemData.GetODE2Coordinates_t()
        ix = self.ix
        x = self.ref_x + q[ix]
        y = q[ix + 1]
        vx, vy = v[ix], v[ix + 1]
        th, thd = float(q[ix[0] + 2]), float(v[ix[0] + 2])
        c, s = math.cos(th), math.sin(th)
        X = c * x + s * y
        Yh = -s * x + c * y
        Yd = -s * vx + c * vy - thd * X
        psi = float(q[ix[-1] + 2]) - th
        psid = float(v[ix[-1] + 2]) - thd
        w = np.append(Yh[1:], psi)
        wd = np.append(Yd[1:], psid)
        d = self.P @ w
        dd = self.P @ wd
        tip = float(Yh[-1])
        ang = th + math.atan2(Yh[-1], X[-1])
        return BeamState(t=t, theta=th, theta_dot=thd, delta=d, delta_dot=dd, tip_deflection=tip,
                         tip_angle=ang), np.concatenate([q, v])

    def friction(self, w: float) -> float:
        p = self.beam.params
        f = p.hub_viscous_friction * w
        if self.beam.friction:
            f += p.coulomb_amplitude * math.tanh(0.5 * p.coulomb_slope * w)
        return f

    def _friction_uf(self, mbs: Any, t: float, item: int, u: float, v: float, k: float,
                     d: float, offset: float) -> float:
        return self.friction(v)

    def post_step(self, mbs: Any, t: float) -> bool:
        self.t_start = t  # end of an accepted step = start of the next
        return True

    def pre_step(self, mbs: Any, t_end: float) -> bool:
        # the engine passes the end time of the step it is about to compute; the state is
        # that at the end of the last accepted step
        t = self.t_start
        st, z = self.state(t)
        self.last_t = t
        if not np.all(np.isfinite(z)) or abs(st.theta_dot) > self.bound \
                or abs(st.tip_deflection) > self.bound * self.beam.length:
            self.status, self.message = "diverged", (
                f"state non-finite or beyond the bound {self.bound:g} at t = {t:.4g} s")
            return False
        u = 0.0
        fr = 0.0
        if self.hub_angle is None:
            if self.torque is not None:
                try:
                    u = float(self.torque(st))
                except Exception as exc:  # re-raised after the engine returns
                    self.user_error = exc
                    return False
                if not math.isfinite(u):
                    self.status, self.message = "diverged", f"torque not finite at t = {t:.4g} s"
                    return False
                if abs(u) > self.lim:
                    if self.stop:
                        self.status, self.message = "limit", (
                            f"|u| = {abs(u):.4g} N m > limit {self.lim:g} at t = {t:.4g} s")
                        return False
                    u = math.copysign(self.lim, u)
            fr = self.friction(st.theta_dot)
            mbs.SetLoadParameter(self.load, "load", u)
        # output on the grid t = i * every * h; a step the engine retries (after a Newton
        # failure, with a smaller step) overwrites its row instead of appending one
        hout = self.h * self.every
        i = int(round(t / hout))
        if abs(t - i * hout) <= 1e-9 * max(1.0, t) and i < self.T.size:
            self.n_out = i + 1
            self.T[i] = t
            self.Y[i] = (st.theta, st.theta_dot, st.tip_deflection, st.tip_angle, u, fr)
            if self.m:
                self.D[i, :self.m] = st.delta
                self.D[i, self.m:] = st.delta_dot
            if self.record is not None:
                del self.E[i:]
                self.E.append(np.atleast_1d(np.asarray(self.record(), dtype=float)))
        self.k += 1
        return True

    def result(self) -> ExactBeamResult:
        exu = self.exu
        ss = exu.SimulationSettings()
        nsteps = int(round(self.tf / self.h))
        ti = ss.timeIntegration
        ti.numberOfSteps = nsteps
        ti.endTime = nsteps * self.h
        ti.verboseMode = _VERBOSE
        ti.generalizedAlpha.spectralRadius = self.rho_inf
        ti.newton.useModifiedNewton = MODIFIED_NEWTON
        # the stiff axial / shear terms put the residual's round-off floor near 1e-8
        # relative, so the engine's default 1e-8 makes Newton stall; 1e-6 is its examples'
        ti.newton.relativeTolerance = NEWTON_RTOL
        ti.newton.absoluteTolerance = NEWTON_ATOL
        ss.solution.file.write = False
        ss.linearSolver.solverType = exu.LinearSolverType.EXUdense
        ss.show.computationTime = False
        ss.show.statistics = False
        self.mbs.SetPreStepUserFunction(self.pre_step)
        self.mbs.SetPostStepUserFunction(self.post_step)
        t0 = time.perf_counter()
        try:
            ok = self.mbs.SolveDynamic(ss)
        except Exception as exc:  # the engine reports Newton failure as an exception
            ok = False
            if self.status == "not_settled":
                self.status = "integration_failed"
                self.message = f"Exudyn: {type(exc).__name__}: {str(exc)[:200]}"
        wall = time.perf_counter() - t0
        if self.user_error is not None:  # an error in the caller's control law is theirs
            raise self.user_error
        if self.status == "not_settled" and not ok:
            self.status = "integration_failed"
            self.message = "Exudyn SolveDynamic returned failure"
        if self.status == "not_settled":
            # the final state (after the last step) is recorded too
            st, _ = self.state(nsteps * self.h)
            i = int(round(nsteps / self.every))
            if nsteps % self.every == 0 and i < self.T.size:
                self.T[i] = nsteps * self.h
                self.Y[i] = (st.theta, st.theta_dot, st.tip_deflection, st.tip_angle,
                             self.Y[i - 1, 4] if i else 0.0, self.Y[i - 1, 5] if i else 0.0)
                if self.m:
                    self.D[i, :self.m] = st.delta
                    self.D[i, self.m:] = st.delta_dot
                if self.record is not None:
                    del self.E[i:]
                    self.E.append(np.atleast_1d(np.asarray(self.record(), dtype=float)))
                self.n_out = i + 1
            self.last_t = nsteps * self.h
            self.message = f"reached t_final = {self.last_t:g} s"
        n = self.n_out
        L0 = self.beam.length
        Y = self.Y[:n]
        extra = np.vstack(self.E[:n]) if self.E else np.zeros((n, 0))
        return ExactBeamResult(
            t=self.T[:n].copy(), theta=Y[:, 0].copy(), theta_dot=Y[:, 1].copy(),
            tip_deflection=Y[:, 2].copy(), tip_rad=Y[:, 0] + Y[:, 2] / L0,
            tip_angle=Y[:, 3].copy(), delta=self.D[:n, :self.m].copy(),
            delta_dot=self.D[:n, self.m:].copy(), torque=Y[:, 4].copy(),
            friction=Y[:, 5].copy(), status=self.status, message=self.message,
            t_end=float(self.last_t), n_steps=int(self.k), step=self.h,
            elements=self.beam.elements, wall_time=wall, length=L0, extra=extra)
