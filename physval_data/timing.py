"""A small timing record of the main job: wall-clock seconds per stage and per item.

The pipeline and the report build append to a :class:`StageClock` instead of printing;
``benchmarks/bench_report.py`` and the progress display read it.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Timing:
    """One timed piece of work.

    Attributes
    ----------
    stage : str
        The stage (``ingest``, ``sweep``, ``scoring``, ``convergence``, ``diagnosis``,
        ``tables``, ``figures``, ``html``).
    label : str
        What inside the stage (a solver variant, a campaign; empty for the whole stage).
    seconds : float
        Wall-clock duration. [s]
    """

    stage: str
    label: str
    seconds: float


@dataclass
class StageClock:
    """Timings in the order they were recorded."""

    records: list[Timing] = field(default_factory=list)

    @contextmanager
    def stage(self, stage: str, label: str = "") -> Iterator[None]:
        """Time the enclosed block as ``(stage, label)``."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.add(stage, label, time.perf_counter() - start)

    def add(self, stage: str, label: str, seconds: float) -> None:
        """Record a duration measured elsewhere (e.g. on a worker). [s]"""
        self.records.append(Timing(stage, label, float(seconds)))

    def totals(self) -> dict[str, float]:
        """Seconds per stage, from its whole-stage record (label ``""``), in first-seen order."""
        out: dict[str, float] = {}
        for r in self.records:
            if not r.label:
                out[r.stage] = out.get(r.stage, 0.0) + r.seconds
        return out

    def items(self, stage: str) -> dict[str, float]:
        """Seconds per label inside a stage (labels summed), in first-seen order."""
        out: dict[str, float] = {}
        for r in self.records:
            if r.stage == stage and r.label:
                out[r.label] = out.get(r.label, 0.0) + r.seconds
        return out
