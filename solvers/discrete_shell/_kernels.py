"""Compiled (numba) kernels of the discrete-shell Newton step: the free-dof Hessian data.

:func:`hessian_data` computes the per-triangle membrane blocks
(:func:`.membrane.membrane_hessian_blocks`) and the per-hinge bending blocks
(:func:`.bending.hinge_hessian_blocks`, with the forward-mode ``∇²θ`` of
:func:`.bending._theta_derivatives`) element by element, and adds each entry straight into
its slot of the fixed CSC pattern (:class:`.mesh.BlockPattern`), in the order
:meth:`.mesh.BlockPattern.matrix` sums them. The formulas and their operation order are those
of the numpy path, so the Hessian is the same to the last bit where the compiler keeps that
order (checked in ``tests/test_discrete_shell_hessians.py``); the numpy path builds the
(m, 9, 9) and (k, 12, 12) block arrays with dozens of temporaries and bins them with
``np.bincount``, which cost about half of a sweep's CPU. :func:`membrane_energy_density`,
:func:`membrane_gradient`, :func:`hinge_energy_terms` and :func:`hinge_gradient` do the same
for the energy and gradient (:mod:`.membrane` and :mod:`.bending` call them; the final sums
over elements stay numpy's, for the same bits); :func:`membrane_blocks` and
:func:`hinge_blocks` return the blocks as arrays, for the callers that assemble their own
matrices (the lateral threshold, the tilt path's buckling check, koiter-shell's membrane).

Measured (one Hessian at a mesh_x 20 / 40 equilibrium, load 5–7): numpy path 9–12 ms at
mesh_x 20; kernels 0.5 / 2.2 ms for the 393 / 1745 hinges, 0.08 / 0.35 ms for the membrane,
against 1.6 / 9.9 ms for SuperLU's factorisation of the result, which is now most of a Newton
step. Per report task see ``benchmarks/bench_shell_kernels.py`` and the README.

numba is optional (the ``fast`` extra): without it :data:`AVAILABLE` is False and the solver
keeps its numpy path. :func:`set_enabled` switches the kernels off (and back on) at run time,
e.g. to compare both paths in one process (``benchmarks/bench_discrete_shell.py``); the
environment variable ``PHYSVAL_NUMBA=0`` switches them off at import (as for
:mod:`solvers._friction_kernels`). Kernels are compiled on first use and cached
(``cache=True``) in ``__pycache__``.
"""

from __future__ import annotations

import math

import numpy as np

from physval_data._numba import AVAILABLE, KernelSwitch, njit

__all__ = ["AVAILABLE", "enabled", "hessian_data", "hinge_blocks", "hinge_energy_terms",
           "hinge_gradient", "membrane_blocks", "membrane_energy_density", "membrane_gradient",
           "set_enabled"]

_switch = KernelSwitch()
enabled = _switch.enabled
set_enabled = _switch.set_enabled


@njit(cache=True)
def _membrane_into(data, slots, x, triangles, grad_shape, volume, lam, mu):
    """Add the membrane blocks of :func:`.membrane.membrane_hessian_blocks` into ``data``."""
    f = np.empty((3, 2))
    s = np.empty((2, 2))
    gafc = np.empty((3, 3))
    gagb = np.empty((3, 3))
    fcfd = np.empty((3, 3))
    gsg = np.empty((3, 3))
    for t in range(triangles.shape[0]):
        gs = grad_shape[t]
        # F = Σ_a x_a ⊗ G_a, strain, S (as membrane._kinematics; sums in the order of a)
        for c in range(3):
            for j in range(2):
                acc = 0.0
                for a in range(3):
                    acc += x[triangles[t, a], c] * gs[a, j]
                f[c, j] = acc
        c00 = f[0, 0] * f[0, 0] + f[1, 0] * f[1, 0] + f[2, 0] * f[2, 0]
        c01 = f[0, 0] * f[0, 1] + f[1, 0] * f[1, 1] + f[2, 0] * f[2, 1]
        c11 = f[0, 1] * f[0, 1] + f[1, 1] * f[1, 1] + f[2, 1] * f[2, 1]
        e00, e01, e11 = 0.5 * (c00 - 1.0), 0.5 * c01, 0.5 * (c11 - 1.0)
        tr = e00 + e11
        s[0, 0] = 2.0 * mu * e00 + lam * tr
        s[0, 1] = 2.0 * mu * e01
        s[1, 0] = 2.0 * mu * e01
        s[1, 1] = 2.0 * mu * e11 + lam * tr
        for a in range(3):
            for c in range(3):
                gafc[a, c] = gs[a, 0] * f[c, 0] + gs[a, 1] * f[c, 1]
                gagb[a, c] = gs[a, 0] * gs[c, 0] + gs[a, 1] * gs[c, 1]
                fcfd[a, c] = f[a, 0] * f[c, 0] + f[a, 1] * f[c, 1]
                acc = 0.0
                for j in range(2):
                    for k in range(2):
                        acc += gs[a, j] * s[j, k] * gs[c, k]
                gsg[a, c] = acc
        vol = volume[t]
        base = 81 * t
        for a in range(3):
            for c in range(3):
                for b in range(3):
                    for d in range(3):
                        v = lam * gafc[a, c] * gafc[b, d]
                        v += mu * gagb[a, b] * fcfd[c, d]
                        v += mu * gafc[a, d] * gafc[b, c]
                        if c == d:
                            v += gsg[a, b]
                        v *= vol
                        data[slots[base + 9 * (3 * a + c) + 3 * b + d]] += v


@njit(cache=True)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _cross3(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _hinges_into(data, slots, offset, x, hinges, coef, theta_rest, current_length):
    """Add the hinge blocks of :func:`.bending.hinge_hessian_blocks` into ``data``."""
    p = np.empty((4, 3))
    e, u, w, r2, r3 = (np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3))
    n1, n2, m1, m2, ehat, t1, t2 = (np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                                    np.empty(3), np.empty(3), np.empty(3))
    dv = np.zeros((4, 3))
    de, du, dw, dr2, dr3 = (np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3))
    dn1, dn2, dm1, dm2, dehat = (np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                                 np.empty(3))
    g = np.empty(12)
    hd = np.empty((12, 12))  # [direction, local dof]
    gf = np.zeros(12)
    for k in range(hinges.shape[0]):
        for v in range(4):
            for c in range(3):
                p[v, c] = x[hinges[k, v], c]
        for c in range(3):
            e[c] = p[1, c] - p[0, c]
            u[c] = p[2, c] - p[0, c]
            w[c] = p[3, c] - p[1, c]
            r2[c] = p[2, c] - p[1, c]
            r3[c] = p[3, c] - p[0, c]
        _cross3(e, u, n1)
        _cross3(w, e, n2)
        q1, q2 = _dot3(n1, n1), _dot3(n2, n2)
        i1, i2 = 1.0 / q1, 1.0 / q2
        for c in range(3):
            m1[c] = i1 * n1[c]
            m2[c] = i2 * n2[c]
        le = math.sqrt(_dot3(e, e))
        il = 1.0 / le
        for c in range(3):
            ehat[c] = il * e[c]
        _cross3(n1, n2, t1)
        theta = math.atan2(_dot3(t1, ehat), _dot3(n1, n2))
        a2, a3, b2, b3 = _dot3(r2, ehat), _dot3(w, ehat), _dot3(u, ehat), _dot3(r3, ehat)
        for c in range(3):
            g[6 + c] = -le * m1[c]
            g[9 + c] = -le * m2[c]
            g[c] = -(a2 * m1[c] + a3 * m2[c])
            g[3 + c] = b2 * m1[c] + b3 * m2[c]
        for j in range(12):
            dv[:, :] = 0.0
            dv[j // 3, j % 3] = 1.0
            for c in range(3):
                de[c] = dv[1, c] - dv[0, c]
                du[c] = dv[2, c] - dv[0, c]
                dw[c] = dv[3, c] - dv[1, c]
                dr2[c] = dv[2, c] - dv[1, c]
                dr3[c] = dv[3, c] - dv[0, c]
            _cross3(de, u, t1)
            _cross3(e, du, t2)
            for c in range(3):
                dn1[c] = t1[c] + t2[c]
            _cross3(dw, e, t1)
            _cross3(w, de, t2)
            for c in range(3):
                dn2[c] = t1[c] + t2[c]
            s1 = 2.0 * _dot3(n1, dn1) / q1
            s2 = 2.0 * _dot3(n2, dn2) / q2
            for c in range(3):
                dm1[c] = dn1[c] / q1 - m1[c] * s1
                dm2[c] = dn2[c] / q2 - m2[c] * s2
            dle = _dot3(ehat, de)
            for c in range(3):
                dehat[c] = (de[c] - ehat[c] * dle) / le
            da2 = _dot3(dr2, ehat) + _dot3(r2, dehat)
            da3 = _dot3(dw, ehat) + _dot3(w, dehat)
            db2 = _dot3(du, ehat) + _dot3(u, dehat)
            db3 = _dot3(dr3, ehat) + _dot3(r3, dehat)
            for c in range(3):
                hd[j, 6 + c] = -dle * m1[c] - le * dm1[c]
                hd[j, 9 + c] = -dle * m2[c] - le * dm2[c]
                hd[j, c] = -(da2 * m1[c] + a2 * dm1[c] + da3 * m2[c] + a3 * dm2[c])
                hd[j, 3 + c] = db2 * m1[c] + b2 * dm1[c] + db3 * m2[c] + b3 * dm2[c]
        dth = theta - theta_rest[k]
        ck = coef[k]
        if current_length:
            ex = x[hinges[k, 1], 0] - x[hinges[k, 0], 0]
            ey = x[hinges[k, 1], 1] - x[hinges[k, 0], 1]
            ez = x[hinges[k, 1], 2] - x[hinges[k, 0], 2]
            fl = ex * ex + ey * ey + ez * ez
            scale = 2.0 * ck * fl
            cross_scale = 2.0 * ck * dth
            length_scale = ck * (dth * dth)
            gf[3], gf[4], gf[5] = 2.0 * ex, 2.0 * ey, 2.0 * ez
            gf[0], gf[1], gf[2] = -gf[3], -gf[4], -gf[5]
        else:
            scale = 2.0 * ck
        base = offset + 144 * k
        # the block is symmetric bit for bit (every term is), so each entry is computed once
        # and added into both of its slots; a slot gets one entry per hinge, so the order of
        # the additions into it is the numpy path's (hinge by hinge)
        for i in range(12):
            for j in range(i, 12):
                hth = 0.5 * (hd[i, j] + hd[j, i])  # hd[i, j] = ∂(∇θ)_j/∂x_i; symmetrised
                v = g[i] * g[j] + dth * hth
                v *= scale
                if current_length:
                    v += cross_scale * (gf[i] * g[j] + gf[j] * g[i])
                    if j < 6 and i % 3 == j % 3:  # ∇²(l²): 2 I on (0, 0), (1, 1), −2 I across
                        v += length_scale * (2.0 if i == j else -2.0)
                data[slots[base + 12 * i + j]] += v
                if j != i:
                    data[slots[base + 12 * j + i]] += v


@njit(cache=True)
def _strain_stress(x, tri, gs, lam, mu, f):
    """F (into ``f``), the Green strain (e00, e01, e11), tr E and S as membrane._kinematics."""
    for c in range(3):
        for j in range(2):
            acc = 0.0
            for a in range(3):
                acc += x[tri[a], c] * gs[a, j]
            f[c, j] = acc
    c00 = f[0, 0] * f[0, 0] + f[1, 0] * f[1, 0] + f[2, 0] * f[2, 0]
    c01 = f[0, 0] * f[0, 1] + f[1, 0] * f[1, 1] + f[2, 0] * f[2, 1]
    c11 = f[0, 1] * f[0, 1] + f[1, 1] * f[1, 1] + f[2, 1] * f[2, 1]
    e00, e01, e11 = 0.5 * (c00 - 1.0), 0.5 * c01, 0.5 * (c11 - 1.0)
    tr = e00 + e11
    return e00, e01, e11, tr


@njit(cache=True)
def _membrane_energy_density(x, triangles, grad_shape, lam, mu):
    """Per-triangle ``Ψ / (h A₀)`` of :func:`.membrane.membrane_energy`, shape (m,). [Pa]"""
    m = triangles.shape[0]
    psi = np.empty(m)
    f = np.empty((3, 2))
    for t in range(m):
        e00, e01, e11, tr = _strain_stress(x, triangles[t], grad_shape[t], lam, mu, f)
        psi[t] = 0.5 * lam * tr**2 + mu * (e00 * e00 + e01 * e01 + e01 * e01 + e11 * e11)
    return psi


@njit(cache=True)
def _membrane_gradient(x, triangles, grad_shape, volume, lam, mu):
    """Gradient of the membrane energy as :func:`.membrane.membrane_gradient`, (n, 3). [N]"""
    g = np.zeros(x.shape)
    f = np.empty((3, 2))
    s = np.empty((2, 2))
    pk = np.empty((3, 2))
    for t in range(triangles.shape[0]):
        gs = grad_shape[t]
        e00, e01, e11, tr = _strain_stress(x, triangles[t], gs, lam, mu, f)
        s[0, 0] = 2.0 * mu * e00 + lam * tr
        s[0, 1] = 2.0 * mu * e01
        s[1, 0] = 2.0 * mu * e01
        s[1, 1] = 2.0 * mu * e11 + lam * tr
        for c in range(3):
            for j in range(2):
                pk[c, j] = f[c, 0] * s[0, j] + f[c, 1] * s[1, j]
        vol = volume[t]
        for a in range(3):
            for c in range(3):
                g[triangles[t, a], c] += vol * (pk[c, 0] * gs[a, 0] + pk[c, 1] * gs[a, 1])
    return g


@njit(cache=True)
def _hinge_energy_terms(x, hinges, coef, theta_rest, current_length):
    """Per-hinge energy ``c w (θ − θ̄)²`` of :func:`.bending.bending_energy`, (k,). [J]"""
    nh = hinges.shape[0]
    out = np.empty(nh)
    e, u, w, n1, n2, t1 = (np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                           np.empty(3))
    for k in range(nh):
        i0, i1, i2, i3 = hinges[k, 0], hinges[k, 1], hinges[k, 2], hinges[k, 3]
        for c in range(3):
            e[c] = x[i1, c] - x[i0, c]
            u[c] = x[i2, c] - x[i0, c]
            w[c] = x[i0, c] - x[i1, c]
            t1[c] = x[i3, c] - x[i1, c]
        _cross3(e, u, n1)
        _cross3(w, t1, n2)
        _cross3(n1, n2, u)
        ee = _dot3(e, e)
        dth = math.atan2(_dot3(u, e) / math.sqrt(ee), _dot3(n1, n2)) - theta_rest[k]
        v = coef[k] * dth**2
        if current_length:
            v = v * ee
        out[k] = v
    return out


@njit(cache=True)
def _hinge_gradient(x, hinges, coef, theta_rest, current_length):
    """Gradient of the hinge energy as :func:`.bending.bending_gradient`, (n, 3). [N]"""
    g = np.zeros(x.shape)
    p = np.empty((4, 3))
    e, u, w, r2, r3 = (np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3))
    n1, n2, m1, m2, ehat, t1 = (np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                                np.empty(3), np.empty(3))
    gl = np.empty((4, 3))
    for k in range(hinges.shape[0]):
        for v in range(4):
            for c in range(3):
                p[v, c] = x[hinges[k, v], c]
        for c in range(3):
            e[c] = p[1, c] - p[0, c]
            u[c] = p[2, c] - p[0, c]
            w[c] = p[3, c] - p[1, c]
            r2[c] = p[2, c] - p[1, c]
            r3[c] = p[3, c] - p[0, c]
        _cross3(e, u, n1)
        _cross3(w, e, n2)
        i1, i2 = 1.0 / _dot3(n1, n1), 1.0 / _dot3(n2, n2)
        for c in range(3):
            m1[c] = i1 * n1[c]
            m2[c] = i2 * n2[c]
        le = math.sqrt(_dot3(e, e))
        il = 1.0 / le
        for c in range(3):
            ehat[c] = il * e[c]
        _cross3(n1, n2, t1)
        dth = math.atan2(_dot3(t1, ehat), _dot3(n1, n2)) - theta_rest[k]
        a2, a3, b2, b3 = _dot3(r2, ehat), _dot3(w, ehat), _dot3(u, ehat), _dot3(r3, ehat)
        ck = coef[k]
        if current_length:
            ex, ey, ez = p[1, 0] - p[0, 0], p[1, 1] - p[0, 1], p[1, 2] - p[0, 2]
            s = 2.0 * ck * (ex * ex + ey * ey + ez * ez) * dth
        else:
            s = 2.0 * ck * dth
        for c in range(3):
            gl[2, c] = s * (-le * m1[c])
            gl[3, c] = s * (-le * m2[c])
            gl[0, c] = s * -(a2 * m1[c] + a3 * m2[c])
            gl[1, c] = s * (b2 * m1[c] + b3 * m2[c])
        if current_length:
            sw = ck * dth**2
            for c in range(3):
                gw = sw * 2.0 * (p[1, c] - p[0, c])
                gl[1, c] += gw
                gl[0, c] -= gw
        for v in range(4):
            for c in range(3):
                g[hinges[k, v], c] += gl[v, c]
    return g


def _i(a) -> np.ndarray:
    """Index array as the kernels are compiled for (C-contiguous int64; no copy if it is)."""
    return np.ascontiguousarray(a, dtype=np.int64)


def _f(a) -> np.ndarray:
    """Float array as the kernels are compiled for (C-contiguous float64)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def membrane_energy_density(model, x: np.ndarray) -> np.ndarray:
    """Per-triangle ``Ψ / (h A₀)`` of :func:`.membrane.membrane_energy`, shape (m,). [Pa]"""
    return _membrane_energy_density(_f(x), _i(model.triangles), _f(model.grad_shape),
                                    float(model.lam), float(model.mu))


def membrane_gradient(model, x: np.ndarray) -> np.ndarray:
    """Gradient of the membrane energy as :func:`.membrane.membrane_gradient`, (n, 3). [N]"""
    return _membrane_gradient(_f(x), _i(model.triangles), _f(model.grad_shape),
                              _f(model.volume), float(model.lam), float(model.mu))


def hinge_energy_terms(model, x: np.ndarray) -> np.ndarray:
    """Per-hinge energy ``c w (θ − θ̄)²`` of :func:`.bending.bending_energy`, (k,). [J]"""
    return _hinge_energy_terms(_f(x), _i(model.hinges), _f(model.coef), _f(model.theta_rest),
                               bool(model.current_length))


def hinge_gradient(model, x: np.ndarray) -> np.ndarray:
    """Gradient of the hinge energy as :func:`.bending.bending_gradient`, (n, 3). [N]"""
    return _hinge_gradient(_f(x), _i(model.hinges), _f(model.coef), _f(model.theta_rest),
                           bool(model.current_length))


def membrane_blocks(model, x: np.ndarray) -> np.ndarray:
    """Per-triangle blocks (m, 9, 9) of :func:`.membrane.membrane_hessian_blocks`, the same
    bits (each entry is ``0 + v``). [N/m]"""
    m = len(model.triangles)
    data = np.zeros(81 * m + 1)
    _membrane_into(data, np.arange(81 * m), _f(x), _i(model.triangles), _f(model.grad_shape),
                   _f(model.volume), float(model.lam), float(model.mu))
    return data[:-1].reshape(m, 9, 9)


def hinge_blocks(model, x: np.ndarray) -> np.ndarray:
    """Per-hinge blocks (k, 12, 12) of :func:`.bending.hinge_hessian_blocks`, the same bits.
    [N/m]"""
    k = len(model.hinges)
    data = np.zeros(144 * k + 1)
    _hinges_into(data, np.arange(144 * k), 0, _f(x), _i(model.hinges), _f(model.coef),
                 _f(model.theta_rest), bool(model.current_length))
    return data[:-1].reshape(k, 12, 12)


def hessian_data(pattern, membrane, bending, x: np.ndarray) -> np.ndarray:
    """Data array (nnz,) of the free-dof Hessian ``pattern.matrix([membrane blocks, hinge
    blocks])`` (``bending`` None: the membrane blocks only). [N/m]

    Parameters
    ----------
    pattern : .mesh.BlockPattern
        Built on (triangles, hinges) in that order.
    membrane : .membrane.MembraneModel
    bending : .bending.HingeModel or None
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    """
    data = np.zeros(pattern.nnz + 1)
    x, slots = _f(x), _i(pattern.slots)
    _membrane_into(data, slots, x, _i(membrane.triangles), _f(membrane.grad_shape),
                   _f(membrane.volume), float(membrane.lam), float(membrane.mu))
    if bending is not None:
        _hinges_into(data, slots, 81 * len(membrane.triangles), x, _i(bending.hinges),
                     _f(bending.coef), _f(bending.theta_rest), bool(bending.current_length))
    return data[:-1]
