"""``physval push SRC --to DEST`` between embedded stores (the PostgreSQL destination is in
tests/test_shared_store.py): exact copy, idempotent, and refused for a source failing check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from physval_data.cli import main
from physval_data.ingest import ingest_campaign
from physval_data.store import Store

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).parents[1]


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Store:
    """A store with two campaigns and a result with parents on each."""
    store = Store(tmp_path_factory.mktemp("push") / "source")
    for folder in (DATA / "pet_clamp_a", REPO / "experiments/cantilever/synthetic-pet-acetate-vps"):
        measured = ingest_campaign(folder, store).put
        result = xr.Dataset({"grade": ("i", np.arange(2.0) + measured.id)},
                            attrs={"protocol": "cantilever"})
        store.put_result(result, "score", campaign_id=measured.campaign_id, solver="peer",
                         variant={"n": 3}, input_digest=f"inputs {measured.id}",
                         parents=[measured.id])
    return store


def _summary(store: Store) -> list[tuple]:
    return [(e.kind, e.protocol, e.title, e.version, e.solver, e.input_digest, e.sha256,
             len(e.parents)) for e in store.entries()]


def test_push_copies_everything_and_twice_changes_nothing(source, tmp_path, capsys):
    destination = tmp_path / "shared"
    assert main(["push", str(source.path), "--to", str(destination)]) == 0
    assert "4 new, 0 already there" in capsys.readouterr().out
    copy = Store(destination)
    assert _summary(copy) == _summary(source)
    assert copy.check() == []
    for mine, theirs in zip(copy.entries(), source.entries(), strict=True):
        assert [copy.entry(p).sha256 for p in mine.parents] == \
            [source.entry(p).sha256 for p in theirs.parents]
        assert copy.file_path(mine).read_bytes() == source.file_path(theirs).read_bytes()
    assert copy.sample_rows(1) == source.sample_rows(1)
    files = sorted(p.name for p in copy.objects.rglob("*.nc"))
    assert main(["push", str(source.path), "--to", str(destination)]) == 0
    assert "0 new, 4 already there" in capsys.readouterr().out
    assert _summary(Store(destination)) == _summary(source)
    assert sorted(p.name for p in copy.objects.rglob("*.nc")) == files


def test_a_source_failing_check_sends_nothing(tmp_path, capsys):
    store = Store(tmp_path / "source")
    result = ingest_campaign(DATA / "pet_clamp_a", store)
    path = store.file_path(store.entry(result.put.id))
    path.write_bytes(path.read_bytes()[:-1] + b"!")
    assert main(["push", str(store.path), "--to", str(tmp_path / "shared")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: source {store.path} fails 'physval check' (1 problem(s),")
    assert err.endswith("nothing sent") and len(err.splitlines()) == 1
    assert not (tmp_path / "shared").exists()
