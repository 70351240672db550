"""Discrete Elastic Rod energy and analytic gradient (Bergou et al. 2008, 2010).

Maximal coordinates: ``n`` vertex positions and one twist angle per edge, interleaved in a single
degree-of-freedom vector ``q = [x_0, θ_0, x_1, θ_1, ..., θ_{n-2}, x_{n-1}]`` of size ``4 n - 1``
(vertex ``i`` at ``q[4i:4i+3]``, edge ``j`` angle at ``q[4j+3]``). With this ordering every
elastic stencil (vertices ``i-1, i, i+1`` and edges ``i-1, i``) spans 11 consecutive entries, so
the Hessian is banded with half bandwidth :data:`HALF_BANDWIDTH` = 10.

Reference frames ``(t_j, u_j, v_j)`` are carried by *time*-parallel transport (Bergou et al.
2010): at every evaluation the stored frame ``u_j`` of the previous accepted state is
parallel-transported from the stored tangent to the current tangent. The reference twist at an
interior vertex is the signed angle between ``u_{i-1}`` space-transported to edge ``i`` and
``u_i``, tracked continuously from its stored value. Material frame:
``m1 = cos θ u + sin θ v``, ``m2 = -sin θ u + cos θ v``.

Energies (isotropic section):

* stretching ``E_s = ½ EA Σ_j (|e_j| / ē_j − 1)² ē_j``;
* bending ``E_b = Σ_i B / (2 l̄_i) [(κ1_i − κ̄1_i)² + (κ2_i − κ̄2_i)²]`` with the discrete
  curvature binormal ``κb_i = 2 e_{i−1} × e_i / (|e_{i−1}||e_i| + e_{i−1}·e_i)``, the material
  curvatures ``κ1_i = ½ κb_i·(m2_{i−1} + m2_i)``, ``κ2_i = −½ κb_i·(m1_{i−1} + m1_i)`` and the
  Voronoi length ``l̄_i = (ē_{i−1} + ē_i) / 2``;
* twisting ``E_t = Σ_i C / (2 l̄_i) (θ_i − θ_{i−1} + m_ref,i)²``.

The gradient is analytic (the standard DER formulas, e.g. Panetta's notes and Jawed et al.'s
implementation); the derivative of the reference twist uses ``∂m_ref/∂e_{i−1} = κb/(2|e_{i−1}|)``,
``∂m_ref/∂e_i = κb/(2|e_i|)``, which is exact at a state whose frames have just been transported.

:func:`elastic_energy`, :func:`elastic_gradient`, :func:`frames_of` and :func:`elastic_hessian`
call the compiled kernels of :mod:`solvers._der_kernels` when numba is importable (and
``PHYSVAL_NUMBA`` is not ``0``); the numpy code here is the fallback and the reference the
kernels are tested against (equal to round-off).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solvers import _der_kernels

HALF_BANDWIDTH = 10
"""Half bandwidth of the Hessian in the interleaved ordering (DOFs ``k``, ``l`` couple only if
``|k − l| ≤ 10``)."""


@dataclass(frozen=True)
class RodModel:
    """Rest state and rigidities of a discrete rod.

    Attributes
    ----------
    rest_lengths : numpy.ndarray
        Rest length of each edge, shape (n-1,). [m]
    natural_kappa1 : numpy.ndarray
        Rest material curvature ``κ̄1`` (integrated, dimensionless) at each interior vertex,
        shape (n-2,). [-]
    bending_rigidity : float
        Bending rigidity B. [N m²]
    twisting_rigidity : float
        Twisting rigidity C. [N m²]
    stretching_rigidity : float
        Stretching rigidity EA. [N]
    """

    rest_lengths: np.ndarray
    natural_kappa1: np.ndarray
    bending_rigidity: float
    twisting_rigidity: float
    stretching_rigidity: float

    @property
    def voronoi_lengths(self) -> np.ndarray:
        """Voronoi length of each interior vertex, shape (n-2,). [m]"""
        return 0.5 * (self.rest_lengths[:-1] + self.rest_lengths[1:])


@dataclass(frozen=True)
class FrameState:
    """Reference frames of the last accepted state (time-parallel transport origin).

    Attributes
    ----------
    tangents : numpy.ndarray
        Unit tangent of each edge, shape (n-1, 3). [-]
    u : numpy.ndarray
        First reference director of each edge (unit, normal to the tangent), shape (n-1, 3). [-]
    ref_twist : numpy.ndarray
        Reference twist at each interior vertex, shape (n-2,). [rad]
    """

    tangents: np.ndarray
    u: np.ndarray
    ref_twist: np.ndarray


def position_index(n_vertices: int) -> np.ndarray:
    """Indices of the vertex coordinates in ``q``, shape (n, 3)."""
    return 4 * np.arange(n_vertices)[:, None] + np.arange(3)[None, :]


def angle_index(n_vertices: int) -> np.ndarray:
    """Indices of the edge twist angles in ``q``, shape (n-1,)."""
    return 4 * np.arange(n_vertices - 1) + 3


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis (length 3), written out: ``np.sum(a * b, -1)`` and
    ``np.cross`` cost several times more in call overhead on these small arrays."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis, the same arithmetic as :func:`numpy.cross`."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def parallel_transport(u: np.ndarray, t1: np.ndarray, t2: np.ndarray) -> np.ndarray:
    """Transport vectors ``u`` by the minimal rotation taking unit ``t1`` to unit ``t2``.

    Rodrigues' formula with ``b = t1 × t2``, ``c = t1·t2``:
    ``R u = c u + b × u + b (b·u) / (1 + c)`` (undefined only for antiparallel tangents).
    """
    b = _cross(t1, t2)
    c = _dot(t1, t2)
    return c[..., None] * u + _cross(b, u) + b * (_dot(b, u) / (1.0 + c))[..., None]


def _rotate(a: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    ca, sa = np.cos(angle)[..., None], np.sin(angle)[..., None]
    return a * ca + _cross(axis, a) * sa + axis * (_dot(axis, a)[..., None] * (1.0 - ca))


def _signed_angle(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    return np.arctan2(_dot(_cross(a, b), axis), _dot(a, b))


@dataclass(frozen=True)
class Kinematics:
    """Geometric quantities of a configuration (see :func:`kinematics`)."""

    edges: np.ndarray
    lengths: np.ndarray
    tangents: np.ndarray
    u: np.ndarray
    v: np.ndarray
    m1: np.ndarray
    m2: np.ndarray
    kb: np.ndarray
    kappa1: np.ndarray
    kappa2: np.ndarray
    ref_twist: np.ndarray
    twist: np.ndarray


def kinematics(q: np.ndarray, frames: FrameState) -> Kinematics:
    """Edges, transported frames, material frames, curvatures and twist of ``q``.

    Parameters
    ----------
    q : numpy.ndarray
        Degrees of freedom, shape (4n-1,). [m, rad]
    frames : FrameState
        Frames of the last accepted state, transported to the tangents of ``q``.

    Returns
    -------
    Kinematics
    """
    n = (q.shape[-1] + 1) // 4
    x = q[..., position_index(n)]
    theta = q[..., angle_index(n)]
    e = x[..., 1:, :] - x[..., :-1, :]
    length = np.sqrt(_dot(e, e))
    t = e / length[..., None]
    u = parallel_transport(frames.u, frames.tangents, t)
    u -= t * _dot(u, t)[..., None]
    u /= np.sqrt(_dot(u, u))[..., None]
    v = _cross(t, u)
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    m1 = c * u + s * v
    m2 = -s * u + c * v
    te, tf = t[..., :-1, :], t[..., 1:, :]
    kb = 2.0 * _cross(te, tf) / (1.0 + _dot(te, tf))[..., None]
    kappa1 = 0.5 * _dot(kb, m2[..., :-1, :] + m2[..., 1:, :])
    kappa2 = -0.5 * _dot(kb, m1[..., :-1, :] + m1[..., 1:, :])
    ut = parallel_transport(u[..., :-1, :], te, tf)
    ut = _rotate(ut, tf, np.broadcast_to(frames.ref_twist, tf.shape[:-1]))
    ref_twist = frames.ref_twist + _signed_angle(ut, u[..., 1:, :], tf)
    twist = theta[..., 1:] - theta[..., :-1] + ref_twist
    return Kinematics(e, length, t, u, v, m1, m2, kb, kappa1, kappa2, ref_twist, twist)


def frames_of(q: np.ndarray, frames: FrameState) -> FrameState:
    """The frames of ``q`` (to be stored once ``q`` is accepted)."""
    if _der_kernels.enabled() and q.ndim == 1:
        t, u, ref_twist = _der_kernels.frames(q, *_frame_arrays(_checked(frames, q)))
        return FrameState(t, u, ref_twist)
    k = kinematics(q, frames)
    return FrameState(k.tangents, k.u, k.ref_twist)


def elastic_energy(q: np.ndarray, rod: RodModel, frames: FrameState) -> float:
    """Total elastic energy ``E_s + E_b + E_t``. [J]"""
    if _der_kernels.enabled() and q.ndim == 1:
        return float(_der_kernels.energy(q, *_frame_arrays(_checked(frames, q)), *_rod_arrays(rod)))
    k = kinematics(q, _checked(frames, q))
    rest = rod.rest_lengths
    vor = rod.voronoi_lengths
    strain = k.lengths / rest - 1.0
    e_s = 0.5 * rod.stretching_rigidity * np.sum(strain**2 * rest)
    d1 = k.kappa1 - rod.natural_kappa1
    e_b = 0.5 * rod.bending_rigidity * np.sum((d1**2 + k.kappa2**2) / vor)
    e_t = 0.5 * rod.twisting_rigidity * np.sum(k.twist**2 / vor)
    return float(e_s + e_b + e_t)


def _frame_arrays(frames: FrameState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.ascontiguousarray(frames.tangents, dtype=float),
            np.ascontiguousarray(frames.u, dtype=float),
            np.ascontiguousarray(frames.ref_twist, dtype=float))


def _rod_arrays(rod: RodModel) -> tuple:
    """The rod's arrays and rigidities as the kernels take them (computed once per rod)."""
    cached = rod.__dict__.get("_kernel_arguments")
    if cached is None:
        cached = (np.ascontiguousarray(rod.rest_lengths, dtype=float),
                  np.ascontiguousarray(rod.voronoi_lengths, dtype=float),
                  np.ascontiguousarray(rod.natural_kappa1, dtype=float),
                  float(rod.bending_rigidity), float(rod.twisting_rigidity),
                  float(rod.stretching_rigidity))
        rod.__dict__["_kernel_arguments"] = cached  # a frozen dataclass: not via setattr
    return cached


def _checked(frames: FrameState, q: np.ndarray) -> FrameState:
    n = (q.shape[-1] + 1) // 4
    if q.shape[-1] != 4 * n - 1 or frames.u.shape != (n - 1, 3):
        raise ValueError("frame state and degrees of freedom have inconsistent sizes")
    return frames


def elastic_gradient(q: np.ndarray, rod: RodModel, frames: FrameState) -> np.ndarray:
    """Analytic gradient of :func:`elastic_energy` with respect to ``q``.

    Parameters
    ----------
    q : numpy.ndarray
        Degrees of freedom, shape (4n-1,) or a batch (..., 4n-1). [m, rad]
    rod : RodModel
    frames : FrameState

    Returns
    -------
    numpy.ndarray
        ``∂E/∂q``, same shape as ``q``: [N] on coordinates, [N m] on angles (minus the elastic
        forces and moments).
    """
    if _der_kernels.enabled():
        batch = np.ascontiguousarray(q.reshape(-1, q.shape[-1]), dtype=float)
        g = _der_kernels.gradient(batch, *_frame_arrays(_checked(frames, q)), *_rod_arrays(rod))
        return g.reshape(q.shape)
    n = (q.shape[-1] + 1) // 4
    k = kinematics(q, _checked(frames, q))
    rest = rod.rest_lengths
    vor = rod.voronoi_lengths

    # stretching: dE/de_j = EA (|e|/ē - 1) t
    g_edge = (rod.stretching_rigidity * (k.lengths / rest - 1.0))[..., None] * k.tangents

    te, tf = k.tangents[..., :-1, :], k.tangents[..., 1:, :]
    le, lf = k.lengths[..., :-1, None], k.lengths[..., 1:, None]
    chi = (1.0 + _dot(te, tf))[..., None]
    tt = (te + tf) / chi
    m1e, m1f = k.m1[..., :-1, :], k.m1[..., 1:, :]
    m2e, m2f = k.m2[..., :-1, :], k.m2[..., 1:, :]
    td1 = (m1e + m1f) / chi
    td2 = (m2e + m2f) / chi
    k1 = k.kappa1[..., None]
    k2 = k.kappa2[..., None]

    a1 = (rod.bending_rigidity * (k.kappa1 - rod.natural_kappa1) / vor)[..., None]
    a2 = (rod.bending_rigidity * k.kappa2 / vor)[..., None]
    b = (rod.twisting_rigidity * k.twist / vor)[..., None]
    # d kappa1/d e, d kappa2/d e (e = edge i-1, f = edge i), combined with the twist term
    g_e = (
        a1 * (-k1 * tt + _cross(tf, td2)) + a2 * (-k2 * tt - _cross(tf, td1)) + 0.5 * b * k.kb
    ) / le
    g_f = (
        a1 * (-k1 * tt - _cross(te, td2)) + a2 * (-k2 * tt + _cross(te, td1)) + 0.5 * b * k.kb
    ) / lf
    g_edge[..., :-1, :] += g_e
    g_edge[..., 1:, :] += g_f

    grad_x = np.zeros(q.shape[:-1] + (n, 3))
    grad_x[..., :-1, :] -= g_edge
    grad_x[..., 1:, :] += g_edge

    half_kb = 0.5 * k.kb
    a1s, a2s, bs = a1[..., 0], a2[..., 0], b[..., 0]
    grad_th = np.zeros(q.shape[:-1] + (n - 1,))
    grad_th[..., :-1] -= a1s * _dot(half_kb, m1e) + a2s * _dot(half_kb, m2e) + bs
    grad_th[..., 1:] -= a1s * _dot(half_kb, m1f) + a2s * _dot(half_kb, m2f) - bs

    g = np.empty_like(q)
    g[..., position_index(n)] = grad_x
    g[..., angle_index(n)] = grad_th
    return g


def banded_hessian(
    grad, q: np.ndarray, free_start: int, steps: np.ndarray
) -> np.ndarray:
    """Hessian of the free block ``q[free_start:]`` by coloured central differences.

    The analytic gradient ``grad`` is differenced along ``2 w + 1`` compound directions (``w`` the
    half bandwidth): columns ``k`` and ``l`` with ``k ≡ l (mod 2w+1)`` are perturbed together,
    which is exact for a band matrix because their row supports are disjoint. All perturbed
    states go through ``grad`` as one batch. The result is symmetrised.

    Parameters
    ----------
    grad : callable
        ``grad(Q) -> ∂E/∂q`` for a batch ``Q`` of shape (m, N).
    q : numpy.ndarray
        Point of evaluation, shape (N,).
    free_start : int
        First free DOF; DOFs before it are fixed.
    steps : numpy.ndarray
        Difference step of each DOF, shape (N,). [m or rad]

    Returns
    -------
    numpy.ndarray
        Lower banded storage for :func:`scipy.linalg.solveh_banded` (``lower=True``), shape
        (w+1, N - free_start): ``ab[d, j] = H[j+d, j]``.
    """
    w = HALF_BANDWIDTH
    ncol = 2 * w + 1
    nf = q.size - free_start
    colour = np.arange(nf) % ncol
    h = steps[free_start:]
    pert = np.zeros((ncol, q.size))
    pert[colour, free_start + np.arange(nf)] = h
    batch = np.concatenate([q + pert, q - pert])
    g = grad(batch)[:, free_start:]
    diff = g[:ncol] - g[ncol:]  # diff[c, row]
    offsets = np.arange(-w, w + 1)
    rows = np.arange(nf)[:, None] + offsets[None, :]
    valid = (rows >= 0) & (rows < nf)
    cols = np.where(valid, diff[colour[:, None], np.clip(rows, 0, nf - 1)], 0.0)
    cols /= 2.0 * h[:, None]  # cols[j, w + d] = H[j + d, j]
    ab = np.zeros((w + 1, nf))
    for d in range(min(w, nf - 1) + 1):  # a band wider than the matrix has empty diagonals
        lower = cols[: nf - d, w + d]  # H[j+d, j]
        upper = cols[d:, w - d]  # H[j, j+d] read from column j+d
        ab[d, : nf - d] = 0.5 * (lower + upper)
    return ab


def elastic_hessian(
    q: np.ndarray, rod: RodModel, frames: FrameState, free_start: int, steps: np.ndarray
) -> np.ndarray:
    """:func:`banded_hessian` of :func:`elastic_gradient`: the elastic Hessian of the free block.

    With the compiled kernels enabled, :func:`solvers._der_kernels.banded_hessian` does the
    perturbations, the 42 gradients and the assembly in one call (same differences, same
    symmetrisation).

    Parameters
    ----------
    q : numpy.ndarray
        Point of evaluation, shape (N,). [m, rad]
    rod : RodModel
    frames : FrameState
    free_start : int
        First free DOF.
    steps : numpy.ndarray
        Difference step of each DOF, shape (N,). [m or rad]

    Returns
    -------
    numpy.ndarray
        Lower banded storage, shape (HALF_BANDWIDTH + 1, N - free_start).
    """
    if _der_kernels.enabled():
        return _der_kernels.banded_hessian(
            np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(steps, dtype=float),
            free_start, HALF_BANDWIDTH, *_frame_arrays(_checked(frames, q)), *_rod_arrays(rod))
    return banded_hessian(lambda z: elastic_gradient(z, rod, frames), q, free_start, steps)
