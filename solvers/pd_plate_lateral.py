"""``projective-dynamics-plate`` on the Lateral Buckling protocol.

Threshold, as PD can measure it (no Hessian matrix): **the growth of lateral perturbations
under the local/global iteration.** For a given w/L and Γ* the planar state (gravity in the
plate's plane, along −y) is relaxed quasi-statically (:func:`solvers.pd_plate_relax.relax`,
residual below 1e−8; z stays exactly 0 by symmetry). Linearised about it, one local/global
iteration maps a lateral perturbation z to ``T z = z − L⁻¹ H z`` (L the prefactorised global
matrix, H the Hessian of the PD energy, both on the free z's); T is self-adjoint in the L inner
product with eigenvalues ``1 − μ``, ``H v = μ L v``, so perturbations grow iff the smallest μ is
negative. μ_min is computed by Lanczos (scipy ``eigsh``, ``M = L`` factorised once) with
``H v`` from PD's own exact gradient (``∇E − f``, the residual of its constraint energies) at
``z = ε v`` — odd in z, so this is exact to O(ε²) — and Γ*_c is the zero of μ_min(Γ*) by the
secant method (μ_min is close to linear in Γ*).

Simply iterating from a perturbation does *not* work in an affordable number of iterations, a
weakness measured in ``benchmarks/bench_projective_dynamics.py --plate``: near Γ*_c the
|μ| are of order 1e−6 (the global matrix's z-block carries the full membrane weight, the
Hessian's does not), so the perturbation changes by 1e−6 per iteration while modes mix; the
sign of the growth of max |z| changes at Γ* ≈ 11 after 4000 iterations and ≈ 15 after 16000,
while the threshold is 24.77 (w/L = 0.1, mesh_x = 20; this energy's narrow-strip
12.854 √(B C)/(D w) is 23.78).

Membrane: ``Y_pd = LATERAL_STRETCH D / w²``, so that the strip's in-plane bending rigidity is
``LATERAL_STRETCH / 12`` (≈ 83) times its weak one and the in-plane sag barely shifts the
threshold; with the cantilever's soft ``Y_pd`` the strip would sag by more than its width.

Tilted clamp: the plate relaxed under ``g (0, −cos α, −sin α)`` from the largest tilt down, each
tilt started from the previous state; the lateral displacement of the free edge's midpoint is
``y sin α − z cos α`` (koiter-shell's convention). At α = 0 past the threshold the planar state
is unstable; the state coming from the smallest tilt relaxes onto the buckled branch. A tilt
that is not static within 50000 iterations flags its point (no value); the next tilt starts
from the last static state. Near α = 0 the relaxation slows down (measured, L = 23 cm,
w = 10 cm, mesh_x = 20: 8900 iterations at 90°, 5900–9900 from 75° to 30°, 44250 at 2°, not
static at 1° — 10 to 60 s per tilt on the loaded 2-core machine on the numpy path, about a
tenth of that with the compiled kernels of :mod:`solvers._pd_plate_kernels`).

Bundled campaign (``synthetic-tilted-clamp-seed-plates``, w = 10 cm, ``mesh_x=10``; the default
``mesh_x=20`` was not run on it, its tilt sweep alone took about 10 min per length): 160 s,
45/48 points (flagged: L = 23 cm at 1° and 0°, next to its threshold, and L = 25 cm at tilt 0,
whose relaxation from the flat strip onto the buckled branch is not static after 50000
iterations); predicted transition length 0.228 m (Γ*_c = 25.0–27.1 over the three lengths),
threshold grade **refine** (P(pass) 0), tilted readings **fail**: |lateral|/L 20–35 % above
the readings at tilts 10°–45° (the soft bending and stiff torsion of the hinge energy).
At the default ``mesh_x=20`` (``benchmarks/bench_default_sweeps.py``, 2026-12-24, compiled
kernels): 54–80 s of CPU (numpy path 976 s), 45/48 points (the same three
flagged), predicted transition length 0.233 m (u_num 0.014 m from ``mesh_x=10``; Γ*_c
26.2–28.7 over the lengths 17–27 cm), grade **refine** (u_num 72 % of u_val², median).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import scipy.sparse.linalg as spla

from physval_data.errors import ConvergenceError
from solvers._plate_lateral import LateralShellModel
from solvers._plate_lateral import run_lateral as _shared_run_lateral
from solvers.pd_plate import GlobalStep, PDPlate, build_plate, residual
from solvers.pd_plate_relax import plate_rigidity, relax

LATERAL_STRETCH = 1.0e3
"""``Y_pd w² / D`` on lateral buckling. [-]"""

GROWTH_ITERATIONS = 4000
"""Local/global iterations over which the perturbation's growth is measured. [-]"""

PERTURBATION = 1e-8
"""Amplitude of the lateral perturbation over L. [-]"""

G0 = 9.80665


def gravity_direction(tilt: float) -> np.ndarray:
    """Unit gravity in the plate's frame for a clamp tilted ``tilt`` [rad] from the vertical."""
    return np.array([0.0, -math.cos(tilt), -math.sin(tilt)])


def _unit_plate(w_over_l: float, gamma: float, mesh_x: int, tilt: float = 0.0,
                mesh: str = "regular") -> PDPlate:
    """The lateral PD plate in units L = 1, D = 1 at Γ* = ρ g h L³ / D (g = G0)."""
    return build_plate(1.0, w_over_l, 1.0, LATERAL_STRETCH / w_over_l**2, gamma / G0, mesh_x,
                       G0 * gravity_direction(tilt), mesh=mesh)


def growth_rate(w_over_l: float, gamma: float, *, mesh_x: int, mesh: str = "regular",
                iterations: int = GROWTH_ITERATIONS, max_steps: int = 2000) -> float:
    """Logarithmic growth rate per iteration of a lateral perturbation of the planar state
    (module docstring); > 0: unstable. [-]

    Raises
    ------
    ConvergenceError
        If the planar state does not relax.
    """
    plate = _unit_plate(w_over_l, gamma, mesh_x, mesh=mesh)
    gs = GlobalStep(plate, math.inf)
    base = relax(plate, plate.mesh.rest, iterations=50, time_step=math.inf, max_steps=max_steps,
                 static_tol=1e-7, step=gs, label="planar state: ")
    q = base.positions.copy()
    x, y = plate.mesh.rest[:, 0], plate.mesh.rest[:, 1]
    free = plate.free
    q[free, 2] += PERTURBATION * (x[free] ** 2 + x[free] * y[free] / w_over_l)
    chunk = 100
    amplitudes = []
    for _ in range(max(4, iterations // chunk)):
        q = gs.iterate(q, None, chunk)
        amplitudes.append(float(np.max(np.abs(q[:, 2]))))
    half = len(amplitudes) // 2
    return math.log(amplitudes[-1] / amplitudes[half]) / (chunk * (len(amplitudes) - 1 - half))


def lowest_lateral_mode(w_over_l: float, gamma: float, *, mesh_x: int,
                        mesh: str = "regular", max_steps: int = 4000) -> float:
    """Smallest μ of ``H v = μ L v`` on the lateral (z) perturbations of the planar state
    (module docstring); negative: lateral perturbations grow under the iteration. [-]

    Raises
    ------
    ConvergenceError
        If the planar state does not relax or Lanczos does not converge.
    """
    plate = _unit_plate(w_over_l, gamma, mesh_x, mesh=mesh)
    gs = GlobalStep(plate, math.inf)
    base = relax(plate, plate.mesh.rest, iterations=50, time_step=math.inf, max_steps=max_steps,
                 static_tol=1e-8, step=gs, label="planar state: ")
    q0 = base.positions
    free = plate.free
    lz = gs.stiffness[free][:, free].tocsc()  # z-block of L (h = inf: no mass term)
    lu = spla.splu(lz)

    def hessian_vector(v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float).ravel()
        eps = 1e-7 / max(float(np.max(np.abs(v))), 1e-300)
        q = q0.copy()
        q[free, 2] += eps * v
        return residual(plate, q, gs.stiffness)[free, 2] / eps

    n = len(free)
    op = spla.LinearOperator((n, n), matvec=hessian_vector, dtype=float)
    minv = spla.LinearOperator((n, n), matvec=lambda v: lu.solve(np.asarray(v, float).ravel()),
                               dtype=float)
    x = plate.mesh.rest[free]
    start = x[:, 0] ** 2 + x[:, 0] * x[:, 1] / w_over_l
    try:
        values = spla.eigsh(op, k=1, M=lz, Minv=minv, which="SA", v0=start, tol=1e-10,
                            maxiter=20 * n, return_eigenvectors=False)
    except spla.ArpackNoConvergence as exc:
        raise ConvergenceError("projective-dynamics-plate: Lanczos on the lateral modes did"
                               " not converge") from exc
    return float(values[0])


def lateral_threshold(w_over_l: float, *, mesh_x: int, mesh: str = "regular",
                      guess: float = 16.0, rtol: float = 1e-4,
                      max_evaluations: int = 12) -> float:
    """Γ*_c at w/L: the zero of :func:`lowest_lateral_mode` in Γ* by the secant method. [-]

    Raises
    ------
    ValueError
        For w/L outside (0, 1].
    ConvergenceError
        If the secant does not settle within ``max_evaluations``.
    """
    if not 0.0 < w_over_l <= 1.0:
        raise ValueError(f"w_over_l must be in (0, 1], got {w_over_l!r}")
    a, b = 0.9 * guess, 1.1 * guess
    fa = lowest_lateral_mode(w_over_l, a, mesh_x=mesh_x, mesh=mesh)
    fb = lowest_lateral_mode(w_over_l, b, mesh_x=mesh_x, mesh=mesh)
    for _ in range(max_evaluations):
        if fb == fa:
            break
        c = b - fb * (b - a) / (fb - fa)
        c = min(max(c, 0.25 * min(a, b)), 4.0 * max(a, b))
        if abs(c - b) < rtol * abs(c):
            return float(c)
        a, fa, b = b, fb, c
        fb = lowest_lateral_mode(w_over_l, b, mesh_x=mesh_x, mesh=mesh)
    raise ConvergenceError(f"projective-dynamics-plate: no lateral threshold found at"
                           f" w/L={w_over_l:.3g} (secant on the lowest lateral mode did not"
                           " settle)")


def transition_length(width: float, weight_over_rigidity: float, *, mesh_x: int,
                      mesh: str = "regular", rtol: float = 1e-3) -> tuple[float, float]:
    """Length where Γ*(L) = Γ*_c(w/L): fixed point ``L ← (Γ*_c(w/L) D/(ρ g h))^(1/3)``. [m]

    Returns the transition length [m] and Γ*_c there [-].
    """
    gamma_c = 20.0
    length = (gamma_c / weight_over_rigidity) ** (1.0 / 3.0)
    for _ in range(8):
        gamma_c = lateral_threshold(min(width / length, 1.0), mesh_x=mesh_x, mesh=mesh,
                                    guess=gamma_c)
        new = (gamma_c / weight_over_rigidity) ** (1.0 / 3.0)
        if abs(new - length) < rtol * new:
            return new, gamma_c
        length = new
    raise ConvergenceError("projective-dynamics-plate: transition length did not settle")


def tilted_sweep(w_over_l: float, gamma: float, tilts: np.ndarray, *, mesh_x: int,
                 mesh: str = "regular", iterations: int = 50,
                 max_steps: int = 1000) -> tuple[np.ndarray, list[str]]:
    """Lateral displacement over L of the free end at each tilt [rad] (in the given order,
    each relaxed from the previous static state; module docstring). A tilt that is not static
    after ``max_steps`` steps gets NaN and a message, the next one starts from the last
    static state."""
    q = None
    out, failures = [], []
    for alpha in np.asarray(tilts, dtype=float):
        plate = _unit_plate(w_over_l, gamma, mesh_x, tilt=float(alpha), mesh=mesh)
        start = plate.mesh.rest if q is None else q
        if alpha == 0.0:
            # nudged so that the symmetry can break: the smallest tilt's state by 1e-6 L, a
            # length measured at tilt 0 only (started flat) by 1e-4 L
            start = start.copy()
            start[plate.free, 2] += (1e-4 if q is None else 1e-6) * plate.mesh.rest[
                plate.free, 0] ** 2
        try:
            state = relax(plate, start, iterations=iterations, time_step=math.inf,
                          max_steps=max_steps, label=f"tilt {math.degrees(alpha):.3g} deg: ")
        except ConvergenceError as exc:
            out.append(math.nan)
            failures.append(str(exc))
            continue
        q = state.positions
        out.append(state.tip[1] * math.sin(alpha) - state.tip[2] * math.cos(alpha))
    return np.array(out), failures


def transition_prediction(row: pd.Series, *, mesh_x: int, mesh: str
                          ) -> tuple[float, float, float, float]:
    """Tilt-0 transition length of one sample [m], its material sd [m] (L³ ∝ D/(ρ g h) at
    fixed Γ*_c, the w/L slope of Γ*_c neglected), its u_num [m] (Richardson from ``mesh_x``
    and ``mesh_x // 2`` at the observed order 0.5 of the threshold, mesh_x 10, 20, 40) and
    Γ*_c there [-]."""
    d = plate_rigidity(float(row["young_modulus"]), float(row["thickness"]),
                       float(row["poisson_ratio"]))
    a = float(row["density"]) * float(row["gravity"]) * float(row["thickness"]) / d
    width = float(row["width"])
    length_c, gamma_c = transition_length(width, a, mesh_x=mesh_x, mesh=mesh)
    coarse, _ = transition_length(width, a, mesh_x=max(4, mesh_x // 2), mesh=mesh)
    var = sum((c * float(row.get(k + "_sd", 0.0) or 0.0) / float(row[k]) / 3.0) ** 2
              for k, c in (("density", -1.0), ("young_modulus", 1.0), ("thickness", 2.0)))
    return (length_c, length_c * math.sqrt(var), abs(length_c - coarse) / (2.0**0.5 - 1.0),
            gamma_c)


def lateral_model(variant: dict) -> LateralShellModel:
    """``projective-dynamics-plate`` as a :class:`solvers._plate_lateral.LateralShellModel`:
    per sample :func:`transition_prediction`; per length the threshold at its w/L (secant
    started from the sample's Γ*_c) and :func:`tilted_sweep` (|lateral| at tilt 0; a tilt
    that is not static flags its point)."""
    mesh_x, mesh = int(variant["mesh_x"]), str(variant["mesh"])
    iterations = int(variant["iterations"])

    def threshold(w_over_l, _nu, mesh_points, _across, guess):
        return lateral_threshold(w_over_l, mesh_x=mesh_points, mesh=mesh, guess=guess)

    def tilted(row, length, tilts):
        d = plate_rigidity(float(row["young_modulus"]), float(row["thickness"]),
                           float(row["poisson_ratio"]))
        gamma = (float(row["density"]) * float(row["gravity"]) * float(row["thickness"]) / d
                 * length**3)
        values, failures = tilted_sweep(min(float(row["width"]) / length, 1.0), gamma, tilts,
                                        mesh_x=mesh_x, mesh=mesh, iterations=iterations)
        return np.where(tilts == 0.0, np.abs(values), values) * length, failures

    return LateralShellModel(threshold, mesh_x, 0.5, tilted,
                             lambda row: transition_prediction(row, mesh_x=mesh_x, mesh=mesh))


def run_lateral(inputs: pd.DataFrame, applicable: np.ndarray, variant: dict, name: str):
    """The simulated lateral-buckling dataset of ``projective-dynamics-plate``: the shared
    plate path :func:`solvers._plate_lateral.run_lateral` with :func:`lateral_model`."""
    return _shared_run_lateral(inputs, applicable, variant, name, lateral_model(variant))
