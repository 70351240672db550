"""Benchmark: ``projective-friction``'s report variants on the bundled stick-slip
campaign, CPU seconds each, with its compiled step kernel or the numpy path, and the
differences between two such runs.

Runs every variant of :meth:`Solver.sweep_variants` ("stick_slip") on
``experiments/stick_slip/synthetic-pet-85deg`` in this process, prints CPU seconds per variant
(the first variant includes any compile or cache-load time of the kernels) and saves the
per-point Q/P, drift, slip, converged flag and the time series (tip x, Q, cases) to
``--save FILE.npz``. ``--persistent`` adds the default with ``contact_choice="persistent"``;
``--numpy`` switches every friction kernel off (:func:`solvers._friction_kernels.set_enabled`,
as ``PHYSVAL_NUMBA=0``); ``--compare A.npz B.npz`` prints max |ΔQ/P|, |Δdrift|, |Δslip| (and
of the series) per variant and whether the converged flags and the cases are identical.
Run on demand, with ``nice -n 10``::

    python benchmarks/bench_projective_kernels.py --save /tmp/on.npz
    python benchmarks/bench_projective_kernels.py --numpy --save /tmp/off.npz
    python benchmarks/bench_projective_kernels.py --compare /tmp/on.npz /tmp/off.npz
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from physval_data import _blas_threads  # noqa: F401  (as the physval command: one BLAS thread)
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.stick_slip import reduce as protocol
from physval_data.registry import registry

CAMPAIGN = Path(__file__).resolve().parents[1] / "experiments" / "stick_slip" / \
    "synthetic-pet-85deg"


#: Saved per-point results and series: name -> variable of the simulated dataset.
KEYS = {"Q_over_P": "Q_over_P", "drift": "tip_drift_over_L", "slip": "tip_slip_over_L",
        "converged": "converged", "case": "contact_case", "series_tip_x": "tip_x",
        "series_Q": "series_Q"}


def label(variant: dict) -> str:
    """Short label of a variant: its keys that differ from the default."""
    default = registry().get("projective-friction").resolve_variant()
    changed = [f"{k}={v}" for k, v in variant.items() if default.get(k) != v]
    return ",".join(changed) or "default"


def run(save: Path | None, only: str | None, persistent: bool) -> None:
    """Run the variants (and the default with ``contact_choice="persistent"``), print CPU
    seconds each, save the results."""
    solver = registry().get("projective-friction")
    inputs = protocol.sweep_inputs(reduce_campaign(read_campaign(CAMPAIGN)))
    out = {}
    total = 0.0
    variants = list(solver.sweep_variants("stick_slip"))
    if persistent:
        variants.append(solver.resolve_variant({"contact_choice": "persistent"}))
    for variant in variants:
        name = label(variant)
        if only is not None and name != only:
            continue
        start = time.process_time()
        ds = solver.run("stick_slip", inputs, **variant)
        cpu = time.process_time() - start
        total += cpu
        bad = int(np.sum(ds["converged"].to_numpy() == 0))
        print(f"{name:28s} {cpu:7.2f} s CPU, {bad} unconverged points", flush=True)
        for key, column in KEYS.items():
            out[f"{name}|{key}"] = ds[column].to_numpy()
    print(f"total {total:.1f} s CPU")
    if save is not None:
        np.savez(save, **out)


def compare(a: Path, b: Path) -> None:
    """Print the largest differences of two saved runs, per variant."""
    x, y = np.load(a), np.load(b)
    names = sorted({k.split("|")[0] for k in x.files} & {k.split("|")[0] for k in y.files})
    for name in names:
        line = [f"{name:28s}"]
        for key in ("Q_over_P", "drift", "slip", "series_tip_x", "series_Q"):
            d = np.abs(x[f"{name}|{key}"] - y[f"{name}|{key}"])
            same_nan = np.array_equal(np.isnan(x[f"{name}|{key}"]), np.isnan(y[f"{name}|{key}"]))
            line.append(f"{key} {np.nanmax(d) if np.any(np.isfinite(d)) else 0.0:.2e}"
                        + ("" if same_nan else " (NaN pattern differs)"))
        line.append("converged " + ("identical" if np.array_equal(
            x[f"{name}|converged"], y[f"{name}|converged"]) else "DIFFER"))
        same = np.array_equal(x[f"{name}|case"], y[f"{name}|case"])
        line.append("cases " + ("identical" if same else "DIFFER"))
        print("  ".join(line))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--numpy", action="store_true", help="friction kernels off")
    parser.add_argument("--save", type=Path, help="save the results (.npz)")
    parser.add_argument("--only", help="run only this variant label (e.g. default)")
    parser.add_argument("--persistent", action="store_true",
                        help="also the default variant with contact_choice=persistent")
    parser.add_argument("--compare", nargs=2, type=Path, help="compare two saved runs")
    args = parser.parse_args()
    if args.compare:
        compare(*args.compare)
        return
    if args.numpy:
        from solvers import _friction_kernels

        _friction_kernels.set_enabled(False)
    run(args.save, args.only, args.persistent)


if __name__ == "__main__":
    main()
