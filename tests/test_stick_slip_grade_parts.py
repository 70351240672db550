"""The stick-slip grade's campaign-only parts are computed once per campaign content."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from physval_data.ingest import ingest_campaign
from physval_data.protocols.stick_slip import grade as stick_slip_grade
from physval_data.store import Store

REPO = Path(__file__).parents[1]


def test_campaign_parts_are_computed_once_per_campaign_content(tmp_path, monkeypatch):
    store = Store(tmp_path / "store")
    ingest_campaign(REPO / "experiments" / "stick_slip" / "synthetic-pet-85deg", store)
    measured = store.get(store.entries(kind="measured")[0].id)
    calls = []
    real = stick_slip_grade.reference_for

    def counted(ds, **kwargs):
        calls.append(1)
        return real(ds, **kwargs)

    monkeypatch.setattr(stick_slip_grade, "reference_for", counted)
    monkeypatch.setattr(stick_slip_grade, "_CAMPAIGN_PARTS", {})
    first = stick_slip_grade.campaign_parts(measured)
    again = stick_slip_grade.campaign_parts(measured.copy(deep=True))
    assert len(calls) == 1  # same content: kept
    reference, tables, per_point, shared = first
    assert reference.equals(real(measured))
    direct = stick_slip_grade.input_uncertainty_parts(measured)
    np.testing.assert_array_equal(per_point, direct[0])
    np.testing.assert_array_equal(shared, direct[1])
    assert tables.keys() == stick_slip_grade._stuck_tables(measured).keys()
    # returned as copies: changing them does not change what is kept
    again[2][:] = -1.0
    np.testing.assert_array_equal(stick_slip_grade.campaign_parts(measured)[2], direct[0])
    # another campaign content (a friction coefficient stated otherwise) is computed anew
    edited = measured.copy(deep=True)
    edited.attrs["setting_friction_coefficient"] = 0.5 * float(
        measured.attrs["setting_friction_coefficient"])
    edited["clamp_displacement_over_L_sd"] = 2.0 * edited["clamp_displacement_over_L_sd"]
    changed = stick_slip_grade.campaign_parts(edited)
    assert len(calls) == 2
    assert not np.array_equal(changed[2], per_point)
