"""Alembic migrations of the catalog (run by :mod:`physval_data.store.migrate`)."""
