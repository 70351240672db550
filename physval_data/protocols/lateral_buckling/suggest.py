"""Suggested measurements: the next lateral-buckling readings that would best separate the rivals.

Two kinds of reading are proposed per sample: a clamp tilt on a length already swept (the
strip turned from 90 deg down as before, read at one more tilt: :data:`TILTS_DEG`, dense at
small tilt where an imperfect pitchfork parts from a shifted one), and a tilt-0 reading at a
new free length (:data:`LENGTH_RANGE` times the sample's read lengths, set to the millimetre;
compared as ``|d|`` like every tilt-0 reading without a sweep). Each fitted rival — ``none``,
``imperfection`` (misalignment ``m``), ``rigidity_scale`` (factor ``c``), their pair — predicts
d/L there through the diagnosis's own model (its solver, with the rival's fitted η per sample
and parameters), and the expected Δχ² of one reading between two rivals is
``((f_a − f_b) / u)²`` with ``u`` the diagnosis's noise model at that reading
(:func:`~physval_data.protocols.lateral_buckling.diagnose.noise_sd`: the sample's reading sd of
d, and its stated tilt and length sds through the model at the reference fit).

Readings are ranked by the expected Δχ² between the leading rivals (the declared effect and its
closest rival, or the two best partial explanations of an ``unexplained`` verdict: the rule of
:func:`~physval_data.protocols.cantilever.suggest.rivals`); every pair's value is listed too.
The models are held at their fit (the nuisances are not refitted per proposal), as for the
cantilever. The proposals are solved together with the campaign's own readings, so that a
proposed tilt is reached along the same turning path as the sweep it joins.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from physval_data.diagnosis.separation import pair_separations
from physval_data.errors import ConvergenceError
from physval_data.protocols.cantilever.suggest import rivals
from physval_data.protocols.lateral_buckling.fit import noise_sd
from physval_data.protocols.lateral_buckling.model import (
    LateralData,
    LateralModel,
    unswept_readings,
)

__all__ = ["LENGTH_RANGE", "TILTS_DEG", "format_suggestions", "proposals",
           "rival_predictions", "suggest_measurements"]

TILTS_DEG = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 15.0,
             20.0, 30.0, 45.0)
"""Proposed clamp tilts on every swept length. [deg]"""

LENGTH_RANGE = (0.6, 1.6)
"""Proposed tilt-0 lengths span this range times the sample's shortest and longest length. [-]"""

_LENGTHS = 15


def _rows_of(inputs: pd.DataFrame, template: pd.Series, length: float, tilts: np.ndarray
             ) -> pd.DataFrame:
    """Solver input rows of one sample at ``length`` [m] and ``tilts`` [rad] (the length's
    dependent columns rescaled)."""
    rows = pd.DataFrame([template] * len(tilts)).reset_index(drop=True)
    scale = length / float(template["length"])
    rows["length"] = length
    rows["tilt"] = tilts
    rows["gamma_star"] = float(template["gamma_star"]) * scale**3
    if "w_over_L" in rows:
        rows["w_over_L"] = float(template["w_over_L"]) / scale
    return rows[inputs.columns]


def proposals(data: LateralData) -> tuple[LateralData, np.ndarray]:
    """The campaign's readings followed by the proposed ones, with each sample's noise.

    Returns
    -------
    data : LateralData
        Readings and proposals (``y`` 0 at the proposals).
    proposed : numpy.ndarray
        Which rows are proposals. [-]
    """
    frames, length, tilt, index, y_sd, tilt_sd, rel_sd = [], [], [], [], [], [], []
    for k in range(len(data.samples)):
        mine = np.flatnonzero(data.sample_index == k)
        if mine.size == 0:
            continue
        d_sd = float(np.median(data.y_sd[mine] * data.length[mine]))  # [m]
        sd_tilt = float(np.median(data.tilt_sd[mine]))
        sd_length = float(np.median(data.rel_length_sd[mine] * data.length[mine]))
        template = data.inputs.iloc[mine[0]]
        swept = np.unique(data.length[mine[~data.isolated[mine]]])
        wanted = [(value, np.radians(np.asarray(TILTS_DEG))) for value in swept]
        grid = np.round(np.geomspace(LENGTH_RANGE[0] * data.length[mine].min(),
                                     LENGTH_RANGE[1] * data.length[mine].max(), _LENGTHS), 3)
        read = np.round(data.length[mine], 3)
        wanted += [(float(value), np.zeros(1)) for value in np.unique(grid)
                   if not np.any(np.isclose(value, read))]
        for value, tilts in wanted:
            frames.append(_rows_of(data.inputs, template, float(value), tilts))
            length.append(np.full(tilts.size, float(value)))
            tilt.append(tilts)
            index.append(np.full(tilts.size, k))
            y_sd.append(np.full(tilts.size, d_sd / value))
            tilt_sd.append(np.full(tilts.size, sd_tilt))
            rel_sd.append(np.full(tilts.size, sd_length / value))
    n_new = int(sum(a.size for a in length))
    inputs = pd.concat([data.inputs, *frames], ignore_index=True)
    if "point" in inputs:  # the proposals get points of their own after the campaign's
        first = int(np.max(data.inputs["point"].to_numpy(), initial=-1)) + 1
        inputs.loc[data.n_points:, "point"] = np.arange(first, first + n_new)
    sample_index = np.r_[data.sample_index, *index].astype(int)
    all_length = np.r_[data.length, *length]
    all_tilt = np.r_[data.tilt, *tilt]
    isolated = unswept_readings(sample_index, all_length, all_tilt)
    combined = replace(data, inputs=inputs, sample_index=sample_index, length=all_length,
                       tilt=all_tilt, y=np.r_[data.y, np.zeros(n_new)],
                       y_sd=np.r_[data.y_sd, *y_sd], tilt_sd=np.r_[data.tilt_sd, *tilt_sd],
                       rel_length_sd=np.r_[data.rel_length_sd, *rel_sd], isolated=isolated)
    return combined, np.r_[np.zeros(data.n_points, bool), np.ones(n_new, bool)]


def _parameters(diagnosis, name: str) -> tuple[float, float]:
    """(misalignment [deg], rigidity factor [-]) of a fitted candidate."""
    fit = diagnosis.fits[name]
    if name == "none":
        return 0.0, 1.0
    if name == "imperfection":
        return float(fit.value), 1.0
    if name == "rigidity_scale":
        return 0.0, float(fit.value)
    members = name.split("+")
    values = dict(zip(members, fit.values, strict=True))
    return float(values.get("imperfection", 0.0)), float(values.get("rigidity_scale", 1.0))


def rival_predictions(diagnosis, model: LateralModel, names: list[str]
                      ) -> dict[str, np.ndarray]:
    """d/L of every row of ``model`` under each fitted rival (its η, misalignment and factor);
    a rival whose model cannot be solved there is left out."""
    from physval_data.protocols.lateral_buckling.catalogue import LATERAL_EFFECTS, effect_spec

    out = {}
    for name in names:
        fit = diagnosis.fits[name]
        plugged = None if name == "none" or "+" in name or name in LATERAL_EFFECTS \
            else effect_spec(name)
        try:
            if plugged is not None:  # a plug-in: its apply at its fitted value
                out[name] = model(np.asarray(fit.eta, dtype=float), 0.0, plugged, fit.value)
                continue
            misalignment, factor = _parameters(diagnosis, name)
            eta = np.asarray(fit.eta, dtype=float) - np.log(factor)
            out[name] = model(eta, misalignment)
        except ConvergenceError:
            continue
    return out


def suggest_measurements(diagnosis, top: int = 5) -> list[dict]:
    """The proposed tilts and tilt-0 lengths that best separate the diagnosis's rivals.

    Parameters
    ----------
    diagnosis : LateralDiagnosis
        A lateral-buckling diagnosis
        (:func:`~physval_data.protocols.lateral_buckling.diagnose.diagnose_lateral`); its
        ``model`` gives the solver (default: the reference 3D rod).
    top : int
        Number of readings to return. [-]

    Returns
    -------
    list of dict
        Best first: ``sample``, ``length`` [m], ``tilt_deg`` (the clamp tilt [deg]; 0 for a
        new length), ``sweep`` (whether the reading joins an existing tilt sweep),
        ``expected_delta_chi2`` (between the leading rivals), ``rivals`` (``"a vs b"``) and
        ``by_pair`` (every pair -> expected Δχ²). Empty when the answer is clear-cut.
    """
    names = rivals(diagnosis)
    if not names:
        return []
    base = diagnosis.model
    data, proposed = proposals(diagnosis.data)
    model = LateralModel(data, base.solver if base is not None else None,
                         base.variant if base is not None else None)
    noise = noise_sd(model, np.asarray(diagnosis.fit_before.eta, dtype=float))[proposed]
    predictions = {name: values[proposed]
                   for name, values in rival_predictions(diagnosis, model, names).items()}
    by_pair, leading = pair_separations(
        [n for n in names if n in predictions],
        lambda a, b: ((predictions[a] - predictions[b]) / noise) ** 2)
    if leading is None:
        return []
    score = by_pair[leading]
    order = [i for i in np.argsort(-score, kind="stable") if np.isfinite(score[i])][:top]
    index, length, tilt = (a[proposed] for a in (data.sample_index, data.length, data.tilt))
    isolated = data.isolated[proposed]
    return [{"sample": data.samples[int(index[i])],
             "length": float(length[i]),
             "tilt_deg": float(np.degrees(tilt[i])),
             "sweep": bool(not isolated[i]),
             "expected_delta_chi2": float(score[i]),
             "rivals": leading,
             "by_pair": {label: float(values[i]) for label, values in by_pair.items()}}
            for i in order]


def format_suggestions(diagnosis) -> list[str]:
    """Lines of the diagnosis's ``format()`` for its suggested readings
    (:meth:`~physval_data.diagnosis.result.Diagnosis.suggestion_lines`)."""
    return diagnosis.suggestion_lines(
        lambda row: f"L = {row['length'] * 100:.1f} cm, tilt {row['tilt_deg']:g} deg"
        + (" (in its sweep)" if row["sweep"] else ""))
