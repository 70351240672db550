"""Initial guess for the Newton solve: the plate bent isometrically onto an elastica.

Newton's method on a nearly inextensible plate converges only from a guess whose shape is
accurate to about h/L: a linearised bending step stretches the stiff membrane at second order.
Starting from the flat plate it then crawls (thousands of damped steps). The predictor maps the
flat mesh isometrically (cylindrical bending, no membrane strain) onto the planar elastica
``θ'' = −Γ* (1 − s) cos θ``, ``θ(0) = 0``, ``θ'(1) = 0`` with ``Γ* = Γ / s_mesh``, where
``s_mesh`` is the discrete bending energy of the mesh bent into a shallow cylinder divided by
the continuum value ``½ D κ² × area`` (the model's effective stiffness on this mesh). It only
seeds Newton: the returned equilibrium is the discrete model's own, to the Newton tolerance.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_trapezoid, solve_bvp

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
    # linear solution as the first guess, then continuation in Γ
    th = np.vstack([gamma * (s**3 / 6 - s**2 / 2 + s / 2), gamma * (s**2 / 2 - s + 0.5)])
    th = np.clip(th, -np.pi / 2, np.pi / 2)
    levels = [gamma] if gamma <= 5.0 else list(np.geomspace(5.0, gamma, 1 + int(np.log10(gamma))))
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
