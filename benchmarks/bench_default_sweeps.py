"""Benchmark: each named solver's default-variant sweep of the bundled campaigns, and its grade.

The issue's target for a solver in the default report is that a bundled-campaign sweep of its
default variant takes at most 2 minutes on the 2-core machine; a solver over it stays out
(``in_report = False``), one under it but with a longer full sweep runs its default only
(``report_variants = "default"``; :class:`physval_data.registry.Solver`). This measures that
number: the bundled campaigns are ingested into a temporary store, then for every named solver,
every protocol it offers and every campaign of that protocol, the default variant's sweep runs
in this process (CPU seconds from :func:`physval_data.pipeline.timed_compute`), is stored and
graded. With ``--convergence`` the solver's convergence study (its
``convergence_resolutions``, or those given) is timed too.

Run on demand, one solver at a time on a shared machine:
``nice -n 10 python benchmarks/bench_default_sweeps.py bridson-harmon [--convergence 10,20,40]``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from physval_data import _blas_threads  # noqa: F401  (as the physval command: one BLAS thread)
from physval_data.ingest import ingest_campaign
from physval_data.pipeline import campaign_folders, timed_compute
from physval_data.protocols.registry import get_protocol
from physval_data.registry import registry
from physval_data.scoring import score_entry
from physval_data.simulate import plan_simulation, store_simulation
from physval_data.store import Store
from physval_data.studies import ConvergenceTask, convergence_digest

REPO = Path(__file__).resolve().parents[1]


def default_sweeps(store: Store, name: str) -> float:
    """Run, store and grade the default variant of ``name`` on every campaign of its
    protocols; print one line per sweep; the total CPU seconds."""
    solver = registry().get(name)
    variant = solver.resolve_variant()
    total = 0.0
    for protocol in solver.protocols:
        for measured in store.entries(protocol=protocol, kind="measured"):
            task = plan_simulation(store, measured, solver, variant)
            if isinstance(task, int):
                continue
            dataset, wall, cpu = timed_compute(task)
            row = score_entry(store, store.entry(store_simulation(store, task, dataset)))
            total += cpu
            print(f"  {name} {protocol} C{measured.campaign_id}: {cpu:7.1f} s CPU"
                  f" ({wall:.1f} s wall), {row['n_points']} points, grade {row['grade']}"
                  f" (refine reason: {row['refine_reason']})", flush=True)
    return total


def convergence(name: str, resolutions: list[int] | None) -> None:
    """Time the solver's cantilever convergence study; print its CPU seconds and orders."""
    solver = registry().get(name)
    resolutions = resolutions or [int(n) for n in solver.convergence_resolutions]
    task = ConvergenceTask("cantilever", name, resolutions,
                           convergence_digest(name, resolutions))
    study, wall, cpu = timed_compute(task)
    print(f"  {name} convergence {resolutions}: {cpu:.1f} s CPU ({wall:.1f} s wall)")
    print(f"  {study}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("solvers", nargs="+", help="registered solver names")
    parser.add_argument("--convergence", nargs="?", const="", default=None,
                        help="also time the cantilever convergence study (comma-separated"
                             " resolutions; default: the solver's own)")
    parser.add_argument("--skip-sweeps", action="store_true", help="only the study")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(Path(tmp) / "store")
        if not args.skip_sweeps:
            for folder in campaign_folders(REPO / "experiments"):
                ingest_campaign(folder, store)
            for name in args.solvers:
                for protocol in registry().get(name).protocols:
                    get_protocol(protocol)  # an unknown protocol fails before any sweep
                total = default_sweeps(store, name)
                print(f"{name}: default-variant sweeps {total:.1f} s CPU in total", flush=True)
        if args.convergence is not None:
            given = [int(n) for n in args.convergence.split(",") if n]
            for name in args.solvers:
                convergence(name, given or None)


if __name__ == "__main__":
    main()
