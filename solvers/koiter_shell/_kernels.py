"""Compiled (numba) kernels of the discrete Koiter bending energy: energy, gradient, Hessian.

Face by face, with the formulas and the operation order of the numpy path of
:mod:`.bending` (which stays the reference): :func:`face_energies` the per-face energy of
:func:`.bending.face_energies` (``+inf`` where the tangent measure's lift ``mid · N_f`` is not
positive on a face with energy), :func:`gradient` the state-vector gradient of
:func:`.bending.koiter_gradient` (the reverse-mode chain rule of
:func:`.bending._face_gradient`, added into the vector in the order of its ``np.add.at``),
and :func:`hessian_blocks` the symmetrised per-face blocks of :func:`.bending.koiter_hessian`:
the complex-step derivative of the same analytic gradient, evaluated in complex128 once per
face degree of freedom (21, or 18 for ``average``). All three measures of the mid-edge
angles (:data:`.bending.NORMALS`) and the clamp data (``own_share``, ``neighbour_share``,
``directed``, rigid faces of weight 0) enter exactly as in the numpy path; the sparse
assembly of the blocks stays numpy's. The per-face gradient is one generic function compiled
for float64 (gradient) and complex128 (Hessian). numpy's reductions and ``einsum`` may sum
in another order, so the results agree to round-off rather than bit for bit
(``tests/test_koiter_shell_kernels.py``: 1e-12 relative or better).

numba is optional (the ``fast`` extra): without it :data:`AVAILABLE` is False and
:mod:`.bending` keeps its numpy path; :func:`set_enabled` switches the kernels off and back
on at run time, and ``PHYSVAL_NUMBA=0`` switches them off at import
(:mod:`physval_data._numba`). Kernels are compiled on first use and cached (``cache=True``)
in ``__pycache__`` (cold compile about 21 s of CPU, 0.5 s to load). Measured (one call at
mesh_x 30, 660 faces, numpy → kernels): Hessian blocks 187 → 31 ms, gradient 4.3 → 0.95 ms,
energy 1.8 → 0.5 ms; a cantilever point ``benchmarks/bench_koiter_point.py``.
"""

from __future__ import annotations

import numpy as np

from physval_data._numba import AVAILABLE, KernelSwitch, njit

__all__ = ["AVAILABLE", "enabled", "face_energies", "gradient", "hessian_blocks",
           "set_enabled"]

_switch = KernelSwitch()
enabled = _switch.enabled
set_enabled = _switch.set_enabled

# rows of the per-face work array (each a 3-vector; the per-edge ones three rows, edge i)
_FN, _E1, _E2, _NBU, _NBV, _NBN, _AVG, _TAN, _BIN, _MID, _MEAS, _D1, _D2 = (
    0, 1, 2, 3, 6, 9, 12, 15, 18, 21, 24, 27, 28)
_GMID, _GCF, _GU, _GV, _T0, _T1, _GFN, _GC = 29, 32, 33, 34, 35, 36, 37, 38
_NBL, _SL, _TL, _COS, _SIN, _LIFT, _GEDGE, _GNBC = 39, 40, 41, 42, 43, 44, 45, 48
_ROWS = 51


@njit(cache=True)
def _dot(w, a, b):
    """``w[a] · w[b]`` (rows of the work array: no array views, whose reference counting
    costs more than the arithmetic here)."""
    return w[a, 0] * w[b, 0] + w[a, 1] * w[b, 1] + w[a, 2] * w[b, 2]


@njit(cache=True)
def _cross(w, a, b, out):
    """``w[out] = w[a] × w[b]``."""
    w[out, 0] = w[a, 1] * w[b, 2] - w[a, 2] * w[b, 1]
    w[out, 1] = w[a, 2] * w[b, 0] - w[a, 0] * w[b, 2]
    w[out, 2] = w[a, 0] * w[b, 1] - w[a, 1] * w[b, 0]


@njit(cache=True)
def _unit(w, r):
    """Normalise ``w[r]`` in place; returns its length."""
    length = np.sqrt(_dot(w, r, r))
    for c in range(3):
        w[r, c] = w[r, c] / length
    return length


@njit(cache=True)
def _kinematics(xs, fx, phis, own, nbs, sign, f, tangent, w):
    """Normals, directors and ``b = (b11, b22, b12)`` of face ``f`` (positions ``xs[fx]``,
    angles ``phis[fx]``) into ``w``, as :func:`.bending._kinematics`; returns b and |N_f|."""
    for c in range(3):
        w[_E1, c] = xs[fx, 1, c] - xs[fx, 0, c]
        w[_E2, c] = xs[fx, 2, c] - xs[fx, 0, c]
    _cross(w, _E1, _E2, _FN)
    face_len = _unit(w, _FN)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        for c in range(3):
            w[_NBU + i, c] = xs[fx, j, c] - xs[fx, k, c]
            w[_NBV + i, c] = xs[fx, 3 + i, c] - xs[fx, k, c]
        _cross(w, _NBU + i, _NBV + i, _NBN + i)
        w[_NBL, i] = _unit(w, _NBN + i)
        for c in range(3):
            w[_AVG + i, c] = own[f, i] * w[_FN, c] + nbs[f, i] * w[_NBN + i, c]
        w[_SL, i] = _unit(w, _AVG + i)
        for c in range(3):
            w[_TAN + i, c] = xs[fx, k, c] - xs[fx, j, c]
        w[_TL, i] = _unit(w, _TAN + i)
        for c in range(3):
            w[_TAN + i, c] = w[_TAN + i, c] * sign[f, i]
        _cross(w, _TAN + i, _AVG + i, _BIN + i)
        cs, sn = np.cos(phis[fx, i]), np.sin(phis[fx, i])
        w[_COS, i] = cs
        w[_SIN, i] = sn
        for c in range(3):
            w[_MID + i, c] = cs * w[_AVG + i, c] + sn * w[_BIN + i, c]
        if tangent:
            lift = _dot(w, _MID + i, _FN)
            w[_LIFT, i] = lift
            for c in range(3):
                w[_MEAS + i, c] = w[_MID + i, c] / lift
        else:
            for c in range(3):
                w[_MEAS + i, c] = w[_MID + i, c]
    for c in range(3):
        w[_D1, c] = w[_MEAS + 1, c] - w[_MEAS, c]
        w[_D2, c] = w[_MEAS + 2, c] - w[_MEAS, c]
    b0 = 2.0 * _dot(w, _D1, _E1)
    b1 = 2.0 * _dot(w, _D2, _E2)
    b2 = _dot(w, _D1, _E2) + _dot(w, _D2, _E1)
    return b0, b1, b2, face_len


@njit(cache=True)
def _shape(b0, b1, b2, a, rest, f):
    """``S = ā⁻¹ (b − b̄)`` of face ``f`` as :func:`.bending._shape_change`: (S00, S01, S10,
    S11)."""
    d0, d1, d2 = b0 - rest[f, 0], b1 - rest[f, 1], b2 - rest[f, 2]
    return (a[f, 0, 0] * d0 + a[f, 0, 1] * d2, a[f, 0, 0] * d2 + a[f, 0, 1] * d1,
            a[f, 1, 0] * d0 + a[f, 1, 1] * d2, a[f, 1, 0] * d2 + a[f, 1, 1] * d1)


@njit(cache=True)
def _face_gradient(xs, fx, phis, own, nbs, sign, directed, a, rest, weight, f, lam, mu,
                   tangent, w, gx, gphi):
    """Gradient of face ``f``'s energy (positions ``xs[fx]``, angles ``phis[fx]``) w.r.t. its
    stencil (into ``gx``, (6, 3)) and its three director angles (into ``gphi``), as
    :func:`.bending._face_gradient`."""
    b0, b1, b2, face_len = _kinematics(xs, fx, phis, own, nbs, sign, f, tangent, w)
    s00, s01, s10, s11 = _shape(b0, b1, b2, a, rest, f)
    tr = s00 + s11
    # g_shape = 2 μ Sᵀ + λ tr I, g_b = ā⁻ᵀ g_shape · weight
    h00 = 2.0 * mu * s00 + lam * tr
    h01 = 2.0 * mu * s10
    h10 = 2.0 * mu * s01
    h11 = 2.0 * mu * s11 + lam * tr
    wf = weight[f]
    g11 = (a[f, 0, 0] * h00 + a[f, 1, 0] * h10) * wf
    g22 = (a[f, 0, 1] * h01 + a[f, 1, 1] * h11) * wf
    g12 = (a[f, 0, 0] * h01 + a[f, 1, 0] * h11) * wf + (a[f, 0, 1] * h00
                                                       + a[f, 1, 1] * h10) * wf
    for c in range(3):
        gd1 = 2.0 * g11 * w[_E1, c] + g12 * w[_E2, c]
        gd2 = 2.0 * g22 * w[_E2, c] + g12 * w[_E1, c]
        w[_GU, c] = 2.0 * g11 * w[_D1, c] + g12 * w[_D2, c]  # g_e1
        w[_GV, c] = 2.0 * g22 * w[_D2, c] + g12 * w[_D1, c]  # g_e2
        w[_GMID, c] = -(gd1 + gd2)
        w[_GMID + 1, c] = gd1
        w[_GMID + 2, c] = gd2
        w[_GFN, c] = 0.0
    if tangent:  # measured = mid / (mid · N_f)
        for i in range(3):
            lift = w[_LIFT, i]
            for c in range(3):
                w[_T0, c] = w[_GMID + i, c] / lift
            along = _dot(w, _T0, _MID + i) / lift
            for c in range(3):
                w[_GMID + i, c] = w[_T0, c] - w[_FN, c] * along
                w[_GFN, c] = w[_GFN, c] - w[_MID + i, c] * along
    for i in range(3):
        cs, sn, sg = w[_COS, i], w[_SIN, i], sign[f, i]
        gm, av, tn = _GMID + i, _AVG + i, _TAN + i
        gphi[i] = (_dot(w, gm, _BIN + i) * cs - _dot(w, gm, av) * sn) * directed[f, i]
        _cross(w, gm, tn, _T0)
        for c in range(3):
            w[_T0, c] = cs * w[gm, c] + sn * w[_T0, c]  # g_avg
        _cross(w, av, gm, _T1)
        for c in range(3):
            w[_T1, c] = sn * w[_T1, c] * sg  # g_tan
        for c in range(3):
            w[_GCF, c] = w[tn, c] * sg  # the edge's unit vector p_k − p_j
        along = _dot(w, _GCF, _T1)
        for c in range(3):
            w[_GEDGE + i, c] = (w[_T1, c] - w[_GCF, c] * along) / w[_TL, i]
        along = _dot(w, av, _T0)
        for c in range(3):
            w[_T0, c] = (w[_T0, c] - w[av, c] * along) / w[_SL, i]  # g_s
        for c in range(3):
            w[_GNBC + i, c] = w[_T0, c] * nbs[f, i]  # g_nb_n
            w[_GCF, c] = w[_T0, c] * own[f, i]
        if i == 0:
            for c in range(3):
                w[_GC, c] = w[_GCF, c]
        else:
            for c in range(3):
                w[_GC, c] = w[_GC, c] + w[_GCF, c]
    for c in range(3):
        w[_GC, c] = w[_GC, c] + w[_GFN, c]  # g_face_n
    along = _dot(w, _FN, _GC)
    for c in range(3):
        w[_GC, c] = (w[_GC, c] - w[_FN, c] * along) / face_len
    for i in range(3):
        along = _dot(w, _NBN + i, _GNBC + i)
        for c in range(3):
            w[_GNBC + i, c] = (w[_GNBC + i, c] - w[_NBN + i, c] * along) / w[_NBL, i]
    _cross(w, _E2, _GC, _T0)
    _cross(w, _GC, _E1, _T1)
    for c in range(3):
        gu = w[_T0, c] + w[_GU, c]
        gv = w[_T1, c] + w[_GV, c]
        for v in range(6):
            gx[v, c] = 0.0
        gx[1, c] = gx[1, c] + gu
        gx[2, c] = gx[2, c] + gv
        gx[0, c] = gx[0, c] - (gu + gv)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        _cross(w, _NBV + i, _GNBC + i, _T0)  # g_nu
        _cross(w, _GNBC + i, _NBU + i, _T1)  # g_nv
        for c in range(3):
            gx[j, c] = gx[j, c] + (w[_T0, c] - w[_GEDGE + i, c])
            gx[3 + i, c] = gx[3 + i, c] + w[_T1, c]
            gx[k, c] = gx[k, c] + (w[_GEDGE + i, c] - w[_T0, c] - w[_T1, c])


@njit(cache=True)
def _face_energies(xs, phis, own, nbs, sign, inverse_metric, rest, weight, lam, mu, tangent):
    m = xs.shape[0]
    out = np.empty(m)
    w = np.empty((_ROWS, 3))
    for f in range(m):
        b0, b1, b2, _ = _kinematics(xs, f, phis, own, nbs, sign, f, tangent, w)
        s00, s01, s10, s11 = _shape(b0, b1, b2, inverse_metric, rest, f)
        tr = s00 + s11
        tr2 = s00 * s00 + s01 * s10 + s10 * s01 + s11 * s11
        e = weight[f] * (0.5 * lam * tr**2 + mu * tr2)
        if tangent and weight[f] != 0.0:
            if not (w[_LIFT, 0] > 0.0 and w[_LIFT, 1] > 0.0 and w[_LIFT, 2] > 0.0):
                e = np.inf
        out[f] = e
    return out


@njit(cache=True)
def _gradient(xs, phis, own, nbs, sign, directed, inverse_metric, rest, weight, lam, mu,
              tangent, dofs, n_dofs, with_angles):
    g = np.zeros(n_dofs)
    w = np.empty((_ROWS, 3))
    gx = np.empty((6, 3))
    gphi = np.empty(3)
    for f in range(xs.shape[0]):
        _face_gradient(xs, f, phis, own, nbs, sign, directed, inverse_metric, rest, weight, f,
                       lam, mu, tangent, w, gx, gphi)
        # positions and angles are distinct entries: each entry gets its terms in the face
        # order of the numpy path's two np.add.at calls
        for v in range(6):
            for c in range(3):
                g[dofs[f, 3 * v + c]] += gx[v, c]
        if with_angles:
            for i in range(3):
                g[dofs[f, 18 + i]] += gphi[i]
    return g


@njit(cache=True)
def _hessian_blocks(xs, phis, own, nbs, sign, directed, inverse_metric, rest, weight, lam,
                    mu, tangent, k, step):
    m = xs.shape[0]
    out = np.empty((m, k, k))
    w = np.empty((_ROWS, 3), np.complex128)
    cx = np.empty((1, 6, 3), np.complex128)
    cphi = np.empty((1, 3), np.complex128)
    gx = np.empty((6, 3), np.complex128)
    gphi = np.empty(3, np.complex128)
    columns = np.empty((k, 21))  # [perturbed dof, gradient dof]
    for f in range(m):
        for d in range(k):
            for v in range(6):
                for c in range(3):
                    cx[0, v, c] = xs[f, v, c]
            for i in range(3):
                cphi[0, i] = phis[f, i]
            if d < 18:
                cx[0, d // 3, d % 3] = xs[f, d // 3, d % 3] + 1j * step
            else:
                cphi[0, d - 18] = phis[f, d - 18] + (1j * step) * directed[f, d - 18]
            _face_gradient(cx, 0, cphi, own, nbs, sign, directed, inverse_metric, rest,
                           weight, f, lam, mu, tangent, w, gx, gphi)
            for v in range(6):
                for c in range(3):
                    columns[d, 3 * v + c] = gx[v, c].imag / step
            for i in range(3):
                columns[d, 18 + i] = gphi[i].imag / step
        for r in range(k):
            for d in range(k):
                out[f, r, d] = 0.5 * (columns[d, r] + columns[r, d])
    return out


def _i(a) -> np.ndarray:
    """Index array as the kernels are compiled for (C-contiguous int64; no copy if it is)."""
    return np.ascontiguousarray(a, dtype=np.int64)


def _f(a) -> np.ndarray:
    """Float array as the kernels are compiled for (C-contiguous float64)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def face_energies(model, xs: np.ndarray, phis: np.ndarray) -> np.ndarray:
    """Per-face energy of :func:`.bending.face_energies` (``+inf`` on an inadmissible face of
    the tangent measure), shape (m,), from stencil positions ``xs`` (m, 6, 3) [m] and angles
    ``phis`` (m, 3) [rad]. [J]"""
    return _face_energies(_f(xs), _f(phis), _f(model.own_share), _f(model.neighbour_share),
                          _f(model.edge_sign), _f(model.inverse_metric),
                          _f(model.rest_curvature), _f(model.weight), float(model.lam),
                          float(model.mu), bool(model.tangent))


def gradient(model, xs: np.ndarray, phis: np.ndarray) -> np.ndarray:
    """State-vector gradient of :func:`.bending.koiter_gradient`, shape (n_dofs,), from
    stencil positions ``xs`` (m, 6, 3) [m] and angles ``phis`` (m, 3) [rad]. [N or J]"""
    return _gradient(_f(xs), _f(phis), _f(model.own_share), _f(model.neighbour_share),
                     _f(model.edge_sign), _f(model.directed), _f(model.inverse_metric),
                     _f(model.rest_curvature), _f(model.weight), float(model.lam),
                     float(model.mu), bool(model.tangent), _i(model.dofs), int(model.n_dofs),
                     bool(model.n_edges))


def hessian_blocks(model, xs: np.ndarray, phis: np.ndarray, k: int, step: float
                   ) -> np.ndarray:
    """Symmetrised per-face Hessian blocks of :func:`.bending.koiter_hessian`, shape
    (m, k, k) over the face's first ``k`` dofs (21, or 18 without director angles): complex
    step ``step`` of the analytic gradient. [N/m, N/rad or J/rad²]"""
    return _hessian_blocks(_f(xs), _f(phis), _f(model.own_share), _f(model.neighbour_share),
                           _f(model.edge_sign), _f(model.directed), _f(model.inverse_metric),
                           _f(model.rest_curvature), _f(model.weight), float(model.lam),
                           float(model.mu), bool(model.tangent), int(k), float(step))
