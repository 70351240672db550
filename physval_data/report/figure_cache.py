"""Reuse a campaign's figures when nothing they are drawn from has changed.

A campaign's figures depend on its measured, simulated and score datasets, its label and
title, and the code that draws them (the protocol's folder, the report package and the shared
reference physics). Their digest (catalog sha256 of every dataset, sha256 of every source file
involved) is kept beside the figures, in ``<figures>/.cache/<key>.json`` with the captions and
files written; a build whose digest matches and whose files are all present reuses them
instead of drawing again. Figures are deterministic (no timestamps), so a reused figure has
the bytes a redraw would give.
"""

from __future__ import annotations

import hashlib
import inspect
import json
from collections.abc import Callable, Iterable
from functools import cache
from pathlib import Path

import physval_data
from physval_data.store import Entry

__all__ = ["cached", "cached_figures", "figure_digest", "remember"]

CACHE_FOLDER = ".cache"
"""Folder of the digests, inside the figures folder."""


@cache
def _source_digest(folders: tuple[str, ...]) -> str:
    """sha256 over every ``*.py`` file of the given folders (sorted by path)."""
    digest = hashlib.sha256(physval_data.__version__.encode())
    for folder in folders:
        for path in sorted(Path(folder).glob("*.py")):
            digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()


def code_digest(protocol: object) -> str:
    """Digest of the code that draws a protocol's figures: its folder, the report package and
    the shared reference physics (the curves some figures draw)."""
    package = Path(__file__).parents[1]
    folders = (str(Path(inspect.getfile(type(protocol))).parent), str(Path(__file__).parent),
               str(package / "reference"))
    return _source_digest(folders)


def figure_digest(protocol: object, entries: Iterable[Entry], labels: Iterable[str]) -> str:
    """Digest of one campaign's figures: the drawing code, every dataset they are drawn from
    (id and catalog sha256), and the labels printed in them."""
    digest = hashlib.sha256(code_digest(protocol).encode())
    for entry in entries:
        digest.update(f"{entry.id}:{entry.sha256}|".encode())
    for label in labels:
        digest.update(f"{label}|".encode())
    return digest.hexdigest()


def cached(folder: Path, key: str, digest: str) -> list[tuple[str, Path]] | None:
    """The (caption, png) pairs remembered under ``key`` when their digest is ``digest`` and
    every file is present; None otherwise (draw them, then :func:`remember`)."""
    record = folder / CACHE_FOLDER / f"{key}.json"
    if not record.is_file():
        return None
    try:
        saved = json.loads(record.read_text())
    except (OSError, ValueError):
        return None
    figures = [(caption, folder / name) for caption, name in saved.get("figures", [])]
    files = [png for _, png in figures] + [png.with_suffix(".pdf") for _, png in figures]
    if saved.get("digest") == digest and all(path.is_file() for path in files):
        return figures
    return None


def remember(folder: Path, key: str, digest: str, figures: list[tuple[str, Path]]) -> None:
    """Keep the digest and the (caption, png) pairs of freshly drawn figures."""
    record = folder / CACHE_FOLDER / f"{key}.json"
    record.parent.mkdir(parents=True, exist_ok=True)
    record.write_text(json.dumps({"digest": digest, "figures": [
        [caption, str(png.relative_to(folder))] for caption, png in figures]}, indent=1))


def cached_figures(folder: Path, key: str, protocol: object, entries: Iterable[Entry],
                   labels: Iterable[str], draw: Callable[[], list[tuple[str, Path]]]
                   ) -> list[tuple[str, Path]]:
    """The (caption, png) pairs of one campaign's figures: reused when their digest matches
    and every file is present, else drawn (``draw()``) and remembered.

    Parameters
    ----------
    folder : pathlib.Path
        The figures folder.
    key : str
        Name of the cache entry (e.g. ``lateral_buckling-C5``).
    protocol : Protocol
        The protocol drawing them.
    entries : iterable of Entry
        Every stored dataset the figures are drawn from.
    labels : iterable of str
        Label, title and anything else printed in them.
    draw : callable
        Draws the figures and returns their (caption, png) pairs.
    """
    digest = figure_digest(protocol, entries, labels)
    figures = cached(folder, key, digest)
    if figures is None:
        figures = draw()
        remember(folder, key, digest, figures)
    return figures
