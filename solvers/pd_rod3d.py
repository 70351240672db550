"""The 3D Cosserat rod of ``projective-dynamics`` on Lateral Buckling: positions and per-edge
quaternion frames, solved by PD's local/global iteration.

Model (after Soler, Martin and Teschner 2018, "Cosserat rods with projective dynamics")
-------------------------------------------------------------------------------------------
Dimensionless units: L = 1, weak bending rigidity B = 1, weight per length Γ* = q L³ / B.
``n`` edges of rest length Δ = 1/n between nodes ``x_0 … x_n`` (``x_0`` at the clamp, the
origin, fixed); each edge carries a quaternion ``q_j`` (stored as a 4-vector, its frame
``R(q_j / |q_j|) = [d1 d2 d3]``); the clamp's frame sits at s = 0, joined to edge 0's by a
half-length bend-twist joint (Δ/2), so the clamp is at the origin to O(Δ²) (a first version
that clamped edge 0's frame instead converged at order 1: 17.31, 15.88, 15.25 at n = 10, 20,
40). At rest the rod lies along +x with d1 = +y (the width, vertical), d2 = +z (the thickness
normal), d3 = +x. Energies:

* **stretch-shear** per edge: ``(k Δ / 2) |(x_{j+1} − x_j)/Δ − d3(q_j)|²`` (``k`` =
  :data:`STRETCH_SHEAR` times the strong rigidity: a near-inextensible, near-unshearable rod);
* **bend-twist** per joint (interior nodes: length Δ; the clamp's: Δ/2), ``(l / 2) Σ_a K_a
  Ω_a²`` with Soler et al.'s discrete Darboux vector ``Ω = (2/l) Im(q̄_j q_{j+1})`` (material
  frame, unit quaternions) and K = (B, B_strong, C) = (1, strong_ratio, C/B): weak bending
  about d1, strong (in-plane) bending about d2, torsion about d3;
* **gravity**: nodal weights Γ* Δ (Γ* Δ / 2 at the free end) along ``ĝ``.

Both elastic energies are invariant under the scaling of each quaternion (a gauge); the
iteration renormalises every quaternion after each global step (the unit-quaternion constraint
projected exactly; the energy does not change).

Solver: PD's local/global iteration in its quasi-Newton form (Liu, Bouaziz and Kavan 2017,
"Quasi-Newton methods for real-time simulation of hyperelastic materials", who show that PD's
global step is ``u ← u − L⁻¹ ∇E(u)`` with L PD's constant global matrix): the local step
evaluates the constraint terms (here their exact gradient), the global step solves with one
constant matrix L, Cholesky-factorised once per case — the Hessian of the elastic energy at the
straight rest state plus ``|q|``'s gauge direction — with an energy-decreasing backtracking
line search (Liu et al.'s safeguard). Quasi-static (h = ∞): no mass term. This is not Soler et
al.'s solver: their local step projects the stretch-shear and bend-twist constraints onto
target positions and quaternions and their global matrix is rotation-invariant but weights the
three bend-twist directions alike; the strip needs B_strong/B = 1e3 and C ≠ B, which a PD
``Σ w AᵀA`` with rotation-free ``A`` cannot carry, so the energy here is the exact anisotropic
one and L its rest Hessian (Soler et al.'s projections were not built).

Threshold (as ``projective-dynamics-plate``, :mod:`solvers.pd_plate_lateral`): linearised about
the planar state (gravity −y, in the strong plane; z ≡ 0 by symmetry), one iteration maps a
lateral perturbation v to ``(I − L⁻¹ H) v``; lateral perturbations grow iff the smallest μ of
``H v = μ L v`` on the lateral subspace is negative. The lateral subspace is the odd one of the
z → −z symmetry: the nodes' z and the frames' material rotations about d1 and d3 (``δq = q ⊗
(0, δθ) / 2``, linear, so the reduced Hessian is exactly ``Jᵀ H J`` at an equilibrium). ``H J``
comes from central differences of the exact gradient; μ_min from the dense generalised
symmetric eigenproblem (at most ~3n lateral unknowns); Γ*_c is the zero of μ_min(Γ*) by the
secant method. The zero does not depend on L (Sylvester's inertia: L is positive definite), so
Γ*_c is that of the discrete energy; L only sets how fast the iteration would show it.

Measured (``benchmarks/bench_projective_dynamics.py --rod3d`` reprints these; C/B = 1.3,
strong ratio 1e3, loaded 2-core machine): Γ*_c = 14.7774, 14.7074, 14.6846, 14.6782 at n = 10,
20, 40, 80 (0.8, 1.8, 4.2, 14 s); successive differences 7.0e−2, 2.3e−2, 6.4e−3 (observed
order 1.62, 1.83); ``kirchhoff-rod-3d`` on the same inputs: 14.6894, 14.6793, 14.6768 at
n = 30, 60, 120 (limit ≈ 14.676), so the PD rod's errors are 0.101, 0.031, 0.0086, 0.0022
(order 1.68, 1.87, 1.97); the closed form 12.854 √(C/B) = 14.656 (strong ratio → ∞) is 0.14 %
below the capped limit. The planar relaxations take 5 iterations at Γ* = 14.7 (in-plane sag
under the strong rigidity, 2e−3 L). Large rotations are out of reach of the constant matrix:
see :mod:`solvers.pd_rod3d_lateral` (why the tilted readings are not answered).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from physval_data.errors import ConvergenceError

STRETCH_SHEAR = 1.0e2
"""Stretch-shear stiffness k over the strong rigidity (per L²). [-]"""

STRONG_RATIO_CAP = 1.0e3
"""Strong over weak bending rigidity used (the strips' real ratio is ~1e6); shifts Γ*_c by
+0.2 % at C/B = 1.3 (``kirchhoff-rod-3d`` at n = 30: 14.689 against 14.671 at 1e4)."""

EPS_FD = 1e-6
"""Central-difference step of the lateral Hessian columns (over L, radians). [-]"""

_REST_Q = np.array([0.5, 0.5, 0.5, 0.5])
"""Rotation taking (e1, e2, e3) to (e_y, e_z, e_x): the rest frame."""


@dataclass
class Rod3D:
    """A dimensionless clamped Cosserat rod (module docstring).

    Attributes
    ----------
    n : int
        Number of edges.
    stiffness : numpy.ndarray
        (K1, K2, K3) = (1, strong ratio, C/B). [-]
    stretch : float
        Stretch-shear stiffness k. [-]
    gamma : float
        Γ* = q L³ / B. [-]
    gravity : numpy.ndarray
        Unit direction of gravity. [-]
    clamp : numpy.ndarray
        Quaternion of edge 0 (fixed). [-]
    """

    n: int
    stiffness: np.ndarray
    stretch: float
    gamma: float
    gravity: np.ndarray
    clamp: np.ndarray

    @property
    def delta(self) -> float:
        return 1.0 / self.n

    def joints(self) -> np.ndarray:
        """Lengths of the bend-twist joints: Δ/2 from the clamp frame (at s = 0) to edge 0's,
        Δ between edges. [-]"""
        out = np.full(self.n, self.delta)
        out[0] = 0.5 * self.delta
        return out

    def weights(self) -> np.ndarray:
        """Nodal weights Γ* Δ (half at the free end, none at the clamp). [-]"""
        w = np.full(self.n + 1, self.gamma * self.delta)
        w[0], w[-1] = 0.0, 0.5 * self.gamma * self.delta
        return w


def make_rod(n: int, gamma: float, torsion_ratio: float, strong_ratio: float,
             tilt: float = 0.0) -> Rod3D:
    """The lateral-buckling rod: clamp frame at rest, gravity ``(0, −cos α, −sin α)`` (the
    clamp tilted by ``tilt`` = α from the vertical, expressed as gravity turned)."""
    if n < 2:
        raise ValueError(f"n must be at least 2 edges, got {n!r}")
    stiffness = np.array([1.0, float(strong_ratio), float(torsion_ratio)])
    return Rod3D(int(n), stiffness, STRETCH_SHEAR * float(strong_ratio), float(gamma),
                 np.array([0.0, -math.cos(tilt), -math.sin(tilt)]), _REST_Q.copy())


def rest_state(rod: Rod3D) -> tuple[np.ndarray, np.ndarray]:
    """Straight rod along +x, every frame the clamp's."""
    x = np.zeros((rod.n + 1, 3))
    x[:, 0] = np.linspace(0.0, 1.0, rod.n + 1)
    return x, np.tile(rod.clamp, (rod.n, 1))


def _d3(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d3 of unit quaternions (m, 4) and its Jacobian (m, 3, 4)."""
    w, a, b, c = q.T
    d3 = np.stack([2 * (a * c + w * b), 2 * (b * c - w * a), w * w - a * a - b * b + c * c], 1)
    jac = 2.0 * np.stack([np.stack([b, c, w, a], 1), np.stack([-a, -w, c, b], 1),
                          np.stack([w, -a, -b, c], 1)], 1)
    return d3, jac


def _darboux_im(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Im(ā b) of quaternion rows: a0 bv − b0 av − av × bv."""
    return a[:, :1] * b[:, 1:] - b[:, :1] * a[:, 1:] - np.cross(a[:, 1:], b[:, 1:])


def energy(rod: Rod3D, x: np.ndarray, q: np.ndarray) -> float:
    """Elastic plus gravitational energy. [-]"""
    qn = q / np.linalg.norm(q, axis=1, keepdims=True)
    d = rod.delta
    r = (x[1:] - x[:-1]) / d - _d3(qn)[0]
    chain = np.vstack([rod.clamp, qn])
    s = _darboux_im(chain[:-1], chain[1:])
    return float(0.5 * rod.stretch * d * np.sum(r * r)
                 + np.sum((2.0 / rod.joints()[:, None]) * rod.stiffness * s * s)
                 - np.sum(rod.weights() * (x @ rod.gravity)))


def gradient(rod: Rod3D, x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact gradient of :func:`energy` in (x, q) (q unnormalised: projected onto the tangent
    of the gauge)."""
    norms = np.linalg.norm(q, axis=1, keepdims=True)
    qn = q / norms
    d = rod.delta
    d3, jac = _d3(qn)
    r = (x[1:] - x[:-1]) / d - d3
    gx = np.zeros_like(x)
    gx[1:] += rod.stretch * r
    gx[:-1] -= rod.stretch * r
    gx -= rod.weights()[:, None] * rod.gravity
    gq = -rod.stretch * d * np.einsum("mij,mi->mj", jac, r)
    chain = np.vstack([rod.clamp, qn])
    a, b = chain[:-1], chain[1:]
    gs = (4.0 / rod.joints()[:, None]) * rod.stiffness * _darboux_im(a, b)
    # ds/db = [−av | a0 I − [av]x],  ds/da = [bv | −(b0 I − [bv]x)]
    gb = np.concatenate([-np.sum(a[:, 1:] * gs, 1, keepdims=True),
                         a[:, :1] * gs + np.cross(a[:, 1:], gs)], 1)
    ga = np.concatenate([np.sum(b[:, 1:] * gs, 1, keepdims=True),
                         -b[:, :1] * gs - np.cross(b[:, 1:], gs)], 1)
    gq += gb
    gq[:-1] += ga[1:]
    gq = (gq - np.sum(gq * qn, 1, keepdims=True) * qn) / norms
    return gx, gq


def _pack(x: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Free unknowns: nodes 1..n, quaternions 0..n−1."""
    return np.concatenate([x[1:].ravel(), q.ravel()])


def _unpack(rod: Rod3D, u: np.ndarray, x0: np.ndarray, q0: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    x, q = x0.copy(), q0.copy()
    k = 3 * rod.n
    x[1:] = u[:k].reshape(-1, 3)
    q[:] = u[k:].reshape(-1, 4)
    return x, q


def _free_gradient(rod: Rod3D, u: np.ndarray, x0: np.ndarray, q0: np.ndarray) -> np.ndarray:
    gx, gq = gradient(rod, *_unpack(rod, u, x0, q0))
    return _pack(gx, gq)


def global_matrix(rod: Rod3D) -> np.ndarray:
    """L: the Hessian of the elastic energy at the straight rest state (columns by central
    differences of the exact gradient) plus ``k`` on each quaternion's gauge direction."""
    x0, q0 = rest_state(rod)
    weightless = Rod3D(rod.n, rod.stiffness, rod.stretch, 0.0, rod.gravity, rod.clamp)
    u0 = _pack(x0, q0)
    size = u0.size
    out = np.empty((size, size))
    for k in range(size):
        e = np.zeros(size)
        e[k] = EPS_FD
        out[:, k] = (_free_gradient(weightless, u0 + e, x0, q0)
                     - _free_gradient(weightless, u0 - e, x0, q0)) / (2 * EPS_FD)
    out = 0.5 * (out + out.T)
    k0 = 3 * rod.n
    for j in range(rod.n):
        sl = slice(k0 + 4 * j, k0 + 4 * j + 4)
        out[sl, sl] += rod.stretch * np.outer(q0[j], q0[j])
    return out


@dataclass
class Relaxed:
    """A static state of the PD rod."""

    x: np.ndarray
    q: np.ndarray
    iterations: int

    @property
    def tip(self) -> np.ndarray:
        return self.x[-1]


def relax(rod: Rod3D, x: np.ndarray, q: np.ndarray, factor, *, max_iterations: int = 20000,
          static_tol: float = 1e-10, label: str = "") -> Relaxed:
    """Local/global iterations (module docstring) from (x, q) until the global step moves no
    unknown by more than ``static_tol`` L (and the quaternions by ``static_tol``).

    ``factor`` is ``scipy.linalg.cho_factor`` of :func:`global_matrix` (shared by the cases of
    one rod geometry).

    Raises
    ------
    ConvergenceError
        If not static within ``max_iterations``, or the line search stalls.
    """
    x, q = x.copy(), q.copy()
    u = _pack(x, q)
    e = energy(rod, x, q)
    for it in range(1, max_iterations + 1):
        step = scipy.linalg.cho_solve(factor, _free_gradient(rod, u, x, q))
        alpha = 1.0
        for _ in range(30):
            xn, qn = _unpack(rod, u - alpha * step, x, q)
            qn /= np.linalg.norm(qn, axis=1, keepdims=True)
            en = energy(rod, xn, qn)
            if en <= e + 1e-14 * abs(e):
                break
            alpha *= 0.5
        else:
            raise ConvergenceError(f"projective-dynamics: {label}line search stalled after"
                                   f" {it} iterations")
        x, q, e = xn, qn, en
        u = _pack(x, q)
        if alpha * float(np.max(np.abs(step))) < static_tol:
            return Relaxed(x, q, it)
    raise ConvergenceError(f"projective-dynamics: {label}not static after {max_iterations}"
                           f" local/global iterations (Gamma*={rod.gamma:.4g}, n={rod.n})")


def lateral_basis(rod: Rod3D, q: np.ndarray) -> np.ndarray:
    """Columns spanning the lateral (odd) perturbations of a planar state in the free
    unknowns: z of nodes 1..n; ``q ⊗ (0, e_a) / 2`` for a = 1, 3 on quaternions 0..n−1."""
    k0 = 3 * rod.n
    cols = []
    for i in range(rod.n):
        c = np.zeros(k0 + 4 * rod.n)
        c[3 * i + 2] = 1.0
        cols.append(c)
    for j in range(rod.n):
        w, v = q[j, 0], q[j, 1:]
        for axis in (0, 2):
            e = np.zeros(3)
            e[axis] = 1.0
            dq = 0.5 * np.concatenate([[-v @ e], w * e + np.cross(v, e)])
            c = np.zeros(k0 + 4 * rod.n)
            c[k0 + 4 * j: k0 + 4 * j + 4] = dq
            cols.append(c)
    return np.array(cols).T


def lowest_lateral_mode(rod: Rod3D, matrix: np.ndarray, factor, start=None
                        ) -> tuple[float, Relaxed]:
    """Smallest μ of ``H v = μ L v`` on the lateral perturbations of the relaxed planar state
    (negative: lateral perturbations grow under the iteration), and that state."""
    x0, q0 = rest_state(rod) if start is None else (start.x, start.q)
    base = relax(rod, x0, q0, factor, label="planar state: ")
    if float(np.max(np.abs(base.x[:, 2]))) > 1e-9:
        raise ConvergenceError("projective-dynamics: the planar relaxation left the plane")
    basis = lateral_basis(rod, base.q)
    u = _pack(base.x, base.q)
    hb = np.empty_like(basis)
    for k in range(basis.shape[1]):
        dv = EPS_FD * basis[:, k]
        hb[:, k] = (_free_gradient(rod, u + dv, base.x, base.q)
                    - _free_gradient(rod, u - dv, base.x, base.q)) / (2 * EPS_FD)
    h = basis.T @ hb
    h = 0.5 * (h + h.T)
    lat = basis.T @ matrix @ basis
    return float(scipy.linalg.eigh(h, lat, eigvals_only=True, subset_by_index=[0, 0])[0]), base


def lateral_threshold(n: int, torsion_ratio: float, strong_ratio: float = STRONG_RATIO_CAP,
                      *, guess: float | None = None, rtol: float = 1e-7,
                      max_evaluations: int = 20) -> float:
    """Γ*_c = (q L³ / B)_c of the PD rod: the zero of :func:`lowest_lateral_mode` in Γ* by
    the secant method. [-]

    Converges under refinement at observed order 1.8 (module docstring: 1.62, 1.83 from
    successive differences; 1.97 against ``kirchhoff-rod-3d``'s limit at n = 40 → 80).

    Raises
    ------
    ValueError
        For a non-positive torsion or strong ratio.
    ConvergenceError
        If the planar state does not relax or the secant does not settle.
    """
    if not (torsion_ratio > 0 and strong_ratio > 0):
        raise ValueError("torsion_ratio and strong_ratio must be positive")
    rod = make_rod(n, 1.0, torsion_ratio, strong_ratio)
    matrix = global_matrix(rod)
    factor = scipy.linalg.cho_factor(matrix)
    guess = 12.854 * math.sqrt(torsion_ratio) if guess is None else guess

    def mu(gamma: float) -> float:
        rod.gamma = gamma
        return lowest_lateral_mode(rod, matrix, factor)[0]

    a, b = 0.95 * guess, 1.05 * guess
    fa, fb = mu(a), mu(b)
    for _ in range(max_evaluations):
        if fb == fa:
            break
        c = b - fb * (b - a) / (fb - fa)
        c = min(max(c, 0.25 * min(a, b)), 4.0 * max(a, b))
        if abs(c - b) < rtol * abs(c):
            return float(c)
        a, fa, b = b, fb, c
        fb = mu(b)
    raise ConvergenceError(f"projective-dynamics: no lateral threshold found (secant on the"
                           f" lowest lateral mode did not settle; n={n})")
