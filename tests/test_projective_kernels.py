"""The compiled time step of ``projective-friction`` (:mod:`solvers._projective_kernels`)
equals its numpy path (:meth:`solvers.friction_projective.ProjectiveFrictionContact.solve_step`):
the same cases, flags and, to round-off, the same forces and tip path."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import numpy_then_kernels
from scipy.linalg import cho_factor, cho_solve, lu_factor, lu_solve

from solvers import _friction_kernels as kernels
from solvers import _projective_kernels as pk
from solvers import friction_projective
from solvers.friction import simulate_stick_slip
from solvers.friction_projective import ProjectiveFrictionContact, coulomb_local_step

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not importable")


@needs_numba
@pytest.mark.parametrize("choice", ["take-off", "persistent"])
@pytest.mark.parametrize("iterations", [2, 8])
def test_a_short_stick_slip_run_matches_the_numpy_path(choice, iterations):
    """First contact at the edge of take-off (take-off: the tip hops), a stuck point, a
    sliding point (μ = 0.15) and unloading: 2 iterations leave every point unconverged."""
    dy = np.array([1e-4, 0.08, 0.2, 0.05])

    def run():
        return simulate_stick_slip(3.5, np.radians(85.0), 0.15, dy,
                                   law=ProjectiveFrictionContact(iterations, choice),
                                   n_elements=6, step_time=1.5, dt=0.1, damping=0.02)

    plain, compiled = numpy_then_kernels(kernels, run)
    np.testing.assert_array_equal(compiled.case, plain.case)
    np.testing.assert_array_equal(compiled.converged, plain.converged)
    assert compiled.message == plain.message
    expected = {"stick", "slide+", "slide-"} | ({"free"} if choice == "take-off" else set())
    assert set(plain.case) == expected
    for key in ("tip_x", "tip_z", "Q", "P", "Q_over_P", "drift", "slip"):
        a, b = getattr(plain, key), getattr(compiled, key)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9, equal_nan=True, err_msg=key)
    if iterations == 2:
        assert not plain.converged.all()


@needs_numba
def test_the_local_step_matches_coulomb_local_step_in_every_case():
    rng = np.random.default_rng(3)
    seen = set()
    for k in range(400):
        a = rng.normal(size=(2, 2))
        delassus = a @ a.T + (0.0 if k % 4 else 1e-3) * np.eye(2)
        if k % 5 == 0:  # indefinite, as W from the LU fallback can be: "projected" occurs
            delassus = a
        elif k % 7 == 0:  # nearly rank one, as the strip's tip (|W_nt| / √(W_tt W_nn) ≈ 1)
            v = rng.normal(size=2)
            delassus = np.outer(v, v) + 1e-6 * np.eye(2)
        free = rng.normal(size=2)
        mu = float(rng.uniform(0.1, 1.5))
        for stick_first in (False, True):
            force, case = coulomb_local_step(free, delassus, mu, stick_first=stick_first)
            ft, fn, code = pk.local_step(free, delassus, mu, stick_first)
            assert pk.LOCAL_CASES[code] == case
            np.testing.assert_allclose([ft, fn], force, rtol=1e-9, atol=1e-12)
            seen.add(case)
    assert seen == set(pk.LOCAL_CASES)
    assert pk._SLACK == friction_projective._SLACK  # the same tolerances of the tests
    # an exactly singular W: numpy raises, the kernel gives up (the solver runs numpy there)
    assert pk.local_step(np.array([0.1, -0.2]), np.zeros((2, 2)), 0.5, False)[2] == -1
    with pytest.raises(np.linalg.LinAlgError):
        coulomb_local_step(np.array([0.1, -0.2]), np.zeros((2, 2)), 0.5)


@needs_numba
def test_the_factor_once_solves_match_scipy():
    """Cholesky where positive definite; LU (the numpy path's fallback) where not."""
    rng = np.random.default_rng(5)
    a = rng.normal(size=(12, 12))
    spd, indefinite = a @ a.T + np.eye(12), a + a.T
    rhs = rng.normal(size=12)
    low, positive = pk._cholesky(spd)
    assert positive
    np.testing.assert_allclose(pk._cholesky_solve(low, rhs),
                               cho_solve(cho_factor(spd), rhs), rtol=1e-10)
    assert not pk._cholesky(indefinite)[1]
    with pytest.raises(np.linalg.LinAlgError):
        cho_factor(indefinite)
    lu, perm, regular = pk._lu(indefinite)
    assert regular
    np.testing.assert_allclose(pk._lu_solve(lu, perm, rhs),
                               lu_solve(lu_factor(indefinite), rhs), rtol=1e-9)
    assert not pk._lu(np.zeros((3, 3)))[2]
