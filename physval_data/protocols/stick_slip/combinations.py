"""Stick-slip candidates beyond one effect: every pair of the catalogue, same nuisances.

When the best single effect is not adequate (:mod:`physval_data.diagnosis.selection`), two
effects may be present at once (a clamp set at the wrong angle whose first contact was also
called late). Every pair of the fitted effects is fitted — the three built-ins and any
registered plug-in with an ``apply`` on the data (:func:`pairable`) — each with its own
parameter (μ without its prior when ``friction_coefficient`` is a member; the clamp-angle
offset δ; the displacement offset c and a plug-in's value through the data they transform,
:class:`ComposedModels`), from the singles' fitted values, by one bounded least squares over
(η per sample, μ, the members' parameters). A pair is
declared, as for the cantilever, when it is adequate and beats the settled single by
:data:`~physval_data.diagnosis.selection.DETECTION_THRESHOLD` in BIC (``k = 2``). The sds are
the Jacobian's (for μ too: inside a pair the profile bracket of the single is not computed).
Triples are not fitted (three effects and a handful of nuisances on ~100 readings: the same
reason as the cantilever's, a triple fits outside physics too easily).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from physval_data.protocols.stick_slip.catalogue import (
    CLAMP_ANGLE_BOUNDS,
    FRICTION_BOUNDS,
    StickSlipEffect,
    effect_spec,
    registered_effects,
)
from physval_data.protocols.stick_slip.effects import (
    DISPLACEMENT_OFFSET_BOUNDS,
    checked_apply,
    shifted_data,
)
from physval_data.protocols.stick_slip.fit import CLAMP_ANGLE_LIMIT, StickSlipFit, residuals
from physval_data.protocols.stick_slip.model import StickSlipModel

__all__ = ["PAIRABLE", "ComposedModels", "StickSlipPairFit", "fit_pair", "fit_pairs",
           "pairable"]

PAIRABLE = ("friction_coefficient", "clamp_angle", "displacement_offset")
"""The built-in effects a pair is made of (catalogue order); a registered plug-in with an
``apply`` on the data pairs too (:func:`pairable`)."""

MIN_READINGS_PER_PARAMETER = 3
"""A pair is fitted only with at least this many readings per free parameter. [-]"""


def pairable(name: str) -> bool:
    """Whether an effect can be a member of a pair: a built-in of :data:`PAIRABLE`, or a
    :class:`StickSlipEffect` with an ``apply`` on the data (a plug-in entering only as μ or
    as a clamp-angle offset would repeat a built-in's parameter)."""
    if name in PAIRABLE:
        return True
    spec = effect_spec(name)
    return isinstance(spec, StickSlipEffect) and spec.apply is not None


def _data_member(name: str) -> tuple:
    """``(transform(data, value) -> data, null, bounds, scale)`` of an effect on the data."""
    if name == "displacement_offset":
        return shifted_data, 0.0, DISPLACEMENT_OFFSET_BOUNDS, 2e-3
    spec = effect_spec(name)
    lo, hi = (float(b) for b in spec.prior)

    def transform(data, value):
        return checked_apply(spec, data, value)

    return transform, float(spec.null), (lo, hi), 0.02 * (hi - lo)


class ComposedModels:
    """The reference model with the data changed by one or more effects on the data, each at
    its value (applied in the given order), cached per tuple of values.

    Parameters
    ----------
    base : StickSlipModel
        The reference model (every effect at its null value).
    transforms : list of (callable, float)
        ``(transform(data, value) -> data, null value)`` per effect.
    """

    def __init__(self, base: StickSlipModel, transforms: list[tuple]):
        self.base = base
        self.transforms = list(transforms)
        self.nulls = tuple(round(float(null), 12) for _, null in self.transforms)
        self._models: dict[tuple, StickSlipModel] = {self.nulls: base}

    def at(self, *values: float) -> StickSlipModel:
        """The model of the data transformed at ``values`` (one per effect)."""
        key = tuple(round(float(v), 12) for v in values)
        if key not in self._models:
            data = self.base.data
            for (transform, _), value, null in zip(self.transforms, key, self.nulls,
                                                   strict=True):
                if value != null:
                    data = transform(data, value)
            self._models[key] = StickSlipModel(data, self.base.degree)
        return self._models[key]

    @property
    def evaluations(self) -> int:
        """Reference curves solved by the transformed models (the base excluded)."""
        return sum(m.evaluations for k, m in self._models.items() if k != self.nulls)


@dataclass(frozen=True)
class StickSlipPairFit(StickSlipFit):
    """A fitted pair: a :class:`StickSlipFit` plus each member's value and sd.

    Attributes
    ----------
    members : tuple of str
        The two effects, catalogue order.
    values, sds : tuple of float
        Each member's parameter and its sd. [its units]
    """

    members: tuple[str, ...]
    values: tuple[float, ...]
    sds: tuple[float, ...]


def fit_pair(model: StickSlipModel, members: tuple[str, str], singles: dict[str, StickSlipFit],
             none: StickSlipFit, models: dict | None = None) -> StickSlipPairFit:
    """Fit two effects at once with the reference's nuisances.

    Parameters
    ----------
    model : StickSlipModel
        The reference model (its counters grow by the solves of the transformed models).
    members : tuple of str
        Two pairable effects (:func:`pairable`), catalogue order.
    singles : dict
        The fitted singles (their values start the pair).
    none : StickSlipFit
        The reference fit (its η and μ start the pair).
    models : dict, optional
        Shared :class:`ComposedModels` by tuple of effects on the data (a cache across pairs).

    Returns
    -------
    StickSlipPairFit

    Raises
    ------
    Exception
        Whatever a plug-in's ``apply`` raises (the caller leaves the pair out).
    """
    data = model.data
    models = {} if models is None else models
    on_data = tuple(m for m in members if m not in ("friction_coefficient", "clamp_angle"))
    described = [_data_member(m) for m in on_data]
    if on_data not in models:
        models[on_data] = ComposedModels(model, [(t, null) for t, null, _, _ in described])
    composed = models[on_data]
    before = composed.evaluations
    n_s = len(data.samples)
    friction = "friction_coefficient" in members
    mu_free = friction or data.mu_sd > 0
    eta_sd = np.where(data.eta_sd > 0, data.eta_sd, 1e-3)
    x0, lower, upper, scale = list(none.eta), list(-8 * eta_sd), list(8 * eta_sd), list(eta_sd)
    if mu_free:
        mu0 = singles["friction_coefficient"].value if friction else none.mu
        x0.append(float(np.clip(mu0, *FRICTION_BOUNDS)))
        lower.append(FRICTION_BOUNDS[0])
        upper.append(FRICTION_BOUNDS[1])
        scale.append(data.mu_sd if data.mu_sd > 0 else 0.02)
    if "clamp_angle" in members:
        lower.append(max(CLAMP_ANGLE_BOUNDS[0], np.radians(1.0) - data.clamp_angle))
        upper.append(max(min(CLAMP_ANGLE_BOUNDS[1], CLAMP_ANGLE_LIMIT - data.clamp_angle),
                         lower[-1] + 1e-6))
        x0.append(singles["clamp_angle"].value)
        scale.append(np.radians(0.5))
    for name, (_, _, bounds, step) in zip(on_data, described, strict=True):
        lower.append(bounds[0])
        upper.append(bounds[1])
        x0.append(singles[name].value)
        scale.append(step)
    x0 = np.clip(np.nan_to_num(np.asarray(x0, float)), np.array(lower) + 1e-12,
                 np.array(upper) - 1e-12)
    prior_effect = "friction_coefficient" if friction else "none"
    first_data = n_s + int(mu_free) + int("clamp_angle" in members)

    def unpack(x: np.ndarray) -> tuple[np.ndarray, float, float, np.ndarray]:
        mu = float(x[n_s]) if mu_free else data.mu
        delta = float(x[n_s + int(mu_free)]) if "clamp_angle" in members else 0.0
        return x[:n_s], mu, delta, x[first_data:]

    def parts(x: np.ndarray):
        eta, mu, delta, values = unpack(x)
        return residuals(composed.at(*values), prior_effect, eta, mu, delta)

    def fun(x: np.ndarray) -> np.ndarray:
        z, term_z, prior, _ = parts(x)
        return np.concatenate((z, term_z[np.isfinite(term_z)], prior))

    result = scipy.optimize.least_squares(fun, x0, bounds=(lower, upper), x_scale=scale,
                                          diff_step=1e-6, method="trf", xtol=1e-10,
                                          ftol=1e-10, max_nfev=60)
    eta, mu, delta, values = unpack(result.x)
    z, term_z, prior, f = parts(result.x)
    try:
        cov = np.linalg.pinv(result.jac.T @ result.jac)
        sd_all = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        sd_all = np.full(result.x.size, np.inf)
    position = {"friction_coefficient": n_s, "clamp_angle": n_s + int(mu_free),
                **{name: first_data + i for i, name in enumerate(on_data)}}
    value_of = {"friction_coefficient": mu, "clamp_angle": delta,
                **{name: float(v) for name, v in zip(on_data, values, strict=True)}}
    chi2_data = float(np.sum(z**2) + np.nansum(term_z**2))
    model.evaluations += composed.evaluations - before
    return StickSlipPairFit(
        effect="+".join(members), value=float("nan"), sd=float("nan"), eta=eta, mu=mu,
        offset=delta, chi2=chi2_data + float(np.sum(prior**2)), chi2_data=chi2_data,
        n_data=data.n_data, n_params=2, z=z, termination_z=term_z, model=f,
        success=bool(result.success) and bool(np.all(np.isfinite(f))), members=tuple(members),
        values=tuple(float(value_of[m]) for m in members),
        sds=tuple(float(sd_all[position[m]]) for m in members))


def fit_pairs(model: StickSlipModel, singles: dict[str, StickSlipFit], none: StickSlipFit,
              notes: list[str]) -> dict[str, StickSlipPairFit]:
    """Every pair of the fitted pairable singles, built-in and plug-in (``"a+b"`` -> fit, the
    names in catalogue order).

    A campaign with too few readings for two effects and the nuisances gets a note in
    ``notes`` instead of a fit; a pair whose plug-in raises or is not finite is left out with
    a one-line note naming it, the other pairs still fitted.
    """
    order = list(registered_effects())
    names = sorted((n for n in singles if pairable(n)),
                   key=lambda n: order.index(n) if n in order else len(order))
    n_free = len(model.data.samples) + int(model.data.mu_sd > 0)
    if len(names) < 2:
        notes.append("combinations not fitted: fewer than two effects were fitted")
        return {}
    if model.data.n_data < MIN_READINGS_PER_PARAMETER * (n_free + 2):
        notes.append(f"combinations not fitted: {model.data.n_data} readings are too few for "
                     f"two effects and {n_free} nuisances")
        return {}
    models: dict = {}
    pairs = {}
    for pair in itertools.combinations(names, 2):
        key = "+".join(pair)
        try:
            fit = fit_pair(model, pair, singles, none, models)
            if not np.isfinite(fit.chi2):
                raise ValueError("its fit is not finite")
        except Exception as exc:  # noqa: BLE001 - a broken plug-in never stops the others
            notes.append(f"{key} left out: {type(exc).__name__}: {exc}".replace("\n", " "))
            continue
        pairs[key] = fit
    return pairs


def pair_parameters(fit: StickSlipPairFit) -> dict:
    """Contract ``parameters`` of a declared pair: each member's value, sd and units."""
    return {name: {"value": value, "sd": sd, "units": effect_spec(name).units}
            for name, value, sd in zip(fit.members, fit.values, fit.sds, strict=True)}


def settle_pairs(model: StickSlipModel, fits: dict, adequacy: dict, effect: str,
                 mismatch: bool, parameters: dict, degenerate: list[str], notes: list[str]
                 ) -> tuple[str, bool, dict, list[str], list[tuple[str, float]]]:
    """Fit the pairs (the settled single is inadequate) and declare one if it qualifies.

    ``fits``, ``adequacy`` and ``notes`` receive the pairs. Returns the (possibly new)
    ``effect``, ``mismatch``, ``parameters``, ``degenerate_with`` and the candidates (every
    fit's ΔBIC over ``none``, best first).
    """
    from physval_data.diagnosis.selection import DETECTION_THRESHOLD, chi2_adequacy

    none = fits["none"]
    singles = {name: fit for name, fit in fits.items() if name != "none"}
    pairs = fit_pairs(model, singles, none, notes)
    for key, fit in pairs.items():
        fits[key], adequacy[key] = fit, chi2_adequacy(fit)
    candidates = sorted(((name, float(none.bic - fit.bic)) for name, fit in fits.items()),
                        key=lambda item: -item[1])
    if pairs:
        top = min(pairs, key=lambda key: pairs[key].bic)
        if adequacy[top].adequate and fits[effect].bic - pairs[top].bic > DETECTION_THRESHOLD:
            return top, True, pair_parameters(pairs[top]), [], candidates
    return effect, mismatch, parameters, degenerate, candidates
