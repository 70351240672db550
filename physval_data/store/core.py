"""The store: a catalog (SQLite or PostgreSQL) and content-addressed netCDF files.

``Store("./physval-store")`` is the embedded default: ``catalog.sqlite`` and ``objects/`` in one
directory, zero set-up. ``Store("postgresql://USER@HOST:PORT/DB")`` is a shared catalog on a
PostgreSQL server, its files under ``$PHYSVAL_OBJECTS`` (a directory every writer and the server
reach). Layout::

    catalog.sqlite            campaigns, samples, datasets (embedded store only)
    objects/<ab>/<sha256>.nc  a dataset file, named by the sha256 of its bytes ($PHYSVAL_OBJECTS)
    datasets/<kind>-<id>.nc   files of a store written before content addressing (kept, read)
    tmp/                      files being written (never read), named after host and pid

A write first puts the complete netCDF file in ``tmp/`` and hashes it; then, inside one catalog
transaction, it checks for an identical entry, moves the file to its object path (or drops it
when those bytes are already stored: the same bytes are never stored twice, whoever submits
them), inserts the rows and commits. A process killed at any moment leaves either the old
catalog or the new one: an object whose row never committed is an orphan, removed the next time
the store is opened while no write is in flight, as is a temporary file whose writer is gone.

Writers exclude each other where they must. SQLite: ``BEGIN IMMEDIATE`` (one writer at a time).
PostgreSQL: a transaction-scoped advisory lock per campaign title (or per result's inputs), so
two writers of the same title serialise and the second sees the first's version; a shared lock
that the orphan sweep takes exclusively. The database's unique indexes back this up: no two
campaign rows with the same (title, version) or the same (title, content). File names come from
sha256 digests only, and every statement binds its values: titles, sample ids and file names are
data, never paths or SQL.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import sqlalchemy as sa
import xarray as xr
from sqlalchemy.engine import Connection

from physval_data.errors import StoreError
from physval_data.store.catalog import (
    KINDS,
    campaigns,
    connection_problem,
    create_engine,
    datasets,
    is_url,
    locate,
    os_user,
    samples,
)
from physval_data.store.migrate import prepare

DEFAULT_STORE = "physval-store"
#: advisory-lock key writers hold shared and the orphan sweep exclusively (PostgreSQL)
SWEEP_LOCK = 0x70687973_0002


@dataclass(frozen=True)
class Entry:
    """One dataset of the catalog (``file``: where its bytes are, relative to the store
    directory when inside it, else absolute)."""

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
    submitter: str | None = None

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


def default_store_path() -> str | Path:
    """``$PHYSVAL_STORE`` (a directory or a ``postgresql://`` URL) or ``./physval-store``."""
    value = os.environ.get("PHYSVAL_STORE", DEFAULT_STORE)
    return value if is_url(value) else Path(value)


class Store:
    """A catalogued set of netCDF datasets, embedded (SQLite) or shared (PostgreSQL).

    Parameters
    ----------
    path : str or pathlib.Path, optional
        The store directory (created when missing) or a ``postgresql://`` URL. Default
        :func:`default_store_path`.
    timeout : float
        Seconds to wait for another process's write lock (or a server) before failing cleanly.
    objects : str or pathlib.Path, optional
        Directory of the dataset files; default ``$PHYSVAL_OBJECTS``, else ``objects/`` in the
        store directory (required for a server store).
    readonly : bool
        Open without writing anything: no directory created, no migration, no sweep (the web
        server's mode; give it a read-only database role as well).
    """

    def __init__(self, path: str | Path | None = None, *, timeout: float = 60.0,
                 objects: str | Path | None = None, readonly: bool = False):
        target = path if path is not None else default_store_path()
        self.location = locate(target if isinstance(target, str) and is_url(target)
                               else Path(target), objects)
        self.readonly = readonly
        self.timeout = timeout
        self.objects = self.location.objects
        directory = self.location.directory
        self.path = directory if directory is not None else self.objects
        self.tmp = directory / "tmp" if directory is not None else self.objects / "tmp"
        if directory is not None and not readonly:
            directory.mkdir(parents=True, exist_ok=True)
        elif directory is not None and not (directory / "catalog.sqlite").is_file():
            raise StoreError(f"store {directory}: no catalog.sqlite there")
        self.engine = create_engine(self.location, timeout, readonly)
        try:
            prepare(self.engine, self.location, readonly=readonly)
            if self.location.is_server:
                with self.engine.connect() as con:
                    self._submitter = con.execute(sa.text("SELECT current_user")).scalar_one()
            else:
                self._submitter = os_user()
        except sa.exc.OperationalError as exc:
            if self.location.is_server:
                raise connection_problem(self.location, exc) from None
            raise StoreError(f"store {self.location.display} is busy or unreadable"
                             f" ({exc.orig}); try again") from None
        if not readonly:
            self.objects.mkdir(parents=True, exist_ok=True)
            self._claim_objects()
            self.tmp.mkdir(exist_ok=True)
            self._recover()

    def _claim_objects(self) -> None:
        """Refuse an object directory of another catalog: its sweep would delete their files.

        (An embedded store's own ``objects/`` moves with it and is not marked.)
        """
        if not self.is_server and self.objects == self.location.directory / "objects":
            return
        if self.is_server:
            with self._connect() as con:
                name = con.execute(sa.text("SELECT current_database()")).scalar_one()
            identity = f"postgresql database {name}"
        else:
            identity = f"sqlite catalog {self.location.directory.resolve()}"
        marker = self.objects / "CATALOG"
        try:
            with open(marker, "x") as handle:
                handle.write(identity + "\n")
        except FileExistsError:
            owner = marker.read_text().strip()
        else:
            return
        if owner != identity:
            raise StoreError(f"object directory {self.objects} belongs to {owner}, not to"
                             f" {identity}: give this store its own PHYSVAL_OBJECTS")

    def __repr__(self) -> str:
        return f"Store({self.location.display!r})"

    @property
    def is_server(self) -> bool:
        """True for a PostgreSQL catalog."""
        return self.location.is_server

    # -- connections and locking -------------------------------------------------------------
    def _connect(self) -> Connection:
        try:
            return self.engine.connect()
        except sa.exc.OperationalError as exc:
            raise connection_problem(self.location, exc) from None

    @contextmanager
    def _write(self, *keys: str) -> Iterator[Connection]:
        """One writing catalog transaction: committed on success, rolled back on error.

        ``keys`` name what the transaction decides on (a campaign title, a result's inputs):
        on PostgreSQL two writers with a common key run one after the other.
        """
        if self.readonly:
            raise StoreError(f"store {self.location.display} was opened read-only")
        con = self._connect().execution_options(write=True)
        try:
            try:
                transaction = con.begin()
            except sa.exc.OperationalError as exc:
                raise StoreError(f"store {self.location.display} is busy ({exc.orig});"
                                 " try again") from None
            try:
                if self.is_server:
                    con.execute(sa.text("SELECT pg_advisory_xact_lock_shared(:key)"),
                                {"key": SWEEP_LOCK})
                    for key in sorted(set(keys)):
                        con.execute(sa.text("SELECT pg_advisory_xact_lock("
                                            "hashtextextended(:key, 0))"), {"key": key})
                yield con
                transaction.commit()
            except BaseException:
                transaction.rollback()
                raise
        finally:
            con.close()

    def _submitted_by(self) -> Any:
        """The submitter column's value: the database's own ``current_user`` on a server."""
        return sa.literal_column("current_user") if self.is_server else self._submitter

    def _recover(self) -> None:
        """Remove what a killed write left: unreferenced objects and stale temporaries.

        On a server this runs only while no write is in flight (the sweep lock is free).
        """
        con = self._connect().execution_options(write=True)
        try:
            with con.begin():
                if self.is_server and not con.execute(
                        sa.text("SELECT pg_try_advisory_xact_lock(:key)"),
                        {"key": SWEEP_LOCK}).scalar_one():
                    return
                for path in self._orphans(con):
                    path.unlink(missing_ok=True)
                for file in self.tmp.glob("*"):
                    if _stale(file):
                        file.unlink(missing_ok=True)
        except sa.exc.OperationalError as exc:
            raise StoreError(f"store {self.location.display} is busy ({exc.orig});"
                             " try again") from None
        finally:
            con.close()

    def _orphans(self, con: Connection) -> list[Path]:
        """Files under objects/ (and a legacy datasets/) that no catalog row refers to."""
        shas = set(con.execute(sa.select(datasets.c.sha256).distinct()).scalars())
        legacy = set(con.execute(sa.select(datasets.c.file).where(
            datasets.c.file.is_not(None))).scalars())
        found = [p for p in self.objects.glob("??/*.nc") if p.stem not in shas]
        if self.location.directory is not None:
            found += [p for p in (self.location.directory / "datasets").glob("*.nc")
                      if f"datasets/{p.name}" not in legacy]
        return sorted(found)

    # -- files -------------------------------------------------------------------------------
    def object_path(self, sha256: str) -> Path:
        """Where the bytes with this sha256 are stored."""
        if len(sha256) != 64 or any(c not in "0123456789abcdef" for c in sha256):
            raise StoreError(f"{sha256!r} is not a sha256 digest")
        return self.objects / sha256[:2] / f"{sha256}.nc"

    def file_path(self, entry: Entry) -> Path:
        """The file holding an entry's bytes."""
        return self.path / entry.file

    def _file_of(self, legacy: str | None, sha256: str) -> str:
        if legacy is not None and self.location.directory is not None:
            return legacy
        path = self.object_path(sha256)
        try:
            return str(path.relative_to(self.path))
        except ValueError:
            return str(path.resolve())

    def _write_temporary(self, dataset: xr.Dataset) -> tuple[Path, str]:
        """Write the complete file in tmp/, flush it to disk and hash it."""
        self.tmp.mkdir(parents=True, exist_ok=True)
        handle, name = tempfile.mkstemp(prefix=f"{socket.gethostname()}-{os.getpid()}-",
                                        suffix=".nc", dir=self.tmp)
        os.close(handle)
        tmp = Path(name)
        try:
            dataset.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
            with open(tmp, "rb+") as file:
                os.fsync(file.fileno())
            return tmp, file_sha256(tmp)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise

    def place(self, tmp: Path, sha256: str) -> None:
        """Move a hashed temporary file to its object path (inside a write transaction);
        bytes already stored intact are not stored again."""
        target = self.object_path(sha256)
        if target.is_file() and file_sha256(target) == sha256:
            tmp.unlink(missing_ok=True)
            return
        target.parent.mkdir(exist_ok=True)
        os.replace(tmp, target)
        _fsync_dir(target.parent)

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
        tmp, sha = self._write_temporary(dataset)
        try:
            return self._put_campaign(tmp, sha, str(attrs["title"]), str(attrs["protocol"]),
                                      str(attrs["campaign_digest"]),
                                      bool(int(attrs.get("synthetic", 0))), samples, source)
        finally:
            tmp.unlink(missing_ok=True)

    def _put_campaign(self, tmp: Path, sha: str, title: str, protocol: str, digest: str,
                      synthetic: bool, sample_rows: list[tuple[str, str, str]],
                      source: str | None, created: str | None = None) -> PutResult:
        c, d = campaigns.c, datasets.c
        with self._write(f"campaign:{title}") as con:
            same = con.execute(
                sa.select(c.id, c.version, d.id.label("dataset_id"))
                .join(datasets, sa.and_(d.campaign_id == c.id, d.kind == "measured"))
                .where(c.title == title, c.digest == digest)).first()
            if same is not None:
                return PutResult(same.dataset_id, same.id, False, same.version,
                                 f"unchanged: '{title}' v{same.version} is already"
                                 f" stored as dataset {same.dataset_id}")
            version = 1 + con.execute(sa.select(sa.func.coalesce(sa.func.max(c.version), 0))
                                      .where(c.title == title)).scalar_one()
            campaign_id = con.execute(campaigns.insert().values(
                title=title, protocol=protocol, version=version, digest=digest,
                synthetic=int(synthetic), source=source, created=created or _now(),
                submitter=self._submitted_by())).inserted_primary_key[0]
            if sample_rows:
                con.execute(samples.insert(), [
                    {"campaign_id": campaign_id, "sample_id": s, "material": m,
                     "cross_section": x} for s, m, x in sample_rows])
            dataset_id = self._insert_dataset(con, tmp, sha, "measured", protocol, campaign_id,
                                              None, {}, digest, [], created)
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
        tmp, sha = self._write_temporary(dataset)
        try:
            return self._put_result(tmp, sha, kind, str(dataset.attrs["protocol"]), campaign_id,
                                    solver, variant, input_digest, parents or [])
        finally:
            tmp.unlink(missing_ok=True)

    def _put_result(self, tmp: Path, sha: str, kind: str, protocol: str,
                    campaign_id: int | None, solver: str | None, variant: dict[str, Any],
                    input_digest: str | None, parents: list[int],
                    created: str | None = None) -> PutResult:
        variant_json = _json(variant)
        parents_json = json.dumps(sorted(parents))
        key = f"result:{kind}:{protocol}:{solver}:{variant_json}:{input_digest}:{parents_json}"
        with self._write(key) as con:
            if input_digest is not None:
                found = self._lookup(con, kind, protocol, solver, variant_json, input_digest,
                                     parents_json)
                if found is not None:
                    return PutResult(found, campaign_id, False,
                                     message=f"unchanged: dataset {found}")
            dataset_id = self._insert_dataset(con, tmp, sha, kind, protocol, campaign_id,
                                              solver, variant, input_digest, parents, created)
        return PutResult(dataset_id, campaign_id, True, message=f"stored as dataset {dataset_id}")

    @staticmethod
    def _lookup(con: Connection, kind: str, protocol: str, solver: str | None,
                variant_json: str, input_digest: str, parents_json: str) -> int | None:
        d = datasets.c
        return con.execute(sa.select(d.id).where(
            d.kind == kind, d.protocol == protocol, d.solver.is_not_distinct_from(solver),
            d.variant == variant_json, d.input_digest == input_digest,
            d.parents == parents_json).order_by(d.id).limit(1)).scalar()

    def _insert_dataset(self, con: Connection, tmp: Path, sha: str, kind: str, protocol: str,
                        campaign_id: int | None, solver: str | None, variant: dict[str, Any],
                        input_digest: str | None, parents: list[int],
                        created: str | None = None) -> int:
        """Put the file in place, then insert its row (both inside the transaction)."""
        self.place(tmp, sha)
        return con.execute(datasets.insert().values(
            kind=kind, protocol=protocol, campaign_id=campaign_id, solver=solver,
            variant=_json(variant), input_digest=input_digest,
            parents=json.dumps(sorted(parents)), file=None, sha256=sha,
            created=created or _now(), submitter=self._submitted_by())).inserted_primary_key[0]

    def replace_corrupted(self, dataset_id: int, dataset: xr.Dataset) -> str:
        """Replace the bytes of a dataset that no longer match its catalog sha256 by a
        recomputed dataset (same id, kind and inputs; the row takes the new sha256).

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

        Raises
        ------
        StoreError
            If the dataset's file is intact (nothing to replace).
        """
        entry = self.entry(dataset_id)
        old = self.file_path(entry)
        if old.is_file() and file_sha256(old) == entry.sha256:
            raise StoreError(f"dataset {dataset_id} is not corrupted: nothing replaced")
        tmp, sha = self._write_temporary(dataset)
        try:
            with self._write(f"dataset:{dataset_id}") as con:
                self.place(tmp, sha)
                con.execute(datasets.update().where(datasets.c.id == int(dataset_id))
                            .values(sha256=sha, file=None))
                sharing = con.execute(sa.select(sa.func.count()).select_from(datasets).where(
                    datasets.c.sha256 == entry.sha256)).scalar_one()
                if old.is_file() and old != self.object_path(sha) and (
                        sharing == 0 or old.parent.name == "datasets"):
                    old.unlink()  # the corrupted bytes, referenced by no other row
        finally:
            tmp.unlink(missing_ok=True)
        return sha

    # -- reading -----------------------------------------------------------------------------
    def _select(self) -> sa.Select:
        c = campaigns.c
        return (sa.select(datasets, c.title, c.version, c.synthetic)
                .select_from(datasets.outerjoin(campaigns, c.id == datasets.c.campaign_id)))

    def entries(self, *, protocol: str | None = None, kind: str | None = None,
                solver: str | None = None, campaign_id: int | None = None) -> list[Entry]:
        """Catalog entries, filtered, oldest first."""
        query = self._select()
        d = datasets.c
        for column, value in ((d.protocol, protocol), (d.kind, kind), (d.solver, solver),
                              (d.campaign_id, campaign_id)):
            if value is not None:
                query = query.where(column == value)
        with self._connect() as con:
            rows = con.execute(query.order_by(d.id)).mappings().all()
        return [self._entry(row) for row in rows]

    def entry(self, dataset_id: int) -> Entry:
        """One catalog entry; StoreError when unknown."""
        with self._connect() as con:
            row = con.execute(self._select().where(datasets.c.id == int(dataset_id))
                              ).mappings().first()
        if row is None:
            raise StoreError(f"no dataset {dataset_id} in store {self.location.display}")
        return self._entry(row)

    def campaign_rows(self) -> list[dict[str, Any]]:
        """Every campaign row (with its submitter), oldest first."""
        with self._connect() as con:
            rows = con.execute(sa.select(campaigns).order_by(campaigns.c.id)).mappings().all()
        return [dict(row) for row in rows]

    def sample_rows(self, campaign_id: int) -> list[tuple[str, str, str]]:
        """``(sample_id, material, cross_section)`` of a stored campaign."""
        s = samples.c
        with self._connect() as con:
            rows = con.execute(sa.select(s.sample_id, s.material, s.cross_section)
                               .where(s.campaign_id == campaign_id).order_by(s.sample_id)).all()
        return [tuple(row) for row in rows]

    def find(self, kind: str, protocol: str, solver: str | None, variant: dict[str, Any],
             input_digest: str, parents: list[int] | None = None) -> Entry | None:
        """The stored dataset with exactly these inputs, if any (for reuse)."""
        with self._connect() as con:
            found = self._lookup(con, kind, protocol, solver, _json(variant), input_digest,
                                 json.dumps(sorted(parents or [])))
        return self.entry(found) if found is not None else None

    def get(self, dataset_id: int) -> xr.Dataset:
        """Load a dataset into memory after checking its sha256 against the catalog."""
        entry = self.entry(dataset_id)
        path = self.file_path(entry)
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
            path = self.file_path(entry)
            if not path.is_file():
                problems.append(f"dataset {entry.id}: file {entry.file} is missing")
            elif file_sha256(path) != entry.sha256:
                problems.append(f"dataset {entry.id}: {entry.file} sha256 does not match")
        with self._connect() as con:
            orphans = self._orphans(con)
        problems += [f"{path.name}: file not in the catalog" for path in orphans]
        return problems

    def _entry(self, row: Any) -> Entry:
        return Entry(
            id=row["id"], kind=row["kind"], protocol=row["protocol"],
            campaign_id=row["campaign_id"], solver=row["solver"],
            variant=json.loads(row["variant"]), input_digest=row["input_digest"],
            parents=json.loads(row["parents"]), file=self._file_of(row["file"], row["sha256"]),
            sha256=row["sha256"], created=row["created"], title=row["title"],
            version=row["version"],
            synthetic=bool(row["synthetic"]) if row["synthetic"] is not None else None,
            submitter=row["submitter"])


def _json(value: dict[str, Any]) -> str:
    return json.dumps(value, sort_keys=True, default=str)


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _stale(file: Path, seconds: float = 3600.0) -> bool:
    """A temporary file no live write can own: written on this host by a process that is gone,
    or older than ``seconds`` (another host, pid reuse, or a foreign name)."""
    host, _, rest = file.name.rpartition("-")[0].rpartition("-")
    pid_text = rest
    if host == socket.gethostname() and pid_text.isdigit() and int(pid_text) != os.getpid():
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
