"""Benchmark: ingest a 1,000,000-row raw stick-slip load-cell series; print time and peak memory.

Target (foundation issue): under 30 s and 2 GB on this 2-core machine. Run on demand:
``python benchmarks/bench_ingest_stick_slip.py [rows]``. Peak memory is the process's maximum
resident set size (``resource.getrusage``), which includes the interpreter and libraries.
"""

from __future__ import annotations

import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from physval_data.ingest import ingest_campaign
from physval_data.store import Store


def write_series(folder: Path, rows: int, seed: int = 0) -> None:
    """A synthetic raw series: 2000 samples per 0.2 mm step, descending then ascending (to
    50 mm at a million rows: above the floor, clamp_height = 15 cm, as ingest requires)."""
    rng = np.random.default_rng(seed)
    per_step = 2000
    steps = rows // per_step
    descent = np.arange(steps // 2 + 1) * 0.2
    displacement_steps = np.concatenate([descent, descent[-2::-1]])[:steps]
    step = np.repeat(np.arange(steps), per_step)
    displacement = np.repeat(displacement_steps, per_step)
    time_s = np.arange(steps * per_step) / 1000.0
    Q = 0.04 * displacement + 0.002 * rng.standard_normal(len(step))
    P = 0.05 + 0.1 * displacement + 0.002 * rng.standard_normal(len(step))
    folder.mkdir(parents=True)
    (folder / "campaign.toml").write_text(
        'protocol = "stick_slip"\ntitle = "benchmark series"\nsynthetic = true\n'
        'generator = "benchmarks/bench_ingest_stick_slip.py"\nseed = 0\n'
        'clamp_angle = "30 deg"\nclamp_height = "15 cm"\nfriction_coefficient = "0.5"\n'
        'friction_coefficient_sd = "0.02"\nlength = "20 cm"\n[uncertainty]\n'
        'clamp_displacement = "0.05 mm"\nQ = "0.002 N"\nP = "0.002 N"\n')
    (folder / "samples.csv").write_text(
        "sample_id,material,cross_section,thickness [mm],width [cm],density [kg/m^3],"
        "young_modulus [GPa],poisson_ratio\nS1,PET,rectangle,0.25,1,1380,5,0.4\n")
    with open(folder / "measurements.csv", "w") as handle:
        handle.write("sample_id,step,time [s],clamp_displacement [mm],Q [N],P [N]\n")
        for k in range(0, len(step), 100000):
            block = slice(k, k + 100000)
            lines = [f"S1,{s},{t:.3f},{d:.2f},{q:.6f},{p:.6f}" for s, t, d, q, p in zip(
                step[block], time_s[block], displacement[block], Q[block], P[block],
                strict=True)]
            handle.write("\n".join(lines) + "\n")


def main() -> None:
    rows = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "series"
        write_series(folder, rows)
        size = (folder / "measurements.csv").stat().st_size / 1e6
        start = time.perf_counter()
        result = ingest_campaign(folder, Store(Path(tmp) / "store"))
        elapsed = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"rows: {rows:,} ({size:.0f} MB CSV) -> dataset {result.put.id}")
    print(f"ingest time: {elapsed:.2f} s (target < 30 s, ratio {elapsed / 30:.2f})")
    print(f"peak memory (max RSS): {peak_mb:.0f} MB (target < 2048 MB, ratio"
          f" {peak_mb / 2048:.2f})")


if __name__ == "__main__":
    main()
