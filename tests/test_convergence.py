"""Convergence of every registered cantilever solver: error shrinks at its stated order."""

from __future__ import annotations

import pytest

from physval_data.convergence import convergence_study
from physval_data.registry import registry

STUDIES = {"kirchhoff-rod": [10, 20, 40], "discrete-elastic-rod": [16, 32, 64]}
SOLVERS = [s for s in registry().for_protocol("cantilever") if s.name in STUDIES]


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
def test_observed_order_matches_stated_order(solver):
    study = convergence_study(solver, STUDIES[solver.name], gammas=[1.0, 10.0, 100.0])
    errors = study["max_error"].to_numpy()
    assert all(errors[1:] < errors[:-1])
    assert study["observed_order"][-1] == pytest.approx(solver.order, abs=0.35)
    assert study.attrs["coarsest_passing"] in STUDIES[solver.name]
