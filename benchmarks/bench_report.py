"""Benchmark: where the main job's time goes, cold, warm, and after editing one campaign.

Runs what ``physval report`` runs (:func:`physval_data.pipeline.run_pipeline`, then
:func:`physval_data.report.build.build_report`) three times on a copy of ``experiments/``
in a temporary folder:

- **cold**: a fresh, empty store;
- **warm**: the same store again, nothing changed;
- **edited**: one campaign's measurements.csv changed (its first reading nudged by 0.1 % of
  its value; a new campaign version), everything else unchanged.

For each run it prints the seconds of every stage (ingest, planning, sweeps, scoring,
convergence, diagnosis, tables, figures, HTML) and its share of the run's total, then the
seconds of every solver variant's sweeps (summed over campaigns; measured on the process
that ran them, so with ``--jobs 2`` they add up to more than the wall-clock sweep stage),
and the tables' byte-identity between runs.

Run on demand: ``python benchmarks/bench_report.py [--jobs N] [--solvers a,b] [--no-diagnose]
[--skip-edit]``.
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import tempfile
import time
from pathlib import Path

from physval_data import _blas_threads  # noqa: F401  (as the physval command: one BLAS thread)
from physval_data.pipeline import resolve_jobs, run_pipeline
from physval_data.report.build import build_report
from physval_data.store import Store
from physval_data.timing import StageClock

REPO = Path(__file__).resolve().parents[1]
EDITED = "cantilever/synthetic-pet-acetate-vps"
"""The campaign edited for the third run."""


def run(store: Store, experiments: Path, out: Path, jobs: int, solvers: list[str] | None,
        diagnose: bool) -> tuple[float, StageClock]:
    """One main job; wall-clock seconds and its timing record."""
    clock = StageClock()
    start = time.perf_counter()
    run_pipeline(store, experiments, jobs=jobs, progress=False, solvers=solvers,
                 diagnose=diagnose, clock=clock)
    build_report(store, out, clock=clock, jobs=jobs)
    return time.perf_counter() - start, clock


def tables_digest(out: Path) -> str:
    """sha256 over every Markdown and LaTeX table of a report folder."""
    digest = hashlib.sha256()
    for path in sorted(out.glob("*.md")) + sorted(out.glob("*.tex")):
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()


def edit_one_campaign(experiments: Path) -> None:
    """Nudge the first reading of one campaign by 0.1 % (a new version of it)."""
    path = experiments / EDITED / "measurements.csv"
    lines = path.read_text().splitlines()
    cells = lines[1].split(",")
    cells[-1] = f"{float(cells[-1]) * 1.001:.6g}"
    lines[1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def print_run(name: str, total: float, clock: StageClock) -> None:
    print(f"\n== {name}: {total:.1f} s wall")
    print(f"  {'stage':<12} {'wall':>8}    share {'cpu':>8}")
    cpu = clock.cpu_totals()
    for stage, seconds in clock.totals().items():
        print(f"  {stage:<12} {seconds:8.1f} s  {seconds / total:6.1%} {cpu[stage]:8.1f} s")
    variants: dict[str, list[float]] = {}
    cpu_items = clock.cpu_items("sweep")
    for label, seconds in clock.items("sweep").items():
        key = label.split(" | ")[0]
        acc = variants.setdefault(key, [0.0, 0.0])
        acc[0] += seconds
        acc[1] += cpu_items[label]
    if variants:
        print("  sweeps per solver variant, summed over campaigns (wall on the process that"
              " ran them, share of the run's wall total, cpu):")
        for key, (seconds, used) in sorted(variants.items(), key=lambda kv: -kv[1][0]):
            print(f"    {key:<52} {seconds:8.1f} s  {seconds / total:6.1%} {used:8.1f} s")
    for stage in ("ingest", "convergence", "scoring", "diagnosis", "tables"):
        items, cpu_items = clock.items(stage), clock.cpu_items(stage)
        if items:
            print(f"  {stage}, per item:")
            for key, seconds in items.items():
                print(f"    {key:<52} {seconds:8.1f} s  {seconds / total:6.1%}"
                      f" {cpu_items[key]:8.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=None,
                        help="worker processes (default as physval report)")
    parser.add_argument("--solvers", help="comma-separated solver names (default: all)")
    parser.add_argument("--no-diagnose", action="store_true", help="skip campaign diagnoses")
    parser.add_argument("--skip-edit", action="store_true", help="no edited-campaign run")
    args = parser.parse_args()
    jobs, note = resolve_jobs(args.jobs)
    if note:
        print(note)
    solvers = args.solvers.split(",") if args.solvers else None
    print(f"jobs {jobs}; solvers {solvers or 'all in the default report'};"
          f" diagnosis {'off' if args.no_diagnose else 'on'}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        experiments = tmp / "experiments"
        shutil.copytree(REPO / "experiments", experiments)
        store = Store(tmp / "store")
        runs = [("cold", tmp / "cold"), ("warm", tmp / "warm")]
        if not args.skip_edit:
            runs.append(("one campaign edited", tmp / "edited"))
        digests = {}
        for name, out in runs:
            if name == "one campaign edited":
                edit_one_campaign(experiments)
            total, clock = run(store, experiments, out, jobs, solvers, not args.no_diagnose)
            print_run(name, total, clock)
            digests[name] = tables_digest(out)
        print(f"\ntables byte-identical cold vs warm: {digests['cold'] == digests['warm']}")


if __name__ == "__main__":
    main()
