"""Benchmark: the plate route's tilted clamp (``discrete-shell`` on lateral buckling).

1. The bundled lateral-buckling sweep
   (``experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates``) of ``discrete-shell``
   as ``physval report`` runs it (the variant's run, then the half-resolution run of its
   u_num), with the tilt path (now) and threshold-only (before: the same route with no tilt
   model and only the tilt-0 readings applicable), CPU and wall seconds of each.
2. The narrow limit: a strip of w/L = 0.05, w/h = 10 at Γ* = 8 along the tilts 90 … 0°,
   the Koiter plate and the hinge shells against ``kirchhoff-rod-3d`` with the narrow strip's
   rigidities B = (1 − ν²) D w, C = 2 (1 − ν) D w: the largest difference over the largest
   rod reading (the hinge shells do not converge to the plate: eq. (1) costs 3x on a cylinder).

Run on demand: ``python benchmarks/bench_plate_tilt.py [key=value,... ...] [--skip-narrow]``
(variants of ``discrete-shell``; default: its default variant).
"""

from __future__ import annotations

import sys
import tempfile
import time

import numpy as np
import pandas as pd

from physval_data.ingest import ingest_campaign
from physval_data.protocols.lateral_buckling import reduce as lateral_buckling
from physval_data.registry import registry
from physval_data.scoring import grade
from physval_data.store import Store
from solvers._plate_lateral import run_lateral
from solvers.discrete_shell.lateral import hinge_lateral_model

CAMPAIGN = "experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates"
NU = 0.35


def _threshold_only(solver, inputs, variant):
    """The route as it was: no tilt model, tilt-0 strips applicable."""
    model = hinge_lateral_model(int(variant["mesh_x"]), str(variant["bending"]),
                                str(variant["mesh"]))
    model = type(model)(model.threshold, model.mesh_x, model.order, None)
    applicable = ((inputs["cross_section"] == "rectangle") & (inputs["tilt"] == 0.0)).to_numpy()
    return run_lateral(inputs, applicable, variant, solver.name, model)


def _timed(run, solver, inputs, variant, measured):
    """The run and its u_num run as :func:`physval_data.simulate.numerical_uncertainty` does
    (half the resolution, Richardson at the solver's order), timed; then graded."""
    cpu, wall = time.process_time(), time.perf_counter()
    ds = run(inputs, variant)
    coarse = dict(variant, mesh_x=max(2, int(variant["mesh_x"]) // 2))
    fine_cpu = time.process_time() - cpu
    unum = {name: np.abs(ds[name].to_numpy() - run(inputs, coarse)[name].to_numpy())
            / (2.0**solver.order - 1.0) for name in lateral_buckling.OBSERVABLES}
    for name, value in unum.items():
        ds[f"{name}_unum"] = ("point", value)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    score = grade(measured, ds)
    return cpu, fine_cpu, wall, score, int(ds["converged"].sum())


def sweep(variants: list[dict]) -> None:
    store = Store(tempfile.mkdtemp())
    measured = store.get(ingest_campaign(CAMPAIGN, store).put.id)
    inputs = lateral_buckling.sweep_inputs(measured)
    solver = registry().get("discrete-shell")
    for given in variants:
        variant = solver.resolve_variant(given)
        for label, run in (("threshold only (before)",
                            lambda i, v: _threshold_only(solver, i, v)),
                           ("with the tilt path (now)",
                            lambda i, v: solver.run("lateral_buckling", i, **v))):
            cpu, fine, wall, score, ok = _timed(run, solver, inputs, variant, measured)
            print(f"discrete-shell {given or 'default'}, {label}: {cpu:.1f} s CPU"
                  f" ({fine:.1f} s the run, the rest u_num's), {wall:.1f} s wall;"
                  f" grade {score.attrs['grade']}, tilt grade"
                  f" {score.attrs.get('tilt_grade', '-')}, {ok}/{len(inputs)} converged",
                  flush=True)


def narrow() -> None:
    from physval_data.reference.rod3d_stability import tilted_clamp_sweep as rod_sweep
    from solvers.discrete_shell.lateral_tilt import hinge_tilt_path
    from solvers.discrete_shell.solve import gravito_bending
    from solvers.koiter_shell.lateral import tilted_clamp_sweep
    from solvers.koiter_shell.solve import _build

    w, h, gamma_dw, young, density = 0.05, 0.005, 8.0, 1e9, 1000.0
    rigidity = young * h**3 / (12.0 * (1.0 - NU**2))
    g = gamma_dw * rigidity / (density * h)
    tilts = np.radians([90.0, 60.0, 30.0, 10.0, 3.0, 0.0])
    rod, _ = rod_sweep(gamma_dw / (1.0 - NU**2), tilts, 30, torsion_ratio=2.0 / (1.0 + NU),
                       strong_ratio=(w / h) ** 2)
    print("narrow limit, w/L 0.05, w/h 10, Γ* 8; tilts", np.degrees(tilts).round().tolist())
    print(f"  kirchhoff-rod-3d              {np.round(rod, 4).tolist()}")
    args = (1.0, w, h, density, young, NU)
    for mesh_x, across in ((20, 3), (40, 5)):
        cpu = time.process_time()
        problem = _build(*args, mesh_x=mesh_x, mesh="regular", gravity=g, seed=0,
                         across=across)
        plate = tilted_clamp_sweep(problem, gravito_bending(1.0, *args[2:], g), tilts)
        print(f"  koiter-shell {mesh_x}x{across}  {time.process_time() - cpu:5.1f} s"
              f" {np.round(plate, 4).tolist()}  max diff / max rod"
              f" {np.max(np.abs(plate - rod)) / np.max(np.abs(rod)):.4f}")
    row = pd.Series(dict(width=w, thickness=h, density=density, young_modulus=young,
                         poisson_ratio=NU, gravity=g))
    for bending in ("grinspun", "grinspun-heights", "arcsim"):
        for mesh_x in (20, 60):
            cpu = time.process_time()
            try:
                plate = hinge_tilt_path(row, 1.0, tilts, bending=bending, mesh_x=mesh_x)
            except Exception as exc:  # noqa: BLE001 - a benchmark reports and goes on
                print(f"  discrete-shell {bending} mesh_x {mesh_x}: {exc}")
                continue
            print(f"  discrete-shell {bending:16s} mesh_x {mesh_x}"
                  f" {time.process_time() - cpu:5.1f} s {np.round(plate, 4).tolist()}"
                  f"  max diff / max rod {np.max(np.abs(plate - rod)) / np.max(np.abs(rod)):.3f}")


def main(argv: list[str]) -> None:
    variants = [dict(kv.split("=") for kv in a.split(",")) for a in argv if "=" in a] or [{}]
    for v in variants:
        if "mesh_x" in v:
            v["mesh_x"] = int(v["mesh_x"])
    sweep(variants)
    if "--skip-narrow" not in argv:
        narrow()


if __name__ == "__main__":
    main(sys.argv[1:])
