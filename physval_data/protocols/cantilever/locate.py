"""Locating systematic misfit: runs test and best-segment scan of standardized residuals.

The residuals are the whitened ``z`` of the reference fitted with its material nuisances (data
minus model, in sd), per sample and pooled over all samples, for H/L and W/L, each series
ordered by Γ. A range is *systematic* when the best contiguous segment of at least
``min(3, m)`` points has ``|Σ z| / √(length)`` beyond the Bonferroni threshold for every
segment of every series scanned (familywise level ``level``, 1 % by default): a single large
reading cannot pass unless it is very extreme, a coherent drift of moderate residuals does.
The Wald–Wolfowitz runs test on the signs is reported beside it.

A campaign-wide rigidity error leaves no systematic residual: the per-sample nuisances absorb
it and are pulled away from their priors instead. A sample whose fitted log-Γ factor lies
beyond the Bonferroni threshold of its prior (same level, over the samples) is located with
variable ``"rigidity_nuisance"`` over its whole Γ range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri  # normal cdf and quantile (scipy.stats is slow to import)

from physval_data.diagnosis.scan import best_segment, runs_test
from physval_data.protocols.cantilever.effects import CantileverData

__all__ = ["Located", "locate", "scan_p_value"]

VARIABLES = ("H_over_L", "W_over_L")
"""Names of the two observables, in the column order of the residuals."""

NUISANCE = "rigidity_nuisance"
"""Variable name of a located sample whose material nuisance is pulled beyond its prior."""

ALL_SAMPLES = "all"
"""Sample label of the series pooling every sample."""


@dataclass(frozen=True)
class Located:
    """A range of Γ over which one observable departs systematically.

    Attributes
    ----------
    sample : str
        Sample identifier, or ``"all"`` for the pooled series.
    variable : str
        ``"H_over_L"``, ``"W_over_L"``, or ``"rigidity_nuisance"`` (the sample's fitted log-Γ
        factor is beyond its prior).
    start, stop : float
        Γ at the first and last point of the range. [-]
    points : int
        Points in the range. [-]
    mean_z : float
        Mean standardized residual (data − model) over the range; for a nuisance, the fitted
        log-Γ factor over its prior sd. [sd]
    statistic : float
        ``|Σ z| / √points``. [sd]
    threshold : float
        Value the statistic had to exceed. [sd]
    runs_p : float
        Two-sided p-value of the runs test on the whole series. [-]
    """

    sample: str
    variable: str
    start: float
    stop: float
    points: int
    mean_z: float
    statistic: float
    threshold: float
    runs_p: float

    def to_dict(self) -> dict:
        """The JSON contract entry: ``sample``, ``variable``, ``from``, ``to`` (Γ)."""
        return {"sample": self.sample, "variable": self.variable,
                "from": float(self.start), "to": float(self.stop)}


def _segments(m: int, min_length: int) -> int:
    k = m - min_length + 1
    return max(0, k * (k + 1) // 2)


def _series(data: CantileverData, z: np.ndarray) -> list:
    """(sample, variable, order, values) per sample and pooled, each ordered by Γ."""
    groups = [(name, np.flatnonzero(data.sample_index == k))
              for k, name in enumerate(data.samples)]
    groups = [(name, members) for name, members in groups if members.size]
    if len(data.samples) > 1:
        groups.append((ALL_SAMPLES, np.arange(data.n_points)))
    series = []
    for name, members in groups:
        order = members[np.argsort(data.gamma[members], kind="stable")]
        for column, variable in enumerate(VARIABLES):
            series.append((name, variable, order, z[order, column]))
    return series


def scan_p_value(data: CantileverData, z: np.ndarray, eta: np.ndarray | None = None) -> float:
    """Familywise p-value of the strongest systematic range (the scan of :func:`locate`).

    The Bonferroni bound over every segment of every series, and over the samples' nuisance
    pulls: a fit whose residuals hold a coherent drift, or whose nuisances are pulled beyond
    their priors, has a small value even where its χ² alone looks acceptable.

    Parameters
    ----------
    data : CantileverData
        The campaign.
    z : numpy.ndarray
        Standardized residuals of the fit, shape (N, 2). [sd]
    eta : numpy.ndarray, optional
        Its fitted log-Γ factors per sample. [-]

    Returns
    -------
    float
        p-value in [0, 1]. [-]
    """
    series = _series(data, z)
    total = sum(_segments(len(s[3]), min(3, len(s[3]))) for s in series)
    p_values = [1.0]
    if total:
        best = max(best_segment(values, min(3, values.size))[2] for *_, values in series)
        p_values.append(min(1.0, 2 * total * float(ndtr(-best))))
    free = np.flatnonzero(data.eta_sd > 0)
    if eta is not None and free.size:
        pull = float(np.max(np.abs(np.asarray(eta)[free] / data.eta_sd[free])))
        p_values.append(min(1.0, 2 * free.size * float(ndtr(-pull))))
    return min(1.0, (len(p_values) - 1) * min(p_values)) if len(p_values) > 1 else 1.0


def locate(data: CantileverData, z: np.ndarray, level: float = 0.01,
           eta: np.ndarray | None = None) -> list[Located]:
    """Ranges of Γ, per sample and pooled, where the residuals are systematic.

    Parameters
    ----------
    data : CantileverData
        The campaign.
    z : numpy.ndarray
        Standardized residuals (data − model) of the reference fit, shape (N, 2). [sd]
    level : float
        Familywise probability of flagging a range in a campaign that fits. [-]
    eta : numpy.ndarray, optional
        Fitted log-Γ factors per sample of the same fit (to locate pulled nuisances). [-]

    Returns
    -------
    list of Located
        Strongest first.
    """
    series = _series(data, z)
    total = sum(_segments(len(s[3]), min(3, len(s[3]))) for s in series)
    if total == 0:
        return []
    threshold = float(ndtri(1 - level / (2 * total)))
    found = []
    for name, variable, order, values in series:
        min_length = min(3, values.size)
        start, stop, statistic = best_segment(values, min_length)
        if statistic > threshold:
            found.append(Located(
                sample=name, variable=variable, start=float(data.gamma[order[start]]),
                stop=float(data.gamma[order[stop]]), points=stop - start + 1,
                mean_z=float(np.mean(values[start:stop + 1])), statistic=statistic,
                threshold=threshold, runs_p=runs_test(values)))
    free = np.flatnonzero(data.eta_sd > 0)
    if eta is not None and free.size:
        limit = float(ndtri(1 - level / (2 * free.size)))
        for k in free:
            pull = float(eta[k] / data.eta_sd[k])
            gamma = data.gamma[data.sample_index == k]
            if abs(pull) > limit and gamma.size:
                found.append(Located(
                    sample=data.samples[k], variable=NUISANCE, start=float(gamma.min()),
                    stop=float(gamma.max()), points=int(gamma.size), mean_z=pull,
                    statistic=abs(pull), threshold=limit, runs_p=1.0))
    return sorted(found, key=lambda loc: -loc.statistic)
