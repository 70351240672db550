"""The compiled kernels of the discrete-shell Newton step against its numpy path.

:mod:`solvers.discrete_shell._kernels` computes the total energy's terms, its gradient and
the free-dof Hessian with the numpy path's formulas in the same operation order, so the
results must be equal bit for bit (not just close): the solver's iterates, and so every
reported H and W, are then those of the numpy path.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import numpy_then_kernels

from solvers.discrete_shell import _kernels as kernels
from solvers.discrete_shell.bending import BENDING_MODELS, HingeModel, hinge_hessian_blocks
from solvers.discrete_shell.membrane import membrane_hessian_blocks
from solvers.discrete_shell.solve import (
    _build,
    _energy,
    _gradient,
    _hessian,
    simulate_cantilever_plate_sweep,
)

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not importable")

PLATE = dict(length=0.1, width=0.04, thickness=1e-4, density=1380.0, young_modulus=4e9,
             poisson_ratio=0.35)


def _both(call):
    """``call()`` on the numpy path, then with the kernels."""
    return numpy_then_kernels(kernels, call)


@needs_numba
@pytest.mark.parametrize("mesh", ["regular", "irregular"])
@pytest.mark.parametrize("bending", BENDING_MODELS)
def test_energy_gradient_hessian_bitwise_equal(bending, mesh):
    p = _build(**PLATE, mesh_x=7, bending=bending, mesh=mesh, gravity=9.80665, seed=2)
    rng = np.random.default_rng(5)
    x = p.mesh.rest + 0.003 * rng.standard_normal(p.mesh.rest.shape)
    x[:, 2] += 0.02 * np.sin(20.0 * p.mesh.rest[:, 0])
    old, new = _both(lambda: (_energy(p, x, 0.6), _gradient(p, x, 0.6), _hessian(p, x)))
    assert old[0] == new[0]
    assert np.array_equal(old[1], new[1])
    assert np.array_equal(old[2].indptr, new[2].indptr)
    assert np.array_equal(old[2].indices, new[2].indices)
    assert np.array_equal(old[2].data, new[2].data)
    blocks = _both(lambda: [membrane_hessian_blocks(p.membrane, x)]
                   + ([hinge_hessian_blocks(p.bending, x)] if isinstance(p.bending, HingeModel)
                      else []))
    assert all(np.array_equal(a, b) for a, b in zip(*blocks, strict=True))


@needs_numba
def test_sweep_bitwise_equal():
    """A short sweep (Newton from the predictor, warm starts, saddle check) on both paths."""
    lengths = np.array([0.08, 0.12, 0.2])

    def sweep():
        sols = simulate_cantilever_plate_sweep(lengths, None, 1e-4, 1380.0, 4e9, 0.35,
                                               mesh_x=6, bending="arcsim-fixed")
        return [(s.H, s.W, s.newton_iterations) for s in sols]

    old, new = _both(sweep)
    assert old == new


def test_max_column_sum_equals_scipy_bitwise():
    import scipy.sparse as sp

    from solvers.discrete_shell.solve import _max_column_sum

    for seed, density in ((1, 0.2), (2, 0.02)):
        a = sp.random(60, 60, density=density, random_state=seed, format="csc")
        a = sp.csc_matrix(a - 0.5 * sp.identity(60))
        assert _max_column_sum(a) == float(abs(a).sum(axis=0).max())
