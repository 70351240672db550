"""Benchmark: time of the full stick-slip loading cycle per friction-solver variant, and grades.

Runs every variant of ``physval report``'s sweep (:meth:`Solver.sweep_variants`) of the
``coulomb`` and ``viscous`` solvers on the bundled synthetic campaign (two 0.2 m x 0.01 m PET
strips, 0 -> 0.33 L -> 0 in 2 mm steps, 60 s of simulated time per cycle) and prints, per
variant, the wall time of the simulation, the grade with its probabilities, the largest tip
displacement where the reference sticks, and max |Q/P - reference|. Run on demand:
``python benchmarks/bench_stick_slip.py [--quick]`` (``--quick``: default variants only).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols import stick_slip as protocol
from solvers.friction import CoulombFrictionSolver, ViscousFrictionSolver

CAMPAIGN = Path(__file__).resolve().parents[1] / "experiments" / "stick_slip" / \
    "synthetic-pet-85deg"


def main(quick: bool = False) -> None:
    """Print one line per solver variant."""
    measured = reduce_campaign(read_campaign(CAMPAIGN))
    inputs = protocol.sweep_inputs(measured)
    reference = protocol.reference_for(measured)["Q_over_P"].to_numpy()
    print(f"campaign {CAMPAIGN.name}: {measured.sizes['point']} points")
    print(f"{'solver':8s} {'variant':62s} {'time [s]':>8s} {'grade':5s} "
          f"{'p_pass/OK/fail':15s} {'stuck slip/L':>12s} {'max|S-ref|':>10s}")
    for solver in (CoulombFrictionSolver(), ViscousFrictionSolver()):
        variants = [solver.resolve_variant()] if quick else solver.sweep_variants()
        for variant in variants:
            start = time.perf_counter()
            simulated = solver.run("stick_slip", inputs, **variant)
            elapsed = time.perf_counter() - start
            score = protocol.grade_stick_slip(measured, simulated)
            a = score.attrs
            gap = np.nanmax(np.abs(simulated["Q_over_P"].to_numpy() - reference))
            text = ",".join(f"{k}={v}" for k, v in variant.items())
            print(f"{solver.name:8s} {text:62s} {elapsed:8.2f} {a['grade']:5s} "
                  f"{a['p_pass']:.2f}/{a['p_OK']:.2f}/{a['p_fail']:.2f}  "
                  f"{a['max_tip_slip_where_stuck']:12.3g} {gap:10.3g}")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
