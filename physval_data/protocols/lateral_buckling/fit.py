"""The lateral-buckling fits: the η nuisances by Gauss–Newton, the misalignment by Brent.

The fit and the noise model are described in :mod:`physval_data.protocols.lateral_buckling.diagnose`
(sections "Fit" and "Noise").
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from physval_data.diagnosis.selection import FitResult
from physval_data.errors import ConvergenceError
from physval_data.protocols.lateral_buckling.catalogue import IMPERFECTION_BOUNDS
from physval_data.protocols.lateral_buckling.model import LateralData, LateralModel

__all__ = ["EffectModel", "fit_effect", "fit_imperfection", "fit_profile", "fit_reference",
           "fit_result", "noise_sd", "profile_eta"]

def _objective(data: LateralData, u: np.ndarray, eta: np.ndarray, f: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """(data χ² per sample, prior term per sample)."""
    r2 = ((data.y - f) / u) ** 2
    data_part = np.bincount(data.sample_index, weights=r2, minlength=len(data.samples))
    with np.errstate(divide="ignore", invalid="ignore"):
        prior = np.where(data.eta_sd > 0, (eta / data.eta_sd) ** 2, 0.0)
    return data_part, prior


def profile_eta(model: LateralModel, u: np.ndarray, m: float, eta0: np.ndarray,
             iterations: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss–Newton on every sample's η at fixed m (finite-difference slope, step halving).

    Returns ``(eta, model values, total χ² per sample)``.
    """
    data = model.data
    k = len(data.samples)
    sd = np.where(data.eta_sd > 0, data.eta_sd, 0.0)
    eta = np.array(eta0, dtype=float)
    f = model(eta, m)
    chi, prior = _objective(data, u, eta, f)
    total = chi + prior
    for _ in range(iterations):
        if not np.any(sd > 0):
            break
        delta = 0.05 * np.maximum(sd, 1e-3)
        f_step = model(eta + np.where(sd > 0, delta, 0.0), m)
        slope = (f_step - f) / delta[data.sample_index]
        w = slope / u**2
        grad = np.bincount(data.sample_index, weights=w * (data.y - f), minlength=k)
        curv = np.bincount(data.sample_index, weights=w * slope, minlength=k)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(sd > 0, (grad - eta / sd**2) / (curv + 1.0 / sd**2), 0.0)
        step = np.clip(step, -1.5 * sd, 1.5 * sd)
        if np.all(np.abs(step) < 0.02 * np.maximum(sd, 1e-12)):
            break
        for _halving in range(3):
            trial = eta + step
            f_trial = model(trial, m)
            chi_t, prior_t = _objective(data, u, trial, f_trial)
            better = chi_t + prior_t <= total
            if np.all(better | (step == 0)):
                break
            step = np.where(better, step, 0.5 * step)
        keep = (chi_t + prior_t <= total)
        if not np.any(keep & (step != 0)):
            break
        eta = np.where(keep, trial, eta)
        if np.all(keep):
            f = f_trial
        else:
            f = model(eta, m)
        chi, prior = _objective(data, u, eta, f)
        total = chi + prior
    return eta, f, total


def _scan_eta(model: LateralModel, u: np.ndarray, m: float,
              multiples: tuple[float, ...] = (-2.0, -1.0, 0.0, 1.0, 2.0)) -> np.ndarray:
    """Best η per sample on a coarse grid of prior sds (robust start past a pitchfork)."""
    data = model.data
    best_eta = np.zeros(len(data.samples))
    best = np.full(len(data.samples), np.inf)
    for c in multiples:
        eta = c * data.eta_sd
        chi, prior = _objective(data, u, eta, model(eta, m))
        better = chi + prior < best
        best_eta = np.where(better, eta, best_eta)
        best = np.where(better, chi + prior, best)
    return best_eta


def fit_result(name: str, model: LateralModel, u: np.ndarray, eta: np.ndarray, f: np.ndarray,
            value: float, sd: float, n_params: int) -> FitResult:
    data = model.data
    chi, prior = _objective(data, u, eta, f)
    return FitResult(effect=name, value=float(value), sd=float(sd), eta=eta,
                     eta_sd=data.eta_sd.copy(), chi2=float(chi.sum() + prior.sum()),
                     chi2_data=float(chi.sum()), n_data=data.n_points, n_params=n_params,
                     z=(data.y - f) / u, model=f, success=True, evaluations=model.evaluations)


def fit_reference(model: LateralModel, u: np.ndarray, iterations: int = 4,
                  eta0: np.ndarray | None = None) -> FitResult:
    """The ``none`` fit: the perfect strip (m = 0) with the η nuisances.

    Parameters
    ----------
    model : LateralModel
        The model.
    u : numpy.ndarray
        Total sd per reading. [-]
    iterations : int
        Gauss–Newton iterations after the coarse scan (or from ``eta0``).
    eta0 : numpy.ndarray, optional
        Start (skips the scan).

    Returns
    -------
    FitResult
    """
    start = _scan_eta(model, u, 0.0) if eta0 is None else np.asarray(eta0, float)
    eta, f, _ = profile_eta(model, u, 0.0, start, iterations)
    return fit_result("none", model, u, eta, f, np.nan, np.nan, 0)


def noise_sd(model: LateralModel, eta: np.ndarray) -> np.ndarray:
    """Total sd per reading: reading sd plus the tilt and length sds through the model.

    Each input sd σ enters as the RMS of the two one-sided changes of the model,
    ``sqrt(((f(+σ) − f)² + (f(−σ) − f)²) / 2)`` (``|f'| σ`` for a smooth response; the right
    size on a pitchfork, where a tilt error of either sign deflects the strip). The perfect
    model's values at the ``isolated`` readings are magnitudes already.

    Parameters
    ----------
    model : LateralModel
        The model.
    eta : numpy.ndarray
        Nuisances at which the sensitivities are taken (the reference fit's). [-]

    Returns
    -------
    numpy.ndarray
        sd of d/L per reading. [-]
    """
    data = model.data
    centre = model(eta, 0.0)

    def spread(plus: np.ndarray, minus: np.ndarray) -> np.ndarray:
        return np.sqrt(((plus - centre) ** 2 + (minus - centre) ** 2) / 2)

    var = data.y_sd**2
    tilt_sd = data.tilt_sd
    if np.any(tilt_sd > 0):
        sigma = float(np.degrees(np.median(tilt_sd[tilt_sd > 0])))
        var = var + (spread(model(eta, sigma), model(eta, -sigma))
                     * np.degrees(tilt_sd) / sigma) ** 2
    rel = data.rel_length_sd
    if np.any(rel > 0):
        step = 3.0 * float(np.median(rel[rel > 0]))
        var = var + (spread(model(eta + step, 0.0), model(eta - step, 0.0))
                     * rel / (step / 3.0)) ** 2
    return np.sqrt(var)


def fit_imperfection(model: LateralModel, u: np.ndarray, reference: FitResult,
                     grid: tuple[float, ...] = (-2.0, -0.75, 0.75, 2.0),
                     xatol: float = 0.03) -> tuple[FitResult, list[tuple[float, float]]]:
    """Fit the clamp misalignment m [deg] by a bounded 1-D minimisation of the profile χ²(m).

    Parameters
    ----------
    model : LateralModel
        The model.
    u : numpy.ndarray
        Total sd per reading. [-]
    reference : FitResult
        The ``none`` fit (m = 0: one point of the profile, and the warm start).
    grid : tuple of float
        Coarse values of m that bracket the minimum before Brent. [deg]
    xatol : float
        Absolute tolerance of Brent on m. [deg]

    Returns
    -------
    fit : FitResult
        ``value``/``sd`` in degrees.
    profile : list of (m, χ²)
        Every profile point evaluated, sorted by m.
    """
    return fit_profile(model, u, reference, "imperfection", IMPERFECTION_BOUNDS, 0.0, grid,
                       xatol, max(0.1, 4 * xatol))


class EffectModel:
    """The lateral model with a catalogued effect's ``apply``, as a function of (η, value).

    Parameters
    ----------
    base : LateralModel
        The campaign's model (its cache and counters are shared).
    effect : LateralEffect
        The effect (its ``apply`` on the solver inputs).
    misalignment : float
        Clamp misalignment held fixed. [deg]
    """

    def __init__(self, base: LateralModel, effect, misalignment: float = 0.0):
        self.base = base
        self.effect = effect
        self.misalignment = float(misalignment)
        self.data = base.data

    @property
    def evaluations(self) -> int:
        """Solver runs of the shared model."""
        return self.base.evaluations

    def __call__(self, eta: np.ndarray, value: float) -> np.ndarray:
        """Model d/L per reading with the effect at ``value`` (the null value: the base)."""
        if float(value) == float(self.effect.null):
            return self.base(eta, self.misalignment)
        return self.base(eta, self.misalignment, self.effect, value)


def fit_effect(model: LateralModel, u: np.ndarray, reference: FitResult, effect,
               misalignment: float = 0.0) -> tuple[FitResult, list[tuple[float, float]]]:
    """Fit a catalogued effect with an ``apply`` (a plug-in) as the imperfection is fitted.

    The profile χ²(value) over the effect's prior, η re-fitted at each value, the reference
    at the null value; the coarse grid at 15 % and 40 % of the way from the null value to each
    bound (the imperfection's grid, ±0.75 and ±2 deg of ±5), Brent to 0.3 % of the prior's
    width, the sd from the profile's curvature.

    Parameters
    ----------
    model : LateralModel
        The model.
    u : numpy.ndarray
        Total sd per reading. [-]
    reference : FitResult
        The ``none`` fit (the effect's null value).
    effect : LateralEffect
        The effect.
    misalignment : float
        Clamp misalignment held fixed (0: the single effect; a pair's current value). [deg]

    Returns
    -------
    fit : FitResult
        ``value``/``sd`` in the effect's units.
    profile : list of (value, χ²)
        Every profile point evaluated.
    """
    lo, hi = (float(b) for b in effect.prior)
    null = float(effect.null)
    if not lo <= null <= hi:
        raise ValueError(f"its null value {null:g} is outside its prior [{lo:g}, {hi:g}]")
    grid = tuple(null + f * (bound - null) for bound in (lo, hi) for f in (0.4, 0.15))
    width = hi - lo
    fit, profile = fit_profile(EffectModel(model, effect, misalignment), u, reference,
                               effect.name,
                               (lo, hi), null, tuple(sorted(grid)), 0.003 * width,
                               0.012 * width)
    if not (np.isfinite(fit.chi2) and np.all(np.isfinite(fit.model))):
        raise ValueError("its model is not finite at the fitted value")
    return fit, profile


def fit_profile(model, u: np.ndarray, reference: FitResult, name: str,
                bounds: tuple[float, float], null: float, grid: tuple[float, ...],
                xatol: float, step: float) -> tuple[FitResult, list[tuple[float, float]]]:
    """Fit one effect parameter by a bounded 1-D minimisation of the profile χ².

    Parameters
    ----------
    model : callable
        ``model(eta, value)`` -> d/L per reading, with ``data`` and ``evaluations`` (a
        :class:`LateralModel`: the value is the misalignment; an :class:`EffectModel`).
    u : numpy.ndarray
        Total sd per reading. [-]
    reference : FitResult
        The ``none`` fit (the value ``null``: one point of the profile, and the warm start).
    name : str
        The effect's name.
    bounds : tuple of float
        Prior range of the value.
    null : float
        Value of the reference.
    grid : tuple of float
        Coarse values that bracket the minimum before Brent.
    xatol : float
        Absolute tolerance of Brent.
    step : float
        Smallest step of the three-point curvature for the sd.

    Returns
    -------
    fit : FitResult
    profile : list of (value, χ²)
        Every profile point evaluated, sorted by value.
    """
    lo, hi = bounds
    etas: dict[float, np.ndarray] = {null: reference.eta}
    profile: dict[float, float] = {null: reference.chi2}

    def chi2_at(m: float) -> float:
        m = float(np.clip(m, lo, hi))
        if m in profile:
            return profile[m]
        nearest = min(etas, key=lambda x: abs(x - m))
        try:
            eta, _, total = profile_eta(model, u, m, etas[nearest], iterations=1)
        except ConvergenceError:
            profile[m] = np.inf
            return np.inf
        etas[m] = eta
        profile[m] = float(total.sum())
        return profile[m]

    for m in grid:
        chi2_at(m)
    points = sorted(profile)
    best = min(points, key=lambda m: profile[m])
    i = points.index(best)
    left = points[i - 1] if i > 0 else lo
    right = points[i + 1] if i + 1 < len(points) else hi
    result = scipy.optimize.minimize_scalar(chi2_at, bounds=(left, right), method="bounded",
                                            options={"xatol": xatol})
    m_hat = float(result.x) if result.fun <= profile[best] else best
    # polish η at the optimum, then the curvature of the profile for the sd
    eta, f, _ = profile_eta(model, u, m_hat, etas.get(m_hat, reference.eta), iterations=3)
    etas[m_hat] = eta
    chi_hat = float(sum(part.sum() for part in _objective(model.data, u, eta, f)))
    profile[m_hat] = chi_hat
    h = step
    up, down = chi2_at(min(hi, m_hat + h)), chi2_at(max(lo, m_hat - h))
    curvature = (up + down - 2 * chi_hat) / h**2
    sd = float(np.sqrt(2.0 / curvature)) if np.isfinite(curvature) and curvature > 0 \
        else float("inf")
    fit = fit_result(name, model, u, eta, f, m_hat, sd, 1)
    if fit.chi2 > reference.chi2:  # nested: the null value is in the model
        fit = fit_result(name, model, u, reference.eta, reference.model, null, sd, 1)
    return fit, sorted((m, c) for m, c in profile.items() if np.isfinite(c))
