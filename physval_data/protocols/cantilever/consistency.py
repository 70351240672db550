"""Posterior-predictive check of a declared effect: does one shared value fit every sample?

Every catalogued cantilever effect is shared by the samples of a campaign (one clamp, one
camera, one stated modulus scale). Physics the catalogue lacks can still be mimicked by a
catalogued effect on the whole campaign (a clamp lip by a compliant clamp: both lengthen the
strip at the clamp to first order), but the mimicry needs a different value on each sample
when the samples differ (a compliant clamp acts as a lip of B/(k w), which varies with each
sample's rigidity per width). So the declared effect is refitted with one parameter per
sample (the same nuisances), and the drop in χ² is tested against the χ² law with S − 1
degrees of freedom (S samples). A shared effect that is the physics passes; one whose
samples disagree at :data:`~physval_data.diagnosis.selection.ADEQUACY_LEVEL` is not a
confident answer. A declared pair is checked member by member (the other member shared),
Bonferroni over the two. The check needs nothing but the declared effect's own model: no other
effect, left out of the catalogue or not, is consulted.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.special import chdtrc

from physval_data.diagnosis.selection import ADEQUACY_LEVEL, FitResult
from physval_data.protocols.cantilever.combinations import safe_fit
from physval_data.protocols.cantilever.effects import CantileverData, Effect
from physval_data.protocols.cantilever.fit import Whitener

__all__ = ["NuisancePulls", "SampleConsistency", "nuisance_pulls", "per_sample_effect",
           "sample_consistency"]


@dataclass(frozen=True)
class SampleConsistency:
    """Outcome of the per-sample refit of a declared effect.

    Attributes
    ----------
    statistic : float
        χ²(shared value) − χ²(one value per sample). [-]
    dof : int
        Number of samples minus one. [-]
    p_value : float
        Probability of a drop at least this large if the shared effect were right. [-]
    values : tuple of float
        The per-sample internal values, in sample order (NaN for a sample it does not act
        on). [-]
    """

    statistic: float
    dof: int
    p_value: float
    values: tuple[float, ...]

    @property
    def consistent(self) -> bool:
        """Whether one shared value fits every sample at the adequacy level."""
        return self.p_value >= ADEQUACY_LEVEL


def per_sample_effect(effect: Effect, sample: int, name: str) -> Effect:
    """The effect switched on for one sample's points only (its own parameter)."""
    def apply(data: CantileverData, inputs: dict, value: float, e: np.ndarray) -> None:
        before = {key: array.copy() for key, array in inputs.items()}
        effect.apply(data, inputs, value, e)
        others = data.sample_index != sample
        for key, array in inputs.items():
            array[others] = before[key][others]

    return replace(effect, name=f"{effect.name}[{name}]", apply=apply)


def sample_consistency(data: CantileverData, white: Whitener,
                       effect: Effect | tuple[Effect, ...],
                       shared: FitResult) -> SampleConsistency | None:
    """Refit the declared effect (or each member of a declared combination in turn) with one
    value per sample and test the shared value.

    Parameters
    ----------
    data, white : CantileverData, Whitener
        The campaign and its noise model.
    effect : Effect or tuple of Effect
        The declared effect, or the members of a declared combination (in the fit's order).
    shared : FitResult
        Its fit with one shared value per effect (the per-sample fits start there).

    Returns
    -------
    SampleConsistency or None
        For a combination, the member with the smallest p-value, its p multiplied by the
        number of members (Bonferroni). None with fewer than two samples. A refit that fails,
        or ends above the shared fit it is nested in and started from (an optimiser failure),
        gives a p-value of NaN: the check could not be evaluated.
    """
    members = (effect,) if isinstance(effect, Effect) else tuple(effect)
    samples = [k for k in range(len(data.samples)) if np.any(data.sample_index == k)]
    if len(samples) < 2:
        return None
    shared_values = shared.values if shared.values else (shared.value,)
    worst: SampleConsistency | None = None
    for j, member in enumerate(members):
        variants = tuple(per_sample_effect(member, k, data.samples[k]) for k in samples)
        others = tuple(m for i, m in enumerate(members) if i != j)
        starts = (*[shared_values[j]] * len(variants),
                  *(v for i, v in enumerate(shared_values) if i != j))
        fit = safe_fit(data, white, variants + others, shared.eta, starts, [])
        if fit is None or fit.chi2 > shared.chi2 + 1e-6 * max(1.0, shared.chi2):
            return SampleConsistency(float("nan"), len(samples) - 1, float("nan"), ())
        statistic = max(0.0, shared.chi2 - fit.chi2)
        dof = len(samples) - 1
        p_value = min(1.0, len(members) * float(chdtrc(dof, statistic)))
        if worst is None or p_value < worst.p_value:
            worst = SampleConsistency(statistic, dof, p_value, fit.values[:len(variants)])
    return worst


@dataclass(frozen=True)
class NuisancePulls:
    """How far a fit moved the samples' stated materials: the nuisance pulls.

    Attributes
    ----------
    statistic : float
        Σ (η_s / σ_η,s)² over the samples with a material prior: the fitted log-Γ factors
        in units of their prior sds (the nuisance part of the fit's χ²). [-]
    dof : int
        Number of samples with a prior. [-]
    p_value : float
        χ² survival function of ``statistic`` on ``dof``. [-]
    pulls : tuple of float
        η_s / σ_η,s per sample with a prior, in sample order. [-]
    """

    statistic: float
    dof: int
    p_value: float
    pulls: tuple[float, ...]


def nuisance_pulls(data: CantileverData, fit: FitResult) -> NuisancePulls | None:
    """Test the declared fit's material nuisances against their stated priors.

    The adequacy test counts the prior terms among all the readings' χ² (two per point), so
    an answer can pass it while leaning on every sample's materials at two or three sds at
    once: the common-mode shift a missing effect leaves when the declared one does not
    reproduce it (measured on the open-world benchmark: a clamp lip left out and named a
    height datum pulled the three samples' Γ by −1.8, −1.6 and −2.6 sds). Here those terms
    alone are tested against the χ² law with one degree of freedom per sample. The fitted
    pulls are shrunk towards 0 by the data, so the law is an upper bound under a right answer.

    Parameters
    ----------
    data : CantileverData
        The campaign (``eta_sd``: the prior sds; 0 for a sample without material sds).
    fit : FitResult
        The declared model's fit.

    Returns
    -------
    NuisancePulls or None
        None when no sample has a material prior (simulated data, or no sds stated).
    """
    prior = np.asarray(data.eta_sd, dtype=float)
    stated = prior > 0.0
    if not np.any(stated):
        return None
    pulls = np.asarray(fit.eta, dtype=float)[stated] / prior[stated]
    statistic = float(np.sum(pulls**2))
    dof = int(stated.sum())
    return NuisancePulls(statistic, dof, float(chdtrc(dof, statistic)),
                         tuple(float(v) for v in pulls))
