"""Compiled (numba) kernel of ``projective-friction``'s time step
(:mod:`solvers.friction_projective`).

Each time step of that solver runs ``iterations`` local/global iterations; each forms the
gradient of the incremental potential, solves twice with the Hessian factored at the start of
the step and solves the 2 × 2 Signorini–Coulomb problem of the tip. The numpy path spends
nearly all its time in the overhead of numpy and scipy calls on these small systems (n = 10..40
angles). :func:`projective_step` runs the whole step compiled, with the same formulas and the
same decisions (the sums reordered and the factorisations written out, so results agree to
round-off, not bit for bit):

* :func:`_cholesky` / :func:`_lu` — the Hessian factored once per step: Cholesky, or LU with
  partial pivoting when it is not positive definite (scipy's ``cho_factor`` / ``lu_factor``
  fallback of the numpy path);
* :func:`local_step` — :func:`solvers.friction_projective.coulomb_local_step` (its 2 × 2 solve
  by Gaussian elimination with partial pivoting, as ``numpy.linalg.solve`` does).

It builds on :func:`solvers._friction_kernels.system` and shares that module's switch: with
numba unimportable, ``PHYSVAL_NUMBA=0`` or :func:`solvers._friction_kernels.set_enabled`
(False) the solver runs its numpy path. Where the numpy path raises (an exactly singular 2 × 2
Delassus operator or LU pivot, a non-finite Hessian), the kernel gives up and
:func:`run_projective_step` returns None, so that the caller runs the numpy path on that step
and raises as it does. Compiled on first use and cached (``cache=True``).
"""

from __future__ import annotations

import numpy as np

from physval_data._numba import njit
from solvers._friction_kernels import rod_arrays, step_arrays, system

__all__ = ["LOCAL_CASES", "local_step", "projective_step", "run_projective_step"]

#: Names of the local step's cases, indexed by the case codes of :func:`local_step`.
LOCAL_CASES = ("free", "stick", "slide+", "slide-", "projected")
_FREE, _STICK, _SLIDE_PLUS, _SLIDE_MINUS, _PROJECTED = 0, 1, 2, 3, 4
#: Case code of :func:`local_step` when the 2 × 2 system is exactly singular (numpy raises).
_SINGULAR = -1
#: Status codes of :func:`projective_step`.
DONE, GIVE_UP = 0, 1
_SLACK = 1e-12  # as solvers.friction_projective._SLACK


@njit(cache=True)
def _cholesky(matrix: np.ndarray) -> tuple[np.ndarray, bool]:
    """Lower Cholesky factor L (L Lᵀ = ``matrix``) and whether ``matrix`` is positive definite
    (a pivot ≤ 0 or NaN: False, as LAPACK's ``potrf``)."""
    m = matrix.shape[0]
    low = np.zeros((m, m))
    for j in range(m):
        total = matrix[j, j]
        for k in range(j):
            total -= low[j, k] * low[j, k]
        if not total > 0.0:
            return low, False
        pivot = np.sqrt(total)
        low[j, j] = pivot
        for i in range(j + 1, m):
            total = matrix[i, j]
            for k in range(j):
                total -= low[i, k] * low[j, k]
            low[i, j] = total / pivot
    return low, True


@njit(cache=True)
def _cholesky_solve(low: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve L Lᵀ x = ``rhs`` for the factor of :func:`_cholesky`; ``rhs`` of shape (m,)."""
    m = low.shape[0]
    x = rhs.copy()
    for i in range(m):
        total = x[i]
        for k in range(i):
            total -= low[i, k] * x[k]
        x[i] = total / low[i, i]
    for i in range(m - 1, -1, -1):
        total = x[i]
        for k in range(i + 1, m):
            total -= low[k, i] * x[k]
        x[i] = total / low[i, i]
    return x


@njit(cache=True)
def _lu(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """LU factors with partial pivoting (LAPACK's ``getrf``, unblocked) packed in one array,
    the row exchanges, and False when a pivot is exactly zero (scipy's ``lu_solve`` would then
    divide by it)."""
    m = matrix.shape[0]
    a = matrix.copy()
    perm = np.arange(m)
    for k in range(m):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, m):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        if big == 0.0:
            return a, perm, False
        if p != k:
            for j in range(m):
                a[k, j], a[p, j] = a[p, j], a[k, j]
            perm[k], perm[p] = perm[p], perm[k]
        pivot = a[k, k]
        for i in range(k + 1, m):
            a[i, k] /= pivot
            factor = a[i, k]
            if factor != 0.0:
                for j in range(k + 1, m):
                    a[i, j] -= factor * a[k, j]
    return a, perm, True


@njit(cache=True)
def _lu_solve(a: np.ndarray, perm: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve with the factors of :func:`_lu`; ``rhs`` of shape (m,)."""
    m = a.shape[0]
    x = np.empty(m)
    for i in range(m):
        x[i] = rhs[perm[i]]
    for i in range(m):
        total = x[i]
        for k in range(i):
            total -= a[i, k] * x[k]
        x[i] = total
    for i in range(m - 1, -1, -1):
        total = x[i]
        for k in range(i + 1, m):
            total -= a[i, k] * x[k]
        x[i] = total / a[i, i]
    return x


@njit(cache=True)
def _solve2(w: np.ndarray, b0: float, b1: float) -> tuple[float, float, bool]:
    """Solve the 2 × 2 system ``w x = b`` by elimination with partial pivoting (``gesv``);
    False when a pivot is exactly zero (``numpy.linalg.solve`` raises)."""
    a00, a01, a10, a11 = w[0, 0], w[0, 1], w[1, 0], w[1, 1]
    if abs(a10) > abs(a00):
        a00, a01, a10, a11 = a10, a11, a00, a01
        b0, b1 = b1, b0
    if a00 == 0.0:
        return 0.0, 0.0, False
    factor = a10 / a00
    u11 = a11 - factor * a01
    if u11 == 0.0:
        return 0.0, 0.0, False
    x1 = (b1 - factor * b0) / u11
    x0 = (b0 - a01 * x1) / a00
    return x0, x1, True


@njit(cache=True)
def local_step(free: np.ndarray, delassus: np.ndarray, mu: float, stick_first: bool
               ) -> tuple[float, float, int]:
    """The exact one-contact Signorini–Coulomb force of
    :func:`solvers.friction_projective.coulomb_local_step`, same tests in the same order.

    Parameters
    ----------
    free : numpy.ndarray
        Tip displacement without contact force (slip, height), shape (2,). [L]
    delassus : numpy.ndarray
        W (2, 2): displacement per unit force. [L³ / B]
    mu : float
        Friction coefficient. [-]
    stick_first : bool
        Test stick before take-off.

    Returns
    -------
    force_t, force_n, case
        The floor force (tangential, normal) [B / L²] and the index of its case in
        :data:`LOCAL_CASES` (−1: W exactly singular, where the numpy path raises).
    """
    s0, s1, regular = _solve2(delassus, -free[0], -free[1])
    if not regular:
        return 0.0, 0.0, _SINGULAR
    sticks = s1 >= 0.0 and abs(s0) <= mu * s1 + _SLACK
    if stick_first and sticks:
        return s0, s1, _STICK
    if free[1] >= 0.0:
        return 0.0, 0.0, _FREE
    if sticks:
        return s0, s1, _STICK
    for sign in (1.0, -1.0):
        denominator = delassus[1, 1] - sign * mu * delassus[1, 0]
        if denominator <= 0.0:
            continue
        normal = -free[1] / denominator
        ft = -sign * mu * normal
        slip = free[0] + (delassus[0, 0] * ft + delassus[0, 1] * normal)
        if normal >= 0.0 and sign * slip >= -_SLACK:
            return ft, normal, _SLIDE_PLUS if sign > 0 else _SLIDE_MINUS
    normal = 0.0 if 0.0 > s1 else s1  # Python's max(s1, 0.0), NaN kept
    bound = mu * normal
    ft = s0
    if ft < -bound:  # numpy.clip(s0, -bound, bound)
        ft = -bound
    if ft > bound:
        ft = bound
    return ft, normal, _PROJECTED


@njit(cache=True)
def _max_abs(x: np.ndarray) -> float:
    """max |xᵢ|, NaN if any xᵢ is NaN (as ``numpy.max``)."""
    big = 0.0
    for k in range(x.shape[0]):
        v = abs(x[k])
        if v != v:
            return v
        if v > big:
            big = v
    return big


@njit(cache=True)
def projective_step(theta_start: np.ndarray, theta0: float, h: np.ndarray, mass: np.ndarray,
                    gauss_t: np.ndarray, load: np.ndarray, kbar: np.ndarray, dt: float,
                    clamp: np.ndarray, predicted: np.ndarray, curvature_prev: np.ndarray,
                    damping: float, tip_prev: np.ndarray, f_start: np.ndarray, mu: float,
                    iterations: int, persistent: bool, stuck: bool, tol: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, bool, int]:
    """One time step of :meth:`solvers.friction_projective.ProjectiveFrictionContact.solve_step`:
    ``iterations`` local/global iterations with the Hessian factored at the start of the step.

    Parameters
    ----------
    theta_start : numpy.ndarray
        Angles at the start of the step, shape (n,). [rad]
    theta0, h, mass, gauss_t, load, kbar, dt, clamp, predicted, curvature_prev, damping
        The rod and step arguments of :func:`solvers._friction_kernels.system`.
    tip_prev : numpy.ndarray
        Tip position at the start of the step, shape (2,). [L]
    f_start : numpy.ndarray
        Floor force of the last step, shape (2,). [B / L²]
    mu : float
        Friction coefficient. [-]
    iterations : int
        Local/global iterations (≥ 1).
    persistent : bool
        ``contact_choice="persistent"``: stick first while the last local step stuck.
    stuck : bool
        Whether the last step's case was "stick".
    tol : float
        The fixed-point tolerance (``_FIXED_POINT_TOL``). [-]

    Returns
    -------
    theta, force, tip, case, converged, status
        Angles [rad], floor force [B / L²], tip position of the last gradient evaluation
        [L], the last local step's case (index in :data:`LOCAL_CASES`), the convergence
        flag, and :data:`DONE` or :data:`GIVE_UP` (run the numpy path: it raises there).
    """
    n = theta_start.shape[0]
    theta = theta_start.copy()
    force = f_start.copy()
    hess = system(theta, theta0, h, mass, gauss_t, load, kbar, dt, clamp, predicted,
                  curvature_prev, damping, True)[1]
    for i in range(n):
        for j in range(n):
            if not np.isfinite(hess[i, j]):  # scipy's check_finite raises
                return theta, force, tip_prev.copy(), _FREE, False, GIVE_UP
    low, positive = _cholesky(hess)
    lu = low
    perm = np.arange(n)
    if not positive:  # not positive definite (a buckled branch): LU
        lu, perm, regular = _lu(hess)
        if not regular:
            return theta, force, tip_prev.copy(), _FREE, False, GIVE_UP
    case = _STICK if stuck else _FREE
    change = np.inf
    free = np.empty(2)
    delassus = np.empty((2, 2))
    response = np.empty((n, 2))
    new = np.empty(2)
    for _iteration in range(iterations):
        grad, unused, tip, jt, second = system(theta, theta0, h, mass, gauss_t, load, kbar,
                                               dt, clamp, predicted, curvature_prev, damping,
                                               False)
        for k in range(n):
            grad[k] = -grad[k]
        free_step = _cholesky_solve(low, grad) if positive else _lu_solve(lu, perm, grad)
        for c in range(2):
            col = _cholesky_solve(low, jt[c]) if positive else _lu_solve(lu, perm, jt[c])
            for k in range(n):
                response[k, c] = col[k]
        free[0] = tip[0] - tip_prev[0]
        free[1] = tip[1]
        for c in range(2):
            for k in range(n):
                free[c] += jt[c, k] * free_step[k]
            for d in range(2):
                total = 0.0
                for k in range(n):
                    total += jt[c, k] * response[k, d]
                delassus[c, d] = total
        ft, fn, case = local_step(free, delassus, mu, persistent and case == _STICK)
        if case == _SINGULAR:
            return theta, force, tip, _FREE, False, GIVE_UP
        new[0] = ft
        new[1] = fn
        for k in range(n):
            theta[k] = (theta[k] + free_step[k]) + (response[k, 0] * ft + response[k, 1] * fn)
        change = _max_abs(new - force)
        force[0] = ft
        force[1] = fn
    grad, unused, tip, jt_now, second = system(theta, theta0, h, mass, gauss_t, load, kbar, dt,
                                               clamp, predicted, curvature_prev, damping,
                                               False)
    scale = 1.0 + _max_abs(force)
    for k in range(n):
        grad[k] -= jt_now[0, k] * force[0] + jt_now[1, k] * force[1]
    residual = _max_abs(grad)
    converged = (np.isfinite(residual) and change <= tol * scale
                 and residual <= tol * scale * max(1.0, 1e-4 / dt**2))
    for k in range(n):
        if not np.isfinite(theta[k]):
            return theta_start.copy(), np.zeros(2), tip, case, False, DONE
    return theta, force, tip, case, converged, DONE


def run_projective_step(rod, step, state: dict, mu: float, iterations: int, persistent: bool,
                        tol: float) -> tuple | None:
    """:func:`projective_step` on a :class:`solvers.friction.RodOnFloor`, a
    :class:`solvers.friction._Step` and the solver's state (``theta`` [rad], ``f``
    [B / L²], ``case``).

    Returns
    -------
    tuple or None
        ``(theta, force, tip, case, converged)`` as
        :meth:`solvers.friction_projective.ProjectiveFrictionContact.solve_step`, or None
        where the numpy path raises (the caller runs it on this step).
    """
    theta0, h, mass, t, load, kbar = rod_arrays(rod)
    dt, clamp, predicted, kprev, damping, tip_prev = step_arrays(step)
    theta, force, tip, case, converged, status = projective_step(
        np.ascontiguousarray(state["theta"], dtype=float), theta0, h, mass, t, load, kbar,
        dt, clamp, predicted, kprev, damping, tip_prev,
        np.array(state["f"], dtype=float), float(mu), int(iterations), bool(persistent),
        state["case"] == "stick", float(tol))
    if status == GIVE_UP:
        return None
    return theta, force, tip, LOCAL_CASES[case], bool(converged)
