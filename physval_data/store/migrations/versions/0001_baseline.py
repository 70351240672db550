"""Baseline: the catalog as physval wrote it before Alembic (files named by dataset id).

Revision ID: 0001
Revises:
"""

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Create campaigns, samples and datasets as the pre-Alembic SQLite store had them."""
    op.create_table(
        "campaigns",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("title", sa.Text, nullable=False),
        sa.Column("protocol", sa.Text, nullable=False),
        sa.Column("version", sa.Integer, nullable=False),
        sa.Column("digest", sa.Text, nullable=False),
        sa.Column("synthetic", sa.Integer, nullable=False),
        sa.Column("source", sa.Text),
        sa.Column("created", sa.Text, nullable=False),
        sa.UniqueConstraint("title", "version"),
    )
    op.create_table(
        "samples",
        sa.Column("campaign_id", sa.Integer, sa.ForeignKey("campaigns.id"), primary_key=True),
        sa.Column("sample_id", sa.Text, primary_key=True),
        sa.Column("material", sa.Text),
        sa.Column("cross_section", sa.Text),
    )
    op.create_table(
        "datasets",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("kind", sa.Text, nullable=False),
        sa.Column("protocol", sa.Text, nullable=False),
        sa.Column("campaign_id", sa.Integer, sa.ForeignKey("campaigns.id")),
        sa.Column("solver", sa.Text),
        sa.Column("variant", sa.Text, nullable=False, server_default="{}"),
        sa.Column("input_digest", sa.Text),
        sa.Column("parents", sa.Text, nullable=False, server_default="[]"),
        sa.Column("file", sa.Text, nullable=False, unique=True),
        sa.Column("sha256", sa.Text, nullable=False),
        sa.Column("created", sa.Text, nullable=False),
        sa.CheckConstraint("kind IN ('measured', 'simulated', 'score', 'convergence',"
                           " 'diagnosis')", name="datasets_kind"),
    )
    op.create_index("datasets_lookup", "datasets", ["kind", "protocol", "solver", "input_digest"])


def downgrade() -> None:
    """Drop the three tables."""
    for table in ("datasets", "samples", "campaigns"):
        op.drop_table(table)
