"""Built-in ``discrete-elastic-rod`` solver core: a clamped cantilever relaxed to equilibrium.

Model
-----
Discrete Elastic Rod of Bergou et al. (2008) with the time-parallel-transported reference frames
of "Discrete Viscous Threads" (Bergou et al. 2010), in maximal coordinates (vertex positions and
one twist angle per edge); energy and analytic gradient in :mod:`solvers.der_energy`. Stretching
is stiff but finite.

Hessian
-------
The Hessian is NOT analytic: it is the central finite difference of the analytic gradient,
computed column-compressed with a graph colouring of the band (21 colours for the half bandwidth
10 of the interleaved ordering, i.e. 42 gradient evaluations per Hessian), symmetrised, and
factorised by banded Cholesky (LAPACK ``dpbsv``, as :func:`scipy.linalg.solveh_banded`). The
equilibrium is set by the analytic gradient only; the Hessian only affects the Newton rate.

Cost (issue 19): with numba (``fast`` extra; ``PHYSVAL_NUMBA=0`` switches it off) the energy,
gradient, frames, retraction and the whole coloured Hessian run compiled
(:mod:`solvers._der_kernels`, equal to the numpy code of :mod:`solvers.der_energy` to round-off);
per perturbed state the Hessian kernel evaluates only the stencils its compound direction moves
(about half; the others cancel in the central difference). ``benchmarks/bench_der.py`` on the
bundled campaign, CPU per sweep task (sweep + half-resolution u_num run), former numpy code
(037b37b) → now: n = 50 27.7 → 3.2 s, n = 10 21.9 → 1.8, n = 20 16.4 → 1.5, n = 100 27.4 → 3.3,
n = 50 at Δt = T/4 53.3 → 4.9, at 4 T 12.8 → 1.4 (all 159.5 → 16.1 s, 9.9×); H/L, W/L and their
u_num within 7.1e-11 of the former code, the same points flagged. Compiling costs about 14 s of
CPU once (cached in ``solvers/__pycache__``).

Dynamics
--------
Backward Euler with lumped masses and mass-proportional Rayleigh damping ``−c M v``:
``M (q − q₀ − Δt v₀)/Δt² + c M (q − q₀)/Δt + ∇E(q) − F = 0``, solved by Newton with a backtracking
(Armijo) line search on the incremental potential, a fresh Hessian at every iteration (a
modified Newton did not pay, :mod:`solvers.der_stepper`). Vertex ``i`` carries the mass
``μ (ē_{i−1} + ē_i)/2`` (μ the mass per length); the twist angle of edge ``j`` carries the
rotational inertia ``μ ē_j r_g²`` with ``r_g² = 2 B / EA`` (polar radius of gyration of a solid
circular section with the same ``B/EA``), so that twist is practically quasi-static.

Each Newton update is applied as a curvilinear (length-preserving to second order) update of the
edges, see :func:`_retract`; without it the stiff stretching forces tiny line-search steps.
A time step whose Newton iteration fails (25 iterations or a failed line search) is split into
two halves, recursively (at most 8 levels); the equilibrium does not depend on this.

Time scales and defaults: ``ω₁ = 1.8751² √(B / (μ L⁴))`` (first bending mode of the straight,
linear cantilever), ``ω_ref = √(ω₁² + g/L)`` (which tends to the pendulum frequency of a rod
hanging under its weight when Γ ≫ 12) and ``T = 1/ω_ref``. Default damping ``c = 2 ω_ref``
[1/s]: critical for the first bending mode of the linear cantilever (Γ → 0), and of the order of
critical for the hanging rod. Default time step ``Δt = T``: backward Euler then damps the linear
first mode by a factor 0.5 per step and the higher modes more, so the rod comes to rest
(``rest_tol = 1e-4``, below) in about 15 steps (measured on the 40 points of the bundled
campaign at n = 50: 12–17 steps at Δt = T, 6–8 at 4 T, 28–55 at T/4, then 1–2 static Newton
corrections; relaxing dynamically on to ``tol = 1e-9`` took about twice as many steps).

Static-equilibrium criterion (the cantilever protocol measures a static state), checked after
every step:

1. rest: the largest displacement of any vertex over the last simulated time ``T`` (from the
   state at ``t − T`` to ``t``) is below ``rest_tol · L`` (default
   :data:`REST_TOLERANCE` = 1e-4);
2. then, from that state, static Newton iterations ``q ← q − δ``, ``δ = K⁻¹ (∇E − F)`` (K the
   elastic Hessian, which must be positive definite: the equilibrium is stable), at most
   :data:`STATIC_NEWTON_ITERATIONS`, until the correction satisfies ``max|δx| < tol · L`` and
   ``max|δθ| < tol`` [rad]. The returned state is the last iterate, whose correction is below
   ``tol``: Newton converges quadratically here, so ``tol`` bounds its distance to the discrete
   equilibrium.

Condition 1 over a whole time scale rules out starting the static iteration at a turning point of
an oscillation; a static iteration that does not reach ``tol`` is discarded and the dynamics go
on from the last time step, to a rest 100 times tighter (at most ``tol``) before the next try.
The time step therefore sets the path, never the answer (to within ``tol``). Before issue 19,
condition 1 used ``tol`` too and condition 2 was a single check without update; the static
answers agree to 2e-9 L (measured on the bundled campaign, every variant, with the u_num runs).
If ``max_steps`` steps pass without both, :class:`~physval_data.errors.ConvergenceError` is raised.

Unstable rest: a run at rest to ``tol · L`` over ``T`` while K is not positive definite sits
on an unstable equilibrium. From the planar, untwisted start the symmetry holds it there exactly
(the twist angles and the out-of-plane coordinates stay 0 to the last bit), so it would never
leave; after :data:`UNSTABLE_REST_TIME_SCALES` time scales so, the run raises ConvergenceError
(flagged point) instead of running out ``max_steps``. Measured on the bundled VPS rod (circular
section, C/B = 1/(1 + ν) = 0.67) at n = 5 and Γ = 236, 472, 945: the lowest mode of K is a
uniform twist φ of the free edges. Only the first free vertex feels it: with the averaged material
frame its bending energy is ``B |κb|² cos²(φ/2) / (2 l̄)`` and its twist energy ``C φ² / (2 l̄)``,
so the planar state is a saddle when ``tan²(ψ/2) = |κb|²/4 > C/B``, ψ the turning angle there
(ψ = 79° at Γ = 236: 0.68 > 0.67). The strips (C/B > 1) and every case at n ≥ 10 converge.
Running out the 20000 steps cost 65 s per point.

Clamp
-----
Vertices 0 and 1 (one clamped edge, along +x) and the material frame of edge 0 (``m1 = +z``) are
fixed; gravity is along −z. Where the free length starts relative to the clamped edge matters:

* ``clamp_edge="centered"`` (default): the clamped edge straddles the clamp, its midpoint at the
  origin (``x₀ = −Δ/2``, ``x₁ = +Δ/2``, ``Δ = L/(n − 1.5)``); the tip is at arclength L from
  the origin. Edge tangents live at edge midpoints, so this imposes θ(0) = 0 exactly at s = 0 on
  the staggered grid: the error in H/L is O(1/n²).
* ``clamp_edge="behind"``: the clamped edge ends at the origin (``x₁ = 0``, ``Δ = L/(n − 2)``);
  the clamp condition then acts at s = −Δ/2 and the error in H/L is O(1/n).

W and H are measured from the origin (the clamp edge): ``W = x_tip``, ``H = −z_tip``.

Measured accuracy
-----------------
Against the inextensible elastica master curve, default settings, errors ``H/L − ref``:

=====  ============  ============  ============  ============  =====================
Γ      n = 20        n = 50        n = 100       n = 200       "behind", n = 100
=====  ============  ============  ============  ============  =====================
1      −1.96e−4      −2.85e−5      −6.92e−6      −1.70e−6      +2.49e−3
10     −2.92e−3      −4.30e−4      −1.05e−4      −2.57e−5      +7.26e−3
100    −7.22e−3      −1.16e−3      −2.87e−4      −7.08e−5      +5.01e−3
=====  ============  ============  ============  ============  =====================

Observed order 2.0–2.1 with ``clamp_edge="centered"`` and 0.86–1.09 with ``"behind"``. The
maximum strain is below 1e−7 (default EA), and the planar cantilever stays exactly planar.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from physval_data.errors import ConvergenceError
from solvers.der_energy import (
    HALF_BANDWIDTH,
    RodModel,
    angle_index,
    frames_of,
    kinematics,
    position_index,
)
from solvers.der_stepper import (
    _space_parallel_frames,
    _static_newton,
    _Stepper,
)

FIRST_MODE = 1.8751040687119611**2
"""``(β₁ L)²`` of the first bending mode of a clamped-free beam. [-]"""

REST_TOLERANCE = 1e-4
"""Default ``rest_tol``: largest vertex displacement over one time scale, relative to L, at which
the dynamic relaxation hands over to the static Newton iteration. [-]"""

UNSTABLE_REST_TIME_SCALES = 10
"""Time scales ``T`` the rod may stay at rest on a static state whose elastic Hessian is not
positive definite before the run is declared unconverged. [-]"""


@dataclass(frozen=True)
class RodDynamicsSolution:
    """Static equilibrium of a clamped discrete elastic rod reached by damped dynamics.

    Attributes
    ----------
    H : float
        Vertical drop of the free end below the clamp (positive when it sags). [m]
    W : float
        Horizontal reach of the free end from the clamp edge. [m]
    positions : numpy.ndarray
        Vertex positions, shape (n, 3), clamp edge at the origin. [m]
    twist_angles : numpy.ndarray
        Twist angle of each edge relative to its reference frame, shape (n-1,). [rad]
    directors : numpy.ndarray
        First material director ``m1`` of each edge, shape (n-1, 3). [-]
    steps : int
        Time steps taken. [-]
    simulated_time : float
        Simulated time. [s]
    converged : bool
        True (a run that does not converge raises instead of returning).
    tip_history : numpy.ndarray
        Free-end position after each step, shape (steps + 1, 3) (row 0: initial state). [m]
    time_history : numpy.ndarray
        Times of ``tip_history``, shape (steps + 1,). [s]
    length : float
        Free length L. [m]
    gamma : float
        Gravito-bending parameter ``μ g L³ / B``. [-]
    time_step : float
        Time step used. [s]
    damping : float
        Rayleigh mass-damping coefficient used. [1/s]
    stretching_rigidity : float
        Stretching rigidity EA used. [N]
    max_strain : float
        Largest absolute edge strain ``|e|/ē − 1`` at equilibrium. [-]
    residual_force : float
        Largest static residual force component on a free vertex at equilibrium. [N]
    residual_moment : float
        Largest static residual moment on a free twist angle at equilibrium. [N m]
    newton_iterations : int
        Total Newton iterations over all steps. [-]
    hessian_evaluations : int
        Elastic Hessians computed (each 42 batched gradient evaluations, partial ones with the
        compiled kernels), static iterations included. [-]
    static_iterations : int
        Static Newton corrections applied to the last state at rest (0: it already met the
        criterion). [-]
    """

    H: float
    W: float
    positions: np.ndarray
    twist_angles: np.ndarray
    directors: np.ndarray
    steps: int
    simulated_time: float
    converged: bool
    tip_history: np.ndarray
    time_history: np.ndarray
    length: float
    gamma: float
    time_step: float
    damping: float
    stretching_rigidity: float
    max_strain: float
    residual_force: float
    residual_moment: float
    newton_iterations: int
    hessian_evaluations: int
    static_iterations: int


def first_mode_frequency(length: float, bending_rigidity: float, mass_per_length: float) -> float:
    """Angular frequency of the first bending mode of the straight cantilever. [rad/s]"""
    return FIRST_MODE * math.sqrt(bending_rigidity / (mass_per_length * length**4))


def reference_frequency(
    length: float, bending_rigidity: float, mass_per_length: float, gravity: float
) -> float:
    """``ω_ref = √(ω₁² + g/L)``: the solver's time scale is ``T = 1/ω_ref``. [rad/s]

    It is the first bending frequency ω₁ for a stiff rod (Γ ≪ 12) and the pendulum frequency
    ``√(g/L)`` of a rod hanging under its weight (Γ ≫ 12).
    """
    omega1 = first_mode_frequency(length, bending_rigidity, mass_per_length)
    return math.sqrt(omega1**2 + gravity / length)


def default_stretching_rigidity(length: float, bending_rigidity: float, gamma: float) -> float:
    """Default EA: ``10⁷ (B/L²) max(1, Γ)`` [N].

    The axial force never exceeds the weight ``μ g L = Γ B/L²``, so the strain stays below
    ``10⁻⁷``, far below the discretisation error of H/L, while the Newton matrices stay well
    conditioned (stretch/bend stiffness ratio ``10⁷ max(1, Γ)/n²``).
    """
    return 1e7 * bending_rigidity / length**2 * max(1.0, gamma)


def _clamp_geometry(length: float, n: int, clamp_edge: str) -> tuple[float, float]:
    """Edge rest length Δ and abscissa of vertex 0 for a clamp placement."""
    if clamp_edge == "centered":
        delta = length / (n - 1.5)
        return delta, -0.5 * delta
    if clamp_edge == "behind":
        delta = length / (n - 2)
        return delta, -delta
    raise ValueError(f"clamp_edge must be 'centered' or 'behind', not {clamp_edge!r}")


def simulate_cantilever(
    length: float,
    bending_rigidity: float,
    twisting_rigidity: float,
    mass_per_length: float,
    n_vertices: int,
    *,
    time_step: float | None = None,
    stretching_rigidity: float | None = None,
    natural_curvature: float = 0.0,
    gravity: float = 9.80665,
    damping: float | None = None,
    tol: float = 1e-9,
    rest_tol: float = REST_TOLERANCE,
    max_steps: int = 20000,
    clamp_edge: str = "centered",
    initial_positions: np.ndarray | None = None,
    initial_directors: np.ndarray | None = None,
) -> RodDynamicsSolution:
    """Relax a horizontally clamped discrete elastic rod under gravity to static equilibrium.

    Parameters
    ----------
    length : float
        Free length L, measured from the clamp edge (the origin). [m]
    bending_rigidity : float
        Bending rigidity B (isotropic section). [N m²]
    twisting_rigidity : float
        Twisting rigidity C. [N m²]
    mass_per_length : float
        Mass per length μ. [kg/m]
    n_vertices : int
        Number of vertices n ≥ 4, including the two clamped ones.
    time_step : float, optional
        Time step Δt; default ``T = 1/ω_ref`` (see module docstring). [s]
    stretching_rigidity : float, optional
        EA; default :func:`default_stretching_rigidity`. [N]
    natural_curvature : float
        Natural curvature in the vertical plane; positive curls the free end upward. [1/m]
    gravity : float
        Gravitational acceleration g (along −z). [m/s²]
    damping : float, optional
        Rayleigh mass-damping coefficient c (force ``−c M v``); default ``2 ω_ref`` (critical for
        the first bending mode when Γ → 0). [1/s]
    tol : float
        Relative equilibrium tolerance of the static Newton correction (module docstring). [-]
    rest_tol : float
        Relative rest tolerance after which the static iteration starts (module docstring);
        values below ``tol`` are raised to ``tol``. [-]
    max_steps : int
        Maximum number of time steps.
    clamp_edge : {"centered", "behind"}
        Placement of the clamped edge relative to the clamp (module docstring).
    initial_positions : numpy.ndarray, optional
        Initial shape (n, 3) [m]. Only the directions of its free edges are used: the clamped
        edge is put in place and the free edges get their rest length. Default straight along
        +x.
    initial_directors : numpy.ndarray, optional
        Initial first material directors (n-1, 3); default the reference frames (no twist).

    Returns
    -------
    RodDynamicsSolution

    Raises
    ------
    ConvergenceError
        If the equilibrium criterion is not met within ``max_steps`` steps, or a step's Newton
        iteration fails.
    ValueError
        For non-physical inputs.
    """
    n = int(n_vertices)
    if n < 4:
        raise ValueError("n_vertices must be at least 4")
    for name, val in (
        ("length", length),
        ("bending_rigidity", bending_rigidity),
        ("twisting_rigidity", twisting_rigidity),
        ("mass_per_length", mass_per_length),
    ):
        if not (val > 0 and math.isfinite(val)):
            raise ValueError(f"{name} must be positive and finite, got {val!r}")
    if gravity < 0 or max_steps < 1 or not tol > 0 or not rest_tol > 0:
        raise ValueError("gravity must be >= 0, max_steps >= 1, tol > 0 and rest_tol > 0")
    rest_tol = max(float(rest_tol), float(tol))
    big_l, b, mu = float(length), float(bending_rigidity), float(mass_per_length)
    gamma = mu * gravity * big_l**3 / b
    omega = reference_frequency(big_l, b, mu, gravity)
    t_scale = 1.0 / omega
    dt = t_scale if time_step is None else float(time_step)
    c = 2.0 * omega if damping is None else float(damping)
    ea = (
        default_stretching_rigidity(big_l, b, gamma)
        if stretching_rigidity is None
        else float(stretching_rigidity)
    )
    if not (dt > 0 and c >= 0 and ea > 0):
        raise ValueError("time_step and stretching_rigidity must be > 0, damping >= 0")

    delta, x0 = _clamp_geometry(big_l, n, clamp_edge)
    rest = np.full(n - 1, delta)
    vor = 0.5 * (rest[:-1] + rest[1:])
    kappa_bar = 2.0 * np.tan(0.5 * natural_curvature * vor)
    rod = RodModel(rest, kappa_bar, b, float(twisting_rigidity), ea)

    ix, ith = position_index(n), angle_index(n)
    size = 4 * n - 1
    vertex_mass = np.zeros(n)
    vertex_mass[:-1] += 0.5 * mu * rest
    vertex_mass[1:] += 0.5 * mu * rest
    mass = np.zeros(size)
    mass[ix] = vertex_mass[:, None]
    mass[ith] = mu * rest * (2.0 * b / ea)
    force = np.zeros(size)
    force[ix[:, 2]] = -vertex_mass * gravity

    clamp = np.array([[x0, 0.0, 0.0], [x0 + delta, 0.0, 0.0]])
    if initial_positions is None:
        x = np.zeros((n, 3))
        x[:, 0] = x0 + delta * np.arange(n)
    else:
        given = np.array(initial_positions, dtype=float)
        if given.shape != (n, 3):
            raise ValueError("initial_positions must have shape (n_vertices, 3)")
        e = np.diff(given, axis=0)[1:]
        norm = np.linalg.norm(e, axis=1)
        if not np.all(norm > 0):
            raise ValueError("initial_positions has coincident vertices")
        x = np.empty((n, 3))
        x[2:] = clamp[1] + np.cumsum(delta * e / norm[:, None], axis=0)
    x[:2] = clamp
    frames = _space_parallel_frames(x)
    q = np.zeros(size)
    q[ix] = x
    if initial_directors is not None:
        d1 = np.asarray(initial_directors, dtype=float)
        t = frames.tangents
        cross = np.einsum("ij,ij->i", np.cross(frames.u, d1), t)
        q[ith] = np.arctan2(cross, np.einsum("ij,ij->i", frames.u, d1))
        q[ith[0]] = 0.0
    frames = frames_of(q, frames)

    fd_steps = np.where(np.isin(np.arange(size), ith), 1e-6, 1e-6 * delta)
    newton_tol = max(1e-3 * tol, 1e-13)
    stepper = _Stepper(rod, mass, force, c, big_l, newton_tol, fd_steps)

    lag = max(1, math.ceil(t_scale / dt - 1e-9))
    window: deque[np.ndarray] = deque([q[ix].copy()], maxlen=lag + 1)
    tips = [q[ix[-1]].copy()]
    v = np.zeros(size)
    unstable_rest = 0  # consecutive steps at rest with an indefinite elastic Hessian
    rest_bound = rest_tol  # current rest criterion (tightened after a failed static try)
    for step in range(1, max_steps + 1):
        q_new = stepper.advance(q, v, frames, dt)
        v = (q_new - q) / dt
        q = q_new
        frames = frames_of(q, frames)
        x = q[ix]
        window.append(x.copy())
        tips.append(x[-1].copy())
        if len(window) <= lag:
            continue
        moved = np.max(np.linalg.norm(x - window[0], axis=1))
        if moved >= rest_bound * big_l:
            unstable_rest = 0
            continue
        static = _static_newton(stepper, q, frames, tol)
        if static is None:  # at rest, but not a stable equilibrium (K not positive definite)
            unstable_rest = unstable_rest + 1 if moved < tol * big_l else 0
            if unstable_rest >= UNSTABLE_REST_TIME_SCALES * lag:
                raise ConvergenceError(
                    f"discrete-elastic-rod: at rest for {UNSTABLE_REST_TIME_SCALES} time scales"
                    " on an unstable static state (elastic Hessian not positive definite),"
                    f" no stable equilibrium (Gamma={gamma:.4g}, n={n}, tol={tol:g})"
                )
            continue
        unstable_rest = 0
        q_static, frames_static, r, static_iterations = static
        if q_static is None:  # did not reach tol: relax on, to a 100 times tighter rest first
            rest_bound = max(tol, 1e-2 * rest_bound)
            continue
        kin = kinematics(q_static, frames_static)
        x = q_static[ix]
        free_x = ix[2:].ravel()
        return RodDynamicsSolution(
            H=float(-x[-1, 2]),
            W=float(x[-1, 0]),
            positions=x.copy(),
            twist_angles=q_static[ith].copy(),
            directors=kin.m1.copy(),
            steps=step,
            simulated_time=step * dt,
            converged=True,
            tip_history=np.array(tips),
            time_history=dt * np.arange(step + 1),
            length=big_l,
            gamma=gamma,
            time_step=dt,
            damping=c,
            stretching_rigidity=ea,
            max_strain=float(np.max(np.abs(kin.lengths / rest - 1.0))),
            residual_force=float(np.max(np.abs(r[free_x]))),
            residual_moment=float(np.max(np.abs(r[ith[1:]]), initial=0.0)),
            newton_iterations=stepper.iterations,
            hessian_evaluations=stepper.hessians,
            static_iterations=static_iterations,
        )
    raise ConvergenceError(
        f"discrete-elastic-rod: no static equilibrium after {max_steps} steps "
        f"(simulated {max_steps * dt:.3g} s, {max_steps * dt / t_scale:.3g} time scales; "
        f"Gamma={gamma:.4g}, n={n}, tol={tol:g})"
    )


def simulate_cantilever_sweep(
    lengths: Sequence[float],
    bending_rigidity: float,
    twisting_rigidity: float,
    mass_per_length: float,
    n_vertices: int,
    *,
    warm_start: bool = False,
    **kw,
) -> list[RodDynamicsSolution]:
    """:func:`simulate_cantilever` for several free lengths, in the given order.

    Parameters
    ----------
    lengths : sequence of float
        Free lengths. [m]
    bending_rigidity, twisting_rigidity, mass_per_length, n_vertices
        As in :func:`simulate_cantilever`.
    warm_start : bool
        Start each length from the previous equilibrium scaled by the length ratio (same
        directors) instead of from the straight rod. The stopping criterion is unchanged, so this
        changes the cost, not the answer (to within ``tol``). With the dynamic relaxation all
        the way to ``tol`` it saved about 10 % of the steps (Γ = 1.2 … 17, n = 40); since the
        relaxation stops at rest to ``rest_tol``, it saves a quarter of the Hessians (measured on
        the bundled campaign: 1.28–1.39 times fewer at n = 10 and 50, H/L within 1e-9 of the
        cold start), and :class:`DiscreteElasticRodSolver` warm-starts within each sample.
        Off by default here.
    **kw
        Keyword arguments of :func:`simulate_cantilever` (not ``initial_positions`` /
        ``initial_directors``).

    Returns
    -------
    list of RodDynamicsSolution
    """
    out: list[RodDynamicsSolution] = []
    for length in lengths:
        start: dict[str, np.ndarray] = {}
        if warm_start and out:
            prev = out[-1]
            start = {
                "initial_positions": prev.positions * (float(length) / prev.length),
                "initial_directors": prev.directors,
            }
        out.append(
            simulate_cantilever(
                length, bending_rigidity, twisting_rigidity, mass_per_length, n_vertices,
                **start, **kw,
            )
        )
    return out


__all__ = [
    "HALF_BANDWIDTH",
    "RodDynamicsSolution",
    "default_stretching_rigidity",
    "first_mode_frequency",
    "reference_frequency",
    "simulate_cantilever",
    "simulate_cantilever_sweep",
]


# --- physval solver registration -----------------------------------------------------------------
from physval_data.protocols.cantilever import reduce as _cantilever  # noqa: E402
from physval_data.registry import Solver, SolverInfo, Variant  # noqa: E402
from solvers._sweep import run_by_sample  # noqa: E402


class DiscreteElasticRodSolver(Solver):
    """``discrete-elastic-rod``: Bergou et al.'s DER in maximal coordinates, damped implicit
    Euler to static equilibrium (:func:`simulate_cantilever`).

    The points of one sample are solved in their order, each started from the previous
    equilibrium scaled to its length (as :func:`simulate_cantilever_sweep` with
    ``warm_start=True``): same answer to within ``tol``, fewer steps. A point retried alone
    after its sample failed starts from the straight rod.

    ``time_step`` is a multiple of the rod's natural time scale 1/ω_ref (see
    :func:`reference_frequency`), so that one value means the same thing for every case.
    Torsional rigidity: G J with G = E / (2 (1 + ν)) and J of the section (circle: π d⁴/32;
    strip: w h³/3).
    """

    name = "discrete-elastic-rod"
    protocols = ("cantilever",)
    variants = {
        "n_vertices": Variant(50, values=(10, 20, 100), description="number of vertices"),
        "time_step": Variant(1.0, values=(0.25, 4.0),
                             description="time step in units of the rod's time scale 1/omega"),
    }
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="Bergou et al. 2008/2010",
                      seed_codes=(("Discrete Elastic Rod", {}),))
    resolution = "n_vertices"
    order = 2.0
    convergence_resolutions = (10, 20, 40, 80)

    def run(self, protocol: str, inputs, **variant):
        variant = self.resolve_variant(variant)
        # Each case is solved once: when a sample fails, run_by_sample retries it point by
        # point, and the retry reads the converged points and re-raises the failed ones.
        solved: dict = {}

        def solve_sample(rows):
            out = []
            previous = None
            for label, row in rows.iterrows():
                if label in solved:
                    if isinstance(solved[label], ConvergenceError):
                        raise solved[label]
                    out.append(solved[label])
                    continue
                E, nu = float(row["young_modulus"]), float(row["poisson_ratio"])
                if row["cross_section"] == "circle":
                    polar = np.pi * float(row["diameter"]) ** 4 / 32
                else:
                    polar = float(row["width"]) * float(row["thickness"]) ** 3 / 3
                twisting = E / (2 * (1 + nu)) * polar
                B, mu = float(row["bending_rigidity"]), float(row["mass_per_length"])
                L, g = float(row["length"]), float(row["gravity"])
                dt = float(variant["time_step"]) / reference_frequency(L, B, mu, g)
                start = {} if previous is None else {
                    "initial_positions": previous.positions * (L / previous.length),
                    "initial_directors": previous.directors}
                try:
                    s = simulate_cantilever(L, B, twisting, mu, int(variant["n_vertices"]),
                                            time_step=dt, natural_curvature=float(
                                                row["natural_curvature"]), gravity=g, **start)
                except ConvergenceError as exc:
                    solved[label] = exc
                    raise
                previous = s
                solved[label] = (s.H, s.W)
                out.append(solved[label])
            return out

        H, W, ok, messages = run_by_sample(inputs, solve_sample)
        return _cantilever.simulated_dataset(inputs, H, W, ok, self.name, variant, messages)
