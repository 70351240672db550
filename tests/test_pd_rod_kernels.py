"""The compiled time stepping of ``projective-dynamics`` (:mod:`solvers._pd_rod_kernels`) equals
its numpy path (:func:`solvers.projective_dynamics.simulate_cantilevers`): the same step
counts, flags and messages and, to round-off, the same positions."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import numpy_then_kernels

from physval_data.errors import ConvergenceError
from solvers import _pd_rod_kernels as kernels
from solvers.projective_dynamics import simulate_cantilevers

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not importable")
G0 = 9.80665


@needs_numba
@pytest.mark.parametrize("curvatures", [0.0, [0.0, 2.5, -4.0]],
                         ids=["straight", "curved"])
def test_a_short_run_matches_the_numpy_path(curvatures):
    """Three cases (Γ = 0.5, 3, 20; a straight, an upward and a downward curled one) with a
    loose static criteria (tol 1e-4, static_tol 1e-2), so that the run is short: the straight
    start puts exactly zero Laplacians in the first iteration (the curved rods' bending
    projection then takes its fallback direction); Γ = 3 and 20 with 8 iterations per step
    are stationary but out of equilibrium."""
    def run():
        return simulate_cantilevers([1.0, 0.8, 1.2], [1.0, 0.7, 1.0],
                                    np.array([0.5, 3.0 * 0.7 / 0.8**3, 20.0 / 1.2**3]) / G0,
                                    8, iterations=8, time_step=0.5, tol=1e-4, static_tol=1e-2,
                                    natural_curvatures=curvatures)

    plain, compiled = numpy_then_kernels(kernels, run)
    kinds = [type(r).__name__ for r in plain]
    assert kinds == [type(r).__name__ for r in compiled]
    assert "ConvergenceError" in kinds and "PDRodSolution" in kinds
    for a, b in zip(plain, compiled, strict=True):
        if isinstance(a, ConvergenceError):
            assert str(a) == str(b)
            continue
        assert (a.steps, a.converged) == (b.steps, b.converged)
        assert a.steps > 20
        np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-12)
        assert b.static_correction == pytest.approx(a.static_correction, rel=1e-6, abs=1e-12)


@needs_numba
def test_a_run_that_is_never_stationary_gives_the_same_error():
    def run():
        return simulate_cantilevers([1.0], 1.0, 5.0 / G0, 10, iterations=4, max_steps=6,
                                    natural_curvatures=1.0)

    (plain,), (compiled,) = numpy_then_kernels(kernels, run)
    assert isinstance(plain, ConvergenceError) and "not stationary after 6 steps" in str(plain)
    assert str(compiled) == str(plain)
