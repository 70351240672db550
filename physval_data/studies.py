"""Convergence studies as tasks: planned against the store, computed on a worker (or in this
process), stored by the client.

A study is a solver's error against its protocol's exact reference over the solver's stated
resolutions (:attr:`~physval_data.registry.Solver.convergence_resolutions`). It needs no
measured data, so the main job runs it on the sweep workers beside the sweeps instead of in
the main process after them (:mod:`physval_data.pipeline`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import xarray as xr

from physval_data.protocols.registry import get_protocol, protocol_registry
from physval_data.registry import registry
from physval_data.store import Store


@dataclass
class ConvergenceTask:
    """One solver's convergence study on one protocol: everything a worker needs
    (picklable)."""

    protocol: str
    solver: str
    resolutions: list[float]
    digest: str
    campaign_id: None = None
    """No campaign: a study runs against the exact reference (kept so that every task has
    the same labelling fields)."""

    @property
    def variant(self) -> dict[str, list[float]]:
        """How the study is catalogued: its resolutions."""
        return {"resolutions": list(self.resolutions)}


def convergence_digest(solver_name: str, resolutions: list[float]) -> str:
    """Input digest of a study: the solver, its resolutions and the physval version."""
    from physval_data import __version__

    text = json.dumps([solver_name, resolutions, __version__])
    return hashlib.sha256(text.encode()).hexdigest()


def plan_convergence(store: Store, names: list[str] | None = None,
                     protocols: list[str] | None = None,
                     include: tuple[str, ...] = ()) -> list[ConvergenceTask | int]:
    """Every study to run, in protocol then solver order: a task, or the id of the stored
    study with the same inputs (reused).

    Parameters
    ----------
    store : Store
        Where stored studies are looked up.
    names : list of str, optional
        Only these solvers (default: those ``physval report`` runs, i.e. ``in_report`` or in
        ``include``; a solver on its default variant only still has its study).
    protocols : list of str, optional
        Only these protocols (among those that offer a study).
    include : tuple of str
        Solvers left out of the default report (``in_report = False``) to study all the same.

    Returns
    -------
    list of ConvergenceTask or int
    """
    plan: list[ConvergenceTask | int] = []
    for protocol in protocol_registry():
        if not protocol.offers("convergence_study"):
            continue
        if protocols is not None and protocol.name not in protocols:
            continue
        for solver in registry().for_protocol(protocol.name):
            key = solver.convergence_key or getattr(solver, "resolution", None)
            if not (key and solver.convergence_resolutions):
                continue
            if names is not None and solver.name not in names:
                continue
            if names is None and not solver.in_report and solver.name not in include:
                continue
            resolutions = [v if isinstance(v, float) else int(v)
                           for v in solver.convergence_resolutions]
            task = ConvergenceTask(protocol.name, solver.name, resolutions,
                                   convergence_digest(solver.name, resolutions))
            found = store.find("convergence", task.protocol, task.solver, task.variant,
                               task.digest)
            plan.append(found.id if found is not None else task)
    return plan


def compute_convergence(task: ConvergenceTask) -> xr.Dataset:
    """Run a study (in this process or on a dask worker)."""
    return get_protocol(task.protocol).convergence_study(registry().get(task.solver),
                                                         list(task.resolutions))


def store_convergence(store: Store, task: ConvergenceTask, study: xr.Dataset) -> int:
    """Put a computed study into the store; its id."""
    return store.put_result(study, "convergence", campaign_id=None, solver=task.solver,
                            variant=task.variant, input_digest=task.digest).id
