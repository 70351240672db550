"""Stick-slip missing-physics diagnosis: a friction coefficient or a clamp angle off.

The model is the stuck / sliding elastica of :mod:`physval_data.protocols.stick_slip.reference`
(:func:`~physval_data.protocols.stick_slip.reference.stick_slip_path`, Chebyshev degree
:data:`~physval_data.protocols.stick_slip.grade.REFERENCE_DEGREE`), per sample along its loading
path (the measured Δy/L in order): Q/P follows the stuck elastica while ``|Q| ≤ μ P`` and is
``±μ`` while the tip slides quasi-statically.

Catalogue (:data:`STICK_SLIP_EFFECTS`)
--------------------------------------
``friction_coefficient`` — the true floor friction coefficient μ [-] differs from the stated one
(``setting_friction_coefficient`` ± ``setting_friction_coefficient_sd``). Reported: the fitted
μ itself (value ± sd), prior range [0.01, 2]. It moves the onset of sliding (where the stuck
|Q/P| reaches μ) and the sliding plateau; it does not change a stuck point.

``clamp_angle`` — a clamp angle offset δ [rad]: the clamp direction is θ_c + δ below the
horizontal, θ_c the stated ``setting_clamp_angle`` (the protocol's convention: positive δ
points the clamp further down toward the floor than stated). Prior range |δ| ≤ 10 deg. It
reshapes the whole stuck curve (at 85 deg ≈ 0.018 in Q/P per degree at Δy = 0.33 L).

A compliant clamp (rotation = clamp moment / (stiffness × width)) is *not* in the catalogue:
it needs the clamp moment θ'(0) of every equilibrium, which the reference does not expose,
and a Robin clamp condition inside its collocation; both belong to the reference module,
not here. Until then a compliant clamp shows up as a ``clamp_angle`` offset (its rotation
grows with the load, so the fit is then imperfect: look at ``fit_after``).

Degeneracy: none in this catalogue. μ enters only through the onset (the last stuck reading
and the step at which the run stopped), δ through every stuck reading, so a hidden μ leaves
the stuck curve as it is and a hidden δ cannot be absorbed by μ; the tests check that each
is named with the other more than :data:`~physval_data.diagnosis.selection.DEGENERACY_THRESHOLD`
below it. A campaign that never slides says only μ ≥ max |Q/P|: a true μ above that and
below the stated one is invisible (and reported as ``none``), a stated μ below it is detected
with a one-sided value (``sd`` null, see :data:`LOWER_BOUND_NOTE`).

Fit
---
Parameters: one log-Γ factor η per sample (Γ = w g L³ / B; Gaussian prior of sd
:func:`~physval_data.protocols.stick_slip.grade.gamma_sd`), μ, and for ``clamp_angle`` δ.
``none`` treats μ as a *nuisance*: free, with the Gaussian prior N(μ_stated, μ_sd²) added as a
residual, so a μ within its stated sd is not missing physics (a stated sd of 0 fixes it).
``friction_coefficient`` drops that prior (μ free within its range, one parameter);
``clamp_angle`` keeps it and frees δ. Each is a :func:`scipy.optimize.least_squares` fit
(trust-region reflective, bounded, finite-difference Jacobian). χ² includes the prior terms.
The stuck (μ = ∞) curve of a sample is computed once per (Γ, θ) and reused; the path at the
model's μ is solved only when that curve reaches ±μ at a fitted reading or just after first
contact (it is the stuck curve otherwise), so a change of μ alone usually costs nothing.

Residuals and the onset (robust treatment): the synthetic runs and the seed stop at the last
step before the tip slid, so sliding is seen only as the end of a run. With the model's μ,
a measured point beyond the model's onset is compared with the friction limit
``clip(Q/P_stuck, −μ, μ)`` (the stuck Q/P held to ±μ; the path's own value where it slides
quasi-statically, and everywhere if the path past the onset cannot be solved), and each
sample whose run ended early (protocol attribute ``slid``) adds
one *termination* residual ``max(0, μ − |Q/P_stuck(Δy_next)|) / σ`` at the step it never
reached (last Δy + the sample's step; σ the total sd of its last reading): the tip must have
been able to slide there. Both are continuous in μ, η, δ — a reading right at the onset that
flips between stuck and slid in the model moves its residual through 0, not by a jump — so
μ is bracketed between the last stuck |Q/P| and the next step's, without discontinuities in
the objective. The sd of μ is the half-width of the interval where the profile χ²(μ) (η and
δ held at the optimum) rises by less than 1 (the bracket is flat-bottomed, so the Jacobian
says nothing); that of δ comes from the Jacobian.

Noise (fixed for every candidate): the reading sd of Q/P plus the Δy reading sd times the
stuck curve's slope (:func:`~physval_data.protocols.stick_slip.grade.model_sensitivity`). The
material sds are not noise here: they are the η priors. Points where P is not resolved
(P < :data:`~physval_data.protocols.stick_slip.grade.MIN_NORMAL_SD` sds, i.e. at first contact)
are left out, as in the grade.

Selection as for the cantilever (:mod:`physval_data.diagnosis.selection`):
``ΔBIC = χ²(none) − χ²(effect) − ln n`` (n readings plus termination residuals), declared
above :data:`~physval_data.diagnosis.selection.DETECTION_THRESHOLD`; candidates within
:data:`~physval_data.diagnosis.selection.DEGENERACY_THRESHOLD` of the best are reported with it.

Locating: standardized residuals of the ``none`` fit per sample and phase, ordered by Δy/L,
best-segment scan with a Bonferroni threshold (familywise 1 %, as
:func:`~physval_data.protocols.lateral_buckling.locate.locate_lateral`); a sample whose Γ factor
the ``none`` fit pulls beyond the Bonferroni level of its prior (as the cantilever's
``rigidity_nuisance``: a clamp-angle error is largely absorbed that way), over its whole range;
and, when the ``none`` fit pulls μ beyond the same kind of threshold of its prior, per sample
the Δy/L range between where the run was seen to slide (or to stay stuck) and where the stated μ
puts the onset.

Measured (synthetic campaigns of :mod:`physval_data.protocols.stick_slip.synth`, 85 deg, two PET
strips, 130 readings, 10 seeds each): no false alarm with the stated μ true (0.45, never slides;
0.20, slides) nor with the true μ drawn within the stated 0.20 ± 0.02 (largest ΔBIC 3.1); a
hidden μ = 0.20 stated as 0.30 ± 0.02 named every time (ΔBIC 18.7–19.9, μ = 0.1997–0.2018 with
sd ≈ 0.004, a conservative bracket half-width); a hidden +0.3 deg clamp offset named every time
(ΔBIC 50–93, within 1.8 sd); 2–7 s per diagnosis.

Modules: the catalogue in :mod:`~physval_data.protocols.stick_slip.catalogue`, the model of the
readings in :mod:`~physval_data.protocols.stick_slip.model`, the fits in
:mod:`~physval_data.protocols.stick_slip.fit`.
"""

from __future__ import annotations

import time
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
from physval_data.protocols.stick_slip.catalogue import (
    STICK_SLIP_EFFECTS,
    StickSlipEffect,
    effect_input,
    effect_spec,
    registered_effects,
)
from physval_data.protocols.stick_slip.fit import StickSlipFit, fit_stick_slip
from physval_data.protocols.stick_slip.model import StickSlipModel
from physval_data.protocols.stick_slip.readings import StickSlipData, stick_slip_data

__all__ = ["LOWER_BOUND_NOTE", "StickSlipDiagnosis", "diagnose_stick_slip"]

LOWER_BOUND_NOTE = ("no run slid: the data bound μ from below only (the largest stuck |Q/P|); "
                    "the value reported is that bound and its sd is null")



# --- the diagnosis -------------------------------------------------------------------------------


@dataclass(kw_only=True)
class StickSlipDiagnosis(Diagnosis):
    """Outcome of a stick-slip diagnosis (same JSON contract as the cantilever's).

    Attributes
    ----------
    protocol, effect : str
        ``"stick_slip"``; the declared effect (best of a degenerate set) or ``"none"``.
    mismatch : bool
        Whether an effect was declared.
    parameters : dict
        Effect name -> {``value``, ``sd``, ``units``} for the declared effect and any
        candidate degenerate with it.
    located : list of StickSlipLocated
        Systematic ranges of the ``none`` fit.
    fit_before, fit_after : StickSlipFit
        The reference with nuisances and the declared effect's fit.
    fits : dict
        Every candidate's fit.
    candidates : list of tuple
        (effect, ΔBIC over none), best first.
    data : StickSlipData
        What was fitted.
    seconds, evaluations : float, int
        Wall time [s] and reference curves solved.
    degenerate_with, notes : list of str
        Candidates within the degeneracy threshold of the declared one; caveats.
    criterion : str
        The selection rule.
    """

    seconds: float
    evaluations: int


    def extra_keys(self) -> dict:
        """What ``to_dict(extras=True)`` adds here: the nuisance values and timing."""
        out = {}
        out["nuisances"] = {name: {"friction_coefficient": fit.mu,
                                   "log_gamma_factor": dict(zip(self.data.samples,
                                                                map(float, fit.eta),
                                                                strict=True))}
                            for name, fit in self.fits.items()}
        out["seconds"] = self.seconds
        out["reference_paths"] = self.evaluations
        return out

    def format(self) -> str:
        """A human-readable summary (:func:`~physval_data.protocols.stick_slip.plot.
        format_stick_slip`)."""
        from physval_data.protocols.stick_slip.plot import format_stick_slip

        return format_stick_slip(self)

    def plot(self, path: str | Path) -> Path:
        """Before/after figure (:func:`physval_data.protocols.stick_slip.plot.plot_stick_slip`)."""
        from physval_data.protocols.stick_slip.plot import plot_stick_slip

        return plot_stick_slip(self, path)


def _parameter(fit: StickSlipFit) -> dict:
    return {"value": fit.value, "sd": fit.sd, "units": effect_spec(fit.effect).units}


def _fit_built_in(model: StickSlipModel, name: str, none: StickSlipFit, added: dict
                  ) -> StickSlipFit:
    """One effect by its own fit: those of ``added`` (name -> fit(model, none)), else the
    core fit with the effect's parameter as the model input it is."""
    if name in added:
        return added[name](model, none)
    fit = fit_stick_slip(model, name, start=none)
    if fit.chi2 > none.chi2 and effect_input(name) == "clamp_angle":  # nested: δ = 0 fits
        fit = fit_stick_slip(model, name)
    return fit


def diagnose_stick_slip(measured: xr.Dataset, effects: list[str] | None = None,
                        data: StickSlipData | None = None, pairs: bool = True
                        ) -> StickSlipDiagnosis:
    """Diagnose a reduced stick-slip campaign against the stuck / sliding elastica.

    Parameters
    ----------
    measured : xarray.Dataset
        Output of :func:`physval_data.protocols.reduce_campaign` (``stick_slip``).
    effects : list of str, optional
        Candidates to fit (default: the whole registered catalogue, plug-ins included: one
        with an ``apply`` on the data is fitted like the displacement offset, one that
        raises or is not finite is left out with a note naming it).
    data : StickSlipData, optional
        The readings to fit instead of the dataset's own (a solver's output on the
        campaign's points: :mod:`physval_data.protocols.stick_slip.simulated`).
    pairs : bool
        Try pairs of effects when the best single one is not adequate (default).

    Returns
    -------
    StickSlipDiagnosis

    Raises
    ------
    ValueError
        If the dataset is not a stick-slip one with a stated μ and resolved readings, or an
        effect is not in the catalogue.
    """
    from physval_data.diagnosis.selection import CRITERION, select_by_bic
    from physval_data.protocols.stick_slip.effects import ADDED_EFFECTS, fit_applied_effect
    from physval_data.protocols.stick_slip.locate import locate_stick_slip

    start = time.perf_counter()
    catalogue = registered_effects()
    effects = list(catalogue) if effects is None else list(effects)
    unknown = [e for e in effects if e not in catalogue]
    if unknown:
        raise ValueError(f"not in the stick-slip catalogue: {', '.join(unknown)}")
    data = stick_slip_data(measured) if data is None else data
    model = StickSlipModel(data)
    none = fit_stick_slip(model, "none")
    fits = {"none": none}
    left_out = []
    for name in effects:
        spec = catalogue[name]
        if name in STICK_SLIP_EFFECTS:  # the built-ins, each by its own fit
            fits[name] = _fit_built_in(model, name, none, ADDED_EFFECTS)
            continue
        if not isinstance(spec, StickSlipEffect) or (
                spec.apply is None and spec.enters not in ("friction", "clamp_angle")):
            left_out.append(f"{name} left out: a stick-slip effect needs its physics (a "
                            "StickSlipEffect with an apply, or entering as friction or "
                            "clamp_angle)")
            continue
        try:
            fits[name] = (fit_applied_effect(model, none, spec) if spec.apply is not None
                          else _fit_built_in(model, name, none, {}))
            if not np.isfinite(fits[name].chi2):
                raise ValueError("its fit is not finite")
        except Exception as exc:  # noqa: BLE001 - a broken plug-in never stops the others
            fits.pop(name, None)
            left_out.append(f"{name} left out: {type(exc).__name__}: {exc}".replace("\n", " "))
    chosen = select_by_bic(fits)
    candidates = chosen.candidates
    mismatch, effect = chosen.mismatch, chosen.effect
    notes = list(data.notes) + left_out
    if model.failed_paths:
        notes.append(f"{model.failed_paths} sliding paths could not be followed past the onset"
                     " and were compared with the friction limit clip(stuck Q/P, ±mu)")
    notes.append("noise: reading sd plus the Δy reading sd through the stuck curve's slope; "
                 "material sds enter as the log-Γ nuisance priors, the stated μ sd as the "
                 "prior of the μ nuisance")
    parameters, degenerate = {}, chosen.degenerate
    if mismatch:
        for name in [effect, *degenerate]:
            parameters[name] = _parameter(fits[name])
        if effect_input(effect) == "friction" and not np.isfinite(fits[effect].sd):
            notes.append(LOWER_BOUND_NOTE)
    adequacy = {name: chi2_adequacy(fit) for name, fit in fits.items()}
    if pairs and not adequacy[effect].adequate:  # two effects at once?
        from physval_data.protocols.stick_slip.combinations import settle_pairs

        effect, mismatch, parameters, degenerate, candidates = settle_pairs(
            model, fits, adequacy, effect, mismatch, parameters, degenerate, notes)
    marginal = marginal_note(effect, mismatch, adequacy[effect])
    if marginal is not None:  # adequate, but only just: say it may be outside the catalogue
        degenerate = [*degenerate, OUTSIDE_CATALOGUE]
        notes.append(marginal)
    result = StickSlipDiagnosis(
        protocol="stick_slip", mismatch=bool(mismatch), effect=effect, parameters=parameters,
        located=locate_stick_slip(model, none), fit_before=none, fit_after=fits[effect],
        fits=fits, candidates=candidates, data=data, seconds=time.perf_counter() - start,
        evaluations=model.evaluations, degenerate_with=degenerate, notes=notes,
        criterion=CRITERION, candidate_adequacy=adequacy)
    return settle_open_world(result, adequacy["none"], adequacy[effect])
