"""Cantilever missing-physics diagnosis: fit every candidate, select, report (JSON and figure).

Criterion
---------
Every effect of :data:`~physval_data.protocols.cantilever.effects.CANTILEVER_EFFECTS` and ``none``
is
fitted with the per-sample material nuisances (:mod:`physval_data.protocols.cantilever.fit`).
``ΔBIC = BIC(none) − BIC(effect) = Δχ² − ln n`` (``n`` readings). An effect is declared when
the best ΔBIC exceeds :data:`DETECTION_THRESHOLD` = 6 ("strong" evidence on the Kass–Raftery
scale; with ``n`` ≈ 80 readings this needs Δχ² > 10.4, which pure noise passes with
probability ≈ 0.13 % per candidate, so below 1 % for the five). Candidates whose ΔBIC lies
within :data:`DEGENERACY_THRESHOLD` = 2 of the best are reported as degenerate with it: the
``effect`` is then the best of them (ranked first in ``candidates``) and ``parameters`` holds
the fitted parameter of each degenerate candidate, so that a reader of the JSON sees the
degeneracy (``len(parameters) > 1``). When ``rigidity_scale`` wins, the alternative "one
sample's stated material values are off" (that sample's nuisance freed, one parameter) is
fitted too; if it is within the same 2 it is reported as ``material_nuisance(<sample>)`` in
``degenerate_with`` (always so with a single sample).

A declared answer must also be told apart from what else fits (measured on the open-world
benchmark, these are where an effect left out of the catalogue got a confident wrong name):

* a rival that passes the adequacy test and trails by at most :data:`RIVAL_MARGIN` (= the
  detection threshold, "strong" evidence) is listed in ``degenerate_with``
  (:func:`adequate_rivals`);
* a declared effect (each member of a declared pair in turn) is refitted with one value per
  sample
  (:mod:`~physval_data.protocols.cantilever.consistency`); when the shared value fails at the
  5 % level (:data:`~physval_data.diagnosis.selection.MARGINAL_LEVEL`, as a marginal fit does)
  the answer is degenerate with ``outside_catalogue``: a catalogued effect mimicking other
  physics needs a different value on each sample.
* the declared fit's material nuisances are tested against their stated priors alone
  (:func:`~physval_data.protocols.cantilever.consistency.nuisance_pulls`); failing at the
  adequacy level (1 %) marks the answer degenerate with ``outside_catalogue``: it explains the
  readings only with every sample's materials moved together, the common-mode shift a missing
  effect leaves.

Neither consults any effect but those in the catalogue given.

``to_json()`` writes exactly the issue's contract keys; ``to_json(extras=True)`` adds
``degenerate_with``, ``criterion`` and ``notes``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from physval_data.diagnosis.catalogue import effects_for
from physval_data.diagnosis.result import Diagnosis
from physval_data.diagnosis.selection import (
    ADEQUACY_LEVEL,
    DEGENERACY_THRESHOLD,
    DETECTION_THRESHOLD,
    MARGINAL_LEVEL,
    OUTSIDE_CATALOGUE,
    Adequacy,
    FitResult,
    chi2_adequacy,
    combined_adequacy,
    degenerate_with,
    select_by_bic,
    settle_open_world,
    settle_simulated,
)
from physval_data.protocols.cantilever.combinations import fit_combinations, safe_fit
from physval_data.protocols.cantilever.consistency import nuisance_pulls, sample_consistency
from physval_data.protocols.cantilever.effects import (
    RELATIVE_LENGTH_OFFSET,
    CantileverData,
    Effect,
    data_from_simulated,
)
from physval_data.protocols.cantilever.fit import fit_candidate, whitener
from physval_data.protocols.cantilever.locate import VARIABLES, locate, scan_p_value

__all__ = ["RIVAL_MARGIN", "CantileverDiagnosis", "adequate_rivals", "diagnose_data",
           "diagnose_simulated"]

@dataclass(kw_only=True)
class CantileverDiagnosis(Diagnosis):
    """Outcome of a diagnosis.

    Attributes
    ----------
    protocol : str
        ``"cantilever"``.
    mismatch : bool
        Whether an effect was declared.
    effect : str
        The declared effect (best of a degenerate set) or ``"none"``.
    parameters : dict
        Effect name -> {``value``, ``sd``, ``units``} in physical units, for the declared
        effect and any candidate degenerate with it (empty for ``none``).
    located : list of Located
        Systematic ranges of the reference fit's residuals.
    fit_before, fit_after : FitResult
        The reference with nuisances, and the declared effect's fit (the same for ``none``).
    fits : dict
        Every fitted candidate by name (``"none"`` included).
    candidates : list of tuple
        (effect, ΔBIC over none), best first, ``none`` (ΔBIC 0) included.
    degenerate_with : list of str
        Candidates degenerate with the declared effect (``material_nuisance(<sample>)`` when
        a common rigidity scale cannot be told from one sample's material values being off).
    data : CantileverData
        What was fitted.
    notes : list of str
        Caveats (what the effect cannot be told apart from, fallbacks).
    criterion : str
        The selection rule, stated.
    """

    members: dict[str, tuple[str, ...]] = field(default_factory=dict)
    effect_specs: dict[str, Effect] = field(default_factory=dict)


    def format(self) -> str:
        """A human-readable summary."""
        lines = [f"cantilever diagnosis ({self.data.kind} data, {self.data.n_points} points, "
                 f"{len(self.data.samples)} samples)"]
        lines.append(f"  reference + material nuisances: chi2/dof = "
                     f"{self.fit_before.chi2_per_dof:.3g}" + _adequacy_text(self.adequacy_before))
        if not self.mismatch:
            lines.append("  no missing physics declared")
        if self.unexplained:
            lines.append("  UNEXPLAINED: no catalogued effect or combination fits adequately; "
                         f"best partial explanation {self.fit_after.effect}")
        for name, p in self.parameters.items():
            lines.append(f"  {name} = {p['value']:.4g} ± {p['sd']:.2g} {p['units']}")
        rivals = [d for d in self.degenerate_with if d != OUTSIDE_CATALOGUE]
        if rivals:
            lines.append(f"  DEGENERATE: {self.effect} and {', '.join(rivals)} fit "
                         f"equally well (ΔBIC within {DEGENERACY_THRESHOLD:g}, or adequate "
                         f"and within {RIVAL_MARGIN:g}); not told apart")
        marginal = (self.adequacy_after is not None
                    and self.adequacy_after.p_value < MARGINAL_LEVEL)
        if OUTSIDE_CATALOGUE in self.degenerate_with and marginal:
            lines.append(f"  MARGINAL: {self.effect} fits at the {ADEQUACY_LEVEL:g} level but "
                         f"not at {MARGINAL_LEVEL:g}: physics outside the catalogue is not "
                         "excluded")
        elif OUTSIDE_CATALOGUE in self.degenerate_with:
            lines.append(f"  NOT CONFIDENT: one shared value of {self.effect} does not fit "
                         "every sample: physics outside the catalogue is not excluded")
        if self.mismatch:
            lines.append(f"  after: chi2/dof = {self.fit_after.chi2_per_dof:.3g}"
                         + _adequacy_text(self.adequacy_after))
        lines.append("  candidates (ΔBIC over none): " + ", ".join(
            f"{name} {d:+.1f}" + ("" if self.candidate_adequacy.get(name) is None
                                  or self.candidate_adequacy[name].adequate else " (partial)")
            for name, d in self.candidates[:8]))
        if self.suggested_measurements:
            lines.append("  suggested measurements (expected Δχ² between the rivals):")
            for row in self.suggested_measurements:
                lines.append(f"    {row['sample']}: L = {row['length'] * 100:.1f} cm  "
                             f"Δχ² {row['expected_delta_chi2']:.1f}  ({row['rivals']})")
        elif self.suggested_measurements is not None and (self.degenerate_with
                                                          or self.unexplained):
            lines.append("  suggested measurements: no proposed length separates the fitted "
                         "rivals (a rival outside the catalogue cannot be read against)")
        elif self.suggested_measurements is not None:
            lines.append("  suggested measurements: none needed (the answer is clear-cut)")
        for loc in self.located:
            lines.append(f"  located: {loc.sample} {loc.variable} Γ {loc.start:.3g}–"
                         f"{loc.stop:.3g} ({loc.points} points, mean z {loc.mean_z:+.2f})")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def plot(self, path: str | Path) -> Path:
        """Before/after figure: H/L and W/L against Γ with both fits, and residuals.

        Parameters
        ----------
        path : str or pathlib.Path
            Image file to write (format from the suffix).

        Returns
        -------
        pathlib.Path
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        data = self.data
        fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True,
                                 gridspec_kw={"height_ratios": [2, 1, 1]})
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        sd = data.y_sd  # reading sds (the length part is in the whitened residuals)
        for k, sample in enumerate(data.samples):
            mine = np.flatnonzero(data.sample_index == k)
            mine = mine[np.argsort(data.gamma[mine])]
            colour = colours[k % len(colours)]
            for col in range(2):
                ax = axes[0, col]
                ax.errorbar(data.gamma[mine], data.y[mine, col], yerr=sd[mine, col], fmt="o",
                            ms=3, color=colour, label=sample if col == 0 else None)
                ax.plot(data.gamma[mine], self.fit_before.model[mine, col], "--", color=colour,
                        lw=1)
                if self.mismatch:
                    ax.plot(data.gamma[mine], self.fit_after.model[mine, col],
                            ":" if self.unexplained else "-", color=colour, lw=1)
                axes[1, col].plot(data.gamma[mine], self.fit_before.z[mine, col], "o-",
                                  color=colour, ms=3, lw=0.8)
                axes[2, col].plot(data.gamma[mine], self.fit_after.z[mine, col], "o-",
                                  color=colour, ms=3, lw=0.8)
        for col, variable in enumerate(VARIABLES):
            axes[0, col].set_ylabel(variable.replace("_over_", "/"))
            axes[0, col].set_xscale("log")
            axes[1, col].set_ylabel("z before [sd]")
            axes[2, col].set_ylabel("z after [sd]")
            axes[2, col].set_xlabel("Γ (nominal)")
            for row in (1, 2):
                axes[row, col].axhline(0, color="k", lw=0.5)
                for level in (-2, 2):
                    axes[row, col].axhline(level, color="0.6", lw=0.5, ls=":")
            row = 2 if self.unexplained else 1  # located on the residuals it was found in
            for loc in self.located:
                if loc.variable == variable:
                    axes[row, col].axvspan(loc.start, loc.stop, color="0.85", zorder=0)
        axes[0, 0].legend(fontsize=8)
        title = (f"{self.effect}" + (f" (degenerate with {', '.join(self.degenerate_with)})"
                                     if self.degenerate_with else ""))
        if self.unexplained:
            title = (f"UNEXPLAINED — solid: the best partial explanation "
                     f"{self.fit_after.effect}, not adequate")
        fig.suptitle(f"Cantilever diagnosis: {title}; chi2/dof "
                     f"{self.fit_before.chi2_per_dof:.2f} (dashed) → "
                     f"{self.fit_after.chi2_per_dof:.2f} (solid)")
        fig.tight_layout()
        path = Path(path)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path


def _adequacy_text(adequacy: Adequacy | None) -> str:
    if adequacy is None:
        return ""
    verdict = "adequate" if adequacy.adequate else "NOT adequate"
    return f" ({verdict}, p = {adequacy.p_value:.2g})"


def _parameter(fit: FitResult, spec: Effect, data: CantileverData) -> dict:
    scale = max(1.0, np.sqrt(fit.chi2_per_dof))  # inflate for misfit, never shrink
    value, sd = spec.to_physical(fit.value, fit.sd * scale)
    if spec.name == RELATIVE_LENGTH_OFFSET.name:  # δ L at the median length, in metres
        median = float(np.median(data.length))
        return {"value": value * median, "sd": sd * median, "units": "m"}
    return {"value": value, "sd": sd, "units": spec.units}


def _material_outlier(data: CantileverData, white, none: FitResult,
                      scale_delta: float) -> str | None:
    """The sample whose freed material nuisance fits as well as a common rigidity scale.

    For each sample, the reference is refitted with that sample's log-Γ factor free (no
    prior, one parameter): the alternative "this sample's stated values are wrong". It is
    degenerate with ``rigidity_scale`` when its ΔBIC over none is within
    :data:`DEGENERACY_THRESHOLD` of the scale's.
    """
    best, best_delta = None, -np.inf
    for k in np.flatnonzero(data.eta_sd > 0):
        eta_sd = data.eta_sd.copy()
        eta_sd[k] = 1e3  # effectively free
        freed = dataclasses.replace(data, eta_sd=eta_sd)
        fit = fit_candidate(freed, white, None, eta_start=none.eta)
        delta = none.chi2 - fit.chi2 - np.log(none.n_data)
        if delta > best_delta:
            best, best_delta = data.samples[k], delta
    return best if best is not None and scale_delta - best_delta < DEGENERACY_THRESHOLD else None


RIVAL_MARGIN = DETECTION_THRESHOLD
"""A declared effect is told apart from a rival that also fits adequately only when it beats it
by this ΔBIC: the same "strong" evidence it needs over the reference. [-]"""


def adequate_rivals(delta: dict[str, float], adequacy: dict[str, Adequacy], effect: str,
                    already: list[str], among: list[str]) -> list[str]:
    """Rivals that fit the data adequately and trail ``effect`` by at most :data:`RIVAL_MARGIN`.

    The selection declares an effect over the reference only on strong evidence (ΔBIC above
    :data:`~physval_data.diagnosis.selection.DETECTION_THRESHOLD`); the same standard applies
    between two effects. A rival within
    :data:`~physval_data.diagnosis.selection.DEGENERACY_THRESHOLD` is degenerate already; one
    between that and :data:`RIVAL_MARGIN` that passes the adequacy
    test is a second explanation the data do not exclude, so the answer is not confident
    (it is listed in ``degenerate_with``). This needs no model beyond the catalogue in use
    (open-world benchmark case 2008: a compliant clamp left out of the catalogue was named a
    clamp lip, with an adequate clamp angle 3.0 behind).

    Parameters
    ----------
    delta : dict
        ΔBIC over the reference per fitted candidate. [-]
    adequacy : dict
        Adequacy per fitted candidate.
    effect : str
        The declared candidate.
    already : list of str
        Candidates already reported degenerate with it.
    among : list of str
        Candidates comparable with it (the same number of effects).

    Returns
    -------
    list of str
        Best first.
    """
    chosen = delta[effect]
    ranked = sorted(delta.items(), key=lambda item: -item[1])
    return [name for name, d in ranked
            if name in among and name not in (effect, "none", *already)
            and adequacy[name].adequate and chosen - d <= RIVAL_MARGIN]


def _rival_note(effect: str, rivals: list[str], delta: dict[str, float]) -> str:
    gaps = ", ".join(f"{name} (ΔBIC {delta[effect] - delta[name]:.1f} behind)" for name in rivals)
    return (f"{effect}: also adequate and within ΔBIC {RIVAL_MARGIN:g} (strong evidence) of it: "
            f"{gaps}; the data do not exclude these explanations, so the name is not confident "
            "(--suggest proposes readings that would tell)")


def _member_parameter(fit: FitResult, position: int, spec: Effect,
                      data: CantileverData) -> dict:
    """The reported parameter of one member of a fitted combination."""
    single = dataclasses.replace(fit, value=fit.values[position], sd=fit.sds[position])
    return _parameter(single, spec, data)


def _fit_singles(data: CantileverData, white, none: FitResult, catalogue: dict,
                 names: list[str], notes: list[str]) -> tuple[dict, dict]:
    """Fit each applicable, fittable single effect; (fits, specs) by name."""
    fits: dict[str, FitResult] = {}
    specs: dict[str, Effect] = {}
    for name in names:
        effect = catalogue[name]
        if not isinstance(effect, Effect) or effect.apply is None:
            notes.append(f"{name} not tried: not a cantilever Effect with an apply")
            continue
        try:
            lo, hi = effect.bounds(data)
        except Exception as exc:  # outside code
            notes.append(f"{name} left out: {type(exc).__name__}: {exc}".split("\n")[0])
            continue
        if not hi > lo:
            notes.append(f"{name} not tried: not applicable to this campaign (the samples' "
                         "geometry it needs is unknown)")
            continue
        fit = safe_fit(data, white, (effect,), none.eta, None, notes)
        if fit is not None and fit.chi2 > none.chi2:  # nested: restart at η = 0
            retry = safe_fit(data, white, (effect,), None, None, [])
            fit = retry if retry is not None and retry.chi2 < fit.chi2 else fit
        if fit is not None:
            fits[name] = fit
            specs[name] = effect
    return fits, specs


def diagnose_data(data: CantileverData, effects: list[str] | None = None,
                  catalogue: dict[str, Effect] | None = None,
                  pairs: bool = True, scan: bool = True) -> CantileverDiagnosis:
    """Diagnose a campaign already read into the fit's data model.

    Every single effect is fitted; the best is declared when its ΔBIC over ``none`` exceeds
    :data:`DETECTION_THRESHOLD`. The settled model is then tested for adequacy
    (:func:`~physval_data.diagnosis.selection.chi2_adequacy`). If it is not adequate, pairs
    (and triples) of effects are fitted (:mod:`physval_data.protocols.cantilever.combinations`); a
    combination is declared when it beats the settled single by the same threshold and is
    itself adequate. If nothing is adequate the verdict is ``unexplained``.

    Parameters
    ----------
    data : CantileverData
        From :func:`~physval_data.protocols.cantilever.effects.data_from_measured` or
        :func:`~physval_data.protocols.cantilever.effects.data_from_simulated`.
    effects : list of str, optional
        Catalogue entries to try (default: all that apply to the data).
    catalogue : dict, optional
        Effects by name (default: the registered cantilever effects,
        :func:`~physval_data.diagnosis.catalogue.effects_for`). A
        ``length_offset_relative`` entry is fitted beside ``length_offset`` and the better
        of the two is reported as ``length_offset``.
    pairs : bool
        Fit pairs of effects when the best single is not adequate (default).
    scan : bool
        Add the residual-structure scan to the χ² adequacy test (default). Simulated data
        leave it out: their sd is the solver's Richardson estimate, not noise, and their
        residual is a smooth discretisation error that the scan would always find.

    Returns
    -------
    CantileverDiagnosis
    """
    white = whitener(data)
    none = fit_candidate(data, white, None)
    catalogue = effects_for("cantilever") if catalogue is None else catalogue
    names = list(catalogue) if effects is None else list(effects)
    notes = list(data.notes)
    singles, specs = _fit_singles(data, white, none, catalogue, names, notes)
    relative = RELATIVE_LENGTH_OFFSET.name
    if relative in singles:  # report the better length-offset model as length_offset
        if "length_offset" not in singles or (singles[relative].chi2
                                              < singles["length_offset"].chi2):
            singles["length_offset"] = singles[relative]
            specs["length_offset"] = specs[relative]
            notes.append("length_offset: the relative model (ΔL = δ L, the same δ for every "
                         f"length) fits better; δ = {singles[relative].value:.4g}, reported at "
                         f"the median length {np.median(data.length):.4g} m")
        del singles[relative], specs[relative]
    fits = {"none": none, **singles}

    def adequate(fit: FitResult) -> Adequacy:
        if not scan:
            return chi2_adequacy(fit)
        return combined_adequacy(chi2_adequacy(fit), scan_p_value(data, fit.z, fit.eta))

    adequacy = {name: adequate(fit) for name, fit in fits.items()}
    chosen = select_by_bic(fits)
    delta, mismatch, effect = dict(chosen.delta), chosen.mismatch, chosen.effect
    members: dict[str, tuple[str, ...]] = {name: (name,) for name in singles}
    if not adequacy[effect].adequate and not pairs:
        notes.append("pairs of effects not fitted (simulated data: a discretisation error is "
                     "smooth, and a pair would fit it without naming a physical cause)")
    if not adequacy[effect].adequate and pairs:
        ordered = {name: specs[name] for name in catalogue if name in specs}
        search = fit_combinations(data, white, ordered, singles, none)
        notes += search.notes
        for key, fit in search.fits.items():
            fits[key], members[key] = fit, search.members[key]
            adequacy[key] = adequate(fit)
            delta[key] = none.bic - fit.bic
        # the best adequate pair, declared when it beats the best single effect by the
        # detection threshold (the best single, declared or not: issue's rule)
        best_single = min((fits[n].bic for n in singles), default=none.bic)
        adequate_pairs = [k for k in sorted(search.fits, key=lambda k: search.fits[k].bic)
                          if adequacy[k].adequate]
        if adequate_pairs and best_single - fits[adequate_pairs[0]].bic > DETECTION_THRESHOLD:
            effect, mismatch = adequate_pairs[0], True
    candidates = sorted(delta.items(), key=lambda item: -item[1])
    degenerate: list[str] = []
    parameters: dict = {}
    if mismatch:
        size = len(members[effect])
        degenerate = degenerate_with(delta, effect,
                                     among=[n for n in members if len(members[n]) == size])
        close = adequate_rivals(delta, adequacy, effect, degenerate,
                                [n for n in members if len(members[n]) == size])
        if close:
            degenerate += close
            notes.append(_rival_note(effect, close, delta))
        if size == 1:
            for name in [effect, *degenerate]:
                parameters[name] = _parameter(fits[name], specs[name], data)
        else:
            for j, name in enumerate(members[effect]):
                parameters[name] = _member_parameter(fits[effect], j, specs[name], data)
        for name in members[effect]:
            notes.append(f"{name}: {specs[name].note}")
            lo, hi = specs[name].bounds(data)
            value = fits[effect].values[members[effect].index(name)]
            if min(value - lo, hi - value) < 1e-3 * (hi - lo):
                notes.append(f"{name} sits at the edge of its physical prior range: the "
                             "mismatch is larger than this effect can physically be, so its "
                             "value is a bound on the size and the residual misfit (chi2/dof "
                             "after) is real; the physics left out may be another, or several")
        if effect == "rigidity_scale":
            outlier = _material_outlier(data, white, none, delta[effect])
            if outlier is not None:
                degenerate.append(f"material_nuisance({outlier})")
                notes.append(f"rigidity_scale: one sample ({outlier}) with its stated material "
                             "values off beyond their sds fits as well as a common scale: "
                             "degenerate with that sample's material nuisance")
        rods = [sample for sample, label in zip(data.samples, data.width_label, strict=True)
                if label == "diameter"]
        if "clamp_compliance" in parameters and rods:
            notes.append("clamp_compliance: for the circular rods (" + ", ".join(rods) + ") the "
                         "stiffness is per unit diameter (the diameter is used as the width)")
    if mismatch and adequacy[effect].adequate and adequacy[effect].p_value < MARGINAL_LEVEL:
        degenerate.append(OUTSIDE_CATALOGUE)
        notes.append(f"{effect}: adequate at the {ADEQUACY_LEVEL:g} level but not at "
                     f"{MARGINAL_LEVEL:g} (p = {adequacy[effect].p_value:.2g}): physics outside "
                     "the catalogue fits as well as this answer can be told from here")
    if (scan and mismatch and adequacy[effect].adequate
            and OUTSIDE_CATALOGUE not in degenerate):
        check = sample_consistency(data, white, tuple(specs[m] for m in members[effect]),
                                   fits[effect])
        if check is not None and not np.isfinite(check.p_value):
            degenerate.append(OUTSIDE_CATALOGUE)
            notes.append(f"{effect}: the per-sample check could not be evaluated (its refit "
                         "failed): the name is not confirmed against physics outside the "
                         "catalogue")
        elif check is not None and check.p_value < MARGINAL_LEVEL:
            degenerate.append(OUTSIDE_CATALOGUE)
            notes.append(f"{effect}: one shared value does not fit every sample (refitted per "
                         f"sample, χ² drops by {check.statistic:.1f} on {check.dof} dof, p = "
                         f"{check.p_value:.2g} < {MARGINAL_LEVEL:g}): a shared effect of this kind "
                         "is not the whole story; physics outside the catalogue that it mimics "
                         "on this campaign is not excluded")
    pulls = nuisance_pulls(data, fits[effect]) if mismatch else None
    if (pulls is not None and adequacy[effect].adequate and pulls.p_value < ADEQUACY_LEVEL
            and OUTSIDE_CATALOGUE not in degenerate):
        degenerate.append(OUTSIDE_CATALOGUE)
        notes.append(f"{effect}: it fits only with the samples' materials moved beyond their "
                     f"stated sds (pulls " + ", ".join(f"{v:+.1f}" for v in pulls.pulls)
                     + f" sd; Σ² = {pulls.statistic:.1f} on {pulls.dof}, p = "
                     f"{pulls.p_value:.2g} < {ADEQUACY_LEVEL:g}): physics outside the catalogue, "
                     "or misstated materials, is not excluded")
    settled = adequacy[effect]
    after = fits[effect]
    located_fit = none
    if not settled.adequate:
        # the settled model does not fit: the best partial explanation, where its residual sits
        partial = candidates[0][0]
        after, located_fit = fits[partial], fits[partial]
        if adequacy[partial].adequate:
            notes.append(f"{partial} fits adequately but its evidence over the reference is "
                         f"below the detection threshold (ΔBIC {delta[partial]:.1f} ≤ "
                         f"{DETECTION_THRESHOLD:g}): not declared; further readings "
                         "(--suggest) would tell")
        effect = partial
    result = CantileverDiagnosis(
        protocol="cantilever", mismatch=bool(mismatch), effect=effect, parameters=parameters,
        located=locate(data, located_fit.z, eta=located_fit.eta), fit_before=none,
        fit_after=after, fits=fits, candidates=candidates, degenerate_with=degenerate,
        data=data, notes=notes, candidate_adequacy=adequacy, members=members,
        effect_specs=specs,
    )
    return settle_open_world(result, adequacy["none"], adequacy[effect],
                             explained=settled.adequate)


def diagnose_simulated(simulated: xr.Dataset, measured: xr.Dataset | None = None,
                       numerical_sd: float | None = 1e-4) -> CantileverDiagnosis:
    """Diagnose a simulator's output against the reference: which physics does it differ by?

    The simulated H/L and W/L are the data, each with the stated numerical sd; there are no
    material nuisances (the simulator ran at the nominal values). A simulator whose clamp sits
    inside its first element comes out as ``length_offset`` of about half an element: the
    offset is fitted both as one ΔL for every length and as ΔL = δ L (a fixed element count),
    and the better is reported (in metres at the median length, with δ in the notes).

    Parameters
    ----------
    simulated : xarray.Dataset
        Simulated cantilever dataset (``sample_id``, ``length``, ``gamma``, ``H_over_L``,
        ``W_over_L`` per point).
    measured : xarray.Dataset, optional
        The measured dataset it ran on (sample geometry for ``clamp_compliance``).
    numerical_sd : float or None
        Numerical standard deviation given to every simulated H/L and W/L; None uses the
        dataset's own Richardson estimates ``H_over_L_unum``/``W_over_L_unum`` (floored at
        1e-4). [-]

    Returns
    -------
    CantileverDiagnosis
    """
    catalogue = {**effects_for("cantilever"),
                 RELATIVE_LENGTH_OFFSET.name: RELATIVE_LENGTH_OFFSET}
    result = diagnose_data(data_from_simulated(simulated, measured, numerical_sd),
                           catalogue=catalogue, pairs=False, scan=False)
    return _gate_consistent_simulation(result)


SIMULATED_CONSISTENCY_LEVEL = ADEQUACY_LEVEL
"""A simulator's output whose reference fit is adequate at this level (its residuals are
within its own numerical uncertainty) is declared to miss no physics, whatever ΔBIC says:
discretisation errors are smooth and systematic by nature, so any smooth effect "explains"
them while being physically negligible (a fraction of an element)."""


def _gate_consistent_simulation(result: CantileverDiagnosis) -> CantileverDiagnosis:
    """For simulated data: no mismatch when the reference fit is adequate (the χ² test of
    :func:`~physval_data.diagnosis.selection.chi2_adequacy`, which ``diagnose_data(...,
    scan=False)`` applies to every candidate of simulated data;
    :func:`~physval_data.diagnosis.selection.settle_simulated`)."""
    return settle_simulated(result, "the solver's own numerical uncertainty")
