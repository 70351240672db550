"""Convergence of every registered cantilever solver: error shrinks at its stated order."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from physval_data.protocols.cantilever.convergence import convergence_study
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


LADDER = [5, 10, 20, 40, 80]
"""kirchhoff-rod resolutions graded on the bundled campaign, coarse to fine."""

VALIDATED = {"pass": 2, "OK": 1, "refine": 0, "fail": 0}
"""How much a grade validates: refine and fail validate nothing."""


@pytest.fixture(scope="module")
def ladder_grades(tmp_path_factory):
    """kirchhoff-rod grades on the bundled cantilever campaign at every resolution of LADDER."""
    from physval_data.ingest import ingest_campaign
    from physval_data.scoring import score_protocol
    from physval_data.simulate import simulate_campaigns
    from physval_data.store import Store

    store = Store(tmp_path_factory.mktemp("ladder"))
    ingest_campaign("experiments/cantilever/synthetic-pet-acetate-vps", store)
    for n in LADDER:
        simulate_campaigns(store, "cantilever", "kirchhoff-rod", {"n_elements": str(n)})
    rows = score_protocol(store, "cantilever", solver="kirchhoff-rod")
    return {int(r["variant"]["n_elements"]): r for r in rows}


def test_kirchhoff_rod_at_5_elements_is_not_a_pass(ladder_grades):
    coarse = ladder_grades[5]
    assert coarse["grade"] != "pass"
    assert coarse["grade"] == "refine"
    assert coarse["refine_reason"].startswith("the verdict rests on u_num")


def test_no_grade_improves_under_coarsening(ladder_grades):
    grades = [ladder_grades[n]["grade"] for n in LADDER]
    print(dict(zip(LADDER, grades, strict=True)))
    ranks = [VALIDATED[g] for g in grades]
    assert ranks == sorted(ranks), grades
    assert grades[-1] != "refine"


def _study(protocol: str, key: str, values, errors, passing) -> xr.Dataset:
    out = xr.Dataset(coords={"resolution": np.asarray(values, dtype=float)})
    out["max_error"] = ("resolution", np.asarray(errors, dtype=float))
    order = [np.nan] + [float(np.log(errors[i - 1] / errors[i]) / np.log(
        max(values[i] / values[i - 1], values[i - 1] / values[i]))) for i in range(1, len(values))]
    out["observed_order"] = ("resolution", np.asarray(order))
    out.attrs.update({"solver": "s-" + protocol, "resolution_key": key, "tolerance": 2e-3,
                      "coarsest_passing": passing, "protocol": protocol})
    return out


def test_a_time_step_study_of_a_friction_solver_is_planned_and_reported(tmp_path) -> None:
    """bridson-harmon has no Richardson resolution (``resolution = None``) but a study in its
    time step (``convergence_key``): the report plans it on the stick-slip protocol, and its
    row keeps the time steps as floats and a NaN "none passing" as none."""
    import matplotlib.image as mpimg

    from physval_data import studies
    from physval_data.report import tables as tb
    from physval_data.report.build import _convergence_row
    from physval_data.report.figures import convergence_figure
    from physval_data.store import Store

    planned = [t for t in studies.plan_convergence(Store(tmp_path / "store"),
                                                   protocols=["stick_slip"])]
    (task,) = [t for t in planned if t.solver == "bridson-harmon"]
    assert task.protocol == "stick_slip" and task.resolutions == [0.01, 0.005, 0.0025]
    assert registry().get("bridson-harmon").resolution is None
    friction = _study("stick_slip", "time_step", [0.01, 0.005, 0.0025], [0.19, 0.029, 0.0029],
                      float("nan"))
    friction["max_tip_slip"] = ("resolution", np.array([2e-3, 4e-4, 1e-5]))
    row = _convergence_row(friction, "bridson-harmon")
    assert row.resolutions == (0.01, 0.005, 0.0025) and row.coarsest_passing == -1
    assert row.protocol == "stick_slip"
    table = tb.convergence_table(row)
    assert [r[0] for r in table.rows] == ["0.01", "0.005", "0.0025"]
    assert table.columns[-1].markdown == "max tip slip / L"  # a stuck tip's hop or creep
    assert [r[-1] for r in table.rows] == ["2.00e-03", "4.00e-04", "1.00e-05"]
    rod = _study("cantilever", "n_elements", [10, 20, 40], [4e-3, 1e-3, 2.5e-4], 20)
    rod_row = _convergence_row(rod, "kirchhoff-rod")
    assert rod_row.resolutions == (10, 20, 40) and rod_row.coarsest_passing == 20
    assert rod_row.tip_slip == () and len(tb.convergence_table(rod_row).columns) == 4
    summary = tb.convergence_summary_table([rod_row, row])
    assert any("Q/P against the stuck elastica" in note for note in summary.notes)
    assert not any("Q/P" in note for note in tb.convergence_summary_table([rod_row]).notes)
    single = convergence_figure([rod], tmp_path / "one")
    both = convergence_figure([rod, friction], tmp_path / "two")
    width = {name: mpimg.imread(next(p for p in paths if p.suffix == ".png")).shape[1]
             for name, paths in (("one", single), ("two", both))}
    assert width["two"] > 1.8 * width["one"]  # one panel per protocol
