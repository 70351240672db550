"""Campaign diagnoses as stored datasets (catalog kind ``diagnosis``), for the report.

The main job (:func:`physval_data.pipeline.run_pipeline`) diagnoses every measured campaign
against its protocol's reference and stores the outcome; the report only reads it, so a
rebuild is fast and byte-identical. A diagnosis dataset holds, as attributes, the JSON of
the diagnosis (the contract plus ``criterion``, ``notes`` and the like) or the error that
prevented it, and, as a ``uint8`` variable ``figure_png``, the PNG bytes of its before/after
figure when an effect was declared. It is reused while the measured file (sha256), the
registered effect catalogue of its protocol
(:meth:`~physval_data.diagnosis.catalogue.EffectCatalogue.fingerprint`) and
:data:`DIAGNOSIS_VERSION` are unchanged.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from physval_data.store import Entry, Store

__all__ = ["DIAGNOSIS_VERSION", "DiagnosisTask", "compute_diagnosis", "diagnose_store",
           "diagnosis_dataset", "diagnosis_digest", "diagnose_simulated_entry",
           "diagnose_simulated_store", "is_current",
           "latest_measured", "plan_diagnoses", "read_diagnosis", "simulated_digest",
           "store_diagnosis"]

DIAGNOSIS_VERSION = "physval-diagnosis v7"
"""Bumped whenever a catalogue, a fit or the selection rule changes (stored results of an
older version are not reused)."""


FAILED = "-failed-"
"""Infix of the digest of a failed diagnosis (never reused; numbered per attempt)."""


def is_current(diagnosis: Entry, measured: Entry) -> bool:
    """Whether a stored diagnosis belongs to this measured dataset and this code version."""
    digest = _digest(measured)
    return diagnosis.parents == [measured.id] and (
        diagnosis.input_digest == digest
        or str(diagnosis.input_digest).startswith(digest + FAILED))


def diagnosis_digest(measured: Entry) -> str:
    """Input digest of the diagnosis of a measured dataset (its sha256 and the version)."""
    return _digest(measured)


def _digest(measured: Entry) -> str:
    text = f"{DIAGNOSIS_VERSION}|{_catalogue(measured.protocol)}|{measured.sha256}"
    return hashlib.sha256(text.encode()).hexdigest()


def _catalogue(protocol: str) -> str:
    """The effect catalogue a diagnosis of ``protocol`` fits (part of its digest)."""
    from physval_data.diagnosis.catalogue import catalogue

    return catalogue().fingerprint(protocol)


def simulated_digest(measured: Entry, simulated: Entry) -> str:
    """Input digest of the diagnosis of a solver's output and the version.

    A built-in solver's output is identified by its own input digest, which covers everything
    it was computed from (the sweep's physical cases — the sample geometry and material the
    diagnosis reads from the measured dataset among them —, the solver, its variant and the
    code versions): a campaign version that only corrected a reading shares it. Outside
    results (no input digest) are identified by both files' sha256."""
    head = f"{DIAGNOSIS_VERSION}|{_catalogue(simulated.protocol)}"
    if simulated.input_digest:
        text = f"{head}|simulated-inputs|{simulated.input_digest}"
    else:
        text = f"{head}|simulated|{measured.sha256}|{simulated.sha256}"
    return hashlib.sha256(text.encode()).hexdigest()


def diagnosis_dataset(protocol: str, result=None, error: str = "",
                      figure: bool = True) -> xr.Dataset:
    """The stored form of one campaign diagnosis.

    Parameters
    ----------
    protocol : str
        The campaign's protocol.
    result : object, optional
        A diagnosis (anything with ``to_json(extras=True)``, ``mismatch`` and ``plot``).
    error : str
        Why the campaign could not be diagnosed (when ``result`` is None).
    figure : bool
        Store the before/after figure of a declared effect.

    Returns
    -------
    xarray.Dataset
    """
    ds = xr.Dataset(attrs={"protocol": protocol, "kind": "diagnosis",
                           "diagnosis_version": DIAGNOSIS_VERSION})
    if result is None:
        ds.attrs.update({"diagnosed": 0, "error": error or "not diagnosed"})
        return ds
    ds.attrs.update({"diagnosed": 1, "json": result.to_json(indent=None, extras=True),
                     "effect": str(result.effect), "mismatch": int(bool(result.mismatch))})
    if result.mismatch and figure:
        import matplotlib

        matplotlib.use("Agg")
        with _temporary_png() as path:
            result.plot(path)
            png = np.frombuffer(path.read_bytes(), dtype=np.uint8)
        ds["figure_png"] = ("byte", png, {"long_name": "before/after figure (PNG bytes)"})
    return ds


class _temporary_png:
    """A temporary .png path, removed on exit (plots are written by path)."""

    def __enter__(self) -> Path:
        import tempfile

        handle = tempfile.NamedTemporaryFile(suffix=".png", delete=False)
        handle.close()
        self.path = Path(handle.name)
        return self.path

    def __exit__(self, *exc) -> None:
        self.path.unlink(missing_ok=True)


def read_diagnosis(dataset: xr.Dataset) -> tuple[dict | None, str, bytes | None]:
    """(diagnosis JSON as a dict or None, error text, figure PNG bytes or None)."""
    if not int(dataset.attrs.get("diagnosed", 0)):
        return None, str(dataset.attrs.get("error", "not diagnosed")), None
    figure = (bytes(dataset["figure_png"].to_numpy().astype(np.uint8).tobytes())
              if "figure_png" in dataset else None)
    return json.loads(str(dataset.attrs["json"])), "", figure


@dataclass(frozen=True)
class DiagnosisTask:
    """One campaign to diagnose: everything a worker needs (picklable; no store access)."""

    measured_id: int
    campaign_id: int | None
    protocol: str
    digest: str
    measured: xr.Dataset | None
    """The measured dataset (None when the protocol has no diagnosis catalogue)."""


def plan_diagnoses(store: Store) -> tuple[list[int | DiagnosisTask], int]:
    """The campaign diagnoses to compute, in store order.

    Returns
    -------
    plan : list
        Per latest campaign version: the id of its current stored diagnosis (reused), or the
        task that computes it.
    reused : int
        How many were reused.
    """
    from physval_data.protocols.registry import get_protocol

    plan: list[int | DiagnosisTask] = []
    for measured in latest_measured(store):
        digest = _digest(measured)
        found = store.find("diagnosis", measured.protocol, None, {}, digest, [measured.id])
        if found is not None:  # only successful diagnoses carry the plain digest
            plan.append(found.id)
            continue
        diagnosable = get_protocol(measured.protocol).diagnosable
        plan.append(DiagnosisTask(measured.id, measured.campaign_id, measured.protocol, digest,
                                  store.get(measured.id) if diagnosable else None))
    return plan, sum(1 for item in plan if isinstance(item, int))


def compute_diagnosis(task: DiagnosisTask) -> xr.Dataset:
    """Diagnose one campaign (in this process or on a worker): its diagnosis dataset, or the
    dataset of the error that prevented it (one line on stderr)."""
    from physval_data.diagnosis import diagnose

    if task.measured is None:
        return diagnosis_dataset(task.protocol, error="no diagnosis catalogue")
    try:
        return diagnosis_dataset(task.protocol, diagnose(task.measured))
    except Exception as exc:  # noqa: BLE001 - one campaign never stops the main job
        ds = diagnosis_dataset(task.protocol,
                               error=f"not diagnosed: {type(exc).__name__}: {exc}")
        print(f"warning: dataset {task.measured_id} ({task.protocol}) {ds.attrs['error']}",
              file=sys.stderr)
        return ds


def store_diagnosis(store: Store, task: DiagnosisTask, ds: xr.Dataset) -> int:
    """Put a computed campaign diagnosis into the store; a failure gets a numbered digest, so
    that it is tried again on the next run."""
    digest = task.digest
    if not int(ds.attrs.get("diagnosed", 0)):
        tries = sum(1 for e in store.entries(kind="diagnosis")
                    if e.parents == [task.measured_id]
                    and str(e.input_digest).startswith(digest + FAILED))
        digest = f"{digest}{FAILED}{tries + 1}"
    return store.put_result(ds, "diagnosis", campaign_id=task.campaign_id, solver=None,
                            variant={}, input_digest=digest, parents=[task.measured_id]).id


def diagnose_store(store: Store, progress: bool = False) -> list[int]:
    """Diagnose the latest version of every campaign that has no current stored diagnosis
    (in this process; the main job runs :func:`compute_diagnosis` on its sweep workers).

    A campaign whose diagnosis fails (no sds, a reference that does not converge, or any other
    error) is stored with its error, so that the report says so instead of leaving it out; a
    failed diagnosis is tried again on the next run.

    Parameters
    ----------
    store : Store
        The store (diagnoses are added).
    progress : bool
        Print one line per campaign diagnosed.

    Returns
    -------
    list of int
        The diagnosis dataset ids, one per measured dataset (reused or new).
    """
    ids = []
    for item in plan_diagnoses(store)[0]:
        if isinstance(item, int):
            ids.append(item)
            continue
        ds = compute_diagnosis(item)
        if progress:
            print(f"diagnosed dataset {item.measured_id} ({item.protocol}): "
                  f"{ds.attrs.get('effect', ds.attrs.get('error'))}")
        ids.append(store_diagnosis(store, item, ds))
    return ids


def diagnose_simulated_store(store: Store, known: dict[int, int | None] | None = None
                              ) -> list[int]:
    """Diagnose every solver output of the latest campaign versions against the reference,
    for the protocols that diagnose simulated data; stored (no figure), reused while the
    measured and simulated datasets and the diagnosis version are unchanged.

    Parameters
    ----------
    store : Store
        The store.
    known : dict, optional
        Simulated dataset id → what :func:`diagnose_simulated_entry` already returned for
        it (the main job diagnoses each sweep beside the others): not tried again.

    Returns
    -------
    list of int
        The diagnosis dataset ids (reused or new). A diagnosis that fails is not stored (the
        report's table computes it again and says why).
    """
    latest = {e.id: e for e in latest_measured(store)}
    known = {} if known is None else known
    ids = []
    for entry in store.entries(kind="simulated"):
        found = known[entry.id] if entry.id in known else diagnose_simulated_entry(
            store, entry, latest)
        if found is not None:
            ids.append(found)
    return ids


def diagnoses_output(protocol, entry: Entry) -> bool:
    """Whether the main job and the report diagnose this solver output: its protocol
    diagnoses simulated data, the output is not of an earlier set of its solver's variant
    parameters (:meth:`~physval_data.registry.Registry.stale_variant`), and, where the
    protocol diagnoses defaults only
    (:attr:`~physval_data.protocols.contract.Protocol.simulated_diagnosis_defaults_only`), it is
    a registered solver's default or an outside solver's output."""
    from physval_data.registry import registry

    solvers = registry()
    name = entry.solver or ""
    if not protocol.offers("diagnose_simulated") or solvers.stale_variant(name, entry.variant):
        return False
    return (not protocol.simulated_diagnosis_defaults_only or name not in solvers.solvers
            or solvers.is_default(name, entry.variant))


def diagnose_simulated_entry(store: Store, entry: Entry, latest: dict[int, Entry]
                             ) -> int | None:
    """Diagnose one stored solver output against the reference (reused when stored).

    Parameters
    ----------
    store : Store
        The store.
    entry : Entry
        The simulated dataset's entry.
    latest : dict
        Measured dataset id → entry, for the latest campaign versions
        (:func:`latest_measured`); a solver output of an older version is left out.

    Returns
    -------
    int or None
        The diagnosis dataset id; None when this output is not diagnosed
        (:func:`diagnoses_output`), the campaign is not the latest version, or the diagnosis
        failed (a one-line warning).
    """
    from physval_data.protocols.registry import get_protocol

    measured = latest.get(entry.parents[0]) if entry.parents else None
    protocol = get_protocol(entry.protocol)
    if measured is None or not diagnoses_output(protocol, entry):
        return None
    digest = simulated_digest(measured, entry)
    parents = [measured.id, entry.id]
    found = store.find("diagnosis", entry.protocol, entry.solver, entry.variant, digest,
                       parents)
    if found is not None:
        return found.id
    same = next((e for e in reversed(store.entries(kind="diagnosis", protocol=entry.protocol,
                                                   solver=entry.solver))
                 if e.input_digest == digest and e.variant == entry.variant), None)
    if same is not None:  # the same solver output under an earlier campaign version
        return store.put_result(store.get(same.id), "diagnosis", campaign_id=entry.campaign_id,
                                solver=entry.solver, variant=entry.variant,
                                input_digest=digest, parents=parents).id
    try:
        result = protocol.diagnose_simulated(store.get(entry.id), store.get(measured.id))
    except Exception as exc:  # noqa: BLE001 - one solver output never stops the main job
        print(f"warning: simulated dataset {entry.id} not diagnosed: "
              f"{type(exc).__name__}: {exc}", file=sys.stderr)
        return None
    ds = diagnosis_dataset(entry.protocol, result, figure=False)
    return store.put_result(ds, "diagnosis", campaign_id=entry.campaign_id,
                            solver=entry.solver, variant=entry.variant, input_digest=digest,
                            parents=parents).id


def latest_measured(store: Store) -> list[Entry]:
    """The measured dataset of the latest version of every (protocol, title), by id."""
    latest: dict[tuple, Entry] = {}
    for entry in store.entries(kind="measured"):
        key = (entry.protocol, entry.title)
        if key not in latest or ((entry.version or 0), entry.id) > (
                (latest[key].version or 0), latest[key].id):
            latest[key] = entry
    return sorted(latest.values(), key=lambda e: e.id)
