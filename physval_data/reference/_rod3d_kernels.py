"""Compiled (numba) kernels of the 3D Kirchhoff rod (:mod:`.rod3d_energy`, :mod:`.rod3d`).

The rod's Newton steps (bend-twist tables and diagnoses, the lateral-buckling diagnosis and
``kirchhoff-rod-3d``) are dominated by numpy-call overhead on arrays of a few dozen 3×3
frames. These kernels compute the same quantities with the same formulas in loops, in the
order of an element-by-element assembly, so they agree with the numpy path to round-off
(tested at 1e-12 relative on random frames, with and without warping):

* :func:`gradient_hessian` — :meth:`.rod3d_energy.Rod3DEnergy.gradient_hessian`;
* :func:`energy` — :meth:`.rod3d_energy.Rod3DEnergy.energy`;
* :func:`rotate` — the multiplicative frame update of :func:`.rod3d._rotate`;
* :func:`upper_banded` — :func:`.rod3d._banded` (LAPACK upper banded form).

numba is optional (:mod:`physval_data._numba`); without it, or with ``PHYSVAL_NUMBA=0``,
:func:`enabled` is False and the rod keeps its numpy path; :func:`set_enabled` switches at
run time.
"""

from __future__ import annotations

import numpy as np

from physval_data._numba import AVAILABLE, KernelSwitch, njit

__all__ = ["AVAILABLE", "enabled", "energy", "gradient_hessian", "rotate", "set_enabled",
           "upper_banded"]

_switch = KernelSwitch()
enabled = _switch.enabled
set_enabled = _switch.set_enabled


@njit(cache=True)
def _element(ra: np.ndarray, rb: np.ndarray, inv_h: float, h: float):
    """Strain, its first (6, 3) and second (6, 6, 3) derivatives of one element."""
    q = np.zeros((3, 3))
    for i in range(3):
        for k in range(3):
            q[i, k] = ra[0, i] * rb[0, k] + ra[1, i] * rb[1, k] + ra[2, i] * rb[2, k]
    trace = q[0, 0] + q[1, 1] + q[2, 2]
    m = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            m[i, j] = 0.5 * ((trace if i == j else 0.0) - q[i, j])
    jac = np.empty((6, 3))
    for c in range(3):
        for i in range(3):
            value = (m[i, 0] * ra[c, 0] + m[i, 1] * ra[c, 1] + m[i, 2] * ra[c, 2]) * inv_h
            jac[c, i] = -value
            jac[3 + c, i] = value
    omega = np.empty(3)
    omega[0] = 0.5 * (q[2, 1] - q[1, 2]) * inv_h
    omega[1] = 0.5 * (q[0, 2] - q[2, 0]) * inv_h
    omega[2] = 0.5 * (q[1, 0] - q[0, 1]) * inv_h
    sigma = omega * h
    cross = np.empty((3, 3, 3))  # (β_c × α_d) / 2, β_c row c of Rb, α_d row d of Ra
    for c in range(3):
        for d in range(3):
            b0, b1, b2 = rb[c, 0], rb[c, 1], rb[c, 2]
            a0, a1, a2 = ra[d, 0], ra[d, 1], ra[d, 2]
            cross[c, d, 0] = 0.5 * (b1 * a2 - b2 * a1)
            cross[c, d, 1] = 0.5 * (b2 * a0 - b0 * a2)
            cross[c, d, 2] = 0.5 * (b0 * a1 - b1 * a0)
    curv = np.empty((6, 6, 3))
    for c in range(3):
        for d in range(3):
            for k in range(3):
                delta = sigma[k] if c == d else 0.0
                sym = 0.5 * (cross[c, d, k] + cross[d, c, k]) - delta
                curv[c, d, k] = sym * inv_h
                curv[3 + c, 3 + d, k] = sym * inv_h
                curv[c, 3 + d, k] = (delta - cross[c, d, k]) * inv_h
                curv[3 + d, c, k] = (delta - cross[c, d, k]) * inv_h
    return omega, jac, curv


@njit(cache=True)
def gradient_hessian(frames: np.ndarray, h: np.ndarray, stiffness: np.ndarray,
                     rest: np.ndarray, load_weights: np.ndarray, warping: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Gradient (3n,) and dense Hessian (3n, 3n) in the rotation vectors of nodes 1..n.

    Parameters
    ----------
    frames : numpy.ndarray
        Nodal frames, shape (n+1, 3, 3), ``frames[0]`` the clamp's. [-]
    h : numpy.ndarray
        Element lengths over L, shape (n,). [-]
    stiffness : numpy.ndarray
        (B1, B2, C) / B_ref. [-]
    rest : numpy.ndarray
        Rest strains (skew measure), shape (n, 3). [-]
    load_weights : numpy.ndarray
        Nodal weights of the tangents' z components, shape (n+1,). [-]
    warping : float
        Warping rigidity over B_ref L² (0: none). [-]
    """
    n = h.shape[0]
    size = 3 * (n + 1)
    grad = np.zeros(size)
    hess = np.zeros((size, size))
    taus = np.empty(n)
    dtaus = np.empty((n, 6))
    d2taus = np.empty((n, 6, 6))
    for e in range(n):
        inv_h = 1.0 / h[e]
        omega, jac, curv = _element(frames[e], frames[e + 1], inv_h, h[e])
        km = np.empty(3)
        for k in range(3):
            km[k] = stiffness[k] * (omega[k] - rest[e, k])
        base = 3 * e
        for v in range(6):
            grad[base + v] += h[e] * (jac[v, 0] * km[0] + jac[v, 1] * km[1] + jac[v, 2] * km[2])
            for w in range(6):
                first = (jac[v, 0] * stiffness[0] * jac[w, 0] + jac[v, 1] * stiffness[1]
                         * jac[w, 1] + jac[v, 2] * stiffness[2] * jac[w, 2])
                second = curv[v, w, 0] * km[0] + curv[v, w, 1] * km[1] + curv[v, w, 2] * km[2]
                hess[base + v, base + w] += h[e] * (first + second)
        taus[e] = omega[2]
        for v in range(6):
            dtaus[e, v] = jac[v, 2]
            for w in range(6):
                d2taus[e, v, w] = curv[v, w, 2]
    if warping:
        w0 = warping / (0.5 * h[0])
        for v in range(6):
            grad[v] += w0 * taus[0] * dtaus[0, v]
            for w in range(6):
                hess[v, w] += w0 * (dtaus[0, v] * dtaus[0, w] + taus[0] * d2taus[0, v, w])
        dd = np.empty(9)
        d2 = np.empty((9, 9))
        for k in range(n - 1):
            wk = warping / (0.5 * (h[k + 1] + h[k]))
            delta = taus[k + 1] - taus[k]
            dd[:] = 0.0
            d2[:, :] = 0.0
            for v in range(6):
                dd[3 + v] += dtaus[k + 1, v]
                for w in range(6):
                    d2[3 + v, 3 + w] += d2taus[k + 1, v, w]
            for v in range(6):
                dd[v] -= dtaus[k, v]
                for w in range(6):
                    d2[v, w] -= d2taus[k, v, w]
            base = 3 * k
            for v in range(9):
                grad[base + v] += wk * delta * dd[v]
                for w in range(9):
                    hess[base + v, base + w] += wk * (dd[v] * dd[w] + delta * d2[v, w])
    for j in range(n + 1):
        t0, t1, t2 = frames[j, 0, 2], frames[j, 1, 2], frames[j, 2, 2]
        c = load_weights[j]
        base = 3 * j
        grad[base] += c * (t1 * 1.0 - t2 * 0.0)
        grad[base + 1] += c * (t2 * 0.0 - t0 * 1.0)
        grad[base + 2] += c * (t0 * 0.0 - t1 * 0.0)
        t = (t0, t1, t2)
        for a in range(3):
            for b in range(3):
                ez_a = 1.0 if a == 2 else 0.0
                ez_b = 1.0 if b == 2 else 0.0
                value = 0.5 * (t[a] * ez_b + ez_a * t[b])
                if a == b:
                    value -= t2
                hess[base + a, base + b] += c * value
    return grad[3:].copy(), hess[3:, 3:].copy()


@njit(cache=True)
def energy(frames: np.ndarray, h: np.ndarray, stiffness: np.ndarray, rest: np.ndarray,
           load_weights: np.ndarray, warping: float) -> float:
    """Energy over B_ref / L (arguments as :func:`gradient_hessian`)."""
    n = h.shape[0]
    total = 0.0
    taus = np.empty(n)
    for e in range(n):
        ra, rb = frames[e], frames[e + 1]
        q10 = ra[0, 1] * rb[0, 0] + ra[1, 1] * rb[1, 0] + ra[2, 1] * rb[2, 0]
        q01 = ra[0, 0] * rb[0, 1] + ra[1, 0] * rb[1, 1] + ra[2, 0] * rb[2, 1]
        q21 = ra[0, 2] * rb[0, 1] + ra[1, 2] * rb[1, 1] + ra[2, 2] * rb[2, 1]
        q12 = ra[0, 1] * rb[0, 2] + ra[1, 1] * rb[1, 2] + ra[2, 1] * rb[2, 2]
        q02 = ra[0, 0] * rb[0, 2] + ra[1, 0] * rb[1, 2] + ra[2, 0] * rb[2, 2]
        q20 = ra[0, 2] * rb[0, 0] + ra[1, 2] * rb[1, 0] + ra[2, 2] * rb[2, 0]
        omega = (0.5 * (q21 - q12) / h[e], 0.5 * (q02 - q20) / h[e],
                 0.5 * (q10 - q01) / h[e])
        for k in range(3):
            m = omega[k] - rest[e, k]
            total += h[e] * stiffness[k] * m * m
        taus[e] = omega[2]
    total *= 0.5
    if warping:
        total += 0.5 * warping * taus[0] ** 2 / (0.5 * h[0])
        jumps = 0.0
        for k in range(n - 1):
            jumps += (taus[k + 1] - taus[k]) ** 2 / (0.5 * (h[k + 1] + h[k]))
        total += 0.5 * warping * jumps
    load = 0.0
    for j in range(n + 1):
        load += load_weights[j] * frames[j, 2, 2]
    return total + load


@njit(cache=True)
def _expm(v0: float, v1: float, v2: float) -> np.ndarray:
    """exp(v^) (Rodrigues), as :func:`.rod3d_energy.expm_so3`."""
    a2 = v0 * v0 + v1 * v1 + v2 * v2
    if a2 < 1e-8:
        c1 = 1.0 - a2 / 6.0 + a2 * a2 / 120.0
        c2 = 0.5 - a2 / 24.0 + a2 * a2 / 720.0
    else:
        a = np.sqrt(a2)
        c1 = np.sin(a) / a
        c2 = (1.0 - np.cos(a)) / (a * a)
    v = (v0, v1, v2)
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = c2 * (v[i] * v[j])
    diag = 1.0 - c2 * a2
    out[0, 0] += diag
    out[1, 1] += diag
    out[2, 2] += diag
    out[0, 1] -= c1 * v2
    out[0, 2] += c1 * v1
    out[1, 0] += c1 * v2
    out[1, 2] -= c1 * v0
    out[2, 0] -= c1 * v1
    out[2, 1] += c1 * v0
    return out


@njit(cache=True)
def rotate(frames: np.ndarray, free: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Frames 1..n turned by the world rotation vectors ``theta[free] = x`` (others 0)."""
    theta = np.zeros(free.shape[0])
    count = 0
    for i in range(free.shape[0]):
        if free[i]:
            theta[i] = x[count]
            count += 1
    out = frames.copy()
    for j in range(1, frames.shape[0]):
        b = 3 * (j - 1)
        rot = _expm(theta[b], theta[b + 1], theta[b + 2])
        for i in range(3):
            for k in range(3):
                out[j, i, k] = (rot[i, 0] * frames[j, 0, k] + rot[i, 1] * frames[j, 1, k]
                                + rot[i, 2] * frames[j, 2, k])
    return out


@njit(cache=True)
def upper_banded(hess: np.ndarray) -> np.ndarray:
    """Dense symmetric matrix -> LAPACK upper banded form with its actual bandwidth."""
    size = hess.shape[0]
    bw = 0
    for i in range(size):
        for j in range(size - 1, i + bw, -1):
            if hess[i, j] != 0.0:
                bw = j - i
                break
    ab = np.zeros((bw + 1, size))
    for k in range(bw + 1):
        for j in range(k, size):
            ab[bw - k, j] = hess[j - k, j]
    return ab
