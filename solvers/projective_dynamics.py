"""Built-in ``projective-dynamics`` solver: Bouaziz et al. 2014's local/global solver, planar rod.

Model
-----
Projective Dynamics ("Fusing Constraint Projections for Fast Simulation", SIGGRAPH 2014) on a
chain of ``n`` vertices in the vertical (x, z) plane. The elastic energy is a sum of constraint
energies ``E_i(q) = (w_i / 2) min_{p ∈ C_i} |A_i q − p|²``, each with a linear "differential"
``A_i q`` of the positions and a constraint set ``C_i`` with a closed-form projection:

* **strain constraint** per edge ``j``: ``A_j q = x_{j+1} − x_j``, ``C_j`` the vectors of the rest
  length Δ (projection: rescale to length Δ); weight ``w = EA_pd / Δ``;
* **bending constraint** per interior vertex ``i``: ``A_i q = x_{i−1} − 2 x_i + x_{i+1}`` (the
  curve's Laplacian, the 1D analogue of the paper's cotangent mean-curvature vector), ``C_i``
  the vectors of the rest Laplacian's length ``|Δx̄_i| = 2 Δ sin(κ̄ Δ / 2)`` in any direction
  (projection: rescale, as the paper's bending constraint); weight ``w = B / Δ³``, so that the
  energy ``(B / (2Δ)) · 4 sin²(φ/2)`` of a turning angle φ matches ``B κ² Δ / 2`` for small φ.
  For a straight rest shape the projection is 0 and the bending energy is the *quadratic*
  ``(B / 2Δ³) |x_{i−1} − 2 x_i + x_{i+1}|²``: it grows like ``4 sin²(φ/2)`` instead of φ², the
  "linearised bending" of PD. The unsigned projection also makes a naturally curved rod's rest
  set contain its mirror image (curling down costs what curling up does); the bundled campaign
  has no natural curvature.

Stretching is soft on purpose: ``EA_pd = STRETCH_RATIO · (B / L²) · max(1, Γ)``, so the strain
stays below ``1 / STRETCH_RATIO = 1e−2`` (the axial force never exceeds the weight
``Γ B / L²``). A physical EA (``~10⁷ B / L²`` for the strips here) is out of PD's reach: the
local/global iteration contracts the slow bending modes only by about ``1 − 5 B / (EA_pd L²)``
per iteration (a modal estimate, not a measurement), so the iterations needed grow like EA_pd
(measured below).

Scope: this planar chain runs the cantilever. Lateral buckling needs twist, which this
positions-only chain lacks: on that protocol the solver runs a 3D Cosserat PD rod (positions
and per-edge quaternion frames, after Soler et al. 2018; :mod:`solvers.pd_rod3d`,
:mod:`solvers.pd_rod3d_lateral`) with ``n_vertices − 1`` edges, threshold-only (the tilt-0
readings; tilted readings not applicable). PD on the plate is ``projective-dynamics-plate``
(:mod:`solvers.pd_plate_solver`).

Dynamics (the paper's Algorithm 1)
----------------------------------
Implicit Euler with lumped masses ``μ Δ`` (half at the free end) and gravity along −z. Per time
step: ``s = q + h v + h² M⁻¹ f_ext``; start from ``q = s``; then ``iterations`` times a *local
step* (every constraint's projection ``p_i`` of the current ``A_i q``) and a *global step*
``(M / h² + Σ w_i A_iᵀ A_i) q = M s / h² + Σ w_i A_iᵀ p_i``. The constant matrix is the same
for x and z and is inverted once per case, so all cases of a sweep step together as one
batched product. Vertices 0 and 1 (the clamped edge,
straddling the clamp: ``x₀ = −Δ/2``, ``x₁ = +Δ/2``, ``Δ = L / (n − 1.5)``) are fixed; H and W are
measured from the origin. No damping other than implicit Euler's.

Static criterion (both required, checked after every step):

1. the free end moved less than ``tol · L`` over the last time ``T = 1/ω_ref`` (the DER solver's
   time scale, :func:`solvers.discrete_elastic_rod.reference_frequency`);
2. at that stationary state, the Newton correction of the PD energy ``δ = K⁻¹ (∇E − f)`` (K the
   exact Hessian of the PD energy, positive definite: a stable equilibrium) satisfies
   ``max |δ| < static_tol · L``.

Criterion 2 matters because a fixed number of iterations started from ``s`` (as in the paper)
has a *biased* stationary state: a state that no longer moves is not an equilibrium of the PD
energy unless the iterations per step converge. Condition 1 without 2 is therefore reported as a
:class:`~physval_data.errors.ConvergenceError` ("stationary but out of equilibrium"), never as
a result; so is a run that meets neither within ``max_steps``.

Measured (``benchmarks/bench_projective_dynamics.py --tables`` reprints these)
---------------------------------------------------------------------------
**Iterations per step.** "H/L − elastica, Newton correction / L" of the stationary state,
criterion 2 off so the bias shows (n = 50, h = 0.25 T; 333 to 2581 steps):

==========  ==================  ==================  ==================  ==================
iterations  Γ = 1               Γ = 10              Γ = 100             Γ = 1000
==========  ==================  ==================  ==================  ==================
10          −2.9e−4, 3.6e−4     −4.9e−3, 1.2e−2     +1.6e−2, 2.3e−2     +1.2e−2, 2.8e−2
30          +6.0e−5, 1.3e−5     +2.7e−4, 3.4e−3     +5.3e−3, 1.6e−2     +8.3e−3, 1.9e−2
100         +7.2e−5, 4.5e−8     +2.5e−3, 2.1e−4     +3.9e−3, 1.4e−3     +4.6e−3, 5.2e−3
300         +7.2e−5, 4.5e−8     +2.6e−3, 2.6e−6     +3.9e−3, 1.2e−5     +3.8e−3, 7.5e−5
1000        +7.2e−5, 4.5e−8     +2.6e−3, 1.5e−8     +3.9e−3, 3.1e−7     +3.8e−3, 8.1e−7
==========  ==================  ==================  ==================  ==================

The iterations needed grow with Γ (EA_pd grows with Γ): 30 suffice at Γ = 1, 300 at Γ = 1000
(criterion 2 at 1e−4 L). With h = T the bias is larger (Γ = 10, n = 20: Newton corrections
1.1e−1, 2.6e−2, 3.3e−3, 1.1e−6 for 10, 30, 100, 1000 iterations). The time-step bias grows like
``h²``, so a larger step does not save work. With EA_pd = 10³ B/L² (Γ = 10, h = T), the bias
fell like 1/iterations: 1.3e−1, 1.3e−2, 3.3e−4 H/L for 1, 10, 100 iterations. A physical EA
(~10⁷ B/L²) would need millions of iterations per step.

**Linearised bending at large Γ.** H/L − elastica of the PD energy's equilibrium
(:func:`solvers.pd_rod.energy_minimum`, Newton). Stiff strain constraints
(EA = 10⁸ max(1, Γ) B/L²) isolate the quadratic bending discretisation; "soft" is the
registered solver's EA_pd:

=====  =========  =========  =========  =========  =========  ==================
n      Γ = 1      Γ = 10     Γ = 100    Γ = 1000   Γ = 10⁴    soft, Γ = 10 … 10⁴
=====  =========  =========  =========  =========  =========  ==================
20     −1.7e−4    −4.3e−4    −1.6e−3    −1.0e−2    −2.1e−2    +2.0e−3 … −1.7e−2
40     −4.0e−5    −9.7e−5    −3.2e−4    −1.5e−3    −7.3e−3    +2.6e−3 … −2.5e−3
80     −9.7e−6    −2.3e−5    −7.5e−5    −2.6e−4    −1.6e−3    +2.7e−3 … +3.2e−3
160    −2.4e−6    −5.7e−6    −1.8e−5    −5.9e−5    −2.4e−4    +2.7e−3 … +4.6e−3
=====  =========  =========  =========  =========  =========  ==================

At fixed n the quadratic bending's error grows with Γ, by about 40× from Γ = 1 to 10³ and
180× to 10⁴ at n = 40, because the clamp's curvature boundary layer puts large turning angles
on a few vertices. It still converges at order 2 (2.0 at Γ ≤ 100; 2.5–2.8, pre-asymptotic,
at Γ = 10⁴). Which part of this is the ``4 sin²(φ/2)`` linearisation and which is the
chain's other O(Δ²) errors was not separated (no angle-exact twin of this chain was built).
With the soft strain constraint, stretch dominates from Γ ≈ 10 up: a floor of
+2.7e−3 to +4.6e−3 that refinement does not remove.

**Convergence under refinement**
(:func:`physval_data.protocols.cantilever.convergence.convergence_study`, default
variant, Γ = 0.1 … 1000, n = 10, 20, 40, 80): max error 3.6e−2, 2.3e−3, 3.7e−3, 4.4e−3
(observed "order" 4.0, −0.7, −0.25). At Γ = 0.1, where stretch is negligible, the observed
order of H/L is 2.26, 2.05, 1.94. The stated ``order = 2`` (used for the Richardson u_num) is
that of the discretisation. It is not the order of the error against the inextensible master
curve, which stops at the stretch floor. The points at Γ = 1000 for n = 10 and 20 are flagged
unconverged (criterion 2). The study's maximum skips them. The report's study
(``convergence_resolutions``) stops at n = 40: 38 s of CPU against 69 s with n = 80
(2026-12-23, ``benchmarks/bench_default_sweeps.py --convergence``), and n = 80 adds only
another point on the stretch floor.

**Bundled campaign** (``synthetic-pet-acetate-vps``, 40 points, Γ ≈ 1 to 2100). The default
sweep takes 81 s (about 2900 times the master curve). Grades: default **pass** (P = 0.94;
39/40 converged: PET-100 at L = 0.913 m, Γ = 2076, stops 1.2e−4 L from equilibrium and is
flagged). ``iterations=100`` **fail** (14/40 converged). ``n_vertices=20`` **fail**
(35/40 converged; P(pass) = 0.39). Re-measured on 2026-12-23 under the current grade rule
(``benchmarks/bench_default_sweeps.py``; 82–90 s of CPU with the Richardson half-resolution
run): the default is **refine** (within its band: OK; max |E|/u_val 3.1), because the
half-resolution run (n = 25) leaves 4 of the 39 answered points unconverged, so their u_num
is unknown. Its cantilever output is diagnosed ``unexplained``. Lateral buckling (tilt-0
readings, 4 s): **pass** (P = 0.84).

Kernel: a case's whole time stepping runs in :mod:`solvers._pd_rod_kernels` (numba; numpy here if
off): default sweep with its half-resolution run 23 s CPU, was 113 s; convergence study 1.5 s,
was 44 s (2026-12-24, one process, ``benchmarks/bench_pd_rod_kernels.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from physval_data.errors import ConvergenceError
from solvers import _pd_rod_kernels
from solvers.discrete_elastic_rod import reference_frequency
from solvers.pd_rod import (
    CLAMPED,
    PDRod,
    build_rod,
    edges_of,
    global_matrix,
    projections,
    static_check,
)

STRETCH_RATIO = 1.0e2
"""``EA_pd / ((B / L²) max(1, Γ))``: the strain constraint's stiffness (strain ≤ 1e−2). [-]"""


@dataclass(frozen=True)
class PDRodSolution:
    """Stationary state of a projective-dynamics cantilever.

    Attributes
    ----------
    H : float
        Vertical drop of the free end below the clamp. [m]
    W : float
        Horizontal reach of the free end from the clamp. [m]
    positions : numpy.ndarray
        Vertex positions (n, 2) as (x, z), clamp at the origin. [m]
    steps : int
        Time steps taken. [-]
    iterations : int
        Local/global iterations per step. [-]
    time_step : float
        Time step h. [s]
    static_correction : float
        ``max |δ| / L`` of the PD energy's Newton correction at the returned state. [-]
    min_stiffness_eigenvalue : float
        Smallest eigenvalue of the PD energy's Hessian (free DOFs). [N/m]
    max_strain : float
        Largest ``|edge length / Δ − 1|``. [-]
    gamma : float
        Γ of the case. [-]
    converged : bool
        True when both static criteria hold (see the module docstring).
    """

    H: float
    W: float
    positions: np.ndarray
    steps: int
    iterations: int
    time_step: float
    static_correction: float
    min_stiffness_eigenvalue: float
    max_strain: float
    gamma: float
    converged: bool


@dataclass
class _Batch:
    """Cases integrated together (one global matrix inverse per case)."""

    rods: list[PDRod]
    steps: np.ndarray  # h per case [s]
    inverse: np.ndarray  # (P, n-2, n-2)
    clamp_terms: np.ndarray  # (P, n-2, 2)
    inertia: np.ndarray  # (P, n, 1) = m / h²
    stretch: np.ndarray  # (P, 1, 1)
    bend: np.ndarray  # (P, 1, 1)
    radius: np.ndarray  # (P,)
    rest: np.ndarray  # (P, 1, 1)

    @classmethod
    def of(cls, rods: list[PDRod], steps: np.ndarray) -> _Batch:
        mats = [global_matrix(rod, h) for rod, h in zip(rods, steps, strict=True)]
        inverse = np.linalg.inv(np.stack([m for m, _ in mats]))
        return cls(rods, steps, inverse, np.stack([c for _, c in mats]),
                   np.stack([r.mass[:, None] for r in rods]) / steps[:, None, None] ** 2,
                   np.array([r.stretch_weight for r in rods])[:, None, None],
                   np.array([r.bend_weight for r in rods])[:, None, None],
                   np.array([r.bend_radius for r in rods]),
                   np.array([r.rest_edge for r in rods])[:, None, None])

    def step(self, s: np.ndarray, active: np.ndarray, iterations: int) -> np.ndarray:
        """``iterations`` local/global iterations from ``s`` for the active cases (the paper's
        Algorithm 1); returns the new positions of those cases."""
        y = s.copy()
        inertial = self.inertia[active] * s
        inverse, clamp = self.inverse[active], self.clamp_terms[active]
        ws, wb, rest = self.stretch[active], self.bend[active], self.rest[active]
        radius = self.radius[active]
        curved = bool(np.any(radius != 0.0))
        for _ in range(iterations):
            e = y[:, 1:] - y[:, :-1]
            edges = rest * e / np.sqrt(np.sum(e * e, axis=2, keepdims=True))
            rhs = inertial.copy()
            rhs[:, :-1] -= ws * edges
            rhs[:, 1:] += ws * edges
            if curved:
                bends = np.stack([projections(yk, self.rods[k])[1] for yk, k in
                                  zip(y, np.flatnonzero(active), strict=True)])
                rhs[:, :-2] += wb * bends
                rhs[:, 1:-1] -= 2.0 * wb * bends
                rhs[:, 2:] += wb * bends
            y[:, CLAMPED:] = np.matmul(inverse, rhs[:, CLAMPED:] - clamp)
        return y


def simulate_cantilevers(lengths, bending_rigidities, mass_per_lengths, n_vertices: int, *,
                         iterations: int = 100, time_step: float = 0.25,
                         stretching_rigidities=None, natural_curvatures=None,
                         gravity: float = 9.80665, tol: float = 1e-9,
                         static_tol: float | None = 1e-4,
                         max_steps: int = 20000) -> list[PDRodSolution | ConvergenceError]:
    """Integrate clamped PD rods under gravity until each is static (module docstring).

    All cases run together (vectorised over cases); each stops on its own criterion.

    Parameters
    ----------
    lengths, bending_rigidities, mass_per_lengths : array_like
        Per case: free length L [m], B [N m²], μ [kg/m].
    n_vertices : int
        Number of vertices n ≥ 4, the two clamped ones included.
    iterations : int
        Local/global iterations per time step (≥ 1).
    time_step : float
        h in units of each case's time scale ``T = 1/ω_ref``. [-]
    stretching_rigidities : array_like, optional
        EA_pd per case; default ``STRETCH_RATIO (B/L²) max(1, Γ)``. [N]
    natural_curvatures : array_like, optional
        Rest curvature per case, positive curling upward (default 0). [1/m]
    gravity : float
        g. [m/s²]
    tol : float
        Tip motion over T below ``tol · L`` (criterion 1). [-]
    static_tol : float or None
        Newton correction below ``static_tol · L`` (criterion 2); None skips the check (used only
        to measure the bias of a stationary state, never by the registered solver). [-]
    max_steps : int
        Maximum number of time steps.

    Returns
    -------
    list
        Per case, a :class:`PDRodSolution` or the :class:`ConvergenceError` saying why not
        (not stationary after ``max_steps`` steps, or stationary but out of equilibrium).

    Raises
    ------
    ValueError
        For non-physical inputs.
    """
    lengths = np.atleast_1d(np.asarray(lengths, dtype=float))
    size = lengths.size
    bs = np.broadcast_to(np.asarray(bending_rigidities, dtype=float), (size,))
    mus = np.broadcast_to(np.asarray(mass_per_lengths, dtype=float), (size,))
    kappa = np.zeros(size) if natural_curvatures is None else np.broadcast_to(
        np.asarray(natural_curvatures, dtype=float), (size,))
    for name, value in (("length", lengths), ("bending_rigidity", bs),
                        ("mass_per_length", mus)):
        if not np.all((value > 0) & np.isfinite(value)):
            raise ValueError(f"{name} must be positive and finite")
    if int(iterations) < 1 or max_steps < 1 or not tol > 0:
        raise ValueError("iterations and max_steps must be >= 1 and tol > 0")
    if not (time_step > 0 and math.isfinite(time_step)):
        raise ValueError(f"time_step must be positive and finite, got {time_step!r}")
    gammas = mus * gravity * lengths**3 / bs
    scales = np.array([1.0 / reference_frequency(L, b, mu, gravity)
                       for L, b, mu in zip(lengths, bs, mus, strict=True)])
    eas = (STRETCH_RATIO * bs / lengths**2 * np.maximum(1.0, gammas)
           if stretching_rigidities is None
           else np.broadcast_to(np.asarray(stretching_rigidities, dtype=float), (size,)))
    rods = [build_rod(L, b, ea, mu, n_vertices, natural_curvature=k, gravity=gravity)
            for L, b, ea, mu, k in zip(lengths, bs, eas, mus, kappa, strict=True)]
    h = time_step * scales
    batch = _Batch.of(rods, h)
    lag = max(1, math.ceil(1.0 / time_step - 1e-9))
    q = np.stack([rod.straight() for rod in rods])
    v = np.zeros_like(q)
    kick = np.stack([rod.force / rod.mass[:, None] for rod in rods]) * (h**2)[:, None, None]
    clamp = np.stack([rod.clamp for rod in rods])
    out: list = [None] * size
    if _pd_rod_kernels.enabled():
        runs = _pd_rod_kernels.run_cases(batch, q, kick, clamp, h, int(iterations), lag,
                                         tol * lengths, max_steps)
        for k, (qk, steps, stationary) in enumerate(runs):
            out[k] = (_finish(qk, rods[k], steps, int(iterations), h[k], gammas[k], static_tol)
                      if stationary else _not_stationary(max_steps, time_step, gammas[k],
                                                         n_vertices, int(iterations)))
        return out
    history = [q[:, -1].copy()]
    active = np.ones(size, dtype=bool)
    for step in range(1, max_steps + 1):
        s = q[active] + h[active, None, None] * v[active] + kick[active]
        s[:, :CLAMPED] = clamp[active]
        new = batch.step(s, active, int(iterations))
        v[active] = (new - q[active]) / h[active, None, None]
        q[active] = new
        history.append(q[:, -1].copy())
        if step <= lag:
            continue
        moved = np.linalg.norm(history[-1] - history[-1 - lag], axis=1)
        for k in np.flatnonzero(active & (moved < tol * lengths)):
            active[k] = False
            out[k] = _finish(q[k], rods[k], step, int(iterations), h[k], gammas[k], static_tol)
        if not active.any():
            return out
        history = history[-lag - 1:]
    for k in np.flatnonzero(active):
        out[k] = _not_stationary(max_steps, time_step, gammas[k], n_vertices, int(iterations))
    return out


def _not_stationary(max_steps: int, time_step: float, gamma: float, n_vertices: int,
                    iterations: int) -> ConvergenceError:
    """The error of a case that did not meet criterion 1 within ``max_steps`` steps."""
    return ConvergenceError(
        f"projective-dynamics: not stationary after {max_steps} steps"
        f" ({max_steps * time_step:.3g} time scales; Gamma={gamma:.4g},"
        f" n={n_vertices}, iterations={iterations})")


def _finish(q: np.ndarray, rod: PDRod, step: int, iterations: int, h: float, gamma: float,
            static_tol: float | None) -> PDRodSolution | ConvergenceError:
    """Apply criterion 2 to a stationary state."""
    correction, lowest = static_check(q, rod)
    if static_tol is not None and not correction < static_tol:
        return ConvergenceError(
            f"projective-dynamics: stationary but out of equilibrium after {step} steps"
            f" (Newton correction {correction:.2g} L > {static_tol:g} L; Gamma={gamma:.4g},"
            f" n={rod.n}, iterations={iterations}): too few iterations per step")
    strain = np.linalg.norm(edges_of(q), axis=1) / rod.rest_edge - 1.0
    return PDRodSolution(
        H=float(-q[-1, 1]), W=float(q[-1, 0]), positions=q.copy(), steps=step,
        iterations=iterations, time_step=h, static_correction=correction,
        min_stiffness_eigenvalue=lowest, max_strain=float(np.max(np.abs(strain))),
        gamma=gamma, converged=static_tol is not None)


def simulate_cantilever(length: float, bending_rigidity: float, mass_per_length: float,
                        n_vertices: int, **kw) -> PDRodSolution:
    """One case of :func:`simulate_cantilevers` (scalar ``stretching_rigidities`` and
    ``natural_curvatures`` accepted); raises its :class:`ConvergenceError` instead of
    returning it."""
    (result,) = simulate_cantilevers([length], bending_rigidity, mass_per_length,
                                     n_vertices, **kw)
    if isinstance(result, ConvergenceError):
        raise result
    return result


# --- physval solver registration -----------------------------------------------------------------
from physval_data.errors import UnknownSolverError  # noqa: E402
from physval_data.protocols.cantilever import reduce as _cantilever  # noqa: E402
from physval_data.registry import Solver, SolverInfo, Variant  # noqa: E402


class ProjectiveDynamicsSolver(Solver):
    """``projective-dynamics``: Bouaziz et al. 2014's local/global implicit Euler on a planar
    rod with strain and quadratic bending constraints, integrated until static
    (:func:`simulate_cantilevers`; criteria in the module docstring). Points that are not
    static, or stationary but out of equilibrium, are flagged unconverged. On lateral
    buckling: the 3D Cosserat PD rod, threshold from the lowest lateral mode of its linearised
    iteration (:mod:`solvers.pd_rod3d_lateral`; tilt-0 readings only).
    """

    name = "projective-dynamics"
    protocols = ("cantilever", "lateral_buckling")
    ignored_variants = {"lateral_buckling": ("iterations", "time_step")}
    """Lateral buckling is quasi-static (eigen-analysis of the iteration about relaxed planar
    states): no time step, no iterations per step."""
    report_variants = "default"
    not_in_report_reason = (
        "the default report runs its default variant only: 23 s of CPU on the bundled"
        " cantilever with its Richardson half-resolution run since its numba kernel (113 s"
        " before; 300 local/global iterations per step being needed for the stationary state"
        " to lie within 1e-4 L of equilibrium), lateral buckling 3 s (2026-12-24,"
        " benchmarks/bench_pd_rod_kernels.py, bench_default_sweeps.py); its five other"
        " one-at-a-time cantilever variants (80 s more with the kernel, n = 100 alone 55 s)"
        " and two lateral ones run with --include projective-dynamics")
    variants = {
        "n_vertices": Variant(50, values=(20, 100), description="number of vertices"),
        "iterations": Variant(300, values=(30, 100),
                              description="local/global iterations per time step"),
        "time_step": Variant(0.25, values=(1.0,),
                             description="time step in units of the rod's time scale 1/omega"),
    }
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="Bouaziz et al. 2014 (Projective Dynamics)",
                      seed_codes=(("Projective Dynamics", {}),))
    resolution = "n_vertices"
    order = 2.0
    convergence_resolutions = (10, 20, 40)
    """The report's convergence study (module docstring: max error 3.6e-2, 2.3e-3, 3.7e-3;
    the stretch floor of the soft strain constraints from n = 20 on)."""

    def resolve_variant(self, given=None):
        """As the base class, then range checks naming the variant."""
        variant = super().resolve_variant(given)
        if variant["n_vertices"] < 4:
            raise UnknownSolverError(
                f"variant n_vertices={variant['n_vertices']}: must be at least 4")
        if variant["iterations"] < 1:
            raise UnknownSolverError(
                f"variant iterations={variant['iterations']}: must be at least 1")
        if not (variant["time_step"] > 0 and math.isfinite(variant["time_step"])):
            raise UnknownSolverError(
                f"variant time_step={variant['time_step']}: must be positive and finite")
        return variant

    def applicable(self, protocol: str, inputs):
        """Lateral buckling: the tilt-0 readings of strips (a threshold-only model); every
        cantilever case."""
        if protocol == "lateral_buckling":
            return (inputs["cross_section"] == "rectangle") & (inputs["tilt"] == 0.0)
        return super().applicable(protocol, inputs)

    def run(self, protocol: str, inputs, **variant):
        variant = self.resolve_variant(variant)
        if protocol == "lateral_buckling":
            return self._run_lateral(inputs, variant)
        results = simulate_cantilevers(
            inputs["length"].to_numpy(float), inputs["bending_rigidity"].to_numpy(float),
            inputs["mass_per_length"].to_numpy(float), int(variant["n_vertices"]),
            iterations=int(variant["iterations"]), time_step=float(variant["time_step"]),
            natural_curvatures=inputs["natural_curvature"].to_numpy(float),
            gravity=float(inputs["gravity"].iloc[0]) if len(inputs) else 9.80665)
        H = np.full(len(inputs), np.nan)
        W = np.full(len(inputs), np.nan)
        ok = np.zeros(len(inputs), dtype=bool)
        messages = []
        for k, (result, (_, row)) in enumerate(zip(results, inputs.iterrows(), strict=True)):
            if isinstance(result, ConvergenceError):
                messages.append(f"{row['sample_id']} L={row['length']:.4g} m: {result}")
            else:
                H[k], W[k], ok[k] = result.H, result.W, True
        return _cantilever.simulated_dataset(inputs, H, W, ok, self.name, variant, messages)

    def _run_lateral(self, inputs, variant):
        """The 3D Cosserat PD rod (:func:`solvers.pd_rod3d_lateral.run_lateral`)."""
        from solvers.pd_rod3d_lateral import run_lateral

        for key in self.ignored_variants["lateral_buckling"]:
            if variant[key] != self.variants[key].default:
                raise UnknownSolverError(
                    f"variant {key}={variant[key]!r}: {self.name} on lateral_buckling is"
                    " quasi-static (threshold by eigen-analysis of the iteration)")
        applicable = self.applicable("lateral_buckling", inputs).to_numpy()
        return run_lateral(inputs, applicable, int(variant["n_vertices"]) - 1, self.name,
                           variant)
