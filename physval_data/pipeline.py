"""The main job: ingest the bundled campaigns, run every built-in solver variant, score, study
convergence. ``physval report`` calls :func:`run_pipeline` and then writes the report from the
store (the report itself only reads).

Sweeps run in this process by default, or on dask.distributed: ``jobs > 1`` starts an
in-process ``LocalCluster`` of that many single-threaded worker processes, ``scheduler`` sends
the same tasks to an existing cluster unchanged. A task is a whole sweep (every point of one
campaign for one solver variant, tens of points), which keeps dask's ~1 ms per-task overhead
negligible. Workers only compute; the client writes to the store, so workers need no access to
its directory.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from physval_data.convergence import convergence_study
from physval_data.errors import CampaignError, PhysvalError
from physval_data.ingest import ingest_campaign
from physval_data.registry import registry
from physval_data.scoring import score_protocol
from physval_data.simulate import (
    SimulationTask,
    compute_simulation,
    plan_simulation,
    store_simulation,
)
from physval_data.store import Store

CONVERGENCE_RESOLUTIONS = {
    "kirchhoff-rod": [5, 10, 20, 40, 80],
    "discrete-elastic-rod": [10, 20, 40, 80],
    "discrete-shell": [10, 20, 40],
}
"""Resolutions of each built-in solver's convergence study (the seed's Figures 1-7)."""


@dataclass
class PipelineResult:
    """What the main job did."""

    ingested: list[str] = field(default_factory=list)
    simulated: int = 0
    reused: int = 0
    scores: list[dict[str, Any]] = field(default_factory=list)
    convergence: list[int] = field(default_factory=list)
    diagnoses: list[int] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def campaign_folders(root: Path) -> list[Path]:
    """Campaign folders ``root/<protocol>/<campaign>/`` holding a campaign.toml, sorted."""
    return sorted(p.parent for p in Path(root).glob("*/*/campaign.toml"))


def run_tasks(tasks: list[SimulationTask], *, jobs: int = 1, scheduler: str | None = None,
              progress: bool = True) -> Iterable[tuple[SimulationTask, Any]]:
    """Compute simulation tasks locally or on dask.distributed; yields (task, dataset)."""
    if not tasks:
        return
    bar = tqdm(total=len(tasks), desc="simulating", unit="sweep", disable=not progress)
    if jobs <= 1 and scheduler is None:
        for task in tasks:
            yield task, compute_simulation(task)
            bar.update()
        bar.close()
        return
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise PhysvalError("--jobs/--scheduler need dask.distributed: pip install"
                           " 'physval[dist]'") from exc
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    client = Client(scheduler if scheduler is not None else cluster)
    try:
        futures = {client.submit(compute_simulation, task, pure=False): task for task in tasks}
        for future in as_completed(futures):
            yield futures[future], future.result()
            bar.update()
    finally:
        bar.close()
        client.close()
        if cluster is not None:
            cluster.close()


def _convergence_digest(solver_name: str, resolutions: list[int]) -> str:
    from physval_data import __version__

    text = json.dumps([solver_name, resolutions, __version__])
    return hashlib.sha256(text.encode()).hexdigest()


def run_convergence(store: Store, progress: bool = True,
                    names: list[str] | None = None) -> list[int]:
    """Convergence study of every cantilever solver with a resolution (stored, reused)."""
    ids = []
    solvers = [s for s in registry().for_protocol("cantilever")
               if getattr(s, "resolution", None) and s.name in CONVERGENCE_RESOLUTIONS
               and (names is None or s.name in names)]
    for solver in tqdm(solvers, desc="convergence", disable=not progress):
        resolutions = CONVERGENCE_RESOLUTIONS.get(solver.name, [10, 20, 40])
        digest = _convergence_digest(solver.name, resolutions)
        variant = {"resolutions": resolutions}
        found = store.find("convergence", "cantilever", solver.name, variant, digest)
        if found is not None:
            ids.append(found.id)
            continue
        study = convergence_study(solver, resolutions)
        ids.append(store.put_result(study, "convergence", campaign_id=None, solver=solver.name,
                                    variant=variant, input_digest=digest).id)
    return ids


def run_pipeline(store: Store, experiments: Path = Path("experiments"), *, jobs: int = 1,
                 scheduler: str | None = None, progress: bool = True,
                 solvers: list[str] | None = None,
                 include: tuple[str, ...] = (), diagnose: bool = True) -> PipelineResult:
    """Ingest, simulate every variant of every built-in solver, score, study convergence,
    diagnose every campaign against its reference.

    Parameters
    ----------
    store : Store
        The store to fill (stored results with unchanged inputs are reused).
    experiments : pathlib.Path
        Folder of campaign folders ``<protocol>/<campaign>/``.
    jobs : int
        Worker processes for the sweep (1: in this process).
    scheduler : str, optional
        Address of an existing dask.distributed scheduler.
    progress : bool
        Show progress bars.
    solvers : list of str, optional
        Restrict to these solver names.
    include : tuple of str
        Solvers to run although they are not in the default report (``in_report = False``).
    diagnose : bool
        Store the diagnosis of every measured campaign (kind ``diagnosis``, reused while the
        campaign and the diagnosis code are unchanged).

    Returns
    -------
    PipelineResult
    """
    result = PipelineResult()
    for folder in campaign_folders(experiments):
        try:
            result.ingested.append(ingest_campaign(folder, store).put.message)
        except CampaignError as exc:
            result.problems.extend(str(p) for p in exc.problems)
    tasks = []
    protocols = sorted({e.protocol for e in store.entries(kind="measured")})
    for protocol in protocols:
        for solver in registry().for_protocol(protocol):
            if solvers is not None and solver.name not in solvers:
                continue
            if solvers is None and not solver.in_report and solver.name not in include:
                continue
            for measured in store.entries(protocol=protocol, kind="measured"):
                for variant in solver.sweep_variants():
                    planned = plan_simulation(store, measured, solver, variant)
                    if isinstance(planned, int):
                        result.reused += 1
                    else:
                        tasks.append(planned)
    for task, dataset in run_tasks(tasks, jobs=jobs, scheduler=scheduler, progress=progress):
        store_simulation(store, task, dataset)
        result.simulated += 1
    for protocol in protocols:
        if store.entries(protocol=protocol, kind="simulated"):
            result.scores.extend(score_protocol(store, protocol))
    result.convergence = run_convergence(store, progress=progress, names=solvers)
    if diagnose:
        from physval_data.diagnosis.stored import diagnose_store

        result.diagnoses = diagnose_store(store)
    return result
