"""Lateral-buckling effects fitted outside the core fit: a rigidity scale on the threshold.

``rigidity_scale`` — a campaign-wide factor ``c`` on the plate rigidity D = E h³/(12(1 − ν²))
of every strip: a modulus taken from a datasheet (polymer sheets are often 20–40 % off their
nominal E, and creep lowers the effective E of a strip left hanging), or a thickness read by a
caliper that squeezes the sheet. The self-weight parameter of the threshold
``Γ* = ρ h g L³ / D`` is then ``Γ*_stated / c``: the buckling threshold moves to lengths
``c^{1/3}`` times the stated ones, for every sample alike. The per-sample nuisances (log-Γ*
factor η with the prior of the stated material sds) already absorb a scatter within the
stated sds; ``c`` is what the data ask beyond it, so it is named only when the shift is
several prior sds (with one sample, it is the η fit freed from its prior). Prior range
``0.5 ≤ c ≤ 2`` (:data:`RIGIDITY_SCALE_BOUNDS`).

It enters the model of :mod:`physval_data.protocols.lateral_buckling.model` as a common shift of
every sample's log-Γ* factor: the solver is run at ``Γ* e^{η − ln c}``. Its signature differs
from the clamp ``imperfection``: it moves where the pitchfork sits (the threshold length and the
post-buckling amplitude at small tilt) without lifting the tilt-0 branch below the threshold.

Fit (:func:`fit_rigidity_scale`): the stationary point of the profile χ²(s), ``s = −ln c``,
by a fixed-point update of s with η re-fitted by Gauss–Newton (about a dozen solver runs);
the sd of ``c`` from the profile's curvature in closed form, inflated by ``sqrt(χ²/dof)``
when above 1 (as the imperfection's).

Pairs (:func:`settle_pairs`, when the settled single is inadequate): every pair of the fitted
effects, built-in and plug-in, by alternating the members' 1-D fits (:func:`fit_pair`); a pair
whose plug-in raises is one note and left out.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from physval_data.diagnosis.selection import FitResult
from physval_data.errors import ConvergenceError
from physval_data.protocols.lateral_buckling.catalogue import LATERAL_EFFECTS
from physval_data.protocols.lateral_buckling.fit import fit_imperfection, fit_result, profile_eta
from physval_data.protocols.lateral_buckling.model import LateralModel

__all__ = ["ADDED_EFFECTS", "PAIR", "RIGIDITY_SCALE_BOUNDS", "ScaledRigidity", "fit_pair",
           "fit_rigidity_scale", "pairable", "settle_pairs"]

RIGIDITY_SCALE_BOUNDS = LATERAL_EFFECTS["rigidity_scale"].prior
"""Prior range of the factor on the plate rigidity. [-]"""

class ScaledRigidity:
    """The lateral model with every strip's plate rigidity multiplied by ``exp(−shift)`` (and
    any held effects applied).

    Parameters
    ----------
    base : LateralModel
        The campaign's model (its cache and counters are shared).
    shift : float
        s = −ln c, added to every sample's log-Γ* factor. [-]
    applied : tuple of (LateralEffect, float)
        Effects with an ``apply`` held at their values (the other member of a pair).
    """

    def __init__(self, base: LateralModel, shift: float, applied: tuple = ()):
        self.base = base
        self.shift = float(shift)
        self.applied = tuple(applied)
        self.data = base.data

    @property
    def evaluations(self) -> int:
        """Solver runs of the shared model."""
        return self.base.evaluations

    def __call__(self, eta: np.ndarray, misalignment: float, effect=None,
                 value: float = 0.0, applied: tuple = ()) -> np.ndarray:
        """Model d/L per reading at log-Γ* factors ``eta + shift``, the held effects applied
        (see :meth:`LateralModel.__call__`)."""
        return self.base(np.asarray(eta, dtype=float) + self.shift, misalignment, effect, value,
                         applied=self.applied + tuple(applied))


def fit_rigidity_scale(model: LateralModel, u: np.ndarray, reference: FitResult,
                       iterations: int = 5, misalignment: float = 0.0) -> FitResult:
    """Fit the campaign-wide rigidity factor c on top of the per-sample nuisances.

    With ``s = −ln c`` the model depends on ``η_k + s`` only, so the profile χ²(s) is
    stationary where the prior-weighted mean of the re-fitted η vanishes
    (``Σ η_k / σ_k² = 0``). The fit iterates ``s ← s + Σ (η_k/σ_k²) / Σ (1/σ_k²)``, η
    re-fitted by one Gauss–Newton step at each ``s`` (warm-started at the same ``η + s``),
    until the step is below 2 % of the prior sd: with informative data each iteration removes
    most of the remaining gap, and a solver run costs the same as in the imperfection's
    profile. The sd of s is the profile's curvature in closed form,
    ``1 / sqrt(Σ_k a_k b_k / (a_k + b_k))``, ``a_k = Σ (∂f/∂η)² / u²`` over sample k's readings
    (one finite-difference run) and ``b_k = 1/σ_k²``; the sd of c is ``c`` times it.

    Parameters
    ----------
    model : LateralModel
        The model.
    u : numpy.ndarray
        Total sd per reading (the reference's). [-]
    reference : FitResult
        The ``none`` fit (the start).
    iterations : int
        Largest number of updates of s.
    misalignment : float
        Clamp misalignment held fixed (0: the single effect; the pair's current value). [deg]

    Returns
    -------
    FitResult
        ``effect = "rigidity_scale"``, ``value``/``sd`` the factor c on D. [-]
    """
    data = model.data
    lo, hi = -np.log(RIGIDITY_SCALE_BOUNDS[1]), -np.log(RIGIDITY_SCALE_BOUNDS[0])
    with np.errstate(divide="ignore"):
        weight = np.where(data.eta_sd > 0, 1.0 / data.eta_sd**2, 0.0)
    if not np.any(weight > 0):  # nothing stated: c is the nuisance itself, not identifiable
        return fit_result("rigidity_scale", model, u, reference.eta, reference.model, 1.0,
                       np.inf, 1)
    shifted = np.asarray(reference.eta, dtype=float)  # η + s, held across updates of s
    s = 0.0
    fit_eta, f = reference.eta, reference.model
    try:
        for _ in range(iterations):
            step = float(np.sum(weight * (shifted - s)) / np.sum(weight))
            s_new = float(np.clip(s + step, lo, hi))
            scaled = ScaledRigidity(model, s_new)
            fit_eta, f, _ = profile_eta(scaled, u, misalignment, shifted - s_new, iterations=1)
            shifted = fit_eta + s_new
            done = abs(s_new - s) < 0.02 * float(np.min(data.eta_sd[data.eta_sd > 0]))
            s = s_new
            if done:
                break
        scaled = ScaledRigidity(model, s)
        delta = 0.05 * np.maximum(data.eta_sd, 1e-3)
        slope = (scaled(fit_eta + delta, misalignment) - f) / delta[data.sample_index]
    except ConvergenceError:
        return fit_result("rigidity_scale", model, u, reference.eta, reference.model, 1.0,
                       np.inf, 1)
    a = np.bincount(data.sample_index, weights=slope**2 / u**2, minlength=len(data.samples))
    info = float(np.sum(np.where(weight > 0, a * weight / (a + weight), 0.0)))
    sd_s = 1.0 / np.sqrt(info) if info > 0 else float("inf")
    factor = float(np.exp(-s))
    fit = fit_result("rigidity_scale", scaled, u, fit_eta, f, factor, factor * sd_s, 1)
    if fit.chi2 > reference.chi2:  # nested: c = 1 is the reference
        fit = fit_result("rigidity_scale", model, u, reference.eta, reference.model, 1.0,
                      sd_s, 1)
    return fit


ADDED_EFFECTS = {"rigidity_scale": fit_rigidity_scale}
"""Effect name -> fit(model, noise, reference fit) for the effects fitted in this module."""

PAIR = "imperfection+rigidity_scale"
"""The pair of the two built-in effects (catalogue order)."""


class _State:
    """Where a pair's alternating fit stands: each member's value and sd, the nuisances (in
    the coordinates of the model at the current rigidity shift) and the model values."""

    def __init__(self, members: tuple[str, str], start: str, single: FitResult):
        self.values = {name: (single.value if name == start else None) for name in members}
        self.sds = {name: (single.sd if name == start else float("inf")) for name in members}
        self.eta = np.asarray(single.eta, dtype=float)
        self.f = single.model

    def shift(self) -> float:
        c = self.values.get("rigidity_scale")
        return -float(np.log(c)) if c is not None else 0.0

    def held(self, specs: dict, free: str) -> tuple:
        """The plug-in members other than ``free``, at their current values."""
        return tuple((specs[name], value) for name, value in self.values.items()
                     if name not in (free, "imperfection", "rigidity_scale")
                     and value is not None)

    def misalignment(self) -> float:
        m = self.values.get("imperfection")
        return float(m) if m is not None else 0.0


def _fit_member(model: LateralModel, u: np.ndarray, name: str, specs: dict, state: _State
                ) -> FitResult:
    """One member's 1-D fit with the other member held at its current value (the nuisances
    re-fitted), from the state's nuisances."""
    from physval_data.protocols.lateral_buckling.fit import EffectModel, fit_effect

    held = state.held(specs, name)
    if name == "rigidity_scale":  # its own fit starts from the unscaled nuisances
        base = ScaledRigidity(model, 0.0, held)
        start = fit_result("none", base, u, state.eta + state.shift(), state.f, np.nan, np.nan,
                           1)
        return fit_rigidity_scale(base, u, start, misalignment=state.misalignment())
    base = ScaledRigidity(model, state.shift(), held)
    if name == "imperfection":
        # the profile of m at the other's value starts from its m = 0 point
        eta, f, _ = profile_eta(base, u, 0.0, state.eta, iterations=1)
        return fit_imperfection(base, u, fit_result("none", base, u, eta, f, np.nan, np.nan,
                                                    0))[0]
    effect, m = specs[name], state.misalignment()
    null_model = EffectModel(base, effect, m)
    eta, f, _ = profile_eta(null_model, u, float(effect.null), state.eta, iterations=1)
    fit, _ = fit_effect(base, u, fit_result("none", null_model, u, eta, f, np.nan, np.nan, 0),
                        effect, misalignment=m)
    return fit


def fit_pair(model: LateralModel, u: np.ndarray, singles: dict[str, FitResult],
             rounds: int = 2, members: tuple[str, str] = ("imperfection", "rigidity_scale"),
             specs: dict | None = None) -> FitResult:
    """Fit two effects together by alternating their 1-D fits, each with the other held.

    The start is the single fit of the member later in catalogue order; the earlier member is
    fitted at its value, then the later at the earlier's, ``rounds`` times (for the built-in
    pair: the imperfection's profile at the rigidity single's scale, then the scale at that
    misalignment). The members are ``imperfection`` (its profile,
    :func:`~physval_data.protocols.lateral_buckling.fit.fit_imperfection`), ``rigidity_scale``
    (:func:`fit_rigidity_scale`) and any :class:`LateralEffect` with an ``apply`` (a plug-in:
    :func:`~physval_data.protocols.lateral_buckling.fit.fit_effect`, the other member held
    through the solver inputs).

    Parameters
    ----------
    model : LateralModel
        The model.
    u : numpy.ndarray
        Total sd per reading. [-]
    singles : dict
        The single fits (the later member's starts the pair).
    rounds : int
        Alternations.
    members : tuple of str
        The two effects, catalogue order.
    specs : dict, optional
        Effect name -> :class:`LateralEffect` for plug-in members (default: the registry).

    Returns
    -------
    FitResult
        ``effect`` the members joined by ``+``, ``values`` and their ``sds`` (each
        conditional on the other).

    Raises
    ------
    ConvergenceError
        If the solver fails; whatever a plug-in's ``apply`` raises.
    """
    from physval_data.protocols.lateral_buckling.catalogue import effect_spec

    specs = dict(specs or {})
    for name in members:
        if name not in ("imperfection", "rigidity_scale") and name not in specs:
            specs[name] = effect_spec(name)
    first, later = members
    state = _State(members, later, singles[later])
    fit = singles[later]
    for _ in range(rounds):
        for name in (first, later):
            fit = _fit_member(model, u, name, specs, state)
            state.values[name], state.sds[name] = fit.value, fit.sd
            state.eta, state.f = np.asarray(fit.eta, dtype=float), fit.model
    final = ScaledRigidity(model, state.shift(), state.held(specs, ""))
    pair = fit_result("+".join(members), final, u, state.eta, state.f, np.nan, np.nan, 2)
    return dataclasses.replace(pair, values=tuple(state.values[n] for n in members),
                               sds=tuple(state.sds[n] for n in members))


def pairable(name: str, spec) -> bool:
    """Whether an effect can be a member of a pair: a built-in, or a :class:`LateralEffect`
    with an ``apply``."""
    from physval_data.protocols.lateral_buckling.catalogue import LateralEffect

    return name in ("imperfection", "rigidity_scale") or (
        isinstance(spec, LateralEffect) and spec.apply is not None)


def settle_pairs(model: LateralModel, u: np.ndarray, fits: dict, adequacy: dict, effect: str,
                 notes: list[str]) -> tuple[str, dict] | None:
    """Fit every pair of the fitted effects (the settled single is inadequate); ``fits`` and
    ``adequacy`` receive them, ``notes`` one line per pair left out (a plug-in that raises, a
    solver failure).

    Returns ``(name, contract parameters)`` of the best pair by BIC when it is declared
    (adequate and better than the settled single by
    :data:`~physval_data.diagnosis.selection.DETECTION_THRESHOLD`), else None.
    """
    import itertools

    from physval_data.diagnosis.selection import DETECTION_THRESHOLD, chi2_adequacy
    from physval_data.protocols.lateral_buckling.catalogue import registered_effects

    catalogue = registered_effects()
    names = [n for n, spec in catalogue.items() if n in fits and pairable(n, spec)]
    pairs = {}
    for members in itertools.combinations(names, 2):
        key = "+".join(members)
        try:
            pair = fit_pair(model, u, fits, members=members, specs=catalogue)
            if not (np.isfinite(pair.chi2) and np.all(np.isfinite(pair.model))):
                raise ValueError("its model is not finite")
        except Exception as exc:  # noqa: BLE001 - a broken plug-in never stops the others
            notes.append(f"{key} left out: {type(exc).__name__}: {exc}".replace("\n", " "))
            continue
        pairs[key] = fits[key] = pair
        adequacy[key] = chi2_adequacy(pair)
    if not pairs:
        return None
    top = min(pairs, key=lambda key: pairs[key].bic)
    pair = pairs[top]
    if not (adequacy[top].adequate and fits[effect].bic - pair.bic > DETECTION_THRESHOLD):
        return None
    scale = max(1.0, np.sqrt(pair.chi2_per_dof))
    return top, {name: {"value": v, "sd": sd * scale, "units": catalogue[name].units}
                 for name, v, sd in zip(top.split("+"), pair.values, pair.sds, strict=True)}
