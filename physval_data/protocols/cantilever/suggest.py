"""Suggested measurements: the next cantilever readings that would best separate the rivals.

When a diagnosis is degenerate (rivals within the degeneracy threshold) or ``unexplained``, the
fitted rival models predict different H and W at lengths not yet read. For each sample and
each proposed free length, the expected Δχ² between two rivals is the squared difference of
their predicted readings in units of the reading noise of that sample (its median H and W sds
and length sd, through the same noise model the fit uses). Readings are ranked by the expected
Δχ² between the leading pair of rivals (the declared answer and its closest rival by ΔBIC);
the Δχ² for every pair is listed beside it. Rivals are the declared effect and those
degenerate with it, or for ``unexplained`` the three best partial explanations. Proposed
lengths span :data:`LENGTH_RANGE` times the shortest and longest read length (longer samples
reach the large Γ where a tilt of the clamp and of the camera part).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from physval_data.diagnosis.separation import pair_separations
from physval_data.errors import ConvergenceError, PhysvalError
from physval_data.protocols.cantilever.effects import CantileverData
from physval_data.protocols.cantilever.fit import predict, whitener

__all__ = ["LENGTH_RANGE", "rivals", "suggest_measurements"]

LENGTH_RANGE = (0.5, 2.5)
"""Proposed free lengths span this range times the shortest and longest read length. [-]"""

_GRID = 25


def rivals(diagnosis) -> list[str]:
    """The fitted candidates a further reading should tell apart (empty: a clear answer)."""
    fitted = [name for name in [diagnosis.effect, *diagnosis.degenerate_with]
              if name in diagnosis.fits]
    if diagnosis.unexplained:
        fitted = [name for name, _ in diagnosis.candidates if name in diagnosis.fits][:3]
    return fitted if len(fitted) >= 2 else []


def _proposals(data: CantileverData) -> CantileverData:
    """One proposed reading per sample and grid length, with the sample's noise."""
    index, length, gamma, rest, y_sd, rel_sd = [], [], [], [], [], []
    for k in range(len(data.samples)):
        mine = np.flatnonzero(data.sample_index == k)
        if mine.size == 0:
            continue
        lengths = data.length[mine]
        grid = np.geomspace(LENGTH_RANGE[0] * lengths.min(), LENGTH_RANGE[1] * lengths.max(),
                            _GRID)
        per_cube = float(np.median(data.gamma[mine] / lengths**3))
        curvature = float(np.median(data.rest_curvature[mine] / lengths))
        sd_h = float(np.median(data.y_sd[mine, 0] * lengths))
        sd_w = float(np.median(data.y_sd[mine, 1] * lengths))
        sd_l = float(np.median(data.rel_length_sd[mine] * lengths))
        index.append(np.full(grid.size, k))
        length.append(grid)
        gamma.append(per_cube * grid**3)
        rest.append(curvature * grid)
        y_sd.append(np.column_stack([np.full(grid.size, sd_h), np.full(grid.size, sd_w)])
                    / grid[:, None])
        rel_sd.append(sd_l / grid)
    n = int(sum(a.size for a in length))
    return replace(data, sample_index=np.concatenate(index), length=np.concatenate(length),
                   gamma=np.concatenate(gamma), rest_curvature=np.concatenate(rest),
                   y=np.zeros((n, 2)), y_sd=np.concatenate(y_sd),
                   rel_length_sd=np.concatenate(rel_sd), points=None)


def suggest_measurements(diagnosis, top: int = 5) -> list[dict]:
    """The proposed readings that best separate the diagnosis's rivals.

    Parameters
    ----------
    diagnosis : Diagnosis
        A cantilever diagnosis (:func:`~physval_data.protocols.cantilever.diagnose.diagnose_data`).
    top : int
        Number of readings to return. [-]

    Returns
    -------
    list of dict
        Best first: ``sample``, ``length`` [m], ``expected_delta_chi2`` (between the leading
        rivals), ``rivals`` (that pair, ``"a vs b"``) and ``by_pair`` (every pair ->
        expected Δχ²). Empty when the answer is clear-cut.
    """
    if diagnosis.data.model_offset is not None:
        raise PhysvalError("--suggest proposes readings against the reference; it does not go "
                           "with --solver (the solver's map covers the campaign's own points)")
    names = rivals(diagnosis)
    if not names:
        return []
    proposals = _proposals(diagnosis.data)
    white = whitener(proposals)
    predictions: dict[str, np.ndarray] = {}
    for name in names:
        fit = diagnosis.fits[name]
        members = diagnosis.members.get(name, (name,)) if name != "none" else ()
        specs = tuple(diagnosis.effect_specs[m] for m in members)  # the fitted effects
        try:
            predictions[name] = predict(proposals, fit.eta, specs or None,
                                        fit.values if specs else 0.0)
        except ConvergenceError:
            continue
    by_pair, leading = pair_separations(  # leading: the answer and its closest rival
        [n for n in names if n in predictions],
        lambda a, b: np.sum(white((predictions[a] - predictions[b])[:, :, None])[:, :, 0] ** 2,
                            axis=1))
    if leading is None:
        return []
    score = by_pair[leading]
    order = [i for i in np.argsort(-score) if np.isfinite(score[i])][:top]
    return [{"sample": proposals.samples[int(proposals.sample_index[i])],
             "length": float(proposals.length[i]),
             "expected_delta_chi2": float(score[i]),
             "rivals": leading,
             "by_pair": {label: float(values[i]) for label, values in by_pair.items()}}
            for i in order]
