"""The tilted clamp of the hinge shells: lateral displacement of the free end against the tilt.

The plate of :mod:`.solve` (clamped on ``x = 0``, ghost row behind the clamp) is the sample's
own (length, width, thickness, material); gravity points along
:func:`solvers._plate_lateral.gravity_direction` ``(0, −cos α, −sin α)`` in the plate's frame
for a clamp whose width is tilted by α from the vertical (α = π/2: the cantilever; α = 0:
lateral buckling). The seed's experiment turns the clamp from π/2 down to 0, so every path
starts from the cantilever (:func:`.solve.simulate_cantilever_plate`: elastica predictor,
saddles left) and each tilt's equilibrium is Newton's (:func:`.solve.newton_at_load`, the
same damped Newton, tolerance ``1e-9 L`` on the step, :data:`TILT_ITERATIONS` iterations)
started from the previous one (:func:`solvers._plate_lateral.follow_tilts`: a failed step
is halved, down to 1/64 of it), then checked for stability (:func:`.solve._stable`: a
saddle is left along its negative curvature). The reading is ``y sin α − z cos α`` of the
free edge's midpoint (:func:`solvers._plate_lateral.lateral_reading`).

A length read at tilt 0 only has no path: its planar equilibrium (in-plane Newton, membrane
only: the hinge energy and its gradient vanish on planar states) and, if the out-of-plane
block of the Hessian has a negative eigenvalue there (the plate is past its threshold), the
state displaced along that mode (largest normal displacement 0.05 L) relaxed by Newton to the
buckled equilibrium (its sign is arbitrary: the reading is |·|); if that Newton fails, the
length follows the tilt path from the cantilever down to 0 instead (:data:`FALLBACK_TILTS`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.linalg

from physval_data.errors import ConvergenceError
from solvers._plate_lateral import follow_tilts, gravity_direction, lateral_reading

from .bending import bending_hessian
from .membrane import membrane_hessian_blocks
from .mesh import assemble_blocks
from .solve import _build, _stable, newton_at_load, simulate_cantilever_plate

TOL = 1e-9
"""Newton tolerance on ``max |Δx| / L`` of the tilt path's solves. [-]"""

TILT_ITERATIONS = 400
"""Newton iterations per tilt step: a thin plate's Newton takes damped steps before it is in
its quadratic range (as :data:`solvers.koiter_shell.lateral._TILT_ITERATIONS`)."""

FALLBACK_TILTS = (90.0, 60.0, 30.0, 15.0, 5.0, 2.0, 0.0)
"""Tilts [deg] of the path a tilt-0-only length follows when the push onto its buckled branch
does not converge (measured: grinspun-heights, bundled plate at L = 25 cm, mesh_x 20)."""

_AMPLITUDE = 0.05  # largest normal displacement / L of the push onto the buckled branch


def _plate(row, length: float, *, bending: str, mesh: str, mesh_x: int):
    """Problem of the sample ``row``'s plate at ``length`` [m], and its physical arguments."""
    args = (length, float(row["width"]), float(row["thickness"]), float(row["density"]),
            float(row["young_modulus"]), float(row["poisson_ratio"]))
    p = _build(*args, mesh_x=mesh_x, bending=bending, mesh=mesh, gravity=float(row["gravity"]),
               seed=0)
    return p, args


def tip_reading(p, x: np.ndarray, tilt: float) -> float:
    """Lateral displacement of the free edge's midpoint at tilt ``tilt`` [rad]. [m]"""
    i, j, t = p.mesh.tip
    return lateral_reading((1.0 - t) * x[i] + t * x[j], tilt)


def equilibrium_at_tilt(p, x: np.ndarray, tilt: float) -> np.ndarray | None:
    """The stable equilibrium at tilt ``tilt`` [rad] from ``x``, or None if Newton fails."""
    q = replace(p, down=gravity_direction(tilt))
    x, _, ok, step = newton_at_load(q, x, 1.0, TOL, TILT_ITERATIONS)
    if not ok:
        return None
    try:
        return _stable(q, x, TOL, TILT_ITERATIONS, step)[0]
    except ConvergenceError:
        return None


def hinge_tilt_path(row, length: float, tilts: np.ndarray, *, bending: str = "grinspun",
                    mesh: str = "regular", mesh_x: int = 20) -> np.ndarray:
    """Lateral displacements [m] of the free end along the tilt path ``tilts`` [rad].

    Parameters
    ----------
    row : pandas.Series
        A sweep row of the sample (width, thickness, density, young_modulus, poisson_ratio,
        gravity; SI).
    length : float
        Free length L. [m]
    tilts : numpy.ndarray
        Tilts in the order visited (largest first), in [0, π/2]. [rad]
    bending, mesh : str
        Hinge energy and triangulation.
    mesh_x : int
        Mesh points along L.

    Returns
    -------
    numpy.ndarray
        The signed reading at each tilt (the caller takes |·| at tilt 0).

    Raises
    ------
    ConvergenceError
        If the cantilever or a tilt step does not converge.
    """
    p, args = _plate(row, length, bending=bending, mesh=mesh, mesh_x=mesh_x)
    cantilever = simulate_cantilever_plate(*args, mesh_x=mesh_x, bending=bending, mesh=mesh,
                                           gravity=float(row["gravity"]), tol=TOL)
    return follow_tilts(lambda x, tilt: equilibrium_at_tilt(p, x, tilt), cantilever.vertices,
                        0.5 * np.pi, np.asarray(tilts, dtype=float),
                        lambda x, tilt: tip_reading(p, x, tilt), "discrete-shell")


def hinge_untilted(row, length: float, *, bending: str = "grinspun", mesh: str = "regular",
                   mesh_x: int = 20) -> tuple[float, bool]:
    """Lateral displacement [m] at tilt 0 without a tilt path, and whether the plate buckled.

    See the module: the planar equilibrium, or past the threshold the buckled one reached
    from it along the lowest out-of-plane mode.
    """
    from .lateral import _planar

    p, _ = _plate(row, length, bending=bending, mesh=mesh, mesh_x=mesh_x)
    x = _planar(p, 1.0, p.mesh.rest.copy())
    z = p.free[p.free % 3 == 2]
    h = assemble_blocks(p.membrane.triangles, membrane_hessian_blocks(p.membrane, x), len(x))
    h = (h + bending_hessian(p.bending, x)).tocsr()[z][:, z].toarray()
    value, mode = scipy.linalg.eigh(h, subset_by_index=[0, 0])
    if value[0] > 0.0:
        return tip_reading(p, x, 0.0), False
    flat = x.reshape(-1).copy()
    flat[z] += mode[:, 0] * (_AMPLITUDE * length / float(np.max(np.abs(mode[:, 0]))))
    buckled = equilibrium_at_tilt(p, flat.reshape(x.shape), 0.0)
    if buckled is None:
        raise ConvergenceError("discrete-shell lateral: Newton failed on the buckled branch")
    return tip_reading(p, buckled, 0.0), True


def hinge_tilted(row, length: float, tilts: np.ndarray, *, bending: str, mesh: str,
                 mesh_x: int) -> np.ndarray:
    """The readings a :class:`solvers._plate_lateral.LateralShellModel` returns for one length:
    the tilt path when a tilt is above 0, else the untilted state; |·| at tilt 0 (the
    pitchfork's side is arbitrary). [m]"""
    tilts = np.asarray(tilts, dtype=float)
    if tilts[0] > 0.0:
        values = hinge_tilt_path(row, length, tilts, bending=bending, mesh=mesh, mesh_x=mesh_x)
        return np.where(tilts == 0.0, np.abs(values), values)
    try:
        value, _ = hinge_untilted(row, length, bending=bending, mesh=mesh, mesh_x=mesh_x)
    except ConvergenceError:  # the push onto the buckled branch failed: turn the clamp down
        value = hinge_tilt_path(row, length, np.radians(FALLBACK_TILTS), bending=bending,
                                mesh=mesh, mesh_x=mesh_x)[-1]
    return np.full(len(tilts), abs(value))


__all__ = ["TILT_ITERATIONS", "TOL", "equilibrium_at_tilt", "hinge_tilt_path", "hinge_tilted",
           "hinge_untilted", "tip_reading"]
