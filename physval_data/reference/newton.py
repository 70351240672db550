"""Damped Newton building blocks shared by the reference rods and the built-in rod solvers.

Banded Cholesky with a diagonal shift (the smallest shift making the Hessian positive definite),
an Armijo backtracking line search, a capped Newton step of a bordered system (the stick-slip
reference and the friction solvers), and graded element meshes over the unit interval.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from physval_data.errors import ConvergenceError

__all__ = ["NewtonFailure", "armijo", "armijo_energy", "capped_newton_step", "cholesky_or_none",
           "mesh_nodes", "solve_shifted"]


class NewtonFailure(Exception):
    """One Newton run did not converge (the caller may retry with continuation)."""


def cholesky_or_none(ab: NDArray[np.float64], tau: float) -> NDArray[np.float64] | None:
    shifted = ab.copy()
    shifted[-1] += tau
    try:
        return scipy.linalg.cholesky_banded(shifted, lower=False, check_finite=False)
    except np.linalg.LinAlgError:
        return None


def solve_shifted(
    ab: NDArray[np.float64], g: NDArray[np.float64], beta: float
) -> NDArray[np.float64]:
    """Solve (H + tau I) p = -g with the smallest tau in {0, beta, 2 beta, ...} making it SPD."""
    tau = 0.0
    for _ in range(80):
        factor = cholesky_or_none(ab, tau)
        if factor is not None:
            return -scipy.linalg.cho_solve_banded((factor, False), g, check_finite=False)
        tau = max(2.0 * tau, beta)
    raise NewtonFailure("no positive shift made the Hessian positive definite")


def armijo(
    energy: Callable[[NDArray[np.float64]], float],
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    decrease: Callable[[float], float],
) -> NDArray[np.float64]:
    """Backtrack ``x + t p`` (t = 1, 1/2, ...) until ``E <= E(x) - decrease(t)``."""
    return armijo_energy(energy, x, p, decrease)[0]


def armijo_energy(
    energy: Callable[[NDArray[np.float64]], float],
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    decrease: Callable[[float], float],
    e0: float | None = None,
) -> tuple[NDArray[np.float64], float]:
    """:func:`armijo`, also returning the energy at the accepted point; ``e0`` is ``E(x)`` when
    the caller has it (the accepted energy of the previous search: one evaluation fewer)."""
    if e0 is None:
        e0 = energy(x)
    step = 1.0
    while step >= 1e-12:
        x_try = x + step * p
        e_try = energy(x_try)
        if np.isfinite(e_try) and e_try <= e0 - decrease(step):
            return x_try, e_try
        step *= 0.5
    raise NewtonFailure("line search failed")


def mesh_nodes(n_elements: int, grading: float = 1.0) -> NDArray[np.float64]:
    """Node arclengths over L, ``(j / n)^grading`` for j = 0..n, shape (n+1,). [-]"""
    if not grading >= 1.0:
        raise ValueError(f"mesh grading must be >= 1, got {grading}")
    xi = np.arange(n_elements + 1) / n_elements
    nodes = xi**grading
    nodes[-1] = 1.0
    return nodes


def capped_newton_step(jacobian: np.ndarray, residual: np.ndarray, n_angles: int,
                       max_step: float, label: str) -> np.ndarray:
    """Newton step of a bordered system (angles first, then multipliers), its angle part
    scaled down to at most ``max_step``; a singular or non-finite step is a ConvergenceError.

    Parameters
    ----------
    jacobian : numpy.ndarray
        Square Jacobian of the residual.
    residual : numpy.ndarray
        Residual at the current iterate.
    n_angles : int
        Number of leading unknowns that are nodal angles (the capped part). [-]
    max_step : float
        Largest change of any angle in one step. [rad]
    label : str
        What is being solved, for the error message.

    Returns
    -------
    numpy.ndarray
        The (possibly scaled) step.
    """
    try:
        step = np.linalg.solve(jacobian, -residual)
    except np.linalg.LinAlgError as exc:
        raise ConvergenceError(f"{label}: singular Newton system ({exc})") from exc
    biggest = float(np.max(np.abs(step[:n_angles])))
    if not np.isfinite(biggest):
        raise ConvergenceError(f"{label}: non-finite Newton step")
    if biggest > max_step:
        step *= max_step / biggest
    return step
