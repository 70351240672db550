"""Static equilibrium of a clamped discrete Koiter shell sagging under its own weight.

Total energy ``E(x) = E_membrane(x) + E_bending(x) + λ Σ_i m_i g z_i``:

* membrane: the StVK energy of the discrete first fundamental form per face,
  ``h Ā_f ‖½ ā⁻¹(a − ā)‖²_SV`` (seed eq. 5). ``ā⁻¹ a`` is similar to ``FᵀF`` of the
  constant-strain triangle (``a = Dsᵀ Ds``, ``ā = Dmᵀ Dm``, ``F = Ds Dm⁻¹``), so the traces are
  equal and this is exactly :mod:`solvers.discrete_shell.membrane`, which is reused;
* bending: the discrete second fundamental form per face with mid-edge normals
  (:mod:`.bending`, seed eq. 6); with the edge directors (default) the unknowns are the
  positions and one director angle per edge, the state vector of :func:`.bending.state`;
* gravity: lumped masses ``m_i = ρ h Σ A_t / 3``.

Minimised over the free vertices (and the free director angles) by Newton's method with the
exact sparse Hessian (membrane: analytic; bending: complex step of the hand-derived gradient),
assembled into a free-dof CSC pattern fixed once per mesh, the free dofs listed in a
fill-reducing order (:func:`solvers.discrete_shell.mesh.fill_reducing_order`); SuperLU then
factorises with that order and diagonal pivots, kept when the solve's backward error is at
round-off (:func:`solvers.discrete_shell.solve.newton_direction`), else with its own ordering
and partial pivoting (measured at mesh_x 30: 16 ms instead of 66 ms, half the fill).
If the factorisation fails or the step is not a descent direction, a positive shift ``μ I`` is
added (the Hessian was indefinite there); an Armijo backtracking line search on the energy
follows. Convergence: a full, unshifted Newton step with ``max |Δx| ≤ tol · L`` and
``max |Δφ| ≤ tol``. Start (director angles relaxed at fixed positions first): the isometric
elastica predictor of
:mod:`solvers.discrete_shell.predictor` at the model's own Γ (the discrete Koiter energy costs
1× the continuum energy of a cylinder, so no stiffness correction is applied); if Newton fails
from there, load continuation from the flat plate. In a sweep, each length continues from the
previous equilibrium (:func:`simulate_cantilever_koiter_sweep`). Any failure raises
:class:`physval_data.errors.ConvergenceError`: no unconverged shape is returned.

Mesh: that of :mod:`solvers.discrete_shell.mesh`, its points moved toward the clamp by
``x = L (x₀/L)^p`` with ``p`` growing with Γ (:func:`clamp_grading`; uniform up to Γ = 10).
A hanging plate bends in a clamp layer of length about L/√Γ; on the uniform mesh of the
default 20 points that layer is unresolved from Γ ≈ 50 and the free end swings behind the
clamp at Γ ≈ 240 (W/L −0.047 against the elastica's +0.10, bundled campaign), which left the
cantilever grade resting on a huge u_num (``refine``). Graded, W/L at Γ = 237 is within 9 %
(mesh_x 20) and 1.9 % (40) of the elastica, order about 2.

Clamp: the mesh fixes the vertices at ``x = 0`` and a ghost row behind them (mirroring the
first column). The ghost faces are rigid, but their normals enter the mid-edge
normals of the clamp edge; their own bending energy is not counted (they are not part of the
free plate). The clamp edge's director is the flat clamp's normal (no angle unknown).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from physval_data.errors import ConvergenceError
from solvers.discrete_shell.membrane import (
    membrane_energy,
    membrane_gradient,
    membrane_hessian_blocks,
    membrane_model,
)
from solvers.discrete_shell.mesh import (
    MESH_KINDS,
    BlockPattern,
    PlateMesh,
    dof_block_pattern,
    fill_reducing_order,
    lumped_masses,
)
from solvers.discrete_shell.mesh import plate_mesh as _plate_mesh
from solvers.discrete_shell.predictor import elastica_guess
from solvers.discrete_shell.solve import (
    DEFAULT_WIDTH_RATIO,
    ShellSolution,
    gravito_bending,
    newton_direction,
    warm_started_sweep,
)

from .bending import (
    NORMALS,
    KoiterBending,
    koiter_bending,
    koiter_energy,
    koiter_gradient,
    koiter_hessian_blocks,
    relax_directors,
    state,
)

__all__ = ["DEFAULT_WIDTH_RATIO", "simulate_cantilever_koiter",
           "simulate_cantilever_koiter_sweep"]


_DOWN = np.array([0.0, 0.0, -1.0])  # gravity along −z: the cantilever


@dataclass(frozen=True)
class _Problem:
    mesh: PlateMesh
    membrane: object
    bending: KoiterBending
    weight: np.ndarray  # m_i g [N]
    free: np.ndarray  # free entries of the state vector (positions, then director angles)
    length: float
    down: np.ndarray = field(default_factory=_DOWN.copy)  # gravity direction, plate frame
    with_bending: bool = True  # False: membrane only (exact on planar states, where b ≡ 0)


_PATTERNS: dict = {}  # free-dof Hessian patterns by topology and free dofs (a sweep shares one)
_PATTERNS_KEPT = 8


def _pattern(triangles: np.ndarray, bending: KoiterBending, free: np.ndarray,
             ordered: bool = False) -> tuple[np.ndarray, BlockPattern]:
    """The free dofs and the Hessian pattern of the membrane's triangle blocks and the
    bending's face blocks over them, row and column ``k`` being dof ``free[k]``; with
    ``ordered`` the free dofs are first listed in a fill-reducing order. Built once per mesh
    topology and set of free dofs, and reused across Newton steps and a sweep's lengths."""
    key = (bending.n_dofs, triangles.tobytes(), bending.dofs.tobytes(), free.tobytes(), ordered)
    if key not in _PATTERNS:
        sets = [(3 * triangles[:, :, None] + np.arange(3)).reshape(-1, 9),
                bending.dofs[:, :21 if bending.n_edges else 18]]
        if ordered:
            free = free[fill_reducing_order(dof_block_pattern(sets, bending.n_dofs, free))]
        while len(_PATTERNS) >= _PATTERNS_KEPT:
            _PATTERNS.pop(next(iter(_PATTERNS)))
        _PATTERNS[key] = free, dof_block_pattern(sets, bending.n_dofs, free)
        if ordered:  # the pattern of the ordered dofs as they are then looked up
            _PATTERNS[key[:3] + (free.tobytes(), False)] = _PATTERNS[key]
    return _PATTERNS[key]


def clamp_grading(gamma: float) -> float:
    """Power p of the cantilever mesh's grading toward the clamp, ``x = L (x₀/L)^p``. [-]

    A hanging plate bends in a clamp layer of length about ``L / √Γ`` (the bending length
    ``√(D / T)`` under the tension ``T ≈ ρ g h L`` of its own weight); a uniform mesh of 20
    points along L leaves it unresolved from Γ ≈ 50 (measured: at Γ = 237 the free end swings
    behind the clamp, W/L −0.047 where the elastica gives +0.10). ``p = 1`` (uniform) up to
    Γ = 10, then ``1 + 0.6 log10(Γ/10)``, at most 2.5: the same map at every resolution, so
    Richardson's pair is one mesh family.

    Not enough at the default 20 points from Γ ≈ 500 (measured, PET-100 of the bundled
    campaign, Γ = 489, p = 2.01: three elements in the layer L/√(2Γ) = 0.032 L; the midline's
    segments leave the clamp at 135°, 102°, 102°, 92°, the free end behind it, W/L −0.010
    against the elastica's 0.067; at 40 points 6°, 8°, 12°, 18°, … and W/L 0.0645). Newton
    started from the 40-point equilibrium interpolated onto the 20-point mesh folds too
    (E −0.04895 J, the fold −0.04946 J): no smooth minimum there. Measuring the clamped edges
    with the bisector of the face and clamp normals (``2 h sin(α/2)``, monotone to 180°,
    instead of ``h sin α``) only moves the fold one element out (W/L −0.017): not the clamp's
    normal treatment but the unresolved layer. Untested hypothesis: the sine measure of the
    mid-edge angles (α = θ/2 at an edge turned by θ) charges a 130° turn 0.64x its quadratic
    energy, so a coarse layer can fold; LibShell's tangent formulation would charge it 3.6x.
    """
    return float(np.clip(1.0 + 0.6 * math.log10(max(gamma, 1e-300) / 10.0), 1.0, 2.5))


def graded_mesh(pm: PlateMesh, length: float, power: float) -> PlateMesh:
    """The mesh with its points moved along x by ``x = L (x₀/L)^power`` (topology kept); the
    ghost row behind the clamp mirrors the first column."""
    if power == 1.0:
        return pm
    rest = pm.rest.copy()
    s = rest[:, 0] / length
    mapped = length * np.abs(s) ** power
    first = float(np.min(mapped[s > 0.0]))
    rest[:, 0] = np.where(s >= 0.0, mapped, -first * (s / np.min(s)))
    return replace(pm, rest=rest)


def koiter_mesh(length: float, width: float, mesh_x: int, mesh: str, seed: int,
                gamma: float | None = None) -> PlateMesh:
    """The plate mesh of a solve: :func:`solvers.discrete_shell.mesh.plate_mesh`, graded
    toward the clamp by :func:`clamp_grading` of ``gamma`` (None: uniform)."""
    pm = _plate_mesh(length, width, int(mesh_x), mesh, seed)
    return pm if gamma is None else graded_mesh(pm, length, clamp_grading(gamma))


def _build(length, width, thickness, density, young_modulus, poisson_ratio, *, mesh_x, mesh,
           gravity, seed, normals="edge-director-tan", across=None, gamma=None) -> _Problem:
    if mesh not in MESH_KINDS:
        raise ValueError(f"koiter-shell: unknown mesh kind {mesh!r}; expected one of {MESH_KINDS}")
    if normals not in NORMALS:
        raise ValueError(f"koiter-shell: unknown normals {normals!r}; expected one of {NORMALS}")
    for name, v in (("length", length), ("width", width), ("thickness", thickness),
                    ("density", density), ("young_modulus", young_modulus)):
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"koiter-shell: {name} must be positive and finite, got {v!r}")
    if not -1.0 < poisson_ratio < 0.5:
        raise ValueError(f"koiter-shell: poisson_ratio must be in (-1, 0.5), got {poisson_ratio!r}")
    if int(mesh_x) < 3:
        raise ValueError(f"koiter-shell: mesh_x must be at least 3, got {mesh_x!r}")
    if across is None:
        pm = koiter_mesh(length, width, int(mesh_x), mesh, seed, gamma)
    else:  # the mesh of a plate with this many points across, scaled to this width
        nominal = length * int(across) / int(mesh_x)  # round(mesh_x w / L) = across
        pm = _plate_mesh(length, nominal, int(mesh_x), mesh, seed)
        pm = replace(pm, rest=pm.rest * np.array([1.0, width / nominal, 1.0]))
    mem = membrane_model(pm.rest, pm.triangles, thickness, young_modulus, poisson_ratio)
    ben = koiter_bending(pm.rest, pm.triangles, thickness, young_modulus, poisson_ratio,
                         clamped=pm.clamped, normals=normals)
    weight = gravity * lumped_masses(pm.rest, pm.triangles, density * thickness)
    free = np.concatenate([np.flatnonzero(np.repeat(~pm.clamped, 3)),
                           3 * len(pm.rest) + np.flatnonzero(ben.free_edges)])
    free = _pattern(mem.triangles, ben, free, ordered=True)[0]
    return _Problem(pm, mem, ben, weight, free, length)


def _positions(p: _Problem, q: np.ndarray) -> np.ndarray:
    return q[:3 * len(p.weight)].reshape(-1, 3)


def _energy(p: _Problem, q: np.ndarray, lam: float) -> float:
    x = _positions(p, q)
    bending = koiter_energy(p.bending, q) if p.with_bending else 0.0
    return (membrane_energy(p.membrane, x) + bending
            - lam * float(np.dot(p.weight, x @ p.down)))


def _gradient(p: _Problem, q: np.ndarray, lam: float) -> np.ndarray:
    x = _positions(p, q)
    g = koiter_gradient(p.bending, q) if p.with_bending else np.zeros(p.bending.n_dofs)
    g[:x.size] += (membrane_gradient(p.membrane, x) - lam * p.weight[:, None] * p.down).ravel()
    return g[p.free]


def _hessian(p: _Problem, q: np.ndarray) -> sp.csc_matrix:
    """Exact Hessian of the total energy on the free dofs ``p.free`` (CSC, the pattern of
    :func:`_pattern`). [N/m, N/rad, J/rad²]"""
    blocks = [membrane_hessian_blocks(p.membrane, _positions(p, q))]
    if p.with_bending:
        blocks.append(koiter_hessian_blocks(p.bending, q))
    return _pattern(p.membrane.triangles, p.bending, p.free)[1].matrix(blocks)


def _direction(h: sp.csc_matrix, g: np.ndarray) -> tuple[np.ndarray, bool]:
    """Solve ``H d = −g``, shifting H by ``μ I`` until d is a descent direction
    (:func:`solvers.discrete_shell.solve.newton_direction`, SuperLU's default options when the
    diagonal pivots are not accurate)."""
    d, shifted, _ = newton_direction(h, g, fallback={}, solver="koiter-shell")
    return d, shifted


def _step_size(p: _Problem, d: np.ndarray) -> float:
    """``max |Δx| / L`` over positions and ``max |Δφ|`` over director angles. [-]"""
    is_angle = p.free >= 3 * len(p.weight)
    size = float(np.max(np.abs(d[~is_angle]))) / p.length if (~is_angle).any() else 0.0
    return max(size, float(np.max(np.abs(d[is_angle]))) if is_angle.any() else 0.0)


def _newton(p: _Problem, q: np.ndarray, lam: float, tol: float, max_iter: int):
    """Minimise at a fixed load factor. Returns (q, iterations, converged, step_norm)."""
    q = np.array(q, dtype=float)
    e = _energy(p, q, lam)
    step_norm = math.inf
    for it in range(1, max_iter + 1):
        g = _gradient(p, q, lam)
        d, shifted = _direction(_hessian(p, q), g)
        step_norm = _step_size(p, d)
        slope = float(np.dot(g, d))
        # round-off of the energy: relative to its terms' size, not to their (cancelling) sum
        allowance = 1e-12 * (abs(e) + lam * float(np.dot(p.weight,
                                                         np.abs(_positions(p, q) @ p.down))))
        alpha = 1.0
        while True:
            trial = q.copy()
            trial[p.free] += alpha * d
            et = _energy(p, trial, lam)
            if et <= e + 1e-4 * alpha * slope + allowance:
                break
            alpha *= 0.5
            if alpha < 1e-10:
                return q, it, False, step_norm
        q, e = trial, et
        if not shifted and alpha == 1.0 and step_norm <= tol:
            return q, it, True, step_norm
    return q, max_iter, False, step_norm


def _start(p: _Problem, x: np.ndarray) -> np.ndarray:
    """State vector at positions ``x`` with the director angles relaxed at fixed ``x``."""
    try:
        return relax_directors(p.bending, x)
    except (RuntimeError, ValueError):  # leave the angles to the full Newton
        return state(p.bending, x)


def _continuation(p: _Problem, x: np.ndarray, lam: float, tol: float, max_iter: int,
                  first_step: float, min_step: float, max_steps: int):
    """Load continuation from an equilibrium ``x`` at load factor ``lam`` up to 1: a failed
    step is halved, a successful one doubles the next."""
    dl = min(first_step, 1.0 - lam)
    iters = steps = 0
    step_norm = math.nan
    while lam < 1.0:
        if steps >= max_steps:
            raise ConvergenceError(f"koiter-shell: load continuation needs more than {max_steps}"
                                   f" steps (reached load factor {lam:.4g})")
        target = min(1.0, lam + dl)
        x1, it, ok, sn = _newton(p, x, target, tol, max_iter)
        iters += it
        if ok:
            x, lam, step_norm, steps, dl = x1, target, sn, steps + 1, min(2.0 * dl, 1.0)
            continue
        dl *= 0.5
        if dl < min_step:
            raise ConvergenceError(
                f"koiter-shell: Newton did not converge (tol {tol:g} on max|Δx|/L, {max_iter}"
                f" iterations) even with a load increment below {min_step:g}; reached load"
                f" factor {lam:.4g}")
    return x, iters, steps, step_norm


def _equilibrium(p: _Problem, gamma: float, tol: float, max_newton_iterations: int,
                 min_load_step: float, max_load_steps: int,
                 warm: tuple[np.ndarray, float] | None = None):
    """Equilibrium at full load: from ``warm`` (positions at load factor lam0) by load
    continuation, else from the elastica predictor at Γ, else by load continuation from the
    flat plate. Returns (q, iterations, load steps, step norm); raises ConvergenceError."""
    if warm is not None:  # a neighbouring equilibrium at load factor lam0: continue from it
        x0, lam0 = warm
        return _continuation(p, _start(p, x0), lam0, tol, max_newton_iterations, 1.0 - lam0,
                             min_load_step, max_load_steps)
    q, iters, ok, step_norm = _newton(p, _start(p, elastica_guess(p.mesh.rest, p.length,
                                                                  gamma)),
                                      1.0, tol, 8 * max_newton_iterations)
    if ok:
        return q, iters, 1, step_norm
    # fall back: load continuation from the flat plate
    q, it, steps, step_norm = _continuation(
        p, state(p.bending, p.mesh.rest), 0.0, tol, max_newton_iterations,
        min(1.0, 4.0 / max(gamma, 1e-300)), min_load_step, max_load_steps)
    return q, iters + it, steps, step_norm


def simulate_cantilever_koiter(
    length: float,
    width: float,
    thickness: float,
    density: float,
    young_modulus: float,
    poisson_ratio: float,
    *,
    mesh_x: int = 30,
    mesh: str = "regular",
    gravity: float = 9.80665,
    seed: int = 0,
    normals: str = "edge-director-tan",
    graded: bool = True,
    tol: float = 1e-9,
    max_newton_iterations: int = 50,
    min_load_step: float = 1e-3,
    max_load_steps: int = 200,
    _warm: tuple[np.ndarray, float] | None = None,
) -> ShellSolution:
    """Static sag of a discrete Koiter plate clamped along its edge ``x = 0``.

    Parameters
    ----------
    length : float
        Free length L. [m]
    width : float
        Width w. [m]
    thickness : float
        Thickness h. [m]
    density : float
        Mass density ρ. [kg/m³]
    young_modulus : float
        Young's modulus E. [Pa]
    poisson_ratio : float
        Poisson's ratio ν, in (−1, 0.5). [-]
    mesh_x : int
        Mesh points along L (``max(2, round(mesh_x w / L))`` across w), at least 3.
    mesh : str
        ``"regular"`` or ``"irregular"`` (see :func:`solvers.discrete_shell.mesh.plate_mesh`).
    gravity : float
        Gravitational acceleration g (along −z). [m/s²]
    seed : int
        Seed of the irregular mesh.
    normals : str
        Mid-edge normals: ``"edge-director-tan"`` (default), ``"edge-director"`` or
        ``"average"`` (:data:`solvers.koiter_shell.bending.NORMALS`).
    graded : bool
        Grade the mesh toward the clamp by Γ (:func:`clamp_grading`; default), else uniform.
    tol : float
        Newton stops when a full, unshifted step has ``max |Δx| ≤ tol L``. [-]
    max_newton_iterations : int
        Newton iterations per load step (eight times that from the predictor).
    min_load_step : float
        Smallest load-factor increment before giving up. [-]
    max_load_steps : int
        Accepted load steps allowed.

    Returns
    -------
    ShellSolution
        ``bending = "koiter"``.

    Raises
    ------
    ConvergenceError
        If the static solve does not converge.
    """
    t0 = time.perf_counter()
    gamma = gravito_bending(length, thickness, density, young_modulus, poisson_ratio, gravity)
    p = _build(length, width, thickness, density, young_modulus, poisson_ratio, mesh_x=mesh_x,
               mesh=mesh, gravity=gravity, seed=seed, normals=normals,
               gamma=gamma if graded else None)
    q, iters, steps, step_norm = _equilibrium(p, gamma, tol, max_newton_iterations,
                                              min_load_step, max_load_steps, _warm)
    x = _positions(p, q)
    i, j, t = p.mesh.tip
    tip = (1.0 - t) * x[i] + t * x[j]
    residual = float(np.linalg.norm(_gradient(p, q, 1.0))
                     / np.linalg.norm(p.weight[~p.mesh.clamped]))
    return ShellSolution(float(-tip[2]), float(tip[0]), x, p.mesh.triangles, iters, True, len(x),
                         gamma, steps, step_norm, residual, "koiter", mesh, int(mesh_x),
                         time.perf_counter() - t0)


def simulate_cantilever_koiter_sweep(
    lengths: Sequence[float],
    width: float | Sequence[float] | None,
    thickness: float,
    density: float,
    young_modulus: float,
    poisson_ratio: float,
    **kw,
) -> list[ShellSolution]:
    """Solve a series of lengths, shortest first, warm-starting each from the previous one.

    Parameters
    ----------
    lengths : sequence of float
        Free lengths. [m]
    width : float, sequence of float, or None
        One width for all, one per length, or None for ``0.4125 L`` (the seed's w/L). [m]
    thickness, density, young_modulus, poisson_ratio : float
        As in :func:`simulate_cantilever_koiter`.
    **kw
        Keyword arguments of :func:`simulate_cantilever_koiter`.

    Returns
    -------
    list of ShellSolution
        In the order of ``lengths``. When the mesh topology is unchanged and Γ grew by less
        than 1/0.9, the solve starts from the previous (shorter) equilibrium, its displacement
        scaled by the length ratio (nearly an equilibrium at the load factor Γ_prev/Γ), and load
        continuation reaches full load. Otherwise the elastica predictor at full load starts the
        solve: measured, it converges in fewer Newton iterations than continuation from a
        neighbour two times shorter in Γ (the thin membrane makes Newton take damped steps of
        about h until it is within its quadratic range, whatever the start).
    """
    def gamma_of(length):
        return gravito_bending(length, thickness, density, young_modulus, poisson_ratio,
                               kw.get("gravity", 9.80665))

    return warm_started_sweep(
        lengths, width,
        lambda length, w: koiter_mesh(length, w, int(kw.get("mesh_x", 30)),
                                      kw.get("mesh", "regular"), kw.get("seed", 0),
                                      gamma_of(length) if kw.get("graded", True) else None),
        gamma_of,
        lambda length, w, warm: simulate_cantilever_koiter(
            length, w, thickness, density, young_modulus, poisson_ratio, _warm=warm, **kw),
        "koiter-shell")
