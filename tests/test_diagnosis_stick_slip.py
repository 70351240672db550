"""Stick-slip missing-physics diagnosis: a hidden friction coefficient or clamp-angle offset in
synthetic campaigns (truth known from the generator), the null case, the onset treatment and
the JSON contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from physval_data.diagnosis.selection import DEGENERACY_THRESHOLD, DETECTION_THRESHOLD
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.stick_slip.catalogue import (
    CLAMP_ANGLE_BOUNDS,
    FRICTION_BOUNDS,
    STICK_SLIP_EFFECTS,
)
from physval_data.protocols.stick_slip.diagnose import diagnose_stick_slip
from physval_data.protocols.stick_slip.fit import fit_stick_slip, total_chi2
from physval_data.protocols.stick_slip.model import StickSlipModel
from physval_data.protocols.stick_slip.readings import VARIABLE, stick_slip_data
from physval_data.protocols.stick_slip.synth import write_stick_slip_campaign

CONTRACT = {"protocol", "mismatch", "effect", "parameters", "located", "fit_before",
            "fit_after", "candidates"}
COARSE_STEP = 3e-3
"""Clamp step of the test campaigns (1.5 times the seed's, fewer readings; 0.33 L = 22 steps,
so a complete run reaches the full descent). [m]"""


def _reduced(tmp_path, seed: int, name: str = "c", **options):
    folder = write_stick_slip_campaign(tmp_path / name, seed=seed, step=COARSE_STEP, **options)
    return reduce_campaign(read_campaign(folder))


@pytest.fixture(scope="module")
def hidden_friction(tmp_path_factory):
    """Stated μ = 0.30 ± 0.02, true 0.20 at the seed's 85 deg: both strips slide (at ≈ 0.23 L
    and ≈ 0.26 L), where the stated μ would hold them stuck through most of the descent."""
    measured = _reduced(tmp_path_factory.mktemp("mu"), 11, friction_coefficient=0.30,
                        friction_sd=0.02, true_friction_coefficient=0.20)
    return measured, diagnose_stick_slip(measured)


def test_catalogue_entries():
    assert set(STICK_SLIP_EFFECTS) == {"friction_coefficient", "clamp_angle",
                                      "displacement_offset"}
    assert STICK_SLIP_EFFECTS["friction_coefficient"].prior == FRICTION_BOUNDS
    assert STICK_SLIP_EFFECTS["clamp_angle"].units == "rad"
    assert CLAMP_ANGLE_BOUNDS[0] < 0 < CLAMP_ANGLE_BOUNDS[1]


def test_wrong_protocol_is_refused(tmp_path):
    measured = _reduced(tmp_path, 0)
    measured.attrs["protocol"] = "cantilever"
    with pytest.raises(ValueError, match="stick_slip"):
        stick_slip_data(measured)


@pytest.mark.slow  # needs the hidden-friction diagnosis (module fixture): ~75 s here
def test_hidden_friction_coefficient_is_named_and_recovered(hidden_friction):
    measured, result = hidden_friction
    assert measured.attrs["slid"] != "none"  # the campaign does exercise the onset
    assert result.mismatch and result.effect == "friction_coefficient"
    mu = result.parameters["friction_coefficient"]
    assert mu["units"] == "1"
    assert abs(mu["value"] - 0.20) < 2 * mu["sd"]
    assert mu["sd"] < 0.02  # sharper than the stated prior: the onset pins it
    delta = dict(result.candidates)
    assert delta["friction_coefficient"] > DETECTION_THRESHOLD
    assert delta["friction_coefficient"] - delta["clamp_angle"] > DEGENERACY_THRESHOLD
    assert result.degenerate_with == []
    assert result.fit_after.chi2_per_dof < result.fit_before.chi2_per_dof
    # the none fit had to pull its μ nuisance far from the stated 0.30 to end the runs
    assert result.fit_before.mu < 0.25
    onsets = [loc for loc in result.located if loc.phase == "onset"]
    assert {loc.sample for loc in onsets} == set(result.data.samples)
    for loc in onsets:  # between where the run slid and where the stated μ would
        assert 0.2 < loc.start < loc.stop <= 0.33 + 1e-9


@pytest.mark.slow  # needs the hidden-friction diagnosis (module fixture): ~75 s here
def test_json_contract(hidden_friction):
    _, result = hidden_friction
    payload = json.loads(result.to_json())
    assert set(payload) == CONTRACT
    assert payload["protocol"] == "stick_slip"
    assert payload["effect"] == "friction_coefficient" and payload["mismatch"] is True
    assert set(payload["parameters"]["friction_coefficient"]) == {"value", "sd", "units"}
    assert payload["candidates"][0]["effect"] == "friction_coefficient"
    deltas = [c["delta_bic"] for c in payload["candidates"]]
    assert deltas == sorted(deltas, reverse=True)
    for entry in payload["located"]:
        assert {"sample", "variable", "from", "to"} <= set(entry)
        assert entry["variable"] == VARIABLE
    assert (set(payload["fit_before"]) == {"chi2_per_dof", "p_value", "adequate"}
            == set(payload["fit_after"]))
    assert payload["fit_after"]["adequate"] is True  # the hidden μ explains the data
    extras = json.loads(result.to_json(extras=True))
    assert extras["degenerate_with"] == []
    assert "friction_coefficient" in extras["nuisances"]["none"]


@pytest.mark.slow  # a null diagnosis: ~1 min here (the fast tier keeps the sliding null)
@pytest.mark.parametrize("seed", [3, 4])
def test_null_campaign_gives_none(tmp_path, seed):
    result = diagnose_stick_slip(_reduced(tmp_path, seed))
    assert not result.mismatch and result.effect == "none"
    assert result.parameters == {} and result.located == []
    assert 0.6 < result.fit_before.chi2_per_dof < 1.5


@pytest.mark.slow  # a stick-slip diagnosis of a sliding campaign (~15 s)
def test_null_campaign_that_slides_gives_none(tmp_path):
    """Stated = true μ = 0.2: the runs slide where the stated μ says they should."""
    measured = _reduced(tmp_path, 5, friction_coefficient=0.2)
    assert measured.attrs["slid"] != "none"
    result = diagnose_stick_slip(measured)
    assert not result.mismatch
    assert abs(result.fit_before.mu - 0.2) < 0.02


@pytest.mark.slow
def test_a_true_mu_above_every_stuck_ratio_is_invisible(tmp_path):
    """Stated 0.45, true 0.35 at 85 deg: |Q/P| never exceeds ≈ 0.28, nothing slides, and the
    data only say μ ≥ 0.28 — the diagnosis must not invent a friction error."""
    measured = _reduced(tmp_path, 6, true_friction_coefficient=0.35)
    assert measured.attrs["slid"] == "none"
    result = diagnose_stick_slip(measured)
    assert not result.mismatch
    lower = result.fits["friction_coefficient"]
    assert not np.isfinite(lower.sd) and 0.2 < lower.value < 0.35


@pytest.mark.slow
def test_clamp_angle_offset_is_named_and_recovered(tmp_path):
    truth = np.radians(0.4)
    result = diagnose_stick_slip(_reduced(tmp_path, 7, clamp_angle_offset_deg=0.4))
    assert result.mismatch and result.effect == "clamp_angle"
    offset = result.parameters["clamp_angle"]
    assert offset["units"] == "rad"
    assert abs(offset["value"] - truth) < 2 * offset["sd"]
    delta = dict(result.candidates)
    assert delta["clamp_angle"] - delta["friction_coefficient"] > DEGENERACY_THRESHOLD
    assert result.located and all(loc.phase != "onset" for loc in result.located)
    assert {loc.sample for loc in result.located} == set(result.data.samples)
    assert result.fit_after.chi2_per_dof < 1.5 < result.fit_before.chi2_per_dof


@pytest.mark.slow  # needs the hidden-friction diagnosis (module fixture): ~75 s here
def test_objective_is_continuous_across_the_onset(hidden_friction):
    """χ²(μ) has no jump where a reading flips between stuck and slid in the model: on a fine
    μ grid through the last stuck |Q/P| and the termination step, successive differences stay
    small next to the rise over the whole grid."""
    measured, result = hidden_friction
    model = StickSlipModel(stick_slip_data(measured))
    eta = result.fits["friction_coefficient"].eta
    mus = np.linspace(0.17, 0.24, 57)
    chi2 = np.array([total_chi2(model, "friction_coefficient", eta, mu, 0.0) for mu in mus])
    steps = np.abs(np.diff(chi2))
    assert chi2.max() - chi2.min() > 50  # the grid does cross both walls of the bracket
    assert steps.max() < 0.25 * (chi2.max() - chi2.min())
    best = mus[int(np.argmin(chi2))]
    assert abs(best - 0.20) < 0.02


def test_fit_none_keeps_mu_within_its_prior_when_data_agree(tmp_path):
    measured = _reduced(tmp_path, 8, friction_coefficient=0.2)
    none = fit_stick_slip(StickSlipModel(stick_slip_data(measured)), "none")
    assert abs(none.mu - 0.2) < 0.02 and none.n_params == 0


@pytest.mark.slow  # needs the hidden-friction diagnosis (module fixture): ~75 s here
def test_figure(tmp_path, hidden_friction):
    _, result = hidden_friction
    path = result.plot(tmp_path / "stick_slip.png")
    assert path.exists() and path.stat().st_size > 10_000
    assert "friction_coefficient" in result.format()


@pytest.mark.slow
@pytest.mark.parametrize(("true_mu", "expected"), [(None, "none"), (0.35, "friction_coefficient")])
def test_quasi_static_sliding_readings(tmp_path, true_mu, expected):
    """At 60 deg the strips slide quasi-statically from just after first contact (the stuck
    |Q/P| is largest there, before the first reading) and slide back on the ascent: readings
    sit on the ±μ plateaus. Stated μ = 0.45 ± 0.02 (null: true = stated)."""
    stated = 0.45 if true_mu is not None else 0.35
    measured = _reduced(tmp_path, 3, friction_coefficient=stated, friction_sd=0.02,
                        true_friction_coefficient=true_mu, clamp_angle_deg=60.0,
                        continue_sliding=True)
    q = measured["Q_over_P"].to_numpy()
    truth = stated if true_mu is None else true_mu
    assert np.sum(np.isclose(np.abs(q), truth, atol=0.02)) > 20  # plateau readings present
    result = diagnose_stick_slip(measured)
    assert result.effect == expected, result.format()
    assert result.fit_after.chi2_per_dof < 1.5
    if true_mu is not None:
        mu = result.parameters["friction_coefficient"]
        assert abs(mu["value"] - true_mu) < 3 * mu["sd"] + 1e-3 and mu["sd"] < 0.02, mu
