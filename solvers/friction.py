"""Dynamic planar rod on a rough floor: exact Coulomb contact (``coulomb``) and regularized
("viscous") friction (``viscous``), for the Stick-Slip protocol.

Model
-----
The strip is the reduced-coordinate rod of :mod:`solvers.kirchhoff_rod` (nodal tangent angles
θ₁..θₙ below the horizontal, constant curvature per element, :class:`PlanarRodEnergy` for the
bending and gravity energy, uniform mesh), clamped at a point moving down with the loading
path, clamp direction θ_c below the horizontal (pointing toward the floor). Positions are the
chain of circular arcs of :func:`solvers.kirchhoff_rod.centreline`; the mass w per length is
lumped on the nodes. Time stepping is backward Euler written as the minimisation of the
incremental potential (dimensionless: lengths over L, forces over B / L², time over
T = √(w L⁴ / B))::

    Φ(θ) = Σⱼ mⱼ |rⱼ(θ) − rⱼᵏ − h vⱼᵏ|² / (2 h²) + E(θ) + τ Σᵢ dsᵢ (κᵢ − κᵢᵏ)² / (2 h),

τ a Kelvin–Voigt internal damping time (moment B (κ + τ κ̇)), with the contact of the tip
(the only point allowed to touch the floor, z = 0) imposed at the end of the step. Q = −f_x
and P = f_z are the forces of the rod on the floor (f the floor force on the tip, the Lagrange
multiplier of the step).

Contact laws, per time step
---------------------------
``coulomb`` solves the Signorini–Coulomb law exactly: the tip is either free (f = 0, z ≥ 0),
stuck (tangential displacement over the step zero, z = 0, P ≥ 0, |Q| ≤ μ P) or sliding
(z = 0, Q = s μ P with s the sign of the step's slip, which must agree). For one contact in
2D these cases are enumerated: each is an equality-constrained Newton solve of the step, and
the first one that satisfies its inequalities is accepted (the previous step's case is tried
first). A stuck tip has exactly zero drift.

``viscous`` replaces the stick case by a regularized law: tangential force −η u_t (η the
regularization coefficient, u_t the slip velocity over the step), capped at μ P (then the
sliding case above). It cannot hold a tangential force without a slip velocity Q / η: the tip
creeps at every η.

Other laws plug in as a :class:`ContactLaw` (one time step from the current state, with
:func:`incremental_system` for the rod's part of the step): ``bridson-harmon``
(:mod:`solvers.friction_bridson_harmon`) and ``projective-friction``
(:mod:`solvers.friction_projective`).

When numba is importable the per-step math (kinematics, incremental system, weighted Hessian
and the built-in cases' Newton iteration) runs in the compiled kernels of
:mod:`solvers._friction_kernels`, equal to the numpy code here to round-off (about 20 times
faster on n = 10..40 elements; ``bridson-harmon``'s own Newton iterations in
:mod:`solvers._bridson_kernels`, on the same switch); otherwise, or with ``PHYSVAL_NUMBA=0``,
in numpy.

Loading: the clamp goes through the sample's measured Δy in order, each step of duration
``duration / (2 · 0.33 / δ + 1)`` (δ the sample's median step; 60 s for a full 2 mm cycle of
a 0.2 m strip gives 0.90 s a step): a smoothstep ramp over the first half, then a hold. The
reported Q / P of a point is the ratio of the means of Q and P over the hold; the drift over
the hold is the tip's tangential displacement between the start and the end of the hold. Only
the tip touches the floor: a run in which another node goes below the floor by more than
1 % of L stops there (its remaining points are flagged not converged).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from physval_data.errors import ConvergenceError, UnknownSolverError
from physval_data.protocols.stick_slip import reduce as _protocol
from physval_data.protocols.stick_slip.branch import BUCKLING_ROOT
from physval_data.reference.newton import capped_newton_step
from physval_data.registry import Solver, SolverInfo, Variant
from solvers import _friction_kernels as _kernels
from solvers.kirchhoff_rod import mesh_nodes, solve_planar_cantilever
from solvers.planar_rod_energy import PlanarRodEnergy

__all__ = ["ContactLaw", "CoulombFrictionSolver", "RodOnFloor", "StickSlipRun",
           "ViscousFrictionSolver", "incremental_system", "newton_tolerance", "simulate_stick_slip"]

_NEWTON_TOL = 1e-10
_MAX_NEWTON = 30
_MAX_STEP = 0.3  # [rad]
_SLACK = 1e-9  # tolerance of the inequalities of the contact cases (dimensionless forces)
_PENETRATION_STOP = 0.01  # [L] interior node below the floor: the run stops


def _sinc_derivatives(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S(d) = sin d / d and its first two derivatives, stable at small d."""
    small = np.abs(d) < 0.1
    ds = np.where(small, 1.0, d)
    sin, cos = np.sin(ds), np.cos(ds)
    s0 = sin / ds
    s1 = (ds * cos - sin) / ds**2
    s2 = (-(ds**2) * sin - 2.0 * ds * cos + 2.0 * sin) / ds**3
    d2 = d * d
    t0 = 1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0)))
    t1 = -d / 3.0 * (1.0 - d2 / 10.0 * (1.0 - d2 / 28.0 * (1.0 - d2 / 54.0)))
    t2 = -1.0 / 3.0 + d2 / 10.0 - d2 * d2 / 168.0 + d2**3 / 6480.0
    return np.where(small, t0, s0), np.where(small, t1, s1), np.where(small, t2, s2)


@dataclass
class RodOnFloor:
    """Kinematics of the discrete rod relative to its clamp (dimensionless, L = 1).

    Parameters
    ----------
    energy : PlanarRodEnergy
        Bending and gravity energy (θ₀ = clamp angle below the horizontal).
    """

    energy: PlanarRodEnergy
    mass: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        h = self.energy.h
        self.mass = 0.5 * (h + np.concatenate((h[1:], [0.0])))  # nodes 1..n

    @property
    def n(self) -> int:
        """Number of elements (and of unknown angles)."""
        return self.energy.n

    def kinematics(self, theta: np.ndarray):
        """Node positions R (n+1, 2), Jacobian A (n+1, 2, n), element second derivatives.

        Returns ``R, A, second`` with ``second`` of shape (n, 2, 3): ∂²φᵢ/∂a², ∂²φᵢ/∂b²,
        ∂²φᵢ/∂a∂b of the chord φᵢ of element i between its end angles a, b.
        """
        if _kernels.enabled():
            return _kernels.rod_kinematics(self, theta)
        full = np.concatenate(([self.energy.theta0], theta))
        h = self.energy.h
        d = 0.5 * np.diff(full)
        m = 0.5 * (full[1:] + full[:-1])
        s0, s1, s2 = _sinc_derivatives(d)
        c = np.stack((np.cos(m), -np.sin(m)), axis=1)
        dc = np.stack((-np.sin(m), -np.cos(m)), axis=1)
        chord = h[:, None] * s0[:, None] * c
        phi_a = 0.5 * h[:, None] * (s0[:, None] * dc - s1[:, None] * c)
        phi_b = 0.5 * h[:, None] * (s0[:, None] * dc + s1[:, None] * c)
        f_mm = -s0[:, None] * c
        f_dd = s2[:, None] * c
        f_md = s1[:, None] * dc
        q = 0.25 * h[:, None]
        second = np.stack((q * (f_mm - 2 * f_md + f_dd), q * (f_mm + 2 * f_md + f_dd),
                           q * (f_mm - f_dd)), axis=2)
        n = self.n
        g = np.zeros((n, 2, n))
        idx = np.arange(n)
        g[idx, :, idx] = phi_b
        g[idx[1:], :, idx[1:] - 1] = phi_a[1:]
        R = np.concatenate((np.zeros((1, 2)), np.cumsum(chord, axis=0)))
        A = np.concatenate((np.zeros((1, 2, n)), np.cumsum(g, axis=0)))
        return R, A, second

    def weighted_hessian(self, weights: np.ndarray, second: np.ndarray) -> np.ndarray:
        """Σᵢ weightsᵢ · ∂²φᵢ as a dense (n, n) matrix; ``weights`` of shape (n, 2)."""
        if _kernels.enabled():
            return _kernels.rod_weighted_hessian(weights, second)
        w = np.einsum("ic,ick->ik", weights, second)
        n = self.n
        out = np.zeros((n, n))
        idx = np.arange(n)
        out[idx, idx] += w[:, 1]
        out[idx[1:] - 1, idx[1:] - 1] += w[1:, 0]
        out[idx[1:] - 1, idx[1:]] += w[1:, 2]
        out[idx[1:], idx[1:] - 1] += w[1:, 2]
        return out


@dataclass
class _Step:
    """Data of one backward-Euler step (dimensionless)."""

    dt: float
    clamp: np.ndarray  # clamp position at the end of the step (2,)
    predicted: np.ndarray  # r^k + h v^k of nodes 1..n (n, 2)
    curvature_prev: np.ndarray
    damping: float
    tip_prev: np.ndarray  # tip position at the start of the step (2,)


def incremental_system(rod: RodOnFloor, step: _Step, theta: np.ndarray, hessian: bool = True):
    """Gradient and Hessian of the step's incremental potential Φ (inertia, bending, gravity,
    Kelvin–Voigt damping; no contact) at ``theta``.

    Returns ``(grad, hess, tip, jt, second)``: ``tip`` (2,) the tip position at the end of the
    step, ``jt`` (2, n) its Jacobian, ``second`` the element second derivatives of
    :meth:`RodOnFloor.kinematics` (for the Hessian of a force acting on the tip); ``hess`` is
    None when ``hessian`` is False.
    """
    if _kernels.enabled():
        return _kernels.rod_system(rod, step, theta, hessian)
    e = rod.energy
    inv_h = 1.0 / e.h
    a = 1.0 / step.dt**2
    R, A, second = rod.kinematics(theta)
    r = R[1:] + step.clamp
    diff = (r - step.predicted) * (rod.mass * a)[:, None]
    grad = np.einsum("jc,jck->k", diff, A[1:]) + e.gradient(theta)
    hess = None
    if hessian:
        hess = (np.einsum("j,jck,jcl->kl", rod.mass * a, A[1:], A[1:])
                + rod.weighted_hessian(np.cumsum(diff[::-1], axis=0)[::-1], second)
                + e.hessian_dense(theta))
    kappa = np.diff(np.concatenate(([e.theta0], theta))) * inv_h
    if step.damping > 0:
        coeff = step.damping / step.dt
        dk = coeff * (kappa - step.curvature_prev)  # times ds, over ds for dκ/dθ
        g_damp = dk.copy()
        g_damp[:-1] -= dk[1:]
        grad += g_damp
        if hessian:
            diag = coeff * inv_h
            hd = np.diag(diag + np.concatenate((diag[1:], [0.0])))
            hd -= np.diag(diag[1:], 1) + np.diag(diag[1:], -1)
            hess += hd
    return grad, hess, R[-1] + step.clamp, A[-1], second


def newton_tolerance(step: _Step, force: np.ndarray, gamma: float) -> float:
    """Residual below which a step's Newton iteration has converged (dimensionless)."""
    scale = 1.0 + float(np.max(np.abs(force), initial=0.0)) + gamma
    return _NEWTON_TOL * scale * max(1.0, 1e-4 / step.dt**2)


def _solve_case(rod: RodOnFloor, step: _Step, theta: np.ndarray, case: str, sign: float,
                mu: float, eta: float, f_start: np.ndarray):
    """Newton on one contact case from the floor force ``f_start`` (2,) of the last step.

    Returns ``(theta, f, tip)``; raises ConvergenceError.
    """
    if _kernels.enabled():
        return _kernels.run_case(rod, step, theta, case, sign, mu, eta, f_start, _MAX_NEWTON,
                                 _MAX_STEP, _NEWTON_TOL)
    e = rod.energy
    n = rod.n
    theta = theta.copy()
    if case == "stick":
        fmap, rows = np.eye(2), (0, 1)
    elif case == "slide":
        fmap, rows = np.array([[-sign * mu], [1.0]]), (1,)
    elif case == "viscous":
        fmap, rows = np.array([[0.0], [1.0]]), (1,)
    else:
        fmap, rows = np.zeros((2, 0)), ()
    u = np.array(f_start if case == "stick" else [max(float(f_start[1]), 0.0)]
                 if fmap.shape[1] else [], dtype=float)
    for _ in range(_MAX_NEWTON):
        grad, hess, tip, jt, second = incremental_system(rod, step, theta)
        if case == "viscous":
            cv = eta / step.dt
            grad += cv * (tip[0] - step.tip_prev[0]) * jt[0]
            hess += cv * np.outer(jt[0], jt[0]) + cv * (tip[0] - step.tip_prev[0]) * \
                rod.weighted_hessian(np.tile([1.0, 0.0], (n, 1)), second)
        f = fmap @ u
        grad -= jt.T @ f
        hess -= rod.weighted_hessian(np.tile(f, (n, 1)), second)
        targets = {0: step.tip_prev[0], 1: 0.0}
        cons = np.array([tip[c] - targets[c] for c in rows])
        res = np.concatenate((grad, cons))
        jac = np.zeros((n + len(rows), n + len(u)))
        jac[:n, :n] = hess
        jac[:n, n:] = -(jt.T @ fmap)
        for k, c in enumerate(rows):
            jac[n + k, :n] = jt[c]
        if float(np.max(np.abs(res))) < newton_tolerance(step, f, e.gamma):
            return theta, f, tip
        delta = capped_newton_step(jac, res, n, _MAX_STEP, "friction rod")
        theta += delta[:n]
        u += delta[n:]
    raise ConvergenceError(f"friction rod: {case} step did not converge in {_MAX_NEWTON} "
                           "Newton iterations")


def _admissible(case: str, sign: float, f: np.ndarray, tip: np.ndarray, step: _Step,
                mu: float, eta: float) -> bool:
    q, p = -f[0], f[1]
    slip = tip[0] - step.tip_prev[0]
    if case == "free":
        return tip[1] >= -1e-12
    if p < -_SLACK:
        return False
    if case == "stick":
        return abs(q) <= mu * p + _SLACK
    if case == "viscous":
        return eta * abs(slip) / step.dt <= mu * p + _SLACK
    return sign * slip >= -1e-13


@dataclass(frozen=True)
class StickSlipRun:
    """One sample's loading path simulated (dimensionless: L, B / L², T = √(w L⁴ / B)).

    Attributes
    ----------
    time : numpy.ndarray
        Time of each step end. [T]
    tip_x, tip_z : numpy.ndarray
        Tip position: along the floor from its first-contact position, and height. [L]
    Q, P : numpy.ndarray
        Tangential and normal force of the rod on the floor at each step. [B / L²]
    case : numpy.ndarray of str
        Contact case of each step (free, stick, viscous, slide).
    Q_over_P, drift, slip : numpy.ndarray
        Per loading point: hold-mean Q over hold-mean P, tip drift over the hold, tip
        displacement from first contact at the end of the hold. [-], [L], [L]
    converged : numpy.ndarray of bool
        Per loading point.
    message : str
        Why the run stopped early ("" when it did not).
    clamp_height : float
        Clamp height above the floor at first contact. [L]
    """

    time: np.ndarray
    tip_x: np.ndarray
    tip_z: np.ndarray
    Q: np.ndarray
    P: np.ndarray
    case: np.ndarray
    Q_over_P: np.ndarray
    drift: np.ndarray
    slip: np.ndarray
    converged: np.ndarray
    message: str
    clamp_height: float


class ContactLaw:
    """A contact law other than the built-in ``coulomb`` / ``viscous`` case enumeration.

    Subclasses implement :meth:`solve_step`; :func:`simulate_stick_slip` calls it once per
    time step (and on halved steps when it raises ConvergenceError).
    """

    def solve_step(self, rod: RodOnFloor, step: _Step, state: dict, mu: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, bool]:
        """One time step from ``state`` (keys ``theta``, ``f``, ``case``, ``tip``).

        Returns ``(theta, f, tip, case, converged)``: the angles, the floor force on the tip
        (2,), the tip position at the end of the step, the contact case's name and whether the
        law's own iteration converged (an unconverged step flags its loading point).
        """
        raise NotImplementedError


def simulate_stick_slip(gamma: float, clamp_angle: float, mu: float, dy, *,
                        law: str | ContactLaw,
                        n_elements: int, step_time: float, dt: float, eta: float = 0.0,
                        damping: float = 0.05) -> StickSlipRun:
    """Time-step the rod through a loading path of clamp displacements.

    Parameters
    ----------
    gamma : float
        w g L³ / B. [-]
    clamp_angle : float
        Clamp direction below the horizontal. [rad]
    mu : float
        Friction coefficient. [-]
    dy : array_like
        Clamp displacements below first contact, in loading order. [L]
    law : {"coulomb", "viscous"} or ContactLaw
        Contact law (module docstring), or a :class:`ContactLaw` instance.
    n_elements : int
        Elements of the rod.
    step_time : float
        Duration of each loading step (ramp + hold). [T]
    dt : float
        Time step. [T]
    eta : float
        Regularization coefficient of ``viscous``. [B T / L³]
    damping : float
        Kelvin–Voigt internal damping time τ. [T]

    Returns
    -------
    StickSlipRun
    """
    custom = law if isinstance(law, ContactLaw) else None
    if custom is None and law not in ("coulomb", "viscous"):
        raise ValueError(f"unknown contact law {law!r}")
    dy = np.asarray(dy, dtype=float)
    n = int(n_elements)
    hanging = solve_planar_cantilever(1.0, 1.0, gamma / 9.80665, n, clamp_angle=-clamp_angle,
                                      mesh_grading=1.0, tol=1e-12)
    energy = PlanarRodEnergy(np.diff(mesh_nodes(n, 1.0)), float(gamma), float(clamp_angle),
                              np.zeros(n))
    rod = RodOnFloor(energy)
    theta = hanging.theta[1:].copy()
    R, _, _ = rod.kinematics(theta)
    height = -float(R[-1, 1])
    x_contact = float(R[-1, 0])
    clamp = np.array([0.0, height])
    positions = R[1:] + clamp
    velocities = np.zeros_like(positions)
    kappa = np.diff(np.concatenate(([energy.theta0], theta))) / energy.h
    tip_prev = R[-1] + clamp
    stick_case = "stick" if law == "coulomb" else "viscous"
    substeps = max(2, int(round(step_time / dt)))
    h = step_time / substeps
    series = {k: [] for k in ("time", "tip_x", "tip_z", "Q", "P", "case")}
    npts = len(dy)
    qp = np.full(npts, np.nan)
    drift = np.full(npts, np.nan)
    slip = np.full(npts, np.nan)
    converged = np.zeros(npts, dtype=bool)
    message = ""
    start = 0.0
    state = {"theta": theta, "positions": positions, "velocities": velocities,
             "kappa": kappa, "tip": tip_prev, "case": "free", "f": np.zeros(2), "time": 0.0}
    euler = BUCKLING_ROOT**2 * np.array([-np.cos(clamp_angle), np.sin(clamp_angle)])

    def one_step(clamp: np.ndarray, hh: float, last_resort: bool) -> tuple[np.ndarray, str]:
        """Advance ``state`` by one backward-Euler step (unchanged if it raises).

        ``last_resort`` adds the clamped-pinned Euler load along the clamp as a starting force
        of the stick case (it can land on another buckled branch, so it is tried only once
        halving the step did not help)."""
        step = _Step(hh, clamp, state["positions"] + hh * state["velocities"], state["kappa"],
                     damping, state["tip"])
        if custom is not None:
            th, f, tip, candidate, ok = custom.solve_step(rod, step, state, mu)
            accepted = finish(clamp, hh, th, f, tip, candidate)
            state["unconverged"] |= not ok
            return accepted
        order = [state["case"]] + [c for c in (stick_case, "slide+", "slide-", "free")
                                   if c != state["case"]]
        for candidate in order:
            base = candidate[:5] if candidate.startswith("slide") else candidate
            sg = 1.0 if candidate == "slide+" else -1.0 if candidate == "slide-" else 0.0
            guesses = [state["f"]] + ([euler] if base == "stick" and last_resort else [])
            for guess in guesses:
                try:
                    th, f, tip = _solve_case(rod, step, state["theta"], base, sg, mu, eta, guess)
                except ConvergenceError:
                    continue
                if _admissible(base, sg, f, tip, step, mu, eta):
                    break
            else:
                continue
            break
        else:
            raise ConvergenceError(
                f"friction rod: no contact case admissible at t = {state['time'] + hh:.4g} T")
        return finish(clamp, hh, th, f, tip, candidate)

    def finish(clamp: np.ndarray, hh: float, th: np.ndarray, f: np.ndarray, tip: np.ndarray,
               candidate: str) -> tuple[np.ndarray, str]:
        """Accept a step: check the floor, update ``state`` and the series."""
        R, _, _ = rod.kinematics(th)
        new_positions = R[1:] + clamp
        if float(np.min(new_positions[:-1, 1])) < -_PENETRATION_STOP:
            raise ConvergenceError("the strip touches the floor away from its tip (not modelled)")
        state.update(
            velocities=(new_positions - state["positions"]) / hh, positions=new_positions,
            theta=th, kappa=np.diff(np.concatenate(([energy.theta0], th))) / energy.h, tip=tip,
            case=candidate, f=f, time=state["time"] + hh)
        for key, value in (("time", state["time"]), ("tip_x", tip[0] - x_contact),
                           ("tip_z", tip[1]), ("Q", -f[0]), ("P", f[1]), ("case", candidate)):
            series[key].append(value)
        return f, candidate

    def advance(clamp_from: float, clamp_to: float, hh: float, depth: int = 0) -> list:
        """One step, split in halves (up to 5 times) when no contact case converges."""
        try:
            return [(one_step(np.array([0.0, clamp_to]), hh, depth >= 5)[0], hh)]
        except ConvergenceError as exc:
            if depth >= 5 or "touches the floor" in str(exc):
                raise
        middle = 0.5 * (clamp_from + clamp_to)
        return (advance(clamp_from, middle, 0.5 * hh, depth + 1)
                + advance(middle, clamp_to, 0.5 * hh, depth + 1))

    for k, goal in enumerate(dy):
        hold_q, hold_p, hold_w = [], [], []
        state["unconverged"] = False
        hold_start_x = None
        previous = height - start
        try:
            for j in range(1, substeps + 1):
                frac = min(1.0, 2.0 * j / substeps)
                ramp = frac * frac * (3.0 - 2.0 * frac)
                target = height - (start + (goal - start) * ramp)
                if 2 * j > substeps and hold_start_x is None:
                    hold_start_x = state["tip"][0]
                done = advance(previous, target, h)
                previous = target
                if 2 * j > substeps:
                    for f, hh in done:
                        hold_q.append(-f[0])
                        hold_p.append(f[1])
                        hold_w.append(hh)
        except ConvergenceError as exc:
            message = f"stopped at point {k} (dy/L = {goal:.4g}): {exc}"
            break
        tip_prev = state["tip"]
        mean_p = float(np.average(hold_p, weights=hold_w))
        qp[k] = float(np.average(hold_q, weights=hold_w)) / mean_p if mean_p > 1e-12 else np.nan
        drift[k] = tip_prev[0] - hold_start_x
        slip[k] = tip_prev[0] - x_contact
        converged[k] = not state["unconverged"]
        start = goal
    flagged = int(np.sum(~converged & np.isfinite(qp)))
    if flagged and not message:
        message = f"the contact iteration did not converge at {flagged} point(s)"
    arr = {key: np.asarray(value) for key, value in series.items()}
    return StickSlipRun(arr["time"], arr["tip_x"], arr["tip_z"], arr["Q"], arr["P"],
                        arr["case"].astype(str), qp, drift, slip, converged, message, height)


# --- physval solver registration -----------------------------------------------------------------


class _FrictionSolver(Solver):
    law = ""
    resolution = None  # time-step studies are variants; no Richardson estimate (module doc)
    positive: tuple[str, ...] = ("n_elements", "time_step", "duration")
    """Variant keys whose value must be > 0 (a one-line error names the variant otherwise)."""
    non_negative: tuple[str, ...] = ("damping",)

    def resolve_variant(self, given=None):
        """Complete a variant, refusing values outside their range with a one-line error."""
        variant = super().resolve_variant(given)
        for key in self.positive:
            if not variant[key] > 0:
                raise UnknownSolverError(f"variant {key}={variant[key]!r} of {self.name}: must be"
                                         " > 0")
        for key in self.non_negative:
            if not variant[key] >= 0:
                raise UnknownSolverError(f"variant {key}={variant[key]!r} of {self.name}: must be"
                                         " >= 0")
        return variant

    def _eta(self, variant, row) -> float:
        return 0.0

    def contact_law(self, variant: dict, length: float, bending: float,
                    t_unit: float) -> str | ContactLaw:
        """The contact law of :func:`simulate_stick_slip` for one sample (its units: L [m],
        B [N m²], T [s]); the built-in laws are named by ``law``."""
        return self.law

    def run(self, protocol: str, inputs: pd.DataFrame, **variant):
        variant = self.resolve_variant(variant)
        runs = {}
        for sample, rows in inputs.groupby("sample_id", sort=False):
            first = rows.iloc[0]
            length = float(first["length"])
            bending = float(first["bending_rigidity"])
            weight = float(first["mass_per_length"])
            gravity = float(first["gravity"])
            gamma = weight * gravity * length**3 / bending
            t_unit = float(np.sqrt(weight * length**4 / bending))
            dy = rows["clamp_displacement"].to_numpy(dtype=float) / length
            step_time = _protocol.step_duration(dy, float(variant["duration"])) / t_unit
            eta = self._eta(variant, first) * length**3 / (bending * t_unit)
            runs[sample] = simulate_stick_slip(
                gamma, float(first["clamp_angle"]), float(first["friction_coefficient"]), dy,
                law=self.contact_law(variant, length, bending, t_unit),
                n_elements=int(variant["n_elements"]), step_time=step_time,
                dt=float(variant["time_step"]) / t_unit, eta=eta,
                damping=float(variant["damping"]) / t_unit)
            runs[sample] = (runs[sample], t_unit, bending / length**2)
        return _protocol.simulated_dataset(inputs, runs, self.name, variant)


_COMMON = {
    "n_elements": Variant(20, values=(10, 40), description="elements of the rod"),
    "time_step": Variant(0.02, values=(0.04, 0.01),
                         description="time step of backward Euler [s]"),
    "duration": Variant(60.0, description="simulated time of a full 0.33 L down-and-up cycle"
                                          " [s] (seed, Fig. 16)"),
    "damping": Variant(0.01, description="Kelvin-Voigt internal damping time of bending [s]"),
}


class CoulombFrictionSolver(_FrictionSolver):
    """``coulomb``: dynamic reduced-coordinate rod, exact Signorini–Coulomb tip contact."""

    name = "coulomb"
    law = "coulomb"
    protocols = ("stick_slip",)
    variants = dict(_COMMON)
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="reduced-coordinate rod + exact per-step Coulomb contact "
                                "(case enumeration, as So-Bogus solves it exactly in 2D)",
                      seed_codes=(("So-Bogus (+ Super-Helix 2D)", {}),))


class ViscousFrictionSolver(_FrictionSolver):
    """``viscous``: the same rod with regularized friction −η u_t capped at μ P."""

    name = "viscous"
    law = "viscous"
    protocols = ("stick_slip",)
    variants = dict(_COMMON, regularization=Variant(
        10.0, values=(1.0, 100.0),
        description="viscous friction coefficient eta, tangential force -eta u_t [N s/m]"))
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="reduced-coordinate rod + regularized (viscous) friction",
                      seed_codes=(("Viscous Friction (+ Super-Helix 2D)", {}),))

    def _eta(self, variant, row) -> float:
        return float(variant["regularization"])
