"""Grades: the rule, the reference passing, a 12x or 2x rigidity error failing, reruns identical."""

from __future__ import annotations

import numpy as np
import pytest

from physval_data.cli import main
from physval_data.ingest import ingest_campaign
from physval_data.protocols import cantilever
from physval_data.reference.elastica import master_curve
from physval_data.registry import registry
from physval_data.scoring import grade, grade_from_z, score_protocol
from physval_data.simulate import simulate_campaigns
from physval_data.store import Store

CAMPAIGN = "experiments/cantilever/synthetic-pet-acetate-vps"


def test_grade_rule_on_gaussian_errors():
    rng = np.random.default_rng(0)
    outcomes = [grade_from_z(rng.standard_normal(40)) for _ in range(400)]
    assert outcomes.count("pass") / 400 > 0.85  # a correct model with correct sds passes
    assert grade_from_z(np.full(40, 1.5)) == "OK"
    assert grade_from_z(np.full(40, 3.0)) == "fail"
    assert grade_from_z(np.array([0.1] * 39 + [np.nan])) == "pass"
    assert grade_from_z(np.array([0.1] * 10 + [np.nan] * 5)) == "fail"


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    store = Store(tmp_path_factory.mktemp("store"))
    put = ingest_campaign(CAMPAIGN, store).put
    return store, store.get(put.id)


def _simulated_from_curve(measured, gamma_factor: float):
    inputs = cantilever.sweep_inputs(measured)
    curve = master_curve(inputs["gamma"].to_numpy() * gamma_factor)
    L = inputs["length"].to_numpy()
    return cantilever.simulated_dataset(inputs, curve.H_over_L * L, curve.W_over_L * L,
                                        np.ones(len(L), bool), "reference", {})


def test_reference_passes_and_a_factor_12_fails(measured):
    _, ds = measured
    good = grade(ds, _simulated_from_curve(ds, 1.0))
    assert good.attrs["grade"] == "pass"
    assert good.attrs["p_fail"] < 0.05
    bad = grade(ds, _simulated_from_curve(ds, 12.0))  # Arcsim's 12x too soft hinge
    assert bad.attrs["grade"] == "fail"
    assert bad.attrs["p_fail"] == 1.0


def test_doubled_rigidity_fails(measured):
    _, ds = measured
    solver = registry().get("kirchhoff-rod")
    inputs = cantilever.sweep_inputs(ds)
    honest = solver.run("cantilever", inputs)
    stiffer = inputs.assign(bending_rigidity=2 * inputs["bending_rigidity"],
                            gamma=inputs["gamma"] / 2)
    doubled = solver.run("cantilever", stiffer)
    assert grade(ds, honest).attrs["grade"] == "pass"
    assert grade(ds, doubled).attrs["grade"] == "fail"


def test_grades_identical_on_rerun_and_cli_json(tmp_path, capsys):
    store = Store(tmp_path / "store")
    ingest_campaign(CAMPAIGN, store)
    simulate_campaigns(store, "cantilever", "kirchhoff-rod", {"n_elements": "20"})
    first = score_protocol(store, "cantilever")
    second = score_protocol(store, "cantilever")
    assert first == second
    score_entry = store.entry(first[0]["score_dataset"])
    measured_id, simulated_id = score_entry.parents
    fresh = grade(store.get(measured_id), store.get(simulated_id))
    assert fresh.attrs["grade"] == first[0]["grade"]
    assert fresh.attrs["p_pass"] == first[0]["probabilities"]["pass"]
    assert main(["--store", str(tmp_path / "store"), "score", "cantilever", "--json"]) == 0
    import json

    rows = json.loads(capsys.readouterr().out)
    assert {"solver", "variant", "campaign", "grade", "probabilities",
            "max_abs_E_over_uval"} <= set(rows[0])
    assert rows[0]["variant"] == {"n_elements": 20}
