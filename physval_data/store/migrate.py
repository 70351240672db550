"""Versioned catalog migrations (Alembic), run on open (embedded) or by ``physval migrate``.

An embedded SQLite store is migrated in place when it is opened, under its write lock: a store
written before Alembic (no ``alembic_version`` table) is stamped at the baseline ``0001`` and
upgraded. A PostgreSQL catalog is shared by many writers and read by a read-only server: it is
never migrated behind anyone's back. An empty database is created at the newest revision (under
an advisory lock, so concurrent first writers agree); an older one is refused with one line
naming the migration to run.
"""

from __future__ import annotations

from pathlib import Path

import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from sqlalchemy.engine import Connection, Engine

from physval_data.errors import StoreError
from physval_data.store.catalog import HEAD, Location

MIGRATIONS = Path(__file__).with_name("migrations")
#: advisory-lock key of schema changes (PostgreSQL)
SCHEMA_LOCK = 0x70687973_0001

#: The catalog as the pre-Alembic SQLite store created it (kept to recognise and test old stores).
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


def _config(connection: Connection) -> Config:
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    config.attributes["connection"] = connection
    return config


def revision(connection: Connection) -> str | None:
    """The catalog's Alembic revision, or None (empty database, or a pre-Alembic store)."""
    return MigrationContext.configure(connection).get_current_revision()


def _upgrade(connection: Connection) -> None:
    """Stamp a pre-Alembic catalog at the baseline, then upgrade to the newest revision."""
    if revision(connection) is None and sa.inspect(connection).has_table("datasets"):
        command.stamp(_config(connection), "0001")
    command.upgrade(_config(connection), "head")


def prepare(engine: Engine, location: Location, *, readonly: bool = False) -> None:
    """Bring the catalog to :data:`HEAD` where allowed, or say which migration to run.

    Raises
    ------
    StoreError
        A server catalog at an older revision (or a read-only open of an old embedded one),
        or a catalog newer than this physval.
    """
    with engine.connect() as connection:
        current = revision(connection)
        empty = not sa.inspect(connection).has_table("datasets")
    if current == HEAD:
        return
    if location.is_server:
        # Read both again under the schema lock: the two reads above are two statements, and
        # a first writer creating the catalog may commit between them (revision None, then a
        # datasets table: "pre-0001"; seen with eight writers on an empty database).
        with engine.connect() as connection, connection.begin():
            connection.execute(sa.text("SELECT pg_advisory_xact_lock(:key)"),
                               {"key": SCHEMA_LOCK})
            current = revision(connection)
            empty = not sa.inspect(connection).has_table("datasets")
        if current == HEAD:
            return
    if current is not None and current > HEAD:
        raise StoreError(f"store {location.display}: catalog schema revision {current} is newer"
                         f" than this physval's ({HEAD}); upgrade physval")
    if readonly or (location.is_server and not empty):
        where = "URL" if location.is_server else location.display
        raise StoreError(f"store {location.display}: catalog schema revision"
                         f" {current or 'pre-0001'} is older than this physval's ({HEAD}); run"
                         f" 'physval --store {where} migrate' (migration {HEAD})")
    upgrade(engine, location)


def upgrade(engine: Engine, location: Location) -> str | None:
    """Run every pending migration in one transaction; returns the revision found before."""
    with engine.connect().execution_options(write=True) as connection, connection.begin():
        if location.is_server:
            connection.execute(sa.text("SELECT pg_advisory_xact_lock(:key)"),
                               {"key": SCHEMA_LOCK})
        before = revision(connection)
        if before != HEAD:
            _upgrade(connection)
    return before
