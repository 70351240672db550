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
confident answer. The check needs nothing but the declared effect's own model: no other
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

__all__ = ["SampleConsistency", "per_sample_effect", "sample_consistency"]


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


def sample_consistency(data: CantileverData, white: Whitener, effect: Effect,
                       shared: FitResult) -> SampleConsistency | None:
    """Refit ``effect`` with one value per sample and test the shared value.

    Parameters
    ----------
    data, white : CantileverData, Whitener
        The campaign and its noise model.
    effect : Effect
        The declared effect.
    shared : FitResult
        Its fit with one shared value (the per-sample fit starts there).

    Returns
    -------
    SampleConsistency or None
        None with fewer than two samples, or when the refit fails.
    """
    samples = [k for k in range(len(data.samples)) if np.any(data.sample_index == k)]
    if len(samples) < 2:
        return None
    variants = tuple(per_sample_effect(effect, k, data.samples[k]) for k in samples)
    fit = safe_fit(data, white, variants, shared.eta, tuple([shared.value] * len(variants)),
                   [])
    if fit is None:
        return None
    statistic = max(0.0, shared.chi2 - fit.chi2)
    dof = len(samples) - 1
    return SampleConsistency(statistic, dof, float(chdtrc(dof, statistic)), fit.values)
