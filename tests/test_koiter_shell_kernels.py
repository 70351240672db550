"""The compiled kernels of the discrete Koiter bending energy against its numpy path.

:mod:`solvers.koiter_shell._kernels` computes the per-face energy, the gradient and the
per-face Hessian blocks with the formulas of :mod:`solvers.koiter_shell.bending`: the gradient
in the same operation order (the same bits), the energy and the Hessian to round-off (numpy's
``einsum`` and its complex functions may round differently; 1e-12 relative), on a
small irregular clamped mesh with random positions and director angles, for every measure of
the mid-edge angles.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import numpy_then_kernels

from solvers.discrete_shell.mesh import plate_mesh
from solvers.koiter_shell import _kernels as kernels
from solvers.koiter_shell.bending import (
    NORMALS,
    face_energies,
    koiter_bending,
    koiter_gradient,
    koiter_hessian,
    state,
)

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not importable")


def _model(normals: str, seed: int = 3):
    """A clamped irregular mesh (a rigid ghost column behind the clamp) and a random state."""
    pm = plate_mesh(0.1, 0.04, 6, "irregular", seed)
    clamped = pm.rest[:, 0] <= 0.0
    model = koiter_bending(pm.rest, pm.triangles, 1e-4, 5e9, 0.35, clamped=clamped,
                           normals=normals)
    rng = np.random.default_rng(seed)
    amplitude = 2e-3 if model.tangent else 5e-3  # the tangent measure: lifts stay positive
    q = state(model, pm.rest + amplitude * rng.standard_normal(pm.rest.shape),
              0.2 * rng.standard_normal(model.n_edges))
    return model, q


@needs_numba
@pytest.mark.parametrize("normals", NORMALS)
def test_energy_gradient_hessian_agree_with_numpy(normals):
    model, q = _model(normals)
    assert np.any(model.weight == 0.0) and np.any(model.own_share == 0.0)  # clamp, rigid
    old, new = numpy_then_kernels(kernels, lambda: (face_energies(model, q),
                                                    koiter_gradient(model, q),
                                                    koiter_hessian(model, q)))
    assert np.all(np.isfinite(old[0])) and np.any(old[0] > 0.0)
    assert np.max(np.abs(new[0] - old[0])) <= 1e-12 * np.max(old[0])
    assert np.array_equal(new[1], old[1])  # the same operations in the same order
    h_old, h_new = old[2].toarray(), new[2].toarray()
    assert np.array_equal(old[2].indptr, new[2].indptr)
    assert np.array_equal(old[2].indices, new[2].indices)
    assert np.max(np.abs(h_new - h_old)) <= 1e-12 * np.max(np.abs(h_old))
    if normals == "average":
        assert model.n_edges == 0 and len(q) == 3 * model.n_vertices
    else:  # the angle rows are there and non-trivial
        angles = slice(3 * model.n_vertices, None)
        assert np.max(np.abs(h_old[angles, angles])) > 0.0
        assert np.array_equal(new[1][angles] == 0.0, old[1][angles] == 0.0)


@needs_numba
def test_an_inadmissible_tangent_state_costs_inf_on_both_paths():
    """A director turned past its face's plane (lift ≤ 0) on a face with energy: +inf; the
    rigid faces behind the clamp stay 0 whatever their lift."""
    model, q = _model("edge-director-tan")
    free = 3 * model.n_vertices + np.flatnonzero(model.free_edges)
    q = q.copy()
    q[free[len(free) // 2]] = 2.0  # rad: past 90° from the averaged normal
    old, new = numpy_then_kernels(kernels, lambda: face_energies(model, q))
    assert np.any(np.isinf(old))
    assert np.array_equal(np.isinf(new), np.isinf(old))
    assert np.all(new[model.weight == 0.0] == 0.0)
    finite = np.isfinite(old)
    assert np.max(np.abs(new[finite] - old[finite])) <= 1e-12 * np.max(old[finite])


def test_physval_numba_0_runs_the_numpy_path():
    """``PHYSVAL_NUMBA=0``: the kernels are off at import and the numpy path gives a finite
    energy, gradient and Hessian."""
    code = ("from solvers.koiter_shell import _kernels as k\n"
            "from tests.test_koiter_shell_kernels import _model\n"
            "from solvers.koiter_shell.bending import koiter_energy, koiter_gradient,"
            " koiter_hessian\n"
            "import numpy as np\n"
            "assert not k.enabled()\n"
            "model, q = _model('edge-director-tan')\n"
            "assert np.isfinite(koiter_energy(model, q)) and koiter_energy(model, q) > 0\n"
            "assert np.all(np.isfinite(koiter_gradient(model, q)))\n"
            "assert koiter_hessian(model, q).nnz > 0\n")
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": f"{root}:{root / 'tests'}",
                                          "PHYSVAL_NUMBA": "0"})
    assert done.returncode == 0, done.stderr
