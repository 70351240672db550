"""The store: idempotent re-ingest, versions, atomicity under kill, concurrency, corruption."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import EXAMPLE_MEASUREMENTS, EXAMPLE_SAMPLES, EXAMPLE_TOML, write_campaign

from physval_data.cli import main
from physval_data.errors import StoreError
from physval_data.ingest import ingest_campaign
from physval_data.store import Store


def _consistent(store_path: Path) -> Store:
    store = Store(store_path)
    assert store.check() == []
    for entry in store.entries(kind="measured"):
        store.get(entry.id)  # sha256 verified on read
    return store


def test_reingest_identical_is_a_noop_and_changes_make_a_new_version(tmp_path, capsys):
    store = Store(tmp_path / "store")
    folder = write_campaign(tmp_path / "c")
    first = ingest_campaign(folder, store)
    assert first.put.created and first.put.version == 1
    again = ingest_campaign(folder, store)
    assert not again.put.created and again.put.id == first.put.id
    assert "unchanged" in again.put.message
    assert len(store.entries()) == 1
    changed = write_campaign(tmp_path / "c",
                             measurements=EXAMPLE_MEASUREMENTS.replace("9.7753", "9.7800"))
    second = ingest_campaign(changed, store)
    assert second.put.created and second.put.version == 2
    entries = store.entries(kind="measured")
    assert [e.version for e in entries] == [1, 2]
    assert store.get(first.put.id)["H"][1] == pytest.approx(0.097753)  # old one untouched
    assert store.get(second.put.id)["H"][1] == pytest.approx(0.0978)
    assert main(["--store", str(tmp_path / "store"), "ingest", str(folder)]) == 0
    assert "unchanged" in capsys.readouterr().out


def test_titles_and_sample_ids_never_become_paths(tmp_path):
    store = Store(tmp_path / "store")
    toml = EXAMPLE_TOML.replace('"PET strips, clamp A"', '"../../../etc/evil"')
    samples = EXAMPLE_SAMPLES.replace("PET-1,PET", "../../x,PET")
    folder = write_campaign(tmp_path / "c", toml=toml, samples=samples,
                            measurements=EXAMPLE_MEASUREMENTS.replace("PET-1", "../../x"))
    result = ingest_campaign(folder, store)
    entry = store.entry(result.put.id)
    assert entry.file == f"objects/{entry.sha256[:2]}/{entry.sha256}.nc"  # content-addressed
    assert (store.path / entry.file).resolve().is_relative_to(store.path.resolve())
    assert store.get(result.put.id)["sample"].values.tolist() == ["../../x"]


def test_corrupted_file_is_reported_and_never_read(tmp_path, capsys):
    store = Store(tmp_path / "store")
    result = ingest_campaign(write_campaign(tmp_path / "c"), store)
    path = store.path / store.entry(result.put.id).file
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="does not match"):
        store.get(result.put.id)
    assert main(["--store", str(store.path), "check"]) == 2
    assert "sha256 does not match" in capsys.readouterr().err


def _many_campaigns(root: Path, count: int) -> list[Path]:
    folders = []
    for k in range(count):
        toml = f'protocol = "cantilever"\ntitle = "campaign {k}"\n[uncertainty]\nH = "1 mm"\n' \
               'W = "1 mm"\nlength = "0.5 mm"\n'
        rows = "".join(f"PET-1,{10 + j * 0.5 + k * 0.01},{1 + j * 0.2},{9 + j * 0.3}\n"
                       for j in range(40))
        folders.append(write_campaign(root / f"c{k}", toml=toml,
                                      measurements="sample_id,length [cm],H [cm],W [cm]\n" + rows))
    return folders


INGEST = [sys.executable, "-m", "physval_data.cli"]


@pytest.mark.parametrize("delay", [pytest.param(0.4, marks=pytest.mark.slow), 0.9,
                                   pytest.param(1.6, marks=pytest.mark.slow),
                                   pytest.param(2.5, marks=pytest.mark.slow)])  # ~5 s each
def test_ingest_killed_at_any_moment_leaves_a_consistent_store(tmp_path, delay):
    folders = _many_campaigns(tmp_path / "campaigns", 12)
    store_path = tmp_path / "store"
    env = dict(os.environ, PHYSVAL_STORE=str(store_path))
    proc = subprocess.Popen(INGEST + ["ingest", *map(str, folders)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(delay)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    store = _consistent(store_path)
    done = len(store.entries(kind="measured"))
    assert 0 <= done <= len(folders)
    # a rerun (in this process: the killed one is gone) completes the job without
    # duplicating anything
    assert main(["--store", str(store_path), "ingest", *map(str, folders)]) == 0
    store = _consistent(store_path)
    assert len(store.entries(kind="measured")) == len(folders)
    assert list((store_path / "tmp").iterdir()) == []


def test_two_concurrent_ingests_both_succeed_and_agree(tmp_path):
    folders = _many_campaigns(tmp_path / "campaigns", 8)
    store_path = tmp_path / "store"
    Store(store_path)
    env = dict(os.environ, PHYSVAL_STORE=str(store_path))
    # one process ingests the first half then all, the other the second half then all:
    # distinct and identical content race each other.
    a = subprocess.Popen(INGEST + ["ingest", *map(str, folders[:4] + folders)], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    b = subprocess.Popen(INGEST + ["ingest", *map(str, folders[4:] + folders)], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert a.wait(timeout=300) == 0, a.stderr.read()
    assert b.wait(timeout=300) == 0, b.stderr.read()
    store = _consistent(store_path)
    entries = store.entries(kind="measured")
    assert len(entries) == len(folders)
    assert sorted(e.title for e in entries) == sorted(f"campaign {k}" for k in range(8))
