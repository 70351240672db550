"""Diagnosis of a friction solver's own output against the stuck / sliding elastica.

Which physics does a stick-slip solver differ from the reference by? Its Q/P on the campaign's
points are the readings, each with the sd :data:`NUMERICAL_SD` (the friction solvers carry no
Richardson estimate), and the campaign's own layout is kept: its points, loading path, stated
clamp angle and friction coefficient, and where its runs ended by sliding. Unlike measured
readings they have no material, Δy or μ uncertainty: the solver ran at the stated values, so
each sample's log-Γ factor is pinned (prior sd :data:`PINNED_SD`) and the stated μ is exact.
A point the solver did not converge (NaN) is left out. Pairs of effects are not tried (as
for the cantilever's simulated data): a solver's systematic error is one smooth misfit, which
a pair would fit without naming any physics.

As for the cantilever (:func:`physval_data.protocols.cantilever.diagnose.diagnose_simulated`),
an output whose reference fit is adequate at the 1 % level is declared to miss nothing: a
solver inside its numerical sd of the reference is not missing physics, whatever an effect's
ΔBIC says.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import xarray as xr

from physval_data.diagnosis.selection import settle_simulated
from physval_data.protocols.stick_slip.diagnose import StickSlipDiagnosis, diagnose_stick_slip
from physval_data.protocols.stick_slip.readings import stick_slip_data

__all__ = ["NUMERICAL_SD", "PINNED_SD", "diagnose_simulated_stick_slip", "simulated_data"]

NUMERICAL_SD = 1e-3
"""Sd given to every simulated Q/P: half the stuck-Q/P tolerance of the friction convergence
studies (:data:`~physval_data.protocols.stick_slip.convergence.STUCK_PASS_TOLERANCE`, a tenth
of the bundled campaign's typical reading sd), so a solver that passes its study sits within
two sds of the reference. [-]"""

PINNED_SD = 1e-9
"""Prior sd of each sample's log-Γ factor for simulated data (the solver ran at the stated Γ;
a zero sd would leave the factor free in the stick-slip fit). [-]"""


def simulated_data(simulated: xr.Dataset, measured: xr.Dataset,
                   numerical_sd: float = NUMERICAL_SD):
    """The campaign's fit data with a solver's Q/P as the readings.

    Parameters
    ----------
    simulated : xarray.Dataset
        A stick-slip solver's output on the campaign's points (``Q_over_P`` per ``point``).
    measured : xarray.Dataset
        The reduced campaign it ran on.
    numerical_sd : float
        Sd of every simulated Q/P. [-]

    Returns
    -------
    StickSlipData

    Raises
    ------
    ValueError
        If no simulated point is usable (all unconverged or without a resolved normal force).
    """
    readings = measured.copy()
    values = simulated["Q_over_P"].reindex(point=measured["point"]).to_numpy().astype(float)
    readings["Q_over_P"] = (measured["Q_over_P"].dims, values)
    readings["Q_over_P_sd"] = xr.full_like(measured["Q_over_P_sd"], numerical_sd)
    readings["clamp_displacement_over_L_sd"] = xr.zeros_like(
        measured["clamp_displacement_over_L_sd"])
    readings.attrs["setting_friction_coefficient_sd"] = 0.0
    data = stick_slip_data(readings)
    left = int(np.sum(~np.isfinite(values)))
    notes = [*data.notes, f"simulated data: each Q/P with sd {numerical_sd:g}, Γ and μ at their"
             " stated values"] + ([f"{left} unconverged or missing points left out"] if left
                                  else [])
    return dataclasses.replace(data, eta_sd=np.full(len(data.samples), PINNED_SD),
                               notes=notes)


def diagnose_simulated_stick_slip(simulated: xr.Dataset, measured: xr.Dataset,
                                  numerical_sd: float = NUMERICAL_SD) -> StickSlipDiagnosis:
    """Diagnose a stick-slip solver's output against the reference (module docstring).

    Parameters
    ----------
    simulated, measured : xarray.Dataset
        The solver's output and the reduced campaign it ran on.
    numerical_sd : float
        Sd of every simulated Q/P. [-]

    Returns
    -------
    StickSlipDiagnosis
    """
    result = diagnose_stick_slip(measured, data=simulated_data(simulated, measured,
                                                               numerical_sd), pairs=False)
    return settle_simulated(result, f"sd {numerical_sd:g}")
