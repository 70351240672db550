"""The open-world verdict every protocol's diagnosis ends with: is the settled model adequate?

A diagnosis picks the best catalogued explanation by an information criterion (ΔBIC over the
reference). That answers "which of these fits best", not "does it fit": an effect outside the
catalogue, or two at once, still has a best single candidate. So the model a diagnosis
settles on is tested for goodness of fit at :data:`ADEQUACY_LEVEL`:

* Gaussian readings (cantilever, lateral buckling, stick-slip): χ² (the nuisance prior terms
  included, each balancing its nuisance) against the χ² law with ``n − k`` degrees of freedom,
  ``n`` the readings and ``k`` the effect parameters; for the cantilever together with the
  scan for systematic residual ranges of
  :func:`~physval_data.protocols.cantilever.locate.scan_p_value`
  (Bonferroni over the two, :func:`combined_adequacy`), since a smooth misfit spread over many
  readings can hide in a χ² that looks acceptable;
* binary observations (bend-twist), where the deviance has no χ² law: a parametric bootstrap
  of the deviance from the fitted probabilities (:func:`bootstrap_adequacy`).

If the settled model is not adequate and nothing better is, the verdict is
``"unexplained"`` (:data:`UNEXPLAINED`): there is a mismatch, the catalogue does not explain
it, and the candidates are only partial explanations.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import chdtrc  # χ² survival; scipy.stats costs ~0.4 s to import

__all__ = ["ADEQUACY_LEVEL", "CRITERION", "DEGENERACY_THRESHOLD", "DETECTION_THRESHOLD",
           "MARGINAL_LEVEL", "OUTSIDE_CATALOGUE", "UNEXPLAINED", "Adequacy", "FitResult",
           "Selection", "bootstrap_adequacy", "chi2_adequacy", "combined_adequacy",
           "degenerate_with", "marginal_note", "select_by_bic", "settle_open_world",
           "settle_simulated"]

ADEQUACY_LEVEL = 0.01
"""A model whose goodness-of-fit p-value is below this level is declared inadequate. [-]"""

DETECTION_THRESHOLD = 6.0
"""ΔBIC over ``none`` above which an effect is declared. [-]"""

DEGENERACY_THRESHOLD = 2.0
"""Candidates within this ΔBIC of the best are reported as degenerate with it. [-]"""

MARGINAL_LEVEL = 0.05
"""A declared answer whose goodness-of-fit p-value is below this (but above the adequacy
level) is reported degenerate with :data:`OUTSIDE_CATALOGUE`: measured on the open-world
benchmark, such marginal fits are where effects outside the catalogue get a wrong name. [-]"""

OUTSIDE_CATALOGUE = "outside_catalogue"
"""Degeneracy entry: the data fit an effect outside the catalogue as well."""

CRITERION = (f"BIC = chi2 + k ln n (n readings, nuisances common to all candidates); an effect "
             f"is declared when BIC(none) - BIC(effect) > {DETECTION_THRESHOLD:g}; candidates "
             f"within {DEGENERACY_THRESHOLD:g} of the best are reported as degenerate; the "
             f"settled model must be adequate (chi2 goodness of fit p >= {ADEQUACY_LEVEL:g}), "
             "else pairs of effects are tried (declared when they beat it by the same "
             f"{DETECTION_THRESHOLD:g} and are adequate), else the verdict is 'unexplained'")

UNEXPLAINED = "unexplained"
"""The verdict when no catalogued effect or combination fits the data adequately."""


@dataclass(frozen=True)
class FitResult:
    """One fitted candidate.

    Attributes
    ----------
    effect : str
        Effect name, ``"none"`` for the reference with nuisances only, or the names of a
        combination joined by ``+``.
    value, sd : float
        Fitted internal coordinate of the (first) effect and its sd (NaN for ``none``).
    eta, eta_sd : numpy.ndarray
        Fitted log-Γ factor per sample and its sd. [-]
    chi2 : float
        Whitened data residuals squared plus the nuisance prior terms. [-]
    chi2_data : float
        Data part of ``chi2``. [-]
    n_data : int
        Number of readings (2 per point). [-]
    n_params : int
        Effect parameters (0 or 1). [-]
    z : numpy.ndarray
        Whitened residuals per point, shape (N, 2) (data − model, in sd). [-]
    model : numpy.ndarray
        Fitted H/L and W/L per point, shape (N, 2). [-]
    success : bool
        Whether the optimiser reported convergence and the model could be solved.
    evaluations : int
        Model evaluations used. [-]
    values, sds : tuple of float
        Internal coordinate and sd of every effect of a combination (in its order). [-]
    """

    effect: str
    value: float
    sd: float
    eta: np.ndarray
    eta_sd: np.ndarray
    chi2: float
    chi2_data: float
    n_data: int
    n_params: int
    z: np.ndarray
    model: np.ndarray
    success: bool
    evaluations: int
    values: tuple[float, ...] = ()
    sds: tuple[float, ...] = ()

    @property
    def bic(self) -> float:
        """Bayesian information criterion χ² + k ln n (the nuisances are left out of k)."""
        return self.chi2 + self.n_params * np.log(self.n_data)

    @property
    def dof(self) -> int:
        """Degrees of freedom n − k (each nuisance's prior term balances its parameter)."""
        return max(1, self.n_data - self.n_params)

    @property
    def chi2_per_dof(self) -> float:
        """χ² / (n − k) (the prior terms balance the nuisance parameters)."""
        return self.chi2 / self.dof


@dataclass(frozen=True)
class Adequacy:
    """Goodness of fit of one fitted model.

    Attributes
    ----------
    p_value : float
        Probability of a misfit at least this large if the model were right. [-]
    adequate : bool
        ``p_value >= level``.
    method : str
        ``"chi2"`` or ``"bootstrap"``.
    level : float
        The stated level. [-]
    """

    p_value: float
    adequate: bool
    method: str
    level: float = ADEQUACY_LEVEL

    def to_dict(self) -> dict:
        """``{"p_value", "adequate"}`` for the JSON contract."""
        p = float(self.p_value)
        return {"p_value": p if np.isfinite(p) else None, "adequate": bool(self.adequate)}


@dataclass(frozen=True)
class Selection:
    """The information-criterion choice among a catalogue's fitted candidates.

    Attributes
    ----------
    effect : str
        The declared candidate, or the reference's name when none is declared.
    mismatch : bool
        Whether the best candidate beats the reference by more than
        :data:`DETECTION_THRESHOLD` in BIC.
    delta : dict
        ΔBIC = BIC(reference) − BIC(candidate) per candidate (the reference's is 0). [-]
    candidates : list of (str, float)
        Every candidate with its ΔBIC, best first (the reference included).
    degenerate : list of str
        The other candidates within :data:`DEGENERACY_THRESHOLD` of the declared one (empty
        without a mismatch).
    best : str
        The best candidate other than the reference, declared or not.
    """

    effect: str
    mismatch: bool
    delta: dict[str, float]
    candidates: list[tuple[str, float]]
    degenerate: list[str]
    best: str


def degenerate_with(delta: dict[str, float], effect: str, among: Any = None,
                    reference: str = "none") -> list[str]:
    """The candidates (of ``among``, default all) whose ΔBIC lies within
    :data:`DEGENERACY_THRESHOLD` of ``effect``'s, best first (the reference and ``effect``
    itself left out)."""
    chosen = delta[effect]
    ranked = sorted(delta.items(), key=lambda item: -item[1])
    return [name for name, d in ranked
            if name not in (reference, effect) and (among is None or name in among)
            and chosen - d < DEGENERACY_THRESHOLD]


def select_by_bic(fits: dict[str, Any], reference: str = "none") -> Selection:
    """Every protocol's selection rule (module doc, :data:`CRITERION`): the candidate with the
    largest ΔBIC over the reference is declared when that ΔBIC exceeds
    :data:`DETECTION_THRESHOLD`; candidates within :data:`DEGENERACY_THRESHOLD` of it are
    reported as degenerate with it.

    Parameters
    ----------
    fits : dict
        Candidate name -> fit with a ``bic`` (the reference's among them).
    reference : str
        Name of the reference fit (no effect, nuisances only).

    Returns
    -------
    Selection
    """
    delta = {name: float(fits[reference].bic - fit.bic) for name, fit in fits.items()}
    candidates = sorted(delta.items(), key=lambda item: -item[1])
    effects = [(name, d) for name, d in candidates if name != reference]
    best, best_delta = effects[0] if effects else (reference, 0.0)
    mismatch = best != reference and best_delta > DETECTION_THRESHOLD
    effect = best if mismatch else reference
    degenerate = degenerate_with(delta, effect, reference=reference) if mismatch else []
    return Selection(effect, mismatch, delta, candidates, degenerate, best)


def chi2_adequacy(fit: Any, level: float = ADEQUACY_LEVEL) -> Adequacy:
    """χ² goodness of fit of a fitted model with Gaussian readings.

    Parameters
    ----------
    fit : object
        Has ``chi2`` (data plus nuisance prior terms), ``n_data`` and ``n_params``.
    level : float
        Adequacy level. [-]

    Returns
    -------
    Adequacy
    """
    dof = max(1, int(fit.n_data) - int(fit.n_params))
    chi2 = float(fit.chi2)
    p_value = float(chdtrc(dof, chi2)) if np.isfinite(chi2) else 0.0
    return Adequacy(p_value, p_value >= level, "chi2", level)


def combined_adequacy(chi2: Adequacy, scan_p: float, level: float = ADEQUACY_LEVEL
                      ) -> Adequacy:
    """χ² and a residual-structure scan together, Bonferroni over the two.

    Parameters
    ----------
    chi2 : Adequacy
        The χ² test of the fit.
    scan_p : float
        Familywise p-value of the strongest systematic range of its residuals. [-]
    level : float
        Adequacy level of the pair. [-]

    Returns
    -------
    Adequacy
        ``p = min(1, 2 min(p_χ², p_scan))``, method ``"chi2+scan"``.
    """
    p_value = min(1.0, 2.0 * min(chi2.p_value, scan_p))
    return Adequacy(p_value, p_value >= level, "chi2+scan", level)


def bootstrap_adequacy(statistic: float, draw: Callable[[np.random.Generator], float],
                       replicates: int = 400, seed: int = 20260, level: float = ADEQUACY_LEVEL
                       ) -> Adequacy:
    """Parametric-bootstrap goodness of fit: the share of replicates misfitting at least as much.

    Parameters
    ----------
    statistic : float
        The observed misfit (e.g. a deviance plus prior terms). [-]
    draw : callable
        ``draw(rng)`` simulates one data set from the fitted model and returns its misfit
        under the same model.
    replicates : int
        Number of simulated data sets. [-]
    seed : int
        Seed (a rerun gives the same p-value).
    level : float
        Adequacy level. [-]

    Returns
    -------
    Adequacy
        p = (1 + #{replicate ≥ observed}) / (1 + replicates).
    """
    rng = np.random.default_rng(seed)
    values = np.array([draw(rng) for _ in range(replicates)])
    p_value = float((1 + np.sum(values >= statistic)) / (1 + replicates))
    return Adequacy(p_value, p_value >= level, "bootstrap", level)


def marginal_note(effect: str, mismatch: bool, settled: Adequacy | None) -> str | None:
    """The note of a declared answer adequate at :data:`ADEQUACY_LEVEL` but not at
    :data:`MARGINAL_LEVEL` (then reported degenerate with :data:`OUTSIDE_CATALOGUE`, as the
    cantilever's diagnosis does); None otherwise."""
    if not (mismatch and settled is not None and settled.adequate
            and settled.p_value < MARGINAL_LEVEL):
        return None
    return (f"{effect}: adequate at the {settled.level:g} level but not at {MARGINAL_LEVEL:g} "
            f"(p = {settled.p_value:.2g}): physics outside the catalogue fits as well as this "
            "answer can be told from here")


def settle_open_world(diagnosis: Any, before: Adequacy, after: Adequacy,
                      what: str = "catalogue", explained: bool | None = None) -> Any:
    """Attach the adequacy of the reference and settled fits; say ``unexplained`` when the
    settled fit is inadequate.

    Parameters
    ----------
    diagnosis : dataclass instance
        A protocol's diagnosis with ``effect``, ``mismatch``, ``parameters``, ``notes``,
        ``adequacy_before`` and ``adequacy_after`` fields.
    before, after : Adequacy
        Of the reference (nuisances only) and of the settled fit.
    what : str
        What was searched (for the note).
    explained : bool, optional
        Whether the settled model was adequate, when ``after`` is that of a different fit
        (the best partial explanation shown instead); default ``after.adequate``.

    Returns
    -------
    The diagnosis, replaced.
    """
    notes = list(diagnosis.notes)
    changes: dict[str, Any] = {"adequacy_before": before, "adequacy_after": after}
    if not (after.adequate if explained is None else explained):
        partial = diagnosis.effect
        notes.append(
            f"{UNEXPLAINED}: the model the {what} settles on does not fit the data at the "
            f"{after.level:g} level ({after.method}); best partial explanation {partial} "
            f"(p = {after.p_value:.2g}). The candidates are partial explanations only; the "
            "physics left out may be outside the catalogue")
        changes.update(effect=UNEXPLAINED, mismatch=True, parameters={})
        if hasattr(diagnosis, "degenerate_with"):
            changes["degenerate_with"] = []
    changes["notes"] = notes
    return dataclasses.replace(diagnosis, **changes)


def settle_simulated(diagnosis: Any, against: str) -> Any:
    """For a simulator's own output: no mismatch when the reference already fits it.

    Discretisation errors are smooth and systematic, so some smooth effect always "explains"
    them by ΔBIC while being physically negligible; an output whose reference fit is adequate
    (within the numerical sd it was given) therefore misses no physics.

    Parameters
    ----------
    diagnosis : Diagnosis
        A protocol's diagnosis of simulated data (a dataclass with ``adequacy_before``,
        ``mismatch``, ``fit_before``, ``fit_after`` and ``notes``).
    against : str
        What the sd of the simulated results was, for the note (e.g. "the solver's own
        numerical uncertainty").

    Returns
    -------
    Diagnosis
        ``none`` (fit after = fit before) when the reference fit is adequate, else the same
        diagnosis; a note gives the reference's p-value either way.
    """
    before = diagnosis.adequacy_before
    note = f"simulated data: the reference's goodness of fit against {against} p = " \
           f"{before.p_value:.3g}"
    if before.adequate and diagnosis.mismatch:
        note += (f"; consistent at the {before.level:g} level, so the best candidate "
                 f"({diagnosis.fit_after.effect}) is not declared")
        return dataclasses.replace(diagnosis, mismatch=False, effect="none", parameters={},
                                   fit_after=diagnosis.fit_before, degenerate_with=[],
                                   adequacy_after=before, notes=[*diagnosis.notes, note])
    return dataclasses.replace(diagnosis, notes=[*diagnosis.notes, note])

