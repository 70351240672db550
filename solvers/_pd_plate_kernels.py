"""Compiled (numba) kernels of the Projective Dynamics plate of :mod:`solvers.pd_plate`.

The plate's meshes have a few hundred triangles; the numpy path of one local/global iteration
(:meth:`solvers.pd_plate.GlobalStep.iterate`) costs about 0.65 ms at mesh_x = 20, nearly all
of it the overhead of some thirty numpy and scipy.sparse calls on small arrays, and a bundled
sweep takes hundreds of thousands of iterations. These kernels run the same iteration with
loops (the same formulas; the sums over a vertex's triangles and the triangular solves are
accumulated in another order, so results agree to round-off, not bit for bit):

* :func:`projection_force` — :func:`solvers.pd_plate.projection_force`, the local step (the
  polar factors of :func:`solvers.pd_plate.polar_factors`, same closed form) and its
  ``Σ w Aᵀ p``;
* :func:`iterate` — ``iterations`` whole local/global iterations of
  :meth:`solvers.pd_plate.GlobalStep.iterate`, the global step by the banded Cholesky factor
  of the same matrix (:func:`band_factor`, LAPACK's ``pbtrf`` through scipy, once per case)
  instead of the sparse LU.

numba is optional (the ``fast`` extra): without it :data:`AVAILABLE` is False and
:mod:`solvers.pd_plate` keeps its numpy path (the reference of the tests). :func:`set_enabled`
switches the kernels off (and back on) at run time; the environment variable
``PHYSVAL_NUMBA=0`` switches them off at import (the switch of :mod:`physval_data._numba`,
shared with the other kernels). Kernels are compiled on first use and cached (``cache=True``)
in ``__pycache__``.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from physval_data._numba import AVAILABLE, KernelSwitch, njit

__all__ = ["AVAILABLE", "band_factor", "enabled", "iterate", "projection_force",
           "set_enabled", "strain_stencil"]

_switch = KernelSwitch()
enabled = _switch.enabled
set_enabled = _switch.set_enabled


def strain_stencil(strain_op: sp.csr_matrix, triangles: np.ndarray) -> np.ndarray:
    """The coefficients ``G[t, v, c]`` of the strain operator (``F[:, c] = Σ_v G[t, v, c]
    x[tri[t, v]]``), shape (m, 3, 2), read from its sparse matrix (rows ``2t + c``). [1/m]"""
    m = len(triangles)
    rows = np.broadcast_to(2 * np.arange(m)[:, None, None] + np.arange(2)[None, None, :],
                           (m, 3, 2))
    cols = np.broadcast_to(triangles[:, :, None], (m, 3, 2))
    values = np.asarray(strain_op.tocsr()[rows.ravel(), cols.ravel()]).ravel()
    return np.ascontiguousarray(values.reshape(m, 3, 2))


def band_factor(matrix: sp.spmatrix) -> np.ndarray | None:
    """Banded Cholesky factor ``L`` (``L Lᵀ = matrix``) of the symmetric positive definite
    ``matrix`` by rows: ``rows[i, k] = L[i, i − b + k]`` (b the bandwidth; entries before
    column 0 are 0), shape (n, b + 1); or None if it is not positive definite (the caller
    then keeps the sparse LU)."""
    coo = sp.coo_matrix(matrix)
    n = matrix.shape[0]
    lower = coo.row >= coo.col
    band = int(np.max(coo.row[lower] - coo.col[lower])) if np.any(lower) else 0
    ab = np.zeros((band + 1, n))
    np.add.at(ab, (coo.row[lower] - coo.col[lower], coo.col[lower]), coo.data[lower])
    try:
        ab = sla.cholesky_banded(ab, lower=True)  # LAPACK storage ab[i - j, j] = L[i, j]
    except np.linalg.LinAlgError:
        return None
    rows = np.zeros((n, band + 1))
    for k in range(band + 1):
        i = np.arange(max(0, band - k), n)
        rows[i, k] = ab[band - k, i - band + k]
    return rows


@njit(cache=True)
def _local_step(y, triangles, stencil, weight, out):
    """Add ``Σ w Aᵀ P(A y)`` of the strain constraints to ``out`` (n, 3) (the closed form of
    :func:`solvers.pd_plate.polar_factors`)."""
    for t in range(triangles.shape[0]):
        i0, i1, i2 = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        a0, a1, a2 = stencil[t, 0, 0], stencil[t, 1, 0], stencil[t, 2, 0]
        b0, b1, b2 = stencil[t, 0, 1], stencil[t, 1, 1], stencil[t, 2, 1]
        # the two columns (f.x, f.y) of the deformation gradient
        fx0 = a0 * y[i0, 0] + a1 * y[i1, 0] + a2 * y[i2, 0]
        fx1 = a0 * y[i0, 1] + a1 * y[i1, 1] + a2 * y[i2, 1]
        fx2 = a0 * y[i0, 2] + a1 * y[i1, 2] + a2 * y[i2, 2]
        fy0 = b0 * y[i0, 0] + b1 * y[i1, 0] + b2 * y[i2, 0]
        fy1 = b0 * y[i0, 1] + b1 * y[i1, 1] + b2 * y[i2, 1]
        fy2 = b0 * y[i0, 2] + b1 * y[i1, 2] + b2 * y[i2, 2]
        c00 = fx0 * fx0 + fx1 * fx1 + fx2 * fx2
        c01 = fx0 * fy0 + fx1 * fy1 + fx2 * fy2
        c11 = fy0 * fy0 + fy1 * fy1 + fy2 * fy2
        sdet = math.sqrt(max(c00 * c11 - c01 * c01, 0.0))
        # √C = (C + √det I) / √(tr C + 2 √det), and w (√C)⁻¹ (two divisions per triangle)
        scale = 1.0 / math.sqrt(max(c00 + c11 + 2.0 * sdet, 1e-300))
        r00, r01, r11 = (c00 + sdet) * scale, c01 * scale, (c11 + sdet) * scale
        rdet = r00 * r11 - r01 * r01
        if not abs(rdet) > 1e-300:
            rdet = 1e-300
        w = weight[t] / rdet
        i00, i01, i11 = w * r11, -w * r01, w * r00
        # w R = w F (√C)⁻¹, scattered by Aᵀ
        px0, py0 = fx0 * i00 + fy0 * i01, fx0 * i01 + fy0 * i11
        px1, py1 = fx1 * i00 + fy1 * i01, fx1 * i01 + fy1 * i11
        px2, py2 = fx2 * i00 + fy2 * i01, fx2 * i01 + fy2 * i11
        out[i0, 0] += a0 * px0 + b0 * py0
        out[i0, 1] += a0 * px1 + b0 * py1
        out[i0, 2] += a0 * px2 + b0 * py2
        out[i1, 0] += a1 * px0 + b1 * py0
        out[i1, 1] += a1 * px1 + b1 * py1
        out[i1, 2] += a1 * px2 + b1 * py2
        out[i2, 0] += a2 * px0 + b2 * py0
        out[i2, 1] += a2 * px1 + b2 * py1
        out[i2, 2] += a2 * px2 + b2 * py2


@njit(cache=True)
def projection_force(y, triangles, stencil, weight):
    """``Σ w Aᵀ p`` of the local step at ``y`` (n, 3) (:func:`solvers.pd_plate.projection_force`).
    [N]"""
    out = np.zeros((y.shape[0], 3))
    _local_step(y, triangles, stencil, weight, out)
    return out


@njit(cache=True)
def _band_solve(rows, b):
    """Solve ``L Lᵀ x = b`` in place for the columns of b (n, 3), L by rows
    (:func:`band_factor`); both sweeps read L row by row."""
    n, width = rows.shape
    band = width - 1
    for i in range(n):  # forward: L z = b
        s0, s1, s2 = b[i, 0], b[i, 1], b[i, 2]
        for j in range(max(0, i - band), i):
            lij = rows[i, j - i + band]
            s0 -= lij * b[j, 0]
            s1 -= lij * b[j, 1]
            s2 -= lij * b[j, 2]
        d = rows[i, band]
        b[i, 0], b[i, 1], b[i, 2] = s0 / d, s1 / d, s2 / d
    for i in range(n - 1, -1, -1):  # backward: Lᵀ x = z, by columns of Lᵀ (rows of L)
        d = rows[i, band]
        x0, x1, x2 = b[i, 0] / d, b[i, 1] / d, b[i, 2] / d
        b[i, 0], b[i, 1], b[i, 2] = x0, x1, x2
        for j in range(max(0, i - band), i):
            lij = rows[i, j - i + band]
            b[j, 0] -= lij * x0
            b[j, 1] -= lij * x1
            b[j, 2] -= lij * x2


@njit(cache=True)
def iterate(y, triangles, stencil, weight, free, base, clamp_rhs, rows, iterations):
    """``iterations`` local/global iterations from ``y`` (n, 3), in place: the global step
    ``L Lᵀ y[free] = base[free] + (Σ w Aᵀ p)[free] − clamp_rhs`` (clamp_rhs (n_free, 3), the
    clamped vertices' part of the matrix times their positions; rows: :func:`band_factor`)."""
    nf = free.shape[0]
    rhs = np.empty((y.shape[0], 3))
    b = np.empty((nf, 3))
    for _ in range(iterations):
        rhs[:, :] = base
        _local_step(y, triangles, stencil, weight, rhs)
        for k in range(nf):
            for d in range(3):
                b[k, d] = rhs[free[k], d] - clamp_rhs[k, d]
        _band_solve(rows, b)
        for k in range(nf):
            for d in range(3):
                y[free[k], d] = b[k, d]
