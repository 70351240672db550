"""Missing-physics diagnosis of the cantilever: recovery, null case, degeneracy, contract."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from physval_data.diagnosis import diagnose
from physval_data.diagnosis.scan import best_segment, runs_test
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.cantilever.blinded import (
    DesignSample,
    design_data,
    draw_case,
    write_blinded_campaign,
)
from physval_data.protocols.cantilever.diagnose import diagnose_data, diagnose_simulated
from physval_data.protocols.cantilever.effects import CANTILEVER_EFFECTS
from physval_data.protocols.cantilever.synth import CANTILEVER_SAMPLES
from physval_data.reference.elastica import solve_cantilever


def _diagnose_case(tmp_path, seed, effect, signal=None):
    folder, truth_path = write_blinded_campaign(tmp_path / "case", seed, effect, signal)
    diagnosis = diagnose(reduce_campaign(read_campaign(folder)))
    return diagnosis, json.loads(truth_path.read_text())


@pytest.fixture(scope="module")
def length_offset_diagnosis(tmp_path_factory):
    """A clear clamp lip (seed 2, Δχ² signal 100), diagnosed once for the contract and the
    figure."""
    return _diagnose_case(tmp_path_factory.mktemp("lip"), 2, "length_offset", signal=100.0)[0]


@pytest.mark.parametrize("effect", list(CANTILEVER_EFFECTS))
def test_each_effect_is_recovered_with_its_parameter(tmp_path, effect):
    seed = {"clamp_angle": 12, "frame_tilt": 15}.get(effect, 11)  # designs where it is large
    diagnosis, truth = _diagnose_case(tmp_path, seed, effect, signal=200.0)
    assert truth["expected_delta_chi2"] > 40  # clearly detectable even after the 3 sd cap
    assert diagnosis.mismatch
    assert diagnosis.effect == effect
    fitted = diagnosis.parameters[effect]
    true_value = truth["parameter"]["value"]
    assert abs(fitted["value"] - true_value) < 3 * fitted["sd"]
    assert fitted["units"] == CANTILEVER_EFFECTS[effect].units
    assert diagnosis.fit_after.chi2_per_dof < diagnosis.fit_before.chi2_per_dof
    assert diagnosis.candidates[0][0] == effect
    assert diagnosis.located, "a clearly detectable effect leaves a systematic range"


def test_null_cases_raise_no_alarm(tmp_path):
    for seed in (3, 4, 5):
        diagnosis, truth = _diagnose_case(tmp_path / str(seed), seed, "none")
        assert truth["effect"] == "none"
        assert not diagnosis.mismatch
        assert diagnosis.effect == "none"
        assert diagnosis.parameters == {}
        assert 0.5 < diagnosis.fit_before.chi2_per_dof < 1.6


def test_material_scatter_alone_is_absorbed_by_the_nuisances():
    # Every sample 2 material sds stiffer: a large, sample-specific shift, still "none".
    samples = [DesignSample(CANTILEVER_SAMPLES[k], np.geomspace(0.08, 0.3, 8).round(3))
               for k in (0, 2)]
    data = design_data(samples, 1e-3, 0.5e-3, "none", None)
    shifted = design_data(samples, 1e-3, 0.5e-3, "none", None)
    gamma = data.gamma * np.exp(-2 * data.eta_sd[data.sample_index])
    sol = solve_cantilever(gamma)
    shifted.y[:] = np.column_stack([sol.H_over_L, sol.W_over_L])
    diagnosis = diagnose_data(shifted)
    assert diagnosis.effect == "none"
    np.testing.assert_allclose(diagnosis.fit_before.eta, -2 * data.eta_sd, rtol=0.1)


def test_narrow_design_reports_clamp_angle_and_curvature_as_degenerate():
    strip = CANTILEVER_SAMPLES[1]
    lengths = np.array([0.100, 0.102, 0.104, 0.106, 0.108, 0.110])
    data = design_data([DesignSample(strip, lengths)], 1e-3, 0.5e-3, "clamp_angle", 0.02)
    diagnosis = diagnose_data(data)
    assert diagnosis.mismatch
    chosen = {diagnosis.effect, *diagnosis.degenerate_with}
    assert {"clamp_angle", "natural_curvature"} <= chosen
    assert len(diagnosis.parameters) >= 2  # the JSON shows the degeneracy
    assert "degenerate" in diagnosis.format().lower()


def test_wide_design_tells_clamp_angle_from_curvature():
    samples = [DesignSample(CANTILEVER_SAMPLES[k], np.geomspace(0.06, 0.4, 10).round(3))
               for k in (1, 2)]
    data = design_data(samples, 1e-3, 0.5e-3, "clamp_angle", 0.02)
    diagnosis = diagnose_data(data)
    assert diagnosis.effect == "clamp_angle"
    assert "natural_curvature" not in diagnosis.degenerate_with


def test_json_contract(length_offset_diagnosis):
    diagnosis = length_offset_diagnosis
    text = diagnosis.to_json()
    out = json.loads(text)
    assert set(out) == {"protocol", "mismatch", "effect", "parameters", "located",
                        "fit_before", "fit_after", "candidates"}
    assert out["protocol"] == "cantilever"
    assert isinstance(out["mismatch"], bool)
    assert out["effect"] in {"none", *CANTILEVER_EFFECTS}
    for name, p in out["parameters"].items():
        assert name in CANTILEVER_EFFECTS
        assert set(p) == {"value", "sd", "units"}
        assert isinstance(p["value"], float) and isinstance(p["sd"], float)
        assert isinstance(p["units"], str)
    for loc in out["located"]:
        assert set(loc) == {"sample", "variable", "from", "to"}
        assert loc["variable"] in ("H_over_L", "W_over_L", "rigidity_nuisance")
        assert loc["from"] <= loc["to"]
    for key in ("fit_before", "fit_after"):
        assert set(out[key]) == {"chi2_per_dof", "p_value", "adequate"}
        assert isinstance(out[key]["chi2_per_dof"], float)
        assert 0.0 <= out[key]["p_value"] <= 1.0 and isinstance(out[key]["adequate"], bool)
        assert out[key]["adequate"] == (out[key]["p_value"] >= 0.01)
    deltas = [c["delta_bic"] for c in out["candidates"]]
    assert deltas == sorted(deltas, reverse=True)
    assert out["candidates"][0]["effect"] == out["effect"]
    singles = {c["effect"] for c in out["candidates"] if "+" not in c["effect"]}
    assert singles == {"none", *CANTILEVER_EFFECTS}
    for c in out["candidates"]:
        assert c["partial"] == (not c["adequate"])
    extended = json.loads(diagnosis.to_json(extras=True))
    assert {"degenerate_with", "criterion", "notes"} <= set(extended)


def test_truth_file_is_outside_the_campaign_folder(tmp_path):
    folder, truth_path = write_blinded_campaign(tmp_path / "blind", 7, "random")
    assert truth_path.parent == folder.parent
    assert folder not in truth_path.parents
    assert sorted(p.name for p in folder.iterdir()) == [
        "campaign.toml", "measurements.csv", "samples.csv"]
    config = (folder / "campaign.toml").read_text()
    assert "synthetic = true" in config and "seed = 7" in config
    truth = json.loads(truth_path.read_text())
    for name in CANTILEVER_EFFECTS:
        assert name not in config  # nothing in the campaign names the effect
    assert {"effect", "parameter", "expected_delta_chi2"} <= set(truth)


def test_no_single_reading_stands_out():
    case = draw_case(5, "natural_curvature", signal=1e4)  # asks far too much: capped
    assert case.truth["max_abs_z"] <= 3.0 + 1e-6
    assert case.truth["expected_delta_chi2"] < 1e4


def test_same_seed_same_case():
    assert draw_case(9).files == draw_case(9).files


def test_simulated_dataset_with_a_clamp_lip_shows_length_offset():
    samples = [DesignSample(CANTILEVER_SAMPLES[k], np.geomspace(0.06, 0.4, 8).round(3))
               for k in (1, 2)]
    data = design_data(samples, 1e-3, 0.5e-3, "none", None)
    lip = 2e-3
    sol = solve_cantilever(data.gamma, length_offset=lip / data.length)
    ids = np.array(data.samples)[data.sample_index]
    simulated = xr.Dataset({
        "sample_id": ("point", ids), "length": ("point", data.length),
        "gamma": ("point", data.gamma), "H_over_L": ("point", sol.H_over_L),
        "W_over_L": ("point", sol.W_over_L)})
    diagnosis = diagnose_simulated(simulated, numerical_sd=1e-4)
    assert diagnosis.effect == "length_offset"
    value = diagnosis.parameters["length_offset"]["value"]
    assert value == pytest.approx(lip, rel=1e-3)
    assert "clamp_compliance" not in dict(diagnosis.candidates)  # no geometry given


def test_plot_writes_a_figure(tmp_path, length_offset_diagnosis):
    path = length_offset_diagnosis.plot(tmp_path / "diagnosis.png")
    assert path.stat().st_size > 10_000


def test_runs_and_segment_statistics():
    rng = np.random.default_rng(0)
    assert runs_test(np.array([1, 1, 1, 1, 1, -1, -1, -1, -1, -1.0])) < 0.05
    assert runs_test(np.array([1, -1] * 6, dtype=float)) < 0.05  # too many runs
    z = rng.standard_normal(30)
    z[10:20] += 2.0
    start, stop, stat = best_segment(z, 3)
    assert 7 <= start <= 12 and 17 <= stop <= 22
    assert stat > 4


def test_simulated_lip_of_half_an_element_of_a_fixed_mesh():
    samples = [DesignSample(CANTILEVER_SAMPLES[k], np.geomspace(0.06, 0.4, 8).round(3))
               for k in (0, 3)]
    data = design_data(samples, 1e-3, 0.5e-3, "none", None)
    elements = 20
    sol = solve_cantilever(data.gamma, length_offset=0.5 / elements)  # ΔL = L / (2 N)
    simulated = xr.Dataset({
        "sample_id": ("point", np.array(data.samples)[data.sample_index]),
        "length": ("point", data.length), "gamma": ("point", data.gamma),
        "H_over_L": ("point", sol.H_over_L), "W_over_L": ("point", sol.W_over_L)})
    diagnosis = diagnose_simulated(simulated)
    assert diagnosis.effect == "length_offset"
    expected = 0.5 / elements * np.median(data.length)
    assert diagnosis.parameters["length_offset"]["value"] == pytest.approx(expected, rel=1e-3)
    assert diagnosis.fit_after.chi2_per_dof < 1


def test_single_sample_rigidity_scale_is_degenerate_with_its_nuisance():
    strip = CANTILEVER_SAMPLES[2]
    data = design_data([DesignSample(strip, np.geomspace(0.06, 0.3, 8).round(3))], 1e-3,
                       0.5e-3, "rigidity_scale", 0.75)
    diagnosis = diagnose_data(data)
    assert diagnosis.effect == "rigidity_scale"
    assert f"material_nuisance({strip.sample_id})" in diagnosis.degenerate_with
    # With several samples shifted together, the common scale is not degenerate.
    samples = [DesignSample(CANTILEVER_SAMPLES[k], np.geomspace(0.06, 0.3, 8).round(3))
               for k in (0, 1, 2)]
    diagnosis = diagnose_data(design_data(samples, 1e-3, 0.5e-3, "rigidity_scale", 0.75))
    assert diagnosis.effect == "rigidity_scale"
    assert diagnosis.degenerate_with == []
