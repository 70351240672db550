"""The embedded store after issue 15: Alembic migrations in place, content-addressed files,
submitter, and one-line errors for a bad store URL (no PostgreSQL server needed)."""

from __future__ import annotations

import getpass
import hashlib
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from physval_data.ingest import ingest_campaign
from physval_data.store import SCHEMA, Store
from physval_data.store.catalog import HEAD
from physval_data.store.migrate import revision

DATA = Path(__file__).parent / "data"


def _legacy_store(path: Path) -> Path:
    """A store as physval wrote it before Alembic: SCHEMA, a file named by its dataset id."""
    (path / "datasets").mkdir(parents=True)
    ds = xr.Dataset({"x": ("i", np.arange(3.0))}, attrs={"protocol": "cantilever"})
    file = path / "datasets" / "score-000001.nc"
    ds.to_netcdf(file, engine="netcdf4")
    sha = hashlib.sha256(file.read_bytes()).hexdigest()
    con = sqlite3.connect(path / "catalog.sqlite")
    con.executescript(SCHEMA)
    con.execute("INSERT INTO datasets (kind, protocol, file, sha256, created) VALUES"
                " ('score', 'cantilever', 'datasets/score-000001.nc', ?, 'then')", (sha,))
    con.commit()
    con.close()
    return file


def test_a_pre_alembic_store_is_migrated_in_place_and_keeps_its_files(tmp_path):
    legacy = _legacy_store(tmp_path / "old")
    before = legacy.read_bytes()
    store = Store(tmp_path / "old")
    with store.engine.connect() as con:
        assert revision(con) == HEAD
    (entry,) = store.entries()
    assert entry.file == "datasets/score-000001.nc" and store.file_path(entry) == legacy
    assert store.check() == []
    assert store.get(1)["x"].values.tolist() == [0.0, 1.0, 2.0]
    assert legacy.read_bytes() == before
    result = ingest_campaign(DATA / "pet_clamp_a", store)
    new = store.entry(result.put.id)
    assert new.id == 2 and new.file.startswith("objects/")
    assert store.check() == []
    Store(tmp_path / "old")  # opening again migrates nothing and sweeps nothing
    assert legacy.is_file() and store.file_path(new).is_file()


def test_the_same_bytes_are_stored_once_whoever_submits_them(tmp_path):
    store = Store(tmp_path / "store")
    ds = xr.Dataset({"g": ("i", np.linspace(0, 1, 5))}, attrs={"protocol": "cantilever"})
    ds.to_netcdf(tmp_path / "a.nc", engine="netcdf4", format="NETCDF4")
    tmp = store.tmp / "a.nc"
    data = (tmp_path / "a.nc").read_bytes()
    sha = hashlib.sha256(data).hexdigest()
    ids = []
    for variant in ({"n": 1}, {"n": 2}):
        tmp.write_bytes(data)
        ids.append(store._put_result(tmp, sha, "score", "cantilever", None, "x", variant,
                                     "digest", []).id)
    first, second = (store.entry(i) for i in ids)
    assert first.id != second.id and first.sha256 == second.sha256 == sha
    assert first.file == second.file
    assert [p.name for p in store.objects.rglob("*.nc")] == [f"{sha}.nc"]
    assert first.submitter == getpass.getuser()
    assert store.check() == []


def test_an_object_without_its_row_is_reported_then_swept(tmp_path):
    store = Store(tmp_path / "store")
    stray = store.objects / "ab" / f"{'ab' * 32}.nc"
    stray.parent.mkdir()
    stray.write_bytes(b"never committed")
    assert store.check() == [f"{stray.name}: file not in the catalog"]
    assert Store(tmp_path / "store").check() == [] and not stray.exists()


def _physval(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "physval_data.cli", *args], cwd=cwd,
                          env=dict(os.environ, **env), capture_output=True, text=True,
                          timeout=120)


def test_an_unreachable_database_is_one_line_and_writes_nothing(tmp_path):
    objects = tmp_path / "objects"
    run = _physval(["--store", "postgresql://nobody@127.0.0.1:9/physval", "list"], tmp_path,
                   PHYSVAL_OBJECTS=str(objects))
    assert run.returncode == 2, run.stderr
    (line,) = run.stderr.strip().splitlines()
    assert line.startswith("error: store 127.0.0.1:9/physval: cannot open the catalog (")
    assert "refused" in line.lower()
    assert list(tmp_path.iterdir()) == []  # no physval-store/, no objects/


def test_a_server_store_without_an_object_directory_is_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PHYSVAL_OBJECTS"}
    run = subprocess.run([sys.executable, "-m", "physval_data.cli", "check"], cwd=tmp_path,
                         env=dict(env, PHYSVAL_STORE="postgresql://u@db.example:5432/x"),
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert run.stderr.strip() == ("error: store db.example:5432/x: set PHYSVAL_OBJECTS to the"
                                  " directory of the shared dataset files (a server catalog"
                                  " has none beside it)")
    assert list(tmp_path.iterdir()) == []


def test_a_misconfigured_database_url_is_one_line(tmp_path):
    run = _physval(["--store", "postgresql://u@db.example:port/x", "list"], tmp_path,
                   PHYSVAL_OBJECTS=str(tmp_path / "objects"))
    assert run.returncode == 2
    (line,) = run.stderr.strip().splitlines()
    assert line.startswith("error: store URL 'postgresql://u@db.example:port/x' is misconfigured")
    assert list(tmp_path.iterdir()) == []
