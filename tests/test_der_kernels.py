"""The compiled DER kernels (solvers._der_kernels) against the numpy path of solvers.der_energy."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import _der_kernels
from solvers.der_energy import (
    elastic_energy,
    elastic_gradient,
    elastic_hessian,
    frames_of,
)
from solvers.discrete_elastic_rod import reference_frequency, simulate_cantilever
from tests.test_discrete_elastic_rod import MU, B, C, length_for, random_state

pytestmark = pytest.mark.skipif(not _der_kernels.AVAILABLE, reason="numba not installed")


@pytest.fixture
def both_paths():
    """Call ``f`` with the kernels off, then on; restore the setting."""
    previous = _der_kernels.enabled()

    def run(f):
        _der_kernels.set_enabled(False)
        slow = f()
        _der_kernels.set_enabled(True)
        return slow, f()

    yield run
    _der_kernels.set_enabled(previous)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernels_agree_with_numpy_to_round_off(both_paths, seed):
    q, rod, frames = random_state(12, seed)
    moved = q + 1e-2 * np.random.default_rng(seed).normal(size=(3, q.size))
    (e0, g0, gb0, f0), (e1, g1, gb1, f1) = both_paths(lambda: (
        elastic_energy(moved[0], rod, frames), elastic_gradient(moved[0], rod, frames),
        elastic_gradient(moved, rod, frames), frames_of(moved[1], frames)))
    assert abs(e1 - e0) <= 1e-13 * abs(e0)
    scale = np.max(np.abs(gb0))
    assert np.max(np.abs(g1 - g0)) <= 1e-13 * scale
    assert np.max(np.abs(gb1 - gb0)) <= 1e-13 * scale
    assert gb1.shape == moved.shape
    for a, b in ((f0.tangents, f1.tangents), (f0.u, f1.u), (f0.ref_twist, f1.ref_twist)):
        assert np.max(np.abs(a - b)) <= 1e-13 * max(1.0, np.max(np.abs(a)))


@pytest.mark.parametrize("n", [4, 5, 15])
def test_kernel_hessian_agrees_with_the_numpy_coloured_hessian(both_paths, n):
    q, rod, frames = random_state(n, 4)
    steps = np.full(q.size, 1e-6)
    h0, h1 = both_paths(lambda: elastic_hessian(q, rod, frames, 7, steps))
    assert h1.shape == h0.shape
    # central differences amplify the round-off of the gradient by ~1/h
    assert np.max(np.abs(h1 - h0)) <= 1e-8 * np.max(np.abs(h0))


def test_cantilever_with_and_without_kernels_agree_to_tol(both_paths):
    length = length_for(10.0)
    dt = 1.0 / reference_frequency(length, B, MU, 9.80665)
    slow, fast = both_paths(lambda: simulate_cantilever(length, B, C, MU, 12, time_step=dt))
    assert abs(fast.H - slow.H) < 2e-9 * length
    assert abs(fast.W - slow.W) < 2e-9 * length
