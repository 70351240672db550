"""Benchmark: ``projective-dynamics``' report runs on the bundled cantilever campaign, CPU
seconds each, with its compiled time stepping (:mod:`solvers._pd_rod_kernels`) or the numpy
path, and the differences between two such runs.

Runs every variant of :meth:`Solver.sweep_variants` ("cantilever") on
``experiments/cantilever/synthetic-pet-acetate-vps`` (reduced as the report does), the
Richardson half-resolution run of each (n_vertices // 2, as
:func:`physval_data.simulate.numerical_uncertainty`; a run done already is not repeated) and,
after the default, the report's convergence study (the solver's ``convergence_resolutions``),
in this process. Prints CPU seconds of each (the first run includes any compile or cache-load
time of the kernel) and saves, after each run, per point H/L, W/L, the converged flag and the
time steps taken (a flagged point's from its message), and the study's errors, to ``--save
FILE.npz``. ``--numpy`` switches the kernel off (:func:`solvers._pd_rod_kernels.set_enabled`,
as ``PHYSVAL_NUMBA=0``); ``--compare A.npz B.npz`` prints max |ΔH/L|, |ΔW/L| (and of the
study's errors) per run and whether the flags and step counts are identical.
Run on demand, with ``nice -n 10``::

    python benchmarks/bench_pd_rod_kernels.py --save /tmp/on.npz
    python benchmarks/bench_pd_rod_kernels.py --numpy --save /tmp/off.npz
    python benchmarks/bench_pd_rod_kernels.py --compare /tmp/on.npz /tmp/off.npz
"""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path

import numpy as np

from physval_data import _blas_threads  # noqa: F401  (as the physval command: one BLAS thread)
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.cantilever import reduce as protocol
from physval_data.protocols.cantilever.convergence import convergence_study
from physval_data.registry import registry
from solvers import _pd_rod_kernels, projective_dynamics

CAMPAIGN = Path(__file__).resolve().parents[1] / "experiments" / "cantilever" / \
    "synthetic-pet-acetate-vps"
NAME = "projective-dynamics"


def _recording(steps: list):
    """A stand-in of :func:`solvers.projective_dynamics.simulate_cantilevers` that also
    records the steps of each case (from the solution or the error message; 0 if none)."""
    original = projective_dynamics.simulate_cantilevers

    def call(*args, **kw):
        results = original(*args, **kw)
        for r in results:
            if isinstance(r, projective_dynamics.PDRodSolution):
                steps.append(r.steps)
            else:
                found = re.search(r"after (\d+) steps", str(r))
                steps.append(int(found.group(1)) if found else 0)
        return results

    return original, call


def label(variant: dict) -> str:
    """Short label of a variant: its keys that differ from the default."""
    default = registry().get(NAME).resolve_variant()
    changed = [f"{k}={v}" for k, v in variant.items() if default.get(k) != v]
    return ",".join(changed) or "default"


def _sweep(solver, inputs, variant: dict, out: dict) -> float:
    """Run one variant, print its CPU seconds, add its results to ``out``; the CPU seconds."""
    name = label(variant)
    if f"{name}|H" in out:
        return 0.0
    steps: list[int] = []
    original, call = _recording(steps)
    projective_dynamics.simulate_cantilevers = call
    try:
        start = time.process_time()
        ds = solver.run("cantilever", inputs, **variant)
        cpu = time.process_time() - start
    finally:
        projective_dynamics.simulate_cantilevers = original
    flags = ds["converged"].to_numpy()
    print(f"{name:28s} {cpu:7.2f} s CPU, {int(np.sum(flags == 0))} of {flags.size}"
          f" points unconverged, {sum(steps)} steps", flush=True)
    out[f"{name}|H"] = ds["H_over_L"].to_numpy()
    out[f"{name}|W"] = ds["W_over_L"].to_numpy()
    out[f"{name}|converged"] = flags
    out[f"{name}|steps"] = np.array(steps)
    return cpu


def _study(solver, out: dict) -> None:
    """Run the report's convergence study, print its CPU seconds, add its errors to ``out``."""
    resolutions = [int(n) for n in solver.convergence_resolutions]
    start = time.process_time()
    result = convergence_study(solver, resolutions)
    cpu = time.process_time() - start
    print(f"convergence {resolutions}: {cpu:.1f} s CPU; max error"
          f" {np.array2string(result['max_error'].to_numpy(), precision=4)}", flush=True)
    for key in ("error_H_over_L", "error_W_over_L", "max_error"):
        out[f"study|{key}"] = result[key].to_numpy()


def run(save: Path | None, study: bool, default_only: bool) -> None:
    """The default and its half-resolution run, the study, then the other variants with
    theirs; print CPU seconds; save after each run."""
    solver = registry().get(NAME)
    inputs = protocol.sweep_inputs(reduce_campaign(read_campaign(CAMPAIGN)))
    out: dict = {}
    variants = solver.sweep_variants("cantilever")
    for k, variant in enumerate(variants[:1] if default_only else variants):
        cpu = _sweep(solver, inputs, variant, out)
        cpu += _sweep(solver, inputs,
                      dict(variant, n_vertices=max(2, int(variant["n_vertices"]) // 2)), out)
        print(f"{label(variant)} with its half-resolution run: {cpu:.1f} s CPU", flush=True)
        if save is not None:
            np.savez(save, **out)
        if k == 0 and study:
            _study(solver, out)
            if save is not None:
                np.savez(save, **out)


def _largest(a: np.ndarray, b: np.ndarray) -> str:
    d = np.abs(a - b)
    same_nan = np.array_equal(np.isnan(a), np.isnan(b))
    return (f"{np.nanmax(d) if np.any(np.isfinite(d)) else 0.0:.2e}"
            + ("" if same_nan else " (NaN pattern differs)"))


def compare(a: Path, b: Path) -> None:
    """Print the largest differences of two saved runs."""
    x, y = np.load(a), np.load(b)
    names = sorted({k.split("|")[0] for k in x.files} & {k.split("|")[0] for k in y.files})
    for name in names:
        if name == "study":
            print("study  " + "  ".join(f"{key} {_largest(x[f'study|{key}'], y[f'study|{key}'])}"
                                        for key in ("error_H_over_L", "error_W_over_L",
                                                    "max_error")))
            continue
        same = {key: np.array_equal(x[f"{name}|{key}"], y[f"{name}|{key}"])
                for key in ("converged", "steps")}
        print(f"{name:28s} H/L {_largest(x[f'{name}|H'], y[f'{name}|H'])}"
              f"  W/L {_largest(x[f'{name}|W'], y[f'{name}|W'])}"
              + "".join(f"  {key} {'identical' if ok else 'DIFFER'}"
                        for key, ok in same.items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--numpy", action="store_true", help="the kernel off")
    parser.add_argument("--save", type=Path, help="save the results (.npz)")
    parser.add_argument("--no-study", action="store_true", help="skip the convergence study")
    parser.add_argument("--default-only", action="store_true", help="only the default variant")
    parser.add_argument("--compare", nargs=2, type=Path, help="compare two saved runs")
    args = parser.parse_args()
    if args.compare:
        compare(*args.compare)
        return
    if args.numpy:
        _pd_rod_kernels.set_enabled(False)
    run(args.save, not args.no_study, args.default_only)


if __name__ == "__main__":
    main()
