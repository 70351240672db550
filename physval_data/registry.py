"""The solver registry: one base class, filled by built-ins and the ``physval.solvers`` group.

A solver subclasses :class:`Solver` and is registered through the entry-point group
``physval.solvers`` (``name = "module:Class"``). The built-in ones in the top-level ``solvers``
package are registered the same way by physval's own ``pyproject.toml``: the core never imports
them by name.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any, ClassVar

import pandas as pd
import xarray as xr

from physval_data.errors import UnknownSolverError

ENTRY_POINT_GROUP = "physval.solvers"

REPORT_VARIANTS = ("all", "default")
"""Allowed values of :attr:`Solver.report_variants`."""


@dataclass(frozen=True)
class Variant:
    """One variant parameter of a solver.

    Attributes
    ----------
    default : object
        Value used when the user gives none.
    values : tuple
        The values a full sweep (``physval report``) runs; any value of the same type is
        accepted on the command line unless ``choices`` restricts it.
    choices : tuple
        Allowed values (empty: any value of the default's type).
    description : str
        What the parameter means, with units.
    """

    default: Any
    values: tuple = ()
    choices: tuple = ()
    description: str = ""

    def parse(self, name: str, text: Any, solver: str = "") -> Any:
        """Convert a command-line value to the default's type, checking the choices; an error
        names the variant (and ``solver`` when given)."""
        kind = type(self.default)
        where = f"variant {name}={text!r}" + (f" of {solver}" if solver else "")
        try:
            value = kind(text) if not isinstance(text, kind) else text
        except (TypeError, ValueError) as exc:
            raise UnknownSolverError(f"{where}: expected a {kind.__name__}") from exc
        if self.choices and value not in self.choices:
            raise UnknownSolverError(
                f"{where}: must be one of {', '.join(map(str, self.choices))}")
        return value


@dataclass(frozen=True)
class SolverInfo:
    """What Table 1 of the seed says of a code: how it takes parameters and solves."""

    parameters: str = "dimensional"
    time: str = "static"
    adaptive: bool = False
    reference: str = ""
    seed_codes: tuple[tuple[str, Mapping[str, Any]], ...] = ()
    """Codes of the seed's Table 1 this solver stands for, each with the (partial) variant that
    does: ``(("Arcsim", {"bending": "arcsim"}),)``. Read by the report's seed-codes table
    (:mod:`physval_data.report.seed_codes`)."""


class Solver:
    """Base class of every simulator physval can run.

    Subclasses set ``name``, ``protocols``, ``variants``, ``info`` and implement :meth:`run`,
    which takes the physical cases of a protocol's sweep (SI, one row per case) and returns a
    simulated dataset on the same ``point`` grid.
    """

    name: ClassVar[str] = ""
    protocols: ClassVar[tuple[str, ...]] = ()
    variants: ClassVar[dict[str, Variant]] = {}
    info: ClassVar[SolverInfo] = SolverInfo()
    description: ClassVar[str] = ""
    convergence_resolutions: ClassVar[tuple[float, ...]] = ()
    """Values of the solver's convergence study in the main job, coarse to fine (empty:
    none): of :attr:`convergence_key`."""
    convergence_key: ClassVar[str | None] = None
    """The variant the study refines (default: ``resolution``). A solver that has no
    Richardson resolution (``resolution = None``: the friction solvers, whose time step is a
    variant) names it here, e.g. ``"time_step"``."""
    in_report: ClassVar[bool] = True
    """Whether ``physval report`` runs this solver without being asked (a solver too slow for
    the default sweep sets False and says why in ``not_in_report_reason``)."""
    report_variants: ClassVar[str] = "all"
    """Which of its variants the default ``physval report`` runs, when ``in_report``: ``"all"``
    (every one-at-a-time variant of :meth:`sweep_variants`) or ``"default"`` (only the default
    variant: a solver whose default sweep of the bundled campaigns fits the report's budget,
    ≤ 2 min of CPU, but whose full sweep does not; it says why in ``not_in_report_reason``).
    ``physval report --include NAME``, or naming the solver in an explicit solver list, runs
    all its variants either way (:meth:`report_sweep`)."""
    not_in_report_reason: ClassVar[str] = ""
    """Why the solver (``in_report = False``) or its non-default variants
    (``report_variants = "default"``) are left out of the default report, with the measured
    cost."""

    def resolve_variant(self, given: dict[str, Any] | None = None) -> dict[str, Any]:
        """Complete a (possibly partial) variant with defaults, checking names and values."""
        given = dict(given or {})
        unknown = set(given) - set(self.variants)
        if unknown:
            raise UnknownSolverError(
                f"solver {self.name} has no variant parameter {', '.join(sorted(unknown))};"
                f" known: {', '.join(self.variants) or 'none'}")
        return {
            key: spec.parse(key, given[key], self.name) if key in given else spec.default
            for key, spec in self.variants.items()
        }

    ignored_variants: ClassVar[dict[str, tuple[str, ...]]] = {}
    """Per protocol, the variant parameters its run does not read (their one-at-a-time values
    are not swept there: they would be the default under another label)."""

    def sweep_variants(self, protocol: str | None = None) -> list[dict[str, Any]]:
        """The variants of a full sweep: the default, then each listed value of each
        parameter with the others at their defaults (one-at-a-time, as the seed's figures);
        on ``protocol``, not those of its :attr:`ignored_variants`. ``physval report`` runs
        them all or the default only (:meth:`report_sweep`)."""
        base = self.resolve_variant()
        out = [base]
        ignored = self.ignored_variants.get(protocol, ()) if protocol else ()
        for key, spec in self.variants.items():
            if key in ignored:
                continue
            for value in spec.values:
                candidate = dict(base, **{key: value})
                if candidate not in out:
                    out.append(candidate)
        return out

    def report_sweep(self, protocol: str, *, full: bool = False) -> list[dict[str, Any]]:
        """The variants ``physval report`` runs on ``protocol``: all of :meth:`sweep_variants`
        when ``full`` (the solver was asked for by name: ``--include`` or a solver list) or
        when :attr:`report_variants` is ``"all"``; else only the default variant (the first).

        Raises
        ------
        UnknownSolverError
            :attr:`report_variants` is neither ``"all"`` nor ``"default"``.
        """
        if self.report_variants not in REPORT_VARIANTS:
            raise UnknownSolverError(
                f"solver {self.name}: report_variants={self.report_variants!r}: must be one of"
                f" {', '.join(REPORT_VARIANTS)}")
        variants = self.sweep_variants(protocol)
        return variants if full or self.report_variants == "all" else variants[:1]

    def applicable(self, protocol: str, inputs: pd.DataFrame) -> pd.Series:
        """Which cases this solver can simulate at all (default: every case). Points it cannot
        (a plate code given a circular rod) are marked not applicable and left out of grades,
        which is different from a case that did not converge."""
        return pd.Series(True, index=inputs.index)

    def run(self, protocol: str, inputs: pd.DataFrame, **variant: Any) -> xr.Dataset:
        """Simulate every case of ``inputs``; return the simulated dataset."""
        raise NotImplementedError


@dataclass
class Registry:
    """Solvers by name, loaded once from the entry-point group."""

    solvers: dict[str, type[Solver]] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)

    @classmethod
    def load(cls) -> Registry:
        """Load every solver of the ``physval.solvers`` entry-point group."""
        registry = cls()
        for point in entry_points(group=ENTRY_POINT_GROUP):
            try:
                solver = point.load()
            except Exception as exc:  # an optional extra that is not installed, a broken plugin
                registry.errors[point.name] = f"{type(exc).__name__}: {exc}"
                continue
            if not (isinstance(solver, type) and issubclass(solver, Solver)):
                registry.errors[point.name] = "not a physval_data.registry.Solver subclass"
                continue
            if solver.report_variants not in REPORT_VARIANTS:
                registry.errors[point.name] = (
                    f"report_variants={solver.report_variants!r}: must be one of"
                    f" {', '.join(REPORT_VARIANTS)}")
                continue
            registry.solvers[point.name] = solver
        return registry

    def get(self, name: str) -> Solver:
        """An instance of the named solver; UnknownSolverError names the known ones."""
        if name in self.solvers:
            return self.solvers[name]()
        hint = f" (failed to load: {self.errors[name]})" if name in self.errors else ""
        raise UnknownSolverError(
            f"unknown solver {name!r}{hint}; known: {', '.join(sorted(self.solvers)) or 'none'}")

    def is_default(self, name: str, variant: dict[str, Any]) -> bool:
        """Whether a stored variant is a registered solver's default (False for any other
        solver, and for a plug-in whose defaults cannot be resolved)."""
        cls = self.solvers.get(name)
        if cls is None:
            return False
        try:
            return cls().resolve_variant() == dict(variant)
        except Exception:  # noqa: BLE001 - a broken plug-in must not break its callers
            return False

    def stale_variant(self, name: str, variant: dict[str, Any]) -> bool:
        """Whether a stored variant of a registered solver names other parameters than the
        solver has now (results of an earlier version of it); False for any other solver."""
        cls = self.solvers.get(name)
        return cls is not None and set(variant) != set(cls.variants)

    def for_protocol(self, protocol: str) -> list[Solver]:
        """Instances of every solver that runs a protocol, by name."""
        return [self.solvers[n]() for n in sorted(self.solvers)
                if protocol in self.solvers[n].protocols]


_REGISTRY: Registry | None = None


def registry() -> Registry:
    """The process-wide registry (loaded on first use)."""
    global _REGISTRY
    if _REGISTRY is None:
        _REGISTRY = Registry.load()
    return _REGISTRY
