"""Bending energies of a triangle mesh: hinge (dihedral-angle) models and a quadratic model.

Hinge ``(v0, v1, v2, v3)``: shared edge ``e = x1 − x0``, triangles ``(v0, v1, v2)`` and
``(v1, v0, v3)`` with unnormalised normals ``n1 = e × (x2 − x0)``, ``n2 = (x0 − x1) × (x3 − x1)``.
The dihedral (bending) angle is ``θ = atan2((n1 × n2)·ê, n1·n2)`` — robust at any angle, zero
when flat. Its exact gradient (Bridson et al. 2003; Tamstorf & Grinspun 2013) is

    ∂θ/∂x2 = −|e| n1/|n1|²,   ∂θ/∂x3 = −|e| n2/|n2|²,
    ∂θ/∂x0 = −((x2 − x1)·ê) n1/|n1|² − ((x3 − x1)·ê) n2/|n2|²,
    ∂θ/∂x1 = ((x2 − x0)·ê) n1/|n1|² + ((x3 − x0)·ê) n2/|n2|².

Models (``D = E h³ / (12 (1 − ν²))``, bars = rest values, ``A = A1 + A2``):

``grinspun``
    Σ k_B (3 |ē|²/Ā)(θ − θ̄)² with k_B = D/2 (Grinspun et al. 2003, k_B after Tamstorf &
    Grinspun 2013).
``grinspun-heights``
    The supplementary's "equivalent" form Σ k_B (|ē| / ((h1 + h2)/2))(θ − θ̄)² = Σ k_B
    (|ē|²/Ā)(θ − θ̄)²: ⅓ of ``grinspun``.
``arcsim``
    Σ (k_E/2)(l²/(4Ā))(θ − θ̄)² with the Arcsim input k_E = D ("D·diag(1,1,1)" in its material
    file), ``l = |x1 − x0|`` the *current* edge length as in Arcsim's ``bending_force``. This is
    12× softer than ``grinspun``: kept on purpose (the paper's finding).
``arcsim-fixed``
    Grinspun's hinge inside the Arcsim pipeline: Σ k_B (3 l²/Ā)(θ − θ̄)², k_B = D/2, with the
    current edge length l. Differences from ``grinspun``: only l (current vs rest; relative
    change of the order of the membrane strain, ≲ 1e-5 here). Arcsim's dihedral-angle sign
    convention (``e = x0 − x1``) flips the sign of θ and θ̄ together and leaves the energy
    unchanged. Unlike Arcsim, whose force drops ∂l/∂x and whose Jacobian is the Gauss–Newton
    term ``∇θ ∇θᵀ``, the gradient and Hessian here are exact (same equilibrium).
``linear``
    Quadratic bending (Bergou et al. 2006, used by Projective Dynamics):
    ``E = ½ xᵀ Q x``, ``Q = Σ_e 2 k_B (3/Ā) (K_e ⊗ I₃)ᵀ (K_e ⊗ I₃)`` with the rest cotangent
    weights ``K_e = (cot α1 + cot β1, cot α0 + cot β0, −cot α0 − cot α1, −cot β0 − cot β1)``
    (α at v0, v1 in the first triangle, β in the second). For isometric deformations
    ``|K_e x| = 2 |e| sin(θ/2)``, so ``linear`` equals ``grinspun`` with θ → 2 sin(θ/2): the same
    stiffness for small hinge angles. Flat rest state only.

Hessian of the hinge models: exact. With ``f = 1`` or ``f = l²`` and ``E = c f (θ − θ̄)²``,

    ∇²E = c [2 f (∇θ ∇θᵀ + (θ − θ̄) ∇²θ) + 2 (θ − θ̄)(∇f ∇θᵀ + ∇θ ∇fᵀ) + (θ − θ̄)² ∇²f],

where ``∇²θ`` is the directional (forward-mode) derivative of the analytic ``∇θ`` above along
the 12 local coordinates, written out in real arithmetic for all hinges and directions at once
(:func:`_theta_derivatives`); it has no truncation error, so the result is exact to round-off
(checked against finite differences and against :func:`hinge_hessian_blocks_complex_step`, the
former implementation — 12 complex evaluations of the whole energy gradient — in the tests).
With numba, the energy, gradient and Hessian blocks of the hinge models are computed by the
compiled kernels of :mod:`._kernels` (the same formulas in the same order: the same bits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import _kernels
from .mesh import assemble_blocks

BENDING_MODELS = ("grinspun", "grinspun-heights", "arcsim", "arcsim-fixed", "linear")

_CSTEP = 1e-30  # complex step [m]; any tiny value works (no cancellation)


@dataclass(frozen=True)
class HingeModel:
    """A dihedral-angle hinge energy ``Σ c w(x) (θ − θ̄)²``.

    Attributes
    ----------
    hinges : numpy.ndarray
        Shape (k, 4).
    coef : numpy.ndarray
        Shape (k,): c. ``[J]`` with ``w = 1``, ``[J/m²]`` with ``w = l²``.
    theta_rest : numpy.ndarray
        Shape (k,): θ̄. [rad]
    current_length : bool
        ``w = l²`` (current edge length squared) if True, else ``w = 1``.
    """

    hinges: np.ndarray
    coef: np.ndarray
    theta_rest: np.ndarray
    current_length: bool


@dataclass(frozen=True)
class QuadraticBending:
    """Quadratic bending ``½ uᵀ Q u``, ``u = x − x̄`` (``Q`` sparse, 3n × 3n, [N/m]).

    ``Q x̄ = 0`` for a flat rest state, so this equals ``½ xᵀ Q x`` but has no round-off at rest.
    """

    q: sp.csr_matrix
    rest: np.ndarray


def plate_rigidity(young_modulus: float, thickness: float, poisson_ratio: float) -> float:
    """Plate bending rigidity ``D = E h³ / (12 (1 − ν²))``. [N·m]"""
    return young_modulus * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))


def _vcross(a, b):
    """Cross product of vectors given as component triples of arrays."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _vdot(a, b):
    """Dot product of vectors given as component triples of arrays."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _vsub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _vscale(s, a):
    return (s * a[0], s * a[1], s * a[2])


def dihedral_angles(x: np.ndarray, hinges: np.ndarray) -> np.ndarray:
    """Dihedral angle of every hinge, shape (k,). [rad]

    Parameters
    ----------
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    hinges : numpy.ndarray
        Shape (k, 4).
    """
    comps = np.ascontiguousarray(x.T)  # (3, n): vector components as separate rows
    x0, x1, x2, x3 = (comps[:, hinges[:, i]] for i in range(4))
    e = x1 - x0
    n1 = _vcross(e, x2 - x0)
    n2 = _vcross(x0 - x1, x3 - x1)
    s = _vdot(_vcross(n1, n2), e) / np.sqrt(_vdot(e, e))
    return np.arctan2(s, _vdot(n1, n2))


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _local_gradient(model: HingeModel, xh, dtheta, grad_theta):
    """Per-hinge energy gradient, shape (k, 4, 3), given θ − θ̄ and ∇θ (real or complex)."""
    c = model.coef
    if not model.current_length:
        return (2.0 * c * dtheta)[:, None, None] * grad_theta
    e = xh[:, 1] - xh[:, 0]
    w = _dot(e, e)
    g = (2.0 * c * w * dtheta)[:, None, None] * grad_theta
    gw = (c * dtheta**2)[:, None] * 2.0 * e
    g[:, 1] += gw
    g[:, 0] -= gw
    return g


def hinge_model(
    rest: np.ndarray,
    triangles: np.ndarray,
    hinges: np.ndarray,
    kind: str,
    rigidity: float,
):
    """Build a bending model on a rest mesh.

    Parameters
    ----------
    rest : numpy.ndarray
        Rest positions, shape (n, 3). [m]
    triangles : numpy.ndarray
        Shape (m, 3).
    hinges : numpy.ndarray
        Shape (k, 4).
    kind : str
        One of :data:`BENDING_MODELS`.
    rigidity : float
        Plate bending rigidity D. [N·m]

    Returns
    -------
    HingeModel or QuadraticBending
    """
    if kind not in BENDING_MODELS:
        raise ValueError(f"unknown bending model {kind!r}; expected one of {BENDING_MODELS}")
    x0, x1, x2, x3 = (rest[hinges[:, i]] for i in range(4))
    e = x1 - x0
    a1 = 0.5 * np.linalg.norm(np.cross(e, x2 - x0), axis=1)
    a2 = 0.5 * np.linalg.norm(np.cross(x0 - x1, x3 - x1), axis=1)
    area = a1 + a2
    le2 = np.einsum("ij,ij->i", e, e)
    k_b = 0.5 * rigidity
    if kind == "linear":
        return QuadraticBending(_quadratic_q(rest, hinges, 2.0 * k_b * 3.0 / area), rest.copy())
    theta_rest = dihedral_angles(rest, hinges)
    if kind == "grinspun":
        return HingeModel(hinges, k_b * 3.0 * le2 / area, theta_rest, False)
    if kind == "grinspun-heights":
        # The supplementary's "equivalent" coefficient L / ((h1 + h2) / 2) = L^2 / A, which is
        # in fact 3x smaller than eq. (1)'s 3 L^2 / A; on regular meshes it matches the
        # continuum cylinder energy 1/2 D kappa^2 exactly with k_B = D / 2 (imposed cylinder),
        # 0.8x (right triangles) and 8/9x (equilateral) relaxed (see lattice.py).
        return HingeModel(hinges, k_b * le2 / area, theta_rest, False)
    if kind == "arcsim":
        k_e = rigidity  # Arcsim material input "D diag(1, 1, 1)"
        return HingeModel(hinges, 0.5 * k_e / (4.0 * area), theta_rest, True)
    return HingeModel(hinges, k_b * 3.0 / area, theta_rest, True)  # arcsim-fixed


def _cot(a, b):
    """Cotangent of the angle between vectors a and b (rows)."""
    return np.einsum("ij,ij->i", a, b) / np.linalg.norm(np.cross(a, b), axis=1)


def _quadratic_q(rest: np.ndarray, hinges: np.ndarray, weight: np.ndarray) -> sp.csr_matrix:
    x0, x1, x2, x3 = (rest[hinges[:, i]] for i in range(4))
    ca0 = _cot(x1 - x0, x2 - x0)  # angle at v0 in (v0, v1, v2)
    ca1 = _cot(x0 - x1, x2 - x1)
    cb0 = _cot(x1 - x0, x3 - x0)
    cb1 = _cot(x0 - x1, x3 - x1)
    k = np.column_stack([ca1 + cb1, ca0 + cb0, -ca0 - ca1, -cb0 - cb1])  # (k, 4)
    kk = weight[:, None, None] * k[:, :, None] * k[:, None, :]  # (k, 4, 4)
    blocks = np.einsum("mab,cd->macbd", kk, np.eye(3)).reshape(len(k), 12, 12)
    return assemble_blocks(hinges, blocks, len(rest))


def bending_energy(model, x: np.ndarray) -> float:
    """Total bending energy. [J]

    Parameters
    ----------
    model : HingeModel or QuadraticBending
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    """
    if isinstance(model, QuadraticBending):
        v = (x - model.rest).ravel()
        return float(0.5 * v @ (model.q @ v))
    if _kernels.enabled():
        return float(_kernels.hinge_energy_terms(model, x).sum())
    dth = dihedral_angles(x, model.hinges) - model.theta_rest
    w = model.coef * dth**2
    if model.current_length:
        e = x[model.hinges[:, 1]] - x[model.hinges[:, 0]]
        w = w * np.einsum("ij,ij->i", e, e)
    return float(w.sum())


def bending_gradient(model, x: np.ndarray) -> np.ndarray:
    """Gradient of the bending energy, shape (n, 3). [N]"""
    if isinstance(model, QuadraticBending):
        return (model.q @ (x - model.rest).ravel()).reshape(x.shape)
    if _kernels.enabled():
        return _kernels.hinge_gradient(model, x)
    theta, gth, _ = _theta_derivatives(x, model.hinges, second=False)
    g_loc = _local_gradient(model, x[model.hinges], theta - model.theta_rest,
                            gth.reshape(-1, 4, 3))
    g = np.zeros_like(x, dtype=float)
    np.add.at(g, model.hinges, g_loc)
    return g


def bending_hessian(model, x: np.ndarray) -> sp.csr_matrix:
    """Exact Hessian of the bending energy, sparse (3n × 3n). [N/m]"""
    if isinstance(model, QuadraticBending):
        return model.q
    return assemble_blocks(model.hinges, hinge_hessian_blocks(model, x), len(x))


def _cross(a, b):
    """Row-wise cross product of (..., 3) arrays (real or complex), without np.cross's
    axis bookkeeping (which dominates on these small per-hinge arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _theta_gradient(xh):
    """∇θ of hinges given as (..., 4, 3) positions, shape (..., 4, 3); analytic in ``xh``
    (works on complex input)."""
    x0, x1, x2, x3 = xh[..., 0, :], xh[..., 1, :], xh[..., 2, :], xh[..., 3, :]
    e = x1 - x0
    le = np.sqrt(_dot(e, e))[..., None]
    ehat = e / le
    n1 = _cross(e, x2 - x0)
    n2 = _cross(x0 - x1, x3 - x1)
    m1 = n1 / _dot(n1, n1)[..., None]
    m2 = n2 / _dot(n2, n2)[..., None]
    g = np.empty(xh.shape, dtype=xh.dtype)
    g[..., 2, :] = -le * m1
    g[..., 3, :] = -le * m2
    g[..., 0, :] = -_dot(x2 - x1, ehat)[..., None] * m1 - _dot(x3 - x1, ehat)[..., None] * m2
    g[..., 1, :] = _dot(x2 - x0, ehat)[..., None] * m1 + _dot(x3 - x0, ehat)[..., None] * m2
    return g


_EYE12 = np.eye(12).reshape(12, 4, 3)
# ∇²(l²) of l² = |x1 − x0|² in the local dof order 3 a + c: 2 I on (0,0), (1,1), −2 I across
_HESS_LENGTH2 = np.kron(np.array([[2.0, -2.0, 0.0, 0.0], [-2.0, 2.0, 0.0, 0.0],
                                  [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]), np.eye(3))


def _theta_derivatives(x: np.ndarray, hinges: np.ndarray, second: bool = True):
    """θ (k,), ∇θ (k, 12) and, if ``second``, ∇²θ (k, 12, 12) of every hinge.

    ∇θ is the formula of the module docstring; ∇²θ its directional derivative along each of
    the 12 local coordinates by the product and quotient rules applied to the intermediate
    quantities (forward-mode differentiation written out in real arithmetic, all hinges and
    directions at once, vector components held as separate arrays), then symmetrised.
    """
    comps = np.ascontiguousarray(x.T)  # (3, n)
    # vertex positions as component rows (3, k, 1); the 12 directions as (3, 12) rows
    p0, p1, p2, p3 = (comps[:, hinges[:, v], None] for v in range(4))
    d0, d1, d2, d3 = (_EYE12[:, v].T for v in range(4))
    e, u, w = p1 - p0, p2 - p0, p3 - p1
    r2, r3 = p2 - p1, p3 - p0
    n1, n2 = _vcross(e, u), _vcross(w, e)  # n2 = (x0 − x1) × (x3 − x1)
    q1, q2 = _vdot(n1, n1), _vdot(n2, n2)
    m1, m2 = _vscale(1.0 / q1, n1), _vscale(1.0 / q2, n2)
    le = np.sqrt(_vdot(e, e))
    ehat = _vscale(1.0 / le, e)
    theta = np.arctan2(_vdot(_vcross(n1, n2), ehat), _vdot(n1, n2))[:, 0]
    a2, a3, b2, b3 = _vdot(r2, ehat), _vdot(w, ehat), _vdot(u, ehat), _vdot(r3, ehat)
    k = len(hinges)
    g = np.empty((k, 4, 3))
    for c in range(3):
        g[:, 2, c] = (-le * m1[c])[:, 0]
        g[:, 3, c] = (-le * m2[c])[:, 0]
        g[:, 0, c] = (-(a2 * m1[c] + a3 * m2[c]))[:, 0]
        g[:, 1, c] = (b2 * m1[c] + b3 * m2[c])[:, 0]
    if not second:
        return theta, g.reshape(k, 12), None
    de, du, dw = d1 - d0, d2 - d0, d3 - d1
    dr2, dr3 = d2 - d1, d3 - d0
    dn1 = tuple(a + b for a, b in zip(_vcross(de, u), _vcross(e, du), strict=True))
    dn2 = tuple(a + b for a, b in zip(_vcross(dw, e), _vcross(w, de), strict=True))
    s1, s2 = 2.0 * _vdot(n1, dn1) / q1, 2.0 * _vdot(n2, dn2) / q2
    dm1 = tuple(dn / q1 - m * s1 for dn, m in zip(dn1, m1, strict=True))
    dm2 = tuple(dn / q2 - m * s2 for dn, m in zip(dn2, m2, strict=True))
    dle = _vdot(ehat, de)
    dehat = tuple((dv - eh * dle) / le for dv, eh in zip(de, ehat, strict=True))
    da2 = _vdot(dr2, ehat) + _vdot(r2, dehat)
    da3 = _vdot(dw, ehat) + _vdot(w, dehat)
    db2 = _vdot(du, ehat) + _vdot(u, dehat)
    db3 = _vdot(dr3, ehat) + _vdot(r3, dehat)
    h = np.empty((k, 12, 4, 3))  # [hinge, direction, vertex, coordinate]
    for c in range(3):
        h[:, :, 2, c] = -dle * m1[c] - le * dm1[c]
        h[:, :, 3, c] = -dle * m2[c] - le * dm2[c]
        h[:, :, 0, c] = -(da2 * m1[c] + a2 * dm1[c] + da3 * m2[c] + a3 * dm2[c])
        h[:, :, 1, c] = db2 * m1[c] + b2 * dm1[c] + db3 * m2[c] + b3 * dm2[c]
    h = h.reshape(k, 12, 12)
    return theta, g.reshape(k, 12), 0.5 * (h + np.swapaxes(h, 1, 2))


def theta_hessian_blocks(x: np.ndarray, hinges: np.ndarray) -> np.ndarray:
    """Hessian of every hinge's dihedral angle, shape (k, 12, 12), dof order ``3 a + c``.
    [rad/m²]

    Exact: forward-mode differentiation of the analytic ∇θ, written out (see the module
    docstring).

    Parameters
    ----------
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    hinges : numpy.ndarray
        Shape (k, 4).
    """
    return _theta_derivatives(x, hinges)[2]


def hinge_hessian_blocks(model: HingeModel, x: np.ndarray) -> np.ndarray:
    """Per-hinge Hessian blocks, shape (k, 12, 12), dof order ``3 a + c``. [N/m]

    Exact: the chain rule of the module docstring on ``∇θ`` and ``∇²θ``
    (:func:`theta_hessian_blocks`); with numba, the same formulas and bits compiled
    (:func:`._kernels.hinge_blocks`).
    """
    if _kernels.enabled():
        return _kernels.hinge_blocks(model, x)
    theta, gth, hth = _theta_derivatives(x, model.hinges)
    dth = theta - model.theta_rest
    k = len(dth)
    c = model.coef
    h = gth[:, :, None] * gth[:, None, :]
    h += dth[:, None, None] * hth
    if not model.current_length:
        h *= (2.0 * c)[:, None, None]
        return h
    e = x[model.hinges[:, 1]] - x[model.hinges[:, 0]]
    f = _dot(e, e)
    h *= (2.0 * c * f)[:, None, None]
    gf = np.zeros((k, 4, 3))
    gf[:, 1] = 2.0 * e
    gf[:, 0] = -2.0 * e
    cross = gf.reshape(k, 12)[:, :, None] * gth[:, None, :]
    h += (2.0 * c * dth)[:, None, None] * (cross + np.swapaxes(cross, 1, 2))
    h += (c * dth**2)[:, None, None] * _HESS_LENGTH2
    return h


def hinge_hessian_blocks_complex_step(model: HingeModel, x: np.ndarray) -> np.ndarray:
    """Per-hinge Hessian blocks as :func:`hinge_hessian_blocks`, the former (slow) way. [N/m]

    Complex-step derivative of the whole analytic energy gradient along each of the 12 local
    coordinates, one direction at a time: an independent check of
    :func:`hinge_hessian_blocks` (tests) and the baseline of
    ``benchmarks/bench_discrete_shell.py``.
    """
    xh = x[model.hinges]
    k = len(xh)
    dth = dihedral_angles(x, model.hinges) - model.theta_rest
    gth = _theta_gradient(xh)
    h = np.empty((k, 12, 12))
    for a in range(4):
        for c in range(3):
            xc = xh.astype(complex)
            xc[:, a, c] += 1j * _CSTEP
            dth_c = dth + 1j * _CSTEP * gth[:, a, c]  # θ(x + i s δ) to first order (exact)
            g = _local_gradient(model, xc, dth_c, _theta_gradient(xc))
            h[:, :, 3 * a + c] = g.imag.reshape(k, 12) / _CSTEP
    return 0.5 * (h + np.swapaxes(h, 1, 2))
