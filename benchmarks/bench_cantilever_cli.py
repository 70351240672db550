"""Benchmark: one cantilever campaign diagnosis through the CLI, start-up included.

``physval diagnose <folder>`` is run as a subprocess (interpreter start, imports, reading,
reduction, the diagnosis with its pairs) on the bundled campaign (4 samples × 10 lengths,
effect-free) and on three campaigns of the same size made by the independent ``solve_bvp``
generator: a clamp lip (one effect), a curl with a clamp tilt (a pair), and a 2 g clip at
mid-length (outside the catalogue: every screened pair is fitted, the verdict is
``unexplained``). Each is timed as wall and CPU seconds (the child's user + system), with the
ratio to a baseline measured in the same run (20 exact master curves of 200 points), so that
a loaded machine shows in both. Target (issue 13): at most 5 s per campaign.
Run on demand: ``python benchmarks/bench_cantilever_cli.py``.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "experiments" / "cantilever" / "synthetic-pet-acetate-vps"


def baseline() -> float:
    """Seconds for 20 exact cantilever master curves of 200 points (the reference)."""
    from physval_data.reference import elastica

    gammas = np.geomspace(1e-2, 1e3, 200)
    start = time.perf_counter()
    for _ in range(20):
        elastica.master_curve(gammas)
    return time.perf_counter() - start


def generated_campaigns(root: Path) -> dict[str, Path]:
    """Bundled-size campaigns whose readings come from the independent generator."""
    sys.path.insert(0, str(ROOT / "tests"))
    from test_open_world import _write_campaign

    from physval_data.protocols.cantilever.bvp_generator import Physics

    table = pd.read_csv(BUNDLED / "measurements.csv")
    lengths = {sample: group["length [cm]"].to_numpy() / 100
               for sample, group in table.groupby("sample_id", sort=False)}
    cases = {"lip (one effect)": Physics(length_offset=0.004),
             "curl + clamp tilt (a pair)": Physics(natural_curvature=-2.0, clamp_angle=0.05),
             "mid-length clip (unexplained)": Physics(point_mass=0.002, point_position=0.5)}
    return {name: _write_campaign(root / str(k), physics, lengths, seed=11)
            for k, (name, physics) in enumerate(cases.items())}


def time_cli(folder: Path, store: Path) -> tuple[float, float, str]:
    """Wall and CPU seconds of ``physval diagnose folder`` and its first verdict line."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "physval_data.cli", "diagnose", str(folder)],
                         capture_output=True, text=True, check=True,
                         env={**os.environ, "PHYSVAL_STORE": str(store)})
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    verdict = next((line.strip() for line in out.stdout.splitlines()[2:] if line.strip()), "")
    return wall, cpu, verdict


def main() -> None:
    base = baseline()
    print(f"baseline (20 master curves of 200 points): {base:.2f} s")
    with tempfile.TemporaryDirectory() as tmp:
        campaigns = {"bundled (effect-free)": BUNDLED, **generated_campaigns(Path(tmp))}
        for name, folder in campaigns.items():
            wall, cpu, verdict = time_cli(folder, Path(tmp) / "store")
            print(f"{name:<32s} wall {wall:5.2f} s ({wall / base:5.1f}× baseline), CPU "
                  f"{cpu:5.2f} s  | {verdict[:60]}")


if __name__ == "__main__":
    main()
