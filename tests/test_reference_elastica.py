"""Tests of the cantilever elastica reference (physval_data.reference.elastica)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from physval_data.errors import ConvergenceError
from physval_data.reference import elastica_collocation
from physval_data.reference.elastica import CantileverSolution, master_curve, solve_cantilever

# (Γ: W/L, H/L), computed independently with solve_bvp at tol 1e-10 (notes/HELPER_COMMON.md).
TABLE = {
    0.1: (0.99991073, 0.01249844),
    1.0: (0.99124640, 0.12347140),
    10.0: (0.65635376, 0.70019972),
    100.0: (0.15922338, 0.93752394),
    1000.0: (0.04598645, 0.98114127),
    10000.0: (0.01426089, 0.99410993),
}


def bvp_reference(gamma, kbar=0.0, alpha=0.0, c=0.0, delta=0.0, tol=1e-10):
    """Independent solve_bvp formulation, continued in Γ from min(Γ, 1) (steps of at most 4x).

    Arclength s in units of the measured L from the effective clamp point, s ∈ [−δ, 1], written
    as s = −δ + (1 + δ) t with t ∈ [0, 1]. State (θ, m, x, z) with m = M L / B the bending
    moment, x the reach and z the drop from the clamp edge, over L::

        dθ/ds = m − k̄,  dm/ds = −Γ (1 − s) cos θ,  dx/ds = cos θ,  dz/ds = sin θ,
        θ(−δ) = −α + c m(−δ),  m(1) = 0,  x(−δ) = −δ cos α,  z(−δ) = δ sin α.

    Returns (H/L, W/L, tip angle, clamp moment).
    """
    ell = 1.0 + delta

    def make_rhs(g):
        def rhs(t, y):
            s = -delta + ell * t
            return ell * np.vstack(
                [y[1] - kbar, -g * (1.0 - s) * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]
            )

        return rhs

    def bc(ya, yb):
        return np.array(
            [
                ya[0] + alpha - c * ya[1],
                yb[1],
                ya[2] + delta * np.cos(alpha),
                ya[3] - delta * np.sin(alpha),
            ]
        )

    t = np.linspace(0.0, 1.0, 201)
    s = -delta + ell * t
    theta = -alpha - kbar * (s + delta)
    y = np.vstack(
        [
            theta,
            np.zeros_like(t),
            -delta * np.cos(alpha) + np.cumsum(np.r_[0, np.diff(s)] * np.cos(theta)),
            delta * np.sin(alpha) + np.cumsum(np.r_[0, np.diff(s)] * np.sin(theta)),
        ]
    )
    start = min(gamma, 1.0)
    steps = 1 + int(np.ceil(np.log(gamma / start) / np.log(4.0)))
    for g in np.geomspace(start, gamma, steps):
        sol = solve_bvp(make_rhs(g), bc, t, y, tol=tol, max_nodes=500_000)
        assert sol.success, f"reference solve_bvp failed at Γ = {g}: {sol.message}"
        t, y = sol.x, sol.y
    return y[3, -1], y[2, -1], y[0, -1], y[1, 0]


# --- master curve -------------------------------------------------------------------------------


def test_master_curve_matches_table():
    gammas = np.array(list(TABLE))
    sol = master_curve(gammas)
    w_ref = np.array([v[0] for v in TABLE.values()])
    h_ref = np.array([v[1] for v in TABLE.values()])
    # The table is rounded to 8 decimals (±5e-9).
    np.testing.assert_allclose(sol.H_over_L, h_ref, rtol=0, atol=1e-8)
    np.testing.assert_allclose(sol.W_over_L, w_ref, rtol=0, atol=1e-8)
    np.testing.assert_allclose(sol.H_over_W, h_ref / w_ref, rtol=2e-7)


@pytest.mark.parametrize(
    "gamma", [1e-3, 0.3, 3.0, 30.0, 300.0, pytest.param(3e3, marks=pytest.mark.slow)]
)
def test_master_curve_matches_solve_bvp(gamma):
    h, w, tip, moment = bvp_reference(gamma)
    sol = master_curve(gamma)
    assert abs(sol.H_over_L - h) < 1e-8
    assert abs(sol.W_over_L - w) < 1e-8
    assert abs(sol.tip_angle - tip) < 1e-7
    assert abs(sol.clamp_moment - moment) < 1e-6 * max(1.0, abs(moment))


def test_exponential_convergence_in_degree():
    gammas = np.array([1.0, 100.0, 1e4])
    ref = solve_cantilever(gammas, _degree=96)
    errors = []
    for degree in (8, 12, 16, 24, 32):
        sol = solve_cantilever(gammas, _degree=degree)
        errors.append(np.abs(sol.H_over_L - ref.H_over_L).max())
    errors = np.array(errors)
    # Each step of +4..8 in the degree gains far more than the algebraic ratio (1.5)^p would.
    assert errors[0] > 1e-6
    assert np.all(errors[1:] < errors[:-1] * 0.2) or errors[-1] < 1e-12
    assert errors[-1] < 1e-9


def test_adaptive_resolution_against_high_degree():
    rng = np.random.default_rng(7)
    n = 60
    gamma = 10 ** rng.uniform(-3, 5, n)
    args = (
        gamma,
        rng.uniform(-2, 2, n),
        rng.uniform(-0.5, 0.5, n),
        10 ** rng.uniform(-4, -0.5, n),
        rng.uniform(-0.2, 0.5, n),
    )
    sol = solve_cantilever(*args)
    ref = solve_cantilever(*args, _degree=160, tol=1e-9)
    assert np.abs(sol.H_over_L - ref.H_over_L).max() < 1e-8
    assert np.abs(sol.W_over_L - ref.W_over_L).max() < 1e-8


def test_small_gamma_asymptotics():
    gamma = np.array([1e-6, 1e-4])
    sol = master_curve(gamma)
    np.testing.assert_allclose(sol.H_over_L, gamma / 8, rtol=2 * gamma.max())
    np.testing.assert_allclose(sol.tip_angle, gamma / 6, rtol=2 * gamma.max())
    np.testing.assert_allclose(sol.clamp_moment, gamma / 2, rtol=2 * gamma.max())
    np.testing.assert_allclose(sol.W_over_L, 1.0, rtol=0, atol=gamma.max() ** 2)


def test_unsorted_input_and_shapes():
    gamma = np.array([[300.0, 0.2], [5e4, 7.0]])
    sol = solve_cantilever(gamma, rest_curvature=[0.1, -0.2], clamp_angle=0.02)
    assert sol.H_over_L.shape == (2, 2) and sol.iterations.shape == (2, 2)
    for i in range(2):
        for j in range(2):
            one = solve_cantilever(gamma[i, j], [0.1, -0.2][j], 0.02)
            assert abs(one.H_over_L - sol.H_over_L[i, j]) < 1e-12
            assert one.H_over_L.shape == ()
    assert isinstance(sol, CantileverSolution)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.gamma = gamma


def test_master_curve_is_monotone_and_bounded():
    sol = master_curve(np.logspace(-2, 4, 50))
    assert np.all(np.diff(sol.H_over_L) > 0) and np.all(np.diff(sol.W_over_L) < 0)
    assert np.all(sol.H_over_L**2 + sol.W_over_L**2 < 1.0)
    assert np.all(sol.tip_angle < np.pi / 2 + 1e-12) and np.all(sol.iterations >= 1)


# --- Γ = 0 and the extensions' closed forms ------------------------------------------------


def test_zero_gamma_is_exact_rigid_rod_and_arc():
    sol = master_curve(0.0)
    assert sol.H_over_L == 0.0 and sol.W_over_L == 1.0 and sol.iterations == 0
    k = np.array([0.5, 2.0, -1.5, 2 * np.pi])
    arc = solve_cantilever(0.0, rest_curvature=k)
    np.testing.assert_allclose(arc.H_over_L, -(1 - np.cos(k)) / k, rtol=0, atol=1e-15)
    np.testing.assert_allclose(arc.W_over_L, np.sin(k) / k, rtol=0, atol=1e-15)
    np.testing.assert_allclose(arc.tip_angle, -k, rtol=0, atol=1e-15)
    alpha = np.array([0.3, -0.7])
    tilt = solve_cantilever(0.0, clamp_angle=alpha, compliance=0.3, length_offset=0.2)
    np.testing.assert_allclose(tilt.H_over_L, -np.sin(alpha), rtol=0, atol=1e-15)
    np.testing.assert_allclose(tilt.W_over_L, np.cos(alpha), rtol=0, atol=1e-15)
    np.testing.assert_allclose(tilt.clamp_moment, 0.0, atol=1e-15)


def test_rest_curvature_arc_continuous_at_zero_gamma():
    k = 1.3
    near = solve_cantilever(1e-9, rest_curvature=k)
    assert abs(near.H_over_L + (1 - np.cos(k)) / k) < 1e-9
    assert abs(near.W_over_L - np.sin(k) / k) < 1e-9


def test_compliance_small_gamma():
    gamma, c = 1e-5, np.array([0.01, 0.1, 1.0])
    sol = solve_cantilever(gamma, compliance=c)
    np.testing.assert_allclose(sol.H_over_L, gamma / 8 + c * gamma / 2, rtol=1e-4)


def test_length_offset_small_gamma():
    gamma, delta = 1e-5, np.array([-0.2, 0.05, 0.3])
    sol = solve_cantilever(gamma, length_offset=delta)
    np.testing.assert_allclose(sol.H_over_L, gamma * (1 + delta) ** 4 / 8, rtol=1e-4)
    np.testing.assert_allclose(sol.W_over_L, 1.0, atol=1e-9)


def test_signs_of_extensions():
    base = master_curve(5.0).H_over_L
    assert solve_cantilever(5.0, rest_curvature=0.5).H_over_L < base  # curls upward
    assert solve_cantilever(5.0, clamp_angle=0.1).H_over_L < base  # tilted upward
    assert solve_cantilever(5.0, compliance=0.1).H_over_L > base  # clamp yields, more sag
    assert solve_cantilever(5.0, length_offset=0.1).H_over_L > base  # longer effective rod


@pytest.mark.parametrize(
    "kbar, alpha, c, delta",
    [
        (0.7, 0.0, 0.0, 0.0),
        (-0.5, 0.0, 0.0, 0.0),
        (0.0, 0.15, 0.0, 0.0),
        (0.0, -0.3, 0.0, 0.0),
        (0.0, 0.0, 0.2, 0.0),
        (0.0, 0.0, 0.0, 0.15),
        (0.0, 0.0, 0.0, -0.1),
        (0.4, 0.1, 0.05, 0.08),
    ],
)
@pytest.mark.parametrize("gamma", [5.0, pytest.param(100.0, marks=pytest.mark.slow)])
def test_extensions_match_independent_solve_bvp(gamma, kbar, alpha, c, delta):
    # Γ = 100: each extension again at large deflection, 6-9 s of solve_bvp apiece (slow tier)
    h, w, tip, moment = bvp_reference(gamma, kbar, alpha, c, delta)
    sol = solve_cantilever(gamma, kbar, alpha, c, delta)
    assert abs(sol.H_over_L - h) < 1e-8
    assert abs(sol.W_over_L - w) < 1e-8
    assert abs(sol.tip_angle - tip) < 1e-7
    assert abs(sol.clamp_moment - moment) < 1e-6 * max(1.0, abs(moment))


def test_rigid_rod_limit_of_length_offset():
    # Γ → 0: whatever the lip, the reach is L (measured from the clamp edge).
    sol = solve_cantilever(1e-12, length_offset=np.array([-0.3, 0.0, 0.5]))
    np.testing.assert_allclose(sol.W_over_L, 1.0, atol=1e-12)


# --- errors ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"gamma": -1.0},
        {"gamma": np.nan},
        {"gamma": 1.0, "compliance": -0.1},
        {"gamma": 1.0, "length_offset": -1.0},
        {"gamma": 1.0, "clamp_angle": 2.0},
        {"gamma": 1.0, "rest_curvature": np.inf},
    ],
)
def test_invalid_arguments(kwargs):
    with pytest.raises(ValueError):
        solve_cantilever(**kwargs)


def test_convergence_error_names_gamma(monkeypatch):
    monkeypatch.setattr(elastica_collocation, "_MAX_ITER", 1)
    monkeypatch.setattr(elastica_collocation, "_MAX_CONTINUATION_STEPS", 1)
    with pytest.raises(ConvergenceError, match="123.4"):
        solve_cantilever([0.5, 123.4])


def test_unresolved_raises(monkeypatch):
    monkeypatch.setattr(elastica_collocation, "_DEGREES", (12,))
    with pytest.raises(ConvergenceError, match=r"not resolved at Γ = .*50000"):
        solve_cantilever([1.0, 5e4])
