"""Benchmark: the plate Newton of ``discrete-shell`` and ``adaptive-shell`` on the bundled
cantilever campaign, the current path against the one before it, measured in the same run.

The former path (restored here by :func:`former_path`, benchmark only): the elastica predictor
with one continuation level for 5 < Γ* < 10 (it returned the Γ* = 5 shape there), every solve
of a sweep started from the imposed-cylinder stiffness ratio, the free dofs in their natural
order with SuperLU's threshold-pivoting factorisation ordered at every step, and the converged
step subject to the line search. The current path: the predictor continued to Γ*, the free
dofs in a fill-reducing order fixed per mesh with a diagonal-pivot factorisation (threshold
pivoting kept as the fall-back), the converged step taken whole; with ``--fit`` also a sweep's
solves started from the stiffness ratio fitted to the previous solution (off by default in the
solver: it reaches other equilibria at Γ ≥ 1000).

For each report variant (discrete-shell's, adaptive-shell's default and ``remesh=fixed``, and
adaptive-shell's convergence sizings 5 and 20), prints the CPU seconds of both paths, their
ratio, the Newton iterations, and the largest |ΔH/L|, |ΔW/L| between the two, with the points
(sample, Γ) where they differ by more than 1e-8.

Run on demand: ``nice python benchmarks/bench_plate_newton.py [discrete|adaptive] [--quick]
[--fit]`` (``--quick``: discrete-shell's default variant only).
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from contextlib import contextmanager

import numpy as np
from scipy.integrate import solve_bvp

import solvers.discrete_shell.predictor as predictor
import solvers.discrete_shell.solve as shell_solve
from physval_data.errors import ConvergenceError
from physval_data.ingest import ingest_campaign
from physval_data.protocols.cantilever import reduce as cantilever
from physval_data.registry import registry
from physval_data.store import Store
from solvers._sweep import run_by_sample
from solvers.discrete_shell.mesh import block_pattern

CAMPAIGN = "experiments/cantilever/synthetic-pet-acetate-vps"


def _former_elastica_angle(gamma: float, n: int = 401):
    """The predictor's elastica as it was: continuation levels ``geomspace(5, Γ, 1 + ⌊log Γ⌋)``
    (a single level, Γ = 5, for 5 < Γ < 10)."""
    s = np.linspace(0.0, 1.0, n)
    th = np.vstack([gamma * (s**3 / 6 - s**2 / 2 + s / 2), gamma * (s**2 / 2 - s + 0.5)])
    th = np.clip(th, -np.pi / 2, np.pi / 2)
    levels = [gamma] if gamma <= 5.0 else list(np.geomspace(5.0, gamma, 1 + int(np.log10(gamma))))
    for g in levels:
        def rhs(t, y, g=g):
            return np.vstack([y[1], -g * (1.0 - t) * np.cos(y[0])])

        def bc(ya, yb):
            return np.array([ya[0], yb[1]])

        sol = solve_bvp(rhs, bc, s, th, tol=1e-6, max_nodes=100000)
        if not sol.success:
            raise ConvergenceError(f"former predictor: elastica solve failed at Γ={g:g}")
        th = sol.sol(s)
    return s, th[0]


def _former_pattern(pm, free):
    return free, block_pattern((pm.triangles, pm.hinges), len(pm.rest), free)


def _former_newton_at_load(p, x, lam, tol, max_iter):
    """``newton_at_load`` as it was: the converged step also had to pass the line search."""
    x = x.copy()
    flat = x.reshape(-1)
    e = shell_solve._energy(p, x, lam)
    step_norm = math.inf
    for it in range(1, max_iter + 1):
        g = shell_solve._gradient(p, x, lam)
        d, shifted, _ = shell_solve.newton_direction(shell_solve._hessian(p, x), g)
        step_norm = float(np.max(np.abs(d))) / p.length
        slope = float(np.dot(g, d))
        allowance = 1e-12 * abs(e)
        alpha = 1.0
        while True:
            trial = flat.copy()
            trial[p.free] += alpha * d
            xt = trial.reshape(x.shape)
            et = shell_solve._energy(p, xt, lam)
            if et <= e + 1e-4 * alpha * slope + allowance:
                break
            alpha *= 0.5
            if alpha < 1e-10:
                return x, it, False, step_norm
        x, flat, e = xt, trial, et
        if not shifted and alpha == 1.0 and step_norm <= tol:
            return x, it, True, step_norm
    return x, max_iter, False, step_norm


@contextmanager
def former_path():
    """Swap in the former predictor, dof order, factorisation and Newton (benchmark only)."""
    import solvers.discrete_shell.adaptive as adaptive

    saved = (predictor.elastica_angle, shell_solve._pattern, shell_solve._USE_DIAGONAL,
             shell_solve._FIT_RATIO, shell_solve.newton_at_load, adaptive.newton_at_load,
             adaptive.ordered_block_pattern)
    predictor.elastica_angle = _former_elastica_angle
    shell_solve._pattern = _former_pattern
    shell_solve._USE_DIAGONAL = False
    shell_solve._FIT_RATIO = False
    shell_solve.newton_at_load = adaptive.newton_at_load = _former_newton_at_load
    adaptive.ordered_block_pattern = lambda sets, n, free: (free, block_pattern(sets, n, free))
    shell_solve._PATTERNS.clear()
    try:
        yield
    finally:
        (predictor.elastica_angle, shell_solve._pattern, shell_solve._USE_DIAGONAL,
         shell_solve._FIT_RATIO, shell_solve.newton_at_load, adaptive.newton_at_load,
         adaptive.ordered_block_pattern) = saved
        shell_solve._PATTERNS.clear()


def _run(strips, solver, variant):
    """Every strip sample's sweep as the solver runs it: (H/L, W/L, iterations, CPU s)."""
    its = [0]

    def solve_sample(rows):
        lengths = rows["length"].to_numpy()
        sols = solver.sweep(lengths, shell_solve.DEFAULT_WIDTH_RATIO * lengths, rows.iloc[0],
                            variant)
        its[0] += sum(s.newton_iterations for s in sols)
        return [(s.H, s.W) for s in sols]

    cpu = time.process_time()
    h, w, _, _ = run_by_sample(strips, solve_sample)
    length = strips["length"].to_numpy()
    return h / length, w / length, its[0], time.process_time() - cpu


def _cases(which: str, quick: bool):
    cases = []
    if which in ("all", "discrete"):
        solver = registry().get("discrete-shell")
        variants = solver.sweep_variants()
        cases += [(solver, v) for v in (variants[:1] if quick else variants)]
    if which in ("all", "adaptive") and not quick:
        solver = registry().get("adaptive-shell")
        cases += [(solver, solver.resolve_variant({"remesh": r, "sizing": n}))
                  for r, n in (("adaptive", 10), ("fixed", 10), ("adaptive", 5),
                               ("adaptive", 20))]
    return cases


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    which = args[0] if args else "all"
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(tmp)
        measured = store.get(ingest_campaign(CAMPAIGN, store).put.id)
    inputs = cantilever.sweep_inputs(measured)
    strips = inputs[inputs["cross_section"] == "rectangle"]
    shell_solve._FIT_RATIO = "--fit" in sys.argv
    print(f"{CAMPAIGN}: {len(strips)} strip points")
    print(f"{'solver:variant':<44} {'former':>8} {'new':>7} {'ratio':>6} {'newton its':>12}"
          f" {'max|dH/L|':>9} {'|dW/L|':>8}  points differing > 1e-8 (sample, Γ)")
    totals = np.zeros(2)
    for solver, variant in _cases(which, "--quick" in sys.argv):
        with former_path():
            h0, w0, it0, cpu0 = _run(strips, solver, variant)
        h1, w1, it1, cpu1 = _run(strips, solver, variant)
        totals += (cpu0, cpu1)
        dh, dw = np.abs(h1 - h0), np.abs(w1 - w0)
        bad = np.flatnonzero(~((dh <= 1e-8) & (dw <= 1e-8)))
        where = [(strips["sample_id"].iloc[k], round(float(strips["gamma"].iloc[k]), 1))
                 for k in bad]
        name = f"{solver.name}:" + "/".join(str(v) for k, v in variant.items() if k != "width")
        print(f"{name:<44} {cpu0:7.1f}s {cpu1:6.1f}s {cpu0 / cpu1:5.2f}x {it0:5d}→{it1:5d}"
              f" {np.nanmax(dh):9.1e} {np.nanmax(dw):8.1e}  {where}", flush=True)
    print(f"{'all':<44} {totals[0]:7.1f}s {totals[1]:6.1f}s {totals[0] / totals[1]:5.2f}x")


if __name__ == "__main__":
    main()
