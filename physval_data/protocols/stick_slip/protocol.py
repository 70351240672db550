"""The Stick-Slip protocol: a strip clamped at an angle is pushed down onto a rough floor; its
tip sticks, then slides once |Q/P| reaches μ (Romero et al. 2021, supplementary section 4.5).

Parts: reduction, sweep and the load-cell readings (:mod:`.reduce`), the stick-slip grade
(:mod:`.grade`), the stuck/sliding elastica reference (:mod:`.reference`), diagnosis
(:mod:`.diagnose`, catalogue :mod:`.effects`), synthetic campaigns (:mod:`.synth`), the
convergence study (:mod:`.convergence`) and figures (:mod:`.figures`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from physval_data.protocols.contract import ReductionModuleProtocol
from physval_data.protocols.stick_slip import grade as _grade
from physval_data.protocols.stick_slip import reduce as _reduce

__all__ = ["StickSlipProtocol"]


class StickSlipProtocol(ReductionModuleProtocol):
    """``stick_slip``: Q/P against the clamp displacement Δy/L, stuck then sliding."""

    name = "stick_slip"
    simulated_diagnosis_defaults_only = True  # 5-10 s of CPU each (26 report variants)
    title = "Stick-Slip"
    order = 40
    convergence_axes = ("time step [s] or elements [-] (as the legend)", "max |error| of Q/P  [-]")
    convergence_note = ("Stick-slip studies (the friction solvers): max |error| of Q/P against the"
                        " stuck elastica of the seed's PET strip clamped at 85°, Δy/L = 0.05 …"
                        " 0.20; a time step refines downwards; an unconverged point counts as an"
                        " infinite error.")
    reduction = _reduce
    measurement_columns = _reduce.MEASUREMENT_COLUMNS
    settings = _reduce.SETTINGS
    observables = _reduce.OBSERVABLES
    scored_observable = _reduce.SCORED_OBSERVABLE
    grade_rule_version = _grade.GRADE_RULE_VERSION

    def grade(self, measured: xr.Dataset, simulated: xr.Dataset, *,
              seed: int = 0) -> xr.Dataset:
        return _grade.grade_stick_slip(measured, simulated, seed=seed)

    def model_sensitivity(self, measured: xr.Dataset, name: str) -> np.ndarray:
        return _grade.model_sensitivity(measured, name)

    def input_uncertainty_parts(self, measured: xr.Dataset, name: str):
        return _grade.input_uncertainty_parts(measured, name)

    def diagnose(self, measured: xr.Dataset):
        from physval_data.protocols.stick_slip.diagnose import diagnose_stick_slip

        return diagnose_stick_slip(measured)

    def diagnose_simulated(self, simulated: xr.Dataset, measured: xr.Dataset | None = None):
        """A friction solver's Q/P against the stuck / sliding elastica on the campaign's own
        points (:mod:`physval_data.protocols.stick_slip.simulated`)."""
        from physval_data.protocols.stick_slip.simulated import diagnose_simulated_stick_slip

        if measured is None:
            raise ValueError("a stick-slip solver's output is diagnosed on its campaign: "
                             "give the measured dataset")
        return diagnose_simulated_stick_slip(simulated, measured)

    def suggest_measurements(self, diagnosis) -> list[dict[str, Any]]:
        """Clamp displacements per sample on a fresh descent, by the expected Δχ² between the
        fitted rivals' predicted Q/P
        (:func:`physval_data.protocols.stick_slip.suggest.suggest_measurements`)."""
        from physval_data.protocols.stick_slip.suggest import suggest_measurements

        return suggest_measurements(diagnosis)

    def convergence_study(self, solver, resolutions: list) -> xr.Dataset:
        """Stuck Q/P against the stuck elastica over the solver's ``convergence_key`` values
        (:func:`physval_data.protocols.stick_slip.convergence.stick_slip_convergence_study`)."""
        from physval_data.protocols.stick_slip.convergence import stick_slip_convergence_study

        key = solver.convergence_key or solver.resolution
        return stick_slip_convergence_study(solver, list(resolutions), key=key)

    def synthesize(self, seed: int) -> dict[str, str]:
        from physval_data.protocols.stick_slip.synth import stick_slip_campaign

        return stick_slip_campaign(seed)

    def campaign_figures(self, measured: xr.Dataset, runs: list, folder: Path, label: str,
                         title: str) -> list[tuple[str, Path]]:
        from physval_data.protocols.stick_slip.figures import campaign_figures

        return campaign_figures(measured, runs, folder, label, title)
