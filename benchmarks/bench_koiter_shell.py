"""Benchmark: ``koiter-shell`` sweeps on the bundled campaigns (target ≤ 2 min each) and its
lateral threshold against fe-plate (target: within 3 % at w/L 0.2, 0.4, 0.59).

Prints the wall and CPU time of one default cantilever sweep (every measured point of
``experiments/cantilever/synthetic-pet-acetate-vps``), of the same sweep at half the
resolution (the run u_num needs) and, as the baseline measured in the same run, of the
``discrete-shell`` default sweep, with the ratios; then the default lateral-buckling sweep of
``experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates`` (its half-resolution run
too); then Γ*_c (ν = 0.35) at the default ``mesh_x`` against fe-plate. Times on a loaded
machine are upper bounds: compare the CPU column. Run on demand:
``python benchmarks/bench_koiter_shell.py [--skip-lateral-sweep] [--mesh-x N]`` (``N`` in place
of the default ``mesh_x``, e.g. to time a raised default resolution).
"""

from __future__ import annotations

import sys
import tempfile
import time

from physval_data.ingest import ingest_campaign
from physval_data.protocols.cantilever import reduce as cantilever
from physval_data.protocols.lateral_buckling import reduce as lateral_buckling
from physval_data.protocols.lateral_buckling.fe_plate import gamma_star_c
from physval_data.registry import registry
from physval_data.store import Store

CANTILEVER = "experiments/cantilever/synthetic-pet-acetate-vps"
LATERAL = "experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates"
W_OVER_L = (0.2, 0.4, 0.59)


def _measured(folder: str):
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(tmp)
        return store.get(ingest_campaign(folder, store).put.id)


def _timed(name: str, protocol: str, inputs, **variant) -> tuple[float, float, int]:
    solver = registry().get(name)
    start, cpu = time.perf_counter(), time.process_time()
    ds = solver.run(protocol, inputs, **solver.resolve_variant(variant))
    return (time.perf_counter() - start, time.process_time() - cpu,
            int(ds["converged"].sum()))


def main(skip_lateral_sweep: bool = False, mesh_x: int | None = None) -> None:
    solver = registry().get("koiter-shell")
    default = int(solver.resolve_variant()["mesh_x"])
    mesh_x = default if mesh_x is None else int(mesh_x)
    inputs = cantilever.sweep_inputs(_measured(CANTILEVER))
    wall, cpu, n_base = _timed("discrete-shell", "cantilever", inputs)
    print(f"cantilever, {len(inputs)} points; baseline discrete-shell default: {wall:.1f} s"
          f" wall, {cpu:.1f} s CPU ({n_base} converged)")
    full = {} if mesh_x == default else {"mesh_x": mesh_x}
    for variant in (full, {"mesh_x": mesh_x // 2}):
        w, c, n_ok = _timed("koiter-shell", "cantilever", inputs, **variant)
        print(f"koiter-shell {variant or 'default'}: {w:.1f} s wall, {c:.1f} s CPU"
              f" (CPU x{c / cpu:.2f} baseline), converged {n_ok}")
    if not skip_lateral_sweep:
        inputs = lateral_buckling.sweep_inputs(_measured(LATERAL))
        for variant in (full, {"mesh_x": mesh_x // 2}):
            w, c, n_ok = _timed("koiter-shell", "lateral_buckling", inputs, **variant)
            print(f"lateral, {len(inputs)} points, koiter-shell {variant or 'default'}:"
                  f" {w:.1f} s wall, {c:.1f} s CPU, converged {n_ok}")
    from solvers.koiter_shell.lateral import lateral_threshold

    reference = gamma_star_c(list(W_OVER_L), 0.35)
    for wl, fe in zip(W_OVER_L, reference, strict=True):
        start = time.process_time()
        value = lateral_threshold(wl, 0.35, mesh_x=mesh_x)
        print(f"Gamma*_c w/L = {wl}: koiter-shell mesh_x {mesh_x} {value:.3f}, fe-plate"
              f" {fe:.3f}, {value / fe - 1.0:+.2%} ({time.process_time() - start:.1f} s CPU)")


if __name__ == "__main__":
    args = sys.argv[1:]
    main("--skip-lateral-sweep" in args,
         int(args[args.index("--mesh-x") + 1]) if "--mesh-x" in args else None)
