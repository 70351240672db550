"""A friction solver's own output diagnosed against the stuck / sliding elastica (an
independent Chebyshev collocation code): ``coulomb``'s time-stepped rod (another code) is
consistent with it; the same rod run with its clamp turned by a known angle is named a
``clamp_angle`` of that size; the main job diagnoses only each solver's default variant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from physval_data.diagnosis.stored import diagnose_simulated_entry, latest_measured
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.registry import get_protocol
from physval_data.protocols.stick_slip import grade as ss_grade
from physval_data.protocols.stick_slip.simulated import NUMERICAL_SD, simulated_data
from physval_data.registry import registry
from physval_data.store import Store

BUNDLED = Path(__file__).resolve().parents[1] / "experiments" / "stick_slip" / \
    "synthetic-pet-85deg"
TURN = np.radians(1.0)
"""Clamp turned further down in the simulation than the campaign states. [rad]"""


@pytest.fixture(scope="module")
def measured():
    return reduce_campaign(read_campaign(BUNDLED))


def _coulomb(measured, turn: float = 0.0, **variant):
    inputs = ss_grade.sweep_inputs(measured)
    inputs["clamp_angle"] = inputs["clamp_angle"] + turn
    return registry().get("coulomb").run("stick_slip", inputs, **variant)


def test_simulated_readings_keep_the_campaign_layout_with_a_numerical_sd(measured):
    simulated = _coulomb(measured, n_elements=10, time_step=0.04)
    simulated["Q_over_P"][0] = np.nan  # an unconverged point is left out
    data = simulated_data(simulated, measured)
    assert np.all(data.noise == NUMERICAL_SD) and data.mu_sd == 0
    assert np.all(data.eta_sd > 0) and np.all(data.eta_sd < 1e-6)  # Γ pinned, not free
    assert simulated["point"].values[0] not in data.point
    kept = np.isin(simulated["point"], data.point)
    np.testing.assert_array_equal(data.y, simulated["Q_over_P"].values[kept])
    assert any("1 unconverged" in note for note in data.notes)


@pytest.mark.slow  # two stick-slip diagnoses of solver output, ~15 s
def test_coulomb_is_consistent_and_a_turned_clamp_is_named(measured):
    protocol = get_protocol("stick_slip")
    plain = protocol.diagnose_simulated(_coulomb(measured), measured)
    assert plain.effect == "none" and plain.adequacy_before.adequate
    turned = protocol.diagnose_simulated(_coulomb(measured, TURN), measured)
    assert turned.effect == "clamp_angle" and turned.adequacy_after.adequate
    value = turned.parameters["clamp_angle"]["value"]
    # Sign convention of the catalogue: positive points the clamp further down.
    assert value == pytest.approx(TURN, abs=max(3 * turned.parameters["clamp_angle"]["sd"],
                                                 0.1 * TURN))


def test_the_main_job_diagnoses_only_the_default_variant(tmp_path, measured):
    store = Store(tmp_path / "store")
    from physval_data.ingest import ingest_campaign

    ingest_campaign(BUNDLED, store)
    (entry,) = store.entries(kind="measured", protocol="stick_slip")
    other = {"n_elements": 10, "time_step": 0.04}
    variant = registry().get("coulomb").resolve_variant(other)
    ds = _coulomb(measured, **other)
    put = store.put_result(ds, "simulated", campaign_id=entry.campaign_id, solver="coulomb",
                           variant=variant, input_digest="t", parents=[entry.id])
    latest = {e.id: e for e in latest_measured(store)}
    assert diagnose_simulated_entry(store, store.entry(put.id), latest) is None
