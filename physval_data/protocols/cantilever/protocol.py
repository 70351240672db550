"""The Cantilever protocol: a strip or rod clamped horizontally sags under its own weight
(Romero et al. 2021, supplementary section 4.2); H and W of the free end against Γ.

Parts: reduction and sweep (:mod:`.reduce`), reference elastica
(:mod:`physval_data.reference.elastica`, shared with Stick-Slip), grade by the shared curve
rule on H/W, diagnosis (:mod:`.diagnose` with its catalogue :mod:`.effects`), a solver as the
model (:mod:`.against_solver`), synthetic and blinded campaigns (:mod:`.synth`, :mod:`.blinded`),
figures (:mod:`.figures`). Heavy parts are imported when first used, so that reading a campaign
does not load the diagnosis.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from physval_data.protocols.cantilever import reduce as _reduce
from physval_data.protocols.contract import ReductionModuleProtocol

__all__ = ["CantileverProtocol"]


class CantileverProtocol(ReductionModuleProtocol):
    """``cantilever``: H/L, W/L and H/W of a self-weighted clamped strip against Γ."""

    name = "cantilever"
    title = "Cantilever"
    order = 10
    convergence_axes = ("resolution (elements / vertices)  [-]", "max |error| of H/L, W/L  [-]")
    reduction = _reduce
    measurement_columns = _reduce.MEASUREMENT_COLUMNS
    observables = _reduce.OBSERVABLES
    scored_observable = _reduce.SCORED_OBSERVABLE
    solver_as_model = True
    outside_result_columns = _reduce.OUTSIDE_RESULT_COLUMNS
    outside_instructions = _reduce.OUTSIDE_INSTRUCTIONS

    def model_sensitivity(self, measured: xr.Dataset, name: str) -> np.ndarray:
        return _reduce.model_sensitivity(measured, name)

    def input_uncertainty_parts(self, measured: xr.Dataset, name: str):
        return _reduce.input_uncertainty_parts(measured, name)

    def reference_rows(self, options: dict[str, Any]) -> list[dict[str, Any]]:
        """The master curve at ``options["gamma"]`` (comma-separated Γ values)."""
        from physval_data.reference.elastica import master_curve

        gammas = [float(g) for g in str(options.get("gamma") or "").split(",") if g.strip()]
        solution = master_curve(gammas)
        return [{"gamma": g, "H_over_L": float(h), "W_over_L": float(w), "H_over_W": float(r)}
                for g, h, w, r in zip(gammas, solution.H_over_L, solution.W_over_L,
                                      solution.H_over_W, strict=True)]

    def format_reference(self, rows: list[dict[str, Any]]) -> str:
        lines = [f"{'gamma':>12} {'H/L':>14} {'W/L':>14} {'H/W':>14}"]
        lines += [f"{r['gamma']:>12g} {r['H_over_L']:>14.10f} {r['W_over_L']:>14.10f}"
                  f" {r['H_over_W']:>14.10f}" for r in rows]
        return "\n".join(lines)

    def diagnose(self, measured: xr.Dataset):
        from physval_data.protocols.cantilever.data import data_from_measured
        from physval_data.protocols.cantilever.diagnose import diagnose_data

        return diagnose_data(data_from_measured(measured))

    def diagnose_against_solver(self, measured: xr.Dataset, solver_name: str,
                                variant: dict[str, Any]):
        from physval_data.protocols.cantilever.against_solver import (
            diagnose_against_cantilever_solver,
        )

        return diagnose_against_cantilever_solver(measured, solver_name, variant)

    def diagnose_simulated(self, simulated: xr.Dataset, measured: xr.Dataset | None = None):
        from physval_data.protocols.cantilever.diagnose import diagnose_simulated

        return diagnose_simulated(simulated, measured, numerical_sd=None)

    def convergence_study(self, solver, resolutions: list[int]) -> xr.Dataset:
        """Error of H/L and W/L against the master curve per resolution
        (:func:`physval_data.protocols.cantilever.convergence.convergence_study`)."""
        from physval_data.protocols.cantilever.convergence import convergence_study

        return convergence_study(solver, resolutions)

    def suggest_measurements(self, diagnosis) -> list[dict[str, Any]]:
        """Free lengths (0.5–2.5× the read range, per sample)
        (:func:`physval_data.protocols.cantilever.suggest.suggest_measurements`)."""
        from physval_data.protocols.cantilever.suggest import suggest_measurements

        return suggest_measurements(diagnosis)

    def synthesize(self, seed: int) -> dict[str, str]:
        from physval_data.protocols.cantilever.synth import cantilever_campaign

        return cantilever_campaign(seed)

    def write_blinded(self, outdir: Path, seed: int, hidden_effect: str) -> tuple[Path, Path]:
        from physval_data.errors import PhysvalError
        from physval_data.protocols.cantilever.blinded import (
            HIDDEN_EFFECTS,
            write_blinded_campaign,
        )

        if hidden_effect not in (*HIDDEN_EFFECTS, "random"):
            raise PhysvalError(f"--hidden-effect {hidden_effect!r}: one of random,"
                               f" {', '.join(HIDDEN_EFFECTS)}")
        return write_blinded_campaign(outdir, seed, hidden_effect)

    def campaign_figures(self, measured: xr.Dataset, runs: list, folder: Path, label: str,
                         title: str) -> list[tuple[str, Path]]:
        from physval_data.protocols.cantilever.figures import cantilever_figure

        if not runs:
            return []
        written = cantilever_figure(measured, [(r.simulated, r.score) for r in runs],
                                    folder / f"cantilever-{label}", title=f"{label}: {title}")
        return [(f"Cantilever, campaign {label} ({title}): H/W against Γ, one panel per"
                 " solver variant", written[0])]
