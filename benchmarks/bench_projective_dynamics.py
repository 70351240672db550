"""Benchmark: ``projective-dynamics`` on the bundled cantilever campaign; its weaknesses.

Prints (1) the wall time of one default sweep of the bundled campaign and its ratio to the
exact master curve on the same points in the same run (the baseline), with the number of points
flagged unconverged; (2) the iteration table: error of the stationary state against the exact
elastica and the PD energy's Newton correction, for several iterations per step (static
criterion 2 off, so the bias shows); (3) the bending table: error of the PD energy's equilibrium
(Newton on the PD energy) against the exact elastica over Γ, per resolution, with stiff and
with the solver's soft strain constraints.
``--plate`` adds ``projective-dynamics-plate``: (4) the default sweep of the bundled cantilever
campaign (seconds, ratio to the master curve, converged points, grade); (5) quasi-static
iterations needed for the residual test per Γ and mesh, and the dynamic variant's flagged
bias; (6) the plate's large-Γ error against the elastica of its own small-Γ rigidity (the
linearised bending plus the soft membrane's stretch); (7) convergence under refinement of the
cantilever H/L and of the lateral threshold; (8) the lateral threshold from brute-force growth of
a perturbation over N iterations against the Lanczos threshold.
``--rod3d`` (alone): ``projective-dynamics`` on the bundled lateral campaign (3D Cosserat PD
rod, threshold-only; seconds, grade) and its Γ*_c under refinement against ``kirchhoff-rod-3d``.

Run on demand: ``python benchmarks/bench_projective_dynamics.py [--tables] [--plate] [--rod3d]``.
"""

from __future__ import annotations

import sys
import tempfile
import time

import numpy as np

from physval_data.ingest import ingest_campaign
from physval_data.protocols.cantilever import reduce as cantilever
from physval_data.reference.elastica import master_curve
from physval_data.registry import registry
from physval_data.store import Store
from solvers.pd_rod import build_rod, energy_minimum
from solvers.projective_dynamics import STRETCH_RATIO, simulate_cantilevers

CAMPAIGN = "experiments/cantilever/synthetic-pet-acetate-vps"
LATERAL_CAMPAIGN = "experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates"
G = 9.80665


def sweep() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(tmp)
        measured = store.get(ingest_campaign(CAMPAIGN, store).put.id)
    inputs = cantilever.sweep_inputs(measured)
    start = time.perf_counter()
    for _ in range(20):
        master_curve(inputs["gamma"].to_numpy())
    baseline = (time.perf_counter() - start) / 20
    solver = registry().get("projective-dynamics")
    variant = solver.resolve_variant()
    start = time.perf_counter()
    ds = solver.run("cantilever", inputs, **variant)
    elapsed = time.perf_counter() - start
    ref = master_curve(inputs["gamma"].to_numpy())
    err = np.nanmax(np.abs(ds["H_over_L"].to_numpy() - ref.H_over_L))
    print(f"{len(inputs)} points, {variant}: {elapsed:.2f} s (x{elapsed / baseline:,.0f} the"
          f" master curve's {baseline * 1e3:.2f} ms); converged"
          f" {int(ds['converged'].sum())}/{len(inputs)}; max |H/L error| {err:.2e}")


def tables() -> None:
    gammas = np.array([1.0, 10.0, 100.0, 1000.0])
    ref = master_curve(gammas)
    print("iterations per step (n = 50, h = 0.25 T): H/L - elastica, Newton correction / L")
    for k in (10, 30, 100, 300, 1000):
        res = simulate_cantilevers(np.ones(4), 1.0, gammas / G, 50, iterations=k,
                                   time_step=0.25, static_tol=None, max_steps=5000)
        cells = [f"{r.H - h:+.1e}, {r.static_correction:.1e} ({r.steps} steps)"
                 if not isinstance(r, Exception) else "not stationary"
                 for r, h in zip(res, ref.H_over_L, strict=True)]
        print(f"  k={k:<5}", "  ".join(cells))
    gammas = np.array([1.0, 10.0, 100.0, 1000.0, 10000.0])
    ref = master_curve(gammas)
    print("PD energy equilibrium - elastica: stiff strain (EA = 1e8 max(1, Γ) B/L²) / soft")
    for n in (20, 40, 80, 160):
        res = simulate_cantilevers(np.ones(gammas.size), 1.0, gammas / G, n, iterations=100,
                                   time_step=0.25, static_tol=None)
        cells = []
        for gamma, r, h in zip(gammas, res, ref.H_over_L, strict=True):
            y = r.positions
            for ratio in (1e3, 1e4, 1e5, 1e6, 1e7, 1e8):  # continuation in the stiffness
                y = energy_minimum(y, build_rod(1.0, 1.0, ratio * max(1.0, gamma), gamma / G, n))
            soft = energy_minimum(r.positions, build_rod(
                1.0, 1.0, STRETCH_RATIO * max(1.0, gamma), gamma / G, n))
            cells.append(f"{-y[-1, 1] - h:+.2e}/{-soft[-1, 1] - h:+.2e}")
        print(f"  n={n:<4}", "  ".join(cells))


def plate_sweep() -> None:
    from physval_data.scoring import grade

    with tempfile.TemporaryDirectory() as tmp:
        store = Store(tmp)
        measured = store.get(ingest_campaign(CAMPAIGN, store).put.id)
    inputs = cantilever.sweep_inputs(measured)
    start = time.perf_counter()
    master_curve(inputs["gamma"].to_numpy())
    baseline = time.perf_counter() - start
    solver = registry().get("projective-dynamics-plate")
    start = time.perf_counter()
    ds = solver.run("cantilever", inputs, **solver.resolve_variant())
    elapsed = time.perf_counter() - start
    score = grade(measured, ds)
    print(f"plate: {len(inputs)} points: {elapsed:.1f} s (x{elapsed / baseline:,.0f} the master"
          f" curve); converged {int(ds['converged'].sum())}; grade {score.attrs.get('grade')}"
          f" (P(pass) {score.attrs.get('p_pass')})")


def _unit_cantilever(gamma, mesh_x, **kw):
    from solvers.pd_plate_relax import cantilever_plate

    # a plate with D = 1 N m, L = 1 m, w = 0.4125 m: rho h = gamma / g
    h, nu = 1e-3, 0.0
    young = 12.0 / h**3
    return cantilever_plate(1.0, 0.4125, h, gamma / (G * h), young, nu, mesh_x=mesh_x, **kw)


def plate_tables() -> None:
    import math

    from physval_data.errors import ConvergenceError
    from solvers.pd_plate_lateral import growth_rate, lateral_threshold

    gammas = (1.0, 10.0, 100.0, 1000.0)
    ref = master_curve(np.array(gammas)).H_over_L
    print("plate: quasi-static iterations to residual 1e-5 (and seconds)")
    results = {}
    for mesh_x in (10, 20, 40):
        cells = []
        for gamma in gammas:
            start = time.perf_counter()
            try:
                s = _unit_cantilever(gamma, mesh_x, iterations=50, time_step=math.inf,
                                     max_steps=2000)
                results[mesh_x, gamma] = s.H
                cells.append(f"{s.state.iterations} ({time.perf_counter() - start:.1f} s,"
                             f" strain {s.state.max_strain:.1e})")
            except ConvergenceError:
                cells.append("not static in 1e5")
        print(f"  mesh_x={mesh_x:<3}", "  ".join(cells))
    print("plate: H/L per mesh_x, observed order of successive differences")
    for gamma, h_ref in zip(gammas, ref, strict=True):
        hs = [results.get((m, gamma), np.nan) for m in (10, 20, 40)]
        order = math.log2(abs(hs[0] - hs[1]) / abs(hs[1] - hs[2]))
        print(f"  Gamma={gamma:<6g} H/L {hs[0]:.5f} {hs[1]:.5f} {hs[2]:.5f}  order {order:.2f}"
              f"  elastica {h_ref:.5f}")
    print("plate: dynamic variant (h = T): residual after stationarity")
    for k in (10, 50, 200):
        try:
            s = _unit_cantilever(10.0, 10, iterations=k, time_step=1.0, max_steps=20000 // k)
            print(f"  iterations={k}: static, residual {s.state.residual:.1e}")
        except ConvergenceError as exc:
            print(f"  iterations={k}: flagged ({exc})")
    print("plate: large-Gamma error against the elastica of its own small-Gamma rigidity")
    for mesh_x in (10, 20, 40):
        b = _unit_cantilever(0.01, mesh_x, iterations=50, time_step=math.inf,
                             max_steps=2000).H / (0.01 / 8)  # = D w / B_pd
        eff = master_curve(np.array(gammas) * b).H_over_L
        cells = [f"{results[mesh_x, g] - e:+.2e}" for g, e in zip(gammas, eff, strict=True)
                 if (mesh_x, g) in results]
        print(f"  mesh_x={mesh_x:<3} Dw/B_pd={b:.4f}", "  ".join(cells))
    print("lateral: Gamma*_c at w/L = 0.4 per mesh_x (Lanczos on the iteration's lateral modes)")
    for mesh_x in (10, 20, 40):
        start = time.perf_counter()
        print(f"  mesh_x={mesh_x}: {lateral_threshold(0.4, mesh_x=mesh_x, guess=25.0):.4f}"
              f" ({time.perf_counter() - start:.1f} s)")
    print("lateral: brute-force growth rate of a perturbation (w/L = 0.1, mesh_x = 20;"
          " Lanczos threshold 24.77)")
    for iterations in (4000, 16000):
        cells = [f"{g}: {growth_rate(0.1, g, mesh_x=20, iterations=iterations):+.2e}"
                 for g in (8.0, 12.0, 20.0, 28.0)]
        print(f"  N={iterations}", "  ".join(cells))


def rod3d() -> None:
    """The 3D Cosserat PD rod on lateral buckling: the bundled campaign's sweep and grade, and
    Γ*_c under refinement against ``kirchhoff-rod-3d`` (model "rod") on the same inputs."""
    from physval_data.protocols.lateral_buckling import reduce as lateral
    from physval_data.reference.rod3d_stability import lateral_buckling_threshold
    from solvers.pd_rod3d import STRONG_RATIO_CAP, lateral_threshold

    with tempfile.TemporaryDirectory() as tmp:
        store = Store(tmp)
        measured = store.get(ingest_campaign(LATERAL_CAMPAIGN, store).put.id)
    inputs = lateral.sweep_inputs(measured)
    solver = registry().get("projective-dynamics")
    start = time.perf_counter()
    ds = solver.run("lateral_buckling", inputs, **solver.resolve_variant())
    elapsed = time.perf_counter() - start
    score = lateral.grade(measured, ds)
    print(f"rod3d: {len(inputs)} points ({int(ds['applicable'].sum())} applicable):"
          f" {elapsed:.1f} s; converged {int(ds['converged'].sum())};"
          f" Gamma*_c {float(np.nanmax(ds['gamma_star_c'])):.5f}; L_c"
          f" {float(np.nanmax(ds['transition_length'])):.4f} m; grade"
          f" {score.attrs.get('grade')} (P(pass) {score.attrs.get('p_pass')})")
    ratio = 1.3
    for n in (30, 60, 120):
        value = lateral_buckling_threshold(n, torsion_ratio=ratio, strong_ratio=STRONG_RATIO_CAP)
        print(f"  kirchhoff-rod-3d n={n}: {value:.6f}")
    previous = None
    for n in (10, 20, 40, 80):
        start = time.perf_counter()
        value = lateral_threshold(n, ratio)
        note = "" if previous is None else f" (difference {previous - value:.2e})"
        print(f"  PD rod n={n}: {value:.6f}{note} ({time.perf_counter() - start:.1f} s)")
        previous = value


if __name__ == "__main__":
    if "--rod3d" in sys.argv[1:]:
        rod3d()
        sys.exit(0)
    if "--plate" in sys.argv[1:]:
        plate_sweep()
        plate_tables()
    else:
        sweep()
    if "--tables" in sys.argv[1:]:
        tables()
