"""``physval serve``: the live, read-only leaderboard page and its JSON API (Starlette +
uvicorn). See :mod:`physval_data.server.app`."""

from physval_data.server.app import create_app, serve

__all__ = ["create_app", "serve"]
