"""Suggested measurements: the next bend-twist lengths that would best separate the rivals.

A bend-twist observation is binary (the rod hangs planar or 3D). Each fitted rival puts each
sample's transition at its own fitted ``L_c e^η`` (in read lengths, its nuisance included), and
predicts ``P_a(3D | L) = Φ((L − L_c,a e^η_a) / s)`` with the probit width of the diagnosis,
``s² = σ_L² + (b L)²`` (the sample's length sd and the observation blur ``b``). If rival ``a``
made the data, one further observation at ``L`` raises the deviance of ``b`` over ``a`` by
``2 KL(P_a ‖ P_b)`` on average (the expected log-likelihood ratio of a Bernoulli reading); the
expected Δχ² ranked here is the mean over which of the two is true,
``KL(P_a ‖ P_b) + KL(P_b ‖ P_a)`` (the Jeffreys divergence). It is largest between the two
rivals' transitions, where one says "3D" and the other "planar", and bounded by how sharply the
call is made there.

Rivals are those of the cantilever's rule (:func:`~physval_data.protocols.cantilever.suggest.
rivals`): the declared effect and those degenerate with it, or for ``unexplained`` the three best
partial explanations. Proposed lengths span :data:`LENGTH_RANGE` times the range of the sample's
read lengths and of the rivals' transitions, set to the millimetre (as a length is set on the
rig). The models are held at their fit (the nuisances are not refitted per proposal), as for the
cantilever.
"""

from __future__ import annotations

import numpy as np
from scipy.special import log_ndtr, ndtr

from physval_data.diagnosis.separation import pair_separations
from physval_data.protocols.bend_twist.readings import OBSERVATION_BLUR
from physval_data.protocols.cantilever.suggest import rivals

__all__ = ["LENGTH_RANGE", "expected_deviance_gain", "suggest_measurements"]

LENGTH_RANGE = (0.8, 1.2)
"""Proposed lengths span this range times the shortest and longest of the sample's read
lengths and its rivals' transitions. [-]"""

_GRID = 81


def expected_deviance_gain(z_a: np.ndarray, z_b: np.ndarray) -> np.ndarray:
    """Expected deviance difference of one binary observation between two rivals.

    Parameters
    ----------
    z_a, z_b : numpy.ndarray
        Each rival's probit argument ``(L − L_c) / s``: P(3D) = Φ(z). [-]

    Returns
    -------
    numpy.ndarray
        ``KL(a ‖ b) + KL(b ‖ a)``: the mean over the two rivals of the expected increase of
        the other's deviance (``2 KL``) when that one made the observation (log-probabilities
        from ``log_ndtr``, exact far in the tails). [-]
    """
    p_a, p_b = ndtr(z_a), ndtr(z_b)
    return ((p_a - p_b) * (log_ndtr(z_a) - log_ndtr(z_b))
            + (p_b - p_a) * (log_ndtr(-z_a) - log_ndtr(-z_b)))


def _length_sd(data, k: int) -> float:
    """The sample's length sd, recovered from its probit widths. [m]"""
    mine = data.sample_index == k
    var = data.spread[mine] ** 2 - (OBSERVATION_BLUR * data.length[mine]) ** 2
    return float(np.sqrt(max(float(np.median(var)), 0.0)))


def suggest_measurements(diagnosis, top: int = 5) -> list[dict]:
    """The proposed free lengths that best separate a bend-twist diagnosis's rivals.

    Parameters
    ----------
    diagnosis : BendTwistDiagnosis
        A bend-twist diagnosis
        (:func:`~physval_data.protocols.bend_twist.diagnose.diagnose_bend_twist`).
    top : int
        Number of readings to return. [-]

    Returns
    -------
    list of dict
        Best first: ``sample``, ``length`` [m], ``expected_delta_chi2`` (between the leading
        rivals), ``rivals`` (that pair, ``"a vs b"``), ``by_pair`` (every pair -> expected
        Δχ²) and ``p_3d`` (each rival's probability of a 3D observation there). Empty when
        the answer is clear-cut.
    """
    names = [n for n in rivals(diagnosis) if n in diagnosis.transitions]
    if len(names) < 2:
        return []
    data = diagnosis.data
    samples, lengths, spreads = [], [], []
    for k in range(len(data.samples)):
        mine = data.sample_index == k
        if not mine.any():
            continue
        marks = np.r_[data.length[mine], [float(diagnosis.transitions[n][k]) for n in names]]
        grid = np.unique(np.round(np.linspace(LENGTH_RANGE[0] * marks.min(),
                                              LENGTH_RANGE[1] * marks.max(), _GRID), 3))
        sd = _length_sd(data, k)
        samples.append(np.full(grid.size, k))
        lengths.append(grid)
        spreads.append(np.sqrt(sd**2 + (OBSERVATION_BLUR * grid) ** 2))
    index, length, spread = map(np.concatenate, (samples, lengths, spreads))
    z = {n: (length - np.asarray(diagnosis.transitions[n], dtype=float)[index]) / spread
         for n in names}
    by_pair, leading = pair_separations(  # leading: the answer and its closest rival
        names, lambda a, b: expected_deviance_gain(z[a], z[b]))
    score = by_pair[leading]
    order = [i for i in np.argsort(-score, kind="stable")
             if np.isfinite(score[i]) and score[i] > 0][:top]
    return [{"sample": data.samples[int(index[i])],
             "length": float(length[i]),
             "expected_delta_chi2": float(score[i]),
             "rivals": leading,
             "by_pair": {label: float(values[i]) for label, values in by_pair.items()},
             "p_3d": {n: float(ndtr(z[n][i])) for n in names}}
            for i in order]


def format_suggestions(diagnosis) -> list[str]:
    """Lines of the diagnosis's ``format()`` for its suggested readings
    (:meth:`~physval_data.diagnosis.result.Diagnosis.suggestion_lines`)."""
    return diagnosis.suggestion_lines(
        lambda row: f"L = {row['length'] * 100:.1f} cm (P(3D) "
        + ", ".join(f"{p:.2f}" for p in row["p_3d"].values()) + ")")
