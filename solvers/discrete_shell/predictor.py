"""Initial guess for the Newton solve: the plate bent isometrically onto an elastica.

Newton's method on a nearly inextensible plate converges only from a guess whose shape is
accurate to about h/L: a linearised bending step stretches the stiff membrane at second order.
Starting from the flat plate it then crawls (thousands of damped steps). The predictor maps the
flat mesh isometrically (cylindrical bending, no membrane strain) onto the planar elastica
``θ'' = −Γ* (1 − s) cos θ``, ``θ(0) = 0``, ``θ'(1) = 0`` with ``Γ* = Γ / s_mesh``, where
``s_mesh`` is the discrete bending energy of the mesh bent into a shallow cylinder divided by
the continuum value ``½ D κ² × area`` (the model's effective stiffness on this mesh). It only
seeds Newton: the returned equilibrium is the discrete model's own, to the Newton tolerance.

Along a sweep of lengths the imposed-cylinder ratio ``s_mesh`` is a poor guess of the mesh's
stiffness in the solved state (the vertices relax: 2.3 to 2.5 against 2.9 on the regular
mesh, :mod:`.lattice`, and it drifts with Γ), so a sweep may pass the ratio at which the
elastica reproduces its previous solution (:func:`matching_gamma`) instead.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import cumulative_trapezoid, solve_bvp, trapezoid

from physval_data.errors import ConvergenceError

from .bending import bending_energy


def cylinder_stiffness_ratio(rest: np.ndarray, bending_model, rigidity: float) -> float:
    """Discrete over continuum bending energy of the mesh bent into a shallow cylinder. [-]

    Parameters
    ----------
    rest : numpy.ndarray
        Flat rest positions, shape (n, 3). [m]
    bending_model : HingeModel or QuadraticBending
    rigidity : float
        Plate rigidity D used to build the model. [N·m]
    """
    x0 = rest[:, 0]
    span = float(x0.max() - x0.min())
    width = float(rest[:, 1].max() - rest[:, 1].min())
    radius = 1e3 * span
    x = rest.copy()
    x[:, 0] = radius * np.sin(x0 / radius)
    x[:, 2] = radius * (1.0 - np.cos(x0 / radius))
    continuum = 0.5 * rigidity * span * width / radius**2
    return bending_energy(bending_model, x) / continuum


def elastica_angle(gamma: float, n: int = 401) -> tuple[np.ndarray, np.ndarray]:
    """Angle below the horizontal θ(s) of the clamped elastica under self-weight.

    Parameters
    ----------
    gamma : float
        Gravito-bending parameter. [-]
    n : int
        Output nodes on s ∈ [0, 1].

    Returns
    -------
    s, theta : numpy.ndarray
        Arclength fraction [-] and angle [rad].
    """
    s = np.linspace(0.0, 1.0, n)
    # linear solution as the first guess, then continuation in Γ from 5, ending at Γ (at
    # least two levels: with one, 5 < Γ < 10 used to stop at the Γ = 5 solution)
    th = np.vstack([gamma * (s**3 / 6 - s**2 / 2 + s / 2), gamma * (s**2 / 2 - s + 0.5)])
    th = np.clip(th, -np.pi / 2, np.pi / 2)
    levels = ([gamma] if gamma <= 5.0
              else list(np.geomspace(5.0, gamma, max(2, 1 + int(np.log10(gamma))))))
    for g in levels:
        def rhs(t, y, g=g):
            return np.vstack([y[1], -g * (1.0 - t) * np.cos(y[0])])

        def bc(ya, yb):
            return np.array([ya[0], yb[1]])

        sol = solve_bvp(rhs, bc, s, th, tol=1e-6, max_nodes=100000)
        if not sol.success:
            raise ConvergenceError(f"discrete-shell predictor: elastica solve failed at Γ={g:g}")
        th = sol.sol(s)
    return s, th[0]


def elastica_guess(rest: np.ndarray, length: float, gamma_eff: float) -> np.ndarray:
    """Positions of the flat mesh mapped isometrically onto the elastica at ``gamma_eff``. [m]

    Vertices with ``x <= 0`` (clamp, ghost row) keep their rest positions.
    """
    s, th = elastica_angle(gamma_eff)
    xs = cumulative_trapezoid(np.cos(th), s, initial=0.0)
    zs = -cumulative_trapezoid(np.sin(th), s, initial=0.0)
    u = np.clip(rest[:, 0] / length, 0.0, 1.0)
    out = rest.copy()
    inside = rest[:, 0] > 0.0
    out[inside, 0] = length * np.interp(u[inside], s, xs)
    out[inside, 2] = length * np.interp(u[inside], s, zs)
    return out


def elastica_tip(gamma: float, n: int = 101) -> tuple[float, float]:
    """Drop and reach of the elastica's free end over its length, (H/L, W/L). [-]

    Parameters
    ----------
    gamma : float
        Gravito-bending parameter. [-]
    n : int
        Nodes on s ∈ [0, 1] (:func:`elastica_angle`).
    """
    s, th = elastica_angle(gamma, n)
    return float(trapezoid(np.sin(th), s)), float(trapezoid(np.cos(th), s))


def matching_gamma(drop: float, reach: float, guess: float, *, rtol: float = 1e-2,
                   max_solves: int = 6) -> float:
    """Γ of the elastica whose free end lies in the direction of ``(reach, −drop)`` from the
    clamp: the root of ``ln(H/W)(Γ) = ln(drop/reach)`` (monotone in Γ), by secant steps in
    ln Γ from ``guess``. [-]

    A predictor's input, not a result: ``rtol`` on Γ is loose and the last iterate is returned
    after ``max_solves`` elastica solves.

    Parameters
    ----------
    drop, reach : float
        H and W of a solved plate, in any common unit (only their ratio is used).
    guess : float
        Starting Γ, e.g. the one the predictor used for that plate. [-]
    rtol : float
        Relative change of Γ at which the iteration stops. [-]
    max_solves : int
        Elastica solves allowed.
    """
    target = math.log(drop / reach)

    def mismatch(log_gamma: float) -> float:
        h, w = elastica_tip(math.exp(log_gamma))
        return math.log(h / w) - target

    x0, x1 = math.log(guess), math.log(guess) + 0.2
    f0, f1 = mismatch(x0), mismatch(x1)
    for _ in range(max_solves - 2):
        if f1 == f0:
            break
        x2 = x1 - f1 * (x1 - x0) / (f1 - f0)
        x2 = min(max(x2, x1 - 2.0), x1 + 2.0)  # at most a factor e² per step
        x0, f0, x1 = x1, f1, x2
        if abs(x1 - x0) <= rtol:
            break
        f1 = mismatch(x1)
    return math.exp(x1)
