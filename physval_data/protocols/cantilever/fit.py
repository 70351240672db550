"""Least-squares fits of the reference and of each candidate effect, with material nuisances.

Noise model (per point, fixed for every candidate): the observed ``y = (H/L, W/L)`` has the
reading sds ``σ_H/L``, ``σ_W/L`` and a length error ``ε`` of sd ``σ_L`` that moves both
observables and Γ together, ``Δy = g ε/L`` with ``g = f + 3 ∂f/∂ln Γ`` (evaluated once on the
reference at the nominal Γ). The 2×2 covariance ``diag(σ_H², σ_W²)/L² + (σ_L/L)² g gᵀ`` of
each point is whitened by its Cholesky factor.

Parameters: one free log-Γ factor η per sample with the Gaussian prior N(0, σ_η²) from its
material sds (added to the residuals as ``η/σ_η``), plus the effect's parameter. The fit is
:func:`scipy.optimize.least_squares` (trust-region reflective, bounds from the catalogue) with
a Jacobian from two stacked extra solves per evaluation (all η at once — each point depends on
its own sample's η only — and the effect parameter).

Selection: ``BIC = χ² + k ln n`` with ``n = 2N`` readings and ``k`` the effect's parameters
(the nuisances are common to every candidate); ``ΔBIC = BIC(none) − BIC(effect)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from physval_data.diagnosis.selection import FitResult
from physval_data.errors import ConvergenceError
from physval_data.protocols.cantilever.effects import (
    OBSERVATION_TERMS,
    CantileverData,
    Effect,
    as_effects,
    model_inputs,
    observe,
)
from physval_data.reference.elastica import solve_cantilever

__all__ = ["Whitener", "fit_candidate", "predict", "solve_inputs", "whitener"]

_STEP = 1e-6
"""Relative (η) and scale-relative (effect) finite-difference step of the Jacobian."""

_SOLVE_TOL = 1e-8
"""Newton tolerance of the elastica in the fits (on the nodal angles): Newton converges
quadratically, so the step that meets it leaves an error near 1e-13 in H/L and W/L (the
default 1e-11 takes one more iteration for nothing the fit can see). [rad]"""

_FAILED_RESIDUAL = 1e3
"""Whitened residual returned for every reading when the reference cannot be solved."""


@dataclass(frozen=True)
class Whitener:
    """Per-point Cholesky factors of the 2×2 reading covariance.

    Attributes
    ----------
    l11, l21, l22 : numpy.ndarray
        Lower Cholesky factor entries per point, shape (N,). [-]
    """

    l11: np.ndarray
    l21: np.ndarray
    l22: np.ndarray

    def __call__(self, residual: np.ndarray) -> np.ndarray:
        """Whitened residuals, shape (N, 2), of raw residuals of shape (N, 2) (or (N, 2, m))."""
        z1 = residual[:, 0] / self.l11.reshape(-1, *[1] * (residual.ndim - 2))
        shape = (-1, *[1] * (residual.ndim - 2))
        z2 = (residual[:, 1] - self.l21.reshape(shape) * z1) / self.l22.reshape(shape)
        return np.stack([z1, z2], axis=1)


def solve_inputs(data: CantileverData, inputs: dict[str, np.ndarray]) -> np.ndarray:
    """Read H/L and W/L for per-point model inputs (:func:`model_inputs`, possibly several
    parameter sets stacked), shape (M, 2): the elastica, a solver's offset, the observation.

    Raises
    ------
    ConvergenceError
        If the elastica cannot be solved at these parameters.
    """
    solver_args = {key: value for key, value in inputs.items() if key not in OBSERVATION_TERMS}
    solution = solve_cantilever(**solver_args, tol=_SOLVE_TOL)
    h_l, w_l = solution.H_over_L, solution.W_over_L
    if data.model_offset is not None:
        offset = data.model_offset(inputs["gamma"])
        h_l, w_l = h_l + offset[:, 0], w_l + offset[:, 1]
    return observe(h_l, w_l, *(inputs[key] for key in OBSERVATION_TERMS))


def predict(data: CantileverData, eta: np.ndarray, effect: Effect | tuple[Effect, ...] | None,
            value: float | tuple[float, ...]) -> np.ndarray:
    """Model H/L and W/L per point, shape (N, 2).

    Raises
    ------
    ConvergenceError
        If the elastica cannot be solved at these parameters.
    """
    return solve_inputs(data, model_inputs(data, eta, effect, value))


def whitener(data: CantileverData) -> Whitener:
    """The noise model of :mod:`physval_data.protocols.cantilever.fit` for a campaign."""
    zero = np.zeros(len(data.samples))
    base = predict(data, zero, None, 0.0)
    up = predict(data, zero + 1e-4, None, 0.0)
    g = base + 3.0 * (up - base) / 1e-4
    v = data.rel_length_sd[:, None] * g
    a2 = data.y_sd[:, 0] ** 2 + v[:, 0] ** 2
    l11 = np.sqrt(a2)
    l21 = v[:, 0] * v[:, 1] / l11
    l22 = np.sqrt(np.maximum(data.y_sd[:, 1] ** 2 + v[:, 1] ** 2 - l21**2, 1e-300))
    return Whitener(l11, l21, l22)


def fit_candidate(data: CantileverData, white: Whitener,
                  effect: Effect | tuple[Effect, ...] | None,
                  eta_start: np.ndarray | None = None,
                  value_start: float | tuple[float, ...] | None = None) -> FitResult:
    """Fit the reference plus one effect, several at once, or none, by nonlinear least squares.

    Parameters
    ----------
    data : CantileverData
        The campaign.
    white : Whitener
        Its noise model (:func:`whitener`).
    effect : Effect, tuple of Effect, or None
        The candidate effect, a combination (each with its own parameter), or None (the
        nuisances only). An effect not applicable to this campaign (empty bounds) is dropped.
    eta_start : numpy.ndarray, optional
        Starting log-Γ factors (default 0). [-]
    value_start : float or tuple of float, optional
        Starting internal coordinates (default each effect's ``start_value``).

    Returns
    -------
    FitResult

    Raises
    ------
    ConvergenceError
        If the reference cannot be solved at the starting point.
    """
    n_samples = len(data.samples)
    free = np.flatnonzero(data.eta_sd > 0)
    prior_sd = data.eta_sd[free]
    eta0 = np.zeros(n_samples) if eta_start is None else np.asarray(eta_start, float).copy()
    requested, _ = as_effects(effect, 0.0 if isinstance(effect, Effect) else
                              [0.0] * (0 if effect is None else len(effect)))
    if value_start is None:
        starts_given = [None] * len(requested)
    else:
        starts_given = list(np.atleast_1d(value_start).astype(float))
    effects, bounds, starts = [], [], []
    for spec, given in zip(requested, starts_given, strict=True):
        lo, hi = spec.bounds(data)
        if hi <= lo:
            continue  # not applicable to this campaign (no geometry)
        start = spec.start_value(data) if given is None else given
        effects.append(spec)
        bounds.append((lo, hi))
        starts.append(float(np.clip(start, lo + 1e-12 * (hi - lo), hi - 1e-12 * (hi - lo))))
    effects = tuple(effects)
    n_fx = len(effects)
    steps = [_STEP * spec.scale for spec in effects]
    n_eta = free.size
    counter = {"n": 0}

    def unpack(x: np.ndarray) -> tuple[np.ndarray, tuple[float, ...]]:
        eta = eta0.copy()
        eta[free] = x[:n_eta]
        return eta, tuple(float(v) for v in x[n_eta:])

    cache: dict[str, np.ndarray] = {}

    def evaluate(x: np.ndarray, with_jacobian: bool):
        eta, values = unpack(x)
        reuse = with_jacobian and "x" in cache and np.array_equal(cache["x"], x)
        sets = [] if reuse else [model_inputs(data, eta, effects, values)]
        signed_steps = []
        if with_jacobian:
            if n_eta:
                sets.append(model_inputs(data, eta + _STEP, effects, values))
            for j, (step, (_, hi)) in enumerate(zip(steps, bounds, strict=True)):
                # Step towards the inside of the bounds.
                h = step if values[j] + step <= hi else -step
                moved = list(values)
                moved[j] += h
                sets.append(model_inputs(data, eta, effects, moved))
                signed_steps.append(h)
        stacked = {key: np.concatenate([s[key] for s in sets]) for key in sets[0]}
        counter["n"] += len(sets)
        out = solve_inputs(data, stacked).reshape(len(sets), -1, 2)
        if reuse:  # least_squares asks for the Jacobian where it has just evaluated
            out = np.concatenate([cache["model"][None], out])
        if not with_jacobian:
            cache["x"], cache["model"] = x.copy(), out[0]
            return out[0], None
        n = data.n_points
        columns = np.zeros((n, 2, n_eta + n_fx))
        if n_eta:
            d_eta = -white((out[1] - out[0])[:, :, None])[:, :, 0] / _STEP
            for j, k in enumerate(free):
                mine = data.sample_index == k
                columns[mine, :, j] = d_eta[mine]
        first = 1 + int(n_eta > 0)
        for j, h in enumerate(signed_steps):
            columns[:, :, n_eta + j] = -white((out[first + j] - out[0])[:, :, None])[:, :, 0] / h
        return out[0], columns

    def residuals(x: np.ndarray) -> np.ndarray:
        eta, _ = unpack(x)
        try:
            model, _ = evaluate(x, False)
        except ConvergenceError:
            return np.full(2 * data.n_points + n_eta, _FAILED_RESIDUAL)
        z = white(data.y - model).ravel()
        return np.concatenate([z, eta[free] / prior_sd])

    def jacobian(x: np.ndarray) -> np.ndarray:
        try:
            _, columns = evaluate(x, True)
        except ConvergenceError:
            return np.zeros((2 * data.n_points + n_eta, n_eta + n_fx))
        jac = columns.reshape(2 * data.n_points, -1)
        prior = np.zeros((n_eta, jac.shape[1]))
        prior[np.arange(n_eta), np.arange(n_eta)] = 1.0 / prior_sd
        return np.vstack([jac, prior])

    x0 = [*eta0[free], *starts]
    lower = [-np.inf] * n_eta + [lo for lo, _ in bounds]
    upper = [np.inf] * n_eta + [hi for _, hi in bounds]
    scales = [*np.clip(prior_sd, 1e-3, 1.0), *(spec.scale for spec in effects)]
    name = "+".join(spec.name for spec in effects) if effects else "none"
    if not x0:  # nothing to fit: a simulated dataset against the plain reference
        model, _ = evaluate(np.zeros(0), False)
        z = white(data.y - model)
        chi2 = float(np.sum(z**2))
        return FitResult(name, float("nan"), float("nan"), eta0, np.zeros(n_samples), chi2,
                         chi2, 2 * data.n_points, 0, z, model, True, counter["n"])
    result = least_squares(residuals, np.array(x0), jac=jacobian, bounds=(lower, upper),
                           x_scale=np.array(scales), method="trf", ftol=1e-6, xtol=1e-6,
                           gtol=1e-6, max_nfev=60 + 20 * max(0, n_fx - 1))
    eta, values = unpack(result.x)
    try:
        model, _ = evaluate(result.x, False)
        solved = True
    except ConvergenceError:
        model, solved = np.full_like(data.y, np.nan), False
    z = white(data.y - model)
    chi2_data = float(np.sum(z**2))
    chi2 = chi2_data + float(np.sum((eta[free] / prior_sd) ** 2))
    jac = result.jac
    try:
        cov = np.linalg.pinv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((jac.shape[1], jac.shape[1]), np.nan)
    sds = np.sqrt(np.clip(np.diag(cov), 0, None))
    eta_sd = np.zeros(n_samples)
    eta_sd[free] = sds[:n_eta]
    effect_sds = tuple(float(v) for v in sds[n_eta:])
    return FitResult(
        effect=name, value=values[0] if n_fx else float("nan"),
        sd=effect_sds[0] if n_fx else float("nan"), eta=eta,
        eta_sd=eta_sd, chi2=chi2, chi2_data=chi2_data, n_data=2 * data.n_points,
        n_params=n_fx, z=z, model=model,
        success=bool(result.status > 0 and solved), evaluations=counter["n"],
        values=values, sds=effect_sds,
    )
