"""``physval push SRC --to DEST``: copy a store into another (typically a shared one).

The source must pass ``physval check`` first; otherwise nothing is sent (the destination is not
even opened). Every dataset is copied byte for byte (its sha256 re-verified after the copy) in
catalog order, parents before children, through the destination's ordinary write path: a
campaign already there with the same content, or a result with the same inputs, is reused, so
pushing twice changes nothing. Ids differ between stores; parents and campaigns are mapped.
"""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from physval_data.errors import StoreError
from physval_data.store.core import Store, file_sha256


@dataclass
class PushResult:
    """What a push did: source id → destination id, and how many rows were new."""

    ids: dict[int, int] = field(default_factory=dict)
    created: int = 0
    unchanged: int = 0


def refuse_unchecked(source: Store) -> None:
    """Raise when the source store fails ``physval check`` (nothing has been sent yet)."""
    problems = source.check()
    if problems:
        raise StoreError(f"source {source.location.display} fails 'physval check'"
                         f" ({len(problems)} problem(s), first: {problems[0]}); nothing sent")


def push(source: Store, destination: Store) -> PushResult:
    """Copy every dataset of ``source`` into ``destination``, idempotently.

    Parameters
    ----------
    source, destination : Store
        Any two stores (embedded or server); ``source`` has passed :func:`refuse_unchecked`.

    Returns
    -------
    PushResult
        The id mapping and the counts of new and reused rows.
    """
    result = PushResult()
    campaigns: dict[int, int] = {}
    by_id = {row["id"]: row for row in source.campaign_rows()}
    for entry in source.entries():
        tmp, sha = _copy(source, destination, entry)
        try:
            if entry.kind == "measured":
                row = by_id[entry.campaign_id]
                put = destination._put_campaign(
                    tmp, sha, row["title"], row["protocol"], row["digest"],
                    bool(row["synthetic"]), source.sample_rows(row["id"]), row["source"],
                    created=row["created"])
                campaigns[entry.campaign_id] = put.campaign_id
            else:
                parents = [result.ids[p] for p in entry.parents]
                campaign = campaigns.get(entry.campaign_id) if entry.campaign_id else None
                if entry.campaign_id is not None and campaign is None:
                    raise StoreError(f"dataset {entry.id}: its campaign {entry.campaign_id}"
                                     " has no measured dataset in the source")
                put = destination._put_result(tmp, sha, entry.kind, entry.protocol, campaign,
                                              entry.solver, entry.variant, entry.input_digest,
                                              parents, created=entry.created)
        finally:
            tmp.unlink(missing_ok=True)
        result.ids[entry.id] = put.id
        if put.created:
            result.created += 1
        else:
            result.unchanged += 1
    return result


def _copy(source: Store, destination: Store, entry) -> tuple[Path, str]:
    """The entry's file copied into the destination's tmp/, its sha256 verified again."""
    destination.tmp.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=destination.tmp, suffix=".nc", delete=False,
                                     prefix=f"{socket.gethostname()}-{os.getpid()}-"
                                     ) as handle:
        tmp = Path(handle.name)
    shutil.copyfile(source.file_path(entry), tmp)
    sha = file_sha256(tmp)
    if sha != entry.sha256:
        tmp.unlink(missing_ok=True)
        raise StoreError(f"dataset {entry.id}: {entry.file} changed during the push")
    return tmp, sha

