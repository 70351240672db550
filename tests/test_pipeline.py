"""The main job's sweep: reuse of unchanged results, and the same grades through dask."""

from __future__ import annotations

import pytest

from physval_data.pipeline import run_pipeline
from physval_data.store import Store


def test_pipeline_reuses_unchanged_results(tmp_path):
    store = Store(tmp_path / "store")
    first = run_pipeline(store, solvers=["kirchhoff-rod"], progress=False)
    assert first.simulated == 6 and first.reused == 0
    again = run_pipeline(store, solvers=["kirchhoff-rod"], progress=False)
    assert again.simulated == 0 and again.reused == 6
    assert [r["grade"] for r in again.scores] == [r["grade"] for r in first.scores]
    assert store.check() == []


def test_dask_local_cluster_gives_identical_grades(tmp_path):
    pytest.importorskip("distributed", reason="dask.distributed (extra [dist]) not installed")
    serial = run_pipeline(Store(tmp_path / "a"), solvers=["kirchhoff-rod"], progress=False)
    parallel = run_pipeline(Store(tmp_path / "b"), solvers=["kirchhoff-rod"], jobs=2,
                            progress=False)

    def key(rows):
        return sorted((r["solver"], str(r["variant"]), r["grade"], r["probabilities"]["pass"],
                       round(r["max_abs_E_over_uval"], 12)) for r in rows)

    assert key(serial.scores) == key(parallel.scores)
