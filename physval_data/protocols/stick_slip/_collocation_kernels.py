"""Compiled (numba) kernels of the stick-slip reference's collocated rod (:mod:`.branch`).

The collocation system of one contact state is small (degree + 1 nodal angles plus one or two
forces) and is solved ~10⁵ times per campaign diagnosis, so the numpy path of
:class:`~physval_data.protocols.stick_slip.branch.CollocatedRod` spends most of its time in the
overhead of ~20 numpy calls per system. These kernels compute the same quantities with the
same formulas in loops; the matrix-vector products go through ``np.dot`` (BLAS) as in numpy,
so the results agree with the numpy path to round-off (tested at 1e-12 on random states of
every contact state):

* :func:`system` — :meth:`CollocatedRod.system` (residual, Jacobian, tolerance);
* :func:`newton` — the Newton iteration of :meth:`CollocatedRod.solve` with
  :func:`~physval_data.reference.newton.capped_newton_step`'s cap on the angle step;
* :func:`tangent` — the condition check and solve of :meth:`CollocatedRod.tangent`;
* :func:`clearance` — :meth:`CollocatedRod.clearance` (the same sequential sum as ``cumsum``).

numba is optional (:mod:`physval_data._numba`); without it, or with ``PHYSVAL_NUMBA=0``,
:func:`enabled` is False and the rod keeps its numpy path. :func:`set_enabled` switches the
kernels at run time (tests compare both paths in one process).
"""

from __future__ import annotations

import numpy as np

from physval_data._numba import AVAILABLE, KernelSwitch, njit

__all__ = ["AVAILABLE", "CONVERGED", "NON_FINITE", "NOT_CONVERGED", "clearance", "enabled",
           "newton", "set_enabled", "system", "tangent"]

#: Status codes of :func:`newton`.
CONVERGED, NOT_CONVERGED, NON_FINITE = 0, 1, 2

_EPS = float(np.finfo(float).eps)
_switch = KernelSwitch()
enabled = _switch.enabled
set_enabled = _switch.set_enabled


@njit(cache=True)
def system(theta: np.ndarray, u: np.ndarray, force_map: np.ndarray, constrained: np.ndarray,
           target: np.ndarray, d2: np.ndarray, d1_last: np.ndarray, w: np.ndarray,
           load: np.ndarray, clamp_angle: float, gamma: float, d2_norm: float,
           newton_tol: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Residual, Jacobian and tolerance of one contact state's collocation system.

    Parameters
    ----------
    theta : numpy.ndarray
        Nodal angles, shape (n,). [rad]
    u : numpy.ndarray
        Force unknowns, shape (m,), m = 0, 1 or 2. [B/L²]
    force_map : numpy.ndarray
        Floor force ``f = force_map @ u``, shape (2, m). [-]
    constrained : numpy.ndarray
        Imposed tip coordinates (0 = X, 1 = Z), shape (k,). [-]
    target : numpy.ndarray
        Their values, shape (k,). [L]
    d2, d1_last, w, load : numpy.ndarray
        Second-derivative matrix, last row of the first-derivative matrix, quadrature weights
        and ``Γ (1 − s)`` of the collocation on [0, 1]. [-]
    clamp_angle, gamma, d2_norm, newton_tol : float
        θ_c [rad], Γ [-], row-sum norm of ``d2`` [-] and the Newton tolerance [-].

    Returns
    -------
    tuple
        Residual (n + k,), Jacobian (n + k, n + m), tolerance.
    """
    n = theta.shape[0]
    m = u.shape[0]
    k = constrained.shape[0]
    f0 = 0.0
    f1 = 0.0
    if m:
        f = np.dot(force_map, u)
        f0, f1 = f[0], f[1]
    sin, cos = np.sin(theta), np.cos(theta)
    full = np.empty(n + k)
    res = np.dot(d2, theta)
    jac = np.zeros((n + k, n + m))
    for i in range(n):
        full[i] = res[i] - f0 * sin[i] - f1 * cos[i] + load[i] * cos[i]
        for j in range(n):
            jac[i, j] = d2[i, j]
        jac[i, i] = jac[i, i] + (-f0 * cos[i] + f1 * sin[i] - load[i] * sin[i])
        for j in range(m):
            jac[i, n + j] = -(sin[i] * force_map[0, j] + cos[i] * force_map[1, j])
    full[0] = theta[0] - clamp_angle
    jac[0, :] = 0.0
    jac[0, 0] = 1.0
    full[n - 1] = np.dot(d1_last, theta)
    jac[n - 1, :] = 0.0
    jac[n - 1, :n] = d1_last
    tip_x = np.dot(w, cos)
    tip_z = -np.dot(w, sin)
    for row in range(k):
        if constrained[row] == 0:
            full[n + row] = tip_x - target[row]
            for j in range(n):
                jac[n + row, j] = -w[j] * sin[j]
        else:
            full[n + row] = tip_z - target[row]
            for j in range(n):
                jac[n + row, j] = -w[j] * cos[j]
    scale = 1.0 + (max(abs(f0), abs(f1)) if m else 0.0) + abs(gamma)
    biggest = 0.0
    for i in range(n):
        biggest = max(biggest, abs(theta[i]))
    floor = 64.0 * _EPS * d2_norm * (1.0 + biggest)
    return full, jac, newton_tol * scale + floor


@njit(cache=True)
def newton(theta: np.ndarray, u: np.ndarray, force_map: np.ndarray, constrained: np.ndarray,
           target: np.ndarray, d2: np.ndarray, d1_last: np.ndarray, w: np.ndarray,
           load: np.ndarray, clamp_angle: float, gamma: float, d2_norm: float,
           newton_tol: float, max_iter: int, max_step: float
           ) -> tuple[np.ndarray, np.ndarray, int]:
    """Newton on one contact state's collocation system, the angle step capped at
    ``max_step`` [rad] (arguments as :func:`system`; ``theta`` and ``u`` are not modified).

    Returns
    -------
    tuple
        (θ, u, status): :data:`CONVERGED`, :data:`NOT_CONVERGED` after ``max_iter``
        iterations, or :data:`NON_FINITE` (a non-finite angle step). A singular system raises
        numpy's ``LinAlgError`` (the caller reports it).
    """
    n = theta.shape[0]
    theta = theta.copy()
    u = u.copy()
    for _ in range(max_iter):
        full, jac, tol = system(theta, u, force_map, constrained, target, d2, d1_last, w,
                                load, clamp_angle, gamma, d2_norm, newton_tol)
        worst = 0.0
        for value in full:
            worst = max(worst, abs(value))
        if worst < tol:  # a NaN residual fails this, as in numpy
            return theta, u, CONVERGED
        step = np.linalg.solve(jac, -full)
        biggest = 0.0
        for i in range(n):
            if not np.isfinite(step[i]):
                return theta, u, NON_FINITE
            biggest = max(biggest, abs(step[i]))
        if biggest > max_step:
            step = step * (max_step / biggest)
        for i in range(n):
            theta[i] += step[i]
        for j in range(u.shape[0]):
            u[j] += step[n + j]
    return theta, u, NOT_CONVERGED


@njit(cache=True)
def tangent(theta: np.ndarray, u: np.ndarray, force_map: np.ndarray, constrained: np.ndarray,
            d2: np.ndarray, d1_last: np.ndarray, w: np.ndarray, load: np.ndarray,
            clamp_angle: float, gamma: float, d2_norm: float, newton_tol: float,
            singular_condition: float) -> tuple[np.ndarray, bool]:
    """Branch tangent ``J t = e_Z`` at an equilibrium (arguments as :func:`system`).

    Returns
    -------
    tuple
        (t, defined): ``defined`` is False when the Jacobian's condition number exceeds
        ``singular_condition`` or the solve is not finite. numpy's ``LinAlgError`` (a failed
        SVD or a singular solve) propagates.
    """
    n = theta.shape[0]
    k = constrained.shape[0]
    tip = np.array([np.dot(w, np.cos(theta)), -np.dot(w, np.sin(theta))])
    target = np.empty(k)
    for row in range(k):
        target[row] = tip[constrained[row]]
    _, jac, _ = system(theta, u, force_map, constrained, target, d2, d1_last, w, load,
                       clamp_angle, gamma, d2_norm, newton_tol)
    rhs = np.zeros(n + k)
    for row in range(k):
        if constrained[row] == 1:
            rhs[n + row] = 1.0
            break
    if np.linalg.cond(jac) > singular_condition:
        return rhs, False
    rate = np.linalg.solve(jac, rhs)
    for value in rate:
        if not np.isfinite(value):
            return rate, False
    return rate, True


@njit(cache=True)
def clearance(theta: np.ndarray, s: np.ndarray, clamp_height: float) -> float:
    """Lowest height above the floor of the strip's nodes but the tip, over L."""
    drop = 0.0
    lowest = np.inf
    for i in range(theta.shape[0] - 1):
        lowest = min(lowest, clamp_height - drop)
        drop = drop + (s[i + 1] - s[i]) * 0.5 * (np.sin(theta[i + 1]) + np.sin(theta[i]))
    return lowest
