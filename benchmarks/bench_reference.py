"""Benchmark of the cantilever master-curve reference against a plain solve_bvp continuation.

Plain script (not a test): ``python benchmarks/bench_reference.py [--points 200]``. Times, in the
same run, :func:`physval_data.reference.elastica.master_curve` on a log-spaced curve of Γ and a
:func:`scipy.integrate.solve_bvp` continuation at tol 1e-10 over the same Γ (increasing order,
each solve warm-started from the previous one), then prints both times, their ratio and the
largest difference of H/L and W/L between the two.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_bvp

from physval_data.reference.elastica import master_curve


def bvp_master_curve(gammas: np.ndarray, tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Master curve by solve_bvp, continued in increasing Γ.

    State ``y = (θ, θ', x, z)`` on s ∈ [0, 1]: ``θ'' = −Γ (1 − s) cos θ``, ``x' = cos θ``,
    ``z' = sin θ``, with ``θ(0) = 0``, ``θ'(1) = 0``, ``x(0) = z(0) = 0``.

    Parameters
    ----------
    gammas : numpy.ndarray
        Increasing gravito-bending parameters Γ. [-]
    tol : float, optional
        solve_bvp tolerance. [-]

    Returns
    -------
    h_over_l, w_over_l : numpy.ndarray
        Drop and reach of the free end over L. [-]
    """
    h_over_l = np.empty(gammas.size)
    w_over_l = np.empty(gammas.size)
    s = np.linspace(0.0, 1.0, 101)
    y = np.vstack([np.zeros_like(s), np.zeros_like(s), s, np.zeros_like(s)])
    for i, gamma in enumerate(gammas):

        def rhs(s, y, gamma=gamma):
            return np.vstack([y[1], -gamma * (1.0 - s) * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])])

        def bc(ya, yb):
            return np.array([ya[0], yb[1], ya[2], ya[3]])

        sol = solve_bvp(rhs, bc, s, y, tol=tol, max_nodes=1_000_000)
        if not sol.success:
            raise RuntimeError(f"solve_bvp failed at Γ = {gamma:g}: {sol.message}")
        s, y = sol.x, sol.y
        w_over_l[i], h_over_l[i] = y[2, -1], y[3, -1]
    return h_over_l, w_over_l


def main() -> None:
    """Run the benchmark and print the timings and the largest difference."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200, help="points on the curve")
    parser.add_argument("--repeat", type=int, default=5, help="repeats of the fast method")
    args = parser.parse_args()
    gammas = np.logspace(-2, 4, args.points)

    master_curve(gammas[:3])  # warm the cached matrices
    best = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        fast = master_curve(gammas)
        best = min(best, time.perf_counter() - t0)

    t0 = time.perf_counter()
    h_bvp, w_bvp = bvp_master_curve(gammas)
    t_bvp = time.perf_counter() - t0

    dh = np.abs(fast.H_over_L - h_bvp)
    dw = np.abs(fast.W_over_L - w_bvp)
    print(f"{args.points} points, Γ in [1e-2, 1e4] (logspace)")
    print(f"spectral master_curve : {best * 1e3:9.2f} ms (best of {args.repeat})")
    print(f"solve_bvp continuation: {t_bvp * 1e3:9.2f} ms (tol 1e-10)")
    print(f"ratio                 : {t_bvp / best:9.1f} x")
    print(f"max |ΔH/L| = {dh.max():.2e} (at Γ = {gammas[dh.argmax()]:.4g})")
    print(f"max |ΔW/L| = {dw.max():.2e} (at Γ = {gammas[dw.argmax()]:.4g})")
    print(f"Newton iterations: max {fast.iterations.max()}, mean {fast.iterations.mean():.2f}")


if __name__ == "__main__":
    main()
