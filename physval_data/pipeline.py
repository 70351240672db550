"""The main job: ingest the bundled campaigns, run every built-in solver variant, score, study
convergence. ``physval report`` calls :func:`run_pipeline` and then writes the report from the
store (the report itself only reads).

Sweeps run in this process by default, or on dask.distributed: ``jobs > 1`` starts an
in-process ``LocalCluster`` of that many single-threaded worker processes, ``scheduler`` sends
the same tasks to an existing cluster unchanged. A task is a whole sweep (every point of one
campaign for one solver variant, tens of points), which keeps dask's ~1 ms per-task overhead
negligible. Workers only compute; the client writes to the store, so workers need no access to
its directory.

The campaign diagnoses (which need no simulation) run on the same workers as the sweeps, and
are submitted first: they are the longest single tasks, and a worker that would otherwise idle
at the end of the sweeps takes them from the start. The convergence studies (which need no
measured data either) follow them. Diagnoses and studies are stored after the sweeps and the
scores, in plan order, so dataset ids are the same serial and parallel.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from physval_data.diagnosis.stored import (
    DiagnosisTask,
    compute_diagnosis,
    plan_diagnoses,
    store_diagnosis,
)
from physval_data.errors import CampaignError, PhysvalError
from physval_data.ingest import ingest_campaign
from physval_data.protocols.registry import get_protocol
from physval_data.registry import registry
from physval_data.scoring import score_entry
from physval_data.simulate import (
    SimulationTask,
    compute_simulation,
    plan_simulation,
    store_simulation,
)
from physval_data.store import Store
from physval_data.studies import (
    ConvergenceTask,
    compute_convergence,
    plan_convergence,
    store_convergence,
)
from physval_data.timing import StageClock

STAGES = 6
"""Stages the progress display numbers: ingest, sweeps, scoring, convergence, diagnosis, and
the report (tables, figures, HTML; written by ``physval report``)."""


@dataclass
class PipelineResult:
    """What the main job did."""

    ingested: list[str] = field(default_factory=list)
    simulated: int = 0
    simulated_diagnoses: list[int] = field(default_factory=list)
    reused: int = 0
    scores: list[dict[str, Any]] = field(default_factory=list)
    convergence: list[int] = field(default_factory=list)
    diagnoses: list[int] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    clock: StageClock = field(default_factory=StageClock)
    recomputed: list[str] = field(default_factory=list)


def campaign_folders(root: Path) -> list[Path]:
    """Campaign folders ``root/<protocol>/<campaign>/`` holding a campaign.toml, sorted."""
    return sorted(p.parent for p in Path(root).glob("*/*/campaign.toml"))


def machine_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def resolve_jobs(requested: int | None) -> tuple[int, str | None]:
    """Worker processes for the sweeps, and a one-line note when the request was changed.

    ``None`` (the CLI default) means both cores when the machine has two or more and
    dask.distributed is installed, else one (in this process). A request above the machine's
    cores is capped at the cores: more processes than cores only share them.

    Parameters
    ----------
    requested : int, optional
        ``--jobs`` as given (None: not given).

    Returns
    -------
    jobs : int
    note : str or None
    """
    cores = machine_cores()
    if requested is None:
        if cores < 2:
            return 1, None
        try:
            import distributed  # noqa: F401
        except ImportError:
            return 1, ("note: dask.distributed is not installed (extra [dist]): the sweeps run"
                       " in this process")
        return 2, None
    if requested < 1:
        raise PhysvalError(f"--jobs {requested}: give a number of worker processes >= 1")
    if requested > cores:
        return cores, (f"note: --jobs {requested} capped at {cores}, the cores of this"
                       " machine")
    return requested, None


Task = SimulationTask | DiagnosisTask | ConvergenceTask
"""What a worker runs: a sweep, a campaign diagnosis or a convergence study."""

TASK_STAGES = {SimulationTask: "sweep", DiagnosisTask: "diagnosis",
               ConvergenceTask: "convergence"}
"""The timing stage of each kind of task."""

COMPUTE = {SimulationTask: compute_simulation, DiagnosisTask: compute_diagnosis,
           ConvergenceTask: compute_convergence}
"""How a worker runs each kind of task."""


def task_label(task: Task) -> str:
    """``solver key=value ...`` of a sweep task (its solver variant); ``diagnosis <protocol>``
    of a campaign diagnosis; ``<solver> convergence`` of a study."""
    if isinstance(task, DiagnosisTask):
        return f"diagnosis {task.protocol}"
    if isinstance(task, ConvergenceTask):
        return f"{task.solver} convergence"
    variant = " ".join(f"{k}={v}" for k, v in sorted(task.variant.items()))
    return f"{task.solver} {variant}".strip()


def timed_compute(task: Task) -> tuple[Any, float, float]:
    """:func:`compute_simulation` (or :func:`compute_diagnosis`,
    :func:`compute_convergence`), its wall-clock and CPU seconds (on the process that ran
    it)."""
    start, cpu = time.perf_counter(), time.process_time()
    dataset = COMPUTE[type(task)](task)
    return dataset, time.perf_counter() - start, time.process_time() - cpu


def run_tasks(tasks: list[Task], *, jobs: int = 1, scheduler: str | None = None,
              progress: bool = True,
              clock: StageClock | None = None) -> Iterable[tuple[Task, Any]]:
    """Compute sweep, diagnosis and convergence tasks locally or on dask.distributed; yields
    (task, dataset) in the order they finish.

    The seconds of each task (measured where it ran) go to ``clock`` as stage ``sweep`` (a
    campaign diagnosis: ``diagnosis``, a study: ``convergence``), labelled
    ``<solver variant> | <protocol> C<campaign>``.
    """
    if not tasks:
        return
    clock = clock if clock is not None else StageClock()
    kinds = {type(t) for t in tasks}
    others = [name for kind, name in ((ConvergenceTask, "convergence studies"),
                                      (DiagnosisTask, "campaign diagnoses")) if kind in kinds]
    bar = tqdm(total=len(tasks), unit="task", disable=not progress,
               desc=f"[2/{STAGES}] sweeps" + "".join(f", {n}" for n in others))

    def done(task: Task, seconds: float, cpu: float) -> None:
        stage = TASK_STAGES[type(task)]
        where = task.protocol + ("" if task.campaign_id is None else f" C{task.campaign_id}")
        clock.add(stage, f"{task_label(task)} | {where}", seconds, cpu)
        bar.set_postfix_str(task_label(task)[:40], refresh=False)
        bar.update()

    if jobs <= 1 and scheduler is None:
        for task in tasks:
            dataset, seconds, cpu = timed_compute(task)
            done(task, seconds, cpu)
            yield task, dataset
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
        # explicit priorities: the workers take the tasks in the order given
        futures = {client.submit(timed_compute, task, pure=False, priority=len(tasks) - k): task
                   for k, task in enumerate(tasks)}
        for future in as_completed(futures):
            dataset, seconds, cpu = future.result()
            done(futures[future], seconds, cpu)
            yield futures[future], dataset
    finally:
        bar.close()
        client.close()
        if cluster is not None:
            cluster.close()


def run_pipeline(store: Store, experiments: Path = Path("experiments"), *, jobs: int = 1,
                 scheduler: str | None = None, progress: bool = True,
                 solvers: list[str] | None = None,
                 include: tuple[str, ...] = (), diagnose: bool = True,
                 clock: StageClock | None = None) -> PipelineResult:
    """Ingest, simulate every solver of the report with its report variants (all, or the
    default only: :meth:`~physval_data.registry.Solver.report_sweep`), score, study
    convergence, diagnose every campaign against its reference.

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
        Solvers to run although they are not in the default report (``in_report = False``),
        or to run with all their variants although the default report runs only their
        default (``report_variants = "default"``); a solver of ``solvers`` runs all its
        variants too.
    diagnose : bool
        Store the diagnosis of every measured campaign (kind ``diagnosis``, reused while the
        campaign and the diagnosis code are unchanged).
    clock : StageClock, optional
        Where the stage timings go (default: a new one, ``result.clock``).

    Returns
    -------
    PipelineResult
    """
    result = PipelineResult(clock=clock if clock is not None else StageClock())
    clock = result.clock
    with clock.stage("ingest"):
        folders = campaign_folders(experiments)
        for folder in tqdm(folders, desc=f"[1/{STAGES}] ingest", unit="campaign",
                           disable=not progress):
            try:
                with clock.stage("ingest", folder.name):
                    result.ingested.append(ingest_campaign(folder, store).put.message)
            except CampaignError as exc:
                result.problems.extend(str(p) for p in exc.problems)
    protocols = sorted({e.protocol for e in store.entries(kind="measured")})
    with clock.stage("planning"):
        tasks = _plan(store, result, solvers, include)
        diagnosis_plan = plan_diagnoses(store)[0] if diagnose else []
        study_plan = plan_convergence(store, names=solvers, protocols=protocols,
                                      include=include)
    diagnosis_tasks = [item for item in diagnosis_plan if isinstance(item, DiagnosisTask)]
    study_tasks = [item for item in study_plan if isinstance(item, ConvergenceTask)]
    diagnosed: dict[int, Any] = {}
    studied: dict[int, Any] = {}
    graded: dict[int, dict[str, Any]] = {}  # score rows by simulated dataset id
    # solver-output diagnoses by simulated dataset id, computed beside the sweeps
    output_diagnoses: dict[int, int | None] = {}
    if diagnose:
        from physval_data.diagnosis.stored import diagnose_simulated_entry, latest_measured

        latest = {e.id: e for e in latest_measured(store)}
    with clock.stage("sweep"):
        # stored in plan order whatever the order the workers finish in, so that dataset ids
        # (and everything sorted by them) are the same serial and parallel
        order = {id(task): k for k, task in enumerate(tasks)}
        finished: dict[int, tuple[SimulationTask, Any]] = {}
        for task, dataset in run_tasks(diagnosis_tasks + study_tasks + tasks, jobs=jobs,
                                       scheduler=scheduler, progress=progress, clock=clock):
            if isinstance(task, DiagnosisTask):
                diagnosed[id(task)] = dataset
                continue
            if isinstance(task, ConvergenceTask):
                studied[id(task)] = dataset
                continue
            finished[order[id(task)]] = (task, dataset)
            while result.simulated in finished:
                stored = store_simulation(store, *finished.pop(result.simulated))
                result.simulated += 1
                # graded at once, while the workers go on (the scoring stage below keeps
                # these rows and grades only the reused sweeps)
                with clock.stage("scoring", "beside the sweeps"):
                    graded[stored] = score_entry(store, store.entry(stored))
                if diagnose:  # likewise its diagnosis against the reference
                    with clock.stage("diagnosis", "solver outputs beside the sweeps"):
                        output_diagnoses[stored] = diagnose_simulated_entry(
                            store, store.entry(stored), latest)
    with clock.stage("scoring"):
        for protocol in tqdm(protocols, desc=f"[3/{STAGES}] scoring", unit="protocol",
                             disable=not progress):
            with clock.stage("scoring", protocol):
                result.scores.extend(
                    graded[e.id] if e.id in graded else score_entry(store, e)
                    for e in store.entries(protocol=protocol, kind="simulated"))
    with clock.stage("convergence"):
        if progress and study_plan:
            print(f"[4/{STAGES}] convergence: {len(study_tasks)} studies computed beside the"
                  f" sweeps, {len(study_plan) - len(study_tasks)} reused",
                  file=sys.stderr, flush=True)
        # stored after the scores, in plan order
        result.convergence = [item if isinstance(item, int)
                              else store_convergence(store, item, studied[id(item)])
                              for item in study_plan]
    if diagnose:
        from physval_data.diagnosis.stored import diagnose_simulated_store

        if progress:
            print(f"[5/{STAGES}] diagnosis: every campaign (computed beside the sweeps) and"
                  " every solver output against the reference (reused when unchanged)",
                  file=sys.stderr, flush=True)
        with clock.stage("diagnosis"):
            result.diagnoses = [item if isinstance(item, int)
                                else store_diagnosis(store, item, diagnosed[id(item)])
                                for item in diagnosis_plan]
        with clock.stage("diagnosis", "solver outputs"):
            result.simulated_diagnoses = diagnose_simulated_store(store, output_diagnoses)
    return result


def _plan(store: Store, result: PipelineResult, solvers: list[str] | None,
          include: tuple[str, ...]) -> list[SimulationTask]:
    """The sweeps to compute (stored results with unchanged inputs are counted as reused).

    Without ``solvers``: every solver ``in_report`` or in ``include``, with the variants of
    :meth:`~physval_data.registry.Solver.report_sweep` (all of them for the included ones);
    with ``solvers``: those, with all their variants."""
    tasks = []
    inputs: dict[int, Any] = {}  # sweep inputs per measured dataset, read once
    protocols = sorted({e.protocol for e in store.entries(kind="measured")})
    for protocol in protocols:
        for solver in registry().for_protocol(protocol):
            if solvers is not None and solver.name not in solvers:
                continue
            if solvers is None and not solver.in_report and solver.name not in include:
                continue
            for measured in store.entries(protocol=protocol, kind="measured"):
                if measured.id not in inputs:
                    inputs[measured.id] = get_protocol(protocol).sweep_inputs(
                        store.get(measured.id))
                full = solvers is not None or solver.name in include
                for variant in solver.report_sweep(protocol, full=full):
                    planned = plan_simulation(store, measured, solver, variant,
                                              inputs[measured.id].copy())
                    if isinstance(planned, int):
                        result.reused += 1
                    else:
                        tasks.append(planned)
    return tasks
