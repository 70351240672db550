"""The store: netCDF files plus a SQLite catalog, with atomic writes and sha256 provenance.

Layout of a store directory (``$PHYSVAL_STORE``, default ``./physval-store``)::

    catalog.sqlite        campaigns, samples, datasets (kind measured | simulated | score |
                          convergence)
    datasets/<kind>-<id>.nc
    tmp/                  files being written (never read), named after the writer's pid

A write first puts the complete netCDF file in ``tmp/``, then, inside one ``BEGIN IMMEDIATE``
catalog transaction, inserts the rows, renames the file into ``datasets/`` and commits. A process
killed at any moment leaves either the old store or the new one: a file renamed but never
committed is an orphan, removed (under the same lock) the next time the store is opened, as is
a temporary file whose writing process no longer exists. File
names are built from integer ids only, so sample ids and titles never become paths.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import xarray as xr

from physval_data.errors import StoreError

KINDS = ("measured", "simulated", "score", "convergence", "diagnosis")
DEFAULT_STORE = "physval-store"
SCHEMA = """
CREATE TABLE IF NOT EXISTS campaigns (
    id INTEGER PRIMARY KEY,
    title TEXT NOT NULL,
    protocol TEXT NOT NULL,
    version INTEGER NOT NULL,
    digest TEXT NOT NULL,
    synthetic INTEGER NOT NULL,
    source TEXT,
    created TEXT NOT NULL,
    UNIQUE (title, version)
);
CREATE TABLE IF NOT EXISTS samples (
    campaign_id INTEGER NOT NULL REFERENCES campaigns(id),
    sample_id TEXT NOT NULL,
    material TEXT,
    cross_section TEXT,
    PRIMARY KEY (campaign_id, sample_id)
);
CREATE TABLE IF NOT EXISTS datasets (
    id INTEGER PRIMARY KEY,
    kind TEXT NOT NULL CHECK (kind IN ('measured', 'simulated', 'score', 'convergence',
                                       'diagnosis')),
    protocol TEXT NOT NULL,
    campaign_id INTEGER REFERENCES campaigns(id),
    solver TEXT,
    variant TEXT NOT NULL DEFAULT '{}',
    input_digest TEXT,
    parents TEXT NOT NULL DEFAULT '[]',
    file TEXT NOT NULL UNIQUE,
    sha256 TEXT NOT NULL,
    created TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS datasets_lookup ON datasets (kind, protocol, solver, input_digest);
"""


@dataclass(frozen=True)
class Entry:
    """One dataset of the catalog."""

    id: int
    kind: str
    protocol: str
    campaign_id: int | None
    solver: str | None
    variant: dict[str, Any]
    input_digest: str | None
    parents: list[int]
    file: str
    sha256: str
    created: str
    title: str | None = None
    version: int | None = None
    synthetic: bool | None = None

    def as_dict(self) -> dict[str, Any]:
        """Plain dictionary (for JSON output)."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class PutResult:
    """What a write did: the dataset id, and whether it was new."""

    id: int
    campaign_id: int | None
    created: bool
    version: int | None = None
    message: str = ""


def file_sha256(path: Path) -> str:
    """sha256 hex digest of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def default_store_path() -> Path:
    """``$PHYSVAL_STORE`` or ``./physval-store``."""
    return Path(os.environ.get("PHYSVAL_STORE", DEFAULT_STORE))


class Store:
    """A catalogued directory of netCDF datasets.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        The store directory; created when missing. Default :func:`default_store_path`.
    timeout : float
        Seconds to wait for another process's write lock before failing cleanly.
    """

    def __init__(self, path: str | Path | None = None, *, timeout: float = 60.0):
        self.path = Path(path) if path is not None else default_store_path()
        self.timeout = timeout
        (self.path / "datasets").mkdir(parents=True, exist_ok=True)
        (self.path / "tmp").mkdir(exist_ok=True)
        with self._connect() as con:
            con.executescript(SCHEMA)
        self._migrate()
        self._recover()

    def _migrate(self) -> None:
        """Widen the ``kind`` check of a catalog written before the ``diagnosis`` kind.

        SQLite cannot alter a CHECK constraint: the table is rebuilt under the new schema and
        its rows copied, in one exclusive transaction (ids, files and sha256 unchanged).
        """
        with self._connect() as con:
            row = con.execute("SELECT sql FROM sqlite_master WHERE type = 'table' AND"
                              " name = 'datasets'").fetchone()
        if row is None or "'diagnosis'" in row["sql"]:
            return
        create = SCHEMA[SCHEMA.index("CREATE TABLE IF NOT EXISTS datasets"):
                        SCHEMA.index("CREATE INDEX")]
        with self._write() as con:
            row = con.execute("SELECT sql FROM sqlite_master WHERE type = 'table' AND"
                              " name = 'datasets'").fetchone()
            if "'diagnosis'" in row["sql"]:  # another process migrated meanwhile
                return
            con.execute(create.replace("IF NOT EXISTS datasets", "datasets_migrated"))
            con.execute("INSERT INTO datasets_migrated SELECT * FROM datasets")
            con.execute("DROP TABLE datasets")
            con.execute("ALTER TABLE datasets_migrated RENAME TO datasets")
            con.execute("CREATE INDEX IF NOT EXISTS datasets_lookup ON datasets"
                        " (kind, protocol, solver, input_digest)")

    # -- connections and locking -------------------------------------------------------------
    def _connect(self) -> sqlite3.Connection:
        con = sqlite3.connect(self.path / "catalog.sqlite", timeout=self.timeout,
                              isolation_level=None)
        con.row_factory = sqlite3.Row
        return con

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """One exclusive catalog transaction: committed on success, rolled back on error."""
        con = self._connect()
        try:
            try:
                con.execute("BEGIN IMMEDIATE")
            except sqlite3.OperationalError as exc:
                raise StoreError(f"store {self.path} is busy ({exc}); try again") from exc
            try:
                yield con
                con.execute("COMMIT")
            except BaseException:
                con.execute("ROLLBACK")
                raise
        finally:
            con.close()

    def _recover(self) -> None:
        """Remove files left by a killed write: orphans in datasets/ and stale temporaries."""
        with self._write() as con:
            known = {row["file"] for row in con.execute("SELECT file FROM datasets")}
            for file in (self.path / "datasets").glob("*.nc"):
                if f"datasets/{file.name}" not in known:
                    file.unlink(missing_ok=True)
            for file in (self.path / "tmp").glob("*"):
                if _stale(file):
                    file.unlink(missing_ok=True)

    # -- writing -----------------------------------------------------------------------------
    def put_campaign(self, dataset: xr.Dataset, samples: list[tuple[str, str, str]],
                     source: str | None = None) -> PutResult:
        """Store a measured dataset of a campaign; identical content is a no-op.

        Parameters
        ----------
        dataset : xarray.Dataset
            The reduced dataset; its attrs give title, protocol, campaign_digest, synthetic.
        samples : list of tuple
            ``(sample_id, material, cross_section)`` for the catalog.
        source : str, optional
            Where the campaign was read from (informative).

        Returns
        -------
        PutResult
            ``created`` is False when the same content was already stored; a changed content
            under an existing title gets the next version.
        """
        attrs = dataset.attrs
        title, digest = str(attrs["title"]), str(attrs["campaign_digest"])
        tmp = self._write_temporary(dataset)
        try:
            with self._write() as con:
                same = con.execute(
                    "SELECT c.id, c.version, d.id AS dataset_id FROM campaigns c JOIN datasets d"
                    " ON d.campaign_id = c.id AND d.kind = 'measured'"
                    " WHERE c.title = ? AND c.digest = ?", (title, digest)).fetchone()
                if same is not None:
                    return PutResult(same["dataset_id"], same["id"], False, same["version"],
                                     f"unchanged: '{title}' v{same['version']} is already"
                                     f" stored as dataset {same['dataset_id']}")
                version = 1 + con.execute(
                    "SELECT COALESCE(MAX(version), 0) FROM campaigns WHERE title = ?", (title,)
                ).fetchone()[0]
                now = _now()
                cur = con.execute(
                    "INSERT INTO campaigns (title, protocol, version, digest, synthetic, source,"
                    " created) VALUES (?, ?, ?, ?, ?, ?, ?)",
                    (title, attrs["protocol"], version, digest, int(attrs.get("synthetic", 0)),
                     source, now))
                campaign_id = int(cur.lastrowid)
                con.executemany(
                    "INSERT INTO samples VALUES (?, ?, ?, ?)",
                    [(campaign_id, s, m, x) for s, m, x in samples])
                dataset_id = self._insert_dataset(con, tmp, "measured", attrs["protocol"],
                                                  campaign_id, None, {}, digest, [])
        finally:
            tmp.unlink(missing_ok=True)
        note = "new version" if version > 1 else "new"
        return PutResult(dataset_id, campaign_id, True, version,
                         f"{note}: '{title}' v{version} stored as dataset {dataset_id}")

    def put_result(self, dataset: xr.Dataset, kind: str, *, campaign_id: int | None,
                   solver: str | None, variant: dict[str, Any], input_digest: str | None,
                   parents: list[int] | None = None) -> PutResult:
        """Store a simulated or score dataset; the same kind, solver, variant and inputs
        already stored make this a no-op returning the existing id."""
        if kind not in KINDS:
            raise StoreError(f"unknown dataset kind {kind!r}")
        protocol = str(dataset.attrs["protocol"])
        variant_json = json.dumps(variant, sort_keys=True, default=str)
        parents_json = json.dumps(sorted(parents or []))
        tmp = self._write_temporary(dataset)
        try:
            with self._write() as con:
                if input_digest is not None:
                    row = con.execute(
                        "SELECT id FROM datasets WHERE kind = ? AND protocol = ? AND"
                        " solver IS ? AND variant = ? AND input_digest = ? AND parents = ?",
                        (kind, protocol, solver, variant_json, input_digest, parents_json),
                    ).fetchone()
                    if row is not None:
                        return PutResult(row["id"], campaign_id, False,
                                         message=f"unchanged: dataset {row['id']}")
                dataset_id = self._insert_dataset(con, tmp, kind, protocol, campaign_id, solver,
                                                  variant, input_digest, parents or [])
        finally:
            tmp.unlink(missing_ok=True)
        return PutResult(dataset_id, campaign_id, True, message=f"stored as dataset {dataset_id}")

    def _write_temporary(self, dataset: xr.Dataset) -> Path:
        """Write the complete file in tmp/ and flush it to disk."""
        handle, name = tempfile.mkstemp(prefix=f"{os.getpid()}-", suffix=".nc",
                                        dir=self.path / "tmp")
        os.close(handle)
        tmp = Path(name)
        try:
            dataset.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
            with open(tmp, "rb+") as file:
                os.fsync(file.fileno())
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return tmp

    def _insert_dataset(self, con: sqlite3.Connection, tmp: Path, kind: str, protocol: str,
                        campaign_id: int | None, solver: str | None, variant: dict[str, Any],
                        input_digest: str | None, parents: list[int]) -> int:
        """Insert the catalog row and move the file into place (inside the transaction)."""
        sha = file_sha256(tmp)
        cur = con.execute(
            "INSERT INTO datasets (kind, protocol, campaign_id, solver, variant, input_digest,"
            " parents, file, sha256, created) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (kind, protocol, campaign_id, solver, json.dumps(variant, sort_keys=True, default=str),
             input_digest, json.dumps(sorted(parents)), f"pending-{tmp.name}", sha, _now()))
        dataset_id = int(cur.lastrowid)
        relative = f"datasets/{kind}-{dataset_id:06d}.nc"
        con.execute("UPDATE datasets SET file = ? WHERE id = ?", (relative, dataset_id))
        os.replace(tmp, self.path / relative)
        _fsync_dir(self.path / "datasets")
        return dataset_id

    def replace_corrupted(self, dataset_id: int, dataset: xr.Dataset) -> str:
        """Replace the file of a dataset that no longer matches its catalog sha256 by a
        recomputed one (same id, kind and inputs; the catalog takes the new sha256).

        Parameters
        ----------
        dataset_id : int
            The corrupted dataset.
        dataset : xarray.Dataset
            Its recomputed content.

        Returns
        -------
        str
            The new sha256.
        """
        entry = self.entry(dataset_id)
        path = self.path / entry.file
        if path.is_file() and file_sha256(path) == entry.sha256:
            raise StoreError(f"dataset {dataset_id} is not corrupted: nothing replaced")
        tmp = self._write_temporary(dataset)
        try:
            sha = file_sha256(tmp)
            with self._write() as con:
                con.execute("UPDATE datasets SET sha256 = ? WHERE id = ?", (sha, dataset_id))
                os.replace(tmp, path)
                _fsync_dir(path.parent)
        finally:
            tmp.unlink(missing_ok=True)
        return sha

    # -- reading -----------------------------------------------------------------------------
    def entries(self, *, protocol: str | None = None, kind: str | None = None,
                solver: str | None = None, campaign_id: int | None = None) -> list[Entry]:
        """Catalog entries, filtered, oldest first."""
        query = ("SELECT d.*, c.title, c.version, c.synthetic FROM datasets d"
                 " LEFT JOIN campaigns c ON c.id = d.campaign_id WHERE 1 = 1")
        args: list[Any] = []
        for column, value in (("d.protocol", protocol), ("d.kind", kind), ("d.solver", solver),
                              ("d.campaign_id", campaign_id)):
            if value is not None:
                query += f" AND {column} = ?"
                args.append(value)
        with self._connect() as con:
            rows = con.execute(query + " ORDER BY d.id", args).fetchall()
        return [_entry(row) for row in rows]

    def entry(self, dataset_id: int) -> Entry:
        """One catalog entry; StoreError when unknown."""
        with self._connect() as con:
            row = con.execute(
                "SELECT d.*, c.title, c.version, c.synthetic FROM datasets d LEFT JOIN campaigns"
                " c ON c.id = d.campaign_id WHERE d.id = ?", (int(dataset_id),)).fetchone()
        if row is None:
            raise StoreError(f"no dataset {dataset_id} in store {self.path}")
        return _entry(row)

    def find(self, kind: str, protocol: str, solver: str | None, variant: dict[str, Any],
             input_digest: str, parents: list[int] | None = None) -> Entry | None:
        """The stored dataset with exactly these inputs, if any (for reuse)."""
        with self._connect() as con:
            row = con.execute(
                "SELECT d.*, NULL AS title, NULL AS version, NULL AS synthetic FROM datasets d"
                " WHERE kind = ? AND protocol = ? AND solver IS ? AND variant = ? AND"
                " input_digest = ? AND parents = ?",
                (kind, protocol, solver, json.dumps(variant, sort_keys=True, default=str),
                 input_digest, json.dumps(sorted(parents or [])))).fetchone()
        return _entry(row) if row is not None else None

    def get(self, dataset_id: int) -> xr.Dataset:
        """Load a dataset into memory after checking its sha256 against the catalog."""
        entry = self.entry(dataset_id)
        path = self.path / entry.file
        if not path.is_file():
            raise StoreError(f"dataset {dataset_id}: file {entry.file} is missing")
        if file_sha256(path) != entry.sha256:
            raise StoreError(
                f"dataset {dataset_id}: {entry.file} does not match its catalog sha256"
                " (modified or corrupted); run 'physval check'")
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()

    def check(self) -> list[str]:
        """Every disagreement between the catalog and the files (empty when consistent)."""
        problems = []
        for entry in self.entries():
            path = self.path / entry.file
            if not path.is_file():
                problems.append(f"dataset {entry.id}: file {entry.file} is missing")
            elif file_sha256(path) != entry.sha256:
                problems.append(f"dataset {entry.id}: {entry.file} sha256 does not match")
        known = {e.file for e in self.entries()}
        for file in sorted((self.path / "datasets").glob("*.nc")):
            if f"datasets/{file.name}" not in known:
                problems.append(f"{file.name}: file not in the catalog")
        return problems


def _entry(row: sqlite3.Row) -> Entry:
    keys = row.keys()
    return Entry(
        id=row["id"], kind=row["kind"], protocol=row["protocol"],
        campaign_id=row["campaign_id"], solver=row["solver"],
        variant=json.loads(row["variant"]), input_digest=row["input_digest"],
        parents=json.loads(row["parents"]), file=row["file"], sha256=row["sha256"],
        created=row["created"],
        title=row["title"] if "title" in keys else None,
        version=row["version"] if "version" in keys else None,
        synthetic=bool(row["synthetic"]) if "synthetic" in keys and row["synthetic"] is not None
        else None,
    )


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _stale(file: Path, seconds: float = 3600.0) -> bool:
    """A temporary file no live write can own: its writer's process (the pid its name starts
    with) is gone, or it is older than ``seconds`` (pid reuse, or a foreign name)."""
    pid_text = file.name.split("-", 1)[0]
    if pid_text.isdigit() and int(pid_text) != os.getpid():
        try:
            os.kill(int(pid_text), 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            pass  # alive, owned by another user
    try:
        return (datetime.now().timestamp() - file.stat().st_mtime) > seconds
    except FileNotFoundError:
        return False


def _fsync_dir(path: Path) -> None:
    """Flush a directory entry (the rename) to disk where the platform allows it."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
