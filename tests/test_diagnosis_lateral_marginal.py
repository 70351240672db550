"""A lateral-buckling answer adequate at the 1 % level but not at 5 % is reported degenerate
with ``outside_catalogue``, as the cantilever's is (the marginal rule of
:func:`physval_data.diagnosis.selection.marginal_note`).

The stand-in pitchfork of ``test_diagnosis_lateral`` makes and fits the data (plumbing of the
verdict, not power); the reading sds are then stated smaller than the noise the data were made
with, by the factor that puts the declared fit's χ² at its 2.5 % quantile, so that the fit is
only marginally adequate.
"""

from __future__ import annotations

import numpy as np
from scipy import stats
from test_diagnosis_lateral import FakeSolver, _campaign

from physval_data.diagnosis.selection import (
    ADEQUACY_LEVEL,
    MARGINAL_LEVEL,
    OUTSIDE_CATALOGUE,
    chi2_adequacy,
    marginal_note,
)
from physval_data.protocols.lateral_buckling.diagnose import diagnose_lateral

SD = "lateral_displacement_over_L_sd"


def test_marginal_note_only_between_the_two_levels():
    fit = type("Fit", (), {"chi2": 0.0, "n_data": 11, "n_params": 1})()
    for p_value, flagged in ((0.2, False), (0.03, True), (0.005, False)):
        fit.chi2 = float(stats.chi2.isf(p_value, 10))
        note = marginal_note("x", True, chi2_adequacy(fit))
        assert (note is not None) == flagged, p_value
    assert marginal_note("x", False, chi2_adequacy(fit)) is None


def test_a_marginally_adequate_lateral_answer_is_flagged_outside_the_catalogue(tmp_path):
    measured = _campaign(tmp_path, 5, 1.0)
    first = diagnose_lateral(measured, solver=FakeSolver(), propagate_inputs=False)
    assert first.effect == "imperfection" and OUTSIDE_CATALOGUE not in first.degenerate_with
    fit = first.fits["imperfection"]
    target = stats.chi2.isf(0.025, fit.n_data - fit.n_params)
    squeezed = measured.copy()
    squeezed[SD] = squeezed[SD] * np.sqrt(fit.chi2_data / (target - (fit.chi2 - fit.chi2_data)))
    result = diagnose_lateral(squeezed, solver=FakeSolver(), propagate_inputs=False)
    assert result.effect == "imperfection", result.format()
    p_value = result.adequacy_after.p_value
    assert ADEQUACY_LEVEL <= p_value < MARGINAL_LEVEL, p_value
    assert OUTSIDE_CATALOGUE in result.degenerate_with, result.format()
    assert any(n.startswith("imperfection: adequate at the 0.01 level but not at 0.05")
               for n in result.notes)
    assert "degenerate with: outside_catalogue" in result.format()
