"""Lateral buckling of the discrete Koiter plate: the threshold Γ*_c(w/L, ν) and the tilted clamp.

A plate of length L and width w is clamped on its short edge ``x = 0``; in the plate's frame
(x along L, y across w, z normal) gravity points along ``(0, −cos α, −sin α)`` for a clamp whose
width is tilted by α from the vertical (α = 0: lateral buckling, the plate sags in its own
plane; α = π/2: the cantilever).

Threshold (α = 0). The planar equilibrium is found by Newton's method on the in-plane
positions (the bending energy, the out-of-plane gradient and the director angles vanish on a
planar state). Its stability is the smallest eigenvalue of the out-of-plane block of the
constrained Hessian — normal displacements and director angles, which decouple from the
in-plane dofs by the z → −z symmetry — as :mod:`physval_data.reference.rod3d_stability` does for
the rod. The
threshold Γ*_c = ρ g h L³ / D is the root of that eigenvalue in the load (a geometric scan, then
Brent, relative tolerance 1e-6), on a plate of thickness ``h = 1e-3 L`` (thin limit; Γ*_c
depends on w/L and ν only).

Tilted clamp. The full 3D equilibrium at each tilt, visited in the given order (the seed turns
the clamp from π/2 down to 0), each Newton solve started from the previous tilt's equilibrium
(400 Newton iterations per step; a failed step is halved, down to 1/64 of it). The lateral
displacement of the free edge's midpoint is ``y sin α − z cos α`` (the world's −y of
:func:`physval_data.reference.rod3d_stability.lateral_displacement`: positive toward the side the
tilt leans
the plate). At α = 0 past the threshold without a tilt path, the planar state is perturbed
along its buckling mode and Newton follows it to the buckled equilibrium.

Measured Γ*_c (ν = 0.35, regular mesh, edge directors; fe-plate in brackets):

    w/L    mesh_x 20   30      40      Richardson 30–40   fe-plate
    0.01   13.72       13.75   13.77   13.79              13.83   (5 points across)
    0.10   14.35       14.50   14.57   14.66              14.83   (5 points across)
    0.20   15.11       15.69   15.90   16.18              16.15
    0.30   16.71       17.24   17.40   17.62              17.60
    0.40   18.33       18.80   18.97   19.19              19.17
    0.50   19.98       20.45   20.60   20.79              20.79
    0.59   21.50       21.94   22.09   22.29              22.27

The error falls at order 2 (1.9–2.1), from below; the rod limit with B = (1 − ν²) D w is
13.73. With the ``average`` normals Γ*_c comes out 26.5 / 29.4 / 32.4 at w/L = 0.2 / 0.4 /
0.59 (mesh_x 40): an imposed twist costs 3.1x with them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.linalg
import scipy.sparse.linalg as spla
from scipy.optimize import brentq

from physval_data.errors import ConvergenceError
from solvers._plate_lateral import follow_tilts, gravity_direction, lateral_reading

from .bending import state
from .solve import _build, _equilibrium, _hessian, _newton, _positions

THICKNESS_RATIO = 1e-3  # h / L of the plate whose threshold is computed [-]
_TOL = 1e-10  # Newton tolerance on max |Δx| / L (and |Δφ|) of the solves here [-]
_TILT_ITERATIONS = 400
"""Newton iterations per tilt step. A thin plate's Newton takes damped steps of about h until
it is within its quadratic range (measured: 40–60 iterations for a 15° or a 1° tilt step
alike, at h/L = 4e-4), so a generous budget wastes less than halving the step."""


def _out_of_plane(problem) -> np.ndarray:
    """Positions of the normal displacements and director angles among the free dofs."""
    n3 = 3 * len(problem.weight)
    return np.flatnonzero((problem.free >= n3) | (problem.free % 3 == 2))


def _planar(problem, load: float, start: np.ndarray) -> np.ndarray:
    """Planar equilibrium at load factor ``load`` (in-plane positions only)."""
    in_plane = problem.free[(problem.free < 3 * len(problem.weight))
                            & (problem.free % 3 != 2)]
    # the bending energy vanishes identically on planar states: membrane only
    planar = replace(problem, free=in_plane, down=gravity_direction(0.0), with_bending=False)
    q, _, ok, _ = _newton(planar, start, load, _TOL, 50)
    if not ok:
        raise ConvergenceError(f"koiter-shell lateral: planar Newton failed at load {load:g}")
    return q


def _lowest_mode(problem, q: np.ndarray, nearest_zero: bool = True) -> tuple[float, np.ndarray]:
    """An eigenpair of the out-of-plane block: the eigenvalue nearest zero (shift-invert; the
    smallest one while the planar state is stable, as in a scan up in load), or with
    ``nearest_zero=False`` the algebraically smallest one (dense)."""
    block = _out_of_plane(problem)
    h = _hessian(problem, q)[block][:, block].tocsc()
    if nearest_zero:
        value, vector = spla.eigsh(h, k=1, sigma=0.0, which="LM")
    else:
        value, vector = scipy.linalg.eigh(h.toarray(), subset_by_index=[0, 0])
    return float(value[0]), vector[:, 0]


def _threshold_load(problem, guess: float, rtol: float = 1e-6) -> float:
    """Load factor at which the planar state loses stability: scanned up from 0.8 ``guess``
    (lowered by 30 % steps while unstable there) in steps of 6 %, then Brent."""
    rest = state(problem.bending, problem.mesh.rest)
    cache = {"load": 0.0, "q": rest}

    def stiffness(load: float) -> float:
        # start from the nearest planar state, its displacement scaled to the new load
        q0 = rest + (cache["q"] - rest) * (load / cache["load"] if cache["load"] else 0.0)
        q = _planar(problem, load, q0)
        cache.update(load=load, q=q)
        return _lowest_mode(problem, q)[0]

    low_load = 0.8 * guess
    while stiffness(low_load) <= 0.0:  # the guess was too high: step down
        low_load *= 0.7
        if low_load < 1e-3 * guess:
            raise ConvergenceError(f"koiter-shell lateral: unstable even at load {low_load:g}")
    for _ in range(40):
        high_load = 1.06 * low_load
        high = stiffness(high_load)
        if high <= 0.0:
            return float(brentq(stiffness, low_load, high_load, rtol=rtol, xtol=1e-12))
        low_load = high_load
    raise ConvergenceError(f"koiter-shell lateral: no threshold below {low_load:g}")


def lateral_threshold(w_over_l: float, poisson_ratio: float, *, mesh_x: int = 30,
                      mesh: str = "regular", normals: str = "edge-director-tan",
                      across: int | None = None, guess: float = 16.0) -> float:
    """Γ*_c of the clamped plate buckling sideways under its own in-plane weight. [-]

    Parameters
    ----------
    w_over_l : float
        Width over length, in (0, 1]. [-]
    poisson_ratio : float
        Poisson's ratio ν, in (−1, 0.5). [-]
    mesh_x : int
        Mesh points along L (``max(2, round(mesh_x w / L))`` across w unless ``across``).
    mesh : str
        ``"regular"`` or ``"irregular"``.
    normals : str
        One of :data:`solvers.koiter_shell.bending.NORMALS` (default ``"edge-director-tan"``).
    across : int, optional
        Mesh points across w (a mesh of fixed topology, for a threshold smooth in w/L).
    guess : float
        A guess of Γ*_c; the scan starts at 0.8 times it. [-]

    Returns
    -------
    float
        Γ*_c = ρ g h L³ / D.

    Raises
    ------
    ValueError
        For a w/L or ν outside the model's range (one line naming the argument).
    ConvergenceError
        If a planar solve fails or no threshold is bracketed.
    """
    if not 0.0 < w_over_l <= 1.0:
        raise ValueError(f"koiter-shell: w_over_l must be in (0, 1], got {w_over_l!r}")
    if not -1.0 < poisson_ratio < 0.5:
        raise ValueError(f"koiter-shell: poisson_ratio must be in (-1, 0.5), got"
                         f" {poisson_ratio!r}")
    length, young, density = 1.0, 1e9, 1000.0
    thickness = THICKNESS_RATIO * length
    rigidity = young * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))
    g_per_gamma = rigidity / (density * thickness * length**3)  # g that gives Γ = 1
    problem = _build(length, w_over_l * length, thickness, density, young, poisson_ratio,
                     mesh_x=mesh_x, mesh=mesh, gravity=g_per_gamma, seed=0, normals=normals,
                     across=across)
    return _threshold_load(problem, guess)


def lateral_displacement(problem, q: np.ndarray, tilt: float) -> float:
    """Lateral displacement of the free edge's midpoint, ``y sin α − z cos α``. [m]"""
    x = _positions(problem, q)
    i, j, t = problem.mesh.tip
    return lateral_reading((1.0 - t) * x[i] + t * x[j], tilt)


def _at_tilt(problem, q: np.ndarray, tilt: float) -> np.ndarray:
    q, _, ok, _ = _newton(replace(problem, down=gravity_direction(tilt)), q, 1.0, _TOL,
                          _TILT_ITERATIONS)
    return q if ok else None


def tilted_clamp_sweep(problem, gamma: float, tilts: np.ndarray, tol: float = 1e-9,
                       ) -> np.ndarray:
    """Lateral displacement [m] of the free end as the clamp tilt goes through ``tilts`` [rad].

    The first tilt is solved as the cantilever (:func:`solvers.koiter_shell.solve.
    _equilibrium`, exact for π/2), each next one from the previous equilibrium
    (:func:`solvers._plate_lateral.follow_tilts`). ``gamma`` is the plate's Γ*. Raises
    ConvergenceError if a solve fails.
    """
    tilts = np.asarray(tilts, dtype=float)
    first = replace(problem, down=gravity_direction(float(tilts[0])))
    q = _equilibrium(first, gamma, tol, _TILT_ITERATIONS, 1e-3, 200)[0]
    return follow_tilts(lambda q, tilt: _at_tilt(problem, q, tilt), q, float(tilts[0]), tilts,
                        lambda q, tilt: lateral_displacement(problem, q, tilt), "koiter-shell")


def untilted_state(problem, amplitude: float = 0.05) -> tuple[float, bool]:
    """Lateral displacement [m] at tilt 0 without a tilt path, and whether the plate buckled.

    The planar equilibrium; if its out-of-plane block has a negative eigenvalue, the state
    perturbed along that mode (largest normal displacement ``amplitude`` L) relaxed by
    Newton to the buckled equilibrium (its sign is arbitrary).
    """
    q = _planar(problem, 1.0, state(problem.bending, problem.mesh.rest))
    value, mode = _lowest_mode(problem, q, nearest_zero=False)
    if value > 0.0:
        return lateral_displacement(problem, q, 0.0), False
    block = problem.free[_out_of_plane(problem)]
    is_z = block < 3 * len(problem.weight)
    q = q.copy()
    q[block] += mode * (amplitude * problem.length / np.max(np.abs(mode[is_z])))
    q = _at_tilt(problem, q, 0.0)
    if q is None:
        raise ConvergenceError("koiter-shell lateral: Newton failed on the buckled branch")
    return lateral_displacement(problem, q, 0.0), True
