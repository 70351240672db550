"""Benchmark: each named solver's default-variant sweep of the bundled campaigns, and its grade.

The issue's target for a solver in the default report is that a bundled-campaign sweep of its
default variant takes at most 2 minutes on the 2-core machine; a solver over it stays out
(``in_report = False``), one under it but with a longer full sweep runs its default only
(``report_variants = "default"``; :class:`physval_data.registry.Solver`). This measures that
number: the bundled campaigns are ingested into a temporary store, then for every named solver,
every protocol it offers and every campaign of that protocol, the default variant's sweep runs
in this process (CPU seconds from :func:`physval_data.pipeline.timed_compute`), is stored and
graded, and its output diagnosed against the reference as the main job does (CPU seconds of
the diagnosis, which the main job adds to a cold report, printed apart). With
``--convergence`` the solver's cantilever convergence study (its ``convergence_resolutions``,
or those given) is timed too; with ``--report DIR`` the report is written from the store (to
see how the tables show a default-only solver).

Run on demand, one solver at a time on a shared machine:
``nice -n 10 python benchmarks/bench_default_sweeps.py bridson-harmon [--convergence 10,20,40]
[--report DIR]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from physval_data import _blas_threads  # noqa: F401  (as the physval command: one BLAS thread)
from physval_data.diagnosis.stored import diagnose_simulated_entry, latest_measured
from physval_data.ingest import ingest_campaign
from physval_data.pipeline import campaign_folders, timed_compute
from physval_data.protocols.registry import get_protocol
from physval_data.registry import registry
from physval_data.scoring import score_entry
from physval_data.simulate import plan_simulation, store_simulation
from physval_data.store import Store
from physval_data.studies import ConvergenceTask, convergence_digest, store_convergence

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
            entry = store.entry(store_simulation(store, task, dataset))
            row = score_entry(store, entry)
            start = time.process_time()
            diagnosis = diagnose_simulated_entry(
                store, entry, {e.id: e for e in latest_measured(store)})
            diagnosed = time.process_time() - start
            total += cpu
            print(f"  {name} {protocol} C{measured.campaign_id}: {cpu:7.1f} s CPU"
                  f" ({wall:.1f} s wall), {row['n_points']} points, grade {row['grade']}"
                  f" (refine reason: {row['refine_reason']}); output diagnosis"
                  f" {diagnosed:.1f} s CPU"
                  f" ({'dataset ' + str(diagnosis) if diagnosis else 'none'})", flush=True)
    return total


def convergence(store: Store, name: str, resolutions: list[int] | None) -> None:
    """Time the solver's cantilever convergence study, print its CPU seconds and result, store
    it."""
    solver = registry().get(name)
    resolutions = resolutions or [int(n) for n in solver.convergence_resolutions]
    task = ConvergenceTask("cantilever", name, resolutions,
                           convergence_digest(name, resolutions))
    study, wall, cpu = timed_compute(task)
    print(f"  {name} convergence {resolutions}: {cpu:.1f} s CPU ({wall:.1f} s wall)")
    print(f"  {study}")
    store_convergence(store, task, study)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("solvers", nargs="+", help="registered solver names")
    parser.add_argument("--convergence", nargs="?", const="", default=None,
                        help="also time the cantilever convergence study (comma-separated"
                             " resolutions; default: the solver's own)")
    parser.add_argument("--skip-sweeps", action="store_true", help="only the study")
    parser.add_argument("--report", type=Path, help="write the report from the store here")
    parser.add_argument("--store", type=Path,
                        help="keep the store in this (new) folder (default: a temporary one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(args.store if args.store is not None else Path(tmp) / "store")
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
                convergence(store, name, given or None)
        if args.report is not None:
            from physval_data.report.build import build_report

            build_report(store, args.report)
            print(f"report written to {args.report}")


if __name__ == "__main__":
    main()
