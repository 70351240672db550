"""Exact reference for the planar inextensible cantilever elastica ("master curve").

A rod of bending rigidity ``B`` and weight per length ``w_lin g`` is clamped at the origin and sags
under its own weight. With ``σ ∈ [0, 1]`` the arclength over the *effective* free length
``L_e = L (1 + δ)`` and ``θ(σ)`` the tangent angle below the horizontal, equilibrium reads::

    θ'' = −Γ_e (1 − σ + m_e) cos θ,            Γ_e = Γ (1 + δ)³,  m_e = m / (1 + δ),
    θ(0) = −α + c (θ'(0) / (1 + δ) + k̄),        (clamp tilt and rotational compliance)
    θ'(1) = −k̄ (1 + δ),                         (zero moment at the free end)

where every parameter is made dimensionless with the *measured* free length ``L``:

* ``Γ = w_lin g L³ / B`` (gravito-bending parameter);
* ``k̄ = κ̄ L`` a uniform natural curvature, positive curling the free end upward: the rest
  shape has ``dθ/ds = −κ̄`` and the bending moment is ``M = B (dθ/ds + κ̄)``;
* ``α`` the clamp tilt, positive upward;
* ``c = B / (k_θ L)`` the compliance of a rotational spring ``k_θ`` at the clamp, which turns the
  rod by ``M(0) / k_θ`` in the direction of the moment;
* ``m`` a weight hanging at the free end (a tracking marker, a clip) over the weight of the
  measured free length ``w_lin g L``;
* ``δ = (L_e − L) / L`` a clamp lip: the effective clamp point (where the elastica starts and
  the rotational spring sits) is a fixed point ``δ L`` behind the clamp edge along the clamp's
  geometric direction ``−α``.

The returned ``H/L`` and ``W/L`` are measured from the clamp edge and normalised by ``L``::

    W/L = (1 + δ) ∫ cos θ dσ − δ cos α,        H/L = (1 + δ) ∫ sin θ dσ + δ sin α,

so a rigid rod gives ``W/L = cos α`` whatever ``δ``.

Method
------
Chebyshev spectral collocation on Gauss–Lobatto nodes of ``x ∈ [−1, 1]``, mapped to
``σ = expm1(β u) / expm1(β)``, ``u = (1 + x) / 2``, which clusters nodes in the boundary layer of
width ``Γ_e^(−1/2)`` at the clamp (``β = max(0, ln(√Γ_e / 4))``). The nonlinear collocation
system of every point is solved by a damped Newton iteration, all points at once (stacked
Jacobians, :func:`numpy.linalg.solve`), from an initial guess that is the first-order small-Γ
solution for ``Γ_e < 3`` and a WKB-stretched pendulum boundary layer (the hanging shape) above;
points where Newton fails are continued in Γ_e from the unloaded arc. The degree starts at 40
and is raised (64, 96, 144, 216) for the points whose last Chebyshev coefficients of θ exceed
1e-9 (in practice: large Γ with rest curvature, whose free end has an Airy layer of width
``Γ_e^(−1/3)``). The integrals use Clenshaw–Curtis quadrature in the mapped coordinate. Γ = 0 is
the closed-form circular arc. Convergence in the degree is exponential; at degree 40 the
master-curve H/L and W/L agree with a degree-128 solve to ~1e-13 over Γ ∈ [1e−3, 1e5].

Where several equilibria coexist (rods tilted and curled strongly upward, which can snap), the
one returned is the one Newton reaches; its stability is not checked. For |α| ≤ 0.3, |k̄| ≤ 1,
c ≤ 0.1 the direct Newton and the continuation from Γ = 0 were checked to agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from physval_data.errors import ConvergenceError

__all__ = ["CantileverSolution", "master_curve", "solve_cantilever"]

_DEGREES = (40, 64, 96, 144, 216)
"""Polynomial degrees of the collocation (number of nodes minus one), tried in turn."""

_TAIL_TERMS = 6
"""Number of highest Chebyshev coefficients of θ that measure the resolution."""

_TAIL_TOLERANCE = 1e-9
"""A point is resolved when its ``_TAIL_TERMS`` last Chebyshev coefficients of θ are below
this. [rad]"""

_MAX_ITER = 30
"""Newton iterations allowed per point from the initial guess before falling back on
continuation in Γ."""

_MAX_CONTINUATION_STEPS = 200
"""Continuation steps (successful or not) allowed before a :class:`ConvergenceError`."""

_MAX_STEP = 0.75
"""Largest change of θ at any node in one Newton step (damping). [rad]"""

_HANGING_GUESS_ABOVE = 3.0
"""Γ_e above which the initial guess is the hanging boundary-layer shape."""


@dataclass(frozen=True)
class CantileverSolution:
    """Equilibrium of a self-weighted cantilever, one entry per input point.

    All arrays have the broadcast shape of the inputs of :func:`solve_cantilever`.

    Attributes
    ----------
    gamma : numpy.ndarray
        Gravito-bending parameter Γ = w_lin g L³ / B with the measured free length L. [-]
    H_over_L : numpy.ndarray
        Vertical drop of the free end below the clamp edge over L (positive when it sags). [-]
    W_over_L : numpy.ndarray
        Horizontal reach of the free end from the clamp edge over L. [-]
    H_over_W : numpy.ndarray
        Aspect ratio H / W (inf where W = 0). [-]
    tip_angle : numpy.ndarray
        Tangent angle of the free end below the horizontal. [rad]
    clamp_moment : numpy.ndarray
        Bending moment at the (effective) clamp, M L / B, positive when it makes the rod sag. [-]
    iterations : numpy.ndarray
        Newton iterations used per point (0 for the closed-form Γ = 0 points). [-]
    """

    gamma: np.ndarray
    H_over_L: np.ndarray
    W_over_L: np.ndarray
    H_over_W: np.ndarray
    tip_angle: np.ndarray
    clamp_moment: np.ndarray
    iterations: np.ndarray


@lru_cache(maxsize=8)
def _chebyshev(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Chebyshev–Gauss–Lobatto nodes, differentiation matrices and Clenshaw–Curtis weights.

    Parameters
    ----------
    n : int
        Polynomial degree (n + 1 nodes).

    Returns
    -------
    x : numpy.ndarray
        Nodes in ascending order on [−1, 1]. [-]
    d1, d2 : numpy.ndarray
        First and second differentiation matrices on the nodes. [-]
    weights : numpy.ndarray
        Clenshaw–Curtis quadrature weights on the nodes (sum 2). [-]
    """
    j = np.arange(n + 1)
    x = np.cos(np.pi * j / n)
    c = np.where((j == 0) | (j == n), 2.0, 1.0) * (-1.0) ** j
    dx = x[:, None] - x[None, :]
    d1 = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    d1 -= np.diag(d1.sum(axis=1))  # negative-sum trick: exact derivative of constants
    # Clenshaw–Curtis weights (Trefethen, Spectral Methods in MATLAB, clencurt.m).
    t = np.pi * j / n
    w = np.zeros(n + 1)
    inner = np.arange(1, n)
    v = np.ones(n - 1)
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n**2 - 1)
        for k in range(1, n // 2):
            v -= 2.0 * np.cos(2 * k * t[inner]) / (4 * k * k - 1)
        v -= np.cos(n * t[inner]) / (n**2 - 1)
    else:
        w[0] = w[n] = 1.0 / n**2
        for k in range(1, (n - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * k * t[inner]) / (4 * k * k - 1)
    w[inner] = 2.0 * v / n
    x, d1, w = x[::-1].copy(), d1[::-1, ::-1].copy(), w[::-1].copy()
    for a in (x, d1, w):
        a.setflags(write=False)
    d2 = d1 @ d1
    d2.setflags(write=False)
    return x, d1, d2, w


def _mapping(beta: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Map ``x ∈ [−1, 1]`` to ``σ = expm1(β (1 + x) / 2) / expm1(β)`` per point.

    Parameters
    ----------
    beta : numpy.ndarray
        Clustering strength per point, shape (P,); 0 is the affine map. [-]
    x : numpy.ndarray
        Chebyshev nodes, shape (n,). [-]

    Returns
    -------
    s, ds, d2s : numpy.ndarray
        σ(x), dσ/dx and d²σ/dx², shape (P, n). [-]
    """
    u = 0.5 * (1.0 + x)[None, :]
    b = beta[:, None]
    curved = b > 1e-6
    bs = np.where(curved, b, 1.0)
    em = np.expm1(bs)
    e = np.exp(bs * u)
    s = np.where(curved, np.expm1(bs * u) / em, u)
    ds = np.where(curved, bs * e / (2.0 * em), 0.5)
    d2s = np.where(curved, bs**2 * e / (4.0 * em), 0.0)
    return s, ds, d2s


def _clamp_angle_guess(ge: np.ndarray, theta_fixed: np.ndarray, ce: np.ndarray) -> np.ndarray:
    """Clamp angle of the hanging boundary-layer guess, including the compliance rotation.

    Solves ``θ0 = θ_fixed + ce · 2 √Γ_e sin((π/2 − θ0)/2)`` (pendulum first integral for the
    slope at the clamp) by bisection on ``ψ0 = π/2 − θ0 ∈ (−π, π)``.

    Parameters
    ----------
    ge : numpy.ndarray
        Effective gravito-bending parameter Γ_e. [-]
    theta_fixed : numpy.ndarray
        Clamp angle without the moment-dependent rotation, −α + c k̄. [rad]
    ce : numpy.ndarray
        Compliance per effective slope, c / (1 + δ). [-]

    Returns
    -------
    numpy.ndarray
        Clamp angle θ(0) of the guess. [rad]
    """
    lo = np.full(ge.shape, -np.pi)
    hi = np.full(ge.shape, np.pi)
    slope = 2.0 * ce * np.sqrt(ge)
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        g = np.pi / 2 - mid - theta_fixed - slope * np.sin(0.5 * mid)  # decreasing in ψ0
        pos = g > 0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    return np.pi / 2 - 0.5 * (lo + hi)


def _initial_guess(
    s: np.ndarray,
    ge: np.ndarray,
    alpha: np.ndarray,
    kbar_e: np.ndarray,
    c: np.ndarray,
    kbar: np.ndarray,
    ce: np.ndarray,
) -> np.ndarray:
    """Initial θ at the nodes: small-Γ expansion or hanging boundary layer.

    Parameters
    ----------
    s : numpy.ndarray
        Nodes σ per point, shape (P, n). [-]
    ge, alpha, kbar_e, c, kbar, ce : numpy.ndarray
        Γ_e, α [rad], k̄ (1 + δ), c, k̄ and c / (1 + δ), shape (P,). [-]

    Returns
    -------
    numpy.ndarray
        Guess of θ, shape (P, n). [rad]
    """
    g = ge[:, None]
    # Small Γ: the arc θ = −α − k̄(1+δ)σ plus the first-order sag of a straight rod at angle −α.
    cos_a = np.cos(alpha)[:, None]
    small = (
        -alpha[:, None]
        - kbar_e[:, None] * s
        + g * cos_a * ((1.0 - (1.0 - s) ** 3) / 6.0 + 0.5 * ce[:, None])
    )
    # Large Γ: pendulum separatrix from the clamp angle to the vertical, WKB-stretched for the
    # weight (1 − σ) still to carry.
    theta0 = _clamp_angle_guess(ge, -alpha + c * kbar, ce)[:, None]
    tau = (2.0 / 3.0) * np.sqrt(g) * (1.0 - (1.0 - s) ** 1.5)
    psi = 4.0 * np.arctan(np.tan(0.25 * (np.pi / 2 - theta0)) * np.exp(-tau))
    hanging = np.pi / 2 - psi
    return np.where(g > _HANGING_GUESS_ABOVE, hanging, small)


def _iterate(
    theta: np.ndarray,
    jac0: np.ndarray,
    rhs0: np.ndarray,
    rhs1: np.ndarray,
    shape_load: np.ndarray,
    gam: np.ndarray,
    max_iter: int,
    tol: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Damped Newton iterations on a batch of collocation systems.

    Parameters
    ----------
    theta : numpy.ndarray
        Initial nodal angles, shape (P, n). [rad]
    jac0 : numpy.ndarray
        θ-independent part of the Jacobian (collocated θ'' and the two boundary rows),
        shape (P, n, n). [-]
    rhs0, rhs1 : numpy.ndarray
        Right-hand sides of the clamp and free-end rows, shape (P,). [rad], [-]
    shape_load : numpy.ndarray
        1 − σ at the nodes, shape (P, n). [-]
    gam : numpy.ndarray
        Γ_e at which to solve, shape (P,). [-]
    max_iter : int
        Iterations allowed. [-]
    tol : float
        Convergence threshold on the largest nodal update. [rad]

    Returns
    -------
    theta : numpy.ndarray
        Final nodal angles (meaningful where converged), shape (P, n). [rad]
    converged : numpy.ndarray
        Boolean per point. [-]
    iterations : numpy.ndarray
        Iterations used per point. [-]
    """
    theta = theta.copy()
    n = theta.shape[1]
    inner = np.arange(1, n - 1)
    load = gam[:, None] * shape_load
    iterations = np.zeros(theta.shape[0], dtype=int)
    converged = np.zeros(theta.shape[0], dtype=bool)
    active = np.arange(theta.shape[0])
    for _ in range(max_iter):
        th = theta[active]
        jac = jac0[active]
        ld = load[active][:, inner]
        res = np.einsum("pij,pj->pi", jac, th)
        res[:, inner] += ld * np.cos(th[:, inner])
        res[:, 0] -= rhs0[active]
        res[:, -1] -= rhs1[active]
        jac[:, inner, inner] -= ld * np.sin(th[:, inner])
        step = np.linalg.solve(jac, -res[:, :, None])[:, :, 0]
        size = np.abs(step).max(axis=1)
        ok = np.isfinite(size)
        scale = np.minimum(1.0, _MAX_STEP / np.maximum(size, 1e-300))
        theta[active[ok]] = th[ok] + scale[ok, None] * step[ok]
        iterations[active] += 1
        done = ok & (size < tol)
        converged[active[done]] = True
        active = active[ok & ~done]
        if active.size == 0:
            break
    return theta, converged, iterations


def _continuation(
    theta_arc: np.ndarray,
    jac0: np.ndarray,
    rhs0: np.ndarray,
    rhs1: np.ndarray,
    shape_load: np.ndarray,
    target: np.ndarray,
    tol: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Natural-parameter continuation in Γ_e from the unloaded arc, with adaptive steps.

    Parameters
    ----------
    theta_arc : numpy.ndarray
        The Γ = 0 solution at the nodes, shape (P, n). [rad]
    jac0, rhs0, rhs1, shape_load : numpy.ndarray
        As for :func:`_iterate`. [-]
    target : numpy.ndarray
        Γ_e to reach, shape (P,). [-]
    tol : float
        Newton tolerance. [rad]

    Returns
    -------
    theta, converged, iterations : numpy.ndarray
        As for :func:`_iterate`; a point fails when the Γ step shrinks below 0.1 % (a fold of
        the branch, or a Newton failure the continuation cannot cure).
    """
    theta = theta_arc.copy()
    current = np.zeros_like(target)
    ratio = np.full(target.shape, 4.0)
    iterations = np.zeros(target.shape, dtype=int)
    failed = np.zeros(target.shape, dtype=bool)
    for _ in range(_MAX_CONTINUATION_STEPS):
        todo = np.flatnonzero((current < target) & ~failed)
        if todo.size == 0:
            break
        nxt = np.where(current[todo] > 0, current[todo] * ratio[todo], np.minimum(1.0, ratio[todo]))
        nxt = np.minimum(nxt, target[todo])
        th, conv, it = _iterate(
            theta[todo], jac0[todo], rhs0[todo], rhs1[todo], shape_load[todo], nxt, 12, tol
        )
        iterations[todo] += it
        good, bad = todo[conv], todo[~conv]
        theta[good] = th[conv]
        current[good] = nxt[conv]
        ratio[good] = np.minimum(ratio[good] ** 1.5, 10.0)
        ratio[bad] = np.sqrt(ratio[bad])
        failed[bad[ratio[bad] < 1.001]] = True
    return theta, (current >= target) & ~failed, iterations


@lru_cache(maxsize=16)
def _chebyshev_values(n_rows: int, degree: int) -> np.ndarray:
    """Chebyshev polynomials T_0..T_degree at the ``n_rows − 1``-degree nodes, (n_rows, degree+1).

    Parameters
    ----------
    n_rows : int
        Number of Gauss–Lobatto nodes at which to evaluate. [-]
    degree : int
        Highest polynomial degree. [-]

    Returns
    -------
    numpy.ndarray
        Read-only matrix ``T_k(x_j)``. [-]
    """
    x = _chebyshev(n_rows - 1)[0]
    values = np.cos(np.arange(degree + 1)[None, :] * np.arccos(np.clip(x, -1.0, 1.0))[:, None])
    values.setflags(write=False)
    return values


@lru_cache(maxsize=8)
def _to_coefficients(degree: int) -> np.ndarray:
    """Matrix taking nodal values to Chebyshev coefficients, (degree+1, degree+1). [-]"""
    inverse = np.linalg.inv(_chebyshev_values(degree + 1, degree))
    inverse.setflags(write=False)
    return inverse


def _solve_at_degree(
    ge: np.ndarray,
    alpha: np.ndarray,
    kbar: np.ndarray,
    c: np.ndarray,
    dp1: np.ndarray,
    tol: float,
    degree: int,
    theta_start: np.ndarray | None,
    tip_e: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve the collocation system of degree ``degree`` for every point (Γ_e > 0).

    Newton starts from ``theta_start`` or from :func:`_initial_guess`; points where it fails
    are solved again by continuation in Γ_e from the unloaded arc.

    Parameters
    ----------
    ge, alpha, kbar, c, dp1 : numpy.ndarray
        Γ_e, α [rad], k̄, c and 1 + δ, shape (P,). [-]
    tol : float
        Newton stops when the largest update of θ is below ``tol``. [rad]
    degree : int
        Polynomial degree of the collocation. [-]
    theta_start : numpy.ndarray or None
        Starting nodal angles, shape (P, degree + 1), or None for the built-in guess. [rad]
    tip_e : numpy.ndarray or None
        Tip weight over the weight of the effective free length, shape (P,), or None. [-]

    Returns
    -------
    theta : numpy.ndarray
        Nodal angles, shape (P, degree + 1). [rad]
    ds : numpy.ndarray
        dσ/dx at the nodes (for the quadrature). [-]
    slope0 : numpy.ndarray
        θ'(0) in σ. [-]
    converged : numpy.ndarray
        Boolean per point. [-]
    iterations : numpy.ndarray
        Newton iterations per point. [-]
    """
    x, d1x, d2x, _ = _chebyshev(degree)
    beta = np.maximum(0.0, np.log(np.sqrt(ge) / 4.0))
    s, ds, d2s = _mapping(beta, x)
    d1 = d1x[None, :, :] / ds[:, :, None]
    ce = c / dp1
    kbar_e = kbar * dp1
    # θ-independent Jacobian: interior rows are the collocated θ'', boundary rows are linear.
    jac0 = d2x[None, :, :] / (ds**2)[:, :, None] - (d2s / ds**3)[:, :, None] * d1x[None, :, :]
    jac0[:, 0, :] = -ce[:, None] * d1[:, 0, :]
    jac0[:, 0, 0] += 1.0
    jac0[:, -1, :] = d1[:, -1, :]
    rhs0 = -alpha + c * kbar  # θ(0) − ce θ'(0) = −α + c k̄
    rhs1 = -kbar_e  # θ'(1) = −k̄ (1 + δ)
    shape_load = 1.0 - s if tip_e is None else 1.0 - s + tip_e[:, None]

    if theta_start is None:
        theta_start = _initial_guess(s, ge, alpha, kbar_e, c, kbar, ce)
    theta, converged, iterations = _iterate(
        theta_start, jac0, rhs0, rhs1, shape_load, ge, _MAX_ITER, tol
    )
    if not converged.all():
        retry = np.flatnonzero(~converged)
        arc = -alpha[retry, None] - kbar_e[retry, None] * s[retry]
        th, conv, it = _continuation(
            arc, jac0[retry], rhs0[retry], rhs1[retry], shape_load[retry], ge[retry], tol
        )
        theta[retry] = th
        iterations[retry] += it
        converged[retry] = conv
    slope0 = np.einsum("pj,pj->p", d1[:, 0, :], theta)
    return theta, ds, slope0, converged, iterations


def _newton(
    ge: np.ndarray,
    alpha: np.ndarray,
    kbar: np.ndarray,
    c: np.ndarray,
    dp1: np.ndarray,
    tol: float,
    degree: int | None = None,
    tip_e: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve every point with Γ_e > 0, raising the degree until θ is resolved.

    A point is resolved when its last Chebyshev coefficients of θ are below
    ``_TAIL_TOLERANCE``; unresolved points are solved again on the next degree of
    ``_DEGREES``, starting from the interpolated solution.

    Parameters
    ----------
    ge, alpha, kbar, c, dp1 : numpy.ndarray
        Γ_e, α [rad], k̄, c and 1 + δ, shape (P,). [-]
    tol : float
        Newton stops when the largest update of θ is below ``tol``. [rad]
    degree : int or None, optional
        A fixed polynomial degree (no adaptivity; for resolution studies), or None. [-]
    tip_e : numpy.ndarray or None, optional
        Tip weight over the weight of the effective free length, shape (P,). [-]

    Returns
    -------
    int_cos, int_sin : numpy.ndarray
        ∫ cos θ dσ and ∫ sin θ dσ. [-]
    tip, slope0 : numpy.ndarray
        θ(1) [rad] and θ'(0) in σ. [-]
    iterations : numpy.ndarray
        Newton iterations per point (all degrees). [-]

    Raises
    ------
    ConvergenceError
        If some point converges neither directly nor by continuation, or stays unresolved at
        the highest degree.
    """
    degrees = _DEGREES if degree is None else (degree,)
    int_cos = np.empty_like(ge)
    int_sin = np.empty_like(ge)
    tip = np.empty_like(ge)
    slope0 = np.empty_like(ge)
    iterations = np.zeros(ge.shape, dtype=int)
    todo = np.arange(ge.size)
    start = None
    previous = None
    for deg in degrees:
        if previous is not None:
            # Interpolate the previous solution onto the new nodes (same map: same x).
            start = start @ _chebyshev_values(deg + 1, previous).T
        theta, ds, sl, conv, it = _solve_at_degree(
            ge[todo], alpha[todo], kbar[todo], c[todo], dp1[todo], tol, deg, start,
            None if tip_e is None else tip_e[todo],
        )
        iterations[todo] += it
        if not conv.all():
            bad = todo[~conv]
            measured = ge[bad] / dp1[bad] ** 3
            raise ConvergenceError(
                f"cantilever elastica did not converge at Γ = {_format_list(measured)}"
                " (Newton and continuation in Γ both failed; the equilibrium branch may fold)"
            )
        coefficients = theta @ _to_coefficients(deg).T
        tail = np.abs(coefficients[:, -_TAIL_TERMS:]).max(axis=1)
        done = (tail < _TAIL_TOLERANCE) | (degree is not None)
        weights = _chebyshev(deg)[3][None, :] * ds[done]
        index = todo[done]
        int_cos[index] = (weights * np.cos(theta[done])).sum(axis=1)
        int_sin[index] = (weights * np.sin(theta[done])).sum(axis=1)
        tip[index] = theta[done, -1]
        slope0[index] = sl[done]
        todo = todo[~done]
        if todo.size == 0:
            return int_cos, int_sin, tip, slope0, iterations
        start = coefficients[~done]
        previous = deg
    raise ConvergenceError(
        f"cantilever elastica not resolved at Γ = {_format_list(ge[todo] / dp1[todo] ** 3)}"
        f" (θ has Chebyshev coefficients above {_TAIL_TOLERANCE:g} at degree {degrees[-1]})"
    )


def _format_list(values: np.ndarray, limit: int = 5) -> str:
    """Format a few numbers for an error message."""
    shown = ", ".join(f"{v:.6g}" for v in values[:limit])
    more = f" and {values.size - limit} more" if values.size > limit else ""
    return shown + more


def solve_cantilever(
    gamma,
    rest_curvature=0.0,
    clamp_angle=0.0,
    compliance=0.0,
    length_offset=0.0,
    tip_load=0.0,
    *,
    tol: float = 1e-11,
    _degree: int | None = None,
) -> CantileverSolution:
    """Equilibrium of a cantilever sagging under its own weight, with optional imperfections.

    All arguments are array-like and broadcast together; the points are solved simultaneously.

    Parameters
    ----------
    gamma : array_like
        Γ = w_lin g L³ / B computed with the measured free length L; Γ ≥ 0. [-]
    rest_curvature : array_like, optional
        k̄ = κ̄ L, uniform natural curvature; positive curls the free end upward. [-]
    clamp_angle : array_like, optional
        α, tilt of the clamp, positive upward; ``|α| < π/2``. [rad]
    compliance : array_like, optional
        c = B / (k_θ L) ≥ 0, with k_θ the rotational stiffness of the clamp. [-]
    length_offset : array_like, optional
        δ = (L_e − L) / L > −1, the effective free length L_e minus the measured one, over L. [-]
    tip_load : array_like, optional
        m ≥ 0, a weight hanging at the free end (a tracking marker, a clip) over the weight
        ``w_lin g L`` of the measured free length: the shear in the rod becomes
        ``Γ_e (1 − σ + m / (1 + δ))``. [-]
    tol : float, optional
        Newton tolerance on the nodal angles. [rad]
    _degree : int or None, optional
        Private, for resolution studies only: a fixed polynomial degree of the collocation
        instead of the adaptive choice. [-]

    Returns
    -------
    CantileverSolution
        H/L, W/L (from the clamp edge), H/W, tip angle and clamp moment per point.

    Raises
    ------
    ValueError
        If an argument is not finite or out of its range.
    ConvergenceError
        If the Newton iteration fails for some point (the message names its Γ).
    """
    arrays = np.broadcast_arrays(
        *(
            np.asarray(a, dtype=float)
            for a in (gamma, rest_curvature, clamp_angle, compliance, length_offset, tip_load)
        )
    )
    shape = arrays[0].shape
    g, kbar, alpha, c, delta, tip_m = (a.ravel() for a in arrays)
    names = ("gamma", "rest_curvature", "clamp_angle", "compliance", "length_offset",
             "tip_load")
    for name, a in zip(names, (g, kbar, alpha, c, delta, tip_m), strict=True):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")
    if np.any(g < 0):
        raise ValueError(f"gamma must be >= 0, got {_format_list(g[g < 0])}")
    if np.any(c < 0):
        raise ValueError(f"compliance must be >= 0, got {_format_list(c[c < 0])}")
    if np.any(tip_m < 0):
        raise ValueError(f"tip_load must be >= 0, got {_format_list(tip_m[tip_m < 0])}")
    if np.any(delta <= -1):
        raise ValueError(f"length_offset must be > -1, got {_format_list(delta[delta <= -1])}")
    if np.any(np.abs(alpha) >= np.pi / 2):
        raise ValueError("clamp_angle must satisfy |clamp_angle| < pi/2")
    if not tol > 0:
        raise ValueError("tol must be > 0")

    dp1 = 1.0 + delta
    ge = g * dp1**3
    int_cos = np.empty_like(g)
    int_sin = np.empty_like(g)
    tip = np.empty_like(g)
    slope0 = np.empty_like(g)
    iterations = np.zeros(g.shape, dtype=int)

    # Γ = 0: the unloaded rest shape, the arc θ = −α − k̄(1+δ)σ (no moment, no clamp rotation).
    zero = ge == 0
    if zero.any():
        a0 = -alpha[zero]
        b0 = -kbar[zero] * dp1[zero]
        tip[zero] = a0 + b0
        slope0[zero] = b0
        half = 0.5 * b0
        sinc = np.sinc(half / np.pi)  # sin(b/2)/(b/2), exact at b = 0
        mid = a0 + half
        int_cos[zero] = np.cos(mid) * sinc
        int_sin[zero] = np.sin(mid) * sinc
    live = ~zero
    if live.any():
        tip_e = tip_m[live] / dp1[live] if np.any(tip_m[live] > 0) else None
        solved = _newton(ge[live], alpha[live], kbar[live], c[live], dp1[live], tol, _degree,
                         tip_e)
        for target, value in zip((int_cos, int_sin, tip, slope0, iterations), solved, strict=True):
            target[live] = value

    w_over_l = dp1 * int_cos - delta * np.cos(alpha)
    h_over_l = dp1 * int_sin + delta * np.sin(alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        h_over_w = h_over_l / w_over_l
    moment = slope0 / dp1 + kbar

    def out(a: np.ndarray) -> np.ndarray:
        a = a.reshape(shape)
        a.setflags(write=False)
        return a

    return CantileverSolution(
        gamma=out(g.copy()),
        H_over_L=out(h_over_l),
        W_over_L=out(w_over_l),
        H_over_W=out(h_over_w),
        tip_angle=out(tip),
        clamp_moment=out(moment),
        iterations=out(iterations),
    )


def master_curve(gamma) -> CantileverSolution:
    """Reference master curve: perfect horizontal clamp, straight rod, no lip.

    Parameters
    ----------
    gamma : array_like
        Γ = w_lin g L³ / B, Γ ≥ 0. [-]

    Returns
    -------
    CantileverSolution
        See :func:`solve_cantilever`.
    """
    return solve_cantilever(gamma)
