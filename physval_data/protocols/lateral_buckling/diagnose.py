"""Lateral-buckling missing-physics diagnosis: the clamp ``imperfection`` (seed, section 5).

The model is the core's reference 3D rod
(:class:`~physval_data.reference.rod3d_model.Rod3DReference`, registered as the solver
``kirchhoff-rod-3d`` too): its ``run("lateral_buckling", inputs, misalignment=deg)`` gives the
lateral displacement of the free end for every (length, tilt) of the campaign, the tilts
visited from 90 deg down as the experiment turns the clamp.

Catalogue
---------
``imperfection`` — a clamp misalignment ``m`` about the clamp axis [deg], common to the
campaign: every reading is solved at the tilt ``α + m``. Positive ``m`` leans the strip to the
side the tilt leans it (the solver's positive lateral displacement). It turns the tilt-0
pitchfork into an imperfect bifurcation: below the threshold the strip already deflects
sideways at ``α = 0``, and near it the small-α part of the curve is lifted. The prior range is
``|m| ≤ 5 deg``. An initial twist of the strip acts alike (not fitted separately: see
:data:`IMPERFECTION_NOTE`).

Fit
---
Nuisances: one log-Γ* factor ``η`` per sample (``Γ* ∝ ρ (1 − ν²) L³ / (E h²)``), Gaussian prior
of sd from the stated sds of ρ, E, h and ν. The ``none`` fit minimises over ``η`` only (a coarse
scan then Gauss–Newton with a finite-difference slope; the samples are independent, so one
solver run serves every sample's ``η``). ``imperfection`` is fitted by a 1-D bounded Brent
minimisation over ``m`` of the profile χ²(m) (``η`` re-fitted by Gauss–Newton at each ``m``,
warm-started), after a coarse grid brackets the minimum; its sd comes from the curvature of
the profile (three-point), inflated by ``sqrt(χ²/dof)`` when above 1.

Noise: reading sd of ``d/L`` (with the length part of the reduction) plus the stated tilt and
length sds propagated through the model: ``|y(α+σ_α) − y(α−σ_α)| / 2`` and the same for
``η ± 3 σ_L/L``, evaluated once at the reference fit and kept for every candidate (the same
likelihood for all, so that ΔBIC compares like with like).

Selection as for the cantilever (:mod:`physval_data.diagnosis.selection`):
``ΔBIC = Δχ² − ln n`` over ``none``; ``imperfection`` is declared above
:data:`~physval_data.diagnosis.selection.DETECTION_THRESHOLD` = 6.

Modules: the catalogue in :mod:`~physval_data.protocols.lateral_buckling.catalogue`, the data
and the model of the readings in :mod:`~physval_data.protocols.lateral_buckling.model`, the
fits in :mod:`~physval_data.protocols.lateral_buckling.fit`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from physval_data.diagnosis.result import Diagnosis
from physval_data.diagnosis.selection import (
    OUTSIDE_CATALOGUE,
    chi2_adequacy,
    marginal_note,
    settle_open_world,
)
from physval_data.protocols.lateral_buckling.catalogue import (
    IMPERFECTION_NOTE,
    LateralEffect,
    effect_spec,
    registered_effects,
)
from physval_data.protocols.lateral_buckling.fit import (
    fit_effect,
    fit_imperfection,
    fit_reference,
    noise_sd,
)
from physval_data.protocols.lateral_buckling.locate import locate_lateral
from physval_data.protocols.lateral_buckling.model import LateralData, LateralModel, lateral_data

__all__ = ["LateralDiagnosis", "diagnose_lateral"]

# --- the diagnosis -------------------------------------------------------------------------------


@dataclass(kw_only=True)
class LateralDiagnosis(Diagnosis):
    """Outcome of a lateral-buckling diagnosis (same JSON contract as the cantilever's).

    Attributes
    ----------
    protocol : str
        ``"lateral_buckling"``.
    mismatch : bool
        Whether an effect was declared.
    effect : str
        The declared effect (``"imperfection"``, ``"rigidity_scale"``), ``"none"`` or
        ``"unexplained"``.
    parameters : dict
        ``{"imperfection": {value, sd, units}}`` when declared (degrees).
    located : list of LateralLocated
        Systematic ranges of the reference fit's residuals.
    fit_before, fit_after : FitResult
        The reference with nuisances and the declared effect's fit.
    fits : dict
        Every candidate's fit (``none``, ``imperfection``).
    candidates : list of tuple
        (effect, ΔBIC over none), best first.
    profile : list of tuple
        (m [deg], χ²) of the imperfection's profile.
    data : LateralData
        What was fitted.
    noise : numpy.ndarray
        Total sd per reading used by every fit. [-]
    seconds : float
        Wall time of the diagnosis. [s]
    evaluations : int
        Solver runs.
    model : LateralModel or None
        The model fitted (its solver predicts proposed readings, ``--suggest``).
    notes : list of str
        Caveats.
    """

    profile: list[tuple[float, float]]
    noise: np.ndarray
    seconds: float
    evaluations: int
    model: LateralModel | None = None

    def extra_keys(self) -> dict:
        """What ``to_dict(extras=True)`` adds here: the misalignment profile and timing."""
        out = {}
        out["profile"] = [{"imperfection_deg": m, "chi2": c} for m, c in self.profile]
        out["seconds"] = self.seconds
        out["solver_runs"] = self.evaluations
        return out

    def format(self) -> str:
        """A human-readable summary."""
        from physval_data.protocols.lateral_buckling.suggest import format_suggestions

        d = self.data
        lines = [f"lateral-buckling diagnosis ({d.n_points} readings, {len(d.samples)} samples,"
                 f" {self.evaluations} solver runs, {self.seconds:.0f} s)",
                 f"  perfect strip + material nuisances: chi2/dof = "
                 f"{self.fit_before.chi2_per_dof:.3g}"]
        lines += self.verdict_lines()
        for name, p in self.parameters.items():
            lines.append(f"  {name} = {p['value']:.3g} ± {p['sd']:.2g} {p['units']}")
        if self.degenerate_with:
            lines.append("  degenerate with: " + ", ".join(self.degenerate_with))
        if self.mismatch:
            lines.append(f"  after: chi2/dof = {self.fit_after.chi2_per_dof:.3g}")
        lines.append("  candidates (ΔBIC over none): " + ", ".join(
            f"{name} {delta:+.1f}" for name, delta in self.candidates))
        lines += format_suggestions(self)
        for loc in self.located:
            where = (f"L = {loc.length * 100:.1f} cm, tilt {loc.start:.3g}–{loc.stop:.3g} deg"
                     if loc.variable == "tilt" else
                     f"tilt 0, L {loc.start * 100:.1f}–{loc.stop * 100:.1f} cm")
            lines.append(f"  located: {loc.sample} {where} ({loc.points} readings, mean z "
                         f"{loc.mean_z:+.2f})")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def plot(self, path: str | Path) -> Path:
        """Before/after figure: d/L against tilt per length with both fits, and residuals
        (:func:`physval_data.protocols.lateral_buckling.plot.plot_lateral`)."""
        from physval_data.protocols.lateral_buckling.plot import plot_lateral

        return plot_lateral(self, path)


def diagnose_lateral(measured: xr.Dataset, solver=None, variant: dict | None = None,
                     model_factory: Callable[[LateralData], LateralModel] | None = None,
                     propagate_inputs: bool = True) -> LateralDiagnosis:
    """Diagnose a reduced lateral-buckling campaign against the perfect 3D rod strip.

    Parameters
    ----------
    measured : xarray.Dataset
        Output of :func:`physval_data.protocols.reduce_campaign` (``lateral_buckling``), with
        a ``tilt`` per reading.
    solver : object, optional
        The model (default: the reference 3D rod,
        :class:`~physval_data.reference.rod3d_model.Rod3DReference`); anything with the
        registry's ``run(protocol, inputs, **variant)`` (``misalignment`` in degrees).
    variant : dict, optional
        Further solver variant values (``n_elements``, ``model``).
    model_factory : callable, optional
        Builds the :class:`LateralModel` (tests).
    propagate_inputs : bool
        Add the stated tilt and length sds through the model to the reading sds (default);
        False fits with the reading sds alone (tilts and lengths taken as exact).

    Returns
    -------
    LateralDiagnosis

    Raises
    ------
    ValueError
        If the dataset is not a lateral-buckling one with tilts and sds.
    ConvergenceError
        If the perfect strip cannot be solved at the campaign's readings.
    """
    from physval_data.diagnosis.selection import CRITERION, select_by_bic

    start = time.perf_counter()
    data = lateral_data(measured)
    model = (model_factory(data) if model_factory is not None
             else LateralModel(data, solver, variant))
    first = fit_reference(model, data.y_sd, iterations=3)
    if propagate_inputs:
        noise = noise_sd(model, first.eta)
        none = fit_reference(model, noise, iterations=2, eta0=first.eta)
    else:
        noise, none = data.y_sd, first
    fits, profile, left_out = _fit_candidates(model, noise, none)
    chosen = select_by_bic(fits)
    candidates = chosen.candidates
    mismatch, effect = chosen.mismatch, chosen.effect
    degenerate = chosen.degenerate
    notes = list(data.notes) + left_out
    notes.append("noise: reading sd plus the stated tilt and length sds through the model "
                 "(at the reference fit), the same for every candidate" if propagate_inputs
                 else "noise: reading sds only (tilts and lengths taken as exact)")
    parameters = {}
    for name in ([effect, *degenerate] if mismatch else []):
        scale = max(1.0, np.sqrt(fits[name].chi2_per_dof))
        parameters[name] = {"value": fits[name].value, "sd": fits[name].sd * scale,
                            "units": effect_spec(name).units}
    if "imperfection" in parameters:
        notes.append(f"imperfection: {IMPERFECTION_NOTE}")
    adequacy = {name: chi2_adequacy(fit) for name, fit in fits.items()}
    if not adequacy[effect].adequate:  # both effects at once?
        from physval_data.protocols.lateral_buckling.effects import settle_pairs

        settled = settle_pairs(model, noise, fits, adequacy, effect, notes)
        candidates = sorted(((name, float(none.bic - fit.bic)) for name, fit in fits.items()),
                            key=lambda item: -item[1])
        if settled is not None:
            effect, parameters = settled
            mismatch, degenerate = True, []
    marginal = marginal_note(effect, mismatch, adequacy[effect])
    if marginal is not None:  # adequate, but only just: say it may be outside the catalogue
        degenerate = [*degenerate, OUTSIDE_CATALOGUE]
        notes.append(marginal)
    result = LateralDiagnosis(
        protocol="lateral_buckling", mismatch=bool(mismatch), effect=effect,
        parameters=parameters, located=locate_lateral(data, none.z), fit_before=none,
        fit_after=fits[effect], fits=fits, candidates=candidates, profile=profile, data=data,
        noise=noise, seconds=time.perf_counter() - start, evaluations=model.evaluations,
        model=model, degenerate_with=degenerate, notes=notes, criterion=CRITERION,
        candidate_adequacy=adequacy)
    return settle_open_world(result, adequacy["none"], adequacy[effect])


def _fit_candidates(model: LateralModel, noise: np.ndarray, none
                    ) -> tuple[dict, list[tuple[float, float]], list[str]]:
    """Fit every registered effect: ``(fits by name with none, the imperfection's profile,
    one-line notes on the effects left out)``.

    The built-ins have their own fits (``imperfection`` the misalignment profile, the effects
    of :data:`~physval_data.protocols.lateral_buckling.effects.ADDED_EFFECTS`); any other
    registered effect is fitted when it is a :class:`LateralEffect` with an ``apply``
    (:func:`~physval_data.protocols.lateral_buckling.fit.fit_effect`). One that raises, or
    whose model is not finite, is left out with a note naming it; the others still run.
    """
    from physval_data.protocols.lateral_buckling.effects import ADDED_EFFECTS

    fits, profile, left_out = {"none": none}, [], []
    for name, spec in registered_effects().items():
        if name == "imperfection":
            fits[name], profile = fit_imperfection(model, noise, none)
            continue
        if name in ADDED_EFFECTS:
            fits[name] = ADDED_EFFECTS[name](model, noise, none)
            continue
        if not isinstance(spec, LateralEffect) or spec.apply is None:
            left_out.append(f"{name} left out: a lateral-buckling effect needs its physics (a "
                            "LateralEffect with an apply)")
            continue
        try:
            fits[name], _ = fit_effect(model, noise, none, spec)
        except Exception as exc:  # noqa: BLE001 - a broken plug-in never stops the others
            left_out.append(f"{name} left out: {type(exc).__name__}: {exc}".replace("\n", " "))
    return fits, profile, left_out
