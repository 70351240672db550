"""Running a per-sample solver over a cantilever sweep (shared by the built-in solvers)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from physval_data.errors import ConvergenceError


def run_by_sample(
    inputs: pd.DataFrame, solve_sample: Callable[[pd.DataFrame], list[tuple[float, float]]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Call ``solve_sample(rows)`` for each sample's rows; collect H, W and convergence flags.

    A sample whose solve raises :class:`ConvergenceError` is retried point by point, so that
    one hard case flags only itself; its points get NaN and ``converged = False``.

    Returns
    -------
    H, W : numpy.ndarray
        Per input row. [m]
    converged : numpy.ndarray of bool
    messages : list of str
        One line per case that did not converge.
    """
    H = np.full(len(inputs), np.nan)
    W = np.full(len(inputs), np.nan)
    converged = np.zeros(len(inputs), dtype=bool)
    messages: list[str] = []
    positions = pd.Series(np.arange(len(inputs)), index=inputs.index)
    for _, rows in inputs.groupby("sample_id", sort=False):
        where = positions[rows.index].to_numpy()
        try:
            results = solve_sample(rows)
            groups = [(where, results)]
        except ConvergenceError:
            groups = []
            for k, (label, row) in zip(where, rows.iterrows(), strict=True):
                try:
                    groups.append((np.array([k]), solve_sample(rows.loc[[label]])))
                except ConvergenceError as exc:
                    messages.append(f"{row['sample_id']} L={row['length']:.4g} m: {exc}")
        for index, results in groups:
            for k, (h, w) in zip(index, results, strict=True):
                H[k], W[k], converged[k] = h, w, True
    return H, W, converged, messages
