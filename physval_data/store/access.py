"""Database roles of a shared store: writers (labs, simulator authors) and the read-only server.

A writer role may read and insert (``SELECT``, ``INSERT`` on the catalog tables, ``USAGE`` on
their id sequences) — never update or delete: a stored version is never changed, only followed
by a new one. The server's role may only ``SELECT``, and its sessions default to read-only
transactions as well, so a write statement through it is refused by the database itself. The
role must exist (``CREATE ROLE name LOGIN``, an administrator's job); names are quoted as
identifiers by the database dialect, never pasted into SQL.
"""

from __future__ import annotations

import sqlalchemy as sa
from sqlalchemy.engine import Engine

TABLES = ("campaigns", "samples", "datasets", "alembic_version")
SEQUENCES = ("campaigns_id_seq", "datasets_id_seq")


def grant(engine: Engine, role: str, *, write: bool) -> None:
    """Give ``role`` the rights of a writer (``write=True``) or of the read-only server.

    Parameters
    ----------
    engine : sqlalchemy.engine.Engine
        A PostgreSQL catalog at the newest schema, connected as its owner.
    role : str
        An existing database role.
    write : bool
        True: ``SELECT, INSERT``; False: ``SELECT`` and read-only sessions.
    """
    quote = engine.dialect.identifier_preparer.quote
    who = quote(role)
    rights = "SELECT, INSERT" if write else "SELECT"
    with engine.begin() as con:
        database = con.execute(sa.text("SELECT current_database()")).scalar_one()
        con.execute(sa.text(f"GRANT CONNECT ON DATABASE {quote(database)} TO {who}"))
        con.execute(sa.text(f"GRANT USAGE ON SCHEMA public TO {who}"))
        for table in TABLES:
            con.execute(sa.text(f"GRANT {rights} ON {quote(table)} TO {who}"))
        if write:
            for sequence in SEQUENCES:
                con.execute(sa.text(f"GRANT USAGE, SELECT ON SEQUENCE {quote(sequence)}"
                                    f" TO {who}"))
        else:
            con.execute(sa.text(f"ALTER ROLE {who} IN DATABASE {quote(database)}"
                                " SET default_transaction_read_only = on"))
