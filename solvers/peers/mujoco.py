"""``mujoco`` adapter: MuJoCo 4's 1D flex rod (a Discrete Elastic Rod) relaxed to equilibrium.

Requires the optional package ``mujoco`` >= 4.0 (``pip install physval[peers]``; 4.0.1
tested). A ``<flexcomp type="grid" dim="1">`` with :at:`elasticity` is a Discrete Elastic Rod
(Bergou et al. 2008): bending ``E I / (ℓ₀ + ℓ₁) |κb − κb₀|²`` at every interior vertex, torsion
through per-edge twist hinges. It has no stretching energy: edge lengths are held by soft edge
equality constraints. MuJoCo 3.x's ``elasticity.cable`` plugin (and the ``composite`` element)
were removed in MuJoCo 4.0, so it is not offered here.

Model built for a case (exact mapping)
--------------------------------------
* ``n`` edges (``n + 1`` points) along +x with rest length Δ (:func:`~solvers.peers.clamp_layout`);
  ``<pin id="0 1"/>`` clamps the first edge and its material frame; gravity ``(0, 0, −g)``.
* Section ``circle`` with radius r = min(√(A/π), Δ/4) (the equal-area radius, capped because
  flexcomp requires the spacing to exceed the capsule size), ``young = B / (π r⁴/4)`` and
  ``shear = G J / (π r⁴/2)``: the bending stiffness is exactly the row's B (plate factor
  included for a strip) and the torsional one exactly G J, whatever r. r enters otherwise only
  the twist inertia (not the equilibrium) and contacts, which are off.
* Masses: flexcomp gives every point the same mass; they are reset by hand to the lumped
  ``μ Δ`` per free vertex and ``μ Δ / 2`` at the tip (then ``mj_setConst``), so gravity loads
  the exact weight per length.
* Edge equality ``solref = (edge_timeconst · dt, 1)`` (default 2 dt, the smallest stable time
  constant) and ``solimp = "0.9999 0.9999 0.001"``: the edges are then practically rigid.
  MuJoCo's default edge solref (0.02 s) lets the rod stretch by tens of percent (91% measured
  in the issue); every run measures the stretch ``max |ℓ/Δ − 1|`` at equilibrium and a run
  above ``stretch_tol`` (default 5e-4) is refused with
  :class:`~physval_data.errors.ConvergenceError`. ``edge_timeconst = 0`` keeps MuJoCo's default
  (to show the refusal).
* ``integrator="discrete"`` (implicit in the rod elasticity), solver Newton. Damping is
  mass-proportional on the vertex slide joints, ``dof_damping = damping · ω_ref · m_i``,
  ω_ref = √(ω₁² + g/L) (:func:`~solvers.peers.reference_frequency`).

Time step ``dt = time_step / (n ω_ref)`` (variant ``time_step``, default 0.5). It shrinks
with n because the edge constraints are soft: at a fixed dt the equilibrium strain grows like
(n dt)² (measured at Γ = 10, dt = 0.02/ω_ref: 2.8e-5 at n = 20, 1.8e-4 at n = 50, 2.9e-3 at
n = 200); with the default it stays near 1e-5 for every n.

Static-equilibrium criterion (:class:`~solvers.peers.EquilibriumMonitor`): tip sampled every
step (or every 0.05/ω_ref if finer), stop once it moved less than ``tol · L`` (default 1e-7)
over the last 1/ω_ref; more than ``max_time`` / ω_ref (default 400) raises ConvergenceError.

Measured (``benchmarks/bench_race.py``, H/L minus the master curve): Γ = 10, n = 50: inside
−1.49e−2, centred −3.8e−4 (the O(1/n²) error of a DER, as the built-in
``discrete-elastic-rod``: −4.1e−4); Γ = 100: −1.14e−2 and −1.03e−3; n = 200 centred: 4e−6 and
1.6e−5. Wall time n = 50: 0.3 s (1800 steps), n = 200: 4.5 s. MuJoCo's default edge
constraint (solref 0.02 s, default solimp) gives a 33% stretch at Γ = 10, n = 20: refused.

Natural curvature is not supported (MuJoCo takes the rest curvature from the initial pose
only): such cases are marked not applicable.
"""

from __future__ import annotations

import math
import time

import mujoco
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

__all__ = ["MujocoSolver", "build_model", "simulate_cantilever"]

if int(mujoco.__version__.split(".")[0]) < 4:
    raise ImportError(f"solvers.peers.mujoco needs MuJoCo >= 4 (1D flex rods), "
                      f"found {mujoco.__version__}")

SOLIMP = "0.9999 0.9999 0.001"
"""Edge-constraint impedance: as close to rigid as MuJoCo allows."""


def build_model(length: float, section: Section, n_elements: int, *, clamp: str = "centred",
                time_step: float, damping: float, edge_timeconst: float = 2.0,
                gravity: float = 9.80665) -> tuple[mujoco.MjModel, float]:
    """Compile the MuJoCo model of one cantilever case (module docstring).

    Parameters
    ----------
    length : float
        Free length L. [m]
    section : Section
        Cross-section constants.
    n_elements : int
        Number of edges n, the clamped first one included.
    clamp : {"centred", "inside"}
        Placement of the clamped edge.
    time_step : float
        Time step. [s]
    damping : float
        Mass-proportional damping rate. [1/s]
    edge_timeconst : float
        Edge-constraint time constant in units of the time step; 0 keeps MuJoCo's default.
    gravity : float
        Gravitational acceleration g. [m/s^2]

    Returns
    -------
    model : mujoco.MjModel
    delta : float
        Edge rest length Δ. [m]
    """
    n = int(n_elements)
    delta, x0 = clamp_layout(length, n, clamp)
    radius = min(math.sqrt(section.area / math.pi), 0.25 * delta)  # flexcomp: Δ > 2 r
    young = section.bending_rigidity / (math.pi * radius**4 / 4)
    shear = section.twisting_rigidity / (math.pi * radius**4 / 2)
    edge = (f'solref="{edge_timeconst * time_step!r} 1" solimp="{SOLIMP}"'
            if edge_timeconst > 0 else "")
    centre = x0 + 0.5 * n * delta  # flexcomp grids are centred on their pos
    xml = f"""<mujoco model="physval-cantilever">
  <option timestep="{time_step!r}" integrator="discrete" solver="Newton"
          gravity="0 0 {-gravity!r}"/>
  <worldbody>
    <flexcomp name="rod" type="grid" dim="1" count="{n + 1} 1 1" spacing="{delta!r} 1 1"
              pos="{centre!r} 0 0" mass="{section.mass_per_length * delta * (n + 1)!r}"
              radius="{radius!r}">
      <edge equality="true" {edge}/>
      <elasticity young="{young!r}" poisson="0" shear="{shear!r}" section="circle"/>
      <contact contype="0" conaffinity="0" selfcollide="none"/>
      <pin id="0 1"/>
    </flexcomp>
  </worldbody>
</mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    vertex_bodies = model.flex_vertbodyid[2:]  # points 0 and 1 are pinned to the world
    if vertex_bodies.size != n - 1 or np.any(vertex_bodies == 0):
        raise RuntimeError("unexpected flexcomp layout: free points are not one body each")
    model.body_mass[vertex_bodies] = section.mass_per_length * delta
    model.body_mass[vertex_bodies[-1]] = 0.5 * section.mass_per_length * delta
    for body in vertex_bodies:
        first, count = model.body_dofadr[body], model.body_dofnum[body]
        model.dof_damping[first:first + count] = damping * model.body_mass[body]
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)
    return model, delta


def _max_strain(positions: np.ndarray, delta: float) -> float:
    lengths = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    return float(np.max(np.abs(lengths / delta - 1.0)))


def simulate_cantilever(
    length: float,
    section: Section,
    n_elements: int,
    *,
    clamp: str = "centred",
    time_step: float = 0.5,
    damping: float = 2.0,
    edge_timeconst: float = 2.0,
    stretch_tol: float = 5e-4,
    tol: float = 1e-7,
    max_time: float = 400.0,
    gravity: float = 9.80665,
) -> PeerSolution:
    """Relax a MuJoCo flex-rod cantilever to static equilibrium (module docstring).

    Parameters
    ----------
    length : float
        Free length L. [m]
    section : Section
        Cross-section constants (:func:`~solvers.peers.section_of`).
    n_elements : int
        Number of edges n, the clamped first one included.
    clamp : {"centred", "inside"}
        Placement of the clamped edge (:mod:`solvers.peers`).
    time_step : float
        Time step in units of 1/(n ω_ref). [-]
    damping : float
        Mass-proportional damping rate in units of ω_ref. [-]
    edge_timeconst : float
        Edge-constraint time constant in time steps (0: MuJoCo's default solref). [-]
    stretch_tol : float
        Largest edge strain accepted at equilibrium. [-]
    tol : float
        Equilibrium tolerance: tip change over one 1/ω_ref, relative to L. [-]
    max_time : float
        Simulated-time budget in units of 1/ω_ref. [-]
    gravity : float
        Gravitational acceleration g. [m/s^2]

    Returns
    -------
    PeerSolution

    Raises
    ------
    ConvergenceError
        No equilibrium within ``max_time``, a blow-up, or an equilibrium whose edges are
        stretched by more than ``stretch_tol``.
    """
    if clamp not in CLAMPS:
        raise ValueError(f"clamp must be one of {', '.join(CLAMPS)}, not {clamp!r}")
    omega = reference_frequency(length, section.bending_rigidity, section.mass_per_length,
                                gravity)
    dt = time_step / (int(n_elements) * omega)
    built = time.perf_counter()
    model, delta = build_model(length, section, n_elements, clamp=clamp, time_step=dt,
                               damping=damping * omega, edge_timeconst=edge_timeconst,
                               gravity=gravity)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    build_time = time.perf_counter() - built

    monitor = EquilibriumMonitor(length=length, window=1.0 / omega, tol=tol)
    chunk = max(1, round(0.05 / (dt * omega)))
    steps = 0
    walls = [0.0]
    start = time.perf_counter()
    done = monitor.add(data.time, data.flexvert_xpos[-1])
    while not done:
        if data.time * omega > max_time:
            raise ConvergenceError(
                f"mujoco: no static equilibrium after {data.time * omega:.0f}/omega_ref "
                f"({steps} steps); tip change {monitor.change():.2e} L per 1/omega_ref "
                f"> tol {tol:.1e}")
        mujoco.mj_step(model, data, nstep=chunk)
        steps += chunk
        walls.append(time.perf_counter() - start)
        done = monitor.add(data.time, data.flexvert_xpos[-1])
    wall = time.perf_counter() - start
    strain = _max_strain(data.flexvert_xpos, delta)
    if not strain <= stretch_tol:
        raise ConvergenceError(
            f"mujoco: rod stretched by {strain:.3g} (max edge strain) at equilibrium, above "
            f"{stretch_tol:.1e}: the edge constraints are too soft (edge solref), refusing")
    tip = data.flexvert_xpos[-1]
    times, tips = monitor.history()
    return PeerSolution(H=float(-tip[2]), W=float(tip[0]), steps=steps,
                        simulated_time=float(data.time), wall_time=wall, build_time=build_time,
                        max_strain=strain, times=times, wall_times=np.asarray(walls), tips=tips)


class MujocoSolver(Solver):
    """``mujoco``: MuJoCo 4 1D flex rod (Discrete Elastic Rod), damped discrete-time
    integration to static equilibrium. See :mod:`solvers.peers.mujoco`."""

    name = "mujoco"
    protocols = ("cantilever",)
    variants = {
        "n_elements": Variant(50, values=(20, 100),
                              description="number of rod edges (clamped one included)"),
        "clamp": Variant("centred", values=("inside",), choices=CLAMPS,
                         description="clamped first edge centred on the clamp, or inside the "
                                     "free length"),
        "time_step": Variant(0.5, description="time step in units of 1/(n omega_ref), "
                                              "omega_ref the rod's relaxation frequency"),
        "damping": Variant(2.0, description="mass-proportional damping in units of omega_ref"),
        "edge_timeconst": Variant(2.0, description="edge-constraint solref time constant in "
                                                   "time steps (0: MuJoCo default, refused)"),
    }
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="MuJoCo 4 flex rod (Discrete Elastic Rod, Bergou et al. 2008)")
    description = "MuJoCo 4 1D flex rod (outside simulator), damped relaxation"
    resolution = "n_elements"
    order = 2.0

    def applicable(self, protocol: str, inputs: pd.DataFrame) -> pd.Series:
        """Straight rods only: MuJoCo takes rest curvature from the initial pose."""
        return inputs["natural_curvature"].astype(float) == 0.0

    def run(self, protocol: str, inputs: pd.DataFrame, **variant):
        variant = self.resolve_variant(variant)
        usable = self.applicable(protocol, inputs)

        def simulate_row(row: pd.Series) -> PeerSolution:
            return simulate_cantilever(
                float(row["length"]), section_of(row), int(variant["n_elements"]),
                clamp=variant["clamp"], time_step=float(variant["time_step"]),
                damping=float(variant["damping"]),
                edge_timeconst=float(variant["edge_timeconst"]), gravity=float(row["gravity"]))

        return run_cantilever(self, inputs, variant, simulate_row, applicable=usable)
