"""The plate route's tilted clamp (solvers._plate_lateral): the shared tilt path, the Koiter plate
against the 3D rod (a different code: reduced-coordinate Kirchhoff rod) in the narrow limit,
and the hinge shells' tilt path (solvers.discrete_shell.lateral_tilt) against their own
threshold (an eigenvalue analysis of the planar state, not a path)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from conftest import bundled_plate_rows

from physval_data.errors import ConvergenceError
from solvers._plate_lateral import follow_tilts, gravity_direction, lateral_reading

NU = 0.35


def test_follow_tilts_halves_a_failing_step_and_raises_past_the_limit():
    """A solve that only converges over steps of at most 4° is reached by halving 30° → 0°;
    a solve that never converges raises naming the tilts."""
    visited = []

    def at_tilt(state, tilt):
        if abs(tilt - state) > math.radians(4.0) + 1e-12:
            return None
        visited.append(tilt)
        return tilt

    tilts = np.radians([30.0, 0.0])
    out = follow_tilts(at_tilt, math.radians(45.0), math.radians(45.0), tilts,
                       lambda state, tilt: state, "test")
    assert out == pytest.approx(tilts)
    assert max(np.abs(np.diff([math.radians(45.0), *visited]))) <= math.radians(4.0) + 1e-12
    with pytest.raises(ConvergenceError, match="from tilt 45 to 30 deg"):
        follow_tilts(lambda state, tilt: None, 0.0, math.radians(45.0), tilts,
                     lambda state, tilt: state, "test")


def test_gravity_and_reading_at_the_two_ends_of_the_tilt():
    """α = π/2: gravity along −z (the cantilever) and the reading is the tip's y; α = 0:
    gravity along −y (in the plate's plane) and the reading is −z."""
    assert gravity_direction(0.5 * math.pi) == pytest.approx([0.0, 0.0, -1.0], abs=1e-15)
    assert gravity_direction(0.0) == pytest.approx([0.0, -1.0, 0.0])
    tip = np.array([0.9, 0.02, -0.3])
    assert lateral_reading(tip, 0.5 * math.pi) == pytest.approx(0.02)
    assert lateral_reading(tip, 0.0) == pytest.approx(0.3)


def _strip(gamma_dw: float, w_over_l: float, thickness: float) -> dict:
    """A strip of length 1 m, E = 1 GPa, ρ = 1000 kg/m³, loaded to Γ* = q L³ / (D w)."""
    young, density = 1e9, 1000.0
    rigidity = young * thickness**3 / (12.0 * (1.0 - NU**2))
    return dict(width=w_over_l, thickness=thickness, density=density, young_modulus=young,
                poisson_ratio=NU, gravity=gamma_dw * rigidity / (density * thickness))


def test_koiter_plate_tilt_path_is_the_rod_in_the_narrow_limit():
    """w/L = 0.05, w/h = 10 (narrow: anticlastic bending free, w²/(L h) = 0.5), Γ* = 8
    (below the narrow threshold 13.73): the Koiter plate (mesh_x 20, 3 points across) on the
    shared tilt path against kirchhoff-rod-3d with the narrow strip's rigidities
    B = (1 − ν²) D w, C = 2 (1 − ν) D w and strong ratio (w/h)²: within 2 % of the largest
    reading at every tilt (measured 0.9 %, at 60°)."""
    from physval_data.reference.rod3d_stability import tilted_clamp_sweep as rod_sweep
    from solvers.discrete_shell.solve import gravito_bending
    from solvers.koiter_shell.lateral import tilted_clamp_sweep
    from solvers.koiter_shell.solve import _build

    s = _strip(8.0, 0.05, 0.005)
    args = (1.0, s["width"], s["thickness"], s["density"], s["young_modulus"], NU)
    problem = _build(*args, mesh_x=20, mesh="regular", gravity=s["gravity"], seed=0, across=3)
    tilts = np.radians([90.0, 60.0, 30.0, 10.0, 3.0, 0.0])
    plate = tilted_clamp_sweep(problem, gravito_bending(args[0], *args[2:], s["gravity"]), tilts)
    rod, stable = rod_sweep(8.0 / (1.0 - NU**2), tilts, 30, torsion_ratio=2.0 / (1.0 + NU),
                            strong_ratio=(s["width"] / s["thickness"]) ** 2)
    assert stable.all() and rod[2] > 0.3  # a large deflection, not the linear range
    assert np.max(np.abs(plate - rod)) < 0.02 * np.max(np.abs(rod))


@pytest.fixture(scope="module")
def heights_threshold():
    from solvers.discrete_shell.lateral import hinge_lateral_threshold

    return hinge_lateral_threshold(0.4, NU, bending="grinspun-heights", mesh_x=10, guess=25.0)


@pytest.mark.parametrize("factor", [0.85, 1.2])
def test_hinge_tilt_path_at_tilt_zero_agrees_with_the_hinge_threshold(heights_threshold,
                                                                      factor):
    """The plate's own threshold (h = 1e-3 L, as the threshold's plate) decides the tilt-0
    end of the path: at 0.85 Γ*_c the plate comes back planar (measured 0), at 1.2 Γ*_c it
    stays buckled (measured 0.28 L); the tilt-0 reading without a path (planar state pushed
    along its unstable mode) is the same equilibrium. At 30° the plate leans toward the tilt."""
    from solvers.discrete_shell.lateral_tilt import hinge_tilt_path, hinge_untilted

    row = pd.Series(_strip(factor * heights_threshold, 0.4, 1e-3))
    path = hinge_tilt_path(row, 1.0, np.radians([90.0, 30.0, 5.0, 0.0]),
                           bending="grinspun-heights", mesh_x=10)
    untilted, buckled = hinge_untilted(row, 1.0, bending="grinspun-heights", mesh_x=10)
    assert abs(path[0]) < 0.01 and path[1] > 0.3
    assert buckled == (factor > 1.0)
    if buckled:
        assert abs(path[3]) > 0.1
        assert abs(untilted) == pytest.approx(abs(path[3]), rel=1e-3)
    else:
        assert abs(path[3]) < 1e-9 and abs(untilted) < 1e-9


def test_hinge_lateral_unconverged_points_are_flagged_not_returned(monkeypatch):
    """discrete-shell with a starved Newton on the tilt path (one iteration per step): the
    tilted length's points are flagged (no values); the tilt-0-only length is unaffected."""
    from physval_data.registry import registry
    from solvers.discrete_shell import lateral_tilt

    monkeypatch.setattr(lateral_tilt, "TILT_ITERATIONS", 1)
    inputs = bundled_plate_rows({0.15: (0.0,), 0.2: (90.0, 30.0)})
    ds = registry().get("discrete-shell").run("lateral_buckling", inputs, mesh_x=6,
                                              tilt_path="on")
    assert ds["converged"].to_numpy().tolist() == [True, False, False]
    assert np.isnan(ds["lateral_displacement"].to_numpy()[1:]).all()


def test_hinge_lateral_without_tilt_path_answers_only_the_tilt_0_readings(monkeypatch):
    """``tilt_path=off`` (the default): the tilted readings are not applicable and never
    solved (the starved tilt Newton of the test above would flag them), the tilt-0 reading is
    answered; an unknown value is refused naming the variant."""
    from physval_data.errors import UnknownSolverError
    from physval_data.registry import registry
    from solvers.discrete_shell import lateral_tilt

    monkeypatch.setattr(lateral_tilt, "TILT_ITERATIONS", 1)
    inputs = bundled_plate_rows({0.15: (0.0,), 0.2: (90.0, 30.0)})
    solver = registry().get("discrete-shell")
    ds = solver.run("lateral_buckling", inputs, mesh_x=6)
    assert ds["applicable"].to_numpy().astype(bool).tolist() == [True, False, False]
    assert bool(ds["converged"].to_numpy()[0])
    assert "tilt_path" not in {k for v in solver.sweep_variants("cantilever")
                               for k, x in v.items() if x != solver.resolve_variant()[k]}
    assert {"tilt_path": "on"}.items() <= solver.sweep_variants("lateral_buckling")[-1].items()
    with pytest.raises(UnknownSolverError, match="tilt_path"):
        solver.resolve_variant({"tilt_path": "sometimes"})
