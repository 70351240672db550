"""The discrete-shell Newton step's fast Hessian pieces against independent derivatives.

The hinge Hessian (forward-mode, component-wise) is checked entry by entry against central
finite differences of the analytic gradient and against the former complex-step
implementation; the closed-form membrane blocks against the former directional derivative;
the fixed free-dof CSC pattern against COO assembly and slicing; the stability check.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from solvers.discrete_shell.bending import (
    BENDING_MODELS,
    HingeModel,
    bending_gradient,
    bending_hessian,
    dihedral_angles,
    hinge_hessian_blocks,
    hinge_hessian_blocks_complex_step,
    hinge_model,
    theta_hessian_blocks,
)
from solvers.discrete_shell.membrane import (
    membrane_hessian_blocks,
    membrane_hessian_blocks_directional,
    membrane_model,
)
from solvers.discrete_shell.mesh import assemble_blocks, block_pattern, plate_mesh
from solvers.discrete_shell.solve import (
    _build,
    _hessian,
    simulate_cantilever_plate,
    unstable_direction,
)

LENGTH, WIDTH = 0.1, 0.05


@pytest.fixture(scope="module")
def deformed():
    """An irregular mesh with every vertex moved at random (a few % of the length)."""
    mesh = plate_mesh(LENGTH, WIDTH, 5, "irregular", seed=3)
    rng = np.random.default_rng(7)
    return mesh, mesh.rest + 0.004 * rng.standard_normal(mesh.rest.shape)


def _fd_hessian(grad, x, step):
    """Dense central finite-difference Hessian of ``grad`` (n, 3) -> (3n, 3n)."""
    n = x.size
    h = np.empty((n, n))
    for i in range(n):
        xp, xm = x.copy().ravel(), x.copy().ravel()
        xp[i] += step
        xm[i] -= step
        h[:, i] = (grad(xp.reshape(x.shape)) - grad(xm.reshape(x.shape))).ravel() / (2 * step)
    return h


@pytest.mark.parametrize("kind", BENDING_MODELS)
def test_bending_hessian_equals_finite_differences(deformed, kind):
    mesh, x = deformed
    model = hinge_model(mesh.rest, mesh.triangles, mesh.hinges, kind, 1e-3)
    fd = _fd_hessian(lambda y: bending_gradient(model, y), x, 1e-7 * LENGTH)
    fast = bending_hessian(model, x).toarray()
    scale = np.abs(fd).max()
    assert scale > 0
    assert np.abs(fast - fd).max() <= 1e-6 * scale
    assert np.abs(fast - fast.T).max() <= 1e-14 * scale


@pytest.mark.parametrize("kind", [k for k in BENDING_MODELS if k != "linear"])
def test_hinge_blocks_equal_complex_step_blocks(deformed, kind):
    mesh, x = deformed
    model = hinge_model(mesh.rest, mesh.triangles, mesh.hinges, kind, 1e-3)
    assert isinstance(model, HingeModel)
    fast = hinge_hessian_blocks(model, x)
    reference = hinge_hessian_blocks_complex_step(model, x)
    assert np.abs(fast - reference).max() <= 1e-12 * np.abs(reference).max()


def test_theta_hessian_equals_finite_differences_of_the_angle(deformed):
    """∇²θ against second differences of θ itself (no gradient formula involved)."""
    mesh, x = deformed
    hinges = mesh.hinges[:5]
    hth = theta_hessian_blocks(x, hinges)
    step = 1e-5 * LENGTH
    rng = np.random.default_rng(11)
    for _ in range(3):
        v = rng.standard_normal(x.shape)
        second = (dihedral_angles(x + step * v, hinges) - 2 * dihedral_angles(x, hinges)
                  + dihedral_angles(x - step * v, hinges)) / step**2
        vh = v[hinges].reshape(len(hinges), 12)
        exact = np.einsum("ki,kij,kj->k", vh, hth, vh)
        assert exact == pytest.approx(second, rel=1e-4, abs=1e-4 * np.abs(exact).max())


def test_membrane_closed_form_equals_directional_derivative(deformed):
    mesh, x = deformed
    model = membrane_model(mesh.rest, mesh.triangles, 2.5e-4, 5e9, 0.4)
    fast = membrane_hessian_blocks(model, x)
    reference = membrane_hessian_blocks_directional(model, x)
    assert np.abs(fast - reference).max() <= 1e-13 * np.abs(reference).max()


@pytest.mark.parametrize("kind", BENDING_MODELS)
@pytest.mark.parametrize("mesh_kind", ["regular", "irregular"])
def test_pattern_hessian_equals_coo_assembly_sliced(kind, mesh_kind):
    p = _build(LENGTH, WIDTH, 2.5e-4, 1380.0, 5e9, 0.4, mesh_x=6, bending=kind, mesh=mesh_kind,
               gravity=9.81, seed=1)
    x = p.mesh.rest + 1e-3 * np.random.default_rng(2).standard_normal(p.mesh.rest.shape)
    n = len(x)
    full = assemble_blocks(p.membrane.triangles,
                           membrane_hessian_blocks_directional(p.membrane, x), n)
    full = full + bending_hessian(p.bending, x)
    reference = full[p.free][:, p.free].toarray()
    fast = _hessian(p, x)
    assert isinstance(fast, sp.csc_matrix) and fast.has_sorted_indices
    assert np.abs(fast.toarray() - reference).max() <= 1e-13 * np.abs(reference).max()


def test_pattern_scatter_rejects_entries_outside_the_pattern():
    mesh = plate_mesh(LENGTH, WIDTH, 4)
    free = np.flatnonzero(np.repeat(~mesh.clamped, 3))
    pattern = block_pattern((mesh.triangles,), len(mesh.rest), free)
    far = sp.coo_matrix(([1.0], ([free[0]], [free[-1]])), shape=(3 * len(mesh.rest),) * 2)
    with pytest.raises(ValueError, match="outside"):
        pattern.scatter(far, free)


def test_unstable_direction_finds_negative_curvature():
    rng = np.random.default_rng(5)
    q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    eigenvalues = np.array([3.0, 1.0, 2.0, -0.5, 4.0, 5.0])
    saddle = sp.csc_matrix(q @ np.diag(eigenvalues) @ q.T)
    v = unstable_direction(saddle)
    assert v is not None
    assert abs(abs(float(v @ q[:, 3])) - 1.0) < 1e-10
    assert unstable_direction(sp.csc_matrix(q @ np.diag(np.abs(eigenvalues)) @ q.T)) is None


def test_returned_equilibrium_is_stable_at_large_gamma():
    """A long hanging strip (Γ ≈ 2000, where Newton can land on a saddle): the returned
    equilibrium has a positive definite Hessian."""
    length = 0.913
    sol = simulate_cantilever_plate(length, 0.4125 * length, 1e-4, 1380.0, 5e9, 0.4, mesh_x=8)
    p = _build(length, 0.4125 * length, 1e-4, 1380.0, 5e9, 0.4, mesh_x=8, bending="grinspun",
               mesh="regular", gravity=9.80665, seed=0)
    assert sol.gamma > 1000
    assert np.linalg.eigvalsh(_hessian(p, sol.vertices).toarray())[0] > 0
