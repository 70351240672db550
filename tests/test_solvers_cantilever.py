"""Every registered cantilever solver against the analytical system (the exact master curve)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from physval_data.reference.elastica import master_curve
from physval_data.registry import registry

SOLVERS = registry().for_protocol("cantilever")
# Stated discretisation error of each solver's default resolution on H/L (measured: see the
# solver modules' docstrings and the convergence tests); the check below must hold at these.
STATED_ERROR = {"kirchhoff-rod": 1e-4, "discrete-elastic-rod": 2e-3, "discrete-shell": 0.05}


def _cases(gammas):
    """Physical cases of a PET strip with lengths chosen to hit the given Γ."""
    h, w, rho, E, nu, g = 0.25e-3, 0.03, 1380.0, 5e9, 0.4, 9.80665
    B = E * h**3 / (12 * (1 - nu**2)) * w
    mu = rho * h * w
    L = (np.asarray(gammas) * B / (mu * g)) ** (1 / 3)
    return pd.DataFrame({
        "point": np.arange(len(L)), "sample_id": "PET", "cross_section": "rectangle",
        "length": L, "thickness": h, "width": w, "diameter": np.nan, "density": rho,
        "young_modulus": E, "poisson_ratio": nu, "natural_curvature": 0.0, "gravity": g,
        "bending_rigidity": B, "mass_per_length": mu, "gamma": mu * g * L**3 / B,
    })


def test_registry_has_the_built_ins():
    names = {s.name for s in SOLVERS}
    assert {"kirchhoff-rod", "discrete-elastic-rod"} <= names


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
def test_solver_matches_master_curve_within_its_stated_error(solver):
    gammas = [0.1, 1.0, 10.0, 100.0]
    ds = solver.run("cantilever", _cases(gammas))
    assert ds.attrs["all_converged"] == 1
    reference = master_curve(gammas)
    bound = STATED_ERROR.get(solver.name, 1e-3)
    np.testing.assert_allclose(ds["H_over_L"], reference.H_over_L, atol=bound)
    np.testing.assert_allclose(ds["W_over_L"], reference.W_over_L, atol=bound)


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
def test_small_gamma_limit(solver):
    ds = solver.run("cantilever", _cases([1e-2]))
    assert float(ds["H_over_L"][0]) == pytest.approx(1e-2 / 8, rel=0.02)
