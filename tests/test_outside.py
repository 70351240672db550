"""Bring your own simulator: exported sweep, outside results graded, malformed results rejected."""

from __future__ import annotations

import pandas as pd
import pytest

from physval_data.cli import main
from physval_data.errors import CampaignError
from physval_data.ingest import ingest_campaign
from physval_data.outside import export_inputs, score_outside
from physval_data.reference.elastica import master_curve
from physval_data.store import Store

CAMPAIGN = "experiments/cantilever/synthetic-pet-acetate-vps"


@pytest.fixture
def exported(tmp_path):
    store = Store(tmp_path / "store")
    ingest_campaign(CAMPAIGN, store)
    paths = export_inputs(store, "cantilever", tmp_path / "sweep")
    return store, pd.read_csv(paths[0]), tmp_path


def _write(tmp_path, inputs, gamma_factor, dimensional=True, name="results.csv", unum=0.0):
    curve = master_curve(inputs["gamma"].to_numpy() * gamma_factor)
    L = inputs["length [m]"].to_numpy()
    frame = pd.DataFrame({"campaign": inputs["campaign"], "point": inputs["point"]})
    if dimensional:
        frame["W [in]"] = curve.W_over_L * L / 0.0254
        frame["H [cm]"] = curve.H_over_L * L * 100
        if unum is not None:
            frame["H_unum [mm]"] = frame["W_unum [mm]"] = unum
    else:
        frame["H_over_L"] = curve.H_over_L
        frame["W_over_L"] = curve.W_over_L
        if unum is not None:
            frame["H_over_L_unum"] = frame["W_over_L_unum"] = unum
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return path


def test_export_has_si_units_and_every_point(exported):
    store, inputs, _ = exported
    measured = store.get(store.entries(kind="measured")[0].id)
    assert len(inputs) == measured.sizes["point"]
    assert {"length [m]", "young_modulus [Pa]", "density [kg/m^3]", "gamma"} <= set(inputs)


def test_reference_as_outside_results_passes_and_gamma_times_12_fails(exported):
    store, inputs, tmp_path = exported
    good = score_outside(store, "cantilever", _write(tmp_path, inputs, 1.0), "master", {})
    # the bundled campaign is a 4 % tail draw of the exact model (chi2 56.9 > q 55.8): OK
    assert good[0]["grade"] in ("pass", "OK")
    assert good[0]["probabilities"]["fail"] < 0.05
    bad = score_outside(store, "cantilever", _write(tmp_path, inputs, 12.0, False, "x12.csv"),
                        "master-x12", {"hinge": "arcsim"})
    assert bad[0]["grade"] == "fail"
    assert bad[0]["variant"] == {"hinge": "arcsim"}
    assert {e.solver for e in store.entries(kind="score")} == {"master", "master-x12"}


def test_results_without_unum_say_it_is_unknown(exported):
    store, inputs, tmp_path = exported
    silent = score_outside(store, "cantilever", _write(tmp_path, inputs, 1.0, unum=None),
                           "silent", {})
    assert silent[0]["grade"] == "refine"
    assert "u_num unknown" in silent[0]["refine_reason"]
    assert silent[0]["consistent_grade"] in ("pass", "OK")
    coarse = score_outside(store, "cantilever", _write(tmp_path, inputs, 1.0, False, "c.csv",
                                                       unum=0.05), "coarse", {})
    assert coarse[0]["grade"] == "refine"
    assert coarse[0]["u_num_share"] > 0.5


def test_points_left_empty_and_flagged_unconverged_are_not_graded(exported):
    store, inputs, tmp_path = exported
    path = _write(tmp_path, inputs, 1.0)
    frame = pd.read_csv(path)
    frame["converged"] = 1
    frame.loc[:2, ["H [cm]", "W [in]"]] = float("nan")
    frame.loc[:2, "converged"] = 0
    frame.to_csv(path, index=False)
    (row,) = score_outside(store, "cantilever", path, "gappy", {})
    assert store.get(row["score_dataset"]).attrs["n_unconverged"] == 3
    (entry,) = store.entries(kind="simulated", solver="gappy")
    simulated = store.get(entry.id)
    assert not simulated["converged"].to_numpy()[:3].any()
    assert simulated["converged"].to_numpy()[3:].all()


@pytest.mark.parametrize("text,expected", [
    ("campaign,point,H [kg],W [m]\n1,0,0.1,0.1\n", "H [kg]"),
    ("campaign,point,H [m]\n1,0,0.1\n", "needs columns"),
    ("campaign,point,H [m],W [m]\n1,0,abc,0.1\n", "row 2"),
    ("campaign,point,H [m],W [m]\n9,0,0.1,0.1\n", "no campaign 9"),
    ("campaign,point,H [m],W [m]\n1,0,0.1,0.1\n", "no result for points"),
    ("campaign,point,H [m],W [m]\n1,0,0.1,0.1\n1,0,0.1,0.1\n", "duplicated"),
    ("campaign,point,H [m],W [m]\n1,0,0.1,0.1\n1,1,inf,0.1\n", "row 3"),
    ("campaign,point,H [m],W [m]\n1,0,0.1,0.1\n1,1,0.1,\n", "W is nan on a converged case"),
])
def test_malformed_results_give_clear_errors(exported, text, expected, capsys):
    store, _, tmp_path = exported
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(CampaignError, match=expected.replace("[", r"\[").replace("]", r"\]")):
        score_outside(store, "cantilever", path, "bad", {})
    status = main(["--store", str(store.path), "score", "cantilever", "--results", str(path),
                   "--name", "bad"])
    assert status == 2
    assert expected in capsys.readouterr().err
    assert store.entries(kind="simulated") == []
