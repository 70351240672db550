"""Compiled (numba) kernels of ``bridson-harmon`` (:mod:`solvers.friction_bridson_harmon`).

Each of its time steps is one or two penalty steps (backward Euler with the penalty spring on
or off) and one or two mass-weighted projections (the friction impulse); each is a Newton
iteration of a small dense system (n = 10..40 angles), whose numpy path spends most of its time
in the overhead of numpy calls. The kernels run the whole iteration compiled, with the same
formulas (the sums reordered, so results agree to round-off, not bit for bit):

* :func:`penalty_step` — :meth:`solvers.friction_bridson_harmon.BridsonHarmonContact.penalty_step`;
* :func:`mass_projection` — :func:`solvers.friction_bridson_harmon.mass_projection`.

They build on :mod:`solvers._friction_kernels` (:func:`~solvers._friction_kernels.system`,
:func:`~solvers._friction_kernels.inertia`, ...) and share its switch: with numba unimportable,
``PHYSVAL_NUMBA=0`` or :func:`solvers._friction_kernels.set_enabled` (False) the solver runs
its numpy path. Compiled on first use and cached (``cache=True``).
"""

from __future__ import annotations

import numpy as np

from physval_data._numba import njit
from physval_data.errors import ConvergenceError
from solvers._friction_kernels import (
    CONVERGED,
    NON_FINITE,
    NOT_CONVERGED,
    SINGULAR,
    _add_uniform,
    _capped_update,
    _converged,
    chain,
    inertia,
    rod_arrays,
    step_arrays,
    system,
    tip_jacobian,
)

__all__ = ["mass_projection", "penalty_step", "run_mass_projection", "run_penalty_step"]


@njit(cache=True)
def penalty_step(theta_start: np.ndarray, theta0: float, h: np.ndarray, mass: np.ndarray,
                 gauss_t: np.ndarray, load: np.ndarray, kbar: np.ndarray, gamma: float,
                 dt: float, clamp: np.ndarray, predicted: np.ndarray,
                 curvature_prev: np.ndarray, damping: float, stiffness: float,
                 max_newton: int, max_step: float, newton_tol: float
                 ) -> tuple[np.ndarray, float, np.ndarray, int]:
    """Backward Euler with no friction and the tip's penalty spring k̂ min(z_tip, 0)² / 2
    (``stiffness`` k̂ [B / L³]; 0: the spring off), Newton from ``theta_start``.

    The rod and step arguments are those of :func:`solvers._friction_kernels.system`;
    ``gamma`` [-] scales the tolerance as :func:`solvers.friction.newton_tolerance` does.

    Returns
    -------
    theta, normal, tip, status
        Angles [rad], P = −k̂ z_tip [B / L²], tip position (2,) [L] and a status code of
        :mod:`solvers._friction_kernels` (CONVERGED, NOT_CONVERGED, NON_FINITE, SINGULAR).
    """
    n = theta_start.shape[0]
    theta = theta_start.copy()
    none = np.zeros(0)
    dt_scale = max(1.0, 1e-4 / dt**2)
    for _ in range(max_newton):
        grad, hess, tip, jt, second = system(theta, theta0, h, mass, gauss_t, load, kbar, dt,
                                             clamp, predicted, curvature_prev, damping, True)
        force = stiffness * tip[1]
        if stiffness != 0.0:
            for k in range(n):
                grad[k] += force * jt[1, k]
                for j in range(n):
                    hess[k, j] += stiffness * jt[1, k] * jt[1, j]
            _add_uniform(hess, 0.0, 1.0, second, force)
        if _converged(grad, newton_tol * (1.0 + abs(force) + gamma) * dt_scale):
            return theta, -force, tip, CONVERGED
        status = _capped_update(hess, grad, theta, none, max_step)
        if status != CONVERGED:
            return theta, -force, tip, status
    return theta, 0.0, np.zeros(2), NOT_CONVERGED


@njit(cache=True)
def mass_projection(theta_start: np.ndarray, theta0: float, h: np.ndarray, mass: np.ndarray,
                    dt: float, clamp: np.ndarray, target: np.ndarray, hold_x: bool,
                    tip_x: float, tip_z: float, force_x: float, max_newton: int,
                    max_step: float, newton_tol: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Mass-weighted projection ``min Σ mⱼ |rⱼ(θ) − targetⱼ|² / (2 h²) − f_x x_tip`` with the
    tip height held at ``tip_z`` [L], and x_tip held at ``tip_x`` [L] when ``hold_x`` (else
    ``force_x`` [B / L²] is the given tangential force), Newton from ``theta_start``.

    Arguments as :func:`solvers.friction_bridson_harmon.mass_projection` (``target`` the node
    positions 1..n, shape (n, 2) [L]) and :func:`solvers._friction_kernels.system`.

    Returns
    -------
    theta, force, tip, status
        Angles [rad], the force on the tip (2,) [B / L²] (tangential: the multiplier of x_tip
        or ``force_x``; normal: the multiplier of the height), tip position (2,) [L] and a
        status code of :mod:`solvers._friction_kernels`.
    """
    n = theta_start.shape[0]
    theta = theta_start.copy()
    nu = 2 if hold_x else 1
    multiplier = np.zeros(nu)
    f = np.zeros(2)
    size = n + nu
    res = np.empty(size)
    jac = np.zeros((size, size))
    dt_scale = max(1.0, 1e-4 / dt**2)
    for _ in range(max_newton):
        R, phi_a, phi_b, second = chain(theta0, theta, h)
        grad, hess = inertia(R, phi_a, phi_b, second, mass, 1.0 / dt**2, clamp, target, True)
        tip, jt = tip_jacobian(R, phi_a, phi_b, clamp)
        f[0] = multiplier[0] if hold_x else force_x
        f[1] = multiplier[nu - 1]
        _add_uniform(hess, f[0], f[1], second, -1.0)
        for k in range(n):
            res[k] = grad[k] - (jt[0, k] * f[0] + jt[1, k] * f[1])
            for j in range(n):
                jac[k, j] = hess[k, j]
        for j in range(nu):
            c = 1 if j == nu - 1 else 0
            res[n + j] = tip[c] - (tip_z if c == 1 else tip_x)
            for k in range(n):
                jac[k, n + j] = -jt[c, k]
                jac[n + j, k] = jt[c, k]
        if _converged(res, newton_tol * (1.0 + max(abs(f[0]), abs(f[1]))) * dt_scale):
            return theta, f.copy(), tip, CONVERGED
        status = _capped_update(jac, res, theta, multiplier, max_step)
        if status != CONVERGED:
            return theta, f.copy(), tip, status
    return theta, f.copy(), np.zeros(2), NOT_CONVERGED


def _raise_on(status: int, label: str, max_newton: int) -> None:
    """The numpy path's ConvergenceError for a failed kernel iteration (``label``: what was
    solved)."""
    if status == SINGULAR:
        raise ConvergenceError(f"{label}: singular Newton system (a zero pivot)")
    if status == NON_FINITE:
        raise ConvergenceError(f"{label}: non-finite Newton step")
    if status == NOT_CONVERGED:
        raise ConvergenceError(f"bridson-harmon: {label} did not converge in {max_newton}"
                               " Newton iterations")


def run_penalty_step(rod, step, theta: np.ndarray, stiffness: float, max_newton: int,
                     max_step: float, newton_tol: float) -> tuple[np.ndarray, float, np.ndarray]:
    """:func:`penalty_step` on a :class:`solvers.friction.RodOnFloor` and a
    :class:`solvers.friction._Step`, raising ConvergenceError as the numpy path does.

    Returns ``(theta, P, tip)``: angles [rad], normal force [B / L²], tip position [L].
    """
    theta0, h, mass, t, load, kbar = rod_arrays(rod)
    th, normal, tip, status = penalty_step(
        np.ascontiguousarray(theta, dtype=float), theta0, h, mass, t, load, kbar,
        float(rod.energy.gamma), *step_arrays(step)[:5], float(stiffness), int(max_newton),
        float(max_step), float(newton_tol))
    _raise_on(status, "penalty step", max_newton)
    return th, float(normal), tip


def run_mass_projection(rod, step, theta: np.ndarray, target: np.ndarray, tip_x: float | None,
                        tip_z: float, force_x: float, max_newton: int, max_step: float,
                        newton_tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`mass_projection` on a rod and a step (``tip_x`` None: x_tip free), raising
    ConvergenceError as the numpy path does.

    Returns ``(theta, force, tip)``: angles [rad], force on the tip [B / L²], tip [L].
    """
    e = rod.energy
    th, f, tip, status = mass_projection(
        np.ascontiguousarray(theta, dtype=float), float(e.theta0),
        np.ascontiguousarray(e.h, dtype=float), np.ascontiguousarray(rod.mass, dtype=float),
        float(step.dt), np.ascontiguousarray(step.clamp, dtype=float),
        np.ascontiguousarray(target, dtype=float), tip_x is not None,
        0.0 if tip_x is None else float(tip_x), float(tip_z), float(force_x), int(max_newton),
        float(max_step), float(newton_tol))
    _raise_on(status, "friction impulse", max_newton)
    return th, f, tip
