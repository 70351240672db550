"""Static equilibrium of a clamped triangle-mesh plate sagging under its own weight.

Total energy ``E(x) = E_membrane(x) + E_bending(x) − λ Σ_i m_i g x_i · d`` (lumped masses
``m_i = ρ h Σ A_t / 3``; gravity direction ``d``, :data:`DOWN` = −z for the cantilever, turned
by a tilted clamp in :mod:`.lateral_tilt`), minimised over the free vertices by Newton's method:

* sparse exact Hessian (closed-form membrane blocks, exact hinge blocks, scattered into the
  free-dof CSC pattern fixed once per mesh; scipy ``splu``; with numba the energy, gradient
  and Hessian run as compiled kernels, :mod:`._kernels`, bit for bit the numpy path's); if
  the factorisation fails or the step is not a descent direction, a positive shift ``μ I``
  (μ grown ×10 from ``1e-3`` of the smallest diagonal entry) is added — the Hessian was
  indefinite there;
* backtracking (Armijo) line search on the total energy, with a round-off allowance of
  ``1e-12 (|E| + λ Σ m_i g |x_i · d|)`` (energy differences below that are not resolvable; the
  gravity term's size counts because on a tilted clamp's nearly planar states the terms
  cancel, and for the hanging cantilever it changes nothing: measured, the bundled campaign's
  H and W are bitwise the same);
* load continuation: the load factor λ ramps gravity from 0 (or from a warm start) to 1; a step
  that fails is halved and retried, a step that succeeds grows the next one ×2.

Start: the isometric elastica predictor (:mod:`.predictor`) at full load; only if Newton fails
from there does the solve fall back to load continuation from the flat plate (slow: a flat
start makes Newton crawl, see the predictor's docstring).

Convergence criterion (per load step): the Newton step is a descent step of the unshifted
Hessian with ``max |Δx| ≤ tol · L`` (displacement increment relative to the free length), after
which it is taken whole, without the line search: the energy change of so small a step is below
the energy's round-off, and the line search used to reject it on round-off alone (the former
code then hovered at the equilibrium until ``max_newton_iterations``: 200 iterations and a
fall-back to load continuation in 6 of the 30 bundled ``linear`` solves).

Stability: an equilibrium whose Hessian has a negative eigenvalue (a saddle,
which Newton can reach: the former code returned three on the bundled campaign, at Γ = 29 to
2076) is left along that eigenvector and solved again (:func:`unstable_direction`). Failure
(``max_newton_iterations`` reached at a load increment below ``min_load_step``, line search
stalled, ``max_load_steps`` exhausted, only saddles) raises
:class:`physval_data.errors.ConvergenceError`.

Clamp: the vertices at ``x = 0`` and a ghost row at ``x = −dx`` are fixed in their rest
positions (clamping position and slope); the free length is exactly L from ``x = 0``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from physval_data.errors import ConvergenceError

from . import _kernels
from .bending import (
    BENDING_MODELS,
    HingeModel,
    bending_energy,
    bending_gradient,
    hinge_hessian_blocks,
    hinge_model,
    plate_rigidity,
)
from .membrane import (
    membrane_energy,
    membrane_gradient,
    membrane_hessian_blocks,
    membrane_model,
)
from .mesh import (
    MESH_KINDS,
    BlockPattern,
    PlateMesh,
    lumped_masses,
    ordered_block_pattern,
    plate_mesh,
)
from .predictor import cylinder_stiffness_ratio, elastica_guess, matching_gamma

DEFAULT_WIDTH_RATIO = 0.4125  # w/L of the paper's cantilever plates
DOWN = np.array([0.0, 0.0, -1.0])
"""Gravity direction of the cantilever, along −z (a tilted clamp turns it, see
:mod:`.lateral_tilt`)."""


@dataclass(frozen=True)
class ShellSolution:
    """Equilibrium of the clamped plate.

    Attributes
    ----------
    H : float
        Vertical drop of the free edge's midpoint below the clamp (positive when sagging). [m]
    W : float
        Horizontal reach of the free edge's midpoint from the clamp edge. [m]
    vertices : numpy.ndarray
        Equilibrium positions, shape (n, 3), ghost row included. [m]
    triangles : numpy.ndarray
        Shape (m, 3).
    newton_iterations : int
        Newton iterations over all load steps (failed attempts included).
    converged : bool
        Always True for a returned solution (failure raises ConvergenceError).
    n_vertices : int
        Vertices of the mesh, ghost row included.
    gamma : float
        Gravito-bending parameter Γ = 12 (1 − ν²) ρ g L³ / (E h²). [-]
    load_steps : int
        Accepted load-continuation steps.
    step_norm : float
        ``max |Δx| / L`` of the last Newton step. [-]
    residual : float
        Final ``‖∇E‖ / ‖f_gravity‖`` on the free dofs (informative; round-off in the stiff
        membrane forces keeps it above ~1e-8). [-]
    bending, mesh : str
        Bending model and mesh kind.
    mesh_x : int
        Mesh points along the free length.
    seconds : float
        Wall-clock time of the solve. [s]
    predictor_ratio : float
        Stiffness ratio ``s_mesh`` the elastica predictor used (:mod:`.predictor`); NaN for a
        warm start. [-]
    """

    H: float
    W: float
    vertices: np.ndarray = field(repr=False)
    triangles: np.ndarray = field(repr=False)
    newton_iterations: int
    converged: bool
    n_vertices: int
    gamma: float = math.nan
    load_steps: int = 0
    step_norm: float = math.nan
    residual: float = math.nan
    bending: str = "grinspun"
    mesh: str = "regular"
    mesh_x: int = 0
    seconds: float = 0.0
    predictor_ratio: float = math.nan


@dataclass(frozen=True)
class _Problem:
    mesh: PlateMesh
    membrane: object
    bending: object
    weight: np.ndarray  # m_i g, shape (n,) [N]
    free: np.ndarray  # free dof indices into the flattened (3n) vector
    length: float
    rigidity: float  # D [N m]
    pattern: BlockPattern | None = None  # free-dof Hessian pattern (triangles, then hinges)
    constant: np.ndarray | None = None  # pattern data of a constant (quadratic) bending Hessian
    down: np.ndarray = field(default_factory=lambda: DOWN.copy())  # gravity direction [-]


def gravito_bending(length, thickness, density, young_modulus, poisson_ratio, gravity):
    """Γ = 12 (1 − ν²) ρ g L³ / (E h²) of a plate. [-]"""
    return 12.0 * (1.0 - poisson_ratio**2) * density * gravity * length**3 / (
        young_modulus * thickness**2
    )


def _build(length, width, thickness, density, young_modulus, poisson_ratio, *, mesh_x,
           bending, mesh, gravity, seed) -> _Problem:
    if bending not in BENDING_MODELS:
        raise ValueError(f"unknown bending model {bending!r}; expected one of {BENDING_MODELS}")
    if mesh not in MESH_KINDS:
        raise ValueError(f"unknown mesh kind {mesh!r}; expected one of {MESH_KINDS}")
    for name, v in (("length", length), ("width", width), ("thickness", thickness),
                    ("density", density), ("young_modulus", young_modulus)):
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"{name} must be positive and finite, got {v!r}")
    if not -1.0 < poisson_ratio < 0.5:
        raise ValueError(f"poisson_ratio must be in (-1, 0.5), got {poisson_ratio!r}")
    pm = plate_mesh(length, width, mesh_x, mesh, seed)
    mem = membrane_model(pm.rest, pm.triangles, thickness, young_modulus, poisson_ratio)
    d = plate_rigidity(young_modulus, thickness, poisson_ratio)
    ben = hinge_model(pm.rest, pm.triangles, pm.hinges, bending, d)
    weight = gravity * lumped_masses(pm.rest, pm.triangles, density * thickness)
    free, pattern = _pattern(pm, np.flatnonzero(np.repeat(~pm.clamped, 3)))
    constant = None if isinstance(ben, HingeModel) else pattern.scatter(ben.q, free)
    return _Problem(pm, mem, ben, weight, free, length, d, pattern, constant)


_PATTERNS: dict = {}  # free-dof Hessian patterns by mesh topology (a sweep's lengths share one)
_PATTERNS_KEPT = 4


def _pattern(pm: PlateMesh, free: np.ndarray) -> tuple[np.ndarray, BlockPattern]:
    """The free dofs in fill-reducing order and the Hessian pattern in that order
    (:func:`.mesh.ordered_block_pattern`), built once per mesh topology and reused across a
    sweep."""
    key = (len(pm.rest), pm.triangles.tobytes(), pm.hinges.tobytes(), free.tobytes())
    if key not in _PATTERNS:
        if len(_PATTERNS) >= _PATTERNS_KEPT:
            _PATTERNS.pop(next(iter(_PATTERNS)))
        _PATTERNS[key] = ordered_block_pattern((pm.triangles, pm.hinges), len(pm.rest), free)
    return _PATTERNS[key]


def _energy(p: _Problem, x: np.ndarray, lam: float) -> float:
    # x @ −down is exactly z for the cantilever's down (0, 0, −1)
    return (membrane_energy(p.membrane, x) + bending_energy(p.bending, x)
            + lam * float(np.dot(p.weight, x @ -p.down)))


def _gradient(p: _Problem, x: np.ndarray, lam: float) -> np.ndarray:
    g = membrane_gradient(p.membrane, x) + bending_gradient(p.bending, x)
    g -= lam * p.weight[:, None] * p.down
    return g.ravel()[p.free]


def _hessian(p: _Problem, x: np.ndarray) -> sp.csc_matrix:
    """Exact Hessian of the total energy on the free dofs (CSC, the fixed pattern). [N/m]

    With numba (:mod:`._kernels`, unless switched off) the blocks are computed and scattered
    element by element by :func:`._kernels.hessian_data`, else built as arrays and binned by
    :meth:`.mesh.BlockPattern.matrix`; the same formulas in the same operation order.
    """
    if _kernels.enabled():
        hinge = p.bending if p.constant is None else None
        data = _kernels.hessian_data(p.pattern, p.membrane, hinge, x)
        if p.constant is not None:
            data += p.constant
        pat = p.pattern
        return sp.csc_matrix((data, pat.indices, pat.indptr), shape=(pat.size, pat.size))
    blocks = [membrane_hessian_blocks(p.membrane, x)]
    if p.constant is None:
        blocks.append(hinge_hessian_blocks(p.bending, x))
    return p.pattern.matrix(blocks, p.constant)


# SuperLU on the pattern's own fill-reducing order (the free dofs are listed in it), diagonal
# pivots only: an LDU factorisation of the symmetric matrix with no ordering or pivot search
# of its own, a third of the time of the threshold-pivoting factorisation below. Diagonal
# pivots are not backward stable for every indefinite matrix, so the solve is kept only if it
# stayed on the diagonal and its normwise backward error ‖H x − g‖∞ / (‖H‖∞ ‖x‖∞ + ‖g‖∞) is at
# round-off (after one step of iterative refinement if needed; measured on the bundled
# campaign: ~1e-16, as the threshold-pivoting solve's); otherwise the threshold-pivoting
# factorisation is used.
_SPLU_DIAGONAL = {"permc_spec": "NATURAL", "diag_pivot_thresh": 0.0,
                  "options": {"SymmetricMode": True}}
_BACKWARD_ERROR = 1e-14  # accepted normwise backward error of the diagonal-pivot solve [-]
_USE_DIAGONAL = True  # False: threshold pivoting only (the former path; tests, benchmarks)
_FIT_RATIO = False  # sweeps fit the predictor's stiffness ratio (simulate_cantilever_plate_sweep)
# SuperLU for a structurally symmetric matrix: minimum-degree ordering on A + Aᵀ, diagonal
# pivots preferred (partial pivoting still taken below 0.1 of the column maximum) — about half
# the fill and time of the default COLAMD ordering on these plate Hessians.
_SPLU_OPTIONS = {"permc_spec": "MMD_AT_PLUS_A", "diag_pivot_thresh": 0.1,
                 "options": {"SymmetricMode": True}}


def _max_column_sum(h: sp.csc_matrix) -> float:
    """``‖H‖₁ = max_j Σ_i |H_ij|`` of a canonical CSC matrix, summed as
    ``abs(h).sum(axis=0).max()`` does (``np.add.reduceat`` over the columns' data), without
    building the intermediate matrices."""
    sums = np.zeros(h.shape[1])
    nonempty = np.flatnonzero(np.diff(h.indptr))
    if len(nonempty):
        sums[nonempty] = np.add.reduceat(np.abs(h.data), h.indptr[nonempty])
    return float(sums.max())


def _diagonal_solve(h: sp.csc_matrix, g: np.ndarray):
    """``H⁻¹ g`` by the diagonal-pivot factorisation (see :data:`_SPLU_DIAGONAL`): (x,
    solve), or None if that factorisation left the diagonal or is not accurate."""
    try:
        lu = spla.splu(h, **_SPLU_DIAGONAL)
    except RuntimeError:  # exactly zero pivot
        return None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    x = lu.solve(g)
    scale = _max_column_sum(h)
    for refined in (False, True):
        r = g - h @ x
        if not np.all(np.isfinite(r)):
            return None
        size = scale * float(np.max(np.abs(x))) + float(np.max(np.abs(g)))
        if float(np.max(np.abs(r))) <= _BACKWARD_ERROR * size:
            return x, lu.solve
        if not refined:
            x = x + lu.solve(r)
    return None


def newton_direction(h: sp.csc_matrix, g: np.ndarray, *, fallback: dict | None = None,
                     solver: str = "discrete-shell"):
    """Solve ``H d = −g``, shifting H by ``μ I`` until d is a descent direction: the
    diagonal-pivot factorisation in H's own order when it is accurate (:func:`_diagonal_solve`,
    unless ``_USE_DIAGONAL`` is off), else SuperLU with ``fallback`` options (default
    :data:`_SPLU_OPTIONS`; koiter-shell passes ``{}``, SuperLU's defaults, because the
    minimum-degree order of A + Aᵀ took 1.7 s instead of 66 ms per factorisation there, at
    mesh_x 30). Returns (d, shifted, solve).

    Raises
    ------
    ConvergenceError
        No descent direction even with a large shift (the message names ``solver``).
    """
    options = _SPLU_OPTIONS if fallback is None else fallback
    mu = 0.0
    eye = None  # the shift's identity and base, built only when a shift is needed
    for _ in range(40):
        m = h + mu * eye if mu else h
        fast = _diagonal_solve(m, g) if _USE_DIAGONAL else None
        try:
            if fast is not None:
                x, solve = fast
            else:
                lu = spla.splu(m, **options)
                x, solve = lu.solve(g), lu.solve
            d = -x
            if np.all(np.isfinite(d)) and float(np.dot(g, d)) < 0.0:
                return d, mu > 0.0, solve
        except RuntimeError:  # exactly singular factor
            pass
        if eye is None:
            base = 1e-3 * max(float(np.min(np.abs(h.diagonal()))), 1e-300)
            eye = sp.identity(h.shape[0], format="csc")
        mu = base if mu == 0.0 else 10.0 * mu
    raise ConvergenceError(f"{solver}: no descent direction even with a large Hessian shift")


def newton_at_load(p: _Problem, x: np.ndarray, lam: float, tol: float, max_iter: int):
    """Minimise at fixed load factor ``lam`` by damped Newton (module doc). ``p``: anything with
    the fields of :class:`_Problem` but ``mesh`` (the adaptive solver passes its own).
    Returns (x, iterations, converged, step_norm)."""
    x = x.copy()
    flat = x.reshape(-1)
    e = _energy(p, x, lam)
    step_norm = math.inf
    for it in range(1, max_iter + 1):
        g = _gradient(p, x, lam)
        d, shifted, _ = newton_direction(_hessian(p, x), g)
        step_norm = float(np.max(np.abs(d))) / p.length
        if not shifted and step_norm <= tol:  # converged: the full step, no line search
            trial = flat.copy()
            trial[p.free] += d
            return trial.reshape(x.shape), it, True, step_norm
        slope = float(np.dot(g, d))
        # round-off of the energy: relative to its terms' size, not to their sum (which
        # cancels on a tilted clamp's nearly planar states: measured, Newton then stalled at
        # max |Δx| / L = 4e-12 with its energy differences at 1e-21 J, below 1e-12 |E|)
        allowance = 1e-12 * (abs(e) + lam * float(np.dot(p.weight, np.abs(x @ p.down))))
        alpha = 1.0
        while True:
            trial = flat.copy()
            trial[p.free] += alpha * d
            xt = trial.reshape(x.shape)
            et = _energy(p, xt, lam)
            if et <= e + 1e-4 * alpha * slope + allowance:
                break
            alpha *= 0.5
            if alpha < 1e-10:
                return x, it, False, step_norm
        x, flat, e = xt, trial, et
    return x, max_iter, False, step_norm


def _continuation(p: _Problem, x: np.ndarray, lam0: float, tol: float, max_iter: int,
                  first_step: float, min_step: float, max_steps: int):
    lam = lam0
    total_iters = 0
    steps = 0
    step_norm = math.nan
    dl = min(first_step, 1.0 - lam)
    while lam < 1.0:
        if steps + 1 > max_steps:
            raise ConvergenceError(
                f"discrete-shell: load continuation needs more than {max_steps} steps "
                f"(reached load factor {lam:.4g})")
        target = min(1.0, lam + dl)
        x1, it, ok, sn = newton_at_load(p, x, target, tol, max_iter)
        total_iters += it
        if ok:
            x, lam, step_norm = x1, target, sn
            steps += 1
            dl = min(2.0 * dl, 1.0)
        else:
            dl *= 0.5
            if dl < min_step:
                raise ConvergenceError(
                    f"discrete-shell: Newton did not converge (tol {tol:g} on max|Δx|/L, "
                    f"{max_iter} iterations) even with a load increment below {min_step:g}; "
                    f"reached load factor {lam:.4g}")
    return x, total_iters, steps, step_norm


def _tip(pm: PlateMesh, x: np.ndarray) -> tuple[float, float]:
    i, j, t = pm.tip
    p = (1.0 - t) * x[i] + t * x[j]
    return float(-p[2]), float(p[0])


def _solution(p, x, iters, steps, step_norm, gamma, bending, mesh, mesh_x, t0,
              ratio=math.nan) -> ShellSolution:
    h_drop, w_reach = _tip(p.mesh, x)
    g = _gradient(p, x, 1.0)
    f = p.weight[~p.mesh.clamped]
    res = float(np.linalg.norm(g) / np.linalg.norm(f))
    return ShellSolution(h_drop, w_reach, x, p.mesh.triangles, iters, True, len(x), gamma,
                         steps, step_norm, res, bending, mesh, mesh_x, time.perf_counter() - t0,
                         ratio)


def simulate_cantilever_plate(
    length: float,
    width: float,
    thickness: float,
    density: float,
    young_modulus: float,
    poisson_ratio: float,
    *,
    mesh_x: int = 40,
    bending: str = "grinspun",
    mesh: str = "regular",
    gravity: float = 9.80665,
    seed: int = 0,
    tol: float = 1e-9,
    max_newton_iterations: int = 50,
    min_load_step: float = 1e-3,
    max_load_steps: int = 200,
    _warm: np.ndarray | None = None,
    _ratio: float | None = None,
) -> ShellSolution:
    """Static sag of a plate clamped along its edge ``x = 0``, under its own weight.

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
    mesh_x : int
        Mesh points along L (``max(2, round(mesh_x w / L))`` across w).
    bending : str
        One of ``"grinspun"``, ``"arcsim"``, ``"arcsim-fixed"``, ``"linear"``.
    mesh : str
        ``"regular"`` or ``"irregular"``.
    gravity : float
        Gravitational acceleration g (along −z). [m/s²]
    seed : int
        Seed of the irregular mesh.
    tol : float
        Newton stops when ``max |Δx| ≤ tol L`` for a full, unshifted step. [-]
    max_newton_iterations : int
        Newton iterations allowed per load step (four times that from the predictor).
    min_load_step : float
        Smallest load-factor increment before giving up. [-]
    max_load_steps : int
        Accepted load steps allowed.

    Returns
    -------
    ShellSolution

    Raises
    ------
    ConvergenceError
        If the static solve does not converge.
    """
    t0 = time.perf_counter()
    p = _build(length, width, thickness, density, young_modulus, poisson_ratio, mesh_x=mesh_x,
               bending=bending, mesh=mesh, gravity=gravity, seed=seed)
    gamma = gravito_bending(length, thickness, density, young_modulus, poisson_ratio, gravity)
    iters = 0
    ratio = math.nan
    if _warm is not None:
        x0, lam0 = _warm, 1.0
    else:  # isometric elastica predictor at the mesh's effective stiffness, full load
        ratio = (_ratio if _ratio is not None
                 else cylinder_stiffness_ratio(p.mesh.rest, p.bending, p.rigidity))
        x0, lam0 = elastica_guess(p.mesh.rest, length, gamma / ratio), 1.0
    # the predictor gets 4x the budget
    x, it, ok, sn = newton_at_load(p, x0, lam0, tol, 4 * max_newton_iterations)
    iters += it
    if ok and lam0 == 1.0:
        steps = 1
    else:  # fall back: load continuation from the flat plate
        first = min(1.0, 4.0 / max(gamma, 1e-300))
        x, it, steps, sn = _continuation(p, p.mesh.rest.copy(), 0.0, tol,
                                         max_newton_iterations, first, min_load_step,
                                         max_load_steps)
        iters += it
    x, it, sn = _stable(p, x, tol, 4 * max_newton_iterations, sn)
    iters += it
    return _solution(p, x, iters, steps, sn, gamma, bending, mesh, mesh_x, t0, ratio)


_MAX_ESCAPES = 3  # departures from a saddle before giving up
_ESCAPE_STEP = 1e-3  # max |Δx| / L of a departure along the negative-curvature direction


def unstable_direction(h: sp.csc_matrix) -> np.ndarray | None:
    """A direction of negative curvature of a symmetric matrix, or None if it is positive
    definite.

    Sylvester's law of inertia on SuperLU's factorisation with diagonal pivots only
    (symmetric permutation, so ``diag(U)`` holds the pivots of ``Pᵀ H P = L D Lᵀ``); a dense
    eigendecomposition for the direction, only when a pivot is not positive or the
    factorisation had to leave the diagonal.

    Parameters
    ----------
    h : scipy.sparse.csc_matrix
        Symmetric (free-dof Hessian). [N/m]

    Returns
    -------
    numpy.ndarray or None
        Unit eigenvector of the smallest eigenvalue when that eigenvalue is negative.
    """
    try:
        lu = spla.splu(h, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        if np.array_equal(lu.perm_r, lu.perm_c) and np.all(lu.U.diagonal() > 0.0):
            return None
    except RuntimeError:  # exactly singular pivot
        pass
    w, v = scipy.linalg.eigh(h.toarray(), subset_by_index=[0, 0])
    return v[:, 0] if w[0] < 0.0 else None


def _stable(p: _Problem, x: np.ndarray, tol: float, max_iter: int, step_norm: float):
    """Leave a saddle: while the equilibrium ``x`` has a direction of negative curvature,
    step ``±1e-3 L`` along it (the lower energy side, below the saddle's energy, so the
    monotone line search cannot return there) and solve again. Returns (x, iterations,
    step_norm); raises ConvergenceError if no stable equilibrium is reached."""
    iters = 0
    for escape in range(_MAX_ESCAPES + 1):
        v = unstable_direction(_hessian(p, x))
        if v is None:
            return x, iters, step_norm
        if escape == _MAX_ESCAPES:
            break
        d = (_ESCAPE_STEP * p.length / float(np.max(np.abs(v)))) * v
        trials = []
        for sign in (1.0, -1.0):
            flat = x.reshape(-1).copy()
            flat[p.free] += sign * d
            xt = flat.reshape(x.shape)
            trials.append((_energy(p, xt, 1.0), sign, xt))
        x_start = min(trials, key=lambda t: (t[0], -t[1]))[2]
        x, it, ok, step_norm = newton_at_load(p, x_start, 1.0, tol, max_iter)
        iters += it
        if not ok:
            break
    raise ConvergenceError(
        "discrete-shell: Newton reached only unstable equilibria (saddles of the energy); "
        f"no stable one after {_MAX_ESCAPES} departures along the negative curvature")


def simulate_cantilever_plate_sweep(
    lengths: Sequence[float],
    width: float | Sequence[float] | None,
    thickness: float,
    density: float,
    young_modulus: float,
    poisson_ratio: float,
    **kw,
) -> list[ShellSolution]:
    """Solve a series of lengths, warm-starting each from the previous (shorter) one.

    Parameters
    ----------
    lengths : sequence of float
        Free lengths. [m]
    width : float, sequence of float, or None
        One width for all, one per length, or None for ``0.4125 L`` (the paper's w/L). [m]
    thickness, density, young_modulus, poisson_ratio : float
        As in :func:`simulate_cantilever_plate`.
    **kw
        Keyword arguments of :func:`simulate_cantilever_plate`.

    Returns
    -------
    list of ShellSolution
        In the order of ``lengths``. A warm start (the previous solution's displacement scaled
        by the length ratio, at the previous load factor Γ_prev/Γ) is used when the mesh
        topology is the same; otherwise the solve starts flat.

    Notes
    -----
    With :data:`_FIT_RATIO` (off), each solve's predictor uses the stiffness ratio at which the
    elastica reproduces the previous solution's H/W (:func:`.predictor.matching_gamma`)
    instead of the imposed-cylinder one. Measured on the bundled campaign (mesh_x = 20): 35 %
    fewer Newton iterations (grinspun 1093 → 693), but at Γ ≥ 1000 the plate has several
    stable equilibria close together and the other start reaches another one (|ΔH/L| up to
    8e-4, |ΔW/L| up to 3e-3 on PET-100); off, so that the reported numbers stay.
    """
    fitted: list[float] = []  # the previous solution's effective stiffness ratio

    def solve(length, w, warm):
        sol = simulate_cantilever_plate(length, w, thickness, density, young_modulus,
                                        poisson_ratio, _warm=None if warm is None else warm[0],
                                        _ratio=fitted[-1] if fitted and _FIT_RATIO else None,
                                        **kw)
        if _FIT_RATIO and sol.H > 0.0 and sol.W > 0.0 and math.isfinite(sol.predictor_ratio):
            fitted.append(sol.gamma / matching_gamma(sol.H, sol.W,
                                                     sol.gamma / sol.predictor_ratio))
        return sol

    return warm_started_sweep(
        lengths, width,
        lambda length, w: plate_mesh(length, w, kw.get("mesh_x", 40), kw.get("mesh", "regular"),
                                     kw.get("seed", 0)),
        lambda length: gravito_bending(length, thickness, density, young_modulus,
                                       poisson_ratio, kw.get("gravity", 9.80665)),
        solve, "discrete-shell")


def warm_started_sweep(lengths: Sequence[float], width: float | Sequence[float] | None,
                       mesh_of, gamma_of, solve, label: str) -> list[ShellSolution]:
    """Solve lengths shortest first, each warm-started from the previous equilibrium.

    The shared loop of the shell solvers' sweeps (discrete-shell, koiter-shell).

    Parameters
    ----------
    lengths : sequence of float
        Free lengths. [m]
    width : float, sequence of float, or None
        One width for all, one per length, or None for ``DEFAULT_WIDTH_RATIO`` L. [m]
    mesh_of : callable
        ``mesh_of(length, width) -> PlateMesh``, the mesh a solve at that length uses.
    gamma_of : callable
        ``gamma_of(length) -> Γ``.
    solve : callable
        ``solve(length, width, warm) -> ShellSolution``; ``warm`` is None or (positions,
        load factor): the previous solution's displacement scaled by the length ratio, at
        the previous load factor Γ_prev/Γ.
    label : str
        Solver name for the error message.

    Returns
    -------
    list of ShellSolution
        In the order of ``lengths``. A warm start is given when the mesh topology is the
        same and Γ grew by less than 1/0.9.
    """
    lengths = [float(v) for v in lengths]
    if width is None:
        widths = [DEFAULT_WIDTH_RATIO * v for v in lengths]
    elif np.ndim(width) == 0:
        widths = [float(width)] * len(lengths)
    else:
        widths = [float(v) for v in width]
        if len(widths) != len(lengths):
            raise ValueError(f"{label}: width must be a scalar or have one value per length")
    out: list[ShellSolution | None] = [None] * len(lengths)
    prev = None  # (solution, length, rest)
    for k in np.argsort(lengths, kind="stable"):
        length, w = lengths[k], widths[k]
        mesh = mesh_of(length, w)
        warm = None
        if prev is not None:
            sol_p, len_p, rest_p = prev
            gam = gamma_of(length)
            if np.array_equal(mesh.triangles, sol_p.triangles) and sol_p.gamma / gam > 0.9:
                warm = (mesh.rest + (sol_p.vertices - rest_p) * (length / len_p),
                        sol_p.gamma / gam)
        sol = solve(length, w, warm)
        prev = (sol, length, mesh.rest)
        out[k] = sol
    return [s for s in out if s is not None]
