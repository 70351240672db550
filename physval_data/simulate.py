"""Simulate: run a solver variant on the sweep of a stored measured dataset, store the result.

Inputs travel one way: measured dataset -> protocol sweep (SI cases) -> solver -> simulated
dataset -> store. A simulated dataset whose inputs (sweep, solver, variant, versions) are
unchanged is reused, not recomputed. The numerical uncertainty ``<observable>_unum`` is a
Richardson estimate from a second run at half the resolution, |S_n − S_n/2| / (2^p − 1), with
the solver's stated order p. A solver without a resolution key gets no ``_unum`` variable at
all: its u_num is unknown (the grade says so, :mod:`physval_data.scoring`), never zero.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

import physval_data
from physval_data.errors import PhysvalError
from physval_data.protocols.registry import get_protocol
from physval_data.registry import Solver, registry
from physval_data.store import Entry, Store, file_sha256


def input_digest(inputs, solver: Solver, variant: dict[str, Any]) -> str:
    """sha256 of everything a simulated dataset depends on."""
    digest = hashlib.sha256()
    digest.update(inputs.to_csv(index=False, float_format="%.17g").encode())
    digest.update(json.dumps({"solver": solver.name, "variant": variant,
                              "solver_version": getattr(solver, "version", "1"),
                              "physval": physval_data.__version__, "unum": UNUM_RULE},
                             sort_keys=True, default=str).encode())
    return digest.hexdigest()


UNUM_RULE = "richardson v2: no resolution key -> no _unum (unknown)"
"""Part of every simulated dataset's digest (a stored zero u_num of old is not reused)."""


def numerical_uncertainty(solver: Solver, protocol: str, inputs, variant: dict[str, Any],
                          fine: xr.Dataset) -> dict[str, np.ndarray]:
    """Richardson estimate of the discretisation error of each observable (see module doc);
    empty when the solver has no resolution key (u_num unknown)."""
    key = getattr(solver, "resolution", None)
    observables = get_protocol(protocol).observables
    if key is None:
        return {}
    coarse_variant = dict(variant, **{key: max(2, int(variant[key]) // 2)})
    coarse = solver.run(protocol, inputs, **coarse_variant)
    factor = 2.0 ** float(getattr(solver, "order", 1.0)) - 1.0
    return {name: np.abs(fine[name].to_numpy() - coarse[name].to_numpy()) / factor
            for name in observables}


@dataclass(frozen=True)
class SimulationTask:
    """One solver variant on one measured dataset: everything a worker needs (picklable)."""

    measured_id: int
    campaign_id: int | None
    protocol: str
    solver: str
    variant: dict[str, Any]
    inputs: pd.DataFrame
    digest: str
    corrupted: int | None = None
    """Id of the stored result with these inputs whose file no longer matches its sha256
    (recomputed into that id, never read)."""


def plan_simulation(store: Store, measured: Entry, solver: Solver, variant: dict[str, Any],
                    inputs: pd.DataFrame | None = None) -> SimulationTask | int:
    """The task to run, or the id of the stored result with identical inputs (reuse).

    A stored result whose file no longer matches its catalog sha256 is not reused: the task
    recomputes it (``task.corrupted`` names it). A result with the same inputs stored for
    another measured dataset (an earlier version of the campaign) is copied, not recomputed.
    ``inputs``: the measured dataset's sweep inputs when the caller already has them (read from
    the store otherwise).
    """
    variant = solver.resolve_variant(variant)
    if inputs is None:
        inputs = get_protocol(measured.protocol).sweep_inputs(store.get(measured.id))
    digest = input_digest(inputs, solver, variant)
    found = store.find("simulated", measured.protocol, solver.name, variant, digest,
                       [measured.id])
    corrupted = None
    if found is not None:
        if _intact(store, found):
            return found.id
        corrupted = found.id
    else:
        copied = _copy_same_inputs(store, measured, solver.name, variant, digest)
        if copied is not None:
            return copied
    return SimulationTask(measured.id, measured.campaign_id, measured.protocol, solver.name,
                          variant, inputs, digest, corrupted)


def _intact(store: Store, entry: Entry) -> bool:
    path = store.path / entry.file
    return path.is_file() and file_sha256(path) == entry.sha256


def _copy_same_inputs(store: Store, measured: Entry, solver: str, variant: dict[str, Any],
                      digest: str) -> int | None:
    """A stored simulation with exactly these inputs made for another measured dataset (an
    earlier version of the campaign whose edit left the sweep inputs alone, e.g. a reading
    corrected): stored again under this measured dataset, not recomputed. The digest covers
    everything a simulation depends on (the sweep's physical cases, solver, variant, code
    versions), so the copy is the result a new run would give. ``None`` when there is none."""
    for entry in reversed(store.entries(kind="simulated", protocol=measured.protocol,
                                        solver=solver)):
        if entry.input_digest != digest or entry.variant != variant or not _intact(store, entry):
            continue
        simulated = store.get(entry.id)
        simulated.attrs["measured_dataset"] = int(measured.id)
        return store.put_result(simulated, "simulated", campaign_id=measured.campaign_id,
                                solver=solver, variant=variant, input_digest=digest,
                                parents=[measured.id]).id
    return None


def compute_simulation(task: SimulationTask) -> xr.Dataset:
    """Run a task (in this process or on a dask worker): the simulated dataset with u_num."""
    solver = registry().get(task.solver)
    simulated = solver.run(task.protocol, task.inputs, **task.variant)
    for name, unum in numerical_uncertainty(solver, task.protocol, task.inputs, task.variant,
                                            simulated).items():
        simulated[f"{name}_unum"] = ("point", unum, {
            "units": "1", "long_name": f"numerical uncertainty of {name} (Richardson)"})
    simulated.attrs["measured_dataset"] = int(task.measured_id)
    simulated.attrs["physval_version"] = physval_data.__version__
    return simulated


def store_simulation(store: Store, task: SimulationTask, simulated: xr.Dataset) -> int:
    """Put a computed simulation into the store (the client side of a sweep); a recomputed
    corrupted result replaces its file under its id, with one line on stderr."""
    if task.corrupted is not None:
        store.replace_corrupted(task.corrupted, simulated)
        print(f"warning: dataset {task.corrupted} ({task.solver}"
              f" {json.dumps(task.variant, sort_keys=True)}) did not match its sha256:"
              " recomputed, the corrupted file was not used", file=sys.stderr)
        return task.corrupted
    return store.put_result(simulated, "simulated", campaign_id=task.campaign_id,
                            solver=task.solver, variant=task.variant, input_digest=task.digest,
                            parents=[task.measured_id]).id


def simulate_entry(store: Store, measured: Entry, solver: Solver,
                   variant: dict[str, Any]) -> tuple[int, bool]:
    """Simulate one measured dataset with one solver variant (reusing a stored result).

    Returns
    -------
    dataset_id : int
        The simulated dataset's id in the store.
    created : bool
        False when an identical stored result was reused.
    """
    task = plan_simulation(store, measured, solver, variant)
    if isinstance(task, int):
        return task, False
    return store_simulation(store, task, compute_simulation(task)), True


def measured_entries(store: Store, protocol: str, campaign: int | None = None) -> list[Entry]:
    """Measured datasets of a protocol (of one campaign id when given)."""
    entries = store.entries(protocol=protocol, kind="measured", campaign_id=campaign)
    if not entries:
        raise PhysvalError(f"no measured {protocol} dataset in store {store.path}"
                           + (f" for campaign {campaign}" if campaign else "")
                           + ": run 'physval ingest' first")
    return entries


def simulate_campaigns(store: Store, protocol: str, solver_name: str, variant: dict[str, Any],
                       campaign: int | None = None) -> list[dict[str, Any]]:
    """Run a solver variant on every stored campaign of a protocol (CLI ``simulate``)."""
    solver = registry().get(solver_name)
    if protocol not in solver.protocols:
        raise PhysvalError(f"solver {solver_name} does not run {protocol}"
                           f" (it runs {', '.join(solver.protocols)})")
    resolved = solver.resolve_variant(variant)
    out = []
    for entry in measured_entries(store, protocol, campaign):
        dataset_id, created = simulate_entry(store, entry, solver, resolved)
        out.append({"campaign": entry.campaign_id, "measured": entry.id, "id": dataset_id,
                    "created": created, "solver": solver.name, "variant": resolved})
    return out
