"""How well proposed readings separate a diagnosis's rivals (shared by every protocol's
``suggest_measurements``).

Each protocol predicts, per rival model, its observable at every proposed reading and says how
far apart two predictions are in expected Δχ² (a whitened squared difference, or an expected
deviance gain for binary observations). This module pairs the rivals and picks the leading
pair, the declared answer and its closest rival, by which the readings are ranked.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["pair_separations"]


def pair_separations(names: Sequence[str], separation: Callable[[str, str], np.ndarray]
                     ) -> tuple[dict[str, np.ndarray], str | None]:
    """Expected Δχ² per proposed reading between every pair of rivals, and the leading pair.

    Parameters
    ----------
    names : sequence of str
        The rivals, the declared answer first, then by ΔBIC (only those with a prediction).
    separation : callable
        ``separation(a, b)`` → expected Δχ² per proposed reading between rivals ``a`` and
        ``b``. [-]

    Returns
    -------
    by_pair : dict
        ``"a vs b"`` → expected Δχ² per reading, pairs in the order of ``names``.
    leading : str or None
        ``"answer vs closest rival"``; None with fewer than two rivals.
    """
    pairs = list(itertools.combinations(names, 2))
    by_pair = {f"{a} vs {b}": separation(a, b) for a, b in pairs}
    return by_pair, (f"{pairs[0][0]} vs {pairs[0][1]}" if pairs else None)
