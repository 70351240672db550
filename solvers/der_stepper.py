"""Time stepping of the discrete elastic rod: implicit Euler steps on the elastic energy with
frames transported in time, the line-searched retraction of a step, and the static Newton
polish that ends a relaxation (used by :func:`solvers.discrete_elastic_rod.simulate_cantilever`).

Every Newton iteration computes a fresh Hessian. A modified Newton (one factorised step matrix
kept over the iterations and time steps of a run, refreshed when a step is not at most ρ times
the previous one or fails the full-step Armijo test; issue 19) was measured at n = 50, Δt = T/4
on four points of the bundled campaign: ρ = 0.1 … 0.5 took 1.6–2.5 times fewer Hessians but
1.4–2.8 times as many iterations and no less CPU (with the compiled kernels an iteration's
residual, line search and solve cost about as much as its Hessian), so it is not used.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dpbsv

from physval_data.errors import ConvergenceError
from solvers import _der_kernels
from solvers.der_energy import (
    FrameState,
    angle_index,
    elastic_energy,
    elastic_gradient,
    elastic_hessian,
    frames_of,
    parallel_transport,
    position_index,
)

FREE_START = 7
"""Index of the first free DOF: ``x₀``, ``θ₀``, ``x₁`` (entries 0..6) are clamped."""

STATIC_NEWTON_ITERATIONS = 8
"""Most static Newton iterations from a state at rest before the dynamics go on. [-]"""


def _space_parallel_frames(x: np.ndarray) -> FrameState:
    """Reference frames transported along the curve from ``u₀ = +z`` on the clamped edge."""
    e = x[1:] - x[:-1]
    t = e / np.linalg.norm(e, axis=1)[:, None]
    u = np.zeros_like(t)
    u[0] = (0.0, 0.0, 1.0)
    for j in range(1, len(t)):
        u[j] = parallel_transport(u[j - 1 : j], t[j - 1 : j], t[j : j + 1])[0]
    u -= t * np.einsum("ij,ij->i", u, t)[:, None]
    u /= np.linalg.norm(u, axis=1)[:, None]
    return FrameState(t, u, np.zeros(len(t) - 1))


def _solve_spd(ab: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """Banded Cholesky solve (LAPACK ``dpbsv``, as :func:`scipy.linalg.solveh_banded` with
    ``lower=True`` but without its checks); ``None`` if ``ab`` is not positive definite."""
    _, x, info = dpbsv(ab, rhs, lower=1)
    if info > 0:
        return None
    if info < 0:  # pragma: no cover - a malformed call, not a property of the matrix
        raise ValueError(f"dpbsv: illegal argument {-info}")
    return x


def _retract(q: np.ndarray, step: np.ndarray, alpha: float) -> np.ndarray:
    """``q + α step`` with the edges' second-order stretch removed (curvilinear update).

    Each edge becomes ``(e + α δe) |e + α δe|⁻¹ (|e| + α t·δe)``: the same first-order change as
    the linear update, but a rotation no longer lengthens the edge by ``|e| φ²/2``. With a stiff
    EA this lets Newton take large rotation steps; near the solution the change is of second order,
    so the quadratic convergence is kept. Positions are rebuilt from the clamped vertex ``x₁``.
    """
    if _der_kernels.enabled():
        return _der_kernels.retract(q, step, float(alpha))
    n = (q.size + 1) // 4
    ix = position_index(n)
    x, dx = q[ix], alpha * step[ix]
    e = x[1:] - x[:-1]
    de = dx[1:] - dx[:-1]
    length = np.linalg.norm(e, axis=1)
    moved = e + de
    new_len = length + np.einsum("ij,ij->i", e, de) / length
    e_new = moved * (new_len / np.linalg.norm(moved, axis=1))[:, None]
    out = q + alpha * step
    x_new = np.empty_like(x)
    x_new[:2] = x[:2]
    x_new[2:] = x[1] + np.cumsum(e_new[1:], axis=0)
    out[ix] = x_new
    return out


class _StepFailed(Exception):
    """Newton iteration of one time step failed (internal; the step is then split)."""


class _Stepper:
    """Backward-Euler step of the damped rod (internal)."""

    def __init__(self, rod, mass, force, damping, length, newton_tol, fd_steps):
        self.rod = rod
        self.mass = mass
        self.force = force
        self.damping = damping
        self.length = length
        self.newton_tol = newton_tol
        self.fd_steps = fd_steps
        n = (mass.size + 1) // 4
        self.is_angle = np.zeros(mass.size, dtype=bool)
        self.is_angle[angle_index(n)] = True
        self._coordinates = np.flatnonzero(~self.is_angle)
        self._angles = np.flatnonzero(self.is_angle)
        self.iterations = 0
        self.hessians = 0

    def static_residual(self, q, frames):
        return elastic_gradient(q, self.rod, frames) - self.force

    def stiffness(self, q, frames):
        self.hessians += 1
        return elastic_hessian(q, self.rod, frames, FREE_START, self.fd_steps)

    def advance(self, q0, v0, frames, dt, depth=0):
        """One step of ``dt``; a step whose Newton iteration fails is split in two halves."""
        try:
            return self.step(q0, v0, frames, dt)
        except _StepFailed:
            if depth >= 8:
                raise ConvergenceError(
                    "discrete-elastic-rod: Newton failed even after 8 step halvings"
                ) from None
        q1 = self.advance(q0, v0, frames, 0.5 * dt, depth + 1)
        v1 = (q1 - q0) / (0.5 * dt)
        f1 = frames_of(q1, frames)
        q2 = self.advance(q1, v1, f1, 0.5 * dt, depth + 1)
        return q2

    def step(self, q0, v0, frames, dt):
        c, m = self.damping, self.mass
        a = m * (1.0 / dt**2 + c / dt)
        fs = slice(FREE_START, None)

        def merit(q):
            dq = q - q0
            inertial = np.sum(m * ((dq - dt * v0) ** 2 / (2 * dt**2) + c * dq**2 / (2 * dt)))
            return inertial + elastic_energy(q, self.rod, frames) - self.force @ q

        def residual(q):
            dq = q - q0
            r = m * ((dq - dt * v0) / dt**2 + c * dq / dt) + self.static_residual(q, frames)
            return r[fs]

        predictor = dt * v0
        predictor[:FREE_START] = 0.0
        q = _retract(q0, predictor, 1.0)
        for _ in range(25):
            self.iterations += 1
            r = residual(q)
            ab = self.stiffness(q, frames)
            ab[0] += a[fs]
            d = _solve_spd(ab, -r)
            shift = 1e-8 * np.max(np.abs(ab[0]))
            while d is None or r @ d >= 0.0:
                ab[0] += shift
                shift *= 10.0
                d = _solve_spd(ab, -r)
            step = np.zeros_like(q)
            step[fs] = d
            small = self._size(step)
            if small < 1e-6:
                q = _retract(q, step, 1.0)
            else:
                phi0 = merit(q)
                slope = r @ d
                alpha = 1.0
                slack = 1e-12 * (abs(phi0) + abs(self.force @ q))
                while alpha > 1e-10:
                    trial = _retract(q, step, alpha)
                    if merit(trial) <= phi0 + 1e-4 * alpha * slope + slack:
                        break
                    alpha *= 0.5
                else:
                    raise _StepFailed
                q = trial
                small = alpha * small
            if small < self.newton_tol:
                return q
        raise _StepFailed

    def _size(self, step):
        """max(|δx|/L, |δθ|) of a DOF increment."""
        sx = np.abs(step[self._coordinates]).max() / self.length
        st = np.abs(step[self._angles]).max(initial=0.0)
        return max(sx, st)


def _static_newton(stepper, q, frames, tol):
    """Static Newton iteration from a state at rest (criterion 2 of the module docstring).

    The reference frames are transported to every iterate, as after a time step. Returns
    ``None`` if K is not positive definite at an iterate (not a stable equilibrium);
    ``(None, None, None, k)`` if :data:`STATIC_NEWTON_ITERATIONS` corrections did not reach
    ``tol``; else ``(q, frames, r, k)``: the iterate whose correction is below ``tol``, its
    frames, its static residual ``∇E − F`` and the number ``k`` of corrections applied.
    """
    for k in range(STATIC_NEWTON_ITERATIONS + 1):
        if k:
            frames = frames_of(q, frames)
        r = stepper.static_residual(q, frames)
        correction = _solve_spd(stepper.stiffness(q, frames), r[FREE_START:])
        if correction is None:
            return None
        full = np.zeros_like(q)
        full[FREE_START:] = correction
        if stepper._size(full) < tol:
            return q, frames, r, k
        q = _retract(q, -full, 1.0)
    return None, None, None, STATIC_NEWTON_ITERATIONS
