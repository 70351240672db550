"""Static sag of the clamped plate on an adaptively remeshed triangle mesh (Arcsim-style).

The energy is the ``discrete-shell`` one (StVK membrane, :mod:`.membrane`; hinge bending,
:mod:`.bending`; lumped gravity, :func:`.mesh.lumped_masses`), minimised by discrete-shell's
damped sparse Newton (:func:`.solve.newton_at_load`: a shifted ``splu`` when the Hessian is
indefinite, Armijo backtracking; converged when a full unshifted step has
``max |Δx| ≤ tol L``) on a Hessian pattern built for each new mesh. What is new is the mesh:

1. start from the coarse regular plate mesh of spacing ≤ ``ℓ_max`` with near-square cells
   (:func:`coarse_mesh_x`, :func:`.mesh.plate_mesh`);
   solve from the isometric elastica predictor (:mod:`.predictor`);
2. remesh (:func:`.remesh.remesh`): curvature of the solved state per face → sizing
   ``clip(Δn / κ, ℓ_min, ℓ_max)`` → longest-edge bisection where edges are too long, edge
   collapse where they are much shorter than needed, Delaunay flips; new vertices take the
   flat reference positions as rest state and the interpolated current positions;
3. re-solve on the new mesh from the isometric elastica predictor, falling back to the
   interpolated state and then to load continuation from the flat plate. The interpolated state
   is the fallback, not the start, because the midpoints of split edges sit on chords and
   stretch the stiff membrane: measured at Γ = 10, sizing 10, Newton needs 53 iterations from
   it against 14 from the predictor, to the same equilibrium (H equal to 1e-15);
4. repeat 2–3 until a remeshing pass neither splits nor collapses an edge (the mesh has
   settled); if it has not after ``max_stages`` solves, ConvergenceError.

One integer, ``sizing`` = N, sets Arcsim's three sizing inputs: refine angle ``Δn = 1/N``
rad, ``ℓ_min = L / (2N)``, ``ℓ_max = 4 L / N``; N → ∞ refines everywhere (ℓ_max → 0) and
hardest where the plate bends most (the clamp). ``remesh="fixed"`` is the non-adaptive fix
(the seed's "Argus non-adaptive"): the same solve on the fixed regular mesh with ``mesh_x = N``
points along L, the ``discrete-shell`` mesh.

What adaptivity costs (measured, ``benchmarks/bench_adaptive_shell.py accuracy``: PET strips,
h = 0.25 mm, ν = 0.4, w = 0.4125 L, Γ ∈ {0.1, 1, 10, 100, 1000}, sizing N = 5, 10, 20; the
fixed regular mesh at ``mesh_x = 2N``, the adaptive mesh's finest spacing everywhere): worst
|error| of H/L, W/L against the elastica 0.285 / 0.395 / 0.374 adaptive, 0.244 / 0.250 / 0.254
fixed; adaptive against fixed 0.040 / 0.145 / 0.121. **No convergence is observed** under
refinement of the sizing tolerance: orders −0.47, 0.08 against the elastica, −1.85, 0.27
against the fixed mesh. The adaptive plate is stiffer than the fixed one where it refines
(Γ = 10: H/L 0.305 at N = 10 on 106 vertices against 0.450 fixed on 168 and 0.700 exact;
Γ = 100, W/L 0.283 → 0.305 → 0.367 as N doubles, exact 0.159), because the hinge energy's
stiffness depends on the triangulation: the mesh adapted at Γ = 10, N = 10 costs 3.68 × the
continuum energy in an imposed cylinder against 2.9 × on the regular mesh, and its linear
response (the same mesh at Γ = 0.1) is 1.76 × stiffer than the coarse regular mesh's. The
Delaunay flips add to it (H/L 0.361 without them at Γ = 10, N = 10). The stated order
:data:`OBSERVED_ORDER` = 1 (as ``discrete-shell``) only sets the Richardson u_num
``|S_N − S_N/2|``; it is not an observed one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from physval_data.errors import ConvergenceError

from .bending import BENDING_MODELS, HingeModel, hinge_model, plate_rigidity
from .membrane import membrane_model
from .mesh import (
    BlockPattern,
    build_hinges,
    lumped_masses,
    n_across,
    ordered_block_pattern,
    plate_mesh,
)
from .predictor import cylinder_stiffness_ratio, elastica_guess
from .remesh import RemeshStats, remesh
from .solve import DEFAULT_WIDTH_RATIO, DOWN, gravito_bending, newton_at_load

REMESH_MODES = ("adaptive", "fixed")
LABEL = "adaptive-shell"
OBSERVED_ORDER = 1.0
"""Order used for the Richardson u_num; none is observed (module doc: it does not converge)."""


@dataclass(frozen=True)
class AdaptiveSolution:
    """Equilibrium of the clamped plate on its final (adapted) mesh.

    Attributes
    ----------
    H, W : float
        Drop and reach of the free edge's midpoint from the clamp. [m]
    vertices, rest : numpy.ndarray
        Equilibrium and flat rest positions of the final mesh, shape (n, 3). [m]
    triangles : numpy.ndarray
        Final faces, shape (m, 3).
    n_vertices : int
        Vertices of the final mesh (ghost strip included).
    gamma : float
        Γ = 12 (1 − ν²) ρ g L³ / (E h²). [-]
    stages : int
        Static solves (one per mesh).
    splits, collapses, flips : int
        Remeshing operations over all stages.
    newton_iterations : int
        Newton iterations over all stages.
    sizing : int
        The sizing resolution N.
    remesh : str
        ``"adaptive"`` or ``"fixed"``.
    seconds : float
        Wall-clock time. [s]
    """

    H: float
    W: float
    vertices: np.ndarray = field(repr=False)
    rest: np.ndarray = field(repr=False)
    triangles: np.ndarray = field(repr=False)
    n_vertices: int
    gamma: float
    stages: int
    splits: int
    collapses: int
    flips: int
    newton_iterations: int
    sizing: int
    remesh: str
    seconds: float


@dataclass(frozen=True)
class _Plate:
    rest: np.ndarray
    triangles: np.ndarray
    membrane: object
    bending: object
    weight: np.ndarray  # m_i g [N]
    free: np.ndarray
    length: float
    rigidity: float
    pattern: BlockPattern  # free-dof Hessian pattern (triangles, then hinges) of this mesh
    constant: np.ndarray | None  # pattern data of a constant (quadratic) bending Hessian
    down: np.ndarray = field(default_factory=lambda: DOWN.copy())  # gravity direction [-]


def sizing_parameters(sizing: int, length: float) -> tuple[float, float, float]:
    """Arcsim's sizing inputs from the resolution N: (refine angle [rad], ℓ_min [m], ℓ_max [m]).

    Parameters
    ----------
    sizing : int
        N ≥ 1.
    length : float
        Free length L. [m]
    """
    if not (isinstance(sizing, int | np.integer) and sizing >= 1):
        raise ValueError(f"variant sizing={sizing!r}: {LABEL} needs a positive integer sizing"
                         " (refine angle 1/sizing rad)")
    return 1.0 / sizing, length / (2.0 * sizing), 4.0 * length / sizing


def coarse_mesh_x(length: float, width: float, size_max: float) -> int:
    """Points along L of the starting mesh: every edge ≤ ℓ_max, cells nearest to square.

    The cells are ``L/(mesh_x − 1)`` by ``w/(n_across − 1)``; their diagonals are edges, so the
    smallest ``mesh_x = m`` whose diagonal is ≤ ℓ_max is the coarsest start; among ``m`` to
    ``1.5 m`` the one with the aspect ratio closest to 1 is taken. The hinge energy's stiffness
    depends on the triangle shapes (measured, imposed cylinder after uniform bisection to
    L/40 on a 0.4125 L wide plate: 2.96 × the continuum from cells of aspect 1.1, 3.44 × from
    aspect 1.24), so bisection should start from near-square cells, as the fixed regular mesh
    has.

    Parameters
    ----------
    length, width, size_max : float
        Free length, width, largest edge length. [m]
    """
    def cell(mesh_x: int) -> tuple[float, float]:
        return length / (mesh_x - 1), width / (n_across(mesh_x, length, width) - 1)

    first = next(m for m in range(2, 10 * math.ceil(length / size_max) + 10)
                 if math.hypot(*cell(m)) <= size_max * (1.0 + 1e-9))
    feasible = [m for m in range(first, int(1.5 * first) + 1)
                if math.hypot(*cell(m)) <= size_max * (1.0 + 1e-9)]
    return min(feasible, key=lambda m: abs(math.log(cell(m)[1] / cell(m)[0])))


def _plate(rest, triangles, length, thickness, density, young_modulus, poisson_ratio,
           bending, gravity) -> _Plate:
    mem = membrane_model(rest, triangles, thickness, young_modulus, poisson_ratio)
    d = plate_rigidity(young_modulus, thickness, poisson_ratio)
    hinges = build_hinges(triangles)
    ben = hinge_model(rest, triangles, hinges, bending, d)
    weight = gravity * lumped_masses(rest, triangles, density * thickness)
    clamped = rest[:, 0] <= 1e-9 * length
    free, pattern = ordered_block_pattern((triangles, hinges), len(rest),
                                          np.flatnonzero(np.repeat(~clamped, 3)))
    constant = None if isinstance(ben, HingeModel) else pattern.scatter(ben.q, free)
    return _Plate(rest, triangles, mem, ben, weight, free, length, d, pattern, constant)


def _continuation(p: _Plate, gamma, tol, max_iter, min_step=1e-3, max_steps=200):
    x, lam, iters, steps = p.rest.copy(), 0.0, 0, 0
    dl = min(1.0, 4.0 / max(gamma, 1e-300))
    while lam < 1.0:
        steps += 1
        if steps > max_steps:
            raise ConvergenceError(f"{LABEL}: load continuation needs more than {max_steps}"
                                   f" steps (reached load factor {lam:.4g})")
        target = min(1.0, lam + dl)
        x1, it, ok, _ = newton_at_load(p, x, target, tol, max_iter)
        iters += it
        if ok:
            x, lam, dl = x1, target, min(2.0 * dl, 1.0)
        else:
            dl *= 0.5
            if dl < min_step:
                raise ConvergenceError(
                    f"{LABEL}: Newton did not converge (tol {tol:g} on max|Δx|/L, {max_iter}"
                    f" iterations) even with a load increment below {min_step:g}; reached"
                    f" load factor {lam:.4g}")
    return x, iters


def _static(p: _Plate, interpolated, gamma, tol, max_iter):
    """Equilibrium from the predictor, else from the interpolated state, else by continuation
    (see the module doc)."""
    ratio = cylinder_stiffness_ratio(p.rest, p.bending, p.rigidity)
    x, iters, ok, _ = newton_at_load(p, elastica_guess(p.rest, p.length, gamma / ratio), 1.0, tol,
                           4 * max_iter)
    if ok:
        return x, iters
    if interpolated is not None:
        x, it, ok, _ = newton_at_load(p, interpolated, 1.0, tol, 4 * max_iter)
        iters += it
        if ok:
            return x, iters
    x, it = _continuation(p, gamma, tol, max_iter)
    return x, iters + it


def free_edge_midpoint(rest: np.ndarray, x: np.ndarray, triangles: np.ndarray,
                       length: float) -> np.ndarray:
    """Current position of the rest point ``(L, 0)``, interpolated on its free-edge edge. [m]"""
    tol = 1e-9 * length
    on_edge = np.abs(rest[:, 0] - length) <= tol
    idx = np.flatnonzero(on_edge)
    idx = idx[np.argsort(rest[idx, 1])]
    y = rest[idx, 1]
    k = int(np.clip(np.searchsorted(y, 0.0), 1, len(idx) - 1))
    i, j = idx[k - 1], idx[k]
    t = (0.0 - y[k - 1]) / (y[k] - y[k - 1])
    return (1.0 - t) * x[i] + t * x[j]


def simulate_adaptive_plate(
    length: float,
    width: float,
    thickness: float,
    density: float,
    young_modulus: float,
    poisson_ratio: float,
    *,
    sizing: int = 20,
    remesh_mode: str = "adaptive",
    bending: str = "grinspun",
    gravity: float = 9.80665,
    hysteresis: float = 0.5,
    coarsen: bool = True,
    flip: bool = True,
    max_stages: int = 8,
    tol: float = 1e-9,
    max_newton_iterations: int = 50,
    sizing_override: tuple[float, float, float] | None = None,
) -> AdaptiveSolution:
    """Static sag of the clamped plate with Arcsim-style adaptive remeshing (module doc).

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
        Poisson's ratio ν. [-]
    sizing : int
        Sizing resolution N ≥ 1 (:func:`sizing_parameters`); ``mesh_x`` of the fixed mesh.
    remesh_mode : {"adaptive", "fixed"}
        Adaptive remeshing, or the fixed regular mesh (the non-adaptive fix).
    bending : str
        One of :data:`.bending.BENDING_MODELS`.
    gravity : float
        Gravitational acceleration g. [m/s²]
    hysteresis : float
        Collapse margin (edges it creates have size ≤ 1 − hysteresis). [-]
    coarsen : bool
        Whether remeshing collapses edges.
    flip : bool
        Whether remeshing flips non-Delaunay edges (Arcsim does).
    max_stages : int
        Static solves allowed before the mesh must have settled.
    tol : float
        Newton tolerance on ``max |Δx| / L``. [-]
    max_newton_iterations : int
        Newton iterations per load step (four times that from a start state).
    sizing_override : tuple of float, optional
        Explicit (refine angle [rad], ℓ_min [m], ℓ_max [m]) instead of those of ``sizing``
        (e.g. ℓ_min = ℓ_max: uniform longest-edge bisection to ℓ_min, the adaptive code's own
        fine mesh).

    Returns
    -------
    AdaptiveSolution

    Raises
    ------
    ValueError
        Bad sizing, mode or bending (the message names the variant).
    ConvergenceError
        Newton fails on some stage, or the mesh has not settled after ``max_stages`` solves.
    """
    t0 = time.perf_counter()
    refine_angle, size_min, size_max = sizing_parameters(sizing, length)
    if sizing_override is not None:
        refine_angle, size_min, size_max = sizing_override
    if remesh_mode not in REMESH_MODES:
        raise ValueError(f"variant remesh={remesh_mode!r}: {LABEL} expects one of"
                         f" {', '.join(REMESH_MODES)}")
    if bending not in BENDING_MODELS:
        raise ValueError(f"variant bending={bending!r}: {LABEL} expects one of"
                         f" {', '.join(BENDING_MODELS)}")
    gamma = gravito_bending(length, thickness, density, young_modulus, poisson_ratio, gravity)
    args = (length, thickness, density, young_modulus, poisson_ratio, bending, gravity)
    if remesh_mode == "fixed":
        pm = plate_mesh(length, width, max(2, sizing))
    else:
        pm = plate_mesh(length, width, coarse_mesh_x(length, width, size_max))
    rest, tris = pm.rest, pm.triangles
    p = _plate(rest, tris, *args)
    x, iters = _static(p, None, gamma, tol, max_newton_iterations)
    stages, totals = 1, RemeshStats(0, 0, 0)
    while remesh_mode == "adaptive":
        rest, x_start, tris, stats = remesh(rest, x, tris, refine_angle=refine_angle,
                                            size_min=size_min, size_max=size_max,
                                            hysteresis=hysteresis, coarsen=coarsen,
                                            flip=flip)
        totals = RemeshStats(totals.splits + stats.splits, totals.collapses + stats.collapses,
                             totals.flips + stats.flips)
        if not stats.changed:
            break
        if stages >= max_stages:
            raise ConvergenceError(f"{LABEL}: the mesh did not settle in {max_stages} solves"
                                   f" (Γ = {gamma:.4g}, sizing {sizing})")
        p = _plate(rest, tris, *args)
        x, it = _static(p, x_start, gamma, tol, max_newton_iterations)
        iters += it
        stages += 1
    tip = free_edge_midpoint(p.rest, x, p.triangles, length)
    return AdaptiveSolution(float(-tip[2]), float(tip[0]), x, p.rest, p.triangles, len(x),
                            gamma, stages, totals.splits, totals.collapses, totals.flips, iters,
                            int(sizing), remesh_mode, time.perf_counter() - t0)


def simulate_adaptive_plate_sweep(lengths: Sequence[float], width, thickness, density,
                                  young_modulus, poisson_ratio, **kw) -> list[AdaptiveSolution]:
    """One solve per length (each from the coarse mesh: results independent of the order).

    Parameters
    ----------
    lengths : sequence of float
        Free lengths. [m]
    width : float, sequence of float, or None
        One width, one per length, or None for ``0.4125 L``. [m]
    thickness, density, young_modulus, poisson_ratio : float
        As in :func:`simulate_adaptive_plate`.
    **kw
        Keyword arguments of :func:`simulate_adaptive_plate`.
    """
    lengths = [float(v) for v in lengths]
    if width is None:
        widths = [DEFAULT_WIDTH_RATIO * v for v in lengths]
    elif np.ndim(width) == 0:
        widths = [float(width)] * len(lengths)
    else:
        widths = [float(v) for v in width]
    return [simulate_adaptive_plate(length, w, thickness, density, young_modulus,
                                    poisson_ratio, **kw)
            for length, w in zip(lengths, widths, strict=True)]
