"""Projective Dynamics (Bouaziz et al. 2014) on a clamped triangle-mesh plate: the constraints,
the local step, the prefactorised global step and the plate's static relaxation.

Model
-----
The mesh is :func:`solvers.discrete_shell.mesh.plate_mesh` (flat rest state in the (x, y) plane,
the clamp row and a ghost row behind it fixed, clamping position and slope), lumped masses
:func:`solvers.discrete_shell.mesh.lumped_masses`. The elastic energy is the PD paper's sum of
constraint energies ``(w / 2) min_{p ∈ C} |A q − p|²``:

* **strain constraint** per triangle (the paper's "strain limiting" with the limits at 1, i.e.
  the deformation gradient projected onto the rotations): ``A q = F``, the 3 × 2 deformation
  gradient of the triangle, ``C`` the 3 × 2 matrices with orthonormal columns (projection: the
  polar factor ``R = F (FᵀF)^−½``, closed form for the 2 × 2 ``FᵀF``); weight
  ``w = Y_pd · area``. Linearised, this is a ν = 0 membrane of stretch modulus Y_pd. [N/m]
* **bending constraint** per interior edge (hinge ``v0 v1 | v2 v3``): ``A q = Σ K_i x_i`` with
  the rest cotangent weights of Bergou, Wardetzky, Harmon, Zorin & Grinspun 2006
  ``K = (cot α1 + cot β1, cot α0 + cot β0, −cot α0 − cot α1, −cot β0 − cot β1)`` (the mean
  curvature vector of the edge's diamond; for isometric deformations ``|K q| = 2 |e| sin(θ/2)``,
  θ the dihedral angle), ``C`` the vectors of the rest value's length, here 0 (flat rest): the
  projection is 0 and the bending energy is the *quadratic* ``(w/2)|K q|²``, Bouaziz's
  linearised bending. Weight ``w = D / Ā`` (Ā the two triangles' area): with Bergou's
  ``3/Ā`` an imposed cylinder costs 3× the plate's ½ D κ² on these meshes (PHYSICS.md, the
  Grinspun coefficient), with ``1/Ā`` it costs 1×.

Neither constraint knows a Poisson ratio: the PD plate's bending is that of its own hinge
energy (measured relaxed stiffness in :mod:`solvers.pd_plate_solver`).

Local/global iteration
----------------------
Implicit Euler (the paper's Algorithm 1) with ``s = q + h v + h² M⁻¹ f``, or its quasi-static
limit ``h = ∞`` (``M/h² = 0``, ``s`` drops out, each iteration is one local/global step on the
energy minus the work of gravity): per iteration the local step (all polar factors, vectorised)
and the global step ``(M/h² + Σ w AᵀA) q = M s/h² + Σ w Aᵀ p (+ f when h = ∞)``, whose constant
matrix (the same for x, y and z) is factorised once per case (scipy ``splu``). The clamped
vertices are eliminated. With numba (:mod:`solvers._pd_plate_kernels`, on unless
``PHYSVAL_NUMBA=0``) whole runs of iterations are compiled loops, the global step by the
banded Cholesky factor of the same matrix (also once per case): the same iteration to
round-off, about 10× faster (0.65 ms → 0.04–0.09 ms per iteration at mesh_x = 20).

Residual of the full nonlinear equations: ``r = ∇E − f`` on the free vertices (``∇E`` exact:
``Σ w Aᵀ (A q − P(A q))``), reported as ``max |r| / max |f|``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solvers import _pd_plate_kernels as kernels
from solvers.discrete_shell.mesh import PlateMesh, lumped_masses, plate_mesh


@dataclass
class PDPlate:
    """A clamped PD plate: operators, weights, masses and loads (module docstring).

    Attributes
    ----------
    mesh : PlateMesh
        The triangle mesh (rest state in the (x, y) plane).
    strain_op : scipy.sparse.csr_matrix
        ``A`` of all strain constraints, (2 m, n): rows ``2t, 2t+1`` give the two columns of
        triangle t's deformation gradient. [1/m]
    strain_weight : numpy.ndarray
        ``Y_pd · area`` per triangle (m,). [N m]
    bend_op : scipy.sparse.csr_matrix
        ``A`` of all bending constraints, (k, n). [-]
    bend_weight : numpy.ndarray
        ``D / Ā`` per hinge (k,). [N/m]
    mass : numpy.ndarray
        Lumped vertex masses (n,). [kg]
    force : numpy.ndarray
        Gravity per vertex (n, 3). [N]
    length : float
        Free length L. [m]
    """

    mesh: PlateMesh
    strain_op: sp.csr_matrix
    strain_weight: np.ndarray
    bend_op: sp.csr_matrix
    bend_weight: np.ndarray
    mass: np.ndarray
    force: np.ndarray
    length: float
    _stencil: np.ndarray | None = field(default=None, init=False, repr=False)

    def strain_stencil(self) -> np.ndarray:
        """``strain_op`` per triangle (m, 3, 2) for the compiled kernels
        (:func:`solvers._pd_plate_kernels.strain_stencil`, computed once). [1/m]"""
        if self._stencil is None:
            self._stencil = kernels.strain_stencil(self.strain_op,
                                                   np.ascontiguousarray(self.mesh.triangles))
        return self._stencil

    @property
    def free(self) -> np.ndarray:
        """Indices of the free vertices."""
        return np.flatnonzero(~self.mesh.clamped)

    @property
    def fixed(self) -> np.ndarray:
        """Indices of the clamped vertices."""
        return np.flatnonzero(self.mesh.clamped)

    def stiffness(self) -> sp.csr_matrix:
        """``Σ w AᵀA`` (n, n), the elastic part of the global matrix. [N/m]"""
        ws = np.repeat(self.strain_weight, 2)
        a, b = self.strain_op, self.bend_op
        return (a.T @ sp.diags(ws) @ a + b.T @ sp.diags(self.bend_weight) @ b).tocsr()

    def tip(self, q: np.ndarray) -> np.ndarray:
        """Position of the free edge's midpoint (3,). [m]"""
        i, j, t = self.mesh.tip
        return (1.0 - t) * q[i] + t * q[j]


def _cot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b) / np.linalg.norm(np.cross(a, b), axis=1)


def build_plate(length: float, width: float, rigidity: float, membrane_modulus: float,
                areal_density: float, mesh_x: int, gravity_vector, *,
                mesh: str = "regular") -> PDPlate:
    """The PD plate of a clamped strip.

    Parameters
    ----------
    length, width : float
        Free length L and width w. [m]
    rigidity : float
        Plate bending rigidity D. [N m]
    membrane_modulus : float
        Y_pd of the strain constraints. [N/m]
    areal_density : float
        ρ h. [kg/m²]
    mesh_x : int
        Mesh points along L (≥ 3).
    gravity_vector : array_like
        g in the plate's frame (3,), e.g. ``(0, 0, −g)`` for the cantilever. [m/s²]
    mesh : {"regular", "irregular"}
        Triangulation (:func:`solvers.discrete_shell.mesh.plate_mesh`).

    Returns
    -------
    PDPlate
    """
    for name, value in (("length", length), ("width", width), ("rigidity", rigidity),
                        ("membrane_modulus", membrane_modulus),
                        ("areal_density", areal_density)):
        if not (value > 0 and math.isfinite(value)):
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    m = plate_mesh(length, width, int(mesh_x), kind=mesh)
    rest, tris, hinges = m.rest, m.triangles, m.hinges
    n = len(rest)
    # strain: F = [x1 - x0, x2 - x0] Dm^-1, Dm the rest 2x2 edge matrix
    p = rest[tris][:, :, :2]
    dm = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (m, 2, 2)
    dm_inv = np.linalg.inv(dm)
    area = 0.5 * np.abs(np.linalg.det(dm))
    grad = np.einsum("vj,mjk->mvk", np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]]), dm_inv)
    rows = (2 * np.arange(len(tris))[:, None, None] + np.arange(2)[None, None, :])
    rows = np.broadcast_to(rows, grad.shape)
    cols = np.broadcast_to(tris[:, :, None], grad.shape)
    strain_op = sp.csr_matrix((grad.ravel(), (rows.ravel(), cols.ravel())),
                              shape=(2 * len(tris), n))
    # bending: Bergou et al.'s hinge stencil
    x0, x1, x2, x3 = (rest[hinges[:, i]] for i in range(4))
    ca0, ca1 = _cot(x1 - x0, x2 - x0), _cot(x0 - x1, x2 - x1)
    cb0, cb1 = _cot(x1 - x0, x3 - x0), _cot(x0 - x1, x3 - x1)
    k = np.column_stack([ca1 + cb1, ca0 + cb0, -ca0 - ca1, -cb0 - cb1])
    bend_op = sp.csr_matrix((k.ravel(), (np.repeat(np.arange(len(hinges)), 4),
                                         hinges.ravel())), shape=(len(hinges), n))
    hinge_area = 0.5 * (np.linalg.norm(np.cross(x1 - x0, x2 - x0), axis=1)
                        + np.linalg.norm(np.cross(x0 - x1, x3 - x1), axis=1))
    mass = lumped_masses(rest, tris, areal_density)
    force = mass[:, None] * np.asarray(gravity_vector, dtype=float)[None, :]
    return PDPlate(m, strain_op, membrane_modulus * area, bend_op, rigidity / hinge_area,
                   mass, force, float(length))


def polar_factors(f: np.ndarray) -> np.ndarray:
    """The local step of the strain constraints: closest 3 × 2 matrices with orthonormal
    columns ``R = F (FᵀF)^−½`` to each F, shape (m, 3, 2) (closed-form 2 × 2 square root)."""
    c = np.einsum("mik,mil->mkl", f, f)
    det = np.maximum(c[:, 0, 0] * c[:, 1, 1] - c[:, 0, 1] ** 2, 0.0)
    sdet = np.sqrt(det)
    trace = np.sqrt(np.maximum(c[:, 0, 0] + c[:, 1, 1] + 2.0 * sdet, 1e-300))
    root = c.copy()  # sqrt(C) = (C + sqrt(det) I) / sqrt(tr C + 2 sqrt(det))
    root[:, 0, 0] += sdet
    root[:, 1, 1] += sdet
    root /= trace[:, None, None]
    rdet = root[:, 0, 0] * root[:, 1, 1] - root[:, 0, 1] ** 2
    inv = np.empty_like(root)
    inv[:, 0, 0], inv[:, 1, 1] = root[:, 1, 1], root[:, 0, 0]
    inv[:, 0, 1] = inv[:, 1, 0] = -root[:, 0, 1]
    inv /= np.where(np.abs(rdet) > 1e-300, rdet, 1e-300)[:, None, None]
    return np.einsum("mik,mkl->mil", f, inv)


def _gradients(plate: PDPlate, q: np.ndarray) -> np.ndarray:
    """Deformation gradients (m, 3, 2) of the configuration q (n, 3)."""
    cols = plate.strain_op @ q  # (2m, 3)
    return cols.reshape(-1, 2, 3).transpose(0, 2, 1)


def projection_force(plate: PDPlate, q: np.ndarray) -> np.ndarray:
    """``Σ w Aᵀ p`` of the local step at q (n, 3); the bending projections are 0 (compiled
    when :mod:`solvers._pd_plate_kernels` is enabled). [N]"""
    if kernels.enabled():
        return kernels.projection_force(np.ascontiguousarray(q, dtype=float),
                                        np.ascontiguousarray(plate.mesh.triangles),
                                        plate.strain_stencil(), plate.strain_weight)
    r = polar_factors(_gradients(plate, q))
    weighted = (plate.strain_weight[:, None, None] * r).transpose(0, 2, 1).reshape(-1, 3)
    return plate.strain_op.T @ weighted


def pd_energy(plate: PDPlate, q: np.ndarray) -> float:
    """PD energy minus the work of gravity. [J]"""
    f = _gradients(plate, q)
    strain = 0.5 * np.sum(plate.strain_weight * np.sum((f - polar_factors(f)) ** 2, axis=(1, 2)))
    kq = plate.bend_op @ q
    bend = 0.5 * np.sum(plate.bend_weight[:, None] * kq**2)
    return float(strain + bend - np.sum(plate.force * q))


def residual(plate: PDPlate, q: np.ndarray, stiffness: sp.csr_matrix | None = None) -> np.ndarray:
    """``∇E − f`` per vertex (n, 3), exact (``∇ (w/2) dist² = w Aᵀ(A q − P(A q))``). [N]"""
    k = plate.stiffness() if stiffness is None else stiffness
    return k @ q - projection_force(plate, q) - plate.force


class GlobalStep:
    """The prefactorised global matrix ``M/h² + Σ w AᵀA`` on the free vertices (``h = ∞``:
    quasi-static, no mass term) and the local/global iteration."""

    def __init__(self, plate: PDPlate, time_step: float):
        self.plate = plate
        self.h = float(time_step)
        self.stiffness = plate.stiffness()
        self.inertia = np.zeros(plate.mass.size) if math.isinf(self.h) else plate.mass / self.h**2
        full = (self.stiffness + sp.diags(self.inertia)).tocsc()
        free, fixed = plate.free, plate.fixed
        self.free, self.fixed = free, fixed
        self.coupling = full[free][:, fixed]
        block = full[free][:, free].tocsc()
        self.lu = spla.splu(block)
        # the compiled iteration's banded Cholesky factor of the same matrix (None: numpy path)
        self.band = kernels.band_factor(block) if kernels.enabled() else None

    def iterate(self, q: np.ndarray, s: np.ndarray | None, iterations: int) -> np.ndarray:
        """``iterations`` local/global iterations from q; s is the inertial target (ignored
        when h = ∞, where gravity enters the right-hand side directly). Returns the new q."""
        plate = self.plate
        y = q.copy()
        base = plate.force if s is None or math.isinf(self.h) else self.inertia[:, None] * s
        clamp_rhs = self.coupling @ y[self.fixed]
        if self.band is not None and kernels.enabled():
            y = np.ascontiguousarray(y, dtype=float)
            kernels.iterate(y, np.ascontiguousarray(plate.mesh.triangles),
                            plate.strain_stencil(), plate.strain_weight, self.free,
                            np.ascontiguousarray(base, dtype=float),
                            np.ascontiguousarray(clamp_rhs, dtype=float), self.band,
                            int(iterations))
            return y
        for _ in range(int(iterations)):
            rhs = base + projection_force(plate, y)
            y[self.free] = self.lu.solve(rhs[self.free] - clamp_rhs)
        return y

    def residual_ratio(self, q: np.ndarray) -> float:
        """``max |∇E − f| / max |f|`` on the free vertices (the full nonlinear equations). [-]"""
        r = residual(self.plate, q, self.stiffness)[self.free]
        return float(np.max(np.abs(r)) / np.max(np.abs(self.plate.force[self.free])))
