"""Static states of the PD plate (:mod:`solvers.pd_plate`) by its own local/global iteration.

:func:`relax` runs implicit-Euler steps of ``iterations`` local/global iterations each (the
paper's Algorithm 1; ``h = ∞``: the quasi-static limit, where steps only group the iterations)
until the residual of the full nonlinear equations ``max |∇E − f| / max |f|`` falls below
``static_tol``; if ``max_steps`` pass first, the state is **not** returned
(:class:`~physval_data.errors.ConvergenceError`). With finite h, a fixed iteration count per
step has a biased stationary state (as for the rod, :mod:`solvers.projective_dynamics`): it
never meets the residual test unless the iterations per step converge, and is flagged.

:func:`cantilever_plate` is the cantilever: a plate of width w with gravity along −z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from physval_data.errors import ConvergenceError
from solvers.discrete_elastic_rod import reference_frequency
from solvers.pd_plate import GlobalStep, PDPlate, build_plate

STRETCH_RATIO = 1.0e2
"""Cantilever: ``Y_pd = STRETCH_RATIO (D / L²) max(1, Γ)`` (strain ≲ 1e−2, as the PD rod's
``EA_pd``); a physical membrane (Y = 12 D / h², ~1e7 D/L² here) is out of PD's reach. [-]"""

STATIC_TOL = 1e-5
"""Residual ``max |∇E − f| / max |f|`` below which a state counts as static. [-]"""


CHECK_EVERY = 50
"""The residual test runs after the step that completes each 50 iterations (every step when a
step has 50 or more). [-]"""


@dataclass(frozen=True)
class PDPlateState:
    """A static state of the PD plate.

    Attributes
    ----------
    positions : numpy.ndarray
        Vertex positions (n, 3). [m]
    tip : numpy.ndarray
        Free edge's midpoint (3,). [m]
    iterations : int
        Local/global iterations taken in all. [-]
    residual : float
        ``max |∇E − f| / max |f|`` at the returned state. [-]
    max_strain : float
        Largest ``|σ − 1|`` of the triangles' deformation gradients. [-]
    """

    positions: np.ndarray
    tip: np.ndarray
    iterations: int
    residual: float
    max_strain: float


def _max_strain(plate: PDPlate, q: np.ndarray) -> float:
    f = (plate.strain_op @ q).reshape(-1, 2, 3).transpose(0, 2, 1)
    sigma = np.linalg.svd(f, compute_uv=False)
    return float(np.max(np.abs(sigma - 1.0)))


def relax(plate: PDPlate, start: np.ndarray, *, iterations: int, time_step: float,
          max_steps: int, static_tol: float = STATIC_TOL,
          step: GlobalStep | None = None, label: str = "") -> PDPlateState:
    """Integrate from ``start`` (at rest) until static (module docstring).

    Parameters
    ----------
    plate : PDPlate
    start : numpy.ndarray
        Initial positions (n, 3), the clamped ones at rest. [m]
    iterations : int
        Local/global iterations per time step (≥ 1).
    time_step : float
        h [s]; ``math.inf`` for the quasi-static limit.
    max_steps : int
        Steps before giving up.
    static_tol : float
        Residual test (module docstring). [-]
    step : GlobalStep, optional
        A prefactorised global step for this plate and h (reused across calls).
    label : str
        Prefix of the error message.

    Raises
    ------
    ConvergenceError
        If the residual test is not met within ``max_steps`` steps.
    """
    gs = step if step is not None else GlobalStep(plate, time_step)
    h = gs.h
    q = start.copy()
    v = np.zeros_like(q)
    kick = None if math.isinf(h) else h**2 * plate.force / plate.mass[:, None]
    ratio = math.inf
    fixed = plate.fixed
    for k in range(1, max_steps + 1):
        s = None if kick is None else q + h * v + kick
        if s is not None:
            s[fixed] = start[fixed]  # the clamp does not move
        new = gs.iterate(q if s is None else s, s, iterations)
        if kick is not None:
            v = (new - q) / h
        q = new
        if (k * iterations) % CHECK_EVERY >= iterations and k < max_steps:
            continue  # the residual test at least every CHECK_EVERY iterations, and last
        ratio = gs.residual_ratio(q)
        if ratio < static_tol:
            return PDPlateState(q, plate.tip(q), k * iterations, ratio, _max_strain(plate, q))
    raise ConvergenceError(
        f"{label}not static after {max_steps} steps of {iterations} local/global iterations"
        f" (residual {ratio:.2g} > {static_tol:g})")


def plate_rigidity(young_modulus: float, thickness: float, poisson_ratio: float) -> float:
    """D = E h³ / (12 (1 − ν²)). [N m]"""
    return young_modulus * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))


@dataclass(frozen=True)
class PDCantileverSolution:
    """Static cantilever plate of ``projective-dynamics-plate``.

    Attributes
    ----------
    H, W : float
        Drop below and reach from the clamp of the free edge's midpoint. [m]
    gamma : float
        Γ = ρ g h L³ / D. [-]
    state : PDPlateState
        The static state (positions, iterations, residual, strain).
    """

    H: float
    W: float
    gamma: float
    state: PDPlateState


def cantilever_plate(length: float, width: float, thickness: float, density: float,
                     young_modulus: float, poisson_ratio: float, *, mesh_x: int,
                     iterations: int, time_step: float, max_steps: int,
                     mesh: str = "regular", gravity: float = 9.80665,
                     stretch_ratio: float = STRETCH_RATIO,
                     static_tol: float = STATIC_TOL) -> PDCantileverSolution:
    """Static PD cantilever plate under gravity along −z.

    Parameters
    ----------
    length, width, thickness : float
        L, w, h. [m]
    density, young_modulus, poisson_ratio : float
        ρ [kg/m³], E [Pa], ν [-] (ν enters only D; the PD energy has no Poisson ratio).
    mesh_x : int
        Mesh points along L.
    iterations : int
        Local/global iterations per step.
    time_step : float
        h in units of the strip's time scale ``1/ω_ref`` (``math.inf``: quasi-static). [-]
    max_steps : int
        Steps before the point is declared unconverged.
    stretch_ratio : float
        ``Y_pd / ((D/L²) max(1, Γ))``. [-]

    Raises
    ------
    ConvergenceError
        If the residual test is not met (:func:`relax`).
    """
    d = plate_rigidity(young_modulus, thickness, poisson_ratio)
    gamma = density * gravity * thickness * length**3 / d
    plate = build_plate(length, width, d, stretch_ratio * d / length**2 * max(1.0, gamma),
                        density * thickness, mesh_x, (0.0, 0.0, -gravity), mesh=mesh)
    scale = 1.0 / reference_frequency(length, d * width, density * thickness * width, gravity)
    state = relax(plate, plate.mesh.rest, iterations=iterations, time_step=time_step * scale,
                  max_steps=max_steps, static_tol=static_tol,
                  label=f"projective-dynamics-plate (Gamma={gamma:.4g}, mesh_x={mesh_x}): ")
    return PDCantileverSolution(float(-state.tip[2]), float(state.tip[0]), gamma, state)
