"""Benchmark: the ``discrete-shell`` report tasks with the compiled kernels of
:mod:`solvers.discrete_shell._kernels` against the numpy path, measured in the same run.

Each task is what ``physval report`` computes for one variant (:func:`physval_data.simulate.
compute_simulation`): the variant's sweep of the bundled campaign plus the half-resolution
run for its u_num. Cantilever: every report variant of ``discrete-shell`` (and, with
``--adaptive``, ``adaptive-shell``'s default); lateral buckling: ``tilt_path=on``. Prints the
CPU seconds with the kernels off and on, their ratio, and the largest relative difference of
every data variable of the simulated dataset between the two (0 when bitwise equal: the
kernels keep the numpy path's operation order).

Run on demand: ``OPENBLAS_NUM_THREADS=1 nice python benchmarks/bench_shell_kernels.py
[key=value,... ...] [--adaptive] [--no-lateral]``; ``key=value`` arguments select cantilever
variants. One BLAS thread, as the report's dask workers run: otherwise the idle second BLAS
thread of the lateral threshold's dense ``eigh`` counts as CPU (measured, ``tilt_path=on``:
55.5 → 36.9 s with two threads, 37.3 → 16.9 s with one).
"""

from __future__ import annotations

import sys
import tempfile
import time

import numpy as np

from physval_data.ingest import ingest_campaign
from physval_data.protocols.registry import get_protocol
from physval_data.registry import registry
from physval_data.simulate import SimulationTask, compute_simulation
from physval_data.store import Store
from solvers.discrete_shell import _kernels

CANTILEVER = "experiments/cantilever/synthetic-pet-acetate-vps"
LATERAL = "experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates"


def _inputs(campaign: str, protocol: str):
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(tmp)
        measured = store.get(ingest_campaign(campaign, store).put.id)
        return get_protocol(protocol).sweep_inputs(measured), protocol


def _task(inputs, protocol, solver, variant):
    """The simulated dataset and its CPU seconds."""
    task = SimulationTask(0, None, protocol, solver, variant, inputs, "")
    cpu = time.process_time()
    out = compute_simulation(task)
    return out, time.process_time() - cpu


def _max_rel(a, b) -> float:
    worst = 0.0
    for name in a.data_vars:
        x, y = np.asarray(a[name].values), np.asarray(b[name].values)
        if x.dtype.kind != "f":
            if not np.array_equal(x, y):
                return np.inf
            continue
        same = (x == y) | (np.isnan(x) & np.isnan(y))
        if not same.all():
            d = np.abs(x - y)[~same] / np.maximum(np.abs(x), 1e-300)[~same]
            worst = max(worst, float(np.nanmax(d)) if np.isfinite(d).any() else np.inf)
    return worst


def _selected(variants, args):
    if not args:
        return variants
    wanted = [dict(a.split("=") for a in arg.split(",")) for arg in args]
    return [v for v in variants
            if any(all(str(v[k]) == val for k, val in w.items()) for w in wanted)]


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    shell = registry().get("discrete-shell")
    cases = []
    inputs, protocol = _inputs(CANTILEVER, "cantilever")
    for v in _selected(shell.sweep_variants("cantilever"), args):
        cases.append((inputs, protocol, "discrete-shell", v))
    if "--adaptive" in sys.argv:
        adaptive = registry().get("adaptive-shell")
        cases.append((inputs, protocol, "adaptive-shell", adaptive.resolve_variant()))
    if "--no-lateral" not in sys.argv:
        lat, lat_protocol = _inputs(LATERAL, "lateral_buckling")
        cases.append((lat, lat_protocol, "discrete-shell",
                      shell.resolve_variant({"tilt_path": "on"})))
    _kernels.set_enabled(True)
    _task(cases[0][0].iloc[:1], cases[0][1], "discrete-shell",
          shell.resolve_variant({"mesh_x": 4}))  # compile / load the cached kernels
    print(f"{'task':<50} {'numpy cpu':>9} {'kernels':>8} {'ratio':>6} {'max rel diff':>12}")
    totals = np.zeros(2)
    for inp, prot, name, variant in cases:
        _kernels.set_enabled(False)
        ref, cpu0 = _task(inp, prot, name, variant)
        _kernels.set_enabled(True)
        new, cpu1 = _task(inp, prot, name, variant)
        totals += (cpu0, cpu1)
        label = f"{prot}:{name}:" + "/".join(str(v) for k, v in variant.items()
                                             if k != "width")
        print(f"{label:<50} {cpu0:8.1f}s {cpu1:7.1f}s {cpu0 / cpu1:5.2f}x"
              f" {_max_rel(ref, new):12.1e}", flush=True)
    print(f"{'all':<50} {totals[0]:8.1f}s {totals[1]:7.1f}s {totals[0] / totals[1]:5.2f}x")


if __name__ == "__main__":
    main()
