"""Compiled (numba) kernel of ``projective-dynamics``' cantilever run
(:func:`solvers.projective_dynamics.simulate_cantilevers`).

Each time step of that solver runs ``iterations`` (300 in the report) local/global iterations
on a chain of n = 10..100 vertices; its numpy path runs them as array expressions over all
cases of a sweep at once, and spends most of its time in the overhead of the numpy calls on
these small arrays. :func:`run_case` runs one case's whole time stepping compiled, the
stationarity test (criterion 1) included, with the same formulas in the same order as
:meth:`solvers.projective_dynamics._Batch.step` and the time loop of
:func:`~solvers.projective_dynamics.simulate_cantilevers`:

* the local step: strain projections ``Δ e / |e|`` of every edge and, on a naturally curved
  rod, the bending projections of :func:`solvers.pd_rod.projections` (the rest Laplacian's
  length along the current Laplacian, or along the normal of the current edges where the
  Laplacian is 0);
* the global step: the product with the inverse global matrix, written as a loop (numpy calls
  BLAS there, which sums in another order, so results agree to round-off, not bit for bit).

Compiled with numpy's error model: a zero-length edge gives NaN, as in numpy (then never
stationary), not an exception.

Criterion 2 (the Newton correction of the PD energy) stays in numpy, once per case
(:func:`solvers.projective_dynamics._finish`). The switch: with numba unimportable,
``PHYSVAL_NUMBA=0`` or :func:`set_enabled` (False) the solver runs its numpy path. Compiled on
first use and cached (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np

from physval_data._numba import AVAILABLE, KernelSwitch, njit

__all__ = ["AVAILABLE", "enabled", "local_global", "run_case", "run_cases", "set_enabled"]

_switch = KernelSwitch()
enabled = _switch.enabled
set_enabled = _switch.set_enabled

_CLAMPED = 2  # as solvers.pd_rod.CLAMPED


@njit(cache=True, error_model="numpy")
def local_global(s: np.ndarray, inertia: np.ndarray, inverse: np.ndarray,
                 clamp_terms: np.ndarray, stretch: float, bend: float, rest: float,
                 radius: float, iterations: int) -> np.ndarray:
    """``iterations`` local/global iterations from ``s`` (one case of
    :meth:`solvers.projective_dynamics._Batch.step`).

    Parameters
    ----------
    s : numpy.ndarray
        Inertial prediction ``q + h v + h² M⁻¹ f`` with the clamped vertices set, (n, 2). [m]
    inertia : numpy.ndarray
        ``m / h²`` per vertex, (n,). [kg/s²]
    inverse : numpy.ndarray
        Inverse of the global matrix on the free vertices, (n − 2, n − 2). [m/N]
    clamp_terms : numpy.ndarray
        The global matrix's coupling to the clamped vertices, (n − 2, 2). [N]
    stretch, bend : float
        Weights of the strain and bending constraints. [N/m]
    rest : float
        Rest edge length Δ. [m]
    radius : float
        Length of the rest Laplacian, signed like κ̄ (0: straight rest shape). [m]
    iterations : int
        Local/global iterations (≥ 1).

    Returns
    -------
    numpy.ndarray
        The positions after the iterations, (n, 2). [m]
    """
    n = s.shape[0]
    m = n - _CLAMPED
    y = s.copy()
    inertial = np.empty((n, 2))
    for i in range(n):
        for c in range(2):
            inertial[i, c] = inertia[i] * s[i, c]
    edges = np.empty((n - 1, 2))
    bends = np.zeros((n - 2, 2))
    rhs = np.empty((n, 2))
    free = np.empty((m, 2))
    transposed = np.ascontiguousarray(inverse.T)
    x0 = np.empty(m)
    x1 = np.empty(m)
    size = abs(radius)
    sign = 0.0 if radius == 0.0 else math.copysign(1.0, radius)
    for _ in range(iterations):
        for j in range(n - 1):
            ex = y[j + 1, 0] - y[j, 0]
            ez = y[j + 1, 1] - y[j, 1]
            norm = math.sqrt(ex * ex + ez * ez)
            edges[j, 0] = rest * ex / norm
            edges[j, 1] = rest * ez / norm
        for i in range(n):
            rhs[i, 0] = inertial[i, 0]
            rhs[i, 1] = inertial[i, 1]
        for j in range(n - 1):  # the order of the numpy path: all "-=", then all "+="
            rhs[j, 0] -= stretch * edges[j, 0]
            rhs[j, 1] -= stretch * edges[j, 1]
        for j in range(n - 1):
            rhs[j + 1, 0] += stretch * edges[j, 0]
            rhs[j + 1, 1] += stretch * edges[j, 1]
        if radius != 0.0:
            for i in range(n - 2):
                dx = y[i, 0] - 2.0 * y[i + 1, 0] + y[i + 2, 0]
                dz = y[i, 1] - 2.0 * y[i + 1, 1] + y[i + 2, 1]
                norm = math.sqrt(dx * dx + dz * dz)
                if norm > 0.0:
                    bends[i, 0] = size * (dx / norm)
                    bends[i, 1] = size * (dz / norm)
                else:  # solvers.pd_rod._bend_fallback: the normal of the current edges
                    tx = (y[i + 1, 0] - y[i, 0]) + (y[i + 2, 0] - y[i + 1, 0])
                    tz = (y[i + 1, 1] - y[i, 1]) + (y[i + 2, 1] - y[i + 1, 1])
                    length = max(math.sqrt(tx * tx + tz * tz), 1e-300)
                    bends[i, 0] = size * (sign * -(tz / length))
                    bends[i, 1] = size * (sign * (tx / length))
            twice = 2.0 * bend
            for i in range(n - 2):
                rhs[i, 0] += bend * bends[i, 0]
                rhs[i, 1] += bend * bends[i, 1]
            for i in range(n - 2):
                rhs[i + 1, 0] -= twice * bends[i, 0]
                rhs[i + 1, 1] -= twice * bends[i, 1]
            for i in range(n - 2):
                rhs[i + 2, 0] += bend * bends[i, 0]
                rhs[i + 2, 1] += bend * bends[i, 1]
        for i in range(m):
            free[i, 0] = rhs[i + _CLAMPED, 0] - clamp_terms[i, 0]
            free[i, 1] = rhs[i + _CLAMPED, 1] - clamp_terms[i, 1]
        for i in range(m):
            x0[i] = 0.0
            x1[i] = 0.0
        for j in range(m):  # row i sums over j in ascending order; the inner loop vectorises
            f0 = free[j, 0]
            f1 = free[j, 1]
            for i in range(m):
                x0[i] += transposed[j, i] * f0
                x1[i] += transposed[j, i] * f1
        for i in range(m):
            y[i + _CLAMPED, 0] = x0[i]
            y[i + _CLAMPED, 1] = x1[i]
    return y


@njit(cache=True, error_model="numpy")
def run_case(q0: np.ndarray, kick: np.ndarray, clamp: np.ndarray, inertia: np.ndarray,
             inverse: np.ndarray, clamp_terms: np.ndarray, stretch: float, bend: float,
             rest: float, radius: float, h: float, iterations: int, lag: int,
             threshold: float, max_steps: int) -> tuple[np.ndarray, int, bool]:
    """One case's time stepping until its free end is stationary (criterion 1), as the time
    loop of :func:`solvers.projective_dynamics.simulate_cantilevers`.

    Parameters
    ----------
    q0 : numpy.ndarray
        Start positions (at rest), (n, 2). [m]
    kick : numpy.ndarray
        ``h² f / m`` per vertex, (n, 2). [m]
    clamp : numpy.ndarray
        Positions of the two clamped vertices, (2, 2). [m]
    inertia, inverse, clamp_terms, stretch, bend, rest, radius, iterations
        As :func:`local_global`.
    h : float
        Time step. [s]
    lag : int
        Steps per time scale T (the stationarity window). [-]
    threshold : float
        ``tol · L``: the free end's motion over ``lag`` steps below which it is stationary.
        [m]
    max_steps : int
        Maximum number of time steps.

    Returns
    -------
    q, steps, stationary
        Positions (n, 2) [m] at the last step, steps taken, and whether criterion 1 held
        (False: ``max_steps`` steps without it).
    """
    n = q0.shape[0]
    q = q0.copy()
    v = np.zeros((n, 2))
    s = np.empty((n, 2))
    tips = np.empty((lag + 1, 2))
    tips[0, 0] = q[n - 1, 0]
    tips[0, 1] = q[n - 1, 1]
    for step in range(1, max_steps + 1):
        for i in range(n):
            for c in range(2):
                s[i, c] = q[i, c] + h * v[i, c] + kick[i, c]
        for i in range(_CLAMPED):
            s[i, 0] = clamp[i, 0]
            s[i, 1] = clamp[i, 1]
        new = local_global(s, inertia, inverse, clamp_terms, stretch, bend, rest, radius,
                           iterations)
        for i in range(n):
            for c in range(2):
                v[i, c] = (new[i, c] - q[i, c]) / h
        q = new
        slot = step % (lag + 1)
        tips[slot, 0] = q[n - 1, 0]
        tips[slot, 1] = q[n - 1, 1]
        if step <= lag:
            continue
        back = (step - lag) % (lag + 1)
        dx = tips[slot, 0] - tips[back, 0]
        dz = tips[slot, 1] - tips[back, 1]
        if math.sqrt(dx * dx + dz * dz) < threshold:
            return q, step, True
    return q, max_steps, False


def run_cases(batch, q: np.ndarray, kick: np.ndarray, clamp: np.ndarray, h: np.ndarray,
              iterations: int, lag: int, thresholds: np.ndarray,
              max_steps: int) -> list[tuple[np.ndarray, int, bool]]:
    """:func:`run_case` on every case of a :class:`solvers.projective_dynamics._Batch`.

    Parameters
    ----------
    batch : solvers.projective_dynamics._Batch
        The cases' global matrices and weights.
    q, kick : numpy.ndarray
        Start positions and ``h² f / m`` per case, (P, n, 2). [m]
    clamp : numpy.ndarray
        Clamped vertices per case, (P, 2, 2). [m]
    h : numpy.ndarray
        Time step per case, (P,). [s]
    iterations, lag, max_steps : int
        As :func:`run_case`.
    thresholds : numpy.ndarray
        ``tol · L`` per case, (P,). [m]

    Returns
    -------
    list
        Per case ``(q, steps, stationary)`` of :func:`run_case`.
    """
    out = []
    for k in range(q.shape[0]):
        out.append(run_case(
            np.ascontiguousarray(q[k]), np.ascontiguousarray(kick[k]),
            np.ascontiguousarray(clamp[k]), np.ascontiguousarray(batch.inertia[k, :, 0]),
            np.ascontiguousarray(batch.inverse[k]), np.ascontiguousarray(batch.clamp_terms[k]),
            float(batch.stretch[k, 0, 0]), float(batch.bend[k, 0, 0]),
            float(batch.rest[k, 0, 0]), float(batch.radius[k]), float(h[k]), int(iterations),
            int(lag), float(thresholds[k]), int(max_steps)))
    return out
