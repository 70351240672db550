"""The discrete rod of ``projective-dynamics``: its constraints, their projections (the local
step), the PD energy with its exact gradient and Hessian, and the constant global matrix.

See :mod:`solvers.projective_dynamics` for the model; this module holds the pieces that do not
depend on time stepping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from physval_data.errors import ConvergenceError

CLAMPED = 2
"""Vertices 0 and 1 (the clamped edge) are fixed."""


@dataclass
class PDRod:
    """Geometry, weights and masses of the discrete PD rod (see the module docstring).

    Attributes
    ----------
    length : float
        Free length L. [m]
    rest_edge : float
        Rest edge length Δ. [m]
    stretch_weight : float
        ``w = EA_pd / Δ`` of every strain constraint. [N/m]
    bend_weight : float
        ``w = B / Δ³`` of every bending constraint. [N/m]
    bend_radius : float
        Length of the rest Laplacian ``2 Δ sin(κ̄ Δ / 2)``, signed like κ̄. [m]
    mass : numpy.ndarray
        Lumped vertex masses (n,). [kg]
    force : numpy.ndarray
        Gravity on each vertex (n, 2). [N]
    clamp : numpy.ndarray
        Positions of the two clamped vertices (2, 2). [m]
    """

    length: float
    rest_edge: float
    stretch_weight: float
    bend_weight: float
    bend_radius: float
    mass: np.ndarray
    force: np.ndarray
    clamp: np.ndarray

    @property
    def n(self) -> int:
        """Number of vertices."""
        return self.mass.size

    def straight(self) -> np.ndarray:
        """The straight rest configuration along +x (n, 2). [m]"""
        y = np.zeros((self.n, 2))
        y[:, 0] = -0.5 * self.rest_edge + self.rest_edge * np.arange(self.n)
        return y


def build_rod(length: float, bending_rigidity: float, stretching_rigidity: float,
              mass_per_length: float, n_vertices: int, *, natural_curvature: float = 0.0,
              gravity: float = 9.80665) -> PDRod:
    """The discrete PD rod of a clamped cantilever.

    Parameters
    ----------
    length : float
        Free length L from the clamp. [m]
    bending_rigidity : float
        B. [N m²]
    stretching_rigidity : float
        EA_pd of the strain constraints. [N]
    mass_per_length : float
        μ. [kg/m]
    n_vertices : int
        Number of vertices n ≥ 4, the two clamped ones included.
    natural_curvature : float
        Rest curvature in the vertical plane, positive curling upward. [1/m]
    gravity : float
        g along −z. [m/s²]

    Returns
    -------
    PDRod
    """
    n = int(n_vertices)
    if n < 4:
        raise ValueError("n_vertices must be at least 4")
    delta = length / (n - 1.5)
    mass = np.full(n, mass_per_length * delta)
    mass[-1] *= 0.5
    force = np.zeros((n, 2))
    force[:, 1] = -mass * gravity
    clamp = np.array([[-0.5 * delta, 0.0], [0.5 * delta, 0.0]])
    return PDRod(length=float(length), rest_edge=delta,
                 stretch_weight=stretching_rigidity / delta,
                 bend_weight=bending_rigidity / delta**3,
                 bend_radius=2.0 * delta * math.sin(0.5 * natural_curvature * delta),
                 mass=mass, force=force, clamp=clamp)


def edges_of(y: np.ndarray) -> np.ndarray:
    """Edge vectors ``x_{j+1} − x_j`` (n − 1, 2). [m]"""
    return y[1:] - y[:-1]


def _laplacians(y: np.ndarray) -> np.ndarray:
    return y[:-2] - 2.0 * y[1:-1] + y[2:]


def _rescale(d: np.ndarray, radius: float, fallback: np.ndarray) -> np.ndarray:
    """Closest points of the circle ``|p| = |radius|`` to each row of ``d`` (the local step);
    rows with ``d = 0`` use the direction ``fallback``."""
    norm = np.sqrt(np.einsum("ij,ij->i", d, d))
    direction = np.where(norm[:, None] > 0, d / np.where(norm > 0, norm, 1.0)[:, None], fallback)
    return abs(radius) * direction


def _bend_fallback(y: np.ndarray, rod: PDRod) -> np.ndarray:
    """Direction of the rest Laplacian in the frame of the current edges (its sign: κ̄)."""
    t = edges_of(y)
    t = t[:-1] + t[1:]
    t /= np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None]
    normal = np.stack([-t[:, 1], t[:, 0]], axis=1)
    return np.sign(rod.bend_radius) * normal


def projections(y: np.ndarray, rod: PDRod) -> tuple[np.ndarray, np.ndarray]:
    """The local step: projection of every strain and bending differential. [m]"""
    edges = _rescale(edges_of(y), rod.rest_edge, np.array([1.0, 0.0]))
    if rod.bend_radius == 0.0:
        bends = np.zeros((rod.n - 2, 2))
    else:
        bends = _rescale(_laplacians(y), rod.bend_radius, _bend_fallback(y, rod))
    return edges, bends


def pd_energy(y: np.ndarray, rod: PDRod) -> float:
    """PD energy minus the work of gravity, ``Σ (w/2) |A q − P(A q)|² − f·q``. [J]"""
    edges, bends = projections(y, rod)
    stretch = 0.5 * rod.stretch_weight * np.sum((edges_of(y) - edges) ** 2)
    bend = 0.5 * rod.bend_weight * np.sum((_laplacians(y) - bends) ** 2)
    return float(stretch + bend - np.sum(rod.force * y))


def pd_gradient(y: np.ndarray, rod: PDRod) -> np.ndarray:
    """Gradient of the PD energy minus gravity, ``∇E − f``, per vertex (n, 2). [N]

    ``∇ (w/2) dist(A q, C)² = w Aᵀ (A q − P_C(A q))``.
    """
    edges, bends = projections(y, rod)
    ge = rod.stretch_weight * (edges_of(y) - edges)
    gb = rod.bend_weight * (_laplacians(y) - bends)
    g = np.zeros_like(y)
    g[:-1] -= ge
    g[1:] += ge
    g[:-2] += gb
    g[1:-1] -= 2.0 * gb
    g[2:] += gb
    return g - rod.force


def _circle_hessian(d: np.ndarray, radius: float, weight: float) -> np.ndarray:
    """Hessians (m, 2, 2) of ``(w/2)(|d| − |r|)²`` with respect to each row of d."""
    norm = np.maximum(np.sqrt(np.einsum("ij,ij->i", d, d)), 1e-300)
    t = d / norm[:, None]
    tt = np.einsum("ij,ik->ijk", t, t)
    eye = np.eye(2)[None]
    return weight * (tt + (1.0 - abs(radius) / norm)[:, None, None] * (eye - tt))


def pd_hessian(y: np.ndarray, rod: PDRod) -> np.ndarray:
    """Exact Hessian of the PD energy on the free DOFs (dense, interleaved x, z). [N/m]"""
    n = rod.n
    full = np.zeros((2 * n, 2 * n))

    def add(stencil, blocks):
        for a, ca in enumerate(stencil):
            for b, cb in enumerate(stencil):
                for k, block in enumerate(blocks):
                    i, j = 2 * (k + a), 2 * (k + b)
                    full[i:i + 2, j:j + 2] += ca * cb * block

    add((-1.0, 1.0), _circle_hessian(edges_of(y), rod.rest_edge, rod.stretch_weight))
    if rod.bend_radius == 0.0:
        bend = np.broadcast_to(rod.bend_weight * np.eye(2), (n - 2, 2, 2))
    else:
        bend = _circle_hessian(_laplacians(y), rod.bend_radius, rod.bend_weight)
    add((1.0, -2.0, 1.0), bend)
    return full[2 * CLAMPED:, 2 * CLAMPED:]


def static_check(y: np.ndarray, rod: PDRod) -> tuple[float, float]:
    """Newton correction ``max |K⁻¹ (∇E − f)| / L`` and the smallest eigenvalue of K.

    Returns ``(inf, λ_min)`` when K is not positive definite (not a stable equilibrium).
    """
    k = pd_hessian(y, rod)
    lowest = float(np.linalg.eigvalsh(k)[0])
    if not lowest > 0:
        return math.inf, lowest
    delta = np.linalg.solve(k, pd_gradient(y, rod)[CLAMPED:].ravel())
    return float(np.max(np.abs(delta)) / rod.length), lowest


def energy_minimum(y: np.ndarray, rod: PDRod, *, max_iter: int = 60,
                   tol: float = 1e-10) -> np.ndarray:
    """Equilibrium of the PD energy by Newton's method with the exact Hessian, from ``y``.

    Not part of the PD solver: it gives the state the local/global iterations converge to, so
    the iteration's bias and the energy's own discretisation error can be told apart.

    Raises
    ------
    ConvergenceError
        If the Hessian is not positive definite or Newton does not converge.
    """
    y = y.copy()
    for _ in range(max_iter):
        k = pd_hessian(y, rod)
        try:
            factor = np.linalg.cholesky(k)
        except np.linalg.LinAlgError:
            raise ConvergenceError("PD energy Hessian not positive definite") from None
        g = pd_gradient(y, rod)[CLAMPED:].ravel()
        step = np.linalg.solve(factor.T, np.linalg.solve(factor, g))
        y[CLAMPED:] -= step.reshape(-1, 2)
        if np.max(np.abs(step)) < tol * rod.length:
            return y
    raise ConvergenceError("Newton on the PD energy did not converge")


def global_matrix(rod: PDRod, time_step: float) -> tuple[np.ndarray, np.ndarray]:
    """The constant global matrix ``M/h² + Σ w AᵀA`` (the same for x and z) on the free
    vertices, and its coupling to the clamped ones.

    Returns
    -------
    matrix : numpy.ndarray
        (n − 2, n − 2), symmetric positive definite. [N/m]
    clamp_terms : numpy.ndarray
        ``K_fc x_clamp`` (n − 2, 2), moved to the right-hand side. [N]
    """
    n, ws, wb = rod.n, rod.stretch_weight, rod.bend_weight
    full = np.zeros((n, n))
    j = np.arange(n - 1)
    np.add.at(full, (j, j), ws)
    np.add.at(full, (j + 1, j + 1), ws)
    np.add.at(full, (j, j + 1), -ws)
    np.add.at(full, (j + 1, j), -ws)
    stencil = (1.0, -2.0, 1.0)
    k = np.arange(n - 2)
    for a, ca in enumerate(stencil):
        for b, cb in enumerate(stencil):
            np.add.at(full, (k + a, k + b), wb * ca * cb)
    full[np.arange(n), np.arange(n)] += rod.mass / time_step**2
    return full[CLAMPED:, CLAMPED:], full[CLAMPED:, :CLAMPED] @ rod.clamp
