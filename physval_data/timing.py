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
    cpu : float
        CPU time of the process that did the work over the same span (NaN if not measured);
        on a shared machine ``seconds`` grows with the load, ``cpu`` much less. [s]
    """

    stage: str
    label: str
    seconds: float
    cpu: float = float("nan")


@dataclass
class StageClock:
    """Timings in the order they were recorded."""

    records: list[Timing] = field(default_factory=list)

    @contextmanager
    def stage(self, stage: str, label: str = "") -> Iterator[None]:
        """Time the enclosed block as ``(stage, label)``."""
        start, cpu = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            self.add(stage, label, time.perf_counter() - start, time.process_time() - cpu)

    def add(self, stage: str, label: str, seconds: float, cpu: float = float("nan")) -> None:
        """Record a duration (wall, and CPU when known) measured elsewhere, e.g. on a
        worker. [s]"""
        self.records.append(Timing(stage, label, float(seconds), float(cpu)))

    def cpu_totals(self) -> dict[str, float]:
        """CPU seconds of this process per stage (whole-stage records), like :meth:`totals`."""
        out: dict[str, float] = {}
        for r in self.records:
            if not r.label:
                out[r.stage] = out.get(r.stage, 0.0) + r.cpu
        return out

    def cpu_items(self, stage: str) -> dict[str, float]:
        """CPU seconds per label inside a stage, like :meth:`items`."""
        out: dict[str, float] = {}
        for r in self.records:
            if r.stage == stage and r.label:
                out[r.label] = out.get(r.label, 0.0) + r.cpu
        return out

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
