"""Race: physval's rods against PyElastica and MuJoCo on the cantilever, in one run.

Prints, for Γ = 10 and 100 and n = 50 and 200 elements:

1. time-to-result (wall time of one case to the solver's own convergence criterion; for the
   dynamic peers also the wall time after which the tip stayed within 1e-3 L of its final
   position) and the H/L, W/L errors against the exact master curve, for ``kirchhoff-rod``,
   ``discrete-elastic-rod``, ``pyelastica`` and ``mujoco`` (clamp="centred");
2. the ratio at matched accuracy: the coarsest ``kirchhoff-rod`` resolution whose error
   max(|ΔH/L|, |ΔW/L|) is at most the peer's, and the peer's time over that solve's time;
3. the clamp placement of both peers at n = 50 (inside vs centred);
4. the reduced rod's time against resolution (Newton steps and time per step).

The sample is a round rod (d = 16.4 mm, E = 1 GPa, ρ = 1100 kg/m³, ν = 0.4; L/d ≈ 150 at
Γ = 10, so its real stretch, which PyElastica models, stays ~1e-5). Explicit stepping costs
~ (L/r_g) n steps, so a thinner sample is much slower for PyElastica and no slower for the
others. Times below 1 s are medians of three. Peers missing from the environment are skipped.

Run on demand: ``python benchmarks/bench_race.py [--quick] [--skip NAME ...]``
(``--quick``: n = 50 only).
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import time

import numpy as np
import pandas as pd

from physval_data.reference.elastica import master_curve
from physval_data.registry import registry
from solvers.kirchhoff_rod import solve_planar_cantilever
from solvers.peers import section_of

GAMMAS = (10.0, 100.0)
RESOLUTIONS = (50, 200)
SAMPLE = {"diameter": 16.4e-3, "young_modulus": 1e9, "density": 1100.0, "poisson_ratio": 0.4}
MATCH_GRID = (2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 20, 24, 28, 32, 40, 48, 56, 64, 80, 96, 112,
              128, 160, 192, 256, 320, 384, 512, 640, 768, 1024, 1280, 1536, 2048)


def case(gamma: float) -> pd.DataFrame:
    """The one-row sweep of the sample at this Γ."""
    d, E, rho = SAMPLE["diameter"], SAMPLE["young_modulus"], SAMPLE["density"]
    B, mu, g = E * np.pi * d**4 / 64, rho * np.pi * d**2 / 4, 9.80665
    L = (gamma * B / (mu * g)) ** (1 / 3)
    return pd.DataFrame({
        "point": [0], "sample_id": "race-rod", "cross_section": "circle", "length": [L],
        "thickness": np.nan, "width": np.nan, "diameter": d, "density": rho,
        "young_modulus": E, "poisson_ratio": SAMPLE["poisson_ratio"], "natural_curvature": 0.0,
        "gravity": g, "bending_rigidity": B, "mass_per_length": mu, "gamma": [gamma],
    })


def timed(function, repeat: int = 3):
    """Run ``function``; medians of ``repeat`` runs when one takes under a second."""
    start = time.perf_counter()
    result = function()
    times = [time.perf_counter() - start]
    if times[0] < 1.0:
        for _ in range(repeat - 1):
            start = time.perf_counter()
            result = function()
            times.append(time.perf_counter() - start)
    return result, statistics.median(times)


def errors(gamma: float, H_over_L: float, W_over_L: float) -> tuple[float, float]:
    reference = master_curve([gamma])
    return H_over_L - float(reference.H_over_L[0]), W_over_L - float(reference.W_over_L[0])


def run_builtin(name: str, gamma: float, n: int) -> dict:
    solver = registry().get(name)
    key = "n_elements" if name == "kirchhoff-rod" else "n_vertices"
    value = n if key == "n_elements" else n + 1  # the same number of elements (edges)
    ds, wall = timed(lambda: solver.run("cantilever", case(gamma), **{key: value}))
    dH, dW = errors(gamma, float(ds["H_over_L"][0]), float(ds["W_over_L"][0]))
    return {"solver": name, "gamma": gamma, "n": n, "wall": wall, "wall_1e-3": np.nan,
            "dH": dH, "dW": dW, "strain": np.nan, "steps": np.nan}


def run_peer(name: str, gamma: float, n: int, clamp: str = "centred") -> dict:
    module = importlib.import_module(f"solvers.peers.{name}")
    row = case(gamma).iloc[0]
    L = float(row["length"])
    solution, wall = timed(lambda: module.simulate_cantilever(
        L, section_of(row), n, clamp=clamp, gravity=float(row["gravity"])))
    dH, dW = errors(gamma, solution.H / L, solution.W / L)
    return {"solver": name if clamp == "centred" else f"{name}[{clamp}]", "gamma": gamma,
            "n": n, "wall": wall, "wall_1e-3": solution.wall_time_to(1e-3, L), "dH": dH,
            "dW": dW, "strain": solution.max_strain, "steps": solution.steps}


def matched_kirchhoff(gamma: float, target: float) -> tuple[int, float, float]:
    """Coarsest kirchhoff-rod n with max error <= target: (n, its error, its time)."""
    row = case(gamma).iloc[0]
    for n in MATCH_GRID:
        sol, wall = timed(lambda n=n: solve_planar_cantilever(
            float(row["length"]), float(row["bending_rigidity"]),
            float(row["mass_per_length"]), n))
        L = float(row["length"])
        err = max(abs(e) for e in errors(gamma, sol.H / L, sol.W / L))
        if err <= target:
            return n, err, wall
    return -1, np.nan, np.nan


def available(name: str) -> bool:
    try:
        importlib.import_module(f"solvers.peers.{name}")
    except ImportError as exc:
        print(f"# {name}: skipped ({exc})")
        return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="n = 50 only")
    parser.add_argument("--skip", nargs="*", default=[], help="solvers to leave out")
    args = parser.parse_args()
    resolutions = RESOLUTIONS[:1] if args.quick else RESOLUTIONS
    peers = [p for p in ("mujoco", "pyelastica") if p not in args.skip and available(p)]
    builtins = [b for b in ("kirchhoff-rod", "discrete-elastic-rod") if b not in args.skip]
    for gamma in GAMMAS:
        row = case(gamma).iloc[0]
        print(f"# Γ = {gamma:g}: L = {row['length']:.3f} m, L/d = "
              f"{row['length'] / row['diameter']:.0f}")

    rows = []
    for gamma in GAMMAS:
        for n in resolutions:
            rows += [run_builtin(b, gamma, n) for b in builtins]
            rows += [run_peer(p, gamma, n) for p in peers]
    table = pd.DataFrame(rows)
    print("\n## 1. time to result and error vs the master curve (clamp centred)")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))

    print("\n## 2. ratio at matched accuracy (vs kirchhoff-rod at the coarsest n as accurate)")
    for record in rows:
        if record["solver"] == "kirchhoff-rod":
            continue
        target = max(abs(record["dH"]), abs(record["dW"]))
        n_k, err_k, wall_k = matched_kirchhoff(record["gamma"], target)
        if n_k < 0:
            print(f"{record['solver']:<22} Γ={record['gamma']:<5g} n={record['n']:<4} error "
                  f"{target:.2e}: kirchhoff-rod does not reach it up to n={MATCH_GRID[-1]}")
            continue
        print(f"{record['solver']:<22} Γ={record['gamma']:<5g} n={record['n']:<4} error "
              f"{target:.2e} in {record['wall']:.3g} s; kirchhoff-rod n={n_k} error {err_k:.2e} "
              f"in {wall_k * 1e3:.2f} ms: ratio {record['wall'] / wall_k:,.0f}")

    print("\n## 3. clamp placement of the peers, n = 50 (H/L error)")
    for p in peers:
        for gamma in GAMMAS:
            inside = run_peer(p, gamma, 50, clamp="inside")
            centred = next(r for r in rows if r["solver"] == p and r["gamma"] == gamma
                           and r["n"] == 50)
            print(f"{p:<11} Γ={gamma:<5g} inside {inside['dH']:+.3e} (n·ΔH/L = "
                  f"{50 * inside['dH']:+.3f})   centred {centred['dH']:+.3e} (n²·ΔH/L = "
                  f"{2500 * centred['dH']:+.2f})")

    print("\n## 4. kirchhoff-rod time against resolution (Γ = 100)")
    row = case(100.0).iloc[0]
    previous = None
    for n in (25, 50, 100, 200, 400, 800, 1600, 3200):
        sol, wall = timed(lambda n=n: solve_planar_cantilever(
            float(row["length"]), float(row["bending_rigidity"]),
            float(row["mass_per_length"]), n), repeat=5)
        per_step = wall / sol.iterations
        slope = "" if previous is None else f"  (x{per_step / previous:.2f} per step)"
        print(f"n={n:<5} {sol.iterations:3d} Newton steps  {wall * 1e3:8.2f} ms  "
              f"{per_step * 1e6:8.1f} µs/step{slope}")
        previous = per_step


if __name__ == "__main__":
    main()
