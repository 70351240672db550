"""The compiled kernels of the 3D Kirchhoff rod against its numpy path.

Equivalence checks (numpy against compiled, the same formulas); the rod's physics is tested
against closed forms in ``test_rod3d`` and the protocols' tests.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import numpy_then_kernels

from physval_data.reference import _rod3d_kernels as kernels
from physval_data.reference import rod3d
from physval_data.reference.rod3d_energy import Rod3DEnergy, expm_so3

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not importable")


def _both(call):
    """``call()`` on the numpy path, then with the kernels."""
    return numpy_then_kernels(kernels, call)


def _rod(n: int, warping: float, rng) -> tuple[Rod3DEnergy, np.ndarray]:
    h = np.diff(np.linspace(0.0, 1.0, n + 1) ** 1.3)
    problem = Rod3DEnergy(h=h, gamma=23.0, stiffness=np.array([1.0, 40.0, 0.7]),
                          natural=rng.standard_normal((n, 3)), clamp=expm_so3([0.1, -0.4, 0.3]),
                          end_load=0.5, warping=warping)
    frames = expm_so3(rng.standard_normal((n + 1, 3)))
    return problem, frames


@needs_numba
@pytest.mark.parametrize("warping", [0.0, 0.02])
@pytest.mark.parametrize("n", [1, 2, 7, 30])
def test_gradient_hessian_and_energy_match_the_numpy_path(n, warping):
    rng = np.random.default_rng(n)
    problem, frames = _rod(n, warping, rng)
    (g0, h0), (g1, h1) = _both(lambda: problem.gradient_hessian(frames))
    scale = np.max(np.abs(h0))
    np.testing.assert_allclose(g1, g0, rtol=1e-12, atol=1e-12 * np.max(np.abs(g0)))
    np.testing.assert_allclose(h1, h0, rtol=1e-12, atol=1e-12 * scale)
    e0, e1 = _both(lambda: problem.energy(frames))
    assert e1 == pytest.approx(e0, rel=1e-12)


@needs_numba
def test_rotation_and_banded_form_match_the_numpy_path():
    rng = np.random.default_rng(3)
    problem, frames = _rod(9, 0.0, rng)
    free = rng.random(3 * problem.n) < 0.7
    x = 0.3 * rng.standard_normal(int(free.sum()))
    x[0] = 1e-6  # the small-angle series of the exponential
    a, b = _both(lambda: rod3d._rotate(frames, free, x))
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-14)
    _, hess = problem.gradient_hessian(frames)
    a, b = _both(lambda: rod3d._banded(hess[np.ix_(free, free)]))
    assert a.shape == b.shape and np.array_equal(a, b)
