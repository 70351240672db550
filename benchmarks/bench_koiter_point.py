"""Benchmark: one ``koiter-shell`` cantilever point (Γ 1005.65 or ``--gamma G``, ν 0.4,
w = 0.4125 L) at
``--mesh-x N`` (default 30): CPU of the solve and, by cProfile (process time), of the bending
Hessian, gradient, energy and SuperLU within it. Prints H/L and W/L to 17 digits, to compare the
numpy path and the kernels. ``PHYSVAL_NUMBA=0`` times the numpy path. Run on demand:
``python benchmarks/bench_koiter_point.py [--mesh-x N] [--gamma G] [--no-profile]``.
"""

from __future__ import annotations

import cProfile
import pstats
import sys
import time

from solvers.discrete_shell.solve import gravito_bending
from solvers.koiter_shell.solve import simulate_cantilever_koiter

GAMMA, NU, H, RHO, E = 1005.65, 0.4, 1e-4, 1380.0, 5e9
PROFILED = ("koiter_hessian_blocks", "koiter_hessian", "koiter_gradient", "koiter_energy",
            "splu", "_face_gradient", "membrane_hessian_blocks", "_hessian", "_direction")


def _length(gamma: float) -> float:
    unit = gravito_bending(1.0, H, RHO, E, NU, 9.80665)
    return (gamma / unit) ** (1.0 / 3.0)


def main(mesh_x: int = 30, profile: bool = True, gamma: float = GAMMA) -> None:
    length = _length(gamma)

    def solve():
        return simulate_cantilever_koiter(length, 0.4125 * length, H, RHO, E, NU,
                                          mesh_x=mesh_x)

    simulate_cantilever_koiter(length, 0.4125 * length, H, RHO, E, NU, mesh_x=4)  # compile
    cpu = time.process_time()
    if profile:
        prof = cProfile.Profile(time.process_time)  # CPU, not wall, on a loaded machine
        sol = prof.runcall(solve)
    else:
        sol = solve()
    cpu = time.process_time() - cpu
    print(f"Gamma {sol.gamma:.2f}, mesh_x {mesh_x}: {cpu:.2f} s CPU, {sol.newton_iterations}"
          f" Newton iterations, H/L {sol.H / length:.17g}, W/L {sol.W / length:.17g}")
    if profile:
        stats = pstats.Stats(prof)
        for (_, _, name), row in stats.stats.items():
            if name in PROFILED:
                print(f"  {name}: {row[3]:.2f} s cumulative, {row[1]} calls")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[args.index("--mesh-x") + 1]) if "--mesh-x" in args else 30,
         "--no-profile" not in args,
         float(args[args.index("--gamma") + 1]) if "--gamma" in args else GAMMA)
