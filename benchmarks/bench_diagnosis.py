"""Benchmark: the bundled campaign diagnoses (the figures the tests used to assert on).

The bend-twist diagnoses of the two bundled bend-twist campaigns and the tilted-clamp
lateral-buckling diagnosis, each timed once, with its ratio to a baseline measured in the
same run (the exact cantilever master curve at 200 points, repeated 20 times), so that a
loaded machine shows up in both. Run on demand: ``python benchmarks/bench_diagnosis.py``.
"""

from __future__ import annotations

import time

import numpy as np

from physval_data.diagnosis import diagnose
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign

CAMPAIGNS = ("experiments/bend_twist/synthetic-curly-vps",
             "experiments/bend_twist/seed-vps-curly-rod",
             "experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates")


def baseline() -> float:
    """Seconds for 20 exact cantilever master curves of 200 points (the reference)."""
    from physval_data.reference import elastica

    gammas = np.geomspace(1e-2, 1e3, 200)
    start = time.perf_counter()
    for _ in range(20):
        elastica.master_curve(gammas)
    return time.perf_counter() - start


def main() -> None:
    base = baseline()
    print(f"baseline (20 master curves of 200 points): {base:.2f} s")
    for folder in CAMPAIGNS:
        measured = reduce_campaign(read_campaign(folder))
        start = time.perf_counter()
        result = diagnose(measured)
        seconds = time.perf_counter() - start
        print(f"{folder}: {seconds:.1f} s ({seconds / base:.0f}x baseline), "
              f"effect {result.effect}")


if __name__ == "__main__":
    main()
