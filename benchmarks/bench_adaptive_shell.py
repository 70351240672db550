"""Benchmark: what adaptive remeshing costs (``adaptive-shell``) against its non-adaptive fix.

Two parts, run on demand: ``python benchmarks/bench_adaptive_shell.py [accuracy|sweep]``.

``accuracy``: PET strips (h = 0.25 mm, ν = 0.4, w = 0.4125 L) at Γ ∈ {0.1, 1, 10, 100, 1000};
for sizing N ∈ {5, 10, 20}: the adaptive H/L, W/L, vertex count and CPU seconds; the fixed
regular mesh at ``mesh_x = 2N`` (the adaptive mesh's finest spacing L/(2N) everywhere) and the
elastica master curve (physval_data.reference.elastica, another code); errors against both
and the observed orders log2(e_N / e_2N) of the worst error over Γ.

``sweep``: CPU and wall time of the default sweep of the bundled cantilever campaign, with the
``remesh=fixed`` variant and the ``discrete-shell`` default sweep as the baseline measured in
the same run (ratios printed; CPU time because the shared machine's wall time varies ×5).
"""

from __future__ import annotations

import math
import sys
import tempfile
import time

import numpy as np

from physval_data.reference.elastica import master_curve
from solvers.discrete_shell.adaptive import simulate_adaptive_plate
from solvers.discrete_shell.solve import gravito_bending

H, E, NU, RHO, G = 2.5e-4, 5e9, 0.4, 1380.0, 9.80665
WL = 0.4125
GAMMAS = (0.1, 1.0, 10.0, 100.0, 1000.0)
SIZINGS = (5, 10, 20)
CAMPAIGN = "experiments/cantilever/synthetic-pet-acetate-vps"


def _solve(gamma: float, **kw):
    length = (gamma / gravito_bending(1.0, H, RHO, E, NU, G)) ** (1.0 / 3.0)
    start = time.process_time()
    s = simulate_adaptive_plate(length, WL * length, H, RHO, E, NU, **kw)
    return s.H / length, s.W / length, s.n_vertices, time.process_time() - start


def accuracy() -> None:
    ref = master_curve(np.asarray(GAMMAS))
    worst = {"adaptive-elastica": [], "fixed-elastica": [], "adaptive-fixed": []}
    print("gamma N | adaptive H/L W/L nv cpu | fixed(2N) H/L W/L nv cpu | elastica H/L W/L")
    for n in SIZINGS:
        e = {k: 0.0 for k in worst}
        for g, h_ref, w_ref in zip(GAMMAS, ref.H_over_L, ref.W_over_L, strict=True):
            ha, wa, na, ta = _solve(g, sizing=n)
            hf, wf, nf, tf = _solve(g, sizing=2 * n, remesh_mode="fixed")
            print(f"{g:7g} {n:3d} | {ha:.5f} {wa:.5f} {na:5d} {ta:6.1f} | {hf:.5f} {wf:.5f}"
                  f" {nf:5d} {tf:6.1f} | {h_ref:.5f} {w_ref:.5f}", flush=True)
            e["adaptive-elastica"] = max(e["adaptive-elastica"], abs(ha - h_ref),
                                         abs(wa - w_ref))
            e["fixed-elastica"] = max(e["fixed-elastica"], abs(hf - h_ref), abs(wf - w_ref))
            e["adaptive-fixed"] = max(e["adaptive-fixed"], abs(ha - hf), abs(wa - wf))
        for k, v in e.items():
            worst[k].append(v)
    for k, v in worst.items():
        orders = [math.log2(v[i - 1] / v[i]) for i in range(1, len(v))]
        print(f"worst |error| {k}: " + ", ".join(f"N={n}: {x:.4f}" for n, x in
                                                 zip(SIZINGS, v, strict=True))
              + "; observed orders " + ", ".join(f"{o:.2f}" for o in orders))


def sweep() -> None:
    from physval_data.ingest import ingest_campaign
    from physval_data.protocols.cantilever import reduce as cantilever
    from physval_data.registry import registry
    from physval_data.store import Store

    with tempfile.TemporaryDirectory() as tmp:
        store = Store(tmp)
        measured = store.get(ingest_campaign(CAMPAIGN, store).put.id)
    inputs = cantilever.sweep_inputs(measured)

    def timed(name, **variant):
        solver = registry().get(name)
        cpu, wall = time.process_time(), time.perf_counter()
        ds = solver.run("cantilever", inputs, **solver.resolve_variant(variant))
        return time.process_time() - cpu, time.perf_counter() - wall, int(ds["converged"].sum())

    base_cpu, base_wall, n_base = timed("discrete-shell")
    print(f"{len(inputs)} points; baseline discrete-shell default: cpu {base_cpu:.1f} s, wall"
          f" {base_wall:.1f} s ({n_base} converged)")
    for variant in ({}, {"remesh": "fixed"}, {"sizing": 5}):
        cpu, wall, n_ok = timed("adaptive-shell", **variant)
        print(f"adaptive-shell {variant or 'default'}: cpu {cpu:.1f} s (x{cpu / base_cpu:.2f}),"
              f" wall {wall:.1f} s, converged {n_ok}/{len(inputs)}", flush=True)


if __name__ == "__main__":
    {"accuracy": accuracy, "sweep": sweep}[sys.argv[1] if len(sys.argv) > 1 else "sweep"]()
