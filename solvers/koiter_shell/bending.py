"""Discrete Koiter bending energy with mid-edge normals (Chen et al. 2018, seed eqs. 4–6).

Per face ``f = (p0, p1, p2)`` (counter-clockwise) the mid-edge normal ``n_i`` lives on the edge
opposite ``p_i``. The normal field that is linear on the face and takes the value ``n_i`` at the
midpoint of edge ``i`` has the differential ``dn(e1) = 2 (n0 − n1)`` and ``dn(e2) = 2 (n0 − n2)``
along the edges ``e1 = p1 − p0`` and ``e2 = p2 − p0``. The discrete second fundamental form
``b_ij = −dn(e_i) · e_j`` is then, symmetrised,

    b11 = 2 (n1 − n0)·e1,   b22 = 2 (n2 − n0)·e2,   b12 = (n1 − n0)·e2 + (n2 − n0)·e1.

With ``ā`` the rest first fundamental form ``ā_ij = ē_i·ē_j`` and ``S = ā⁻¹ (b − b̄)`` (the
change of the shape operator), the face's energy is

    W_f = (h³/12) Ā_f ‖S‖²_SV,   ‖S‖²_SV = (λ/2) tr(S)² + μ tr(S²),

``λ = E ν / (1 − ν²)``, ``μ = E / (2 (1 + ν))``, ``Ā_f = ½ √det ā`` — the per-face form of
PHYSICS.md, ``½ (h³/12) ‖ā⁻¹(b − b̄)‖²_SV √det ā``. For a cylinder of curvature κ, ``S`` has
eigenvalues κ and 0 and ``W_f = ½ D κ² Ā_f`` with ``D = E h³ / (12 (1 − ν²))``.

Three formulations of the mid-edge normals (:data:`NORMALS`):

``edge-director-tan`` (default)
    Chen et al.'s per-edge director degree of freedom (LibShell's mid-edge *angle*
    formulations): the director of edge ``e`` is the average ``m_e`` of its two faces' unit
    normals rotated about the edge by an angle ``φ_e``, ``n_e = cos φ_e m_e + sin φ_e (t_e × m_e)``
    with ``t_e`` the unit edge vector in a fixed direction (lower vertex index first), shared
    by both faces. The ``φ_e`` are unknowns the total energy is minimised over (an equilibrium
    is stationary in them, as in LibShell's static solver). Each face measures the director by
    its tangent: ``n_e / (n_e · N_f)`` enters ``b`` instead of ``n_e``, so that
    ``II_i = 2 h_i tan α_i`` with ``α_i`` the director's angle from the face normal ``N_f``
    (LibShell's ``MidedgeAngleTanFormulation``; the normal component of the lifted director
    drops out of ``b``, whose edges lie in the face). A state with a director 90° or more from
    a face's normal (a collapsed hinge, where tan α has its pole) is not admissible: its
    energy is +inf (:func:`face_energies`), so a line search backs off from it.
``edge-director``
    The same directors measured by their sine, ``II_i = 2 h_i sin α_i`` (LibShell's
    ``MidedgeAngleSinFormulation``): since ``n_e ⟂ t_e``, ``n_e · (p_i − q) = ±h_i sin α_i``
    for ``q`` on the edge, ``h_i`` the face's altitude. A hinge turned by θ (``α = θ/2``)
    costs ``(tan(θ/2) / sin(θ/2))² = 1 / cos²(θ/2)`` times less than with the tangent
    (tested): 0.64x the quadratic (θ²) energy at θ = 130° against the tangent's 3.6x. That
    bound lets a coarse clamp layer of a heavy hanging plate fold (measured: the bundled
    campaign's PET-100 at Γ = 489, mesh_x 20, ends behind the clamp, W/L −0.0105, where the
    tangent gives 0.0641 and the exact elastica 0.0666), which is why the tangent is the
    default. Measured (tests) for both measures: an imposed cylinder and an imposed uniform
    twist, with the directors minimised, cost the continuum energy to O(mesh spacing²) on
    regular and irregular meshes (the two agree to first order in the angles, so the
    linear stability of a flat plate — the lateral threshold — is the same with both).
``average``
    ``n_i`` is the normalised sum of the unit normals of the two faces sharing the edge
    (``φ_e ≡ 0``; LibShell's ``MidedgeAverageFormulation``). On the alternating-diagonal
    regular mesh an imposed cylinder costs 1.000x on interior faces, but a uniform twist costs
    3.1x, and on the jittered mesh a cylinder about 1.13x (measured, tested): not consistent.

On a boundary edge the average is the face's own unit normal (the director still rotates
freely with the edge directors). A clamp prescribes its edges' directors: the rigid clamped
neighbour's unit normal, no degree of freedom.

Derivatives: the gradient with respect to the positions and the director angles is derived by
hand (reverse-mode chain rule through ``S → b → (n_i, e_j) → (m_i, t_i, φ_i) → unit face
normals → positions``, :func:`_face_gradient`) and checked against finite differences in the
tests. The Hessian is the complex-step derivative of that analytic gradient (21 complex
gradient evaluations per face, vectorised): no subtractive cancellation, so the sparse Hessian
is exact to round-off. With numba, the per-face energy, the gradient and the Hessian blocks are
computed by the compiled kernels of :mod:`._kernels` (the same formulas, equal to round-off);
this module's numpy code is the reference path.

State vector: ``q = (x.ravel(), φ)``, length ``3 n + n_edges`` (``n_edges = 0`` for
``average``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import _kernels

_CSTEP = 1e-30  # complex step [m or rad]; any tiny value works (no cancellation)
_PER_FACE = ("stencils", "interior", "own_share", "neighbour_share", "inverse_metric",
             "rest_curvature", "weight", "edges", "edge_sign", "directed", "dofs")
_EDGE_PAIRS = ((1, 2), (2, 0), (0, 1))  # the vertices (j, k) of the edge opposite p_i

NORMALS = ("edge-director-tan", "edge-director", "average")
"""Mid-edge normal formulations; the first is the default."""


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
        Shape (m, 3): the averaged normal of edge ``i`` is the normalised
        ``own_share N_f + neighbour_share N_g`` of the unit face normals. Interior edge (1, 1),
        boundary edge (1, 0), clamped edge (0, 1): a clamp prescribes the normal, which is the
        (rigid) clamped neighbour's.
    inverse_metric : numpy.ndarray
        Shape (m, 2, 2): ``ā⁻¹``. [1/m²]
    rest_curvature : numpy.ndarray
        Shape (m, 3): ``b̄ = (b̄11, b̄22, b̄12)``. [m]
    weight : numpy.ndarray
        Shape (m,): ``(h³/12) Ā_f``. [m⁵]
    edges : numpy.ndarray
        Shape (m, 3), int: the global edge of face edge ``i``.
    edge_sign : numpy.ndarray
        Shape (m, 3): +1 when the face runs along its edge ``i`` (``p_j → p_k``) in the edge's
        fixed direction (lower vertex index first), −1 otherwise.
    directed : numpy.ndarray
        Shape (m, 3): 1 where the face edge's director angle enters, 0 where it is fixed
        (``average``, or a clamped edge).
    dofs : numpy.ndarray
        Shape (m, 21): the face's entries of the state vector (18 positions, 3 angles).
    free_edges : numpy.ndarray
        Shape (n_edges,), bool: director angles that are unknowns (used by a face with energy
        and not clamped).
    n_vertices : int
    normals : str
        One of :data:`NORMALS`.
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
    edges: np.ndarray
    edge_sign: np.ndarray
    directed: np.ndarray
    dofs: np.ndarray
    free_edges: np.ndarray
    n_vertices: int
    normals: str
    lam: float
    mu: float

    @property
    def tangent(self) -> bool:
        """Whether the mid-edge angles are measured by their tangent (``edge-director-tan``)."""
        return self.normals == "edge-director-tan"

    @property
    def n_edges(self) -> int:
        """Director angles in the state vector (0 for ``average``)."""
        return len(self.free_edges)

    @property
    def n_dofs(self) -> int:
        """Length of the state vector ``(x.ravel(), φ)``."""
        return 3 * self.n_vertices + self.n_edges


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


def _kinematics(model: KoiterBending, xs: np.ndarray, phis: np.ndarray):
    """Normals, directors and b of stencil positions ``xs`` (m, 6, 3), angles ``phis`` (m, 3)."""
    p = xs[:, :3]
    q = xs[:, 3:]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    face_n, face_len = _unit(_cross(e1, e2))
    j = np.array([1, 2, 0])
    k = np.array([2, 0, 1])
    nb_u = p[:, j] - p[:, k]
    nb_v = q - p[:, k]
    nb_n, nb_len = _unit(_cross(nb_u, nb_v))
    s = (model.own_share[..., None] * face_n[:, None, :]
         + model.neighbour_share[..., None] * nb_n)
    avg, s_len = _unit(s)
    tangent, t_len = _unit(p[:, k] - p[:, j])
    tangent = tangent * model.edge_sign[..., None]
    binormal = _cross(tangent, avg)
    cos, sin = np.cos(phis), np.sin(phis)
    mid = cos[..., None] * avg + sin[..., None] * binormal
    lift = _dot(mid, face_n[:, None, :]) if model.tangent else None  # cos α per face edge
    measured = mid / lift[..., None] if model.tangent else mid
    d1, d2 = measured[:, 1] - measured[:, 0], measured[:, 2] - measured[:, 0]
    b = np.stack([2.0 * _dot(d1, e1), 2.0 * _dot(d2, e2), _dot(d1, e2) + _dot(d2, e1)], axis=-1)
    return (e1, e2, face_n, face_len, nb_u, nb_v, nb_n, nb_len, avg, s_len, tangent, t_len,
            binormal, cos, sin, mid, lift, d1, d2, b)


def _shape_change(model: KoiterBending, b):
    db = b - model.rest_curvature
    bm = np.stack([np.stack([db[:, 0], db[:, 2]], -1), np.stack([db[:, 2], db[:, 1]], -1)], -2)
    return np.einsum("mij,mjk->mik", model.inverse_metric, bm)


def _density(model: KoiterBending, shape):
    tr = shape[:, 0, 0] + shape[:, 1, 1]
    tr2 = np.einsum("mij,mji->m", shape, shape)
    return 0.5 * model.lam * tr**2 + model.mu * tr2


def _face_gradient(model: KoiterBending, xs: np.ndarray, phis: np.ndarray):
    """Analytic gradient of every face's energy w.r.t. its stencil (m, 6, 3) [N] and its
    three director angles (m, 3) [J]."""
    (e1, e2, face_n, face_len, nb_u, nb_v, nb_n, nb_len, avg, s_len, tangent, t_len, binormal,
     cos, sin, mid, lift, d1, d2, b) = _kinematics(model, xs, phis)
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
    g_lifted_n = 0.0
    if model.tangent:  # measured = mid / (mid · N_f)
        g_measured = g_mid / lift[..., None]
        along = _dot(g_measured, mid)[..., None] / lift[..., None]
        g_mid = g_measured - face_n[:, None, :] * along
        g_lifted_n = -np.sum(mid * along, axis=1)
    # mid = cos φ avg + sin φ (t × avg)
    g_phi = (_dot(g_mid, binormal) * cos - _dot(g_mid, avg) * sin) * model.directed
    g_avg = cos[..., None] * g_mid + sin[..., None] * _cross(g_mid, tangent)
    g_tan = sin[..., None] * _cross(avg, g_mid) * model.edge_sign[..., None]
    g_edge = (g_tan - tangent * model.edge_sign[..., None]
              * _dot(tangent * model.edge_sign[..., None], g_tan)[..., None]) / t_len[..., None]
    g_s = (g_avg - avg * _dot(avg, g_avg)[..., None]) / s_len[..., None]
    g_face_n = np.sum(g_s * model.own_share[..., None], axis=1) + g_lifted_n
    g_nb_n = g_s * model.neighbour_share[..., None]
    g_c = (g_face_n - face_n * _dot(face_n, g_face_n)[..., None]) / face_len[..., None]
    g_nb_c = (g_nb_n - nb_n * _dot(nb_n, g_nb_n)[..., None]) / nb_len[..., None]
    grad = np.zeros(xs.shape, dtype=np.result_type(xs, phis))
    g_u = _cross(e2, g_c) + g_e1  # c = e1 × e2
    g_v = _cross(g_c, e1) + g_e2
    grad[:, 1] += g_u
    grad[:, 2] += g_v
    grad[:, 0] -= g_u + g_v
    g_nu = _cross(nb_v, g_nb_c)  # c_i = (p_j − p_k) × (q_i − p_k)
    g_nv = _cross(g_nb_c, nb_u)
    for i, (j, k) in enumerate(_EDGE_PAIRS):
        grad[:, j] += g_nu[:, i] - g_edge[:, i]
        grad[:, 3 + i] += g_nv[:, i]
        grad[:, k] += g_edge[:, i] - g_nu[:, i] - g_nv[:, i]
    return grad, g_phi


def _edges(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Global edge ids (m, 3) of the face edges, their direction signs and the edge count."""
    t = np.asarray(triangles, dtype=np.int64)
    a = t[:, [1, 2, 0]]
    b = t[:, [2, 0, 1]]
    key = np.minimum(a, b) * (int(t.max()) + 1) + np.maximum(a, b)
    unique, inverse = np.unique(key.ravel(), return_inverse=True)
    return inverse.reshape(t.shape), np.where(a < b, 1.0, -1.0), len(unique)


def koiter_bending(rest: np.ndarray, triangles: np.ndarray, thickness: float,
                   young_modulus: float, poisson_ratio: float,
                   clamped: np.ndarray | None = None,
                   normals: str = "edge-director-tan") -> KoiterBending:
    """Build the discrete Koiter bending model of a flat rest mesh.

    Parameters
    ----------
    rest : numpy.ndarray
        Rest positions, shape (n, 3). The directors start at the averaged normals
        (``φ = 0``), so the rest state is stress-free for a flat mesh. [m]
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
        prescribes that edge's director (its own unit normal).
    normals : str
        ``"edge-director-tan"`` (default), ``"edge-director"`` or ``"average"``, see
        :data:`NORMALS`.

    Returns
    -------
    KoiterBending
    """
    if normals not in NORMALS:
        raise ValueError(f"koiter-shell: unknown normals {normals!r}; expected one of"
                         f" {NORMALS}")
    stencils, interior = face_stencils(triangles)
    own = np.ones(interior.shape)
    neighbour = interior.astype(float)
    area_factor = np.ones(len(stencils))
    edge_clamped = np.zeros(interior.shape, bool)
    if clamped is not None:
        clamped = np.asarray(clamped, dtype=bool)
        rigid = np.all(clamped[stencils[:, :3]], axis=1)
        # edge i of face f is clamped if f is free and the neighbour across it is rigid
        edge_clamped = interior & ~rigid[:, None] & np.all(
            clamped[stencils[:, [[1, 2], [2, 0], [0, 1]]]], axis=2) & clamped[stencils[:, 3:]]
        own[edge_clamped] = 0.0
        area_factor[rigid] = 0.0
    n = len(rest)
    edges, sign, n_edges = _edges(triangles)
    if normals == "average":
        directed = np.zeros(interior.shape)
        free_edges = np.zeros(0, bool)
        n_edges = 0
        edges = np.zeros_like(edges)
    else:
        directed = (~edge_clamped).astype(float)
        used = (directed > 0) & (area_factor[:, None] > 0)
        free_edges = np.zeros(n_edges, bool)
        free_edges[edges[used]] = True
        free_edges[edges[edge_clamped]] = False
    dofs = np.concatenate([(3 * stencils[:, :, None] + np.arange(3)).reshape(-1, 18),
                           3 * n + edges], axis=1)
    xs = rest[stencils]
    e1, e2 = xs[:, 1] - xs[:, 0], xs[:, 2] - xs[:, 0]
    metric = np.stack([np.stack([_dot(e1, e1), _dot(e1, e2)], -1),
                       np.stack([_dot(e1, e2), _dot(e2, e2)], -1)], -2)
    area = 0.5 * np.sqrt(np.linalg.det(metric))
    e, nu = young_modulus, poisson_ratio
    model = KoiterBending(stencils, interior, own, neighbour, np.linalg.inv(metric),
                          np.zeros((len(stencils), 3)), thickness**3 / 12.0 * area * area_factor,
                          edges, sign, directed, dofs, free_edges, n, normals,
                          e * nu / (1.0 - nu**2), e / (2.0 * (1.0 + nu)))
    b_rest = _kinematics(model, xs, np.zeros(interior.shape))[-1]
    return replace(model, rest_curvature=b_rest)


def state(model: KoiterBending, x: np.ndarray, directors: np.ndarray | None = None
          ) -> np.ndarray:
    """The state vector ``(x.ravel(), φ)`` of positions (n, 3) [m] and angles [rad]
    (zeros when ``directors`` is None)."""
    phi = np.zeros(model.n_edges) if directors is None else np.asarray(directors, float)
    return np.concatenate([np.asarray(x, dtype=float).ravel(), phi])


def _split(model: KoiterBending, q: np.ndarray):
    n3 = 3 * model.n_vertices
    x = q[:n3].reshape(-1, 3)
    if model.n_edges == 0:
        return x, np.zeros(model.edges.shape, dtype=q.dtype)
    return x, q[n3:][model.edges] * model.directed


def face_energies(model: KoiterBending, q: np.ndarray) -> np.ndarray:
    """Bending energy of every face, shape (m,). [J]

    Parameters
    ----------
    model : KoiterBending
    q : numpy.ndarray
        State vector (:func:`state`).
    """
    x, phis = _split(model, q)
    if _kernels.enabled():
        return _kernels.face_energies(model, x[model.stencils], phis)
    kinematics = _kinematics(model, x[model.stencils], phis)
    energies = model.weight * _density(model, _shape_change(model, kinematics[-1]))
    if model.tangent:  # tan α diverges at a collapsed hinge: a state past it is not admissible
        lift = kinematics[-4]
        energies = np.where(np.all(lift > 0.0, axis=1) | (model.weight == 0.0), energies,
                            np.inf)
    return energies


def koiter_energy(model: KoiterBending, q: np.ndarray) -> float:
    """Total bending energy of the state ``q``. [J]"""
    return float(np.sum(face_energies(model, q)))


def koiter_gradient(model: KoiterBending, q: np.ndarray) -> np.ndarray:
    """Gradient of the bending energy w.r.t. the state vector, shape (n_dofs,). [N or J]"""
    x, phis = _split(model, q)
    if _kernels.enabled():
        return _kernels.gradient(model, x[model.stencils], phis)
    g_x, g_phi = _face_gradient(model, x[model.stencils], phis)
    g = np.zeros(model.n_dofs)
    np.add.at(g, model.dofs[:, :18], g_x.reshape(-1, 18))
    if model.n_edges:
        np.add.at(g, model.dofs[:, 18:], g_phi)
    return g


def _hessian_blocks(model: KoiterBending, xs: np.ndarray, phis: np.ndarray, k: int
                    ) -> np.ndarray:
    """Symmetrised per-face Hessian blocks (m, k, k): all k complex-step directions of the
    analytic gradient in one vectorised evaluation (k m faces)."""
    m = len(xs)
    step = (1j * _CSTEP) * np.eye(k, 21)
    tiled_x = (xs[None] + step[:, None, :18].reshape(k, 1, 6, 3)).reshape(k * m, 6, 3)
    tiled_phi = (phis[None] + step[:, None, 18:] * model.directed[None]).reshape(k * m, 3)
    batch = replace(model, **{name: np.tile(getattr(model, name), (k,) + (1,) * (
        getattr(model, name).ndim - 1)) for name in _PER_FACE})
    g_x, g_phi = _face_gradient(batch, tiled_x, tiled_phi)
    columns = np.concatenate([g_x.reshape(k, m, 18), g_phi.reshape(k, m, 3)], axis=2)
    columns = columns[:, :, :k].imag / _CSTEP
    blocks = np.transpose(columns, (1, 2, 0))  # [face, gradient dof, perturbed dof]
    blocks = 0.5 * (blocks + np.swapaxes(blocks, 1, 2))
    return blocks


def koiter_hessian_blocks(model: KoiterBending, q: np.ndarray) -> np.ndarray:
    """Per-face blocks of the exact Hessian (complex step of the gradient), shape (m, k, k)
    over each face's dofs ``model.dofs[:, :k]`` (``k`` 21, or 18 for ``average``), summed
    into the sparse Hessian by :func:`koiter_hessian`. [N/m, N/rad or J/rad²]

    Parameters
    ----------
    model : KoiterBending
    q : numpy.ndarray
        State vector (:func:`state`).
    """
    x, phis = _split(model, q)
    xs = x[model.stencils]
    k = 21 if model.n_edges else 18
    if _kernels.enabled():
        return _kernels.hessian_blocks(model, xs, phis, k, _CSTEP)
    return _hessian_blocks(model, xs, phis, k)


def koiter_hessian(model: KoiterBending, q: np.ndarray) -> sp.csr_matrix:
    """Exact sparse Hessian of the bending energy w.r.t. the state vector (complex step of
    the gradient), shape (n_dofs, n_dofs).

    Parameters
    ----------
    model : KoiterBending
    q : numpy.ndarray
        State vector (:func:`state`).
    """
    blocks = koiter_hessian_blocks(model, q)
    dof = model.dofs[:, :blocks.shape[1]]
    rows = np.broadcast_to(dof[:, :, None], blocks.shape).ravel()
    cols = np.broadcast_to(dof[:, None, :], blocks.shape).ravel()
    # a boundary edge's placeholder vertex has zero rows and columns: assembling it is harmless
    return sp.coo_matrix((blocks.ravel(), (rows, cols)),
                         shape=(model.n_dofs, model.n_dofs)).tocsr()


def relax_directors(model: KoiterBending, x: np.ndarray, directors: np.ndarray | None = None,
                    *, tol: float = 1e-12, max_iter: int = 20) -> np.ndarray:
    """The director angles that minimise the bending energy at fixed positions ``x``.

    Newton's method on the free angles (the energy is smooth and, near the averaged normals,
    nearly quadratic in them). Returns the state vector; ``average`` returns it unchanged.

    Parameters
    ----------
    model : KoiterBending
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    directors : numpy.ndarray, optional
        Starting angles (zeros by default). [rad]
    tol : float
        Stop when the largest angle update is below this. [rad]
    max_iter : int
        Newton iterations allowed.

    Raises
    ------
    RuntimeError
        If the angles do not converge within ``max_iter`` iterations.
    """
    q = state(model, x, directors)
    if model.n_edges == 0:
        return q
    free = 3 * model.n_vertices + np.flatnonzero(model.free_edges)
    for _ in range(max_iter):
        h = koiter_hessian(model, q)[free][:, free].tocsc()
        step = spla.spsolve(h, -koiter_gradient(model, q)[free])
        q[free] += step
        if float(np.max(np.abs(step))) <= tol:
            return q
    raise RuntimeError("koiter-shell: director angles did not converge at fixed positions")
