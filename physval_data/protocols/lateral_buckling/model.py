"""The lateral-buckling data model and the model of its readings.

:class:`LateralData` is what the diagnosis fits (read from a reduced campaign by
:func:`lateral_data`); :class:`LateralModel` gives the lateral displacement / L of every
reading as a function of the per-sample log-Γ* factors and the clamp misalignment, by running
the reference 3D rod (or any solver with the registry's ``run``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import xarray as xr

from physval_data.errors import ConvergenceError

__all__ = ["OBSERVABLE", "SOLVER", "LateralData", "LateralModel", "lateral_data"]

SOLVER = "kirchhoff-rod-3d"
"""Registry name of the model."""

OBSERVABLE = "lateral_displacement_over_L"


@dataclass(frozen=True)
class LateralData:
    """What a lateral-buckling diagnosis fits.

    Attributes
    ----------
    inputs : pandas.DataFrame
        Solver inputs of :func:`physval_data.protocols.lateral_buckling.reduce.sweep_inputs`.
    samples : tuple of str
        Sample identifiers.
    sample_index : numpy.ndarray
        Index into ``samples`` per point. [-]
    length : numpy.ndarray
        Measured free length per point. [m]
    tilt : numpy.ndarray
        Clamp tilt from the vertical per point. [rad]
    y : numpy.ndarray
        Observed lateral displacement / L per reading, as compared with the model: its
        magnitude for the ``isolated`` readings. [-]
    y_sd : numpy.ndarray
        Its reading sd (length part of the reduction included). [-]
    tilt_sd : numpy.ndarray
        Stated tilt sd per point. [rad]
    rel_length_sd : numpy.ndarray
        σ_L / L per point. [-]
    eta_sd : numpy.ndarray
        Prior sd of the log-Γ* factor per sample. [-]
    isolated : numpy.ndarray
        Readings of a length with no tilt sweep (tilt 0 only). Past the threshold the side a
        strip buckles to is not set by the history there (nor, for the perfect strip, by the
        model), so they are compared as |d| with |model|. [-]
    notes : list of str
        Remarks on how the data were read.
    """

    inputs: pd.DataFrame
    samples: tuple[str, ...]
    sample_index: np.ndarray
    length: np.ndarray
    tilt: np.ndarray
    y: np.ndarray
    y_sd: np.ndarray
    tilt_sd: np.ndarray
    rel_length_sd: np.ndarray
    eta_sd: np.ndarray
    isolated: np.ndarray
    notes: list[str] = field(default_factory=list)

    @property
    def n_points(self) -> int:
        """Number of readings."""
        return int(self.y.size)


def _gamma_star_log_sd(rows: pd.DataFrame) -> float:
    """sd of ln Γ* from the stated material sds (Γ* ∝ ρ (1 − ν²) / (E h²) at fixed L). [-]"""
    first = rows.iloc[0]
    var = 0.0
    for name, coeff in (("density", 1.0), ("young_modulus", -1.0), ("thickness", -2.0)):
        value, sd = float(first[name]), float(first.get(name + "_sd", 0.0) or 0.0)
        if np.isfinite(value) and value != 0.0 and np.isfinite(sd):
            var += (coeff * sd / value) ** 2
    nu, nu_sd = float(first["poisson_ratio"]), float(first.get("poisson_ratio_sd", 0.0) or 0.0)
    if np.isfinite(nu_sd):
        var += (2 * nu / (1 - nu**2) * nu_sd) ** 2
    return float(np.sqrt(var))


def unswept_readings(sample_index: np.ndarray, length: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """Readings of a length with no tilt sweep (tilt 0 only): the solver solves them afresh."""
    out = np.zeros(length.size, dtype=bool)
    for k in np.unique(sample_index):
        mine = sample_index == k
        for value in np.unique(length[mine]):
            members = mine & np.isclose(length, value)
            if np.all(np.isclose(tilt[members], 0.0, atol=1e-9)):
                out |= members
    return out


def lateral_data(measured: xr.Dataset) -> LateralData:
    """Read a reduced lateral-buckling dataset into the fit's data model.

    Parameters
    ----------
    measured : xarray.Dataset
        Output of :func:`physval_data.protocols.reduce_campaign` (``lateral_buckling``).

    Returns
    -------
    LateralData

    Raises
    ------
    ValueError
        If the dataset is not a lateral-buckling one, has no tilts, or no positive sds.
    """
    from physval_data.protocols.lateral_buckling.reduce import sweep_inputs

    if measured.attrs.get("protocol") != "lateral_buckling":
        raise ValueError("lateral_data needs a lateral_buckling dataset")
    if "tilt" not in measured:
        raise ValueError("the campaign has no tilt column")
    inputs = sweep_inputs(measured).reset_index(drop=True)
    samples = tuple(dict.fromkeys(inputs["sample_id"].astype(str)))
    index = np.array([samples.index(s) for s in inputs["sample_id"].astype(str)])
    y = measured[OBSERVABLE].to_numpy().astype(float)
    y_sd = measured[OBSERVABLE + "_sd"].to_numpy().astype(float)
    if not np.all(np.isfinite(y_sd) & (y_sd > 0)):
        raise ValueError("every lateral displacement needs a positive sd")
    notes = []
    tilt_sd = (measured["tilt_sd"].to_numpy().astype(float) if "tilt_sd" in measured
               else np.zeros_like(y))
    if "tilt_sd" not in measured:
        notes.append("no tilt sd stated: tilt readings taken as exact")
    length = inputs["length"].to_numpy(dtype=float)
    length_sd = inputs["length_sd"].to_numpy(dtype=float)
    eta_sd = np.array([_gamma_star_log_sd(inputs[inputs["sample_id"] == s]) for s in samples])
    tilt = inputs["tilt"].to_numpy(dtype=float)
    isolated = unswept_readings(index, length, tilt)
    if isolated.any():
        notes.append(f"{int(isolated.sum())} tilt-0 readings without a tilt sweep compared as "
                     "|d| with |model| (the side a buckled strip takes is not set there)")
    y = np.where(isolated, np.abs(y), y)
    return LateralData(inputs=inputs, samples=samples, sample_index=index, length=length,
                       tilt=tilt, y=y, y_sd=y_sd, isolated=isolated,
                       tilt_sd=np.nan_to_num(tilt_sd),
                       rel_length_sd=np.nan_to_num(length_sd / length), eta_sd=eta_sd,
                       notes=notes)


class LateralModel:
    """The lateral displacement / L of every reading, as a function of (η per sample, m).

    Parameters
    ----------
    data : LateralData
        The campaign.
    solver : object, optional
        Anything with ``run(protocol, inputs, **variant)`` returning a simulated dataset with
        ``lateral_displacement_over_L`` (default: the reference 3D rod,
        :class:`~physval_data.reference.rod3d_model.Rod3DReference`).
    variant : dict, optional
        Further variant values of the solver (``n_elements``, ``model``).
    """

    def __init__(self, data: LateralData, solver=None, variant: dict | None = None):
        from physval_data.reference.rod3d_model import Rod3DReference

        if solver is None:
            solver = Rod3DReference()
        self.data = data
        self.solver = solver
        self.variant = dict(variant or {})
        self.evaluations = 0
        self.seconds = 0.0
        self._cache: dict[tuple, np.ndarray] = {}
        self.sweeps = None
        """:class:`~physval_data.protocols.lateral_buckling.rod_sweeps.RodSweeps` when the
        solver is the reference 3D rod (its ``run`` unchanged): the readings only, solves
        reused; else None (the solver's ``run`` on every evaluation)."""
        if (isinstance(solver, Rod3DReference)
                and type(solver)._run_lateral is Rod3DReference._run_lateral):
            from physval_data.protocols.lateral_buckling.rod_sweeps import RodSweeps

            resolved = solver.resolve_variant(self.variant)
            self.sweeps = RodSweeps(resolved["n_elements"], resolved["model"])

    def inputs(self, eta: np.ndarray) -> pd.DataFrame:
        """Solver inputs with Γ* scaled by exp(η) per sample (through the density)."""
        factor = np.exp(np.asarray(eta, dtype=float))[self.data.sample_index]
        rows = self.data.inputs.copy()
        for name in ("density", "mass_per_length", "gamma_star"):
            rows[name] = rows[name].to_numpy(dtype=float) * factor
        return rows

    def __call__(self, eta: np.ndarray, misalignment: float, effect=None,
                 value: float = 0.0, applied: tuple = ()) -> np.ndarray:
        """Model d/L per reading.

        Parameters
        ----------
        eta : numpy.ndarray
            log-Γ* factor per sample. [-]
        misalignment : float
            Clamp misalignment. [deg]
        effect : LateralEffect, optional
            A catalogued effect with an ``apply`` on the solver inputs
            (:class:`~physval_data.protocols.lateral_buckling.catalogue.LateralEffect`).
        value : float
            Its parameter. [its units]
        applied : tuple of (LateralEffect, float)
            Further effects with their values, applied in turn before ``effect`` (the other
            members of a pair, held). [their units]

        Returns
        -------
        numpy.ndarray
            Lateral displacement / L per reading. [-]

        Raises
        ------
        ConvergenceError
            If the solver did not converge at some reading.
        ValueError
            If the effect makes a numeric solver input non-finite.
        """
        eta = np.atleast_1d(np.asarray(eta, dtype=float))
        key = (tuple(np.round(eta, 12)), round(float(misalignment), 12),
               None if effect is None else effect.name, round(float(value), 12),
               tuple((e.name, round(float(v), 12)) for e, v in applied))
        if key in self._cache:
            return self._cache[key]
        rows = self.inputs(eta)
        for held, held_value in applied:
            rows = _applied(held, rows, float(held_value))
        if effect is not None:
            rows = _applied(effect, rows, float(value))
        start = time.perf_counter()
        if self.sweeps is not None:
            values = self.sweeps(rows, float(misalignment))
            messages = ""
        else:
            sim = self.solver.run("lateral_buckling", rows,
                                  misalignment=float(misalignment), **self.variant)
            values = sim[OBSERVABLE].to_numpy().astype(float)
            messages = sim.attrs.get("convergence_messages", "")
        self.seconds += time.perf_counter() - start
        self.evaluations += 1
        values = np.where(self.data.isolated, np.abs(values), values)
        if not np.all(np.isfinite(values)):
            raise ConvergenceError(
                f"{SOLVER} did not converge at misalignment {misalignment:.4g} deg: {messages}")
        self._cache[key] = values
        return values


def _applied(effect, rows: pd.DataFrame, value: float) -> pd.DataFrame:
    """The solver inputs with a catalogued effect applied (its ``apply``), checked finite."""
    out = effect.apply(rows.copy(), value)
    before = rows.select_dtypes("number")
    if not isinstance(out, pd.DataFrame) or len(out) != len(rows) \
            or not set(before.columns) <= set(out.columns):
        raise ValueError("its apply must return the solver inputs (a DataFrame of the same rows)")
    was = np.isfinite(before.to_numpy(dtype=float))
    now = np.isfinite(out[before.columns].to_numpy(dtype=float))
    if np.any(was & ~now):
        raise ValueError(f"its solver inputs are not finite at {value:.4g} {effect.units}")
    return out
