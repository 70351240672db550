"""Tests of the ``projective-dynamics`` cantilever solver (solvers.projective_dynamics).

Truth: the small-Γ closed form H/L ≈ Γ/8 and the master-curve values of PHYSICS.md (computed
by solve_bvp, independently of this code); the PD energy's own derivatives by finite
differences; and the measured bias of a fixed iteration count.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from physval_data.errors import ConvergenceError, UnknownSolverError
from physval_data.registry import registry
from solvers.pd_rod import build_rod, pd_energy, pd_gradient, pd_hessian
from solvers.projective_dynamics import (
    simulate_cantilever,
    simulate_cantilevers,
)

G0 = 9.80665
# PHYSICS.md master curve, Γ: (W/L, H/L)
MASTER = {1.0: (0.99124640, 0.12347140), 10.0: (0.65635376, 0.70019972)}


def test_energy_derivatives_match_finite_differences():
    rod = build_rod(0.3, 2e-3, 50.0, 0.05, 8, natural_curvature=1.5)
    rng = np.random.default_rng(3)
    y = rod.straight() + 0.01 * rng.standard_normal((8, 2))
    y[:2] = rod.clamp
    g = pd_gradient(y, rod)[2:].ravel()
    h = pd_hessian(y, rod)
    eps = 1e-7
    fd_g, fd_h = np.zeros_like(g), np.zeros_like(h)
    for k in range(g.size):
        step = np.zeros_like(y)
        step[2 + k // 2, k % 2] = eps
        fd_g[k] = (pd_energy(y + step, rod) - pd_energy(y - step, rod)) / (2 * eps)
        fd_h[:, k] = (pd_gradient(y + step, rod) - pd_gradient(y - step, rod))[2:].ravel() / (
            2 * eps)
    assert np.allclose(fd_g, g, rtol=1e-6, atol=1e-6 * np.abs(g).max())
    assert np.allclose(fd_h, h, rtol=1e-5, atol=1e-5 * np.abs(h).max())


def test_small_gamma_limit_is_gamma_over_8():
    gamma = 0.01
    s = simulate_cantilever(1.0, 1.0, gamma / G0, 20, iterations=100)
    # measured: H/L = 1.2482e-3 (−0.14 %); tolerance 1 % (discretisation at n = 20)
    assert s.H == pytest.approx(gamma / 8, rel=1e-2)
    assert s.static_correction < 1e-4


@pytest.mark.slow  # thousands of local/global iterations at Γ = 10 (~20 s); the small-Γ limit
# Γ/8 stays in the fast tier
def test_master_curve_values_at_gamma_1_and_10():
    """Defaults (n = 50, 300 iterations per step, h = 0.25 T). Measured errors of H/L, W/L:
    Γ = 1: +7.2e-5, +1.3e-4; Γ = 10: +2.6e-3, −1.1e-3. The Γ = 10 error is the soft strain
    constraint's stretch (max strain 6.3e-3 with EA_pd = 100 Γ B/L²), not the iteration; the
    tolerances are those rounded up by about 50 %."""
    gammas = np.array(sorted(MASTER))
    results = simulate_cantilevers(np.ones(2), 1.0, gammas / G0, 50, iterations=300)
    tolerance = {1.0: 2e-4, 10.0: 4e-3}
    for gamma, result in zip(gammas, results, strict=True):
        assert not isinstance(result, ConvergenceError), result
        w_ref, h_ref = MASTER[gamma]
        assert abs(result.H - h_ref) < tolerance[gamma]
        assert abs(result.W - w_ref) < tolerance[gamma]
        assert result.static_correction < 1e-4


def test_stationary_bias_falls_with_iterations_and_is_flagged():
    """The paper's Algorithm 1 starts every step at s = q + h v + h² M⁻¹ f; with a fixed
    iteration count the stationary state is biased (measured Newton corrections at Γ = 10,
    n = 20, h = T: 1.1e-1, 2.6e-2, 3.3e-3 and 1.1e-6 for 10, 30, 100 and 1000 iterations)."""
    corrections = []
    heights = []
    for k in (10, 30, 100):
        (r,) = simulate_cantilevers([1.0], 1.0, 10.0 / G0, 20, iterations=k, time_step=1.0,
                                    static_tol=None)
        corrections.append(r.static_correction)
        heights.append(r.H)
    assert corrections[0] > 2.5 * corrections[1] > 2.5**2 * corrections[2]
    (converged,) = simulate_cantilevers([1.0], 1.0, 10.0 / G0, 20, iterations=1000,
                                        time_step=1.0)
    errors = np.abs(np.array(heights) - converged.H)
    assert errors[0] > errors[1] > errors[2]
    with pytest.raises(ConvergenceError, match="out of equilibrium"):
        simulate_cantilever(1.0, 1.0, 10.0 / G0, 20, iterations=10, time_step=1.0)


def _cases(gammas):
    B, mu = 1.0, np.asarray(gammas) / G0
    return pd.DataFrame({
        "point": np.arange(len(mu)), "sample_id": "S", "length": 1.0, "bending_rigidity": B,
        "mass_per_length": mu, "gamma": np.asarray(gammas, float), "natural_curvature": 0.0,
        "gravity": G0})


def test_solver_flags_unconverged_points_and_never_returns_them():
    solver = registry().get("projective-dynamics")
    ds = solver.run("cantilever", _cases([10.0]), n_vertices=20, iterations=10, time_step=1.0)
    assert int(ds["converged"][0]) == 0
    assert np.isnan(float(ds["H_over_L"][0]))
    assert "out of equilibrium" in ds.attrs["convergence_messages"]


@pytest.mark.parametrize("key, value", [("iterations", -3), ("iterations", 0),
                                        ("time_step", 0.0), ("time_step", -1.0),
                                        ("n_vertices", 2)])
def test_bad_variants_give_one_line_naming_the_variant(key, value):
    solver = registry().get("projective-dynamics")
    with pytest.raises(UnknownSolverError) as info:
        solver.resolve_variant({key: value})
    message = str(info.value)
    assert key in message and "\n" not in message


def test_cli_refuses_a_negative_iteration_count_in_one_line(tmp_path, capsys):
    from physval_data.cli import main

    code = main(["--store", str(tmp_path / "s"), "simulate", "cantilever",
                 "--solver", "projective-dynamics", "--variant", "iterations=-2"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.count("\n") == 0 and "iterations" in err
