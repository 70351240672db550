"""The stick-slip reference's machinery: the collocated rod and the steps along its branches.

:class:`CollocatedRod` is the Chebyshev collocation of the elastica with a tip force (one
contact state: stuck, the tip pinned; sliding, ``Q = s μ P``); :func:`branch_step` is one
predictor–corrector continuation step of the current branch and :func:`snap` the landing of
a branch that ends in a fold. :func:`physval_data.protocols.stick_slip.reference.stick_slip_path`
follows the loading path with them; the method is described in
:mod:`physval_data.protocols.stick_slip.reference` (section "Method").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physval_data.errors import ConvergenceError
from physval_data.protocols.stick_slip import _collocation_kernels as kernels
from physval_data.reference.elastica_collocation import chebyshev
from physval_data.reference.newton import capped_newton_step

__all__ = [
    "BUCKLING_ROOT",
    "FIRST_SUBSTEP",
    "MAX_CORRECTION",
    "MIN_SUBSTEP",
    "STUCK_MAP",
    "CollocatedRod",
    "branch_step",
    "slide_map",
    "snap",
]

BUCKLING_ROOT = 4.493409457909064
"""First positive root of tan k = k: the clamped–pinned Euler load is k² B / L²."""

_NEWTON_TOL = 1e-11
_MAX_ITER = 40
_EPS = float(np.finfo(float).eps)
_MAX_STEP = 0.4  # [rad] largest nodal change of θ per Newton step
FIRST_SUBSTEP = 1e-6  # [L] first continuation step from first contact (then adapted)
MIN_SUBSTEP = 1e-11  # [L] a branch that cannot be followed by smaller steps ends (a fold)
MAX_CORRECTION = 0.02  # [rad, relative force] largest corrector move off the predictor
_SINGULAR_CONDITION = 1e12  # condition number above which a tangent is not defined

@dataclass
class CollocatedRod:
    """Collocation of the elastica on [0, 1] for fixed Γ and θ_c."""

    gamma: float
    clamp_angle: float
    degree: int

    def __post_init__(self) -> None:
        x, d1, d2, w = chebyshev(self.degree)
        self.s = 0.5 * (x + 1.0)
        self.d1 = 2.0 * np.asarray(d1)
        self.d2 = 4.0 * np.asarray(d2)
        self.w = 0.5 * np.asarray(w)
        self.d2_norm = float(np.max(np.sum(np.abs(self.d2), axis=1)))
        # constants of :meth:`system` (called ~10⁵ times per diagnosis: numpy-call bound)
        self._load = self.gamma * (1.0 - self.s)
        self._diagonal = np.diag_indices(self.degree + 1)
        self._d1_last = np.ascontiguousarray(self.d1[-1])
        self._kernel_constants = (np.ascontiguousarray(self.d2), self._d1_last, self.w,
                                  self._load, float(self.clamp_angle), float(self.gamma),
                                  self.d2_norm, _NEWTON_TOL)

    def tip(self, theta: np.ndarray) -> np.ndarray:
        """Tip position relative to the clamp, (X, Z) over L."""
        return np.array([self.w @ np.cos(theta), -(self.w @ np.sin(theta))])

    def clearance(self, theta: np.ndarray, clamp_height: float) -> float:
        """Lowest height above the floor of the strip's nodes but the tip, over L."""
        if kernels.enabled():
            return float(kernels.clearance(theta, self.s, float(clamp_height)))
        z = clamp_height - np.cumsum(np.concatenate(([0.0], np.diff(self.s)
                                                     * 0.5 * (np.sin(theta[1:])
                                                              + np.sin(theta[:-1])))))
        return float(np.min(z[:-1]))

    def energy(self, theta: np.ndarray) -> float:
        """Elastic plus gravity energy over B / L (no work of the tip force)."""
        dtheta = self.d1 @ theta
        return float(self.w @ (0.5 * dtheta**2 - self.gamma * (1.0 - self.s) * np.sin(theta)))

    def system(self, theta: np.ndarray, u: np.ndarray, force_map: np.ndarray,
               constrained: tuple[int, ...], target: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, float]:
        """Residual, Jacobian and convergence tolerance of the collocation system of one state.

        ``f = force_map @ u`` is the floor force over B / L²; ``constrained`` lists the tip
        coordinates (0 = X, 1 = Z) imposed to ``target`` (same length). Unknowns: the nodal θ,
        then ``u``; rows: the collocated equation (clamp and free-end conditions in the first
        and last), then one per imposed tip coordinate.
        """
        n = self.degree + 1
        m = len(u)
        f = force_map @ u
        f0, f1 = float(f[0]), float(f[1])
        sin, cos = np.sin(theta), np.cos(theta)
        load = self._load
        k = len(constrained)
        full = np.empty(n + k)
        res = full[:n]
        res[:] = self.d2 @ theta - f0 * sin - f1 * cos + load * cos
        jac = np.zeros((n + k, n + m))
        block = jac[:n, :n]
        block[:] = self.d2
        block[self._diagonal] += -f0 * cos + f1 * sin - load * sin
        if m:
            jac[:n, n:] = -(sin[:, None] * force_map[0][None, :]
                            + cos[:, None] * force_map[1][None, :])
        res[0] = theta[0] - self.clamp_angle
        jac[0, :] = 0.0
        jac[0, 0] = 1.0
        res[-1] = self.d1[-1] @ theta
        jac[n - 1, :] = 0.0
        jac[n - 1, :n] = self.d1[-1]
        tip = (self.w @ cos, -(self.w @ sin))  # :meth:`tip`
        for row, (c, t) in enumerate(zip(constrained, target, strict=True)):
            full[n + row] = tip[c] - t
            jac[n + row, :n] = -self.w * sin if c == 0 else -self.w * cos
        scale = 1.0 + (max(abs(f0), abs(f1)) if m else 0.0) + abs(self.gamma)
        floor = 64.0 * _EPS * self.d2_norm * (1.0 + float(np.max(np.abs(theta))))
        return full, jac, _NEWTON_TOL * scale + floor

    def solve(self, theta: np.ndarray, u: np.ndarray, force_map: np.ndarray,
              constrained: tuple[int, ...], target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Newton on the collocation system of one contact state (see :meth:`system`)."""
        n = self.degree + 1
        if kernels.enabled():
            return self._solve_compiled(theta, u, force_map, constrained, target)
        theta = theta.copy()
        u = np.array(u, dtype=float)
        for _ in range(_MAX_ITER):
            full, jac, tol = self.system(theta, u, force_map, constrained, target)
            if float(np.max(np.abs(full))) < tol:
                return theta, u
            step = capped_newton_step(jac, full, n, _MAX_STEP, "stuck elastica")
            theta += step[:n]
            u += step[n:]
        raise ConvergenceError(
            f"stuck elastica: Newton did not converge in {_MAX_ITER} iterations "
            f"(Gamma = {self.gamma:.4g}, degree {self.degree})")

    def _solve_compiled(self, theta: np.ndarray, u: np.ndarray, force_map: np.ndarray,
                        constrained: tuple[int, ...], target: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`solve` through the compiled Newton iteration (same errors)."""
        try:
            theta, u, status = kernels.newton(
                np.asarray(theta, dtype=float), np.asarray(u, dtype=float),
                np.ascontiguousarray(force_map, dtype=float), np.asarray(constrained, np.int64),
                np.asarray(target, dtype=float), *self._kernel_constants, _MAX_ITER, _MAX_STEP)
        except np.linalg.LinAlgError as exc:
            raise ConvergenceError(f"stuck elastica: singular Newton system ({exc})") from exc
        if status == kernels.NON_FINITE:
            raise ConvergenceError("stuck elastica: non-finite Newton step")
        if status == kernels.NOT_CONVERGED:
            raise ConvergenceError(
                f"stuck elastica: Newton did not converge in {_MAX_ITER} iterations "
                f"(Gamma = {self.gamma:.4g}, degree {self.degree})")
        return theta, u

    def tangent(self, theta: np.ndarray, u: np.ndarray, force_map: np.ndarray,
                constrained: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray] | None:
        """Rate of change (dθ/dΔy, du/dΔy) of an equilibrium along its branch, over L.

        The imposed tip height is ``Z₀ + Δy``, so the tangent solves ``J t = e_Z``. ``None``
        when the Jacobian is numerically singular (a bifurcation, such as the straight
        weightless rod at first contact, or a fold of the branch in Δy).
        """
        n = self.degree + 1
        if kernels.enabled():
            try:
                rate, defined = kernels.tangent(
                    np.asarray(theta, dtype=float), np.asarray(u, dtype=float),
                    np.ascontiguousarray(force_map, dtype=float),
                    np.asarray(constrained, np.int64), *self._kernel_constants,
                    _SINGULAR_CONDITION)
            except np.linalg.LinAlgError:
                return None
            return (rate[:n], rate[n:]) if defined else None
        target = self.tip(theta)[list(constrained)]
        _, jac, _ = self.system(theta, u, force_map, constrained, target)
        rhs = np.zeros(jac.shape[0])
        rhs[n + constrained.index(1)] = 1.0
        try:
            if np.linalg.cond(jac) > _SINGULAR_CONDITION:
                return None
            rate = np.linalg.solve(jac, rhs)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(rate)):
            return None
        return rate[:n], rate[n:]

    def free(self) -> np.ndarray:
        """The cantilever hanging from the clamp (no floor force), nodal θ."""
        theta = np.full(self.degree + 1, self.clamp_angle)
        lam = 0.0
        full = self.gamma
        for lam in (0.25, 0.5, 0.75, 1.0):  # load continuation in Γ (robust for large Γ)
            rod = CollocatedRod(full * lam, self.clamp_angle, self.degree)
            theta, _ = rod.solve(theta, np.zeros(0), np.zeros((2, 0)), (), np.zeros(0))
        return theta


STUCK_MAP = np.eye(2)


def slide_map(sign: float, mu: float) -> np.ndarray:
    return np.array([[-sign * mu], [1.0]])

def _buckled_starts(rod: CollocatedRod, theta_free: np.ndarray, dy: float) -> list[np.ndarray]:
    """Starting shapes for the first stuck solve: cantilever ± clamped–pinned mode."""
    k = BUCKLING_ROOT
    mode = 1.0 - np.cos(k * rod.s) - np.tan(k) * np.sin(k * rod.s)
    shortening = dy * np.sin(rod.clamp_angle)
    amplitude = np.sqrt(2.0 * max(shortening, 1e-12) / float(rod.w @ mode**2))
    return [theta_free + sign * amplitude * mode for sign in (1.0, -1.0)]


def _first_stuck(rod: CollocatedRod, theta_free: np.ndarray, anchor: np.ndarray, dy: float):
    """Stuck equilibrium at a small Δy from first contact (lower-energy branch)."""
    target = np.array([anchor[0], anchor[1] + dy])
    angle = rod.clamp_angle
    u0 = BUCKLING_ROOT**2 * np.array([-np.cos(angle), np.sin(angle)])
    best = None
    for start in [theta_free] + _buckled_starts(rod, theta_free, dy):
        for u_start in (np.zeros(2), u0):
            try:
                theta, u = rod.solve(start, u_start, STUCK_MAP, (0, 1), target)
            except ConvergenceError:
                continue
            if u[1] < 0:
                continue
            e = rod.energy(theta)
            if best is None or e < best[0] - 1e-12:
                best = (e, theta, u)
    if best is None:
        raise ConvergenceError(f"stuck elastica: no first stuck equilibrium at dy/L = {dy:.3g}")
    return best[1], best[2]



def _state_system(state: str, sign: float, mu: float) -> tuple[np.ndarray, tuple[int, ...]]:
    """Force map and imposed tip coordinates of a contact state (stuck or sliding)."""
    if state == "stuck":
        return STUCK_MAP, (0, 1)
    return slide_map(sign, mu), (1,)


def branch_step(rod: CollocatedRod, state: str, sign: float, theta: np.ndarray, u: np.ndarray,
                 current: float, nxt: float, mu: float, anchor: np.ndarray,
                 theta_free: np.ndarray) -> tuple[tuple, float]:
    """One predictor–corrector continuation step of the current branch from Δy to ``nxt``.

    The predictor is the tangent of the branch (:meth:`CollocatedRod.tangent`); from first
    contact it is the tangent at the hanging cantilever with zero force, so the path is the
    branch through the first-contact state (the bifurcating buckled branch of the weightless
    rod, whose tangent there is not defined, is reached by :func:`_first_stuck`). A corrector
    that moves more than :data:`MAX_CORRECTION` off the predictor has converged to some other
    equilibrium: the step is refused (ConvergenceError) and the caller halves it.

    Returns
    -------
    tuple
        ``((state, sign, θ, u), deviation)``: the new state and the corrector's move.
    """
    if nxt <= 1e-13:
        return ("free", 0.0, theta_free, np.zeros(2)), 0.0
    if state == "free":
        state, sign, theta, u = "stuck", 0.0, theta_free, np.zeros(2)
    force_map, constrained = _state_system(state, sign, mu)
    rate = rod.tangent(theta, u, force_map, constrained)
    if rate is None:
        if current > 1e-13:
            raise ConvergenceError("stuck elastica: singular branch (fold or bifurcation)")
        theta, u = _first_stuck(rod, theta_free, anchor, nxt)
        return ("stuck", 0.0, theta, u), 0.0
    increment = nxt - current
    theta_guess, u_guess = theta + increment * rate[0], u + increment * rate[1]
    target = np.array([anchor[0], anchor[1] + nxt]) if state == "stuck" \
        else np.array([anchor[1] + nxt])
    theta_new, u_new = rod.solve(theta_guess, u_guess, force_map, constrained, target)
    deviation = max(float(np.max(np.abs(theta_new - theta_guess))),
                    float(np.max(np.abs(u_new - u_guess))) / (1.0 + float(np.max(np.abs(u_new)))))
    if deviation > MAX_CORRECTION:
        raise ConvergenceError("stuck elastica: the corrector left the branch")
    return (state, sign, theta_new, u_new), deviation


def snap(rod: CollocatedRod, state: str, sign: float, theta: np.ndarray, u: np.ndarray,
          current: float, increment: float, mu: float, anchor: np.ndarray, gamma: float,
          clamp_angle: float) -> tuple[tuple, float]:
    """The equilibrium the strip snaps to when its branch ends (a fold) at Δy = ``current``.

    Statics does not say where a dynamic snap lands; the reference takes the equilibrium that
    the capped Newton iteration reaches from the last shape of the ended branch at
    ``current + increment`` (halved on failure), the same state of contact.

    Returns
    -------
    tuple
        ``((state, sign, θ, u), nxt)``: the landing state and its Δy / L.
    """
    force_map, constrained = _state_system(state, sign, mu)
    for _ in range(21):
        nxt = current + increment
        target = np.array([anchor[0], anchor[1] + nxt]) if state == "stuck" \
            else np.array([anchor[1] + nxt])
        try:
            theta_new, u_new = rod.solve(theta, u, force_map, constrained, target)
            return (state, sign, theta_new, u_new), nxt
        except ConvergenceError:
            increment *= 0.5
    raise ConvergenceError(
        f"stuck elastica: continuation stalled at dy/L = {current:.6g} "
        f"(Gamma = {gamma:.4g}, clamp angle {np.degrees(clamp_angle):.2f} deg)")
