"""Discrete inextensible Kirchhoff rod in 3D, reduced coordinates: statics and stability.

The 3D member of the family of :mod:`solvers.kirchhoff_rod` (same mesh, same shifted-Newton +
Armijo machinery, same convergence criterion), following the route sketched in that module's
docstring: the unknowns are **nodal orientations**, so that every element's strains depend only
on its two end frames and the Hessian is banded.

The energy (model, exact derivatives) is :class:`~physval_data.reference.rod3d_energy.Rod3DEnergy`
(:mod:`physval_data.reference.rod3d_energy`); this module solves for equilibria and their
stability.

Stability: the equilibrium is stable when the smallest eigenvalue of the Hessian is positive.
:func:`solve_restricted` finds an equilibrium within a symmetry subspace (e.g. the planar
branch, rotations about one world axis only) *without* requiring it to be a minimum of the full
energy, so that an unstable planar branch is computed and reported as unstable rather than
left by accident; :func:`lowest_eigenvalues` gives its spectrum in the full space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from physval_data.errors import ConvergenceError
from physval_data.reference import _rod3d_kernels
from physval_data.reference.newton import NewtonFailure as _NewtonFailure
from physval_data.reference.newton import armijo_energy as _armijo_energy
from physval_data.reference.newton import cholesky_or_none as _cholesky_or_none
from physval_data.reference.newton import mesh_nodes
from physval_data.reference.newton import solve_shifted as _solve_shifted
from physval_data.reference.rod3d_energy import Rod3DEnergy, expm_so3, unloaded_frames

__all__ = [
    "Rod3DSolution",
    "build_problem",
    "centreline_3d",
    "lowest_eigenvalues",
    "lateral_clamp_frame",
    "hanging_clamp_frame",
    "solve_equilibrium",
    "solve_restricted",
    "solve_rod_3d",
]


def _rotate(frames: NDArray[np.float64], free: NDArray[np.bool_],
            x: NDArray[np.float64]) -> NDArray[np.float64]:
    if _rod3d_kernels.enabled():
        return _rod3d_kernels.rotate(np.ascontiguousarray(frames, dtype=float), free,
                                     np.ascontiguousarray(x, dtype=float))
    theta = np.zeros(free.size)
    theta[free] = x
    rot = expm_so3(theta.reshape(-1, 3))
    out = frames.copy()
    out[1:] = rot @ frames[1:]
    return out


def _banded(hess: NDArray[np.float64]) -> NDArray[np.float64]:
    """Dense symmetric matrix -> LAPACK upper banded form with its actual bandwidth."""
    if _rod3d_kernels.enabled():
        return _rod3d_kernels.upper_banded(np.ascontiguousarray(hess, dtype=float))
    rows, cols = np.nonzero(np.triu(hess))
    bw = int(np.max(cols - rows)) if rows.size else 0
    ab = np.zeros((bw + 1, hess.shape[0]))
    for k in range(bw + 1):
        ab[bw - k, k:] = np.diagonal(hess, k)
    return ab


def _newton(problem: Rod3DEnergy, frames: NDArray[np.float64], free: NDArray[np.bool_],
            require_minimum: bool, tol: float, max_iter: int,
            max_step: float = 0.5) -> tuple[NDArray[np.float64], int, float]:
    """Shifted Newton + Armijo on the frames, restricted to the ``free`` rotation components.

    Stops at a point meeting the gradient tolerance; with ``require_minimum`` it must also have a
    positive definite (restricted) Hessian, otherwise the iterate is pushed downhill along the
    lowest eigenvector and Newton resumes (as in the planar rod).
    """
    tol_abs = problem.gradient_tolerance(tol)
    shift = max(1.0, abs(problem.gamma) + abs(problem.end_load)) * 1e-2 / problem.n
    gnorm = float("nan")
    e_frames = None  # energy of the current frames, once a line search has found it
    for it in range(max_iter + 1):
        g_all, h_all = problem.gradient_hessian(frames)
        g = g_all[free]
        gnorm = float(np.sum(np.abs(g)))
        if not np.isfinite(gnorm):
            raise _NewtonFailure("non-finite gradient")
        ab = _banded(h_all[np.ix_(free, free)])
        energy = lambda x, fr=frames: problem.energy(_rotate(fr, free, x))  # noqa: E731
        x0 = np.zeros(int(free.sum()))
        if gnorm <= tol_abs:
            if not require_minimum or _cholesky_or_none(ab, 0.0) is not None:
                return frames, it, gnorm
            if it == max_iter:
                break
            _, vec = scipy.linalg.eigh(h_all[np.ix_(free, free)], subset_by_index=[0, 0])
            mode = vec[:, 0] * max_step / float(np.max(np.abs(vec[:, 0])))
            if np.dot(g, mode) > 0.0:
                mode = -mode
            slack = problem.energy_noise(frames)
            x, e_frames = _armijo_energy(energy, x0, mode, lambda t, s=slack: 10.0 * s * t,
                                         e_frames)
            frames = _rotate(frames, free, x)
            continue
        if it == max_iter:
            break
        p = _solve_shifted(ab, g, shift)
        biggest = float(np.max(np.abs(p)))
        if biggest > max_step:
            p *= max_step / biggest
        slope = float(np.dot(g, p))
        slack = problem.energy_noise(frames)
        step, e_frames = _armijo_energy(energy, x0, p,
                                        lambda t, a=slope, b=slack: -1e-4 * t * a - b, e_frames)
        frames = _rotate(frames, free, step)
    raise _NewtonFailure(f"not converged in {max_iter} Newton steps: |grad|_1 = {gnorm:.3e}")


def _solve_with_continuation(problem: Rod3DEnergy, start: NDArray[np.float64] | None,
                             free: NDArray[np.bool_], require_minimum: bool, tol: float,
                             max_iter: int, max_stages: int) -> tuple[NDArray[np.float64], int,
                                                                      float]:
    """Newton at full load, falling back on adaptive load continuation from zero load."""
    if start is not None:
        try:
            return _newton(problem, start, free, require_minimum, tol, max_iter)
        except _NewtonFailure as failure:
            reason = str(failure)
    else:
        reason = "no start given"
    frames = unloaded_frames(problem)
    lam, dlam, total = 0.0, 0.25 if start is not None else 1.0, 0
    for _ in range(max_stages):
        lam_try = min(1.0, lam + dlam)
        try:
            new, its, gnorm = _newton(problem.with_load(lam_try), frames, free,
                                      require_minimum, tol, max_iter)
        except _NewtonFailure as failure:
            reason = str(failure)
            dlam *= 0.25
            if dlam < 1e-6:
                break
            continue
        total += its
        frames, lam = new, lam_try
        if lam >= 1.0:
            return frames, total, gnorm
        dlam *= 2.0
    raise ConvergenceError(
        f"kirchhoff-rod-3d: no equilibrium at Gamma = {problem.gamma:.6g}, end load "
        f"{problem.end_load:.6g} (n = {problem.n}; continuation stopped at {lam:.3g} of the "
        f"load: {reason})")


def solve_equilibrium(problem: Rod3DEnergy, start: NDArray[np.float64] | None = None, *,
                      tol: float = 1e-10, max_iter: int = 60,
                      max_stages: int = 200) -> tuple[NDArray[np.float64], int, float]:
    """A stable equilibrium (local minimum of the full energy).

    Returns the frames (n+1, 3, 3), the Newton steps and the l1 gradient norm (over B_ref/L).
    Raises ConvergenceError when Newton and load continuation both fail.
    """
    free = np.ones(3 * problem.n, dtype=bool)
    return _solve_with_continuation(problem, start, free, True, tol, max_iter, max_stages)


def solve_restricted(problem: Rod3DEnergy, axis: int, start: NDArray[np.float64] | None = None,
                     *, tol: float = 1e-10, max_iter: int = 60,
                     max_stages: int = 200) -> tuple[NDArray[np.float64], int, float]:
    """An equilibrium with rotations about the world axis ``axis`` only (a planar branch).

    The problem must be symmetric under reflection through the plane normal to ``axis`` (clamp
    tangent and gravity in that plane, natural strains planar), so that the gradient of the
    full energy vanishes there. The equilibrium is a minimum within the plane, but not
    necessarily in 3D: check :func:`lowest_eigenvalues`.
    """
    free = np.zeros(3 * problem.n, dtype=bool)
    free[axis::3] = True
    frames, its, gnorm = _solve_with_continuation(problem, start, free, True, tol, max_iter,
                                                  max_stages)
    g, _ = problem.gradient_hessian(frames)
    full = float(np.sum(np.abs(g)))
    if full > 10.0 * problem.gradient_tolerance(tol) + 1e3 * gnorm:
        raise ConvergenceError(
            f"kirchhoff-rod-3d: the problem is not symmetric about axis {axis}: out-of-plane "
            f"residual {full:.3e} at the planar equilibrium")
    return frames, its, gnorm


def lowest_eigenvalues(problem: Rod3DEnergy, frames: NDArray[np.float64], count: int = 1,
                       axis: int | None = None) -> NDArray[np.float64]:
    """Smallest eigenvalues of the Hessian at an equilibrium (over B_ref / L).

    With ``axis`` given, only the block of rotations about the two other world axes is used:
    at a planar equilibrium symmetric about that plane it decouples from the in-plane block and
    holds every out-of-plane mode.
    """
    _, hess = problem.gradient_hessian(frames)
    if axis is not None:
        keep = np.ones(3 * problem.n, dtype=bool)
        keep[axis::3] = False
        hess = hess[np.ix_(keep, keep)]
    count = min(count, hess.shape[0])
    return scipy.linalg.eig_banded(_banded(hess), lower=False, eigvals_only=True, select="i",
                                   select_range=(0, count - 1))


def hanging_clamp_frame() -> NDArray[np.float64]:
    """Clamp frame of the bend-twist test: tangent down, natural curvature in the x-z plane.

    d3 = -e_z, d1 = e_y (bending about d1 curls the rod in the x-z plane), d2 = e_x.
    """
    return np.column_stack([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def lateral_clamp_frame(tilt: float = 0.0) -> NDArray[np.float64]:
    """Clamp frame of the lateral-buckling test, the width tilted by ``tilt`` from the vertical.

    d3 = e_x (clamp direction), d2 = (0, -sin a, cos a) the width direction (vertical at
    a = 0), d1 = (0, cos a, sin a) the thickness normal (vertical at a = pi/2: the cantilever).
    Bending about d2 (stiffness index 1) is the weak, plate bending D w.
    """
    c, s = np.cos(tilt), np.sin(tilt)
    return np.column_stack([[0.0, c, s], [0.0, -s, c], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class Rod3DSolution:
    """Static equilibrium of a clamped 3D rod.

    Attributes
    ----------
    positions : ndarray, shape (n+1, 3)
        Node positions, clamp at the origin, z up. [m]
    frames : ndarray, shape (n+1, 3, 3)
        Material frames (columns d1, d2, d3) at the nodes. [-]
    lowest_eigenvalues : ndarray
        Smallest eigenvalues of the constrained Hessian at the solution. [N m]
    stable : bool
        Whether the smallest eigenvalue is positive.
    iterations : int
        Newton steps (summed over continuation stages).
    gradient_norm : float
        l1 norm of the out-of-balance nodal torques. [N m]
    gamma : float
        w g L^3 / B_ref. [-]
    """

    positions: NDArray[np.float64]
    frames: NDArray[np.float64]
    lowest_eigenvalues: NDArray[np.float64]
    stable: bool
    iterations: int
    gradient_norm: float
    gamma: float

    @property
    def end(self) -> NDArray[np.float64]:
        """Free-end position. [m]"""
        return self.positions[-1]


def centreline_3d(frames: NDArray[np.float64], s_nodes: NDArray[np.float64]) -> NDArray[np.float64]:
    """Node positions from the nodal tangents (trapezoid rule, as in the energy), (n+1, 3)."""
    t = frames[:, :, 2]
    h = np.diff(s_nodes)
    steps = 0.5 * h[:, None] * (t[1:] + t[:-1])
    return np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])


def build_problem(length: float, rigidities: ArrayLike, mass_per_length: float,
                  n_elements: int, *, natural_strains: ArrayLike = (0.0, 0.0, 0.0),
                  clamp: ArrayLike | None = None, gravity: float = 9.80665,
                  end_load: float = 0.0, warping_rigidity: float = 0.0,
                  mesh_grading: float = 1.0) -> Rod3DEnergy:
    """The dimensionless problem of a dimensional rod (see :func:`solve_rod_3d`)."""
    if not length > 0.0:
        raise ValueError(f"length must be positive, got {length}")
    rig = np.asarray(rigidities, dtype=float)
    if rig.shape != (3,) or not np.all(rig > 0.0):
        raise ValueError(f"rigidities must be three positive numbers, got {rig}")
    if int(n_elements) != n_elements or n_elements < 1:
        raise ValueError(f"n_elements must be a positive integer, got {n_elements}")
    n = int(n_elements)
    b_ref = float(rig[1]) if rig[1] < rig[0] else float(rig[0])
    nat = np.asarray(natural_strains, dtype=float)
    nat = np.broadcast_to(nat, (n, 3)) * length
    frame = hanging_clamp_frame() if clamp is None else np.asarray(clamp, dtype=float)
    if not np.allclose(frame.T @ frame, np.eye(3), atol=1e-10) or np.linalg.det(frame) < 0:
        raise ValueError("clamp must be a rotation matrix (orthonormal, det +1)")
    return Rod3DEnergy(
        h=np.diff(mesh_nodes(n, mesh_grading)),
        gamma=mass_per_length * gravity * length**3 / b_ref,
        stiffness=rig / b_ref, natural=np.array(nat), clamp=frame,
        end_load=end_load * length**2 / b_ref,
        warping=warping_rigidity / (b_ref * length**2))


def solve_rod_3d(length: float, rigidities: ArrayLike, mass_per_length: float,
                 n_elements: int, *, natural_strains: ArrayLike = (0.0, 0.0, 0.0),
                 clamp: ArrayLike | None = None, gravity: float = 9.80665,
                 end_load: float = 0.0, warping_rigidity: float = 0.0,
                 initial_frames: ArrayLike | None = None, mesh_grading: float = 1.0,
                 tol: float = 1e-10, max_iter: int = 60, n_eigenvalues: int = 3
                 ) -> Rod3DSolution:
    """Stable static equilibrium of a clamped inextensible 3D rod under gravity.

    Parameters
    ----------
    length : float
        Free length L. [m]
    rigidities : array_like, shape (3,)
        Bending rigidities about d1 and d2 and torsional rigidity C. [N m^2]
    mass_per_length : float
        Mass per unit length. [kg/m]
    n_elements : int
        Number of elements.
    natural_strains : array_like, shape (3,) or (n, 3)
        Natural curvatures about d1, d2 and natural twist, material frame. [1/m]
    clamp : array_like, shape (3, 3), optional
        Clamp frame, columns d1, d2, d3 in world coordinates (z up, gravity along -z).
        Default :func:`hanging_clamp_frame`. [-]
    gravity : float
        Acceleration of gravity. [m/s^2]
    end_load : float
        Dead load on the free end, along -z. [N]
    warping_rigidity : float
        Restrained-warping rigidity (finite-width correction; 0 for a rod). [N m^4]
    initial_frames : array_like, shape (n+1, 3, 3), optional
        Starting frames (entry 0 ignored). Default: the unloaded shape, then continuation.
    mesh_grading : float
        Node map exponent (1 uniform, > 1 refined at the clamp).
    tol : float
        Relative tolerance on the out-of-balance nodal torques. [-]
    max_iter : int
        Newton steps per continuation stage.
    n_eigenvalues : int
        Number of lowest Hessian eigenvalues reported.

    Returns
    -------
    Rod3DSolution

    Raises
    ------
    ConvergenceError
        When no equilibrium is found.
    """
    problem = build_problem(length, rigidities, mass_per_length, n_elements,
                            natural_strains=natural_strains, clamp=clamp, gravity=gravity,
                            end_load=end_load, warping_rigidity=warping_rigidity,
                            mesh_grading=mesh_grading)
    start = None
    if initial_frames is not None:
        start = np.array(initial_frames, dtype=float)
        if start.shape != (problem.n + 1, 3, 3):
            raise ValueError(f"initial_frames must have shape ({problem.n + 1}, 3, 3)")
        start[0] = problem.clamp
    frames, its, gnorm = solve_equilibrium(problem, start, tol=tol, max_iter=max_iter)
    b_ref = float(np.min(np.asarray(rigidities, dtype=float)[:2]))
    eig = lowest_eigenvalues(problem, frames, n_eigenvalues)
    return Rod3DSolution(
        positions=length * centreline_3d(frames, problem.s_nodes), frames=frames,
        lowest_eigenvalues=eig * b_ref / length, stable=bool(eig[0] > 0.0), iterations=its,
        gradient_norm=gnorm * b_ref / length, gamma=problem.gamma)
