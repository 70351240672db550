"""Tests of ``projective-dynamics-plate`` (solvers.pd_plate, pd_plate_relax, pd_plate_lateral).

Truth: the polar factor by SVD; the PD energy's gradient by finite differences; the small-Γ
(linear) limit of the same energy by a direct sparse solve, and its beam limit Γ/8; the
narrow-strip lateral-buckling constant (q L³)_c = 12.854 √(B C) (PHYSICS.md) with B and C of the
PD plate's own bending energy from direct linear solves (a beam under its weight, a strip under
an end torque) — the threshold itself comes from the growth of a perturbation under the
local/global iteration, a different computation. The compiled kernels
(:mod:`solvers._pd_plate_kernels`) against the numpy path, and their residual against the
finite differences of the numpy energy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import numpy_then_kernels

from physval_data.errors import ConvergenceError, UnknownSolverError
from physval_data.registry import registry
from solvers import _pd_plate_kernels as kernels
from solvers.pd_plate import GlobalStep, build_plate, pd_energy, polar_factors, residual
from solvers.pd_plate_lateral import lateral_threshold
from solvers.pd_plate_relax import relax

G0 = 9.80665


def test_polar_factor_is_the_svd_rotation():
    f = np.random.default_rng(1).standard_normal((20, 3, 2))
    u, _, vt = np.linalg.svd(f, full_matrices=False)
    assert np.allclose(polar_factors(f), u @ vt, atol=1e-12)


needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not importable")


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_numba)])
def test_residual_is_the_energy_gradient(compiled):
    """The residual (numpy or compiled local step) against central differences of the numpy
    energy."""
    plate = build_plate(1.0, 0.4, 1.0, 50.0, 0.1, 6, (0.0, 0.0, -G0))
    rng = np.random.default_rng(2)
    q = plate.mesh.rest + 0.01 * rng.standard_normal(plate.mesh.rest.shape)
    previous = kernels.set_enabled(compiled)
    try:
        r = residual(plate, q)
    finally:
        kernels.set_enabled(previous)
    eps = 1e-6
    for k in plate.free[::5]:
        for c in range(3):
            dq = np.zeros_like(q)
            dq[k, c] = eps
            fd = (pd_energy(plate, q + dq) - pd_energy(plate, q - dq)) / (2 * eps)
            assert fd == pytest.approx(r[k, c], rel=1e-6, abs=1e-8)


@needs_numba
@pytest.mark.parametrize("mesh, time_step", [("regular", math.inf), ("irregular", math.inf),
                                             ("regular", 0.05)])
def test_compiled_iteration_matches_the_numpy_path(mesh, time_step):
    """300 local/global iterations from a perturbed plate (Γ = 100, large strains) with the
    compiled kernels (banded Cholesky global step) and the numpy path (sparse LU) agree to
    round-off (measured 1e-13 relative; tolerance 1e-11), quasi-static and with a finite
    time step."""
    plate = build_plate(1.0, 0.4125, 1.0, 1e4, 100.0 / G0, 8, (0.0, 0.0, -G0), mesh=mesh)
    rng = np.random.default_rng(3)
    start = plate.mesh.rest.copy()
    start[plate.free] += 0.05 * rng.standard_normal((len(plate.free), 3))

    def run():
        step = GlobalStep(plate, time_step)
        return step.iterate(start, start + 0.01, 300), (step.band is not None)

    (plain, banded_plain), (compiled, banded) = numpy_then_kernels(kernels, run)
    assert banded and not banded_plain
    assert np.max(np.abs(compiled - plain)) < 1e-11 * np.max(np.abs(plain))
    assert np.max(np.abs(plain[plate.free] - start[plate.free])) > 1e-2  # the iteration moved


def _linear_deflection(plate, load):
    """Direct solve of the linear (small-load) problem of the PD energy: z-stiffness is the
    quadratic bending alone (the strain constraints have none at first order). [m]"""
    k = plate.bend_op.T @ (plate.bend_weight[:, None] * plate.bend_op.toarray())
    free = plate.free
    z = np.zeros(len(plate.mass))
    z[free] = np.linalg.solve(k[np.ix_(free, free)], load[free])
    return z


@pytest.mark.parametrize("mesh_x", [10, 20])
def test_small_gamma_iterations_reach_the_linear_solution(mesh_x):
    """Many quasi-static iterations reach the direct linear solution of the same energy at
    Γ = 1e-2 (tolerance 1e-3: the geometric nonlinearity at Γ = 1e-2 is of order Γ²)."""
    gamma = 1e-2
    plate = build_plate(1.0, 0.4125, 1.0, 100.0, gamma / G0, mesh_x, (0.0, 0.0, -G0))
    state = relax(plate, plate.mesh.rest, iterations=100, time_step=math.inf, max_steps=200,
                  static_tol=1e-6)
    z = _linear_deflection(plate, plate.force[:, 2])
    assert -state.tip[2] == pytest.approx(-plate.tip(np.column_stack([0 * z, 0 * z, z]))[2],
                                          rel=1e-3)


def test_small_gamma_limit_against_gamma_over_8_and_refinement():
    """H/L → c Γ/8 at small Γ, with c the PD energy's softness against the plate strip of
    rigidity D w: measured c = 1.557, 1.379, 1.303 at mesh_x = 10, 20, 40 (differences shrink
    by 2.3: first order, the missing boundary hinges), extrapolated about 1.25 — the
    relaxed hinge energy is softer than the plate (PHYSICS.md: 0.8× on right-triangle meshes).
    The test: c above 1 (softer), below 1.6, decreasing, with shrinking differences."""
    gamma = 1e-3
    ratios = []
    for mesh_x in (10, 20, 40):
        plate = build_plate(1.0, 0.4125, 1.0, 100.0, gamma / G0, mesh_x, (0.0, 0.0, -G0))
        z = _linear_deflection(plate, plate.force[:, 2])
        i, j, t = plate.mesh.tip
        ratios.append(-((1 - t) * z[i] + t * z[j]) / (gamma / 8))
    assert 1.0 < ratios[2] < ratios[1] < ratios[0] < 1.6
    assert (ratios[0] - ratios[1]) > 1.8 * (ratios[1] - ratios[2])


def _rigidities(w_over_l, mesh_x):
    """B/(D w) and C/(D w) of the PD strip from direct linear solves."""
    q = 1e-6
    plate = build_plate(1.0, w_over_l, 1.0, 1.0, q / (w_over_l * G0), mesh_x, (0.0, 0.0, -G0))
    z = _linear_deflection(plate, plate.force[:, 2])
    i, j, t = plate.mesh.tip
    b = q / (8.0 * -((1 - t) * z[i] + t * z[j])) / w_over_l  # δ = q L⁴ / (8 B)
    x, y = plate.mesh.rest[:, 0], plate.mesh.rest[:, 1]
    edge = np.isclose(x, 1.0)
    load = np.zeros(len(x))
    load[edge] = y[edge]
    torque = float(np.sum(load * y))
    z = _linear_deflection(plate, load)
    twist = np.polyfit(y[edge], z[edge], 1)[0]  # φ(L) = T L / C
    return b, torque / twist / w_over_l


def test_narrow_strip_threshold_matches_12_854_sqrt_bc():
    """Γ*_c at w/L = 0.1 (where lateral perturbations start to grow under the local/global
    iteration: lowest mode of H v = μ L v) against 12.854 √(B C)/(D w) with the PD strip's own
    B and C (linear solves: B/(D w) = 0.581, C/(D w) = 5.89, so 23.78). Measured: 24.77
    (+4.2 %); at w/L = 0.05 (mesh_x = 40) +3.1 %, at w/L = 0.4 +17 %: the excess is the finite
    width (the threshold rises with w/L) and falls towards the narrow limit. Tolerance 6 %."""
    wl, mesh_x = 0.1, 20
    b, c = _rigidities(wl, mesh_x)
    expected = 12.854 * math.sqrt(b * c)
    found = lateral_threshold(wl, mesh_x=mesh_x, guess=expected)
    assert found == pytest.approx(expected, rel=0.06)


def test_fixed_iterations_per_step_is_flagged_when_biased():
    """Implicit Euler with h = T and 2 iterations per step: the stationary state is not an
    equilibrium of the PD energy (residual above 1e-5): an error, not a result."""
    from solvers.pd_plate_relax import cantilever_plate

    with pytest.raises(ConvergenceError, match="not static"):
        cantilever_plate(0.1, 0.04, 2e-4, 1380.0, 5e9, 0.4, mesh_x=8, iterations=2,
                         time_step=1.0, max_steps=300)


@pytest.mark.parametrize("key, value", [("iterations", -3), ("iterations", 0),
                                        ("time_step", 0.0), ("time_step", -1.0),
                                        ("mesh_x", 2)])
def test_bad_variants_give_one_line_naming_the_variant(key, value):
    solver = registry().get("projective-dynamics-plate")
    with pytest.raises(UnknownSolverError) as info:
        solver.resolve_variant({key: value})
    message = str(info.value)
    assert key in message and "\n" not in message


def test_implicit_euler_with_enough_iterations_per_step_reaches_the_static_state():
    """h = T and 300 iterations per step (the paper's Algorithm 1) stop at the quasi-static
    state (measured: H equal to 1.3e-5 relative after 50 steps; tolerance 1e-4, the residual
    test's 1e-5 on both)."""
    from solvers.pd_plate_relax import cantilever_plate

    h = 1e-3  # D = 1 N m, L = 1 m, Γ = 1
    args = (1.0, 0.4125, h, 1.0 / (G0 * h), 12.0 / h**3, 0.0)
    static = cantilever_plate(*args, mesh_x=6, iterations=50, time_step=math.inf,
                              max_steps=2000)
    dynamic = cantilever_plate(*args, mesh_x=6, iterations=300, time_step=1.0, max_steps=100)
    assert dynamic.H == pytest.approx(static.H, rel=1e-4)
    assert dynamic.state.residual < 1e-5


def test_solver_flags_unconverged_points_and_never_returns_them():
    """Two iterations per step at h = T: not static within the budget, so the point is
    flagged (converged 0, no value) with its message. Slow (about 30 s): the budget is 40000
    iterations, run twice (the sweep retries a failed sample point by point)."""
    from physval_data.protocols.cantilever.convergence import cantilever_cases

    solver = registry().get("projective-dynamics-plate")
    ds = solver.run("cantilever", cantilever_cases(np.array([10.0])), mesh_x=4, iterations=2,
                    time_step=1.0)
    assert int(ds["converged"][0]) == 0
    assert np.isnan(float(ds["H_over_L"][0]))
    assert "not static" in ds.attrs["convergence_messages"]


def test_relaxed_strip_is_planar_below_and_buckled_above_the_threshold():
    """The tilt-0 relaxation from a nudged flat strip (w/L = 0.4, mesh_x = 10, Γ*_c = 25.0 by
    the lowest lateral mode) stays planar at Γ* = 15 and buckles sideways at Γ* = 40: the onset
    of lateral displacement agrees with the threshold. Slow (about 20 s: tens of thousands of
    local/global iterations)."""
    from solvers.pd_plate_lateral import tilted_sweep

    below, fails_below = tilted_sweep(0.4, 15.0, np.array([0.0]), mesh_x=10)
    above, fails_above = tilted_sweep(0.4, 40.0, np.array([0.0]), mesh_x=10)
    assert not fails_below and not fails_above
    assert abs(below[0]) < 1e-3
    assert abs(above[0]) > 0.1


def test_lateral_buckling_sweeps_no_time_step_and_refuses_one():
    """The lateral run is quasi-static: its report sweep has no time-step variant (it would be
    the default under another label), and one asked for is refused in one line."""
    import math

    import pandas as pd

    from physval_data.errors import UnknownSolverError
    from solvers.pd_plate_solver import ProjectiveDynamicsPlateSolver

    solver = ProjectiveDynamicsPlateSolver()
    lateral = solver.sweep_variants("lateral_buckling")
    assert all(v["time_step"] == math.inf for v in lateral)
    assert any(v["time_step"] == 1.0 for v in solver.sweep_variants("cantilever"))
    assert len(lateral) == len(solver.sweep_variants("cantilever")) - 1
    with pytest.raises(UnknownSolverError, match="time_step=1.0: .* quasi-static"):
        solver.run("lateral_buckling", pd.DataFrame(), time_step=1.0)
