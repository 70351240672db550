"""``pyelastica`` adapter: PyElastica's Cosserat rod relaxed to its static cantilever shape.

Requires the optional package ``pyelastica`` (``pip install physval[peers]``; 1.0.0 tested).
PyElastica (Gazzola et al. 2018, Zhang et al. 2019) discretises a Cosserat rod with ``n``
elements: node positions carry the mass, element directors carry the rotation, bending lives
on the ``n − 1`` interior (Voronoi) nodes, shear and stretch on the elements. It has no static
solver: the equilibrium is reached here by damped explicit time stepping (position Verlet).

Parameter mapping (exact for everything the static equilibrium depends on)
----------------------------------------------------------------------------
Rod along +x, director d1 = +z (the normal), d3 = +x (the tangent), d2 = d3 × d1 = −y, so the
sag bends about d2; gravity ``(0, 0, −g)`` through ``GravityForces``.

* The rod is built with ``CosseratRod.straight_rod`` with the section's true area A (through
  the equal-area radius √(A/π)), density ρ, E and G = E / (2 (1 + ν)): lumped node masses
  ρ A Δ (halved at the ends), hence the exact mass per length, and the exact axial rigidity E A.
* The bend/twist matrix is then overwritten with the true section: ``B`` (the row's
  ``bending_rigidity``, which for a strip includes the plate factor 1/(1 − ν²)) about d2, the
  lateral rigidity about d1 (strip: E h w³/12), and G J about d3 (strip: J = w h³/3). Shear:
  PyElastica's α_c G A with α_c = 27/28.
* Natural curvature κ̄ (positive curls the free end up) is the rest curvature about d2.
* Rotary inertia does not enter the equilibrium. The physical value ρ I is used, with a floor
  ``(G/E) A Δ² / 4`` so that the shear-rotation mode (ω² = α_c G A / (ρ I)) is no faster than
  the fastest axial mode 2 c/Δ; without it a thin strip needs a time step ~ h / c instead of
  ~ Δ / c (measured: a 0.25 mm PET strip blows up at dt = 0.3 Δ/c with ρ I).

Time stepping and equilibrium
-----------------------------
Time step ``dt = time_step · Δ / c`` with ``c = √(E/ρ)`` the axial wave speed (variant
``time_step``, default 0.3: stable in every case tried). Damping: PyElastica's
``AnalyticalLinearDamper`` with a uniform rate ``damping · ω_ref`` [1/s] on translational and
angular velocities (variant ``damping``, default 2), ω_ref = √(ω₁² + g/L)
(:func:`~solvers.peers.reference_frequency`).

Static-equilibrium criterion (:class:`~solvers.peers.EquilibriumMonitor`): the tip is sampled
every 0.05 / ω_ref of simulated time, and the run stops once it moved less than ``tol · L``
(default 1e-7) over the last 1/ω_ref. A run that exceeds ``max_time`` / ω_ref (default 400) or
blows up, or needs more than ``max_steps`` (default 5e6) steps, raises
:class:`~physval_data.errors.ConvergenceError`.

Cost: explicit stepping needs ~ (L / r_g) n steps, r_g = √(I/A) the radius of gyration (the
time step follows the axial waves, the relaxation the slow bending mode), so slender samples
are expensive: a few 10⁴ steps for a silicone rod (L/r_g ≈ 90) at n = 50, millions for a thin
PET strip (L/r_g ≈ 4000). numba compiles PyElastica's kernels on first use (cached on disk by
PyElastica's own ``cache=True``).

Measured (``benchmarks/bench_race.py``, round rod L/d = 152 at Γ = 10, 328 at Γ = 100; H/L
minus the master curve, the real stretch of the rod, strain ~1e-5, included):

=====  ==========  ==========  ===========  ==================
Γ      inside 50   centred 50  centred 200  wall time, n = 50
=====  ==========  ==========  ===========  ==================
10     −1.46e−2    −1.47e−4    +1.9e−5      11 s (3.8e5 steps)
100    −1.09e−2    −4.66e−4    +7.0e−6      11 s (3.7e5 steps)
=====  ==========  ==========  ===========  ==================

``"inside"`` is a length offset of exactly half an element: the master curve of a rod
clamped Δ/2 into the free length predicts −1.45e−2 and −1.04e−2.
"""

from __future__ import annotations

import math
import time

import elastica as ea
import numpy as np
import pandas as pd

from physval_data.errors import ConvergenceError
from physval_data.registry import Solver, SolverInfo, Variant
from solvers.peers import (
    CLAMPS,
    EquilibriumMonitor,
    PeerSolution,
    Section,
    clamp_layout,
    reference_frequency,
    run_cantilever,
    section_of,
)

__all__ = ["PyElasticaSolver", "simulate_cantilever"]

SHEAR_FACTOR = 27.0 / 28.0
"""PyElastica's shear correction factor α_c (Kaneko 1975, ν = 0.5)."""


class _Simulator(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping):
    """A PyElastica system collection with clamps, forcing and damping."""


def _build_rod(length: float, section: Section, n: int, clamp: str,
               natural_curvature: float) -> tuple[ea.CosseratRod, float]:
    """The straight rod along +x with the exact section constants; also returns Δ."""
    delta, x0 = clamp_layout(length, n, clamp)
    rod = ea.CosseratRod.straight_rod(
        n, np.array([x0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]),
        n * delta, math.sqrt(section.area / math.pi), section.density,
        youngs_modulus=section.young_modulus, shear_modulus=section.shear_modulus)
    rod.bend_matrix[0, 0, :] = section.lateral_bending_rigidity
    rod.bend_matrix[1, 1, :] = section.bending_rigidity
    rod.bend_matrix[2, 2, :] = section.twisting_rigidity
    rod.shear_matrix[0, 0, :] = SHEAR_FACTOR * section.shear_rigidity
    rod.shear_matrix[1, 1, :] = SHEAR_FACTOR * section.shear_rigidity
    rod.shear_matrix[2, 2, :] = section.axial_rigidity
    floor = section.shear_modulus / section.young_modulus * section.area * delta**2 / 4
    i_lat = max(section.second_moment_lateral, floor)
    i_sag = max(section.second_moment_sag, floor)
    inertia = section.density * delta * np.array([i_lat, i_sag, i_lat + i_sag])
    for k in range(n):
        rod.mass_second_moment_of_inertia[:, :, k] = np.diag(inertia)
        rod.inv_mass_second_moment_of_inertia[:, :, k] = np.diag(1.0 / inertia)
    # Curvature about d2 = -y (sign checked against kirchhoff-rod): positive curls up.
    rod.rest_kappa[1, :] = natural_curvature
    return rod, delta


def simulate_cantilever(
    length: float,
    section: Section,
    n_elements: int,
    *,
    clamp: str = "centred",
    time_step: float = 0.3,
    damping: float = 2.0,
    tol: float = 1e-7,
    max_time: float = 400.0,
    max_steps: int = 5_000_000,
    natural_curvature: float = 0.0,
    gravity: float = 9.80665,
) -> PeerSolution:
    """Relax a PyElastica cantilever to static equilibrium (module docstring).

    Parameters
    ----------
    length : float
        Free length L. [m]
    section : Section
        Cross-section constants (:func:`~solvers.peers.section_of`).
    n_elements : int
        Number of Cosserat elements n, the clamped first one included.
    clamp : {"centred", "inside"}
        Placement of the clamped element (:mod:`solvers.peers`).
    time_step : float
        Time step as a fraction of the axial Courant time Δ / √(E/ρ). [-]
    damping : float
        Uniform damping rate in units of ω_ref. [-]
    tol : float
        Equilibrium tolerance: tip change over one 1/ω_ref, relative to L. [-]
    max_time : float
        Simulated-time budget in units of 1/ω_ref. [-]
    max_steps : int
        Step budget (5e6 steps take a few minutes).
    natural_curvature : float
        Natural curvature; positive curls the free end upward. [1/m]
    gravity : float
        Gravitational acceleration g. [m/s^2]

    Returns
    -------
    PeerSolution

    Raises
    ------
    ConvergenceError
        No equilibrium within ``max_time`` or ``max_steps``, or a blow-up.
    """
    if clamp not in CLAMPS:
        raise ValueError(f"clamp must be one of {', '.join(CLAMPS)}, not {clamp!r}")
    built = time.perf_counter()
    rod, delta = _build_rod(length, section, int(n_elements), clamp, natural_curvature)
    omega = reference_frequency(length, section.bending_rigidity, section.mass_per_length,
                                gravity)
    dt = time_step * delta / math.sqrt(section.young_modulus / section.density)
    simulator = _Simulator()
    simulator.append(rod)
    simulator.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,),
                                   constrained_director_idx=(0,))
    simulator.add_forcing_to(rod).using(ea.GravityForces,
                                        acc_gravity=np.array([0.0, 0.0, -gravity]))
    simulator.dampen(rod).using(ea.AnalyticalLinearDamper,
                                uniform_damping_constant=damping * omega, time_step=dt)
    simulator.finalize()
    stepper = ea.PositionVerlet()
    build_time = time.perf_counter() - built

    monitor = EquilibriumMonitor(length=length, window=1.0 / omega, tol=tol)
    chunk = max(1, round(0.05 / omega / dt))
    t, steps = 0.0, 0
    walls = [0.0]
    start = time.perf_counter()
    done = monitor.add(t, rod.position_collection[:, -1])
    while not done:
        if t * omega > max_time or steps >= max_steps:
            raise ConvergenceError(
                f"pyelastica: no static equilibrium after {t * omega:.0f}/omega_ref "
                f"({steps} steps); tip change {monitor.change():.2e} L per 1/omega_ref "
                f"> tol {tol:.1e}")
        for _ in range(chunk):
            t = stepper.step(simulator, t, dt)
        steps += chunk
        walls.append(time.perf_counter() - start)
        done = monitor.add(t, rod.position_collection[:, -1])
    wall = time.perf_counter() - start
    tip = rod.position_collection[:, -1]
    times, tips = monitor.history()
    return PeerSolution(H=float(-tip[2]), W=float(tip[0]), steps=steps, simulated_time=t,
                        wall_time=wall, build_time=build_time,
                        max_strain=float(np.max(np.abs(rod.dilatation - 1.0))),
                        times=times, wall_times=np.asarray(walls), tips=tips)


class PyElasticaSolver(Solver):
    """``pyelastica``: PyElastica 1.x Cosserat rod, damped explicit stepping to equilibrium.

    See :mod:`solvers.peers.pyelastica` for the parameter mapping and the criterion.
    """

    name = "pyelastica"
    protocols = ("cantilever",)
    variants = {
        "n_elements": Variant(50, values=(),
                              description="number of Cosserat elements (clamped one included)"),
        "clamp": Variant("centred", values=("inside",), choices=CLAMPS,
                         description="clamped first element centred on the clamp, or inside "
                                     "the free length"),
        "time_step": Variant(0.3, description="time step in units of the axial Courant time "
                                              "dx / sqrt(E/rho)"),
        "damping": Variant(2.0, description="uniform damping rate in units of omega_ref [-]"),
    }
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="PyElastica (Gazzola et al. 2018), Cosserat rod")
    description = "PyElastica Cosserat rod (outside simulator), damped explicit relaxation"
    in_report = False
    not_in_report_reason = ("explicit stepping needs ~n L / r_g steps: about 1 min per point,"
                            " 20-40 min per variant on the bundled campaign; run it with"
                            " 'physval report --include pyelastica'")
    resolution = "n_elements"
    order = 2.0

    def run(self, protocol: str, inputs: pd.DataFrame, **variant):
        variant = self.resolve_variant(variant)

        def simulate_row(row: pd.Series) -> PeerSolution:
            return simulate_cantilever(
                float(row["length"]), section_of(row), int(variant["n_elements"]),
                clamp=variant["clamp"], time_step=float(variant["time_step"]),
                damping=float(variant["damping"]),
                natural_curvature=float(row["natural_curvature"]),
                gravity=float(row["gravity"]))

        return run_cantilever(self, inputs, variant, simulate_row)
