"""The locate scan every protocol's diagnosis shares: a runs test of residual signs and the
most significant contiguous segment of whitened residuals."""

from __future__ import annotations

import numpy as np
from scipy.special import ndtr  # normal cdf (scipy.stats is slow to import)

__all__ = ["best_segment", "runs_test"]


def runs_test(z: np.ndarray) -> float:
    """Two-sided p-value of the Wald–Wolfowitz runs test on the signs of ``z``.

    Parameters
    ----------
    z : numpy.ndarray
        A series in order. [-]

    Returns
    -------
    float
        p-value (1 when the series is too short or has a single sign: no evidence). [-]
    """
    signs = np.sign(z[z != 0])
    n_pos = int(np.sum(signs > 0))
    n_neg = int(np.sum(signs < 0))
    n = n_pos + n_neg
    if n_pos == 0 or n_neg == 0 or n < 3:
        return 1.0
    runs = 1 + int(np.sum(signs[1:] != signs[:-1]))
    mean = 1 + 2 * n_pos * n_neg / n
    var = 2 * n_pos * n_neg * (2 * n_pos * n_neg - n) / (n**2 * (n - 1))
    if var <= 0:
        return 1.0
    return float(2 * ndtr(-abs(runs - mean) / np.sqrt(var)))


def best_segment(z: np.ndarray, min_length: int) -> tuple[int, int, float]:
    """Contiguous segment maximising ``|Σ z| / √length``.

    Parameters
    ----------
    z : numpy.ndarray
        A series in order. [-]
    min_length : int
        Shortest segment considered. [-]

    Returns
    -------
    start, stop : int
        Indices of the first and last point (inclusive).
    statistic : float
        The maximum. [-]
    """
    m = z.size
    cumulative = np.concatenate([[0.0], np.cumsum(z)])
    i, j = np.triu_indices(m + 1, k=min_length)
    stat = np.abs(cumulative[j] - cumulative[i]) / np.sqrt(j - i)
    best = int(np.argmax(stat))
    return int(i[best]), int(j[best] - 1), float(stat[best])
