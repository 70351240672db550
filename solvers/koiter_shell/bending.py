"""Discrete Koiter bending energy with mid-edge normals (Chen et al. 2018, seed eqs. 4–6).

Per face ``f = (p0, p1, p2)`` (counter-clockwise) the mid-edge normal ``n_i`` lives on the edge
opposite ``p_i``. This is the *average* formulation: ``n_i`` is the normalised sum of the unit
normals of the two faces sharing that edge, and on a boundary edge it is the face's own unit
normal. The normal field that is linear on the face and takes the value ``n_i`` at the midpoint
of edge ``i`` has the differential ``dn(e1) = 2 (n0 − n1)`` and ``dn(e2) = 2 (n0 − n2)`` along the
edges ``e1 = p1 − p0`` and ``e2 = p2 − p0``. The discrete second fundamental form
``b_ij = −dn(e_i) · e_j`` is then, symmetrised,

    b11 = 2 (n1 − n0)·e1,   b22 = 2 (n2 − n0)·e2,   b12 = (n1 − n0)·e2 + (n2 − n0)·e1.

(``n_i`` is exactly perpendicular to edge ``i`` here, so the two off-diagonal readings agree
before symmetrisation.) With ``ā`` the rest first fundamental form ``ā_ij = ē_i·ē_j`` and
``S = ā⁻¹ (b − b̄)`` (the change of the shape operator), the face's energy is

    W_f = (h³/12) Ā_f ‖S‖²_SV,   ‖S‖²_SV = (λ/2) tr(S)² + μ tr(S²),

``λ = E ν / (1 − ν²)``, ``μ = E / (2 (1 + ν))``, ``Ā_f = ½ √det ā`` — the per-face form of
PHYSICS.md, ``½ (h³/12) ‖ā⁻¹(b − b̄)‖²_SV √det ā``. For a cylinder of curvature κ,
``S`` has eigenvalues κ and 0 and ``W_f = ½ D κ² Ā_f`` with ``D = E h³ / (12 (1 − ν²))``: the
continuum plate energy (tested on a mesh bent into a cylinder).

Known limitation of the average formulation (measured, tested): the face's ``b`` is exact for
exact mid-edge normals, but the averaged normals are not. On the alternating-diagonal regular
mesh a cylinder costs 1.000x on interior faces in either direction, yet a uniform twist costs
3.1x; on the jittered (irregular) mesh a cylinder costs about 1.13x. Chen et al.'s per-edge
director degrees of freedom (LibShell's mid-edge angle formulations) would remove this; they are
not built. The cantilever (cylindrical bending) is unaffected; lateral buckling (torsion) is.

Derivatives: the gradient is derived by hand (reverse-mode chain rule through
``S → b → (n_i, e_j) → unit face normals → positions``, :func:`_face_gradient`) and checked
against finite differences in the tests. The Hessian is the complex-step derivative of that
analytic gradient (18 complex gradient evaluations per face, vectorised): complex-step
differentiation has no subtractive cancellation, so the sparse Hessian is exact to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from solvers.discrete_shell.mesh import assemble_blocks

_CSTEP = 1e-30  # complex step [m]; any tiny value works (no cancellation)
_PER_FACE = ("stencils", "interior", "own_share", "neighbour_share", "inverse_metric",
             "rest_curvature", "weight")


@dataclass(frozen=True)
class KoiterBending:
    """Rest data of the discrete Koiter bending energy.

    Attributes
    ----------
    stencils : numpy.ndarray
        Shape (m, 6): the face's vertices ``(p0, p1, p2)`` then, for each edge ``i`` (opposite
        ``p_i``), the vertex of the neighbouring face opposite that edge (``p_i`` itself on a
        boundary edge, where it is unused).
    interior : numpy.ndarray
        Shape (m, 3), bool: edge ``i`` of the face has a neighbour.
    own_share, neighbour_share : numpy.ndarray
        Shape (m, 3): the mid-edge normal of edge ``i`` is the normalised
        ``own_share N_f + neighbour_share N_g`` of the unit face normals. Interior edge (1, 1),
        boundary edge (1, 0), clamped edge (0, 1): a clamp prescribes the normal, which is the
        (rigid) clamped neighbour's.
    inverse_metric : numpy.ndarray
        Shape (m, 2, 2): ``ā⁻¹``. [1/m²]
    rest_curvature : numpy.ndarray
        Shape (m, 3): ``b̄ = (b̄11, b̄22, b̄12)``. [m]
    weight : numpy.ndarray
        Shape (m,): ``(h³/12) Ā_f``. [m⁵]
    lam, mu : float
        Plane-stress Lamé parameters. [Pa]
    """

    stencils: np.ndarray
    interior: np.ndarray
    own_share: np.ndarray
    neighbour_share: np.ndarray
    inverse_metric: np.ndarray
    rest_curvature: np.ndarray
    weight: np.ndarray
    lam: float
    mu: float


def face_stencils(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each face's vertices and the opposite vertices across its three edges.

    Parameters
    ----------
    triangles : numpy.ndarray
        Shape (m, 3), consistently oriented.

    Returns
    -------
    stencils : numpy.ndarray
        Shape (m, 6), as :attr:`KoiterBending.stencils`.
    interior : numpy.ndarray
        Shape (m, 3), bool.
    """
    t = np.asarray(triangles, dtype=np.int64)
    m = len(t)
    n = int(t.max()) + 1
    # directed edge opposite local vertex i: (t[i+1], t[i+2]); its opposite vertex is t[i]
    a = np.concatenate([t[:, 1], t[:, 2], t[:, 0]])
    b = np.concatenate([t[:, 2], t[:, 0], t[:, 1]])
    opp = np.concatenate([t[:, 0], t[:, 1], t[:, 2]])
    key = a * n + b
    order = np.argsort(key)
    reverse = b * n + a  # the neighbour holds the reversed directed edge
    pos = np.clip(np.searchsorted(key[order], reverse), 0, len(key) - 1)
    found = key[order][pos] == reverse
    other = np.where(found, opp[order][pos], opp)
    stencils = np.column_stack([t, other.reshape(3, m).T])
    return stencils, found.reshape(3, m).T


def _cross(u, v):
    return np.stack([u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1],
                     u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
                     u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]], axis=-1)


def _dot(u, v):
    return np.sum(u * v, axis=-1)


def _unit(c):
    length = np.sqrt(_dot(c, c))
    return c / length[..., None], length


def _kinematics(xs: np.ndarray, own_share: np.ndarray, neighbour_share: np.ndarray):
    """Normals, mid-edge normals and b of stencil positions ``xs`` (m, 6, 3)."""
    p = xs[:, :3]
    q = xs[:, 3:]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    face_n, face_len = _unit(_cross(e1, e2))
    j = np.array([1, 2, 0])
    k = np.array([2, 0, 1])
    nb_u = p[:, j] - p[:, k]
    nb_v = q - p[:, k]
    nb_n, nb_len = _unit(_cross(nb_u, nb_v))
    s = own_share[..., None] * face_n[:, None, :] + neighbour_share[..., None] * nb_n
    mid, s_len = _unit(s)
    d1, d2 = mid[:, 1] - mid[:, 0], mid[:, 2] - mid[:, 0]
    b = np.stack([2.0 * _dot(d1, e1), 2.0 * _dot(d2, e2), _dot(d1, e2) + _dot(d2, e1)], axis=-1)
    return e1, e2, face_n, face_len, nb_u, nb_v, nb_n, nb_len, mid, s_len, d1, d2, b


def _shape_change(model: KoiterBending, b):
    db = b - model.rest_curvature
    bm = np.stack([np.stack([db[:, 0], db[:, 2]], -1), np.stack([db[:, 2], db[:, 1]], -1)], -2)
    return np.einsum("mij,mjk->mik", model.inverse_metric, bm)


def _density(model: KoiterBending, shape):
    tr = shape[:, 0, 0] + shape[:, 1, 1]
    tr2 = np.einsum("mij,mji->m", shape, shape)
    return 0.5 * model.lam * tr**2 + model.mu * tr2


def _face_gradient(model: KoiterBending, xs: np.ndarray) -> np.ndarray:
    """Analytic gradient of every face's energy w.r.t. its stencil, shape (m, 6, 3). [N]"""
    (e1, e2, face_n, face_len, nb_u, nb_v, nb_n, nb_len, mid, s_len, d1, d2,
     b) = _kinematics(xs, model.own_share, model.neighbour_share)
    shape = _shape_change(model, b)
    tr = shape[:, 0, 0] + shape[:, 1, 1]
    g_shape = 2.0 * model.mu * np.swapaxes(shape, 1, 2)
    g_shape[:, 0, 0] += model.lam * tr
    g_shape[:, 1, 1] += model.lam * tr
    g_b = np.einsum("mji,mjk->mik", model.inverse_metric, g_shape) * model.weight[:, None, None]
    g11, g22, g12 = g_b[:, 0, 0], g_b[:, 1, 1], g_b[:, 0, 1] + g_b[:, 1, 0]
    g_d1 = 2.0 * g11[:, None] * e1 + g12[:, None] * e2
    g_d2 = 2.0 * g22[:, None] * e2 + g12[:, None] * e1
    g_e1 = 2.0 * g11[:, None] * d1 + g12[:, None] * d2
    g_e2 = 2.0 * g22[:, None] * d2 + g12[:, None] * d1
    g_mid = np.stack([-(g_d1 + g_d2), g_d1, g_d2], axis=1)
    g_s = (g_mid - mid * _dot(mid, g_mid)[..., None]) / s_len[..., None]
    g_face_n = np.sum(g_s * model.own_share[..., None], axis=1)
    g_nb_n = g_s * model.neighbour_share[..., None]
    g_c = (g_face_n - face_n * _dot(face_n, g_face_n)[..., None]) / face_len[..., None]
    g_nb_c = (g_nb_n - nb_n * _dot(nb_n, g_nb_n)[..., None]) / nb_len[..., None]
    grad = np.zeros(xs.shape, dtype=xs.dtype)
    g_u = _cross(e2, g_c) + g_e1  # c = e1 × e2
    g_v = _cross(g_c, e1) + g_e2
    grad[:, 1] += g_u
    grad[:, 2] += g_v
    grad[:, 0] -= g_u + g_v
    g_nu = _cross(nb_v, g_nb_c)  # c_i = (p_j − p_k) × (q_i − p_k)
    g_nv = _cross(g_nb_c, nb_u)
    for i, (j, k) in enumerate(((1, 2), (2, 0), (0, 1))):
        grad[:, j] += g_nu[:, i]
        grad[:, 3 + i] += g_nv[:, i]
        grad[:, k] -= g_nu[:, i] + g_nv[:, i]
    return grad


def koiter_bending(rest: np.ndarray, triangles: np.ndarray, thickness: float,
                   young_modulus: float, poisson_ratio: float,
                   clamped: np.ndarray | None = None) -> KoiterBending:
    """Build the discrete Koiter bending model of a rest mesh.

    Parameters
    ----------
    rest : numpy.ndarray
        Rest positions, shape (n, 3) (flat or curved). [m]
    triangles : numpy.ndarray
        Shape (m, 3), consistently oriented.
    thickness : float
        Shell thickness h. [m]
    young_modulus : float
        Young's modulus E. [Pa]
    poisson_ratio : float
        Poisson's ratio ν. [-]
    clamped : numpy.ndarray, optional
        Shape (n,), bool: vertices fixed by a clamp. A face whose three vertices are clamped
        is rigid: it has no bending energy, and across an edge it shares with a free face it
        prescribes that edge's mid-edge normal (its own unit normal).

    Returns
    -------
    KoiterBending
    """
    stencils, interior = face_stencils(triangles)
    own = np.ones(interior.shape)
    neighbour = interior.astype(float)
    area_factor = np.ones(len(stencils))
    if clamped is not None:
        clamped = np.asarray(clamped, dtype=bool)
        rigid = np.all(clamped[stencils[:, :3]], axis=1)
        # edge i of face f is clamped if f is free and the neighbour across it is rigid
        edge_clamped = interior & ~rigid[:, None] & np.all(
            clamped[stencils[:, [[1, 2], [2, 0], [0, 1]]]], axis=2) & clamped[stencils[:, 3:]]
        own[edge_clamped] = 0.0
        area_factor[rigid] = 0.0
    xs = rest[stencils]
    e1, e2 = xs[:, 1] - xs[:, 0], xs[:, 2] - xs[:, 0]
    metric = np.stack([np.stack([_dot(e1, e1), _dot(e1, e2)], -1),
                       np.stack([_dot(e1, e2), _dot(e2, e2)], -1)], -2)
    area = 0.5 * np.sqrt(np.linalg.det(metric))
    b_rest = _kinematics(xs, own, neighbour)[-1]
    e, nu = young_modulus, poisson_ratio
    return KoiterBending(stencils, interior, own, neighbour, np.linalg.inv(metric), b_rest,
                         thickness**3 / 12.0 * area * area_factor, e * nu / (1.0 - nu**2),
                         e / (2.0 * (1.0 + nu)))


def face_energies(model: KoiterBending, x: np.ndarray) -> np.ndarray:
    """Bending energy of every face, shape (m,). [J]

    Parameters
    ----------
    model : KoiterBending
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    """
    b = _kinematics(x[model.stencils], model.own_share, model.neighbour_share)[-1]
    return model.weight * _density(model, _shape_change(model, b))


def koiter_energy(model: KoiterBending, x: np.ndarray) -> float:
    """Total bending energy. [J]"""
    return float(np.sum(face_energies(model, x)))


def koiter_gradient(model: KoiterBending, x: np.ndarray) -> np.ndarray:
    """Gradient of the bending energy, shape (n, 3). [N]"""
    g = np.zeros_like(x, dtype=float)
    np.add.at(g, model.stencils, _face_gradient(model, x[model.stencils]))
    return g


def koiter_hessian(model: KoiterBending, x: np.ndarray) -> sp.csr_matrix:
    """Exact sparse Hessian of the bending energy (3n × 3n, complex step of the gradient). [N/m]

    Parameters
    ----------
    model : KoiterBending
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    """
    xs = x[model.stencils]
    m = len(xs)
    # all 18 complex-step directions in one vectorised evaluation (18 m faces)
    step = (1j * _CSTEP) * np.eye(18).reshape(18, 1, 6, 3)
    tiled = (xs[None] + step).reshape(18 * m, 6, 3)
    batch = replace(model, **{name: np.tile(getattr(model, name), (18,) + (1,) * (
        getattr(model, name).ndim - 1)) for name in _PER_FACE})
    columns = _face_gradient(batch, tiled).imag.reshape(18, m, 18) / _CSTEP
    blocks = np.transpose(columns, (1, 2, 0))  # [face, gradient dof, perturbed dof]
    blocks = 0.5 * (blocks + np.swapaxes(blocks, 1, 2))
    # a boundary edge's placeholder vertex has zero rows and columns: assembling it is harmless
    return assemble_blocks(model.stencils, blocks, len(x))
