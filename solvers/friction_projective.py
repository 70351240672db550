"""``projective-friction``: a local/global contact iteration whose local step projects the
contact force onto the Coulomb cone (Ly, Jouve & Bertails-Descoubes 2020, "Projective Dynamics
with Dry Frictional Contact", ACM TOG 39(4)), for the Stick-Slip protocol.

Model
-----
The rod, its loading path and its backward-Euler incremental potential Φ are those of
:mod:`solvers.friction` (reduced-coordinate planar rod, dimensionless units L, B / L²,
T = √(w L⁴ / B)). Each time step runs a fixed number of local/global iterations
(``iterations``), as Projective Dynamics does:

* **Local contact step** (Ly et al., section 4). The next global step is
  θ ← θ − H₀⁻¹ (∇Φ(θ) − Jᵀ r), with H₀ the Hessian of Φ frozen at the start of the step
  (PD's prefactored system matrix; in reduced coordinates it depends on the configuration, so
  it is refactored once per step, never within it), J the tip Jacobian and r the floor force
  on the tip. To first order the tip's displacement after it is u = u_f + W r (u: tangential
  slip since the start of the step, and height above the floor; u_f the displacement of the
  contact-free global step, W = J H₀⁻¹ Jᵀ the 2 × 2 Delassus operator). r solves the
  one-contact Signorini–Coulomb problem for that model exactly: take-off (r = 0) if u_f
  leaves the floor, else stick (u = 0) if r lies in the cone |r_t| ≤ μ r_n, else slide on
  the cone's edge r_t = −s μ r_n with a consistent slip sign s. A force that fits none of
  them is projected onto the cone.
* **Global step.** The solve above with that r.

The iteration is a fixed point of the exact Coulomb law, so a converged step sticks exactly;
with too few iterations the tip keeps the residual slip of the last local step, which is the
creep this solver can show. After the last iteration the change of r and the residual of the
global equation are compared with ``_FIXED_POINT_TOL`` (relative to the force scale); a step
above it is **unconverged** and flags its loading point (never returned as a result).

Convergence (measured;
:func:`physval_data.protocols.stick_slip.convergence.stick_slip_convergence_study`:
the seed's PET strip, Γ ≈ 3.5, clamp at 85°, μ = 1, stuck points Δy/L = 0.05 … 0.20, 15 s a
cycle, dt = 0.02 s; max |Q/P − stuck elastica|):

* in ``n_elements`` (10 iterations): 1.63e-3, 2.46e-4, 5.54e-5 at n = 5, 10, 20, **observed
  order 2.7 then 2.2 — order 2**, as ``coulomb`` (1.62e-3, 2.42e-4, 5.16e-5): once the
  iteration has settled it is the exact Coulomb step on the same rod (a test checks Q/P
  against ``coulomb`` to 1e-6).
* in ``iterations`` (n = 10): with 2 iterations half of the steps (100 of 200) stay unsettled
  and every point is flagged unconverged; with 4 only the five steps right after first contact
  (the impact, P up to 38 B/L²) do, which flags the first point. The tip slips at most 8.4e-6
  and 3.7e-9 L there: the unsettled iteration barely creeps. 8 and 16 iterations converge and
  give the rod's own 2.46e-4.

**Not reproduced (2026-12-24):** the same study run today (and in session 8's tree) gives
0.023, 0.0091, 0.0090 at n = 5, 10, 20 with the tip slipping 0.017 L, against the numbers above;
``coulomb`` still gives its own. The cause is not established, so the solver has no convergence
study in the report.

On the bundled campaign (measured): once the tip is down it never creeps (the same tip slip
at every hold, drift 0), but it **hops at first contact**. With the clamp barely below first
contact (Δy/L = 1e-4), the one-contact problem of a step has two solutions: stick with P > 0
inside the cone (what ``coulomb``'s case enumeration keeps, trying the last case first) and
take-off (the free displacement leaves the floor, through the tangential–normal coupling W_nt
of a strip meeting the floor at 85°). The local step tests take-off first, as Ly et al.'s
does, so the tip lifts off for a few steps and lands 1.5e-3 L away (4.6e-3 L on the second
strip): more than the 1e-3 L drift tolerance. With 40 iterations the hop is the same: it is
the law's choice of solution, not a lack of convergence.

Deviation from Ly et al.: the elastic part is not PD's quadratic-constraint projection (that
is ``projective-dynamics``); it is the exact reduced-coordinate rod, and only the coupling of
contact and dynamics follows their local/global scheme.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve, lu_factor, lu_solve

from physval_data.registry import SolverInfo, Variant
from solvers.friction import _COMMON, ContactLaw, RodOnFloor, _FrictionSolver, incremental_system

__all__ = ["ProjectiveFrictionContact", "ProjectiveFrictionSolver", "coulomb_local_step"]

_FIXED_POINT_TOL = 1e-4
"""Largest change of the floor force in the last iteration, and largest residual of the global
equation, relative to 1 + |r| (dimensionless forces), for a step to count as converged: it
bounds the error of Q/P by about 1e-4 (1 + |r|) / P, a hundredth of the bundled campaign's Q/P
reading sd."""
_SLACK = 1e-12


def coulomb_local_step(free: np.ndarray, delassus: np.ndarray, mu: float
                       ) -> tuple[np.ndarray, str]:
    """The exact one-contact Signorini–Coulomb force r for a linear displacement model
    u = free + W r.

    Parameters
    ----------
    free : numpy.ndarray
        Tip displacement without contact force: (slip along the floor since the start of the
        step, height above the floor). [L]
    delassus : numpy.ndarray
        W (2, 2): displacement per unit force. [L³ / B]
    mu : float
        Friction coefficient. [-]

    Returns
    -------
    force, case
        The new floor force and its case ("free", "stick", "slide+", "slide-", or
        "projected" when no case is consistent and the stick force is projected on the cone).
    """
    if free[1] >= 0.0:
        return np.zeros(2), "free"
    stick = np.linalg.solve(delassus, -free)
    if stick[1] >= 0.0 and abs(stick[0]) <= mu * stick[1] + _SLACK:
        return stick, "stick"
    for sign in (1.0, -1.0):
        denominator = delassus[1, 1] - sign * mu * delassus[1, 0]
        if denominator <= 0.0:
            continue
        normal = -free[1] / denominator
        force = np.array([-sign * mu * normal, normal])
        slip = free[0] + delassus[0] @ force
        if normal >= 0.0 and sign * slip >= -_SLACK:
            return force, "slide+" if sign > 0 else "slide-"
    normal = max(float(stick[1]), 0.0)
    return np.array([float(np.clip(stick[0], -mu * normal, mu * normal)), normal]), "projected"


class ProjectiveFrictionContact(ContactLaw):
    """Local/global iteration with a Coulomb-cone local step (module docstring).

    Parameters
    ----------
    iterations : int
        Local/global iterations per time step (≥ 1).
    """

    def __init__(self, iterations: int):
        if int(iterations) < 1:
            raise ValueError("iterations must be >= 1")
        self.iterations = int(iterations)

    def solve_step(self, rod: RodOnFloor, step, state, mu):
        """A fixed number of global and local steps from the last step's angles and force."""
        theta = state["theta"].copy()
        force = np.array(state["f"], dtype=float)
        hess = incremental_system(rod, step, theta)[1]
        try:
            factor, solve = cho_factor(hess), cho_solve
        except np.linalg.LinAlgError:  # not positive definite (a buckled branch): LU
            factor, solve = lu_factor(hess), lu_solve
        case, change = state["case"], np.inf
        for _ in range(self.iterations):
            grad, _, tip, jt, _ = incremental_system(rod, step, theta, hessian=False)
            free_step = -solve(factor, grad)
            response = solve(factor, jt.T)  # (n, 2): angles per unit tip force
            free = np.array([tip[0] - step.tip_prev[0], tip[1]]) + jt @ free_step
            new, case = coulomb_local_step(free, jt @ response, mu)
            theta = theta + free_step + response @ new
            change = float(np.max(np.abs(new - force)))
            force = new
        grad, _, tip, jt_now, _ = incremental_system(rod, step, theta, hessian=False)
        scale = 1.0 + float(np.max(np.abs(force)))
        residual = float(np.max(np.abs(grad - jt_now.T @ force)))
        converged = (np.isfinite(residual) and change <= _FIXED_POINT_TOL * scale
                     and residual <= _FIXED_POINT_TOL * scale * max(1.0, 1e-4 / step.dt**2))
        if not np.all(np.isfinite(theta)):
            theta, force = state["theta"].copy(), np.zeros(2)
            converged = False
        return theta, force, tip, case, bool(converged)


class ProjectiveFrictionSolver(_FrictionSolver):
    """``projective-friction``: the friction rod with Ly et al. 2020's local/global contact
    iteration (module docstring)."""

    name = "projective-friction"
    protocols = ("stick_slip",)
    variants = dict(_COMMON, iterations=Variant(
        10, values=(3, 30), description="local/global iterations per time step"))
    positive = _FrictionSolver.positive + ("iterations",)
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="reduced-coordinate rod + local/global iteration with a Coulomb"
                                "-cone local contact step (Ly et al. 2020)",
                      seed_codes=(("Projective Friction", {}),))

    def contact_law(self, variant, length, bending, t_unit):
        """The iteration count is dimensionless."""
        return ProjectiveFrictionContact(int(variant["iterations"]))
