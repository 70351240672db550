"""Discrete inextensible Kirchhoff rod in reduced coordinates: static equilibrium by Newton.

The rod is described by its tangent angle only (no positions, no inextensibility constraint), in
the spirit of Super-Helices / Super-Clothoids (Bertails et al. 2006, Casati & Bertails 2013).
Positions are recovered by integrating the tangent.

Planar model (the only one implemented here)
--------------------------------------------
Arclength ``s`` in [0, L], ``theta(s)`` the angle of the tangent *below* the horizontal (+x),
gravity along -z. The unknowns are the nodal angles ``theta_1 .. theta_n`` on the grid
``s_j = L (j / n)^p`` (``p = mesh_grading``, default 2: refined toward the clamp, which makes the
error nearly independent of Gamma; p = 1 is uniform); ``theta_0 = -clamp_angle`` is imposed by
the clamp. ``theta`` is piecewise linear (a P1 Ritz-Galerkin method), so the curvature
``k_i = (theta_i - theta_{i-1}) / ds_i`` is constant on each element:
the discrete rod is a G1 chain of circular arcs (a "super-circle" rod; the Super-Clothoid
generalisation would make ``k`` piecewise linear). The energy is

    E = sum_i 1/2 B (k_i - kbar_i)^2 ds_i  -  w g int_0^L (L - u) sin theta(u) du,

the second term being the gravity potential ``int w g z ds`` written with the drop
``-z(s) = int_0^s sin theta`` and one integration by parts. It is integrated per element with
Gauss-Legendre quadrature (``theta`` is linear on an element; with 6 points the quadrature
error is below 2e-16 |dtheta|^12 per element, i.e. at round-off for element turning angles below
1 rad). Every element couples only its two end angles, so the exact Hessian is tridiagonal and a
Newton step costs O(n) (banded Cholesky).

Everything is solved in dimensionless form (arclength over L, energy over B/L), where the only
load parameter is the gravito-bending number Gamma = w g L^3 / B.

Accuracy (measured against the master curve of the notes, Gamma = 0.1 .. 1e4): the end-point
error is O(n^-2) (observed order 2.000), max(|dH/L|, |dW/L|) ~ 0.1 / n^2 on the default graded
mesh for every Gamma (~ 5.6 / n^2 at Gamma = 1e4 on a uniform mesh). Equilibria returned are
local minima (Hessian positive definite); with strong natural curvature several may exist and
the one reached from the starting guess is returned.

Convergence criterion
---------------------
The gradient ``dE/dtheta_j`` is the out-of-balance torque at node j. Newton stops when

    ||grad E||_1  <=  tol * M  +  16 eps (1 + max|theta|) sum_i (L / ds_i) B / L,

with ``M = w g L^2 + B max|kbar|`` (``B / L`` if both vanish) the torque scale of the load. The
first term bounds the angle error of the converged state by about ``tol * M L / B`` (the Green's
function of the clamped-free bending operator is bounded by L / B); the second is the round-off
floor of the residual itself (the discrete bending operator has condition number ~ n^2;
``sum_i L / ds_i = n^2`` on a uniform mesh), below which no iterate can go. The tolerance
actually used is returned with the solution.

Extension to 3D (not implemented)
---------------------------------
The Newton driver :func:`_minimise_banded` only needs ``energy``, ``gradient`` and a Hessian in
LAPACK upper banded form with any number of super-diagonals, and the energy class only the
per-element strain ``k_i``, its rest value and the tangent as a function of nodal unknowns. The
planar Hessian is banded because the tangent at u depends on theta(u) alone. In 3D this holds if
the unknowns are nodal orientations (three angles or a rotation vector per node): curvatures and
twist per element come from the relative rotation of its two end frames, gravity from the
tangent of each frame, and the Hessian has bandwidth 5 (three unknowns per node). If instead the
unknowns were the element curvatures and twist (Super-Helix style), the tangent would depend on
all upstream elements and the Hessian would be dense.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from physval_data.errors import ConvergenceError
from physval_data.reference.newton import NewtonFailure as _NewtonFailure
from physval_data.reference.newton import armijo as _armijo
from physval_data.reference.newton import cholesky_or_none as _cholesky_or_none
from physval_data.reference.newton import mesh_nodes
from physval_data.reference.newton import solve_shifted as _solve_shifted
from solvers.planar_rod_energy import PlanarRodEnergy

__all__ = [
    "PlanarRodSolution",
    "centreline",
    "mesh_nodes",
    "solve_planar_cantilever",
    "solve_planar_cantilever_sweep",
]


def _lowest_mode(ab: NDArray[np.float64]) -> NDArray[np.float64]:
    """Eigenvector of the lowest eigenvalue of a symmetric banded matrix (upper form)."""
    _, vec = scipy.linalg.eig_banded(ab, lower=False, select="i", select_range=(0, 0))
    return vec[:, 0]


def _minimise_banded(
    energy: Callable[[NDArray[np.float64]], float],
    gradient: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    hessian_banded: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    tolerance: Callable[[NDArray[np.float64]], float],
    noise: Callable[[NDArray[np.float64]], float],
    x0: NDArray[np.float64],
    *,
    shift_unit: float,
    max_step: float,
    max_iter: int,
) -> tuple[NDArray[np.float64], int, float, float]:
    """Modified Newton (shifted Cholesky + capped step + Armijo backtracking) to a MINIMUM.

    A point meeting the gradient tolerance is accepted only if the Hessian there is positive
    definite (Cholesky succeeds); at a saddle or maximum (e.g. a rod standing straight up past
    its self-weight buckling load) the iterate is pushed along the lowest eigenvector, downhill
    in energy, and Newton resumes. Each such push counts as one step.

    Returns the minimiser, the number of steps, the l1 gradient norm and the tolerance it met.
    Raises :class:`_NewtonFailure` when ``max_iter`` steps do not reach it.
    """
    x = np.array(x0, dtype=float)
    gnorm = float("nan")
    for it in range(max_iter + 1):
        g = gradient(x)
        gnorm = float(np.sum(np.abs(g)))
        tol_abs = tolerance(x)
        if not np.isfinite(gnorm):
            raise _NewtonFailure("non-finite gradient")
        ab = None
        if gnorm <= tol_abs:
            ab = hessian_banded(x)
            if _cholesky_or_none(ab, 0.0) is not None:
                return x, it, gnorm, tol_abs
        if it == max_iter:
            break
        if ab is not None:  # stationary but not a minimum: leave along negative curvature
            mode = _lowest_mode(ab)
            mode *= max_step / float(np.max(np.abs(mode)))
            if np.dot(g, mode) > 0.0:
                mode = -mode
            slack = noise(x)
            x = _armijo(energy, x, mode, lambda t, slack=slack: 10.0 * slack * t)
            continue
        p = _solve_shifted(hessian_banded(x), g, shift_unit)
        biggest = float(np.max(np.abs(p)))
        if biggest > max_step:
            p *= max_step / biggest
        slope = float(np.dot(g, p))
        slack = noise(x)
        x = _armijo(energy, x, p, lambda t, a=slope, b=slack: -1e-4 * t * a - b)
    raise _NewtonFailure(f"not converged in {max_iter} Newton steps: |grad|_1 = {gnorm:.3e}")


def _solve_dimensionless(
    problem: PlanarRodEnergy,
    theta_start: NDArray[np.float64],
    tol: float,
    max_iter: int,
    max_stages: int,
) -> tuple[NDArray[np.float64], int, float, float]:
    """Newton at full load, falling back on adaptive load continuation from zero gravity."""
    max_step = 0.5  # [rad] cap on the largest nodal change per Newton step

    def run(prob: PlanarRodEnergy, start: NDArray[np.float64]):
        return _minimise_banded(
            prob.energy,
            prob.gradient,
            prob.hessian_banded,
            lambda th: prob.gradient_tolerance(th, tol),
            prob.energy_noise,
            start,
            shift_unit=max(1.0, abs(prob.gamma)) * 1e-2 / prob.n,
            max_step=max_step,
            max_iter=max_iter,
        )

    try:
        return run(problem, theta_start)
    except _NewtonFailure as first_failure:
        reason = str(first_failure)
    # Load continuation: gravity ramped from 0, step doubled on success, quartered on failure.
    total_iterations = 0
    lam, dlam = 0.0, 0.25
    theta = problem.unloaded_equilibrium()
    for _ in range(max_stages):
        lam_try = min(1.0, lam + dlam)
        try:
            theta_new, its, gnorm, tol_abs = run(problem.with_gamma(problem.gamma * lam_try), theta)
        except _NewtonFailure as failure:
            reason = str(failure)
            dlam *= 0.25
            if dlam < 1e-6:
                break
            continue
        total_iterations += its
        theta, lam = theta_new, lam_try
        if lam >= 1.0:
            return theta, total_iterations, gnorm, tol_abs
        dlam *= 2.0
    raise ConvergenceError(
        f"kirchhoff-rod: no equilibrium found at Gamma = {problem.gamma:.6g} "
        f"(n = {problem.n}; load continuation stopped at {lam:.3g} of the load: {reason})"
    )


@dataclass(frozen=True)
class PlanarRodSolution:
    """Static equilibrium of a planar clamped rod.

    Attributes
    ----------
    H : float
        Vertical drop of the free end below the clamp (positive when it sags). [m]
    W : float
        Horizontal reach of the free end from the clamp. [m]
    theta : ndarray, shape (n+1,)
        Nodal tangent angles below the horizontal, clamp first. [rad]
    x : ndarray, shape (n+1,)
        Horizontal node positions. [m]
    z : ndarray, shape (n+1,)
        Vertical node positions, +z against gravity (``z[-1] == -H``). [m]
    iterations : int
        Newton steps taken (summed over load-continuation stages).
    gradient_norm : float
        l1 norm of the energy gradient (out-of-balance nodal torques) at the solution. [N m]
    converged : bool
        Always True: a solve that does not converge raises ConvergenceError.
    gradient_tolerance : float
        The threshold ``gradient_norm`` met (see the module docstring). [N m]
    gamma : float
        Gravito-bending number w g L^3 / B of the solve. [-]
    """

    H: float
    W: float
    theta: NDArray[np.float64]
    x: NDArray[np.float64]
    z: NDArray[np.float64]
    iterations: int
    gradient_norm: float
    converged: bool
    gradient_tolerance: float
    gamma: float


def centreline(
    theta: ArrayLike, s_nodes: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Node positions of a chain of circular arcs with the given nodal tangent angles.

    Element i, of length ``ds_i = s_i - s_{i-1}``, turns uniformly from ``theta_{i-1}`` to
    ``theta_i``; its chord is ``ds_i sinc(dtheta_i / 2)`` along the mean angle (exact, and
    stable for small turns).

    Parameters
    ----------
    theta : array_like, shape (n+1,)
        Nodal tangent angles below the horizontal. [rad]
    s_nodes : array_like, shape (n+1,)
        Node arclengths from the clamp, increasing. [m]

    Returns
    -------
    x, z : ndarray, shape (n+1,)
        Node positions, clamp at the origin, +z against gravity. [m]
    """
    theta = np.asarray(theta, dtype=float)
    h = np.diff(np.asarray(s_nodes, dtype=float))
    mid = 0.5 * (theta[1:] + theta[:-1])
    chord = h * np.sinc(np.diff(theta) / (2.0 * np.pi))  # np.sinc(x) = sin(pi x) / (pi x)
    x = np.concatenate(([0.0], np.cumsum(chord * np.cos(mid))))
    z = np.concatenate(([0.0], -np.cumsum(chord * np.sin(mid))))
    return x, z


def _natural_curvature_array(natural_curvature: float | ArrayLike, n: int) -> NDArray[np.float64]:
    kappa = np.asarray(natural_curvature, dtype=float)
    if kappa.ndim == 0:
        return np.full(n, float(kappa))
    if kappa.shape != (n,):
        raise ValueError(
            f"natural_curvature must be a scalar or have shape ({n},), got {kappa.shape}"
        )
    return kappa.copy()


def solve_planar_cantilever(
    length: float,
    bending_rigidity: float,
    mass_per_length: float,
    n_elements: int,
    *,
    natural_curvature: float | ArrayLike = 0.0,
    clamp_angle: float = 0.0,
    gravity: float = 9.80665,
    initial_theta: ArrayLike | None = None,
    mesh_grading: float = 2.0,
    tol: float = 1e-10,
    max_iter: int = 100,
    max_stages: int = 200,
) -> PlanarRodSolution:
    """Static equilibrium of a clamped inextensible rod sagging under its own weight.

    Clamp at the origin, clamp direction tilted ``clamp_angle`` above +x, gravity along -z.

    Parameters
    ----------
    length : float
        Free length L. [m]
    bending_rigidity : float
        Bending rigidity B. [N m^2]
    mass_per_length : float
        Mass per unit length w_lin (a mass, not a weight). [kg/m]
    n_elements : int
        Number of elements n (n + 1 nodes).
    natural_curvature : float or array_like of shape (n,)
        Natural curvature, per element if an array; positive curls the free end upward,
        against gravity. [1/m]
    clamp_angle : float
        Clamp direction above the horizontal (positive tilts upward). [rad]
    gravity : float
        Gravitational acceleration g. [m/s^2]
    initial_theta : array_like of shape (n+1,), optional
        Starting nodal angles (entry 0 is ignored, the clamp imposes it). [rad]
        Default: the zero-gravity equilibrium.
    mesh_grading : float
        Exponent p >= 1 of the node map ``s_j = L (j / n)^p``; p > 1 refines toward the clamp,
        where the curvature varies fastest at large Gamma. 1 gives a uniform mesh.
    tol : float
        Relative tolerance on the out-of-balance nodal torques (module docstring). [-]
    max_iter : int
        Maximum Newton steps per load stage.
    max_stages : int
        Maximum load-continuation stages tried when Newton fails at the full load.

    Returns
    -------
    PlanarRodSolution

    Raises
    ------
    ConvergenceError
        When neither Newton at the full load nor load continuation reaches the tolerance.
    """
    if not length > 0.0:
        raise ValueError(f"length must be positive, got {length}")
    if not bending_rigidity > 0.0:
        raise ValueError(f"bending_rigidity must be positive, got {bending_rigidity}")
    if not mass_per_length >= 0.0:
        raise ValueError(f"mass_per_length must be non-negative, got {mass_per_length}")
    if int(n_elements) != n_elements or n_elements < 1:
        raise ValueError(f"n_elements must be a positive integer, got {n_elements}")
    if not tol > 0.0:
        raise ValueError(f"tol must be positive, got {tol}")
    n = int(n_elements)
    gamma = mass_per_length * gravity * length**3 / bending_rigidity
    kbar = -length * _natural_curvature_array(natural_curvature, n)
    s_hat = mesh_nodes(n, mesh_grading)
    problem = PlanarRodEnergy(h=np.diff(s_hat), gamma=gamma, theta0=-float(clamp_angle), kbar=kbar)
    if initial_theta is None:
        start = problem.unloaded_equilibrium()
    else:
        guess = np.asarray(initial_theta, dtype=float)
        if guess.shape != (n + 1,):
            raise ValueError(f"initial_theta must have shape ({n + 1},), got {guess.shape}")
        start = guess[1:].copy()
    theta_free, iterations, gnorm, tol_abs = _solve_dimensionless(
        problem, start, tol, max_iter, max_stages
    )
    theta = np.concatenate(([problem.theta0], theta_free))
    x, z = centreline(theta, length * s_hat)
    torque_unit = bending_rigidity / length
    return PlanarRodSolution(
        H=float(-z[-1]),
        W=float(x[-1]),
        theta=theta,
        x=x,
        z=z,
        iterations=iterations,
        gradient_norm=gnorm * torque_unit,
        converged=True,
        gradient_tolerance=tol_abs * torque_unit,
        gamma=gamma,
    )


def solve_planar_cantilever_sweep(
    lengths: Sequence[float] | ArrayLike,
    bending_rigidity: float,
    mass_per_length: float,
    n_elements: int,
    **kwargs,
) -> list[PlanarRodSolution]:
    """Solve a series of free lengths, each warm-started from the previous one's shape.

    Lengths are processed in increasing order; the dimensionless shape ``theta(s / L)`` of the
    previous solve (same n) is the starting guess of the next one. Results come back in the
    order of ``lengths``.

    Parameters
    ----------
    lengths : sequence of float
        Free lengths. [m]
    bending_rigidity, mass_per_length, n_elements
        As for :func:`solve_planar_cantilever`.
    **kwargs
        Other keyword arguments of :func:`solve_planar_cantilever` except ``initial_theta``.

    Returns
    -------
    list of PlanarRodSolution
    """
    if "initial_theta" in kwargs:
        raise TypeError("solve_planar_cantilever_sweep chooses initial_theta itself")
    lengths = np.asarray(lengths, dtype=float).ravel()
    results: list[PlanarRodSolution | None] = [None] * lengths.size
    previous: NDArray[np.float64] | None = None
    for index in np.argsort(lengths, kind="stable"):
        sol = solve_planar_cantilever(
            float(lengths[index]),
            bending_rigidity,
            mass_per_length,
            n_elements,
            initial_theta=previous,
            **kwargs,
        )
        results[index] = sol
        previous = sol.theta
    return [r for r in results if r is not None]


# --- physval solver registration -----------------------------------------------------------------
from physval_data.protocols.cantilever import reduce as _cantilever  # noqa: E402
from physval_data.registry import Solver, SolverInfo, Variant  # noqa: E402
from solvers._sweep import run_by_sample  # noqa: E402


class KirchhoffRodSolver(Solver):
    """``kirchhoff-rod``: discrete inextensible Kirchhoff rod in reduced coordinates (planar).

    Piecewise-constant curvature elements on a mesh graded toward the clamp, static Newton on
    the energy with exact gradient and tridiagonal Hessian (:func:`solve_planar_cantilever`).
    """

    name = "kirchhoff-rod"
    protocols = ("cantilever",)
    variants = {
        "n_elements": Variant(50, values=(5, 10, 20, 100, 200),
                              description="number of constant-curvature elements"),
    }
    info = SolverInfo(parameters="dimensional", time="static", adaptive=False,
                      reference="reduced-coordinate Kirchhoff rod (Super-Clothoid-like statics)",
                      seed_codes=(("Super-Clothoid", {}),))
    resolution = "n_elements"
    order = 2.0
    convergence_resolutions = (5, 10, 20, 40, 80)

    def run(self, protocol: str, inputs, **variant):
        variant = self.resolve_variant(variant)

        def solve_sample(rows):
            first = rows.iloc[0]
            solutions = solve_planar_cantilever_sweep(
                rows["length"].to_numpy(), float(first["bending_rigidity"]),
                float(first["mass_per_length"]), int(variant["n_elements"]),
                natural_curvature=float(first["natural_curvature"]),
                gravity=float(first["gravity"]))
            return [(s.H, s.W) for s in solutions]

        H, W, ok, messages = run_by_sample(inputs, solve_sample)
        return _cantilever.simulated_dataset(inputs, H, W, ok, self.name, variant, messages)
