"""The catalog: one schema for SQLite and PostgreSQL, through SQLAlchemy Core.

The tables here are the schema at the newest migration (``HEAD``); the migrations in
``physval_data/store/migrations/versions`` build it step by step, and an existing store is
migrated in place (SQLite) or told which migration to run (PostgreSQL). Every statement is built
with SQLAlchemy expressions and bound parameters: campaign titles, sample ids and file names are
values, never SQL text.
"""

from __future__ import annotations

import getpass
import os
from dataclasses import dataclass
from pathlib import Path

import sqlalchemy as sa
from sqlalchemy import event
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.pool import NullPool

from physval_data.errors import StoreError

KINDS = ("measured", "simulated", "score", "convergence", "diagnosis")
HEAD = "0002"
metadata = sa.MetaData()

campaigns = sa.Table(
    "campaigns", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("title", sa.Text, nullable=False),
    sa.Column("protocol", sa.Text, nullable=False),
    sa.Column("version", sa.Integer, nullable=False),
    sa.Column("digest", sa.Text, nullable=False),
    sa.Column("synthetic", sa.Integer, nullable=False),
    sa.Column("source", sa.Text),
    sa.Column("created", sa.Text, nullable=False),
    sa.Column("submitter", sa.Text),
    sa.UniqueConstraint("title", "version"),
)
sa.Index("campaigns_title_digest", campaigns.c.title, campaigns.c.digest, unique=True)

samples = sa.Table(
    "samples", metadata,
    sa.Column("campaign_id", sa.Integer, sa.ForeignKey("campaigns.id"), primary_key=True),
    sa.Column("sample_id", sa.Text, primary_key=True),
    sa.Column("material", sa.Text),
    sa.Column("cross_section", sa.Text),
)

datasets = sa.Table(
    "datasets", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("kind", sa.Text, nullable=False),
    sa.Column("protocol", sa.Text, nullable=False),
    sa.Column("campaign_id", sa.Integer, sa.ForeignKey("campaigns.id")),
    sa.Column("solver", sa.Text),
    sa.Column("variant", sa.Text, nullable=False, server_default="{}"),
    sa.Column("input_digest", sa.Text),
    sa.Column("parents", sa.Text, nullable=False, server_default="[]"),
    # where a file of a store written before content addressing lies (relative to the store);
    # NULL for a content-addressed file (found by its sha256 under $PHYSVAL_OBJECTS)
    sa.Column("file", sa.Text),
    sa.Column("sha256", sa.Text, nullable=False),
    sa.Column("created", sa.Text, nullable=False),
    sa.Column("submitter", sa.Text),
    sa.CheckConstraint("kind IN ('measured', 'simulated', 'score', 'convergence', 'diagnosis')",
                       name="datasets_kind"),
)
sa.Index("datasets_lookup", datasets.c.kind, datasets.c.protocol, datasets.c.solver,
         datasets.c.input_digest)
sa.Index("datasets_sha256", datasets.c.sha256)


@dataclass(frozen=True)
class Location:
    """Where a store's catalog and objects are.

    Attributes
    ----------
    url : str
        SQLAlchemy URL of the catalog (``sqlite:///…/catalog.sqlite`` or ``postgresql+psycopg://…``).
    directory : pathlib.Path or None
        The embedded store's directory (None for a server catalog).
    objects : pathlib.Path
        Directory of the content-addressed dataset files.
    display : str
        How messages name the store (a path, or ``host:port/db``; never a password).
    """

    url: str
    directory: Path | None
    objects: Path
    display: str

    @property
    def is_server(self) -> bool:
        """True for a PostgreSQL catalog."""
        return self.directory is None


def is_url(text: str) -> bool:
    """True when ``text`` names a database server rather than a directory."""
    return text.startswith(("postgresql://", "postgresql+psycopg://", "postgres://"))


def locate(store: str | Path, objects: str | Path | None = None) -> Location:
    """Resolve a store argument (directory or URL) and ``$PHYSVAL_OBJECTS``.

    Parameters
    ----------
    store : str or pathlib.Path
        A directory (embedded SQLite store) or a ``postgresql://USER@HOST:PORT/DB`` URL.
    objects : str or pathlib.Path, optional
        Directory of dataset files; default ``$PHYSVAL_OBJECTS``, else ``objects/`` beside the
        catalog (an embedded store's directory). A server store needs one.
    """
    objects = objects if objects is not None else os.environ.get("PHYSVAL_OBJECTS") or None
    if isinstance(store, str) and is_url(store):
        try:
            url = make_url(store).set(drivername="postgresql+psycopg")
        except (sa.exc.ArgumentError, ValueError) as exc:
            raise StoreError(f"store URL {store!r} is misconfigured ({exc})") from None
        display = f"{url.host or 'localhost'}:{url.port or 5432}/{url.database or ''}"
        if objects is None:
            raise StoreError(f"store {display}: set PHYSVAL_OBJECTS to the directory of the"
                             " shared dataset files (a server catalog has none beside it)")
        return Location(url.render_as_string(hide_password=False), None, Path(objects), display)
    directory = Path(store)
    return Location(f"sqlite:///{directory / 'catalog.sqlite'}", directory,
                    Path(objects) if objects is not None else directory / "objects",
                    str(directory))


def create_engine(location: Location, timeout: float, readonly: bool = False) -> Engine:
    """An engine for the catalog; SQLite write transactions take the lock up front.

    A connection with execution option ``write=True`` begins with ``BEGIN IMMEDIATE`` on SQLite
    (one writer at a time, as before); on PostgreSQL every transaction is a real one and
    writers serialise on advisory locks (see :mod:`physval_data.store.core`). ``readonly``
    opens an SQLite file read-only and makes every PostgreSQL session read-only (the
    server's).
    """
    if not location.is_server:
        url = location.url
        if readonly:  # the file opened read-only by SQLite itself
            url = f"sqlite:///file:{location.directory / 'catalog.sqlite'}?mode=ro&uri=true"
        engine = sa.create_engine(url, poolclass=NullPool, connect_args={"timeout": timeout})

        @event.listens_for(engine, "connect")
        def _autocommit_driver(dbapi_connection, _record):  # pragma: no cover - driver hook
            dbapi_connection.isolation_level = None  # SQLAlchemy emits BEGIN itself

        @event.listens_for(engine, "begin")
        def _begin(connection):
            mode = " IMMEDIATE" if connection.get_execution_options().get("write") else ""
            connection.exec_driver_sql(f"BEGIN{mode}")

        return engine
    connect_args: dict = {"connect_timeout": max(1, int(min(timeout, 10)))}
    if readonly:  # besides the role's own rights: every transaction of this engine read-only
        connect_args["options"] = "-c default_transaction_read_only=on"
    return sa.create_engine(location.url, poolclass=NullPool, connect_args=connect_args)


def connection_problem(location: Location, exc: BaseException) -> StoreError:
    """One line naming the host and the reason a catalog could not be opened."""
    reason = str(getattr(exc, "orig", None) or exc).strip().splitlines()
    text = reason[0] if reason else type(exc).__name__
    for prefix in ("connection failed: ", "(psycopg.OperationalError) "):
        text = text.removeprefix(prefix)
    text = " ".join(text.split())
    return StoreError(f"store {location.display}: cannot open the catalog ({text})")


def os_user() -> str:
    """The submitting user of an embedded store: the operating-system login."""
    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return f"uid {os.getuid()}"
