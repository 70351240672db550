"""``bridson-harmon``: penalty repulsion plus Coulomb friction impulses clamped at μ times the
normal impulse (Bridson, Fedkiw & Anderson 2002, "Robust treatment of collisions, contact and
friction for cloth animation", ACM TOG 21(3), section 7.1-7.2), for the Stick-Slip protocol.

Model
-----
The rod, its mass lumping, its loading path and its backward-Euler incremental potential Φ are
those of :mod:`solvers.friction` (reduced-coordinate planar rod, dimensionless units L,
B / L², T = √(w L⁴ / B)). Only the contact differs. Each time step is split as Bridson et al.
split theirs:

1. **Dynamics with repulsion.** The step minimises Φ(θ) + k̂ min(z_tip, 0)² / 2: a linear
   penalty spring pushes the tip out of the floor (normal force P = k̂ max(−z_tip, 0), k̂ =
   k L³ / B the ``penalty_stiffness`` k made dimensionless). There is no friction in this
   solve; the tip leaves it with a slip u_t over the step.
2. **Friction impulse.** The tangential impulse that would stop the tip is computed as the
   multiplier of a mass-weighted projection of the configuration onto x_tip = x_tip at the
   start of the step (``min Σ mⱼ |rⱼ(θ) − rⱼ*|² / (2 h²)``, r* the positions after step 1:
   the kinetic-energy metric, which in reduced coordinates spreads the impulse over the chain
   as an impulse on the tip node does in maximal ones). If that force is within μ P (the
   normal impulse h P over h) the tip is stopped; otherwise the impulse is clamped at μ h P,
   opposing the slip, and applied through the same metric (Bridson's
   ``v_t ← max(1 − μ Δv_n / |v_t|, 0) v_t``).

The clamp is exact, so a stuck tip is reset to where it was at the start of the step: no
creep by construction. The penalty lets the tip sink by P / k̂, which shifts the effective
clamp displacement and hence Q/P: an O(1/k̂) error that refining the rod does not remove.

The split has a cost the exact ``coulomb`` step does not: the dynamics step lets the tip
relax freely for a whole step before the impulse pulls it back through the kinetic metric
alone, so the tangential force it reports balances the elastic force at the relaxed
configuration, not at the held one. The error grows with ω h, ω the stiffest tip mode (∝ n²),
and Q/P chatters from step to step at the seed's 0.02 s; the default time step is therefore
0.005 s.

Convergence (measured;
:func:`physval_data.protocols.stick_slip.convergence.stick_slip_convergence_study`: the seed's
PET strip, Γ ≈ 3.5, clamp at 85°, μ = 1, stuck points Δy/L = 0.05 … 0.20, 15 s a cycle,
k = 1000 N/m; max |Q/P − stuck elastica|):

* in ``time_step`` (n = 10): at 0.02 s the chattering strip collapses onto the floor at
  Δy/L = 0.2 and the run stops (that point is flagged unconverged), 0.01 s gives
  0.189, 0.005 s 0.0306, 0.0025 s 0.00966: **observed order 2.6 then 1.7 in dt** (about 2; the
  penalty's O(P / k) ~ 1e-4 is not yet visible).
* in ``n_elements`` at 0.005 s: 6.4e-3, 3.06e-2, 2.88e-2 at n = 5, 10, 20 — **no convergence in
  n at a fixed dt** (order −2.3 then 0.1): the splitting error grows with n faster than the
  rod's own O(n⁻²) error shrinks, so dt has to shrink with n.
* in ``penalty_stiffness`` at 0.005 s (n = 10): 2.83e-2, 3.06e-2, 3.08e-2 at k = 100, 1000,
  10000 N/m — the penalty's own error is hidden under the splitting error.
* the tip never creeps: its largest slip in every study is below 1e-9 L.

Cost (measured, 2026-12-24, ``benchmarks/bench_default_sweeps.py``): when numba is importable
the penalty step and the friction-impulse projection run whole in the compiled kernels of
:mod:`solvers._bridson_kernels` (else, or with ``PHYSVAL_NUMBA=0``, in numpy: the reference,
equal to round-off; Q/P over the bundled campaign within 8e-12). The default sweep of the
bundled campaign takes 8 to 11 s of CPU (94 to 133 s with only the rod's kinematics and
incremental system compiled, 393 s in numpy), its seven one-at-a-time variants 65 s together
(n = 40: 20 s, dt = 2.5 ms: 14 s), within the 2-minute budget of a default report sweep: the
default report runs them all. First compile about 12 s of CPU once (cached in ``__pycache__``).
"""

from __future__ import annotations

import numpy as np

from physval_data.errors import ConvergenceError
from physval_data.reference.newton import capped_newton_step
from physval_data.registry import SolverInfo, Variant
from solvers import _bridson_kernels, _friction_kernels
from solvers.friction import (
    _COMMON,
    _NEWTON_TOL,
    ContactLaw,
    RodOnFloor,
    _FrictionSolver,
    _Step,
    incremental_system,
    newton_tolerance,
)

__all__ = ["BridsonHarmonContact", "BridsonHarmonSolver", "mass_projection"]

_MAX_NEWTON = 40
_MAX_STEP = 0.3  # [rad]


def mass_projection(rod: RodOnFloor, step: _Step, theta: np.ndarray, target: np.ndarray,
                    tip_x: float | None, tip_z: float, force_x: float = 0.0
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass-weighted projection of the rod: ``min Σ mⱼ |rⱼ(θ) − targetⱼ|² / (2 h²) − f_x x_tip``
    with the tip height held at ``tip_z`` (a friction impulse is tangential: it must not move
    the tip along the normal, which the reduced coordinates would otherwise do).

    Parameters
    ----------
    rod : RodOnFloor
        The rod.
    step : _Step
        The time step (its ``dt`` and ``clamp``).
    theta : numpy.ndarray
        Start angles (the configuration after the dynamics step). [rad]
    target : numpy.ndarray
        Node positions 1..n to stay close to, shape (n, 2). [L]
    tip_x : float or None
        If given, the constraint x_tip = tip_x, and the returned force is its multiplier. [L]
    tip_z : float
        Tip height held. [L]
    force_x : float
        When ``tip_x`` is None, the given tangential force on the tip (impulse / h). [B / L²]

    Returns
    -------
    theta, force, tip
        The projected angles, the force on the tip (tangential: the friction impulse over h;
        normal: the multiplier holding the tip height) and the tip position.
    """
    if _friction_kernels.enabled():
        return _bridson_kernels.run_mass_projection(rod, step, theta, target, tip_x, tip_z,
                                                    force_x, _MAX_NEWTON, _MAX_STEP,
                                                    _NEWTON_TOL)
    n = rod.n
    theta = theta.copy()
    weight = rod.mass / step.dt**2
    rows = (0, 1) if tip_x is not None else (1,)
    targets = {0: tip_x, 1: tip_z}
    multiplier = np.zeros(len(rows))
    for _ in range(_MAX_NEWTON):
        R, A, second = rod.kinematics(theta)
        diff = (R[1:] + step.clamp - target) * weight[:, None]
        tip = R[-1] + step.clamp
        f = np.zeros(2)
        f[list(rows)] = multiplier
        if tip_x is None:
            f[0] = force_x
        grad = np.einsum("jc,jck->k", diff, A[1:]) - A[-1].T @ f
        hess = (np.einsum("j,jck,jcl->kl", weight, A[1:], A[1:])
                + rod.weighted_hessian(np.cumsum(diff[::-1], axis=0)[::-1], second)
                - rod.weighted_hessian(np.tile(f, (n, 1)), second))
        res = np.concatenate((grad, [tip[c] - targets[c] for c in rows]))
        jac = np.zeros((n + len(rows), n + len(rows)))
        jac[:n, :n] = hess
        for k, c in enumerate(rows):
            jac[:n, n + k] = -A[-1][c]
            jac[n + k, :n] = A[-1][c]
        if float(np.max(np.abs(res))) < newton_tolerance(step, f, 0.0):
            return theta, f, tip
        delta = capped_newton_step(jac, res, n, _MAX_STEP, "friction impulse")
        theta += delta[:n]
        multiplier += delta[n:]
    raise ConvergenceError(f"bridson-harmon: friction impulse did not converge in {_MAX_NEWTON}"
                           " Newton iterations")


class BridsonHarmonContact(ContactLaw):
    """Penalty repulsion, then a Coulomb friction impulse clamped at μ times the normal one.

    Parameters
    ----------
    stiffness : float
        Dimensionless penalty stiffness k̂ = k L³ / B. [-]
    """

    def __init__(self, stiffness: float):
        if not stiffness > 0:
            raise ValueError("penalty stiffness must be > 0")
        self.stiffness = float(stiffness)

    def penalty_step(self, rod: RodOnFloor, step: _Step, theta: np.ndarray, pressed: bool
                     ) -> tuple[np.ndarray, float, np.ndarray]:
        """Backward Euler with no friction and the penalty spring on (``pressed``) or off.

        Returns ``(theta, P, tip)``; P = −k̂ z_tip when pressed (negative if the tip ended
        above the floor: the case is then inconsistent), 0 otherwise.
        """
        n = rod.n
        k = self.stiffness if pressed else 0.0
        if _friction_kernels.enabled():
            return _bridson_kernels.run_penalty_step(rod, step, theta, k, _MAX_NEWTON, _MAX_STEP,
                                                     _NEWTON_TOL)
        theta = theta.copy()
        for _ in range(_MAX_NEWTON):
            grad, hess, tip, jt, second = incremental_system(rod, step, theta)
            if pressed:
                grad = grad + k * tip[1] * jt[1]
                hess = (hess + k * np.outer(jt[1], jt[1])
                        + k * tip[1] * rod.weighted_hessian(np.tile([0.0, 1.0], (n, 1)),
                                                            second))
            if float(np.max(np.abs(grad))) < newton_tolerance(step, np.array([k * tip[1]]),
                                                              rod.energy.gamma):
                return theta, -k * float(tip[1]), tip
            theta += capped_newton_step(hess, grad, n, _MAX_STEP, "penalty step")
        raise ConvergenceError(f"bridson-harmon: penalty step did not converge in {_MAX_NEWTON}"
                               " Newton iterations")

    def repulsion(self, rod: RodOnFloor, step: _Step, state: dict
                  ) -> tuple[np.ndarray, float, np.ndarray]:
        """Step 1: the spring is on exactly when the tip ends below the floor (the two cases
        are tried, the last step's first)."""
        first = state["case"] != "free"
        for pressed in (first, not first):
            theta, normal, tip = self.penalty_step(rod, step, state["theta"], pressed)
            if (normal >= 0.0) if pressed else (tip[1] >= 0.0):
                return theta, normal, tip
        raise ConvergenceError("bridson-harmon: neither contact nor separation is consistent")

    def solve_step(self, rod, step, state, mu):
        """Step 1 (repulsion), then step 2 (clamped friction impulse); module docstring."""
        theta, normal, tip = self.repulsion(rod, step, state)
        if normal <= 0.0:
            return theta, np.zeros(2), tip, "free", True
        R, _, _ = rod.kinematics(theta)
        after = R[1:] + step.clamp
        stuck, impulse, stuck_tip = mass_projection(rod, step, theta, after, step.tip_prev[0],
                                                    float(tip[1]))
        fx = float(impulse[0])
        if abs(fx) <= mu * normal:
            return stuck, np.array([fx, normal]), stuck_tip, "stick", True
        slip = tip[0] - step.tip_prev[0]
        fx = -np.sign(slip) * mu * normal
        slid, _, slid_tip = mass_projection(rod, step, theta, after, None, float(tip[1]), fx)
        return slid, np.array([fx, normal]), slid_tip, "slide+" if slip > 0 else "slide-", True


class BridsonHarmonSolver(_FrictionSolver):
    """``bridson-harmon``: the friction rod with penalty repulsion and clamped friction
    impulses (Bridson et al. 2002); module docstring. In the default report with all its
    variants (65 s of CPU together on the bundled campaign; module docstring, Cost)."""

    name = "bridson-harmon"
    protocols = ("stick_slip",)
    variants = dict(_COMMON, time_step=Variant(
        0.005, values=(0.02, 0.0025),
        description="time step of backward Euler [s] (the split friction impulse needs a"
                    " smaller one than coulomb's 0.02 s: measured, module docstring)"),
        penalty_stiffness=Variant(
        1000.0, values=(100.0, 10000.0),
        description="stiffness k of the penalty repulsion spring of the tip [N/m]"))
    positive = _FrictionSolver.positive + ("penalty_stiffness",)
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="reduced-coordinate rod + penalty repulsion and Coulomb friction"
                                " impulses clamped at mu times the normal impulse"
                                " (Bridson et al. 2002)",
                      seed_codes=(("Bridson-Harmon (+ Arcsim)", {}),))
    convergence_key = "time_step"
    convergence_resolutions = (0.01, 0.005, 0.0025)
    """The report's stick-slip study in the time step at the default n = 20 (measured
    2026-12-24, 7.7 s of CPU): max |Q/P − stuck elastica| 0.193, 0.0288, 0.00285 at dt = 0.01,
    0.005, 0.0025 s, **observed order 2.7 then 3.3** (n = 10 in the module docstring: 2.6 then
    1.7); the tip's largest slip 2.4e-9 L: it holds."""

    def contact_law(self, variant, length, bending, t_unit):
        """Penalty stiffness k [N/m] → k L³ / B."""
        return BridsonHarmonContact(float(variant["penalty_stiffness"]) * length**3 / bending)
