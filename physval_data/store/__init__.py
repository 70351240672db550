"""The store: a catalog selected by URL and content-addressed dataset files.

``PHYSVAL_STORE=./physval-store`` (the default) is an embedded SQLite store in one directory;
``PHYSVAL_STORE=postgresql://USER@HOST:PORT/DB`` a shared PostgreSQL catalog whose files lie
under ``$PHYSVAL_OBJECTS``. See :mod:`physval_data.store.core`.
"""

from physval_data.store.catalog import KINDS
from physval_data.store.core import (
    DEFAULT_STORE,
    Entry,
    PutResult,
    Store,
    default_store_path,
    file_sha256,
)
from physval_data.store.migrate import SCHEMA

__all__ = ["DEFAULT_STORE", "KINDS", "SCHEMA", "Entry", "PutResult", "Store",
           "default_store_path", "file_sha256"]
