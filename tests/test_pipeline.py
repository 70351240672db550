"""The main job's sweep: reuse of unchanged results, the same grades and tables cold, warm and
through dask, the jobs rule, corrupted cached results, and (slow) the full pipeline with the
campaign diagnoses."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from physval_data.pipeline import machine_cores, resolve_jobs, run_pipeline
from physval_data.report import tables as tb
from physval_data.report.build import build_report, collect, make_tables
from physval_data.store import Store

REPO = Path(__file__).resolve().parents[1]


def test_pipeline_reuses_unchanged_results_and_recomputes_a_corrupted_one(tmp_path, capsys):
    store = Store(tmp_path / "store")
    first = run_pipeline(store, solvers=["kirchhoff-rod"], progress=False, diagnose=False)
    assert first.simulated == 6 and first.reused == 0
    again = run_pipeline(store, solvers=["kirchhoff-rod"], progress=False, diagnose=False)
    assert again.simulated == 0 and again.reused == 6
    assert [r["grade"] for r in again.scores] == [r["grade"] for r in first.scores]
    assert store.check() == []
    stages = first.clock.totals()
    assert {"ingest", "planning", "sweep", "scoring", "convergence"} <= set(stages)
    assert "diagnosis" not in stages
    assert len(first.clock.items("sweep")) == 6 and not again.clock.items("sweep")

    # a cached result whose file no longer matches its digest: detected, recomputed, one line
    victim = store.entries(kind="simulated", solver="kirchhoff-rod")[2]
    path = store.path / victim.file
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    assert store.check() != []
    capsys.readouterr()
    third = run_pipeline(store, solvers=["kirchhoff-rod"], progress=False, diagnose=False)
    warnings = [line for line in capsys.readouterr().err.splitlines()
                if "did not match its sha256" in line]
    assert len(warnings) == 1 and f"dataset {victim.id} " in warnings[0]
    assert third.simulated == 1 and third.reused == 5
    assert store.check() == []
    assert sorted((r["solver"], str(r["variant"]), r["grade"]) for r in third.scores) == sorted(
        (r["solver"], str(r["variant"]), r["grade"]) for r in first.scores)


def _edit_first_row(experiments: Path, column: str, factor: float) -> None:
    path = experiments / "cantilever" / "synthetic-pet-acetate-vps" / "measurements.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    at = next(i for i, name in enumerate(header) if name.startswith(column))
    cells = lines[1].split(",")
    cells[at] = f"{float(cells[at]) * factor:.6g}"
    lines[1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def test_an_edited_reading_reuses_the_sweeps_an_edited_length_reruns_them(tmp_path):
    experiments = _cantilever_experiments(tmp_path)
    store = Store(tmp_path / "store")
    first = run_pipeline(store, experiments, solvers=["kirchhoff-rod"], progress=False,
                         diagnose=False)
    assert first.simulated == 6

    # A corrected reading (W of the first row): a new campaign version, same sweep inputs.
    _edit_first_row(experiments, "W", 1.001)
    second = run_pipeline(store, experiments, solvers=["kirchhoff-rod"], progress=False,
                          diagnose=False)
    assert second.simulated == 0 and second.reused == 12  # v1's six, v2's six copied
    old, new = (sorted(e.id for e in store.entries(kind="measured")))
    copies = [e for e in store.entries(kind="simulated") if e.parents == [new]]
    assert len(copies) == 6
    for copy in copies:
        (original,) = [e for e in store.entries(kind="simulated") if e.parents == [old]
                       and e.variant == copy.variant]
        a, b = store.get(original.id), store.get(copy.id)
        assert b.attrs["measured_dataset"] == new and a.attrs["measured_dataset"] == old
        for name in a.data_vars:
            assert (a[name].to_numpy() == b[name].to_numpy()).all(), name
    # The new version is scored (against its own reading) beside the old one.
    assert sorted(r["campaign"] for r in second.scores).count(copies[0].campaign_id) == 6
    assert store.check() == []

    # An edited free length changes the sweep inputs: every sweep runs again.
    _edit_first_row(experiments, "length", 1.01)
    third = run_pipeline(store, experiments, solvers=["kirchhoff-rod"], progress=False,
                         diagnose=False)
    assert third.simulated == 6 and third.reused == 12


@pytest.mark.slow  # two diagnosed pipeline runs (~15 s); the edited-reading reuse stays fast
def test_an_edited_reading_copies_the_solver_output_diagnoses(tmp_path, monkeypatch, capsys):
    from physval_data.diagnosis.stored import diagnose_simulated_store, read_diagnosis
    from physval_data.protocols.cantilever.protocol import CantileverProtocol

    experiments = _cantilever_experiments(tmp_path)
    store = Store(tmp_path / "store")
    run_pipeline(store, experiments, solvers=["kirchhoff-rod"], progress=False, diagnose=False)
    first = diagnose_simulated_store(store)
    assert len(first) == 6
    _edit_first_row(experiments, "W", 1.001)
    run_pipeline(store, experiments, solvers=["kirchhoff-rod"], progress=False, diagnose=False)

    def must_not_run(*args, **kwargs):
        raise RuntimeError("recomputed")

    monkeypatch.setattr(CantileverProtocol, "diagnose_simulated", must_not_run)
    capsys.readouterr()
    second = diagnose_simulated_store(store)
    assert "recomputed" not in capsys.readouterr().err
    assert len(second) == 6 and set(second).isdisjoint(first)
    for new_id, old_id in zip(second, first, strict=True):
        new, old = store.entry(new_id), store.entry(old_id)
        assert new.variant == old.variant and new.parents != old.parents
        assert read_diagnosis(store.get(new_id))[0] == read_diagnosis(store.get(old_id))[0]
    # The copy is what a fresh diagnosis of the new version gives (the digest covers it all).
    monkeypatch.undo()
    copied = store.entry(second[0])
    measured_id, simulated_id = copied.parents
    fresh = CantileverProtocol().diagnose_simulated(store.get(simulated_id),
                                                    store.get(measured_id))
    stored = read_diagnosis(store.get(second[0]))[0]
    assert json.loads(fresh.to_json(extras=True)) == stored


@pytest.mark.slow
def test_campaign_diagnoses_on_two_workers_are_the_serial_ones(tmp_path):
    pytest.importorskip("distributed", reason="dask.distributed (extra [dist]) not installed")
    from physval_data.diagnosis.stored import read_diagnosis

    experiments = _cantilever_experiments(tmp_path)
    stores = []
    for jobs in (1, 2):
        store = Store(tmp_path / f"jobs{jobs}")
        run_pipeline(store, experiments, solvers=["kirchhoff-rod"], jobs=jobs, progress=False,
                     diagnose=True)
        # (the input digests are left out: a campaign's carries its measured file's sha256,
        # which differs between two stores)
        stores.append([(e.id, e.kind, e.parents, read_diagnosis(store.get(e.id))[0])
                       for e in store.entries(kind="diagnosis")])
    serial, parallel = stores
    assert len(serial) == 7  # the campaign and its six solver outputs
    assert serial == parallel


@pytest.mark.slow
def test_full_pipeline_diagnoses_every_campaign_and_reuses_it(tmp_path):
    store = Store(tmp_path / "store")
    first = run_pipeline(store, solvers=["kirchhoff-rod"], progress=False)
    assert first.simulated == 6 and first.reused == 0
    n_campaigns = len(store.entries(kind="measured"))
    assert len(first.diagnoses) == n_campaigns
    again = run_pipeline(store, solvers=["kirchhoff-rod"], progress=False)
    assert again.simulated == 0 and again.reused == 6
    assert again.diagnoses == first.diagnoses
    assert [r["grade"] for r in again.scores] == [r["grade"] for r in first.scores]
    assert store.check() == []


def _tables(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.md")) + sorted(out.glob("*.tex"))}


def _cantilever_experiments(tmp_path: Path) -> Path:
    experiments = tmp_path / "experiments"
    shutil.copytree(REPO / "experiments" / "cantilever", experiments / "cantilever")
    return experiments


def _grades(rows):
    return sorted((r["solver"], str(r["variant"]), r["grade"], r["probabilities"]["pass"],
                   round(r["max_abs_E_over_uval"], 12)) for r in rows)


def _markdown_tables(store: Store) -> list[str]:
    """The report's tables read from the store (without the figures and the simulator
    diagnosis table, which the slow test below covers)."""
    return [tb.markdown(t) for t in make_tables(collect(store))]


@pytest.mark.slow  # three pipeline runs, one on two dask workers (~35 s)
def test_grades_and_tables_identical_cold_warm_and_parallel(tmp_path):
    pytest.importorskip("distributed", reason="dask.distributed (extra [dist]) not installed")
    experiments = _cantilever_experiments(tmp_path)
    serial = Store(tmp_path / "a")
    cold = run_pipeline(serial, experiments, solvers=["kirchhoff-rod"], progress=False,
                        diagnose=False)
    cold_tables = _markdown_tables(serial)
    warm = run_pipeline(serial, experiments, solvers=["kirchhoff-rod"], progress=False,
                        diagnose=False)
    assert warm.simulated == 0 and warm.reused == cold.simulated == 6
    parallel_store = Store(tmp_path / "b")
    parallel = run_pipeline(parallel_store, experiments, solvers=["kirchhoff-rod"], jobs=2,
                            progress=False, diagnose=False)
    assert _grades(cold.scores) == _grades(warm.scores) == _grades(parallel.scores)
    assert len(cold_tables) >= 4 and any("n_elements" in t for t in cold_tables)
    assert _markdown_tables(serial) == cold_tables
    assert _markdown_tables(parallel_store) == cold_tables


@pytest.mark.slow
def test_report_tables_byte_identical_cold_warm_and_parallel(tmp_path):
    pytest.importorskip("distributed", reason="dask.distributed (extra [dist]) not installed")
    experiments = _cantilever_experiments(tmp_path)
    serial = Store(tmp_path / "a")
    run_pipeline(serial, experiments, solvers=["kirchhoff-rod"], progress=False, diagnose=False)
    build_report(serial, tmp_path / "cold")
    run_pipeline(serial, experiments, solvers=["kirchhoff-rod"], progress=False, diagnose=False)
    build_report(serial, tmp_path / "warm")
    parallel = Store(tmp_path / "b")
    run_pipeline(parallel, experiments, solvers=["kirchhoff-rod"], jobs=2, progress=False,
                 diagnose=False)
    build_report(parallel, tmp_path / "parallel")
    cold = _tables(tmp_path / "cold")
    assert "results.md" in cold and "diagnosis.md" in cold
    assert _tables(tmp_path / "warm") == cold
    assert _tables(tmp_path / "parallel") == cold


def test_jobs_above_the_cores_are_capped_with_a_note():
    cores = machine_cores()
    jobs, note = resolve_jobs(cores + 6)
    assert jobs == cores and note and f"--jobs {cores + 6} capped at {cores}" in note
    assert resolve_jobs(1) == (1, None)
    default, _ = resolve_jobs(None)
    assert 1 <= default <= min(2, cores)


@pytest.mark.slow  # a pipeline run (~15 s)
def test_grades_of_an_earlier_variant_schema_are_left_out_with_a_notice(tmp_path, monkeypatch):
    # A solver that gains a variant parameter: its stored grades (stored under the old set of
    # parameters) are not shown beside the new ones; the report says how many it left out.
    from physval_data.registry import Variant, registry
    from physval_data.report.build import notices

    store = Store(tmp_path / "store")
    run_pipeline(store, _cantilever_experiments(tmp_path), solvers=["kirchhoff-rod"],
                 progress=False, diagnose=False)
    before = collect(store)
    assert before.scores and not before.stale
    cls = registry().solvers["kirchhoff-rod"]
    monkeypatch.setattr(cls, "variants", {**cls.variants, "new_knob": Variant(1)})
    after = collect(store)
    assert not [s for s in after.scores if s.solver == "kirchhoff-rod"]
    assert after.stale == {"kirchhoff-rod": len(before.scores)}
    assert any("earlier set of its variant parameters" in n for n in notices(after))
