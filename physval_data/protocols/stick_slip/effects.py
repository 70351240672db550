"""Stick-slip effects fitted outside the core fit: a zero offset of the clamp displacement.

``displacement_offset`` — the clamp displacement Δy is read from the clamp position at which
the tip was seen to touch the floor. That first contact is judged by eye or from the first
non-zero P, and a late (or early) call shifts every reading by one constant: the clamp is
truly at ``Δy + c`` below first contact (``c`` in units of L, positive: the clamp is further
down than read, first contact was called too late). This is the stick-slip counterpart of a
clamp-height error (the stated ``clamp_height`` is the first-contact height). Prior range
|c| ≤ 0.05 (1 cm on a 20 cm strip).

It enters the model by moving the sample's path: the stuck / sliding elastica
(:class:`~physval_data.protocols.stick_slip.model.StickSlipModel`) is evaluated at ``Δy + c``
(clipped to :data:`MIN_DISPLACEMENT` above first contact, where P vanishes), and a run that
ended by sliding has its termination step moved alike. Its signature differs from the other
two effects: ``c`` moves every stuck reading along the stuck curve (a change ≈ slope × c,
with the slope largest near first contact), whereas a clamp-angle offset reshapes the curve
and μ moves only the onset.

Fit: the reference's nuisances (log-Γ per sample with its prior, μ with its prior when the
stated μ has an sd) plus ``c``, by :func:`scipy.optimize.least_squares` (bounded, trust-region
reflective) from the best of a coarse grid of ``c``; its sd from the Jacobian. One reference
model is built per trial ``c`` (cached), so a fit costs about as many stuck solves as the
clamp-angle fit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.optimize

from physval_data.protocols.stick_slip.catalogue import STICK_SLIP_EFFECTS
from physval_data.protocols.stick_slip.fit import StickSlipFit, residuals
from physval_data.protocols.stick_slip.model import StickSlipModel
from physval_data.protocols.stick_slip.readings import StickSlipData

__all__ = ["ADDED_EFFECTS", "DISPLACEMENT_OFFSET_BOUNDS", "MIN_DISPLACEMENT", "ShiftedModels",
           "TransformedModels", "checked_apply", "fit_applied_effect", "fit_data_effect",
           "fit_displacement_offset", "shifted_data"]

DISPLACEMENT_OFFSET_BOUNDS = STICK_SLIP_EFFECTS["displacement_offset"].prior
"""Prior range of the clamp-displacement zero offset. [L]"""

MIN_DISPLACEMENT = 1e-4
"""Smallest Δy/L the shifted model is evaluated at (P vanishes at first contact). [L]"""

OFFSET_GRID = (-0.01, 0.01)
"""Coarse offsets tried for the start of the fit (0 is the reference fit). [L]"""


class TransformedModels:
    """The campaign's reference model with its data changed by an effect of parameter value.

    Parameters
    ----------
    base : StickSlipModel
        The reference model of the campaign (the effect's null value); its counters receive
        the transformed models' solves.
    transform : callable
        ``transform(data, value) -> data`` (:class:`StickSlipData`).
    null : float
        The value at which the data are unchanged (the base model).
    """

    def __init__(self, base: StickSlipModel, transform, null: float = 0.0):
        self.base = base
        self.transform = transform
        self.null = round(float(null), 12)
        self._models: dict[float, StickSlipModel] = {self.null: base}

    def at(self, value: float) -> StickSlipModel:
        """The model of the data transformed at ``value`` (cached per value)."""
        key = round(float(value), 12)
        if key not in self._models:
            self._models[key] = StickSlipModel(self.transform(self.base.data, key),
                                               self.base.degree)
        return self._models[key]

    @property
    def evaluations(self) -> int:
        """Reference curves solved by the transformed models (the base excluded)."""
        return sum(m.evaluations for k, m in self._models.items() if k != self.null)

    @property
    def failed_paths(self) -> int:
        """Sliding paths the transformed models could not follow (the base excluded)."""
        return sum(m.failed_paths for k, m in self._models.items() if k != self.null)


def shifted_data(data: StickSlipData, offset: float) -> StickSlipData:
    """The data with every path and termination step moved by a displacement offset. [L]"""
    return dataclasses.replace(
        data, path_dy=[np.maximum(p + offset, MIN_DISPLACEMENT) for p in data.path_dy],
        next_dy=data.next_dy + offset)


class ShiftedModels(TransformedModels):
    """The campaign's reference model with every path moved by a displacement offset.

    Parameters
    ----------
    base : StickSlipModel
        The reference model of the campaign (offset 0); its counters receive the shifted
        models' solves.
    """

    def __init__(self, base: StickSlipModel):
        super().__init__(base, shifted_data, 0.0)


def fit_displacement_offset(model: StickSlipModel, reference: StickSlipFit) -> StickSlipFit:
    """Fit the reference with its nuisances plus a zero offset ``c`` of the clamp displacement.

    Parameters
    ----------
    model : StickSlipModel
        The reference model of the campaign (its ``evaluations`` grow by the shifted solves).
    reference : StickSlipFit
        The ``none`` fit (start of η and μ; returned with ``c = 0`` if nothing better).

    Returns
    -------
    StickSlipFit
        ``effect = "displacement_offset"``, ``value``/``sd`` the offset [L]; ``offset`` (the
        clamp-angle field) is 0.
    """
    return fit_data_effect(model, reference, "displacement_offset", ShiftedModels(model),
                           DISPLACEMENT_OFFSET_BOUNDS, OFFSET_GRID, 2e-3)


def fit_applied_effect(model: StickSlipModel, reference: StickSlipFit, effect
                       ) -> StickSlipFit:
    """Fit a catalogued effect with an ``apply`` on the data (a plug-in) as the displacement
    offset is fitted: the coarse start at 20 % of the way from the null value to each bound
    (the offset's ±0.01 of ±0.05), the scale of the least squares 2 % of the prior's width.

    Raises
    ------
    ValueError
        If its ``apply`` does not return finite data, or the fit is not finite.
    """
    lo, hi = (float(b) for b in effect.prior)
    null = float(effect.null)
    if not lo <= null <= hi:
        raise ValueError(f"its null value {null:g} is outside its prior [{lo:g}, {hi:g}]")

    def transform(data: StickSlipData, value: float) -> StickSlipData:
        return checked_apply(effect, data, value)

    models = TransformedModels(model, transform, null)
    grid = (null + 0.2 * (lo - null), null + 0.2 * (hi - null))
    fit = fit_data_effect(model, reference, effect.name, models, (lo, hi), grid,
                          0.02 * (hi - lo), null)
    if not (np.isfinite(fit.chi2) and np.all(np.isfinite(fit.model))):
        raise ValueError("its model is not finite at the fitted value")
    return fit


def checked_apply(effect, data: StickSlipData, value: float) -> StickSlipData:
    """``effect.apply(data, value)``, checked to be data of the same campaign, finite."""
    out = effect.apply(data, float(value))
    if not isinstance(out, type(data)) or len(out.path_dy) != len(data.path_dy):
        raise ValueError("its apply must return the campaign's StickSlipData")
    arrays = [out.gamma, np.asarray([out.clamp_angle]), *out.path_dy,
              np.asarray(out.next_dy)[np.asarray(out.slid)]]
    if not all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays):
        raise ValueError(f"its data are not finite at {value:.4g} {effect.units}")
    return out


def fit_data_effect(model: StickSlipModel, reference: StickSlipFit, name: str,
                    models: TransformedModels, bounds: tuple[float, float],
                    grid: tuple[float, ...], scale: float, null: float = 0.0) -> StickSlipFit:
    """Fit the reference with its nuisances plus one effect that transforms the data.

    η per sample (with its prior), μ with its prior when the stated μ has an sd, and the
    effect's value, by :func:`scipy.optimize.least_squares` (bounded, trust-region reflective)
    from the best of the null value and ``grid`` at the reference's η and μ; the sd of the
    value from the Jacobian. Nested: if nothing beats the reference, the null value.

    Parameters
    ----------
    model : StickSlipModel
        The reference model (its counters receive the transformed models' solves).
    reference : StickSlipFit
        The ``none`` fit.
    name : str
        The effect's name.
    models : TransformedModels
        The model per value of the effect.
    bounds : tuple of float
        Prior range of the value.
    grid : tuple of float
        Coarse values tried for the start (the null value too).
    scale : float
        Typical change of the value (the least squares' ``x_scale``).
    null : float
        The value without the effect.

    Returns
    -------
    StickSlipFit
        ``value``/``sd`` the effect's; ``offset`` (the clamp-angle field) is 0.
    """
    data = model.data
    n_s = len(data.samples)
    mu_free = data.mu_sd > 0
    eta_sd = np.where(data.eta_sd > 0, data.eta_sd, 1e-3)
    lo, hi = bounds

    def vector(eta: np.ndarray, mu: float, c: float):
        return residuals(models.at(c), "none", eta, mu, 0.0)

    def total(eta: np.ndarray, mu: float, c: float) -> float:
        z, term_z, prior, _ = vector(eta, mu, c)
        return float(np.sum(z**2) + np.nansum(term_z**2) + np.sum(prior**2))

    start_c = min((null, *grid), key=lambda c: total(reference.eta, reference.mu, c))
    x0 = [*reference.eta, *([reference.mu] if mu_free else []), start_c]
    lower = [*(-8 * eta_sd), *([0.01] if mu_free else []), lo]
    upper = [*(8 * eta_sd), *([2.0] if mu_free else []), hi]
    x_scale = [*eta_sd, *([data.mu_sd] if mu_free else []), scale]
    x0 = np.clip(x0, np.array(lower) + 1e-12, np.array(upper) - 1e-12)

    def unpack(x: np.ndarray) -> tuple[np.ndarray, float, float]:
        return x[:n_s], (float(x[n_s]) if mu_free else data.mu), float(x[-1])

    def fun(x: np.ndarray) -> np.ndarray:
        z, term_z, prior, _ = vector(*unpack(x))
        return np.concatenate((z, term_z[np.isfinite(term_z)], prior))

    result = scipy.optimize.least_squares(fun, x0, bounds=(lower, upper), x_scale=x_scale,
                                          diff_step=1e-6, method="trf", xtol=1e-10,
                                          ftol=1e-10, max_nfev=60)
    eta, mu, c = unpack(result.x)
    if total(eta, mu, c) > reference.chi2:  # nested: the null value is the reference
        eta, mu, c = np.asarray(reference.eta), reference.mu, null
    z, term_z, prior, f = vector(eta, mu, c)
    try:
        sd = float(np.sqrt(np.linalg.pinv(result.jac.T @ result.jac)[-1, -1]))
    except np.linalg.LinAlgError:
        sd = float("inf")
    model.evaluations += models.evaluations
    model.failed_paths += models.failed_paths
    chi2_data = float(np.sum(z**2) + np.nansum(term_z**2))
    return StickSlipFit(effect=name, value=float(c), sd=sd, eta=eta, mu=mu,
                        offset=0.0, chi2=chi2_data + float(np.sum(prior**2)),
                        chi2_data=chi2_data, n_data=data.n_data, n_params=1, z=z,
                        termination_z=term_z, model=f,
                        success=bool(result.success) and bool(np.all(np.isfinite(f))))


ADDED_EFFECTS = {"displacement_offset": fit_displacement_offset}
"""Effect name -> fit(model, reference fit) for the effects fitted in this module."""
