"""Benchmark: the compiled (numba) kernels of the stick-slip friction solvers against their
numpy path, in one run.

Runs the default variant of ``coulomb`` and ``viscous`` on the bundled synthetic campaign
(two 0.2 m x 0.01 m PET strips) once with the numpy path (:func:`solvers._friction_kernels.
set_enabled` False) and once with the kernels, and prints per sample the CPU seconds of each
path, their ratio new/old and the largest difference of the results: per field of
:class:`solvers.friction.StickSlipRun` (Q/P, drift and slip per loading point; the Q, P and
tip series per time step), max |new − old| / max |old| over the field (lengths: over at least
:data:`LENGTH_FLOOR`; their largest absolute difference is printed too), and whether the
contact cases of every step agree. The kernels are compiled (or loaded from their cache)
before the timed runs; that first-call time is printed separately. Run on demand:
``python benchmarks/bench_friction.py [--cold] [NAME ...]`` (NAMEs: friction solvers, default
``coulomb viscous``; the plug-in laws ``bridson-harmon`` (its own Newton iterations compiled in
:mod:`solvers._bridson_kernels`, on the same switch) and ``projective-friction`` (the kernels
through :func:`solvers.friction.incremental_system`); ``--cold``: delete the kernels' numba
cache in ``solvers/__pycache__`` first, to time a cold compile).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import solvers.friction as friction
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.stick_slip import reduce as protocol
from physval_data.protocols.stick_slip.grade import DRIFT_TOLERANCE
from physval_data.registry import registry
from solvers import _friction_kernels as kernels
from solvers.friction_bridson_harmon import BridsonHarmonContact

CAMPAIGN = Path(__file__).resolve().parents[1] / "experiments" / "stick_slip" / \
    "synthetic-pet-85deg"
FIELDS = ("Q_over_P", "drift", "slip", "Q", "P", "tip_x", "tip_z", "time")
LENGTHS = ("drift", "slip", "tip_x", "tip_z")
LENGTH_FLOOR = DRIFT_TOLERANCE
"""Smallest scale of a length field, the grade's drift tolerance [L]: a stuck tip's drift or a
touching tip's height is round-off around zero, where a relative difference means nothing."""


def _runs(name: str, inputs, compiled: bool) -> list[tuple[float, friction.StickSlipRun]]:
    """CPU seconds and run of every sample of ``inputs`` under one path."""
    previous = kernels.set_enabled(compiled)
    original = friction.simulate_stick_slip
    out: list[tuple[float, friction.StickSlipRun]] = []

    def timed(*args, **kwargs) -> friction.StickSlipRun:
        start = time.process_time()
        run = original(*args, **kwargs)
        out.append((time.process_time() - start, run))
        return run

    friction.simulate_stick_slip = timed
    try:
        registry().get(name).run("stick_slip", inputs)
    finally:
        friction.simulate_stick_slip = original
        kernels.set_enabled(previous)
    return out


def _difference(old: friction.StickSlipRun, new: friction.StickSlipRun
                ) -> tuple[float, str, float]:
    """Largest normwise relative difference over :data:`FIELDS`, the field it is in, and the
    largest absolute difference of the length fields [L]."""
    worst, where, length = 0.0, "", 0.0
    for key in FIELDS:
        a, b = getattr(old, key), getattr(new, key)
        if a.shape != b.shape:
            return np.inf, f"{key} (shape {a.shape} vs {b.shape})", np.inf
        finite = np.isfinite(a) & np.isfinite(b)
        if not np.array_equal(np.isfinite(a), np.isfinite(b)):
            return np.inf, f"{key} (NaN pattern)", np.inf
        if not finite.any():
            continue
        scale = float(np.max(np.abs(a[finite])))
        if key in LENGTHS:
            scale = max(scale, LENGTH_FLOOR)
        absolute = float(np.max(np.abs(a[finite] - b[finite])))
        if key in LENGTHS:
            length = max(length, absolute)
        gap = absolute / (scale if scale > 0 else 1.0)
        if gap > worst:
            worst, where = gap, key
    return worst, where, length


def _warm_up() -> tuple[float, float]:
    """Compile (or load from the cache) the kernels on a short run; wall and CPU seconds."""
    start, cpu = time.perf_counter(), time.process_time()
    previous = kernels.set_enabled(True)
    try:
        for law, eta in (("coulomb", 0.0), ("viscous", 1.0), (BridsonHarmonContact(100.0), 0.0)):
            friction.simulate_stick_slip(2.0, 1.4, 0.5, [0.01], law=law, n_elements=10,
                                         step_time=0.2, dt=0.05, eta=eta)
    finally:
        kernels.set_enabled(previous)
    return time.perf_counter() - start, time.process_time() - cpu


def main(names: tuple[str, ...] = ("coulomb", "viscous"), cold: bool = False) -> None:
    """Print one line per solver and sample, then the totals per solver."""
    if not kernels.AVAILABLE:
        print("numba is not importable: nothing to compare")
        return
    if cold:
        cache = Path(kernels.__file__).parent / "__pycache__"
        for module in ("_friction_kernels", "_bridson_kernels"):
            for path in list(cache.glob(f"{module}.*.nbi")) + list(cache.glob(f"{module}.*.nbc")):
                path.unlink()
    wall, cpu = _warm_up()
    print(f"kernels first call ({'cold compile' if cold else 'compile or cache load'}): "
          f"{wall:.2f} s wall, {cpu:.2f} s CPU")
    measured = reduce_campaign(read_campaign(CAMPAIGN))
    inputs = protocol.sweep_inputs(measured)
    samples = list(dict.fromkeys(inputs["sample_id"]))
    print(f"{'solver':19s} {'sample':10s} {'numpy [s]':>9s} {'numba [s]':>9s} {'new/old':>7s} "
          f"{'max rel diff':>12s} field     {'lengths [L]':>11s} cases")
    for name in names:
        old = _runs(name, inputs, False)
        new = _runs(name, inputs, True)
        for sample, (t_old, r_old), (t_new, r_new) in zip(samples, old, new, strict=True):
            gap, where, length = _difference(r_old, r_new)
            same = r_old.case.shape == r_new.case.shape and bool(np.all(r_old.case == r_new.case))
            print(f"{name:19s} {sample:10s} {t_old:9.2f} {t_new:9.2f} {t_new / t_old:7.3f} "
                  f"{gap:12.2e} {where:9s} {length:11.1e} {'same' if same else 'DIFFER'}",
                  flush=True)
        t_old = sum(t for t, _ in old)
        t_new = sum(t for t, _ in new)
        print(f"{name:19s} {'(sweep)':10s} {t_old:9.2f} {t_new:9.2f} {t_new / t_old:7.3f}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(tuple(a for a in args if not a.startswith("--")) or ("coulomb", "viscous"),
         cold="--cold" in args)
