"""The protocol contract: one :class:`Protocol` subclass per experimental protocol.

A protocol is everything physval knows about one experiment: the columns of its
``measurements.csv`` and the settings of its ``campaign.toml``, the reduction of a campaign to
dimensionless quantities with their sds, the sweep a solver must run and the simulated dataset
that comes back, its grade, its reference model, its missing-physics diagnosis, its synthetic
campaigns and its figures. The shared machinery (store, readers, uncertainty propagation, the
scoring rule of curves, the selection engine of diagnoses, the report builder, the CLI) reaches a
protocol only through this contract and the registry
(:mod:`physval_data.protocols.registry`), never by its name.

Required: :attr:`Protocol.name`, :attr:`~Protocol.measurement_columns`,
:attr:`~Protocol.observables`, :attr:`~Protocol.scored_observable`, :meth:`~Protocol.reduce`,
:meth:`~Protocol.sweep_inputs`. Everything else is optional: a protocol without a diagnosis, a
synthetic generator or figures says so (:class:`NotAvailable`, one line) when asked.
"""

from __future__ import annotations

import abc
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd
import xarray as xr

from physval_data.errors import PhysvalError
from physval_data.schema import ColumnSpec, SettingSpec

__all__ = ["NotAvailable", "Protocol", "REQUIRED_PARTS", "ReductionModuleProtocol"]

REQUIRED_PARTS = ("name", "measurement_columns", "observables", "scored_observable")
"""Class attributes every protocol must set (besides the abstract methods)."""


class NotAvailable(PhysvalError):
    """A protocol does not offer a part (a diagnosis, a generator, a reference command…)."""


class Protocol(abc.ABC):
    """Base class of every protocol physval can ingest, simulate, grade and diagnose.

    Subclasses are registered through the ``physval.protocols`` entry-point group (the class
    itself; the registry makes one instance). Class attributes describe the data; methods do
    the work.
    """

    name: ClassVar[str] = ""
    """Protocol name, as written in ``campaign.toml`` (``protocol = "cantilever"``)."""
    title: ClassVar[str] = ""
    """Human-readable name for tables and figures."""
    order: ClassVar[int] = 1000
    """Position among the protocols in tables and listings (then by name)."""
    convergence_axes: ClassVar[tuple[str, str]] = ("resolution  [-]", "max |error|  [-]")
    """x and y labels of this protocol's panel of the report's convergence figure."""
    convergence_note: ClassVar[str] = ""
    """What a convergence study's error is, for the report's summary table ("" when the
    table's own note says it)."""
    simulated_diagnosis_defaults_only: ClassVar[bool] = False
    """The main job diagnoses only the default variant of a registered solver's output
    (:meth:`diagnose_simulated` on demand for the others), where that diagnosis is costly."""
    measurement_columns: ClassVar[tuple[ColumnSpec, ...]] = ()
    """Columns of ``measurements.csv``."""
    settings: ClassVar[tuple[SettingSpec, ...]] = ()
    """Settings read from ``campaign.toml`` (top level or a ``[settings]`` table)."""
    observables: ClassVar[tuple[str, ...]] = ()
    """Simulated variables a solver returns per point."""
    scored_observable: ClassVar[str] = ""
    """The variable the grade compares."""
    grade_rule_version: ClassVar[str] = ""
    """Version of the protocol's own grade rule ("" when graded by the shared curve rule)."""
    outside_result_columns: ClassVar[tuple[ColumnSpec, ...]] = ()
    """Columns of an outside code's results file (empty: outside results not supported)."""
    outside_instructions: ClassVar[str] = ""
    """What an outside code must report for each exported case."""
    solver_as_model: ClassVar[bool] = False
    """Whether a solver variant can replace the reference model of the diagnosis
    (``physval diagnose --solver``)."""

    # -- reading and reduction ------------------------------------------------------------
    def column_specs(self) -> dict[str, ColumnSpec]:
        """The columns of ``measurements.csv`` by canonical name."""
        return {c.name: c for c in self.measurement_columns}

    @abc.abstractmethod
    def reduce(self, campaign) -> xr.Dataset:
        """Reduce a read campaign to the measured dataset (dimensionless, with sds)."""

    @abc.abstractmethod
    def sweep_inputs(self, measured: xr.Dataset) -> pd.DataFrame:
        """The physical cases a solver must run for a measured dataset (SI units)."""

    def simulated_dataset(self, inputs: pd.DataFrame, *args: Any, **kwargs: Any) -> xr.Dataset:
        """A simulated dataset on the measured points from a solver's results."""
        raise NotAvailable(f"{self.name}: no simulated-dataset builder")

    # -- grading --------------------------------------------------------------------------
    def grade(self, measured: xr.Dataset, simulated: xr.Dataset, *,
              seed: int = 0) -> xr.Dataset | None:
        """The protocol's own grade, or None to be graded by the shared curve rule
        (:func:`physval_data.scoring.grade`)."""
        return None

    def model_sensitivity(self, measured: xr.Dataset, name: str) -> np.ndarray:
        """∂(model of ``name``)/∂(control) per point, for the input uncertainty."""
        raise NotAvailable(f"{self.name}: no model sensitivity")

    def input_uncertainty_parts(self, measured: xr.Dataset,
                                name: str) -> tuple[np.ndarray, np.ndarray] | None:
        """u_input split into its per-point and per-sample (shared) parts, or None to take
        it as per point (``model_sensitivity`` × sd of the control)."""
        return None

    # -- reference ------------------------------------------------------------------------
    def reference_rows(self, options: dict[str, Any]) -> list[dict[str, Any]]:
        """Rows of ``physval reference <protocol>`` (options: the command's flags)."""
        raise NotAvailable(f"no reference command for {self.name} yet")

    def format_reference(self, rows: list[dict[str, Any]]) -> str:
        """Plain-text table of :meth:`reference_rows`."""
        keys = list(rows[0]) if rows else []
        return "\n".join(["  ".join(keys)]
                         + ["  ".join(f"{r[k]:.6g}" if isinstance(r[k], float) else str(r[k])
                                      for k in keys) for r in rows])

    def convergence_study(self, solver, resolutions: list[int]) -> xr.Dataset:
        """A solver's errors against the exact reference over a sequence of resolutions, with
        the observed order (``max_error``, ``observed_order`` per ``resolution``)."""
        raise NotAvailable(f"no convergence study for {self.name} yet")

    # -- diagnosis ------------------------------------------------------------------------
    def offers(self, part: str) -> bool:
        """Whether this protocol implements an optional method of the contract (e.g.
        ``"diagnose"``, ``"synthesize"``) rather than the base's :class:`NotAvailable`."""
        return getattr(type(self), part) is not getattr(Protocol, part)

    @property
    def diagnosable(self) -> bool:
        """Whether :meth:`diagnose` is offered."""
        return self.offers("diagnose")

    def diagnose(self, measured: xr.Dataset):
        """Missing-physics diagnosis of a measured dataset against the reference."""
        raise NotAvailable(f"no diagnosis for {self.name}")

    def diagnose_against_solver(self, measured: xr.Dataset, solver_name: str,
                                variant: dict[str, Any]):
        """The diagnosis with a solver variant as the model (see :attr:`solver_as_model`)."""
        raise NotAvailable(f"{self.name}: a solver cannot be the model of its diagnosis")

    def diagnose_simulated(self, simulated: xr.Dataset, measured: xr.Dataset | None = None):
        """Which physics does a solver's own output differ from the reference by (its own
        numerical uncertainty as the sd of its results)?"""
        raise NotAvailable(f"{self.name}: no diagnosis of simulated data")

    def suggest_measurements(self, diagnosis) -> list[dict[str, Any]]:
        """The next readings that would best separate a degenerate or ``unexplained``
        diagnosis's rivals, ranked by the expected Δχ² between the fitted rival models (empty
        when the answer is clear-cut)."""
        raise NotAvailable(f"--suggest is not available for {self.name} yet")

    # -- synthetic campaigns --------------------------------------------------------------
    def synthesize(self, seed: int) -> dict[str, str]:
        """A synthetic campaign's files (name -> text), ``synthetic = true`` in its toml."""
        raise NotAvailable(f"no synthetic generator for {self.name} yet")

    def write_blinded(self, outdir: Path, seed: int, hidden_effect: str) -> tuple[Path, Path]:
        """A blinded campaign with a concealed effect and its truth file."""
        raise NotAvailable(f"--hidden-effect is not available for {self.name}")

    # -- figures --------------------------------------------------------------------------
    def campaign_figures(self, measured: xr.Dataset, runs: list, folder: Path, label: str,
                         title: str) -> list[tuple[str, Path]]:
        """Figures of one graded campaign (``runs``: its simulated datasets with scores);
        (caption, png) pairs. Default: none."""
        return []

    def __repr__(self) -> str:
        return f"<protocol {self.name}>"


class ReductionModuleProtocol(Protocol):
    """A protocol whose reduction, sweep and simulated dataset are the functions ``reduce``,
    ``sweep_inputs`` and ``simulated_dataset`` of one module (:attr:`reduction`, the folder's
    ``reduce.py``), so that its class only states what differs."""

    reduction: ClassVar[Any] = None
    """The module holding ``reduce``, ``sweep_inputs`` and ``simulated_dataset``."""

    def reduce(self, campaign) -> xr.Dataset:
        return self.reduction.reduce(campaign)

    def sweep_inputs(self, measured: xr.Dataset) -> pd.DataFrame:
        return self.reduction.sweep_inputs(measured)

    def simulated_dataset(self, inputs: pd.DataFrame, *args: Any, **kwargs: Any) -> xr.Dataset:
        return self.reduction.simulated_dataset(inputs, *args, **kwargs)
