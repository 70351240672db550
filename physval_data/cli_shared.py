"""The shared-store commands of ``physval``: ``migrate``, ``push`` and ``serve``."""

from __future__ import annotations

import argparse
from pathlib import Path


def cmd_migrate(args: argparse.Namespace) -> int:
    """Bring a store's catalog to this physval's schema (Alembic ``upgrade head``)."""
    import sqlalchemy as sa

    from physval_data.store import default_store_path
    from physval_data.store.catalog import HEAD, connection_problem, create_engine, locate
    from physval_data.store.migrate import upgrade

    location = locate(args.store or default_store_path())
    try:
        before = upgrade(create_engine(location, 60.0), location)
    except sa.exc.OperationalError as exc:
        raise connection_problem(location, exc) from None
    print(f"store {location.display}: schema {before or 'empty'} -> {HEAD}" if before != HEAD
          else f"store {location.display}: schema already at {HEAD}")
    return 0


def cmd_push(args: argparse.Namespace) -> int:
    """Copy a store into another, idempotently; a source failing check sends nothing."""
    from physval_data.store import Store
    from physval_data.store.push import push, refuse_unchecked

    # an embedded source keeps its own objects/ ($PHYSVAL_OBJECTS is the destination's then)
    own = Path(args.source) / "objects"
    source = Store(args.source, objects=own if "://" not in args.source and own.is_dir()
                   else None)
    refuse_unchecked(source)
    destination = Store(args.to)
    result = push(source, destination)
    print(f"pushed {len(result.ids)} dataset(s) from {source.location.display} to"
          f" {destination.location.display}: {result.created} new,"
          f" {result.unchanged} already there")
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    """Serve the read-only leaderboard page and its JSON API."""
    from physval_data.server import serve

    serve(args.store, host=args.host, port=args.port)
    return 0


def add_shared_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``migrate``, ``push`` and ``serve`` on the ``physval`` parser."""
    p = sub.add_parser("migrate", help="upgrade a store's catalog schema (Alembic)")
    p.set_defaults(func=cmd_migrate)

    p = sub.add_parser("push", help="copy a local store into a shared one (idempotent)")
    p.add_argument("source", help="the store to copy (directory or URL)")
    p.add_argument("--to", required=True, help="the destination store (directory or URL)")
    p.set_defaults(func=cmd_push)

    p = sub.add_parser("serve", help="live read-only leaderboard page and JSON API")
    p.add_argument("--store", default=argparse.SUPPRESS,
                   help="the store to show (a read-only database role for a server store)")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--host", default="127.0.0.1")
    p.set_defaults(func=cmd_serve)
