"""Cantilever candidates beyond one effect: pairs and triples fitted with the same nuisances.

When the best single effect is not adequate (:mod:`physval_data.diagnosis.selection`), two
effects may be present at once (a curled strip in a tilted clamp). Every pair of applicable
effects is fitted, each effect with its own parameter, from the singles' fitted values (all
pairs: measured, a member of a real pair can be masked by the other and rank low alone, as a
clamp tilt beside a strong rest curvature does). The
criterion is the same BIC as for singles (``k`` = number of effect parameters).

Screening: fitting all pairs of eight effects is 28 nonlinear fits, most of them of pairs
whose second member adds nothing. Each pair's χ² is first predicted by one Gauss–Newton step
from each member's single fit, with the Jacobian columns of every effect and nuisance taken
once at the reference fit (one stacked solve for the whole catalogue); only the
:data:`SCREEN_KEEP` pairs predicted best, and any predicted within :data:`SCREEN_MARGIN` of the
best, are fitted. A step that would take a one-sided effect out of its range predicts no gain.

Triples are not fitted: measured on the open-world benchmark, with eight effects a triple fits
outside physics (a thickness taper, a clip part-way along) adequately about as often as it
fits a real triple, so a named triple would be a confident wrong answer more often than not.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from physval_data.diagnosis.selection import FitResult
from physval_data.protocols.cantilever.effects import CantileverData, Effect, model_inputs
from physval_data.protocols.cantilever.fit import Whitener, fit_candidate, solve_inputs

__all__ = ["MIN_DOF_PER_PARAMETER", "SCREEN_KEEP", "SCREEN_MARGIN", "CombinationSearch",
           "fit_combinations", "predicted_pair_chi2", "safe_fit"]

MIN_DOF_PER_PARAMETER = 3
"""A combination of k effects is fitted only with at least this many readings per free
parameter (nuisances included). [-]"""


SCREEN_KEEP = 5
"""Pairs fitted at least (the best predicted by the Gauss–Newton screen), of 28 for eight
effects. [-]"""

SCREEN_MARGIN = 10.0
"""Pairs predicted within this χ² of the best predicted pair are fitted too: above the ΔBIC a
rival pair may trail the declared one by and still count
(:data:`~physval_data.protocols.cantilever.diagnose.RIVAL_MARGIN`, 6) plus the screen's error
(on open-world cases the predicted χ² of the best pairs lay within about 3 of the fitted
one; for strong signals, χ² of a few hundred, the step can miss by a third of the gain, which
:data:`SCREEN_KEEP` absorbs). [-]"""

_SCREEN_STEP = 1e-4
"""Relative (η) and scale-relative (effect) finite-difference step of the screen's columns."""


@dataclass
class CombinationSearch:
    """Fitted combinations and what was skipped.

    Attributes
    ----------
    fits : dict
        ``"a+b"`` (catalogue order) -> FitResult.
    members : dict
        ``"a+b"`` -> tuple of the member names.
    notes : list of str
        Why combinations were not fitted, or failed.
    """

    fits: dict[str, FitResult] = field(default_factory=dict)
    members: dict[str, tuple[str, ...]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def safe_fit(data: CantileverData, white: Whitener, effects: tuple[Effect, ...],
             eta_start: np.ndarray | None, value_start: tuple[float, ...] | None,
             notes: list[str]) -> FitResult | None:
    """:func:`fit_candidate`, with any failure of an effect's own code turned into a note.

    A plugged-in effect that raises, or makes the model non-finite, is left out with a
    one-line note naming it; the other candidates still run.
    """
    name = "+".join(e.name for e in effects)
    try:
        fit = fit_candidate(data, white, effects, eta_start=eta_start, value_start=value_start)
    except Exception as exc:  # an effect's apply is outside code: report, never crash
        notes.append(f"{name} left out: {type(exc).__name__}: {exc}".split("\n")[0])
        return None
    if not (np.isfinite(fit.chi2) and np.all(np.isfinite(fit.model))):
        notes.append(f"{name} left out: its model is not finite at the fitted values")
        return None
    return fit


def _screen_columns(data: CantileverData, white: Whitener, catalogue: dict[str, Effect],
                    names: list[str], none: FitResult) -> tuple[np.ndarray, np.ndarray, list]:
    """Whitened Jacobian columns at the reference fit: of the nuisances (with their prior rows)
    and of each effect at its starting value; and the side each effect may move to."""
    free = np.flatnonzero(data.eta_sd > 0)
    eta = none.eta
    sets = [model_inputs(data, eta, None, 0.0), model_inputs(data, eta + _SCREEN_STEP, None, 0.0)]
    steps, sides = [], []
    for name in names:
        spec = catalogue[name]
        lo, hi = spec.bounds(data)
        start = float(np.clip(spec.start_value(data), lo, hi))
        h = _SCREEN_STEP * spec.scale
        h = h if start + h <= hi else -h
        sets += [model_inputs(data, eta, spec, start), model_inputs(data, eta, spec, start + h)]
        steps.append(h)
        width = hi - lo
        sides.append(1 if start - lo < 1e-3 * width else -1 if hi - start < 1e-3 * width else 0)
    stacked = {key: np.concatenate([s[key] for s in sets]) for key in sets[0]}
    out = solve_inputs(data, stacked).reshape(len(sets), -1, 2)
    rows = 2 * data.n_points + free.size
    eta_cols = np.zeros((rows, free.size))
    d_eta = -white((out[1] - out[0])[:, :, None])[:, :, 0] / _SCREEN_STEP
    for j, k in enumerate(free):
        mine = data.sample_index == k
        column = np.zeros_like(d_eta)
        column[mine] = d_eta[mine]
        eta_cols[:2 * data.n_points, j] = column.ravel()
        eta_cols[2 * data.n_points + j, j] = 1.0 / data.eta_sd[k]
    effect_cols = np.zeros((rows, len(names)))
    for j, h in enumerate(steps):
        base, moved = out[2 + 2 * j], out[3 + 2 * j]
        effect_cols[:2 * data.n_points, j] = (-white((moved - base)[:, :, None])[:, :, 0]
                                              / h).ravel()
    return eta_cols, effect_cols, sides


def predicted_pair_chi2(data: CantileverData, white: Whitener, catalogue: dict[str, Effect],
                        singles: dict[str, FitResult], none: FitResult,
                        names: list[str]) -> dict[tuple[str, str], float]:
    """χ² of every pair predicted by one Gauss–Newton step from each member's single fit.

    Parameters
    ----------
    data, white : CantileverData, Whitener
        The campaign and its noise model.
    catalogue : dict
        Effect name -> Effect.
    singles : dict
        Fitted single effects.
    none : FitResult
        The reference fit (where the Jacobian columns are taken).
    names : list of str
        The effects to pair (catalogue order).

    Returns
    -------
    dict
        (a, b) -> predicted χ² of the pair (the smaller of the steps from a and from b). [-]
    """
    eta_cols, effect_cols, sides = _screen_columns(data, white, catalogue, names, none)
    free = np.flatnonzero(data.eta_sd > 0)
    residual = {}
    for name in names:
        fit = singles[name]
        residual[name] = np.concatenate([fit.z.ravel(), fit.eta[free] / data.eta_sd[free]])

    def step(start: int, added: int) -> float:
        r = residual[names[start]]
        jac = np.column_stack([eta_cols, effect_cols[:, start], effect_cols[:, added]])
        delta = -np.linalg.lstsq(jac, r, rcond=None)[0]
        if sides[added] * delta[-1] < 0:  # out of a one-sided range: no gain from it
            return float(singles[names[start]].chi2)
        return float(np.sum((r + jac @ delta) ** 2))

    return {(names[i], names[j]): min(step(i, j), step(j, i))
            for i, j in itertools.combinations(range(len(names)), 2)}


def _order_key(catalogue: dict[str, Effect], names: tuple[str, ...]) -> tuple[str, ...]:
    position = {name: k for k, name in enumerate(catalogue)}
    return tuple(sorted(names, key=lambda n: position[n]))


def fit_combinations(data: CantileverData, white: Whitener, catalogue: dict[str, Effect],
                     singles: dict[str, FitResult], none: FitResult,
                     screen: bool = True) -> CombinationSearch:
    """Fit the pairs of the applicable single effects (all, or those the screen keeps).

    Parameters
    ----------
    data, white : CantileverData, Whitener
        The campaign and its noise model.
    catalogue : dict
        Effect name -> Effect (catalogue order).
    singles : dict
        Fitted single effects (name -> FitResult): their values start the combinations.
    none : FitResult
        The reference fit (its nuisances start the combinations).
    screen : bool
        Fit only the pairs the Gauss–Newton screen keeps (default); False fits all.

    Returns
    -------
    CombinationSearch
    """
    search = CombinationSearch()
    names = [n for n in catalogue if n in singles]
    n_free = int(np.count_nonzero(data.eta_sd > 0))
    if len(names) < 2:
        search.notes.append("combinations not fitted: fewer than two applicable effects")
        return search
    if none.n_data < MIN_DOF_PER_PARAMETER * (n_free + 2):
        search.notes.append(f"combinations not fitted: {none.n_data} readings are too few for "
                            f"two effects and {n_free} nuisances (at least "
                            f"{MIN_DOF_PER_PARAMETER} per parameter)")
        return search

    def fit(members: tuple[str, ...]) -> None:
        members = _order_key(catalogue, members)
        key = "+".join(members)
        if key in search.fits:
            return
        starts = tuple(singles[m].value for m in members)
        result = safe_fit(data, white, tuple(catalogue[m] for m in members), none.eta, starts,
                          search.notes)
        if result is not None and result.chi2 > min(singles[m].chi2 for m in members):
            # nested in each member: it cannot fit worse; restart from the null values
            retry = safe_fit(data, white, tuple(catalogue[m] for m in members), none.eta,
                             None, search.notes)
            if retry is not None and retry.chi2 < result.chi2:
                result = retry
        if result is not None:
            search.fits[key] = result
            search.members[key] = members

    pairs = list(itertools.combinations(names, 2))
    if screen:
        try:
            predicted = predicted_pair_chi2(data, white, catalogue, singles, none, names)
        except Exception:  # noqa: BLE001 - a plug-in may raise anything: fit every pair
            predicted = {}
        if predicted and not all(np.isfinite(predicted[pair]) for pair in pairs):
            predicted = {}  # a prediction that cannot be ranked: fit every pair
        if predicted:
            ranked = sorted(pairs, key=lambda pair: predicted[pair])
            best = predicted[ranked[0]]
            pairs = [pair for k, pair in enumerate(ranked)
                     if k < SCREEN_KEEP or predicted[pair] <= best + SCREEN_MARGIN]
            if len(pairs) < len(ranked):
                search.notes.append(f"pairs: {len(pairs)} of {len(ranked)} fitted (the others "
                                    "predicted worse by a Gauss-Newton step from their members' "
                                    "single fits)")
    for pair in pairs:
        fit(pair)
    return search
