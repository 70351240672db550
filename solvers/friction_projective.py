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

* **Default (take-off) does not converge in** ``n_elements``: 0.023, 0.0091, 0.0090, 0.035 at
  n = 5, 10, 20, 40 (observed order 1.3, 0.0, −2.0; the report's study runs n = 5, 10, 20).
  The tip hops at first contact (below) and lands 0.017, 0.0071, 0.0072, 0.028 L from where
  it touched, then sticks there: the Q/P is that of another contact point, and the landing
  point does not settle as the rod is refined.
* ``contact_choice="persistent"``: 1.62e-3, 2.42e-4, 5.16e-5, 1.24e-5 at n = 5, 10, 20, 40,
  **observed order 2.7, 2.2, 2.1 — order 2**, ``coulomb``'s numbers to 1.1e-9 (the tip moves
  less than 1e-14 L): once the iteration has settled it is the exact Coulomb step on the same
  rod.
* in ``iterations`` (n = 10): with 2 or 4 iterations steps stay unsettled and points are
  flagged unconverged (either choice); 8 and 16 converge and give 0.0091 (take-off: the hop)
  or 2.42e-4 (persistent: the rod's own error).

An earlier version of this docstring gave 1.63e-3, 2.46e-4, 5.54e-5 for the default; no commit
since the one that wrote them reproduces them with the take-off choice (checked on that commit,
db2cbbf: 0.023, 0.0091). They are close to the persistent choice's numbers; their setting is
not known.

On the bundled campaign (measured): once the tip is down it never creeps (the same tip slip
at every hold, drift 0), but it **hops at first contact**. With the clamp barely below first
contact (Δy/L = 1e-4), the one-contact problem of a step has two solutions: stick with P > 0
inside the cone (what ``coulomb``'s case enumeration keeps, trying the last case first) and
take-off (the free displacement leaves the floor, through the tangential–normal coupling W_nt
of a strip meeting the floor at 85°). The local step tests take-off first, as Ly et al.'s
does, so the tip lifts off for a few steps and lands 1.5e-3 L away (4.6e-3 L on the second
strip): more than the 1e-3 L drift tolerance. With 40 iterations the hop is the same: it is
the law's choice of solution, not a lack of convergence. ``contact_choice="persistent"``
tests stick first while the tip is stuck, and the hop is gone.

Why the local step solves the coupled 2 × 2 problem: Ly et al.'s local step predicts each
contact force with the diagonal part of the global matrix (contacts on nodes), whose block has
no tangential–normal coupling, so take-off and stick cannot both hold there. In reduced
coordinates the tip is no node, and W is nearly rank one (the tip of an inextensible strip
moves freely only across it): |W_nt| / √(W_tt W_nn) reaches 0.9998 on the study (median 0.29).
A local step with the diagonal of W was tried (measured on the study at n = 10): the
iteration diverges (the force change reaches 100 times the force scale) and every point is
flagged unconverged.

Deviation from Ly et al.: the elastic part is not PD's quadratic-constraint projection (that
is ``projective-dynamics``); it is the exact reduced-coordinate rod, and only the coupling of
contact and dynamics follows their local/global scheme.

Kernel: a step runs whole in :mod:`solvers._projective_kernels` (numba; numpy here if off): the 7
report variants 13.3 s CPU, was 166 s (measured, ``benchmarks/bench_projective_kernels.py``).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve, lu_factor, lu_solve

from physval_data.registry import SolverInfo, Variant
from solvers import _friction_kernels, _projective_kernels
from solvers.friction import _COMMON, ContactLaw, RodOnFloor, _FrictionSolver, incremental_system

__all__ = ["ProjectiveFrictionContact", "ProjectiveFrictionSolver", "coulomb_local_step"]

_FIXED_POINT_TOL = 1e-4
"""Largest change of the floor force in the last iteration, and largest residual of the global
equation, relative to 1 + |r| (dimensionless forces), for a step to count as converged: it
bounds the error of Q/P by about 1e-4 (1 + |r|) / P, a hundredth of the bundled campaign's Q/P
reading sd."""
_SLACK = 1e-12
CONTACT_CHOICES = ("take-off", "persistent")


def coulomb_local_step(free: np.ndarray, delassus: np.ndarray, mu: float, *,
                       stick_first: bool = False) -> tuple[np.ndarray, str]:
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
    stick_first : bool
        Test stick before take-off. When W couples the tangential and normal directions
        both can be consistent (stick with r_n ≥ 0 while the free displacement leaves the
        floor); by default take-off wins, as in Ly et al.'s local step.

    Returns
    -------
    force, case
        The new floor force and its case ("free", "stick", "slide+", "slide-", or
        "projected" when no case is consistent and the stick force is projected on the cone).
    """
    stick = np.linalg.solve(delassus, -free)
    sticks = stick[1] >= 0.0 and abs(stick[0]) <= mu * stick[1] + _SLACK
    if stick_first and sticks:
        return stick, "stick"
    if free[1] >= 0.0:
        return np.zeros(2), "free"
    if sticks:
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
    contact_choice : {"take-off", "persistent"}
        Which consistent solution of the local step wins when two do (module docstring):
        take-off (Ly et al.) or, while the tip is stuck, staying stuck.
    """

    def __init__(self, iterations: int, contact_choice: str = "take-off"):
        if int(iterations) < 1:
            raise ValueError("iterations must be >= 1")
        if contact_choice not in CONTACT_CHOICES:
            raise ValueError(f"contact_choice must be one of {CONTACT_CHOICES}")
        self.iterations = int(iterations)
        self.persistent = contact_choice == "persistent"

    def solve_step(self, rod: RodOnFloor, step, state, mu):
        """A fixed number of global and local steps from the last step's angles and force."""
        if _friction_kernels.enabled():
            result = _projective_kernels.run_projective_step(
                rod, step, state, mu, self.iterations, self.persistent, _FIXED_POINT_TOL)
            if result is not None:  # None: the numpy path below raises on this step
                return result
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
            new, case = coulomb_local_step(free, jt @ response, mu,
                                           stick_first=self.persistent and case == "stick")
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
    convergence_key = "n_elements"
    convergence_resolutions = (5, 10, 20)
    variants = dict(_COMMON, iterations=Variant(
        10, values=(3, 30), description="local/global iterations per time step"),
        contact_choice=Variant("take-off", choices=CONTACT_CHOICES,
                               description="solution kept when the local step has two: take-"
                                           "off (Ly et al.) or, while stuck, stick"))
    positive = _FrictionSolver.positive + ("iterations",)
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="reduced-coordinate rod + local/global iteration with a Coulomb"
                                "-cone local contact step (Ly et al. 2020)",
                      seed_codes=(("Projective Friction", {}),))

    def contact_law(self, variant, length, bending, t_unit):
        """The iteration count is dimensionless."""
        return ProjectiveFrictionContact(int(variant["iterations"]),
                                         str(variant["contact_choice"]))
