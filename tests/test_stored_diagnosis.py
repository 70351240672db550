"""Campaign diagnoses stored by the main job (catalog kind ``diagnosis``) and their table."""

from __future__ import annotations

import json
import sqlite3
from dataclasses import replace
from pathlib import Path

import pytest

from physval_data.diagnosis.stored import diagnose_store, read_diagnosis
from physval_data.ingest import ingest_campaign
from physval_data.report.diagnosis_table import campaign_diagnosis_table, stored_diagnoses
from physval_data.store import SCHEMA, Store

REPO = Path(__file__).parents[1]
# the two campaigns whose diagnoses are cheapest (the stick-slip one, ~30 s, is stored and
# reused in the slow tier's full pipeline: tests/test_pipeline.py)
FAST = ("cantilever/synthetic-pet-acetate-vps", "bend_twist/seed-vps-curly-rod")


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Store:
    store = Store(tmp_path_factory.mktemp("diag") / "store")
    for name in FAST:
        ingest_campaign(REPO / "experiments" / name, store)
    return store


def test_every_campaign_is_diagnosed_once_and_reused(store, monkeypatch):
    """Each campaign's diagnosis is computed once, on the stored measured dataset, and stored
    as computed (JSON read back equal); a second run reuses it."""
    import physval_data.diagnosis as diagnosis

    real, computed = diagnosis.diagnose, []

    def recording(measured, *args, **kwargs):
        result = real(measured, *args, **kwargs)
        computed.append((measured, json.loads(result.to_json(extras=True))))
        return result

    monkeypatch.setattr(diagnosis, "diagnose", recording)
    first = diagnose_store(store)
    assert len(first) == 2 and len(computed) == 2
    assert diagnose_store(store) == first  # unchanged inputs: reused, nothing recomputed
    assert len(computed) == 2
    for measured, diagnosis_id, (argument, fresh) in zip(store.entries(kind="measured"), first,
                                                         computed, strict=True):
        entry = store.entry(diagnosis_id)
        assert entry.kind == "diagnosis" and entry.parents == [measured.id]
        assert argument.identical(store.get(measured.id))
        stored, error, _ = read_diagnosis(store.get(diagnosis_id))
        assert error == "" and stored["effect"] == fresh["effect"]
        assert stored["fit_before"] == fresh["fit_before"]
        assert stored["candidates"] == fresh["candidates"]


def test_table_rows_come_from_the_stored_json(store):
    ids = diagnose_store(store)
    labels = [(e.id, f"C{e.campaign_id}") for e in store.entries(kind="measured")]
    results = stored_diagnoses(store, labels)
    table = campaign_diagnosis_table(results)
    assert [row[1] for row in table.rows] == ["cantilever", "bend_twist"]
    for row, (_, _, result, _, _) in zip(table.rows, results, strict=True):
        assert row[2] == result["effect"]
        assert row[4] == f"{result['fit_before']['chi2_per_dof']:.3g}"
    assert len(ids) == len(table.rows)


def test_a_failed_diagnosis_is_stored_with_its_reason(tmp_path, monkeypatch):
    import physval_data.diagnosis as report

    store = Store(tmp_path / "store")
    ingest_campaign(REPO / "experiments" / FAST[0], store)

    def refuse(measured, model="reference"):
        raise ValueError("the H and W readings need positive standard deviations")

    monkeypatch.setattr(report, "diagnose", refuse)
    (diagnosis_id,) = diagnose_store(store)
    result, error, figure = read_diagnosis(store.get(diagnosis_id))
    assert result is None and figure is None and "positive standard deviations" in error
    table = campaign_diagnosis_table(stored_diagnoses(store, [(1, "C1")]))
    assert "not diagnosed" in table.rows[0][2]


def test_a_catalog_written_before_the_diagnosis_kind_is_migrated(tmp_path):
    path = tmp_path / "old"
    (path / "datasets").mkdir(parents=True)
    old = SCHEMA.replace(",\n                                       'diagnosis'", "")
    assert "'diagnosis'" not in old
    con = sqlite3.connect(path / "catalog.sqlite")
    con.executescript(old)
    con.execute("INSERT INTO datasets (kind, protocol, file, sha256, created) VALUES"
                " ('score', 'cantilever', 'datasets/score-000001.nc', 'x', 'now')")
    con.commit()
    con.close()
    store = Store(path)
    (entry,) = store.entries()
    assert entry.id == 1 and entry.kind == "score" and entry.sha256 == "x"
    ingest_campaign(REPO / "experiments" / FAST[0], store)
    diagnose_store(store)  # the widened CHECK accepts the new kind
    assert [e.kind for e in store.entries()] == ["score", "measured", "diagnosis"]


def test_a_failed_diagnosis_is_tried_again(tmp_path, monkeypatch):
    import physval_data.diagnosis as report

    store = Store(tmp_path / "store")
    ingest_campaign(REPO / "experiments" / FAST[0], store)
    original = report.diagnose
    monkeypatch.setattr(report, "diagnose", lambda measured, model="reference": 1 / 0)
    (failed,) = diagnose_store(store)
    assert "ZeroDivisionError" in read_diagnosis(store.get(failed))[1]
    monkeypatch.setattr(report, "diagnose", original)
    (again,) = diagnose_store(store)
    assert again != failed and read_diagnosis(store.get(again))[0]["effect"] == "none"
    assert diagnose_store(store) == [again]
    (row,) = campaign_diagnosis_table(stored_diagnoses(store, [(1, "C1")])).rows
    assert row[2] == "none"


def test_a_changed_effect_catalogue_is_not_served_a_stored_diagnosis(store, monkeypatch):
    """A plug-in effect installed (or removed, or upgraded) changes what a diagnosis fits, so
    its digest changes and the stored diagnosis is not reused."""
    from physval_data.diagnosis.catalogue import catalogue
    from physval_data.diagnosis.stored import diagnosis_digest, simulated_digest

    measured = store.entries(kind="measured")[0]
    fake_simulated = replace(measured, kind="simulated", input_digest="abc")
    before = diagnosis_digest(measured), simulated_digest(measured, fake_simulated)
    monkeypatch.setitem(catalogue().origins, (measured.protocol, "lab_draft"),
                        "lab_effects:DRAFT from lab-effects 1.0")
    after = diagnosis_digest(measured), simulated_digest(measured, fake_simulated)
    assert before[0] != after[0] and before[1] != after[1]
    monkeypatch.setitem(catalogue().origins, (measured.protocol, "lab_draft"),
                        "lab_effects:DRAFT from lab-effects 1.1")
    assert diagnosis_digest(measured) not in (before[0], after[0])
