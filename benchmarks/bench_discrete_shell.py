"""Benchmark: the ``discrete-shell`` cantilever sweeps of ``physval report``, new path against
the former one, measured in the same run.

For each report variant of ``discrete-shell`` (or those named on the command line as
``key=value,...``), solve every strip sample of the bundled campaign once with the former
Newton-step path (complex-step hinge Hessian one direction at a time, directional membrane
Hessian, COO assembly of the full 3n × 3n matrix then slicing out the free dofs, SuperLU with
its default COLAMD ordering) and once with the current one (forward-mode hinge Hessian,
closed-form membrane blocks scattered into the free-dof CSC pattern fixed per mesh,
symmetric-mode SuperLU; with numba, computed and scattered by the compiled kernels of
:mod:`solvers.discrete_shell._kernels`, bit for bit the numpy path's, which
``benchmarks/bench_shell_kernels.py`` times against it). Energy and gradient are the current
ones in both (their former versions cost about 10 % more), so the ratio slightly understates
the change. Prints CPU and wall seconds of both, their ratio, the Newton iterations and the
largest relative difference of H and W between the two.

Run on demand: ``python benchmarks/bench_discrete_shell.py [bending=linear,mesh_x=20 ...]``.
``--quick`` runs the default variant only.
"""

from __future__ import annotations

import sys
import tempfile
import time
from contextlib import contextmanager

import numpy as np

import solvers.discrete_shell.solve as shell_solve
from physval_data.ingest import ingest_campaign
from physval_data.protocols.cantilever import reduce as cantilever
from physval_data.registry import registry
from physval_data.store import Store
from solvers.discrete_shell.bending import HingeModel, hinge_hessian_blocks_complex_step
from solvers.discrete_shell.membrane import membrane_hessian_blocks_directional
from solvers.discrete_shell.mesh import assemble_blocks

CAMPAIGN = "experiments/cantilever/synthetic-pet-acetate-vps"


def _former_hessian(p, x):
    """The Newton-step Hessian as it was built before this benchmark's change."""
    n = len(x)
    h = assemble_blocks(p.membrane.triangles, membrane_hessian_blocks_directional(p.membrane, x),
                        n)
    if isinstance(p.bending, HingeModel):
        h = h + assemble_blocks(p.bending.hinges, hinge_hessian_blocks_complex_step(p.bending, x),
                                n)
    else:
        h = h + p.bending.q
    return h[p.free][:, p.free].tocsc()


@contextmanager
def former_path():
    """Swap the solver's Hessian and SuperLU options for the former ones (benchmark only)."""
    hessian, options, diagonal = (shell_solve._hessian, shell_solve._SPLU_OPTIONS,
                                  shell_solve._USE_DIAGONAL)
    shell_solve._hessian, shell_solve._SPLU_OPTIONS = _former_hessian, {}
    shell_solve._USE_DIAGONAL = False
    try:
        yield
    finally:
        shell_solve._hessian, shell_solve._SPLU_OPTIONS = hessian, options
        shell_solve._USE_DIAGONAL = diagonal


def _sweep(inputs, variant):
    """Every strip sample's sweep; (H, W, Newton iterations, CPU s, wall s)."""
    H, W, its = [], [], 0
    cpu, wall = time.process_time(), time.perf_counter()
    for _, rows in inputs.groupby("sample_id", sort=False):
        first = rows.iloc[0]
        if first["cross_section"] != "rectangle":
            continue
        lengths = rows["length"].to_numpy()
        sols = shell_solve.simulate_cantilever_plate_sweep(
            lengths, shell_solve.DEFAULT_WIDTH_RATIO * lengths, float(first["thickness"]),
            float(first["density"]), float(first["young_modulus"]),
            float(first["poisson_ratio"]), mesh_x=int(variant["mesh_x"]),
            bending=variant["bending"], mesh=variant["mesh"], gravity=float(first["gravity"]))
        H += [s.H for s in sols]
        W += [s.W for s in sols]
        its += sum(s.newton_iterations for s in sols)
    return (np.array(H), np.array(W), its, time.process_time() - cpu,
            time.perf_counter() - wall)


def _selected(variants, args):
    if not args:
        return variants
    wanted = [dict(a.split("=") for a in arg.split(",")) for arg in args]
    return [v for v in variants
            if any(all(str(v[k]) == val for k, val in w.items()) for w in wanted)]


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(tmp)
        measured = store.get(ingest_campaign(CAMPAIGN, store).put.id)
    inputs = cantilever.sweep_inputs(measured)
    variants = registry().get("discrete-shell").sweep_variants()
    variants = variants[:1] if "--quick" in sys.argv else _selected(variants, args)
    print(f"{CAMPAIGN}: {int((inputs['cross_section'] == 'rectangle').sum())} strip points")
    print(f"{'variant':<32} {'former cpu':>10} {'new cpu':>8} {'ratio':>6} {'wall':>13}"
          f" {'newton its':>11} {'max rel dH':>10} {'dW':>8}")
    totals = np.zeros(2)
    for variant in variants:
        with former_path():
            h0, w0, it0, cpu0, wall0 = _sweep(inputs, variant)
        h1, w1, it1, cpu1, wall1 = _sweep(inputs, variant)
        totals += (cpu0, cpu1)
        name = f"{variant['bending']}/{variant['mesh']}/{variant['mesh_x']}"
        print(f"{name:<32} {cpu0:9.1f}s {cpu1:7.1f}s {cpu0 / cpu1:5.2f}x"
              f" {wall0:6.1f}→{wall1:5.1f}s {it0:5d}→{it1:5d}"
              f" {np.max(np.abs(h1 / h0 - 1)):10.1e} {np.max(np.abs(w1 / w0 - 1)):8.1e}",
              flush=True)
    print(f"{'all':<32} {totals[0]:9.1f}s {totals[1]:7.1f}s {totals[0] / totals[1]:5.2f}x")


if __name__ == "__main__":
    main()
