"""Benchmark: the main job's sweep with 1 and 2 dask.distributed workers, and the speed-up.

Each run uses a fresh store (nothing reused) and the kirchhoff-rod and discrete-elastic-rod
variants on the bundled campaigns. Run on demand: ``python benchmarks/bench_sweep_workers.py``.
"""

from __future__ import annotations

import tempfile
import time

from physval_data.pipeline import run_pipeline
from physval_data.store import Store

SOLVERS = ["kirchhoff-rod", "discrete-elastic-rod"]


def timed(jobs: int) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        result = run_pipeline(Store(tmp), solvers=SOLVERS, jobs=jobs, progress=False)
        return time.perf_counter() - start, result.simulated


def main() -> None:
    serial, count = timed(1)
    parallel, _ = timed(2)
    print(f"{count} sweeps ({', '.join(SOLVERS)})")
    print(f"1 worker (in process): {serial:.1f} s")
    print(f"2 dask workers:        {parallel:.1f} s")
    print(f"speed-up: {serial / parallel:.2f}x")


if __name__ == "__main__":
    main()
