"""Shared store: content-addressed files, submitter, one campaign row per (title, content).

Revision ID: 0002
Revises: 0001

- ``datasets.file`` becomes optional and not unique: a new file lies under $PHYSVAL_OBJECTS by
  its sha256 (the same bytes once, whoever submits them); the files of an older store stay
  where they are and keep their relative path here.
- ``submitter`` on campaigns and datasets: the database role (PostgreSQL) or the OS user
  (SQLite) that wrote the row.
- A unique index on ``campaigns (title, digest)``: the database itself refuses a second version
  with the same content.
"""

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None

DATASETS_SQLITE = """
CREATE TABLE datasets_0002 (
    id INTEGER PRIMARY KEY,
    kind TEXT NOT NULL CONSTRAINT datasets_kind CHECK (kind IN ('measured', 'simulated',
        'score', 'convergence', 'diagnosis')),
    protocol TEXT NOT NULL,
    campaign_id INTEGER REFERENCES campaigns(id),
    solver TEXT,
    variant TEXT NOT NULL DEFAULT '{}',
    input_digest TEXT,
    parents TEXT NOT NULL DEFAULT '[]',
    file TEXT,
    sha256 TEXT NOT NULL,
    created TEXT NOT NULL,
    submitter TEXT
)"""


def upgrade() -> None:
    """Add submitter, relax ``datasets.file``, index (title, digest) and sha256."""
    op.add_column("campaigns", sa.Column("submitter", sa.Text))
    op.create_index("campaigns_title_digest", "campaigns", ["title", "digest"], unique=True)
    if op.get_bind().dialect.name == "sqlite":
        # SQLite cannot drop a column constraint: rebuild the table, rows (ids, files, sha256)
        # copied unchanged, inside the migration's transaction.
        op.execute(DATASETS_SQLITE)
        op.execute("INSERT INTO datasets_0002 (id, kind, protocol, campaign_id, solver, variant,"
                   " input_digest, parents, file, sha256, created) SELECT id, kind, protocol,"
                   " campaign_id, solver, variant, input_digest, parents, file, sha256, created"
                   " FROM datasets")
        op.execute("DROP TABLE datasets")
        op.execute("ALTER TABLE datasets_0002 RENAME TO datasets")
        op.create_index("datasets_lookup", "datasets",
                        ["kind", "protocol", "solver", "input_digest"])
    else:
        op.add_column("datasets", sa.Column("submitter", sa.Text))
        op.alter_column("datasets", "file", nullable=True)
        op.drop_constraint("datasets_file_key", "datasets", type_="unique")
    op.create_index("datasets_sha256", "datasets", ["sha256"])


def downgrade() -> None:
    """Not supported: content-addressed rows have no per-dataset file name to go back to."""
    raise NotImplementedError("0002 cannot be downgraded")
