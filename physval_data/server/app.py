"""The leaderboard web application: Starlette routes over a read-only store.

Routes::

    /                        the leaderboard page (sortable, filterable; cells open figures)
    /api/grades              every grade: solver × variant × protocol × campaign (JSON)
    /api/campaigns           every campaign version with its submitter and synthetic flag
    /figure/{score_id}.png   the figure of one grade (data, simulation, validation band)
    /diagnosis/{dataset_id}  the stored diagnosis of a measured dataset (HTML; .json, .png)

The store is opened read-only (no directory created, no migration, read-only transactions;
give a server store a read-only database role as well, see :mod:`physval_data.store.access`).
Every request reads the catalog again, so new submissions appear on reload; stored datasets
never change, so each one is loaded (and its sha256 verified) once and kept.
"""

from __future__ import annotations

import html
import io
import json
import threading
from typing import Any

import numpy as np
import xarray as xr
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Route

from physval_data.errors import PhysvalError
from physval_data.server.page import PAGE
from physval_data.store import Entry, Store

SCORE_KEYS = ("D", "S", "E", "u_D", "u_input", "u_num", "u_val", "z", "sample_id")


class Leaderboard:
    """What the routes read: the store and a cache of the (immutable) datasets loaded."""

    def __init__(self, store: Store):
        self.store = store
        self._datasets: dict[int, xr.Dataset] = {}
        self._figures: dict[int, bytes] = {}
        self._rendering: dict[int, threading.Lock] = {}
        self._lock = threading.Lock()

    def dataset(self, dataset_id: int) -> xr.Dataset:
        """A stored dataset, loaded once."""
        with self._lock:
            found = self._datasets.get(dataset_id)
        if found is None:
            found = self.store.get(dataset_id)
            with self._lock:
                self._datasets[dataset_id] = found
        return found

    def diagnoses(self) -> dict[int, Entry]:
        """The newest stored diagnosis of each measured dataset id."""
        latest: dict[int, Entry] = {}
        for entry in self.store.entries(kind="diagnosis"):
            if entry.parents:
                latest[entry.parents[0]] = entry
        return latest

    def grades(self) -> list[dict[str, Any]]:
        """One row per stored grade, newest campaign versions and all."""
        diagnosed = self.diagnoses()
        rows = []
        for entry in self.store.entries(kind="score"):
            attrs = self.dataset(entry.id).attrs
            measured = entry.parents[0] if entry.parents else None
            rows.append({
                "score_id": entry.id, "solver": entry.solver or "",
                "variant": entry.variant, "protocol": entry.protocol,
                "campaign_id": entry.campaign_id, "title": entry.title,
                "version": entry.version, "synthetic": bool(entry.synthetic),
                "observable": str(attrs.get("observable", "")),
                "grade": str(attrs.get("grade", "")),
                "max_abs_E_over_uval": _number(attrs.get("max_abs_E_over_uval")),
                "n_points": int(attrs.get("n_points", 0)),
                "figure": f"/figure/{entry.id}.png",
                "diagnosis": f"/diagnosis/{measured}" if measured in diagnosed else None,
                "submitter": entry.submitter,
            })
        return rows

    def campaigns(self) -> list[dict[str, Any]]:
        """Every campaign version of the catalog."""
        measured = {e.campaign_id: e for e in self.store.entries(kind="measured")}
        diagnosed = self.diagnoses()
        return [{"campaign_id": row["id"], "title": row["title"], "protocol": row["protocol"],
                 "version": row["version"], "synthetic": bool(row["synthetic"]),
                 "created": row["created"], "submitter": row["submitter"],
                 "measured_dataset": measured[row["id"]].id if row["id"] in measured else None,
                 "diagnosis": (f"/diagnosis/{measured[row['id']].id}"
                               if row["id"] in measured and measured[row["id"]].id in diagnosed
                               else None)}
                for row in self.store.campaign_rows()]

    def figure(self, score_id: int) -> bytes:
        """PNG of one grade: the data with its validation band and the simulation (rendered
        once: concurrent first requests wait for the one rendering)."""
        with self._lock:
            if score_id in self._figures:
                return self._figures[score_id]
            rendering = self._rendering.setdefault(score_id, threading.Lock())
        with rendering:
            with self._lock:
                if score_id in self._figures:
                    return self._figures[score_id]
            entry = self.store.entry(score_id)
            if entry.kind != "score":
                raise PhysvalError(f"dataset {score_id} is not a grade")
            png = score_figure(self.dataset(score_id), entry)
            with self._lock:
                self._figures[score_id] = png
        return png


def score_figure(score: xr.Dataset, entry: Entry) -> bytes:
    """Render a grade's points (object-oriented matplotlib: safe in the server's threads)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    controls = [name for name in score.data_vars if name not in SCORE_KEYS]
    x_name = controls[0] if controls else None
    x = score[x_name].to_numpy() if x_name else np.arange(score.sizes.get("point", 0))
    figure = Figure(figsize=(6.4, 4.0), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    order = np.argsort(x)
    D, S, u = (score[k].to_numpy()[order] for k in ("D", "S", "u_val"))
    axes.fill_between(x[order], D - 2 * u, D + 2 * u, color="#9ecae1", alpha=0.6,
                      label="data ± 2 u_val")
    axes.plot(x[order], D, "o", color="#08519c", ms=4, label="data")
    axes.plot(x[order], S, "-", color="#cb181d", label=entry.solver or "simulation")
    axes.set_xlabel(x_name or "point")
    axes.set_ylabel(str(score.attrs.get("observable", "")))
    synthetic = " [SYNTHETIC]" if entry.synthetic else ""
    axes.set_title(f"{entry.title} v{entry.version}{synthetic}: {entry.solver}"
                   f" → {score.attrs.get('grade', '')}", fontsize=9)
    axes.legend(fontsize=8)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if np.isfinite(number) else None


def _id(request: Request) -> tuple[int, str]:
    """The dataset id of a path (``12``, ``12.png``, ``12.json``) and its suffix."""
    text = request.path_params["ident"]
    stem, dot, suffix = text.partition(".")
    if not stem.isdigit() or suffix not in ("", "png", "json"):
        raise PhysvalError(f"{text!r} is not a dataset id")
    return int(stem), dot + suffix


def create_app(store: Store) -> Starlette:
    """The Starlette application serving ``store`` read-only."""
    board = Leaderboard(store)

    async def page(request: Request) -> Response:
        return HTMLResponse(PAGE)

    def grades(request: Request) -> Response:
        rows = board.grades()
        for key in ("protocol", "solver", "grade"):
            if key in request.query_params:
                rows = [r for r in rows if r[key] == request.query_params[key]]
        return JSONResponse(rows)

    def campaigns(request: Request) -> Response:
        return JSONResponse(board.campaigns())

    def figure(request: Request) -> Response:
        return Response(board.figure(_id(request)[0]), media_type="image/png",
                        headers={"Cache-Control": "max-age=86400, immutable"})

    def diagnosis(request: Request) -> Response:
        measured_id, suffix = _id(request)
        entry = board.diagnoses().get(measured_id)
        if entry is None:
            return JSONResponse({"error": f"no diagnosis of dataset {measured_id}"}, 404)
        from physval_data.diagnosis.stored import read_diagnosis

        result, error, png = read_diagnosis(board.dataset(entry.id))
        if suffix == ".json":
            return JSONResponse({"dataset": entry.id, "result": result, "error": error})
        if suffix == ".png":
            return (Response(png, media_type="image/png") if png is not None else
                    JSONResponse({"error": "this diagnosis has no figure"}, 404))
        measured = store.entry(measured_id)
        body = (f"<h1>Diagnosis of {html.escape(str(measured.title))} v{measured.version}"
                f"{' <span class=syn>SYNTHETIC</span>' if measured.synthetic else ''}</h1>")
        if result is None:
            body += f"<p id=effect>{html.escape(error)}</p>"
        else:
            body += f"<p id=effect>effect: <b>{html.escape(str(result.get('effect')))}</b></p>"
            if png is not None:
                body += f"<img id=diagnosis-figure src='/diagnosis/{measured_id}.png'>"
            body += f"<pre>{html.escape(json.dumps(result, indent=2, default=str))}</pre>"
        return HTMLResponse("<!doctype html><meta charset=utf-8><title>diagnosis</title>"
                            "<style>.syn{color:#cf222e}img{max-width:100%}</style>" + body)

    async def refused(request: Request, exc: Exception) -> Response:
        return JSONResponse({"error": str(exc).splitlines()[0]}, 404)

    return Starlette(routes=[
        Route("/", page), Route("/api/grades", grades), Route("/api/campaigns", campaigns),
        Route("/figure/{ident}.png", figure), Route("/diagnosis/{ident}", diagnosis),
    ], exception_handlers={PhysvalError: refused})


def serve(store: str | None, *, host: str = "127.0.0.1", port: int = 8000) -> None:
    """Run the leaderboard with uvicorn until interrupted."""
    import uvicorn

    app = create_app(Store(store, readonly=True))
    print(f"physval leaderboard on http://{host}:{port}/ (read-only)", flush=True)
    # keep-alive longer than a loaded client's pause between requests on one connection (the
    # default 5 s closes idle connections a client may be about to reuse)
    uvicorn.run(app, host=host, port=port, log_level="warning", timeout_keep_alive=30)
