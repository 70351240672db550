"""Compiled (numba) kernels of the stick-slip friction solvers of :mod:`solvers.friction`.

The rods there have n = 10..40 elements: each backward-Euler step costs a few Newton
iterations of small dense systems, and the pure-numpy path spends nearly all its time in the
overhead of numpy calls. These kernels compute the same quantities with loops (same formulas;
the sums are reordered, so results agree to round-off, not bit for bit):

* :func:`chain` — node positions, the chord derivatives and the element second derivatives of
  :meth:`solvers.friction.RodOnFloor.kinematics` (the dense Jacobian A is
  :func:`dense_jacobian`);
* :func:`system` — :func:`solvers.friction.incremental_system` (inertia, bending, gravity and
  Kelvin–Voigt damping), with :func:`inertia` using the structure of A (node j depends on
  angles 1..j) to form the inertia gradient in O(n) and its Hessian in O(n²);
* :func:`weighted_hessian` — :meth:`solvers.friction.RodOnFloor.weighted_hessian`;
* :func:`solve_case` — the whole equality-constrained Newton iteration of one built-in contact
  case (stick, slide, viscous, free) of :func:`solvers.friction._solve_case`.

:mod:`solvers._bridson_kernels` builds ``bridson-harmon``'s Newton iterations on these (and this
module's switch).

numba is optional (the ``fast`` extra; ``peers`` brings it too): without it :data:`AVAILABLE`
is False and :mod:`solvers.friction` keeps its numpy path. :func:`set_enabled` switches the
kernels off (and back on) at run time, e.g. to compare both paths in one process
(``benchmarks/bench_friction.py``); the environment variable ``PHYSVAL_NUMBA=0`` switches them
off at import. Kernels are compiled on first use and cached (``cache=True``) in
``__pycache__``, where other processes (dask workers) find them.
"""

from __future__ import annotations

import numpy as np

from physval_data._numba import AVAILABLE, KernelSwitch, njit

__all__ = ["AVAILABLE", "CASES", "chain", "dense_jacobian", "enabled", "inertia",
           "rod_kinematics", "rod_system", "rod_weighted_hessian", "run_case", "set_enabled",
           "solve_case", "system", "tip_jacobian", "weighted_hessian"]

#: Codes of the built-in contact cases of :func:`solve_case`.
CASES = {"stick": 0, "slide": 1, "viscous": 2, "free": 3}

#: Status codes of :func:`solve_case`.
CONVERGED, NOT_CONVERGED, NON_FINITE, SINGULAR = 0, 1, 2, 3

_switch = KernelSwitch()
enabled = _switch.enabled
set_enabled = _switch.set_enabled


@njit(cache=True)
def _sinc(d: float) -> tuple[float, float, float]:
    """S(d) = sin d / d and its first two derivatives, stable at small d."""
    if abs(d) < 0.1:
        d2 = d * d
        t0 = 1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0)))
        t1 = -d / 3.0 * (1.0 - d2 / 10.0 * (1.0 - d2 / 28.0 * (1.0 - d2 / 54.0)))
        t2 = -1.0 / 3.0 + d2 / 10.0 - d2 * d2 / 168.0 + d2**3 / 6480.0
        return t0, t1, t2
    s, c = np.sin(d), np.cos(d)
    return s / d, (d * c - s) / d**2, (-(d**2) * s - 2.0 * d * c + 2.0 * s) / d**3


@njit(cache=True)
def chain(theta0: float, theta: np.ndarray, h: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Chain of circular arcs from the clamp (dimensionless, L = 1).

    Parameters
    ----------
    theta0 : float
        Clamp angle below the horizontal. [rad]
    theta : numpy.ndarray
        Nodal angles 1..n, shape (n,). [rad]
    h : numpy.ndarray
        Element lengths, shape (n,). [L]

    Returns
    -------
    R : numpy.ndarray
        Node positions relative to the clamp, shape (n+1, 2). [L]
    phi_a, phi_b : numpy.ndarray
        Derivatives of each element's chord by its start and end angle, shape (n, 2). [L/rad]
    second : numpy.ndarray
        ∂²φᵢ/∂a², ∂²φᵢ/∂b², ∂²φᵢ/∂a∂b of each chord, shape (n, 2, 3). [L/rad²]
    """
    n = theta.shape[0]
    R = np.zeros((n + 1, 2))
    phi_a = np.empty((n, 2))
    phi_b = np.empty((n, 2))
    second = np.empty((n, 2, 3))
    start = theta0
    for i in range(n):
        end = theta[i]
        d = 0.5 * (end - start)
        m = 0.5 * (end + start)
        s0, s1, s2 = _sinc(d)
        cm, sm = np.cos(m), np.sin(m)
        c = (cm, -sm)
        dc = (-sm, -cm)
        hi = h[i]
        q = 0.25 * hi
        for k in range(2):
            R[i + 1, k] = R[i, k] + hi * s0 * c[k]
            phi_a[i, k] = 0.5 * hi * (s0 * dc[k] - s1 * c[k])
            phi_b[i, k] = 0.5 * hi * (s0 * dc[k] + s1 * c[k])
            f_mm = -s0 * c[k]
            f_dd = s2 * c[k]
            f_md = s1 * dc[k]
            second[i, k, 0] = q * (f_mm - 2 * f_md + f_dd)
            second[i, k, 1] = q * (f_mm + 2 * f_md + f_dd)
            second[i, k, 2] = q * (f_mm - f_dd)
        start = end
    return R, phi_a, phi_b, second


@njit(cache=True)
def dense_jacobian(phi_a: np.ndarray, phi_b: np.ndarray) -> np.ndarray:
    """Jacobian A of the node positions by the angles, shape (n+1, 2, n) (row 0: the clamp).
    [L/rad]"""
    n = phi_a.shape[0]
    A = np.zeros((n + 1, 2, n))
    for j in range(n):
        for c in range(2):
            for k in range(j):
                A[j + 1, c, k] = phi_b[k, c] + phi_a[k + 1, c]
            A[j + 1, c, j] = phi_b[j, c]
    return A


@njit(cache=True)
def _add_weighted(out: np.ndarray, weights: np.ndarray, second: np.ndarray, scale: float) -> None:
    """``out += scale · Σᵢ weightsᵢ · ∂²φᵢ`` (tridiagonal); ``weights`` of shape (n, 2)."""
    n = second.shape[0]
    for i in range(n):
        w0 = weights[i, 0] * second[i, 0, 0] + weights[i, 1] * second[i, 1, 0]
        w1 = weights[i, 0] * second[i, 0, 1] + weights[i, 1] * second[i, 1, 1]
        w2 = weights[i, 0] * second[i, 0, 2] + weights[i, 1] * second[i, 1, 2]
        out[i, i] += scale * w1
        if i > 0:
            out[i - 1, i - 1] += scale * w0
            out[i - 1, i] += scale * w2
            out[i, i - 1] += scale * w2


@njit(cache=True)
def _add_uniform(out: np.ndarray, fx: float, fz: float, second: np.ndarray, scale: float) -> None:
    """``out += scale · Σᵢ (fx, fz) · ∂²φᵢ`` (the same weight on every element)."""
    n = second.shape[0]
    for i in range(n):
        w1 = fx * second[i, 0, 1] + fz * second[i, 1, 1]
        out[i, i] += scale * w1
        if i > 0:
            w0 = fx * second[i, 0, 0] + fz * second[i, 1, 0]
            w2 = fx * second[i, 0, 2] + fz * second[i, 1, 2]
            out[i - 1, i - 1] += scale * w0
            out[i - 1, i] += scale * w2
            out[i, i - 1] += scale * w2


@njit(cache=True)
def weighted_hessian(weights: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Σᵢ weightsᵢ · ∂²φᵢ as a dense (n, n) matrix; ``weights`` of shape (n, 2). [L/rad²]"""
    n = second.shape[0]
    out = np.zeros((n, n))
    _add_weighted(out, weights, second, 1.0)
    return out


@njit(cache=True)
def inertia(R: np.ndarray, phi_a: np.ndarray, phi_b: np.ndarray, second: np.ndarray,
            mass: np.ndarray, a: float, clamp: np.ndarray, target: np.ndarray, hessian: bool
            ) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and Hessian of Σⱼ a mⱼ |rⱼ(θ) − targetⱼ|² / 2 (rⱼ = Rⱼ + clamp) from the
    output of :func:`chain`, using the structure of A (node j depends on angles 1..j): the
    gradient in O(n), the Hessian in O(n²) (a (0, 0) array when ``hessian`` is False);
    dimensionless, ``a`` [1/T²] the weight of the masses [w L]."""
    n = phi_a.shape[0]
    # S_j = Σ_{i ≥ j} mᵢ a (rᵢ − targetᵢ)
    S = np.zeros((n + 1, 2))
    for j in range(n - 1, -1, -1):
        for c in range(2):
            S[j, c] = S[j + 1, c] + (R[j + 1, c] + clamp[c] - target[j, c]) * (mass[j] * a)
    B = np.zeros((n, 2))  # ∂r_j/∂θ_k for j > k
    for k in range(n - 1):
        for c in range(2):
            B[k, c] = phi_b[k, c] + phi_a[k + 1, c]
    grad = np.empty(n)
    for k in range(n):
        grad[k] = phi_b[k, 0] * S[k, 0] + phi_b[k, 1] * S[k, 1]
        if k + 1 < n:
            grad[k] += phi_a[k + 1, 0] * S[k + 1, 0] + phi_a[k + 1, 1] * S[k + 1, 1]
    if not hessian:
        return grad, np.zeros((0, 0))
    # Σ_j mⱼ a Aⱼᵀ Aⱼ: entry (k, l), k < l, is B_k · C_l
    M = np.zeros(n + 1)
    for j in range(n - 1, -1, -1):
        M[j] = M[j + 1] + mass[j] * a
    hess = np.empty((n, n))
    for col in range(n):
        mc = mass[col] * a
        c0 = mc * phi_b[col, 0] + M[col + 1] * B[col, 0]
        c1 = mc * phi_b[col, 1] + M[col + 1] * B[col, 1]
        hess[col, col] = mc * (phi_b[col, 0] ** 2 + phi_b[col, 1] ** 2) + \
            M[col + 1] * (B[col, 0] ** 2 + B[col, 1] ** 2)
        for k in range(col):
            v = B[k, 0] * c0 + B[k, 1] * c1
            hess[k, col] = v
            hess[col, k] = v
    _add_weighted(hess, S[:n], second, 1.0)
    return grad, hess


@njit(cache=True)
def tip_jacobian(R: np.ndarray, phi_a: np.ndarray, phi_b: np.ndarray, clamp: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Tip position R_n + clamp (2,) [L] and its Jacobian by the angles (2, n) [L/rad]."""
    n = phi_a.shape[0]
    tip = np.empty(2)
    jt = np.empty((2, n))
    for c in range(2):
        tip[c] = R[n, c] + clamp[c]
        for k in range(n - 1):
            jt[c, k] = phi_b[k, c] + phi_a[k + 1, c]
        jt[c, n - 1] = phi_b[n - 1, c]
    return tip, jt


@njit(cache=True)
def system(theta: np.ndarray, theta0: float, h: np.ndarray, mass: np.ndarray,
           gauss_t: np.ndarray, load: np.ndarray, kbar: np.ndarray, dt: float,
           clamp: np.ndarray, predicted: np.ndarray, curvature_prev: np.ndarray,
           damping: float, hessian: bool
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Gradient and Hessian of a step's incremental potential (no contact), dimensionless.

    Parameters
    ----------
    theta : numpy.ndarray
        Nodal angles 1..n, shape (n,). [rad]
    theta0 : float
        Clamp angle. [rad]
    h, mass : numpy.ndarray
        Element lengths and lumped nodal masses of nodes 1..n, shape (n,). [L], [w L]
    gauss_t, load : numpy.ndarray
        Gauss abscissae on [0, 1] (m,) and gravity load weights (n, m) of
        :class:`solvers.planar_rod_energy.PlanarRodEnergy`. [-], [B / L]
    kbar : numpy.ndarray
        Natural curvature per element, shape (n,). [1/L]
    dt : float
        Time step. [T]
    clamp : numpy.ndarray
        Clamp position at the end of the step, shape (2,). [L]
    predicted : numpy.ndarray
        rᵏ + h vᵏ of nodes 1..n, shape (n, 2). [L]
    curvature_prev : numpy.ndarray
        Element curvatures at the start of the step, shape (n,). [1/L]
    damping : float
        Kelvin–Voigt damping time τ. [T]
    hessian : bool
        Also form the Hessian (else it is a (0, 0) array).

    Returns
    -------
    grad, hess, tip, jt, second
        As :func:`solvers.friction.incremental_system`.
    """
    n = theta.shape[0]
    R, phi_a, phi_b, second = chain(theta0, theta, h)
    grad, hess = inertia(R, phi_a, phi_b, second, mass, 1.0 / dt**2, clamp, predicted,
                         hessian)
    # bending and gravity (PlanarRodEnergy.gradient / hessian_banded)
    m_q = gauss_t.shape[0]
    moment = np.empty(n)
    diag = np.zeros(n)
    off = np.zeros(n)  # off[i]: entry (i-1, i)
    start = theta0
    for i in range(n):
        moment[i] = (theta[i] - start) / h[i] - kbar[i]
        inv = 1.0 / h[i]
        diag[i] += inv
        if i > 0:
            diag[i - 1] += inv
            off[i] -= inv
        for q in range(m_q):
            t = gauss_t[q]
            phi = start * (1.0 - t) + theta[i] * t
            cc = load[i, q] * np.cos(phi)
            cs = load[i, q] * np.sin(phi)
            grad[i] -= cc * t
            diag[i] += cs * t * t
            if i > 0:
                grad[i - 1] -= cc * (1.0 - t)
                diag[i - 1] += cs * (1.0 - t) ** 2
                off[i] += cs * t * (1.0 - t)
        start = theta[i]
    for i in range(n):
        grad[i] += moment[i]
        if i + 1 < n:
            grad[i] -= moment[i + 1]
    # Kelvin–Voigt damping
    if damping > 0:
        coeff = damping / dt
        start = theta0
        for i in range(n):
            dk = coeff * ((theta[i] - start) / h[i] - curvature_prev[i])
            grad[i] += dk
            if i > 0:
                grad[i - 1] -= dk
            d = coeff / h[i]
            diag[i] += d
            if i > 0:
                diag[i - 1] += d
                off[i] -= d
            start = theta[i]
    tip, jt = tip_jacobian(R, phi_a, phi_b, clamp)
    if hessian:
        for i in range(n):
            hess[i, i] += diag[i]
            if i > 0:
                hess[i - 1, i] += off[i]
                hess[i, i - 1] += off[i]
    return grad, hess, tip, jt, second


@njit(cache=True)
def _solve_dense(matrix: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, bool]:
    """Solve ``matrix x = rhs`` by Gaussian elimination with partial pivoting (LAPACK's
    ``gesv`` algorithm, unblocked: the systems have at most ~42 unknowns, and it compiles
    in a fraction of the time of ``np.linalg.solve``); False when a pivot is exactly zero."""
    m = matrix.shape[0]
    a = matrix.copy()
    x = rhs.copy()
    for k in range(m):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, m):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        if big == 0.0:
            return x, False
        if p != k:
            for j in range(k, m):
                a[k, j], a[p, j] = a[p, j], a[k, j]
            x[k], x[p] = x[p], x[k]
        pivot = a[k, k]
        for i in range(k + 1, m):
            factor = a[i, k] / pivot
            if factor != 0.0:
                for j in range(k + 1, m):
                    a[i, j] -= factor * a[k, j]
                x[i] -= factor * x[k]
    for k in range(m - 1, -1, -1):
        total = x[k]
        for j in range(k + 1, m):
            total -= a[k, j] * x[j]
        x[k] = total / a[k, k]
    return x, True


@njit(cache=True)
def _capped_update(jac: np.ndarray, res: np.ndarray, theta: np.ndarray, u: np.ndarray,
                   max_step: float) -> int:
    """One Newton step ``jac δ = −res`` on (θ, u), its angle part scaled down to at most
    ``max_step`` [rad] as :func:`physval_data.reference.newton.capped_newton_step` does;
    :data:`CONVERGED` or the failure's status code."""
    n = theta.shape[0]
    delta, regular = _solve_dense(jac, -res)
    if not regular:
        return SINGULAR
    biggest = 0.0
    for k in range(n):
        if not np.isfinite(delta[k]):
            return NON_FINITE
        biggest = max(biggest, abs(delta[k]))
    cap = max_step / biggest if biggest > max_step else 1.0
    for k in range(n):
        theta[k] += delta[k] * cap
    for j in range(u.shape[0]):
        u[j] += delta[n + j] * cap
    return CONVERGED


@njit(cache=True)
def _converged(res: np.ndarray, tol: float) -> bool:
    """Every residual below ``tol`` (False on a NaN)."""
    for k in range(res.shape[0]):
        if not abs(res[k]) < tol:
            return False
    return True


@njit(cache=True)
def solve_case(theta_start: np.ndarray, theta0: float, h: np.ndarray, mass: np.ndarray,
               gauss_t: np.ndarray, load: np.ndarray, kbar: np.ndarray, gamma: float,
               dt: float, clamp: np.ndarray, predicted: np.ndarray,
               curvature_prev: np.ndarray, damping: float, tip_prev: np.ndarray, case: int,
               sign: float, mu: float, eta: float, f_start: np.ndarray, max_newton: int,
               max_step: float, newton_tol: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Newton on one built-in contact case (:data:`CASES`) from the floor force ``f_start``.

    Same iteration as the numpy path of :func:`solvers.friction._solve_case` (unknowns: the
    angles, then the case's force multipliers; the angle part of each step capped at
    ``max_step`` [rad]; stop when the largest residual is below
    :func:`solvers.friction.newton_tolerance`).

    Returns
    -------
    theta, f, tip, status
        Angles [rad], floor force on the tip (2,) [B / L²], tip position (2,) [L] and
        :data:`CONVERGED`, :data:`NOT_CONVERGED`, :data:`NON_FINITE` or :data:`SINGULAR`
        (the Newton matrix has a zero pivot).
    """
    n = theta_start.shape[0]
    theta = theta_start.copy()
    fmap = np.zeros((2, 2))
    rows = np.zeros(2, dtype=np.int64)
    if case == 0:
        nu = 2
        fmap[0, 0] = 1.0
        fmap[1, 1] = 1.0
        rows[1] = 1
        u = np.array([f_start[0], f_start[1]])
    elif case == 3:
        nu = 0
        u = np.zeros(0)
    else:
        nu = 1
        fmap[0, 0] = -sign * mu if case == 1 else 0.0
        fmap[1, 0] = 1.0
        rows[0] = 1
        u = np.array([max(f_start[1], 0.0)])
    dt_scale = max(1.0, 1e-4 / dt**2)
    f = np.zeros(2)
    for _ in range(max_newton):
        grad, hess, tip, jt, second = system(theta, theta0, h, mass, gauss_t, load, kbar, dt,
                                             clamp, predicted, curvature_prev, damping, True)
        if case == 2:
            cv = eta / dt
            sl = tip[0] - tip_prev[0]
            for k in range(n):
                grad[k] += cv * sl * jt[0, k]
                for j in range(n):
                    hess[k, j] += cv * jt[0, k] * jt[0, j]
            _add_uniform(hess, 1.0, 0.0, second, cv * sl)
        for c in range(2):
            f[c] = 0.0
            for j in range(nu):
                f[c] += fmap[c, j] * u[j]
        for k in range(n):
            grad[k] -= jt[0, k] * f[0] + jt[1, k] * f[1]
        _add_uniform(hess, f[0], f[1], second, -1.0)
        size = n + nu
        res = np.empty(size)
        jac = np.zeros((size, size))
        for k in range(n):
            res[k] = grad[k]
            for j in range(n):
                jac[k, j] = hess[k, j]
        for j in range(nu):
            c = rows[j]
            res[n + j] = tip[c] - (tip_prev[0] if c == 0 else 0.0)
            for k in range(n):
                jac[k, n + j] = -(jt[0, k] * fmap[0, j] + jt[1, k] * fmap[1, j])
                jac[n + j, k] = jt[c, k]
        if _converged(res, newton_tol * (1.0 + max(abs(f[0]), abs(f[1])) + gamma) * dt_scale):
            return theta, f.copy(), tip, CONVERGED
        status = _capped_update(jac, res, theta, u, max_step)
        if status != CONVERGED:
            return theta, f.copy(), tip, status
    return theta, f.copy(), tip, NOT_CONVERGED


def rod_arrays(rod) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arrays of a :class:`solvers.friction.RodOnFloor` the kernels take: clamp angle
    [rad], element lengths [L], nodal masses [w L], Gauss abscissae [-], gravity load weights
    [B / L] and natural curvatures [1/L]."""
    e = rod.energy
    t, load = e._load_weights
    return (float(e.theta0), np.ascontiguousarray(e.h, dtype=float),
            np.ascontiguousarray(rod.mass, dtype=float), t, load,
            np.ascontiguousarray(e.kbar, dtype=float))


def step_arrays(step) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
    """The fields of a :class:`solvers.friction._Step` as the kernels take them: time step
    [T], clamp [L], predicted positions [L], previous curvatures [1/L], damping time [T] and
    previous tip [L]."""
    return (float(step.dt), np.ascontiguousarray(step.clamp, dtype=float),
            np.ascontiguousarray(step.predicted, dtype=float),
            np.ascontiguousarray(step.curvature_prev, dtype=float), float(step.damping),
            np.ascontiguousarray(step.tip_prev, dtype=float))


def rod_kinematics(rod, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`solvers.friction.RodOnFloor.kinematics` by the kernels: R [L], A [L/rad] and the
    element second derivatives [L/rad²]."""
    R, phi_a, phi_b, second = chain(float(rod.energy.theta0),
                                    np.ascontiguousarray(theta, dtype=float),
                                    np.ascontiguousarray(rod.energy.h, dtype=float))
    return R, dense_jacobian(phi_a, phi_b), second


def rod_weighted_hessian(weights: np.ndarray, second: np.ndarray) -> np.ndarray:
    """:meth:`solvers.friction.RodOnFloor.weighted_hessian` by the kernels. [L/rad²]"""
    return weighted_hessian(np.ascontiguousarray(weights, dtype=float),
                            np.ascontiguousarray(second, dtype=float))


def rod_system(rod, step, theta: np.ndarray, hessian: bool = True) -> tuple:
    """:func:`solvers.friction.incremental_system` by the kernels (``hess`` None when
    ``hessian`` is False)."""
    theta0, h, mass, t, load, kbar = rod_arrays(rod)
    grad, hess, tip, jt, second = system(np.ascontiguousarray(theta, dtype=float), theta0, h,
                                         mass, t, load, kbar, *step_arrays(step)[:5],
                                         bool(hessian))
    return grad, hess if hessian else None, tip, jt, second


def run_case(rod, step, theta: np.ndarray, case: str, sign: float, mu: float, eta: float,
             f_start: np.ndarray, max_newton: int, max_step: float, newton_tol: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`solve_case` on a rod and a step, raising ConvergenceError as the numpy path
    does; ``case`` one of :data:`CASES`, other arguments as :func:`solve_case`.

    Returns
    -------
    theta, f, tip
        Angles [rad], floor force on the tip [B / L²] and tip position [L].
    """
    from physval_data.errors import ConvergenceError

    theta0, h, mass, t, load, kbar = rod_arrays(rod)
    dt, clamp, predicted, kprev, damping, tip_prev = step_arrays(step)
    th, f, tip, status = solve_case(
        np.ascontiguousarray(theta, dtype=float), theta0, h, mass, t, load, kbar,
        float(rod.energy.gamma), dt, clamp, predicted, kprev, damping, tip_prev, CASES[case],
        float(sign), float(mu), float(eta), np.ascontiguousarray(f_start, dtype=float),
        int(max_newton), float(max_step), float(newton_tol))
    if status == SINGULAR:
        raise ConvergenceError("friction rod: singular Newton system (a zero pivot)")
    if status == NON_FINITE:
        raise ConvergenceError("friction rod: non-finite Newton step")
    if status == NOT_CONVERGED:
        raise ConvergenceError(f"friction rod: {case} step did not converge in {max_newton} "
                               "Newton iterations")
    return th, f, tip
