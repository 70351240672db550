"""Benchmark: the bundled campaign diagnoses (the figures the tests used to assert on).

The bend-twist diagnoses of the two bundled bend-twist campaigns and the tilted-clamp
lateral-buckling diagnosis, each timed once, with its ratio to a baseline measured in the
same run (the exact cantilever master curve at 200 points, repeated 20 times), so that a
loaded machine shows up in both. Run on demand: ``python benchmarks/bench_diagnosis.py``.

The lateral-buckling diagnosis is timed twice: with its default model (the reference rod's
readings only, solves reused: :mod:`physval_data.protocols.lateral_buckling.rod_sweeps`) and
with the solver's full ``run`` on every evaluation (how it was fitted before), with the
speed-up and the largest change of the fitted parameters in units of their sds.

``--only TEXT`` times the campaigns whose folder contains TEXT (``--only lateral``: the
lateral diagnosis alone, with its CPU time and the reference rod's Newton steps, and without
the full-run comparison when ``--no-full`` is given).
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


def lateral_with_solver_runs(measured):
    """The lateral diagnosis with the solver's full ``run`` on every model evaluation."""
    from physval_data.protocols.lateral_buckling.diagnose import diagnose_lateral
    from physval_data.protocols.lateral_buckling.model import LateralModel

    def full_runs(data):
        model = LateralModel(data)
        model.sweeps = None
        return model

    return diagnose_lateral(measured, model_factory=full_runs)


def _newton_steps() -> list[int]:
    """Count the reference rod's Newton steps (its gradient/Hessian evaluations) from now on."""
    from physval_data.reference.rod3d_energy import Rod3DEnergy

    count = [0]
    evaluate = Rod3DEnergy.gradient_hessian

    def counted(self, frames):
        count[0] += 1
        return evaluate(self, frames)

    Rod3DEnergy.gradient_hessian = counted
    return count


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", default="", help="campaigns whose folder contains this")
    parser.add_argument("--no-full", action="store_true",
                        help="lateral buckling: skip the solver's full run per evaluation")
    args = parser.parse_args()
    base = baseline()
    print(f"baseline (20 master curves of 200 points): {base:.2f} s")
    steps = _newton_steps()
    for folder in (c for c in CAMPAIGNS if args.only in c):
        measured = reduce_campaign(read_campaign(folder))
        start, cpu, before = time.perf_counter(), time.process_time(), steps[0]
        result = diagnose(measured)
        seconds = time.perf_counter() - start
        print(f"{folder}: {seconds:.1f} s ({seconds / base:.0f}x baseline), "
              f"{time.process_time() - cpu:.1f} s CPU, {steps[0] - before} rod Newton steps, "
              f"effect {result.effect}")
        if measured.attrs.get("protocol") == "lateral_buckling" and not args.no_full:
            start = time.perf_counter()
            full = lateral_with_solver_runs(measured)
            slow = time.perf_counter() - start
            shift = max((abs(p["value"] - full.parameters[name]["value"]) / p["sd"]
                         for name, p in result.parameters.items()), default=0.0)
            print(f"  with the solver's full run per evaluation: {slow:.1f} s "
                  f"({slow / base:.0f}x baseline); speed-up {slow / seconds:.1f}x; effect "
                  f"{full.effect}, largest parameter change {shift:.2g} sd")


if __name__ == "__main__":
    main()
