"""Bend-twist missing-physics diagnosis: an ``intrinsic_torsion`` of the curly rods.

The data are binary: per (sample, length) the rod hanging from its vertical clamp is seen
planar (2D) or 3D. The model is the core's reference 3D rod
(:class:`~physval_data.reference.rod3d_model.Rod3DReference`, registered as the solver
``kirchhoff-rod-3d`` too): its ``run("bend_twist", inputs, ...)`` gives
each sample's transition length ``L_c`` and its band from the material sds.

Observation model
-----------------
Without torsion the planar branch is an exact equilibrium that loses stability at
``Γ_c(κ ℓ_g)`` (a pitchfork): "3D" is observed for ``L > L_c``. With a natural torsion τ the
planar state is no longer an equilibrium and the transition is imperfect: the out-of-plane
extent grows continuously with L. The solver (and this diagnosis) then calls a rod 3D when
``max|y| / L`` of the stable equilibrium reached by continuation exceeds a detection level
(0.1, ``physval_data.reference.rod3d_stability.OUT_OF_PLANE_LEVEL``), i.e. an observer who says
"3D" once the rod visibly leaves its plane. Either way a sharp ``L_c`` results; the observations
are ``P(3D | L) = Φ((L − L_c e^η) / s)`` (probit), ``s² = σ_L² + (b L)²`` with the stated length
sd σ_L and an observation blur ``b`` = :data:`OBSERVATION_BLUR` (the 2D/3D call is ambiguous
within about 1 % of the length around an imperfect transition). As τ → 0⁺ the detection
criterion gives a transition slightly past the bifurcation (the post-buckling extent must
reach the level first): up to 4 % in L on the bundled rods, a jump the interpolation smooths
between τ = 0 and the first grid node.

Catalogue
---------
``intrinsic_torsion`` — a natural torsion τ0 [1/m] common to the campaign's rods (the
helicity a coiled mould leaves; the seed's rod has τ = 2.65 1/m for κ = 57 1/m), replacing
the stated per-sample torsion that the reference ignores (the solver's default
``natural_torsion = "ignore"``); the stated torsion sds stay as per-sample scatter. A
right-handed helix has τ0 > 0, but mirror symmetry about the plane of the natural curvature
maps τ to −τ with the same out-of-plane extent: only ``|τ0|`` is identifiable, fitted on the
prior range :data:`TORSION_BOUNDS` (``|τ0| ≤ 10 1/m``: a helix of pitch ~2 cm for κ ≈ 57, or
τ ℓ_g ≈ 0.45, where every rod of the bundled campaigns is 3D from a few centimetres — a
torsion that large would be seen and stated). It lowers every transition, most for the rods
near the low-κℓ_g edge of the 3D window.

``natural_curvature_scale`` — a campaign-wide factor c on the stated natural curvatures (a
curvature taken from the mould rather than from the demoulded, relaxed rod), prior
:data:`CURVATURE_BOUNDS`. ``rigidity_scale`` — a campaign-wide factor on the bending
rigidity B (a modulus off for the whole batch), prior :data:`RIGIDITY_BOUNDS`; it scales ℓ_g
and κ ℓ_g by ``B^{1/3}``. Both move transitions in ways that depend on κ ℓ_g (Γ_c is not
monotonic in κ ℓ_g), so they compete with the torsion; with a handful of brackets they may
be degenerate with it.

Fit
---
Nuisances: one log factor η on each sample's ``L_c``, Gaussian prior of sd the solver's
material band ``σ_k = sd(L_c)/L_c`` (E, ρ, d, h, ν, κ and, for the torsion candidate, the
stated torsion sd), at the candidate's parameter. The objective is ``−2 ln p(data, η | θ)``:
the deviance ``−2 Σ ln P(obs)`` (relative to the saturated model, whose log-likelihood is 0
for binary data), plus ``Σ (η/σ_k)²`` plus ``2 Σ ln(σ_k(θ)/σ_k(0))`` (the prior's
normalisation, so that a candidate cannot win by widening its own band). It is reported as
"chi2", ``chi2_per_dof = chi2 / (n − k)``, ``BIC = chi2 + k ln n``. η is profiled per sample
(grid of ±12 σ then bounded Brent), the parameter θ by a dense grid on its prior range then a
bounded Brent. Transitions are tabulated once per diagnosis
(:class:`~physval_data.protocols.bend_twist.tables.TransitionTables`: the solver on a small grid
of τ and of the κ ℓ_g factor per sample) and interpolated (PCHIP of ln L_c): a transition solve
costs ~0.1 s at n = 30, a solver run ~0.45 s per row (it adds the coarse solve and the band's
slopes), a profile hundreds of evaluations; the tables take 17 rows per sample (~8 s per
sample). Against direct solver runs on the bundled rods the interpolated L_c is within 0.5 % for
most τ and κ factors, 1.5 % at worst (τ just above 0, across the jump, and τ ≈ 4–6 1/m on the
κ ℓ_g = 3.2 rod), below the 1 % blur plus the 4–9 % material bands
(``tests/test_diagnosis_bend_twist.py``). The parameter's sd is the half-width of the
profile-likelihood interval ``Δχ² ≤ 1`` (binary data: the profile is flat within the brackets
and steep outside, so a curvature sd would mean nothing), not inflated by ``χ²/dof`` (the binary
deviance has no scale to estimate).

Selection as for the cantilever (:mod:`physval_data.diagnosis.selection`):
``ΔBIC = Δχ² − ln n``; declared above ``DETECTION_THRESHOLD`` = 6, candidates within
``DEGENERACY_THRESHOLD`` = 2 of the best reported as degenerate (their parameters listed too).

Modules: the catalogue in :mod:`~physval_data.protocols.bend_twist.catalogue`, the tabulated
transitions in :mod:`~physval_data.protocols.bend_twist.tables`, the likelihood and the fits in
:mod:`~physval_data.protocols.bend_twist.fit`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from physval_data.diagnosis.catalogue import effects_for
from physval_data.diagnosis.result import Diagnosis
from physval_data.diagnosis.selection import (
    OUTSIDE_CATALOGUE,
    marginal_note,
    settle_open_world,
)
from physval_data.protocols.bend_twist.catalogue import TORSION_NOTE, registered_effects
from physval_data.protocols.bend_twist.fit import deviance_adequacy, fit_effect, fit_none
from physval_data.protocols.bend_twist.readings import OBSERVATION_BLUR, bend_twist_data
from physval_data.protocols.bend_twist.tables import TransitionTables, build_tables

__all__ = ["BendTwistDiagnosis", "diagnose_bend_twist"]

# --- the diagnosis -------------------------------------------------------------------------------


@dataclass(kw_only=True)
class BendTwistDiagnosis(Diagnosis):
    """Outcome of a bend-twist diagnosis (same JSON contract as the cantilever's).

    Attributes
    ----------
    protocol : str
        ``"bend_twist"``.
    mismatch : bool
        Whether an effect was declared.
    effect : str
        The declared effect or ``"none"``.
    parameters : dict
        ``{effect: {value, sd, units}}`` of the declared effect and of those degenerate with it.
    located : list of BendTwistLocated
        Length ranges the reference cannot explain.
    fit_before, fit_after : FitResult
        The reference with nuisances and the declared effect's fit.
    fits : dict
        Every candidate's fit, by name (``none`` included).
    transitions : dict
        Fitted transition ``L_c e^η`` per sample, by candidate. [m]
    predicted : dict
        Transition per sample at the stated material (η = 0), by candidate. [m]
    candidates : list of tuple
        (effect, ΔBIC over none), best first.
    profiles : dict
        (θ, χ²) profile of each effect.
    data : BendTwistData
        What was fitted.
    tables : TransitionTables
        The tabulated transitions.
    seconds : float
        Wall time of the diagnosis. [s]
    degenerate_with : list of str
        Effects within the degeneracy threshold of the declared one.
    notes : list of str
        Caveats.
    criterion : str
        The selection rule.
    """

    transitions: dict[str, np.ndarray]
    predicted: dict[str, np.ndarray]
    profiles: dict[str, list[tuple[float, float]]]
    tables: TransitionTables
    seconds: float

    def extra_keys(self) -> dict:
        """What ``to_dict(extras=True)`` adds here: timing and the fitted transitions."""
        out = {}
        out["seconds"] = self.seconds
        out["solver_rows"] = self.tables.solver_rows
        out["transitions_m"] = {
            name: dict(zip(self.data.samples, map(float, values), strict=True))
            for name, values in self.transitions.items()}
        return out

    def format(self) -> str:
        """A human-readable summary."""
        from physval_data.protocols.bend_twist.suggest import format_suggestions

        d = self.data
        lines = [f"bend-twist diagnosis ({d.n_points} observations, {len(d.samples)} samples,"
                 f" {self.tables.solver_rows} solver rows, {self.seconds:.0f} s)",
                 f"  reference + material nuisances: deviance/dof = "
                 f"{self.fit_before.chi2_per_dof:.3g}"]
        for k, sample in enumerate(d.samples):
            lines.append(f"  {sample}: L_c predicted {self.predicted['none'][k] * 100:.2f} cm"
                         f", fitted {self.transitions['none'][k] * 100:.2f} cm (η = "
                         f"{self.fit_before.eta[k] / self.fit_before.eta_sd[k]:+.2f} sd)")
        lines += self.verdict_lines()
        for name, p in self.parameters.items():
            lines.append(f"  {name} = {p['value']:.3g} ± {p['sd']:.2g} {p['units']}")
        if self.degenerate_with:
            lines.append(f"  DEGENERATE: {self.effect} and {', '.join(self.degenerate_with)} "
                         "fit equally well; not told apart")
        if self.mismatch:
            lines.append(f"  after: deviance/dof = {self.fit_after.chi2_per_dof:.3g}")
        lines.append("  candidates (ΔBIC over none): " + ", ".join(
            f"{name} {delta:+.1f}" for name, delta in self.candidates))
        lines += format_suggestions(self)
        for loc in self.located:
            lines.append(f"  located: {loc.sample} L {loc.start * 100:.1f}–{loc.stop * 100:.1f}"
                         f" cm ({loc.points} observations {loc.kind} the predicted "
                         f"{loc.predicted * 100:.1f} cm)")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def plot(self, path: str | Path) -> Path:
        """Observations against length per sample with the transitions before and after
        (:func:`physval_data.protocols.bend_twist.plot.plot_bend_twist`)."""
        from physval_data.protocols.bend_twist.plot import plot_bend_twist

        return plot_bend_twist(self, path)


def diagnose_bend_twist(measured: xr.Dataset, solver=None, variant: dict | None = None,
                        tables: TransitionTables | None = None) -> BendTwistDiagnosis:
    """Diagnose a reduced bend-twist campaign against the torsion-free 3D rod.

    Parameters
    ----------
    measured : xarray.Dataset
        Output of :func:`physval_data.protocols.reduce_campaign` (``bend_twist``).
    solver : object, optional
        The model (default: the reference 3D rod,
        :class:`~physval_data.reference.rod3d_model.Rod3DReference`), see
        :func:`~physval_data.protocols.bend_twist.tables.build_tables`.
    variant : dict, optional
        Further solver variant values (``n_elements``).
    tables : TransitionTables, optional
        Precomputed transitions of this campaign (skips the solver).

    Returns
    -------
    BendTwistDiagnosis

    Raises
    ------
    ValueError
        If the dataset is not a bend-twist one.
    ConvergenceError
        If the reference transition cannot be solved.
    """
    from physval_data.diagnosis.selection import CRITERION, select_by_bic
    from physval_data.protocols.bend_twist.effects import ADDED_EFFECTS
    from physval_data.protocols.bend_twist.locate import locate_bend_twist

    start = time.perf_counter()
    data = bend_twist_data(measured)
    if tables is None:
        tables = build_tables(data, solver, variant)
    none, none_lc = fit_none(data, tables)
    fits, transitions, profiles = {"none": none}, {"none": none_lc}, {}
    predicted = {"none": tables.reference[0]}
    catalogue = registered_effects()
    left_out = [f"{name} left out: a bend-twist effect needs its physics (a BendTwistEffect "
                "with an apply)" for name in effects_for("bend_twist") if name not in catalogue]
    for name, spec in catalogue.items():
        try:
            if name in ADDED_EFFECTS:
                fits[name], transitions[name], profiles[name], predicted[name] = \
                    ADDED_EFFECTS[name](data, tables)
                continue
            if spec.apply is None:
                left_out.append(f"{name} left out: no apply and no fit of its own")
                continue
            fit, fitted, profile = fit_effect(data, tables, name)
            if not np.isfinite(fit.chi2):
                raise ValueError("its model gives non-finite transitions")
        except Exception as exc:  # noqa: BLE001 - a broken plug-in never stops the others
            left_out.append(f"{name} left out: {type(exc).__name__}: {exc}".replace("\n", " "))
            continue
        fits[name], transitions[name], profiles[name] = fit, fitted, profile
        predicted[name] = tables.at(name, fit.value)[0]
    chosen = select_by_bic(fits)
    candidates = chosen.candidates
    mismatch, effect = chosen.mismatch, chosen.effect
    degenerate = chosen.degenerate
    parameters = {name: {"value": fits[name].value, "sd": fits[name].sd,
                         "units": catalogue[name].units}
                  for name in ([effect] + degenerate if mismatch else [])}
    notes = list(data.notes) + left_out
    notes.append(f"observations: probit P(3D) = Phi((L - L_c e^eta)/s), s from the length sd and "
                 f"a {OBSERVATION_BLUR:g} relative blur; chi2 = deviance + nuisance prior")
    if "intrinsic_torsion" in parameters:
        notes.append(f"intrinsic_torsion: {TORSION_NOTE}")
    if data.n_points < 4 or len(data.samples) == 1:
        notes.append("few observations: a bracket per sample at most; the reference is tested "
                     "only against its material band")
    adequacy = {name: deviance_adequacy(data, fits[name], tables) for name in ("none", effect)}
    if not adequacy[effect].adequate:  # two effects at once?
        from physval_data.protocols.bend_twist.combinations import settle_pairs

        paired, pair_parameters = settle_pairs(data, tables, fits, transitions, predicted,
                                               adequacy, effect,
                                               # pairs: scored without refit (a pair's
                                               # value is not one table coordinate)
                                               lambda fit: deviance_adequacy(data, fit))
        candidates = sorted(((name, float(none.bic - fit.bic)) for name, fit in fits.items()),
                            key=lambda item: -item[1])
        if pair_parameters is not None:
            effect, mismatch, parameters, degenerate = paired, True, pair_parameters, []
    marginal = marginal_note(effect, mismatch, adequacy[effect])
    if marginal is not None:  # adequate, but only just: say it may be outside the catalogue
        degenerate = [*degenerate, OUTSIDE_CATALOGUE]
        notes.append(marginal)
    result = BendTwistDiagnosis(
        protocol="bend_twist", mismatch=bool(mismatch), effect=effect, parameters=parameters,
        located=locate_bend_twist(data, tables, none), fit_before=none,
        fit_after=fits[effect], fits=fits, transitions=transitions, predicted=predicted,
        candidates=candidates, profiles=profiles, data=data, tables=tables,
        seconds=time.perf_counter() - start, degenerate_with=degenerate, notes=notes,
        criterion=CRITERION, candidate_adequacy=adequacy)
    return settle_open_world(result, adequacy["none"], adequacy[effect])
