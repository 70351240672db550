"""Compiled (numba) kernels of the discrete elastic rod of :mod:`solvers.der_energy`.

At the resolutions of the cantilever campaign (n = 5..100 vertices) one call of the numpy
:func:`~solvers.der_energy.elastic_gradient` costs about 1 ms, nearly all of it the overhead of
some hundred numpy calls on arrays of a few hundred numbers. These kernels compute the same
quantities with loops over the edges and interior vertices (the same formulas, in the same
order of operations per vertex; only the sums over vertices are accumulated in another order,
so results agree to round-off, not bit for bit):

* :func:`frames` — the transported reference frames and reference twist of
  :func:`~solvers.der_energy.frames_of`;
* :func:`energy` — :func:`~solvers.der_energy.elastic_energy`;
* :func:`gradient` — :func:`~solvers.der_energy.elastic_gradient` for a batch of states;
* :func:`banded_hessian` — :func:`~solvers.der_energy.elastic_hessian`, the coloured central
  differences of the gradient, each perturbed state evaluated only on the stencils it moves;
* :func:`retract` — :func:`solvers.der_stepper._retract`, the curvilinear update.

numba is optional (the ``fast`` extra): without it :data:`AVAILABLE` is False and
:mod:`solvers.der_energy` keeps its numpy path. :func:`set_enabled` switches the kernels off (and
back on) at run time; the environment variable ``PHYSVAL_NUMBA=0`` switches them off at import
(the switch of :mod:`physval_data._numba`, shared with the other kernels). Kernels are compiled
on first use (about 11–14 s of CPU for all) and cached (``cache=True``) in ``__pycache__``.
"""

from __future__ import annotations

import math

import numpy as np

from physval_data._numba import AVAILABLE, KernelSwitch, njit

__all__ = ["AVAILABLE", "banded_hessian", "enabled", "energy", "frames", "gradient", "retract",
           "set_enabled"]

_switch = KernelSwitch()
enabled = _switch.enabled
set_enabled = _switch.set_enabled


@njit(cache=True)
def _kinematics(q, f_t, f_u, f_ref, length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist,
                edges):
    """Fill the per-edge and per-vertex arrays of :func:`solvers.der_energy.kinematics`, on the
    edges flagged in ``edges`` and the interior vertices next to them (all: ``edges`` True)."""
    ne = f_t.shape[0]
    for j in range(ne):
        if not edges[j]:
            continue
        e0 = q[4 * j + 4] - q[4 * j]
        e1 = q[4 * j + 5] - q[4 * j + 1]
        e2 = q[4 * j + 6] - q[4 * j + 2]
        ln = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        length[j] = ln
        t0, t1, t2 = e0 / ln, e1 / ln, e2 / ln
        t[j, 0], t[j, 1], t[j, 2] = t0, t1, t2
        # parallel transport of the stored u from the stored tangent to t
        a0, a1, a2 = f_t[j, 0], f_t[j, 1], f_t[j, 2]
        w0, w1, w2 = f_u[j, 0], f_u[j, 1], f_u[j, 2]
        b0 = a1 * t2 - a2 * t1
        b1 = a2 * t0 - a0 * t2
        b2 = a0 * t1 - a1 * t0
        c = a0 * t0 + a1 * t1 + a2 * t2
        bu = (b0 * w0 + b1 * w1 + b2 * w2) / (1.0 + c)
        p0 = c * w0 + (b1 * w2 - b2 * w1) + b0 * bu
        p1 = c * w1 + (b2 * w0 - b0 * w2) + b1 * bu
        p2 = c * w2 + (b0 * w1 - b1 * w0) + b2 * bu
        pt = p0 * t0 + p1 * t1 + p2 * t2
        p0 -= t0 * pt
        p1 -= t1 * pt
        p2 -= t2 * pt
        pn = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
        p0, p1, p2 = p0 / pn, p1 / pn, p2 / pn
        u[j, 0], u[j, 1], u[j, 2] = p0, p1, p2
        v0 = t1 * p2 - t2 * p1
        v1 = t2 * p0 - t0 * p2
        v2 = t0 * p1 - t1 * p0
        th = q[4 * j + 3]
        cs, sn = math.cos(th), math.sin(th)
        m1[j, 0] = cs * p0 + sn * v0
        m1[j, 1] = cs * p1 + sn * v1
        m1[j, 2] = cs * p2 + sn * v2
        m2[j, 0] = -sn * p0 + cs * v0
        m2[j, 1] = -sn * p1 + cs * v1
        m2[j, 2] = -sn * p2 + cs * v2
    for i in range(ne - 1):
        if not (edges[i] or edges[i + 1]):
            continue
        a0, a1, a2 = t[i, 0], t[i, 1], t[i, 2]
        f0, f1, f2 = t[i + 1, 0], t[i + 1, 1], t[i + 1, 2]
        cr0 = a1 * f2 - a2 * f1
        cr1 = a2 * f0 - a0 * f2
        cr2 = a0 * f1 - a1 * f0
        c = a0 * f0 + a1 * f1 + a2 * f2
        den = 1.0 + c
        k0, k1, k2 = 2.0 * cr0 / den, 2.0 * cr1 / den, 2.0 * cr2 / den
        kb[i, 0], kb[i, 1], kb[i, 2] = k0, k1, k2
        kappa1[i] = 0.5 * (k0 * (m2[i, 0] + m2[i + 1, 0]) + k1 * (m2[i, 1] + m2[i + 1, 1])
                           + k2 * (m2[i, 2] + m2[i + 1, 2]))
        kappa2[i] = -0.5 * (k0 * (m1[i, 0] + m1[i + 1, 0]) + k1 * (m1[i, 1] + m1[i + 1, 1])
                            + k2 * (m1[i, 2] + m1[i + 1, 2]))
        # u of edge i space-transported to edge i+1, rotated by the stored reference twist
        w0, w1, w2 = u[i, 0], u[i, 1], u[i, 2]
        bu = (cr0 * w0 + cr1 * w1 + cr2 * w2) / den
        p0 = c * w0 + (cr1 * w2 - cr2 * w1) + cr0 * bu
        p1 = c * w1 + (cr2 * w0 - cr0 * w2) + cr1 * bu
        p2 = c * w2 + (cr0 * w1 - cr1 * w0) + cr2 * bu
        ca, sa = math.cos(f_ref[i]), math.sin(f_ref[i])
        ap = (f0 * p0 + f1 * p1 + f2 * p2) * (1.0 - ca)
        r0 = p0 * ca + (f1 * p2 - f2 * p1) * sa + f0 * ap
        r1 = p1 * ca + (f2 * p0 - f0 * p2) * sa + f1 * ap
        r2 = p2 * ca + (f0 * p1 - f1 * p0) * sa + f2 * ap
        g0, g1, g2 = u[i + 1, 0], u[i + 1, 1], u[i + 1, 2]
        s = (r1 * g2 - r2 * g1) * f0 + (r2 * g0 - r0 * g2) * f1 + (r0 * g1 - r1 * g0) * f2
        cc = r0 * g0 + r1 * g1 + r2 * g2
        ref_twist[i] = f_ref[i] + math.atan2(s, cc)
        twist[i] = q[4 * i + 7] - q[4 * i + 3] + ref_twist[i]


@njit(cache=True)
def _kinematics_buffers(ne):
    """Empty per-edge and per-vertex arrays of :func:`_kinematics` for ``ne`` edges: length,
    t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist."""
    return (np.empty(ne), np.empty((ne, 3)), np.empty((ne, 3)), np.empty((ne, 3)),
            np.empty((ne, 3)), np.empty((ne - 1, 3)), np.empty(ne - 1), np.empty(ne - 1),
            np.empty(ne - 1), np.empty(ne - 1))


@njit(cache=True)
def frames(q, f_t, f_u, f_ref):
    """Tangents, reference directors u and reference twist of ``q`` (``frames_of``)."""
    ne = f_t.shape[0]
    length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist = _kinematics_buffers(ne)
    _kinematics(q, f_t, f_u, f_ref, length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist,
                np.ones(ne, dtype=np.bool_))
    return t, u, ref_twist


@njit(cache=True)
def energy(q, f_t, f_u, f_ref, rest, vor, kbar, bend, twist_rig, stretch):
    """Elastic energy ``E_s + E_b + E_t`` of one state. [J]"""
    ne = f_t.shape[0]
    length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist = _kinematics_buffers(ne)
    _kinematics(q, f_t, f_u, f_ref, length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist,
                np.ones(ne, dtype=np.bool_))
    e_s = 0.0
    for j in range(ne):
        strain = length[j] / rest[j] - 1.0
        e_s += strain**2 * rest[j]
    e_b = 0.0
    e_t = 0.0
    for i in range(ne - 1):
        d1 = kappa1[i] - kbar[i]
        e_b += (d1**2 + kappa2[i] ** 2) / vor[i]
        e_t += twist[i] ** 2 / vor[i]
    return 0.5 * stretch * e_s + 0.5 * bend * e_b + 0.5 * twist_rig * e_t


@njit(cache=True)
def _gradient_row(q, edges, f_t, f_u, f_ref, rest, vor, kbar, bend, twist_rig, stretch, length, t,
                  u, m1, m2, kb, kappa1, kappa2, ref_twist, twist, g_edge, g):
    """Write into ``g`` the part of ``∂E/∂q`` from the stencils touching the flagged ``edges``
    (the stretching of those edges, the bending and twisting of the vertices next to them):
    the whole gradient when all are flagged. The kinematics arrays are updated on those
    stencils only, so on the others they must hold a state that differs from ``q`` only on
    DOFs of flagged edges."""
    ne = edges.size
    _kinematics(q, f_t, f_u, f_ref, length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist,
                twist, edges)
    g[:] = 0.0
    for j in range(ne):
        if not edges[j]:
            g_edge[j, 0] = g_edge[j, 1] = g_edge[j, 2] = 0.0
            continue
        a = stretch * (length[j] / rest[j] - 1.0)
        for d in range(3):
            g_edge[j, d] = a * t[j, d]
    for i in range(ne - 1):
        if not (edges[i] or edges[i + 1]):
            continue
        chi = 1.0 + (t[i, 0] * t[i + 1, 0] + t[i, 1] * t[i + 1, 1] + t[i, 2] * t[i + 1, 2])
        a1 = bend * (kappa1[i] - kbar[i]) / vor[i]
        a2 = bend * kappa2[i] / vor[i]
        b = twist_rig * twist[i] / vor[i]
        k1, k2 = kappa1[i], kappa2[i]
        le, lf = length[i], length[i + 1]
        te0, te1, te2 = t[i, 0], t[i, 1], t[i, 2]
        tf0, tf1, tf2 = t[i + 1, 0], t[i + 1, 1], t[i + 1, 2]
        tt0, tt1, tt2 = (te0 + tf0) / chi, (te1 + tf1) / chi, (te2 + tf2) / chi
        d10 = (m1[i, 0] + m1[i + 1, 0]) / chi
        d11 = (m1[i, 1] + m1[i + 1, 1]) / chi
        d12 = (m1[i, 2] + m1[i + 1, 2]) / chi
        d20 = (m2[i, 0] + m2[i + 1, 0]) / chi
        d21 = (m2[i, 1] + m2[i + 1, 1]) / chi
        d22 = (m2[i, 2] + m2[i + 1, 2]) / chi
        # tf × td2, tf × td1, te × td2, te × td1
        x20 = tf1 * d22 - tf2 * d21
        x21 = tf2 * d20 - tf0 * d22
        x22 = tf0 * d21 - tf1 * d20
        x10 = tf1 * d12 - tf2 * d11
        x11 = tf2 * d10 - tf0 * d12
        x12 = tf0 * d11 - tf1 * d10
        y20 = te1 * d22 - te2 * d21
        y21 = te2 * d20 - te0 * d22
        y22 = te0 * d21 - te1 * d20
        y10 = te1 * d12 - te2 * d11
        y11 = te2 * d10 - te0 * d12
        y12 = te0 * d11 - te1 * d10
        hb = 0.5 * b
        g_edge[i, 0] += (a1 * (-k1 * tt0 + x20) + a2 * (-k2 * tt0 - x10) + hb * kb[i, 0]) / le
        g_edge[i, 1] += (a1 * (-k1 * tt1 + x21) + a2 * (-k2 * tt1 - x11) + hb * kb[i, 1]) / le
        g_edge[i, 2] += (a1 * (-k1 * tt2 + x22) + a2 * (-k2 * tt2 - x12) + hb * kb[i, 2]) / le
        g_edge[i + 1, 0] += (a1 * (-k1 * tt0 - y20) + a2 * (-k2 * tt0 + y10)
                             + hb * kb[i, 0]) / lf
        g_edge[i + 1, 1] += (a1 * (-k1 * tt1 - y21) + a2 * (-k2 * tt1 + y11)
                             + hb * kb[i, 1]) / lf
        g_edge[i + 1, 2] += (a1 * (-k1 * tt2 - y22) + a2 * (-k2 * tt2 + y12)
                             + hb * kb[i, 2]) / lf
        h0, h1, h2 = 0.5 * kb[i, 0], 0.5 * kb[i, 1], 0.5 * kb[i, 2]
        g[4 * i + 3] -= (a1 * (h0 * m1[i, 0] + h1 * m1[i, 1] + h2 * m1[i, 2])
                         + a2 * (h0 * m2[i, 0] + h1 * m2[i, 1] + h2 * m2[i, 2]) + b)
        g[4 * i + 7] -= (a1 * (h0 * m1[i + 1, 0] + h1 * m1[i + 1, 1] + h2 * m1[i + 1, 2])
                         + a2 * (h0 * m2[i + 1, 0] + h1 * m2[i + 1, 1] + h2 * m2[i + 1, 2])
                         - b)
    for j in range(ne):
        if not (edges[j] or (j > 0 and edges[j - 1]) or (j + 1 < ne and edges[j + 1])):
            continue
        for d in range(3):
            g[4 * j + d] -= g_edge[j, d]
            g[4 * j + 4 + d] += g_edge[j, d]


@njit(cache=True)
def gradient(batch, f_t, f_u, f_ref, rest, vor, kbar, bend, twist_rig, stretch):
    """``∂E/∂q`` of each row of ``batch`` (shape (m, 4n-1)), same shape."""
    m, size = batch.shape
    ne = f_t.shape[0]
    out = np.zeros((m, size))
    length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist = _kinematics_buffers(ne)
    g_edge = np.empty((ne, 3))
    edges = np.ones(ne, dtype=np.bool_)
    for r in range(m):
        _gradient_row(batch[r], edges, f_t, f_u, f_ref, rest, vor, kbar, bend, twist_rig,
                      stretch, length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist,
                      g_edge, out[r])
    return out


@njit(cache=True)
def banded_hessian(q, steps, free_start, w, f_t, f_u, f_ref, rest, vor, kbar, bend, twist_rig,
                   stretch):
    """:func:`solvers.der_energy.banded_hessian` of the elastic gradient: coloured central
    differences along ``2 w + 1`` compound directions, symmetrised, in lower banded storage.

    A compound direction moves one DOF in ``2 w + 1``: the stencils that touch none of them
    (about half) give the same gradient at ``q ± h`` and cancel in the difference, so only the
    others are evaluated (:func:`_gradient_row` with flagged edges). Mathematically the same
    differences as with whole gradients; they agree to round-off.
    """
    size = q.size
    nf = size - free_start
    ne = f_t.shape[0]
    ncol = 2 * w + 1
    length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist = _kinematics_buffers(ne)
    edges = np.ones(ne, dtype=np.bool_)
    _kinematics(q, f_t, f_u, f_ref, length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist,
                edges)
    base_length, base_t, base_u = length.copy(), t.copy(), u.copy()
    base_m1, base_m2 = m1.copy(), m2.copy()
    g_edge = np.empty((ne, 3))
    g_plus = np.empty(size)
    g_minus = np.empty(size)
    shifted = q.copy()
    cols = np.zeros((nf, ncol))  # cols[j, w + d] = H[j + d, j]
    for c in range(min(ncol, nf)):
        edges[:] = False
        for j in range(c, nf, ncol):
            k = free_start + j
            e = k // 4  # k is a coordinate of vertex e (edges e - 1, e) or the angle of edge e
            if e < ne:
                edges[e] = True
            if k % 4 != 3 and e > 0:
                edges[e - 1] = True
        for j in range(c, nf, ncol):
            shifted[free_start + j] = q[free_start + j] + steps[free_start + j]
        _gradient_row(shifted, edges, f_t, f_u, f_ref, rest, vor, kbar, bend, twist_rig, stretch,
                      length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist, g_edge, g_plus)
        for j in range(c, nf, ncol):
            shifted[free_start + j] = q[free_start + j] - steps[free_start + j]
        _gradient_row(shifted, edges, f_t, f_u, f_ref, rest, vor, kbar, bend, twist_rig, stretch,
                      length, t, u, m1, m2, kb, kappa1, kappa2, ref_twist, twist, g_edge,
                      g_minus)
        for j in range(c, nf, ncol):
            shifted[free_start + j] = q[free_start + j]
        for j in range(ne):  # back to the kinematics of q on the edges moved
            if edges[j]:
                length[j] = base_length[j]
                for d in range(3):
                    t[j, d] = base_t[j, d]
                    u[j, d] = base_u[j, d]
                    m1[j, d] = base_m1[j, d]
                    m2[j, d] = base_m2[j, d]
        for j in range(c, nf, ncol):
            two_h = 2.0 * steps[free_start + j]
            for o in range(ncol):
                row = j + o - w
                if 0 <= row < nf:
                    cols[j, o] = (g_plus[free_start + row] - g_minus[free_start + row]) / two_h
    ab = np.zeros((w + 1, nf))
    for d in range(w + 1):
        for j in range(nf - d):
            ab[d, j] = 0.5 * (cols[j, w + d] + cols[j + d, w - d])
    return ab


@njit(cache=True)
def retract(q, step, alpha):
    """:func:`solvers.der_stepper._retract`: ``q + α step`` with the edges' second-order stretch
    removed, positions rebuilt from the clamped vertex ``x₁``."""
    size = q.size
    n = (size + 1) // 4
    out = q + alpha * step
    a0, a1, a2 = 0.0, 0.0, 0.0
    for j in range(1, n - 1):
        e = np.empty(3)
        de = np.empty(3)
        for d in range(3):
            e[d] = q[4 * j + 4 + d] - q[4 * j + d]
            de[d] = alpha * step[4 * j + 4 + d] - alpha * step[4 * j + d]
        length = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        m0, m1, m2 = e[0] + de[0], e[1] + de[1], e[2] + de[2]
        new_len = length + (e[0] * de[0] + e[1] * de[1] + e[2] * de[2]) / length
        scale = new_len / math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        a0 += m0 * scale
        a1 += m1 * scale
        a2 += m2 * scale
        out[4 * j + 4] = q[4] + a0
        out[4 * j + 5] = q[5] + a1
        out[4 * j + 6] = q[6] + a2
    for d in range(3):
        out[d] = q[d]
        out[4 + d] = q[4 + d]
    return out
