"""Suggested measurements: the next stick-slip clamp displacements that would best separate the
rivals.

Each fitted rival — ``none``, ``friction_coefficient`` (μ), ``clamp_angle`` (δ),
``displacement_offset`` (c), their pairs — predicts Q/P along a descent of the clamp through the
diagnosis's own model (:class:`~physval_data.protocols.stick_slip.diagnose.StickSlipModel`: the
stuck elastica while ``|Q| ≤ μ P``, the friction limit after the onset), with the rival's fitted
log-Γ factor per sample, μ, δ and c (a displacement offset moves the path to ``Δy + c``, as its
fit does). Proposed readings are clamp displacements per sample on a grid of
:data:`GRID_STEP` from just after first contact to the deepest of the full descent
(:data:`~physval_data.protocols.stick_slip.reduce.FULL_DESCENT`) and the sample's deepest
reading, read on a fresh descent. The expected Δχ² of one reading between two rivals is
``((f_a − f_b) / u)²``, ``u`` the diagnosis's noise model there: the Q/P sd of the sample's
load cell, ``σ_F sqrt(1 + (Q/P)²) / P`` with P of the reference fit (it grows near first
contact, where P is small; σ_F recovered from the sample's readings), and its Δy reading sd
through the stuck curve's slope (recovered from the readings' total sds and the reference fit's
slope).

Readings are ranked by the expected Δχ² between the leading rivals (the rule of
:func:`~physval_data.protocols.cantilever.suggest.rivals`); every pair's value is listed too.
The models are held at their fit (the nuisances are not refitted per proposal), as for the
cantilever. A proposal past a rival's onset of sliding is predicted at that rival's friction
limit: the run may stop there (the tip slides), which is itself the information.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from physval_data.diagnosis.separation import pair_separations
from physval_data.errors import ConvergenceError
from physval_data.protocols.cantilever.suggest import rivals
from physval_data.protocols.stick_slip.catalogue import STICK_SLIP_EFFECTS, effect_spec
from physval_data.protocols.stick_slip.effects import MIN_DISPLACEMENT
from physval_data.protocols.stick_slip.model import StickSlipModel
from physval_data.protocols.stick_slip.reduce import FULL_DESCENT

__all__ = ["GRID_STEP", "format_suggestions", "proposed_displacements", "rival_parameters",
           "suggest_measurements"]

GRID_STEP = 0.01
"""Spacing of the proposed clamp displacements. [L]"""

_FIRST = 0.005
"""Shallowest proposed clamp displacement. [L]"""


def proposed_displacements(data) -> list[np.ndarray]:
    """Per sample, the proposed clamp displacements Δy/L, increasing (one descent). [-]"""
    out = []
    for k in range(len(data.samples)):
        deepest = max(FULL_DESCENT, float(data.last_dy[k]))
        out.append(np.r_[_FIRST, np.arange(GRID_STEP, deepest + 1e-9, GRID_STEP)])
    return out


def rival_parameters(fit) -> tuple[np.ndarray, float, float, float]:
    """(η per sample, μ, clamp angle offset δ [rad], displacement offset c [L]) of a fit."""
    members = getattr(fit, "members", None)
    if members is not None:
        c = dict(zip(members, fit.values, strict=True)).get("displacement_offset", 0.0)
    else:
        c = fit.value if fit.effect == "displacement_offset" else 0.0
    return (np.asarray(fit.eta, dtype=float), float(fit.mu), float(fit.offset), float(c))


def _predict(data, grids: list[np.ndarray], fit) -> np.ndarray:
    """Q/P at every proposed displacement under one fitted rival (samples in order)."""
    eta, mu, delta, c = rival_parameters(fit)
    moved = replace(data, path_dy=[np.maximum(g + c, MIN_DISPLACEMENT) for g in grids],
                    next_dy=np.full(len(grids), np.nan))
    plugged = None if fit.effect == "none" or "+" in fit.effect \
        or fit.effect in STICK_SLIP_EFFECTS else effect_spec(fit.effect)
    if getattr(plugged, "apply", None) is not None:  # a plug-in: its apply at its value
        moved = plugged.apply(moved, float(fit.value))
    model = StickSlipModel(moved)
    return np.concatenate([model.sample(k, float(eta[k]), mu, delta)[0]
                           for k in range(len(grids))])


def _normal_force(data, grids: list[np.ndarray], fit) -> np.ndarray:
    """P [B/L²] of the stuck strip at every proposed displacement under a fitted rival."""
    from physval_data.protocols.stick_slip.reference import stuck_curve

    eta, _, delta, c = rival_parameters(fit)
    return np.concatenate([
        stuck_curve(float(data.gamma[k] * np.exp(eta[k])), float(data.clamp_angle + delta),
                    np.maximum(grid + c, MIN_DISPLACEMENT)).P
        for k, grid in enumerate(grids)])


def _noise(data, grids: list[np.ndarray], reference: np.ndarray, normal: np.ndarray
           ) -> np.ndarray:
    """Total sd of Q/P at the proposals under the reduction's noise model. [-]

    A load-cell sd σ_F on Q and on P gives ``sd(Q/P) = σ_F sqrt(1 + (Q/P)²) / P``: σ_F per
    sample is recovered from its readings (the reference fit's P interpolated there), and the
    Δy reading sd from the readings' total sds over the reference's slope.
    """
    out, start = [], 0
    for k, grid in enumerate(grids):
        curve = reference[start:start + grid.size]
        force = normal[start:start + grid.size]
        start += grid.size
        slope = np.gradient(curve, grid)
        mine = np.flatnonzero(data.sample_index == k)
        dy, y_sd = data.dy[mine], data.y_sd[mine]
        at_readings = np.abs(np.interp(dy, grid, slope))
        ratio = np.interp(dy, grid, curve)
        force_sd = float(np.median(y_sd * np.interp(dy, grid, force)
                                   / np.sqrt(1.0 + ratio**2)))
        extra = np.sqrt(np.maximum(data.noise[mine] ** 2 - y_sd**2, 0.0))
        usable = at_readings > 1e-9
        dy_sd = float(np.median(extra[usable] / at_readings[usable])) if usable.any() else 0.0
        with np.errstate(divide="ignore"):
            reading = np.where(force > 0, force_sd * np.sqrt(1.0 + curve**2) / force, np.inf)
        out.append(np.sqrt(reading**2 + (slope * dy_sd) ** 2))
    return np.concatenate(out)


def suggest_measurements(diagnosis, top: int = 5) -> list[dict]:
    """The proposed clamp displacements that best separate a stick-slip diagnosis's rivals.

    Parameters
    ----------
    diagnosis : StickSlipDiagnosis
        A stick-slip diagnosis
        (:func:`~physval_data.protocols.stick_slip.diagnose.diagnose_stick_slip`).
    top : int
        Number of readings to return. [-]

    Returns
    -------
    list of dict
        Best first: ``sample``, ``clamp_displacement_over_L`` (Δy/L of the proposed reading,
        on a fresh descent) [-], ``expected_delta_chi2`` (between the leading rivals),
        ``rivals`` (``"a vs b"``), ``by_pair`` (every pair -> expected Δχ²) and ``Q_over_P``
        (each rival's prediction there). Empty when the answer is clear-cut.
    """
    names = rivals(diagnosis)
    if not names:
        return []
    data = diagnosis.data
    grids = proposed_displacements(data)
    predictions = {}
    for name in [*names, "none"]:
        try:
            predictions[name] = _predict(data, grids, diagnosis.fits[name])
        except ConvergenceError:
            continue
    if "none" not in predictions:
        return []
    try:
        normal = _normal_force(data, grids, diagnosis.fits["none"])
    except ConvergenceError:
        return []
    noise = _noise(data, grids, predictions["none"], normal)
    by_pair, leading = pair_separations(
        [n for n in names if n in predictions],
        lambda a, b: ((predictions[a] - predictions[b]) / noise) ** 2)
    if leading is None:
        return []
    score = by_pair[leading]
    index = np.concatenate([np.full(g.size, k) for k, g in enumerate(grids)])
    dy = np.concatenate(grids)
    order = [i for i in np.argsort(-score, kind="stable") if np.isfinite(score[i])][:top]
    return [{"sample": data.samples[int(index[i])],
             "clamp_displacement_over_L": float(dy[i]),
             "expected_delta_chi2": float(score[i]),
             "rivals": leading,
             "by_pair": {label: float(values[i]) for label, values in by_pair.items()},
             "Q_over_P": {n: float(predictions[n][i]) for n in names if n in predictions}}
            for i in order]


def format_suggestions(diagnosis) -> list[str]:
    """Lines of the diagnosis's ``format()`` for its suggested readings
    (:meth:`~physval_data.diagnosis.result.Diagnosis.suggestion_lines`)."""
    return diagnosis.suggestion_lines(
        lambda row: f"Δy/L = {row['clamp_displacement_over_L']:.3f}")
