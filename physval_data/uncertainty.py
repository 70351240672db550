"""First-order propagation of independent standard deviations, and its Monte Carlo check.

Every reduced quantity carries a standard deviation. The method (stated in each dataset's
``uncertainty_method`` attribute): linear (first-order Taylor) propagation of independent input
standard deviations, sd_f² = Σ_i (∂f/∂x_i · sd_i)², with the partial derivatives taken by central
finite differences of step 1e-3·sd_i on the vectorised reduction itself, so the formula that
computes a value is the one that is differentiated.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

FIRST_ORDER_METHOD = (
    "first-order propagation of independent input standard deviations; partial derivatives by"
    " central finite differences (step 1e-3 sd) of the reduction"
)

ArrayMap = Mapping[str, np.ndarray]


def propagate(
    function: Callable[..., np.ndarray], values: ArrayMap, sds: ArrayMap
) -> tuple[np.ndarray, np.ndarray]:
    """Value and first-order standard deviation of a vectorised function of independent inputs.

    Parameters
    ----------
    function : callable
        ``function(**values) -> array``; must broadcast over its arguments.
    values : mapping
        Input name -> nominal values (arrays broadcastable together).
    sds : mapping
        Input name -> standard deviations (same shapes); inputs absent here are exact.

    Returns
    -------
    value : numpy.ndarray
        ``function(**values)``.
    sd : numpy.ndarray
        First-order standard deviation, same shape.
    """
    base = {k: np.asarray(v, dtype=float) for k, v in values.items()}
    value = np.asarray(function(**base), dtype=float)
    variance = np.zeros(np.broadcast(value, *base.values()).shape)
    for name, sd in sds.items():
        sd = np.asarray(sd, dtype=float)
        if not np.any(sd > 0):
            continue
        step = np.where(sd > 0, 1e-3 * sd, 0.0)
        plus = dict(base, **{name: base[name] + step})
        minus = dict(base, **{name: base[name] - step})
        delta = np.asarray(function(**plus), dtype=float) - np.asarray(function(**minus))
        with np.errstate(invalid="ignore", divide="ignore"):
            contribution = np.where(step > 0, delta / (2.0 * step) * sd, 0.0)
        variance = variance + contribution**2
    return value, np.sqrt(variance)


def monte_carlo(
    function: Callable[..., np.ndarray], values: ArrayMap, sds: ArrayMap, *,
    draws: int = 20000, seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of a function of independent Gaussian inputs by sampling.

    Parameters
    ----------
    function : callable
        ``function(**values) -> array`` broadcasting over a leading draw axis.
    values, sds : mapping
        Nominal values and standard deviations, as for :func:`propagate`.
    draws : int
        Number of Monte Carlo draws.
    seed : int
        Seed of the generator (results are reproducible).

    Returns
    -------
    mean, sd : numpy.ndarray
        Sample mean and sample standard deviation over the draws.
    """
    rng = np.random.default_rng(seed)
    shape = np.broadcast(*[np.asarray(v) for v in values.values()],
                         *[np.asarray(v) for v in sds.values()]).shape
    sampled = {}
    for name, value in values.items():
        value = np.broadcast_to(np.asarray(value, dtype=float), shape)
        sd = np.broadcast_to(np.asarray(sds.get(name, 0.0), dtype=float), shape)
        sampled[name] = value + sd * rng.standard_normal((draws,) + shape)
    out = np.asarray(function(**sampled), dtype=float)
    return out.mean(axis=0), out.std(axis=0, ddof=1)
