"""Ingest: read a campaign folder, reduce it, store the measured dataset (one function)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.store import PutResult, Store


@dataclass(frozen=True)
class IngestResult:
    """What ingesting one campaign did."""

    path: str
    put: PutResult
    protocol: str
    warnings: list[str] = field(default_factory=list)


def ingest_campaign(path: str | Path, store: Store) -> IngestResult:
    """Read, validate, reduce and store one campaign.

    Parameters
    ----------
    path : str or pathlib.Path
        The campaign folder.
    store : Store
        Where the measured dataset goes.

    Returns
    -------
    IngestResult
        The stored id, whether it was new, and the campaign's warnings.

    Raises
    ------
    CampaignError
        When the campaign has problems; nothing is written.
    """
    campaign = read_campaign(path)
    dataset = reduce_campaign(campaign)
    samples = [
        (str(row.sample_id), str(row.material), str(row.cross_section))
        for row in campaign.samples.itertuples(index=False)
    ]
    put = store.put_campaign(dataset, samples, source=str(Path(path)))
    return IngestResult(str(path), put, campaign.protocol, list(campaign.warnings))
