"""Bend-twist ``length_offset`` (a common offset of the free-length readings).

Not an inverse crime on the effect: the offset is never produced by the fitted code. The
generator (:func:`physval_data.protocols.bend_twist.synth.bend_twist_campaign`) states lengths
read from the wrong zero, by moving the true transitions of the analytic stand-in of
``tests/test_diagnosis_bend_twist.py`` by the closed form ``L_c → L_c − δ`` (in stated lengths);
the diagnosis fits its probit of the solver's (here the stand-in's) transitions with the offset
added to the lengths. The model's response is also checked against the closed form
``P_δ(3D | L) = Φ((L + δ − L_c e^η)/s)`` and against a shifted campaign.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.special import ndtr
from test_diagnosis_bend_twist import MORE_RODS, FakeSolver, _campaign, fake_truth

from physval_data.diagnosis.selection import DETECTION_THRESHOLD
from physval_data.protocols.bend_twist.catalogue import BEND_TWIST_EFFECTS
from physval_data.protocols.bend_twist.diagnose import diagnose_bend_twist
from physval_data.protocols.bend_twist.effects import (
    LENGTH_OFFSET_LIMIT,
    _fit_at_offset,
    fit_length_offset,
)
from physval_data.protocols.bend_twist.readings import bend_twist_data
from physval_data.protocols.bend_twist.tables import build_tables


def _stated_short(delta: float, **values) -> float:
    """Transition in lengths read δ short of the true ones: the true L_c minus δ. [m]"""
    return fake_truth(**values, use_torsion=False) - delta


def _offset_campaign(tmp_path, seed, delta, name="c"):
    return _campaign(tmp_path, seed, 0.0, model=functools.partial(_stated_short, delta),
                     name=name, rods=MORE_RODS, lengths_per_rod=12)


def test_catalogue_entry():
    effect = BEND_TWIST_EFFECTS["length_offset"]
    assert effect.units == "m" and effect.null == 0.0 and effect.order == 3
    assert effect.prior == (-LENGTH_OFFSET_LIMIT, LENGTH_OFFSET_LIMIT)


def test_model_is_the_reference_probit_at_the_true_lengths(tmp_path):
    """Closed form: at fixed η the probabilities at offset δ are Φ((L + δ − L_c e^η)/s)."""
    data = bend_twist_data(_offset_campaign(tmp_path, 1, 0.0))
    tables = build_tables(data, FakeSolver())
    lc = tables.reference[0]
    for delta in (-0.012, 0.008):
        fit, transitions = _fit_at_offset(data, tables, delta)
        true_lc = lc * np.exp(fit.eta)
        expected = ndtr((data.length + delta - true_lc[data.sample_index]) / data.spread)
        assert np.allclose(fit.model, expected, atol=1e-12)
        assert np.allclose(transitions, true_lc - delta)


@pytest.mark.parametrize(("seed", "truth"), [(11, 0.012), (12, -0.015)])
def test_hidden_offset_recovered_on_the_stand_in(tmp_path, seed, truth):
    result = diagnose_bend_twist(_offset_campaign(tmp_path, seed, truth), solver=FakeSolver())
    assert result.mismatch, result.format()
    named = [result.effect, *result.degenerate_with]
    assert "length_offset" in named, result.format()
    fit = result.fits["length_offset"]
    assert abs(fit.value - truth) < max(2 * fit.sd, 0.003), (fit.value, fit.sd)
    assert dict(result.candidates)["length_offset"] > DETECTION_THRESHOLD


def test_null_campaigns_do_not_name_the_offset(tmp_path):
    alarms = 0
    for seed in range(20, 26):
        data = bend_twist_data(_offset_campaign(tmp_path, seed, 0.0, name=f"n{seed}"))
        tables = build_tables(data, FakeSolver())
        fit, *_ = fit_length_offset(data, tables)
        none_chi2 = _fit_at_offset(data, tables, 0.0)[0].chi2
        alarms += none_chi2 - fit.chi2 - np.log(data.n_points) > DETECTION_THRESHOLD
        assert abs(fit.value) < 0.006, fit.value
    assert alarms <= 1


def _torsion_and_offset(delta, **values):
    """Stand-in transition with its natural torsion, in lengths read δ short. [m]"""
    return fake_truth(**values, use_torsion=True) - delta


def test_pair_with_torsion_recovers_both_members(tmp_path):
    """τ0 = 2.5 1/m and δ = 15 mm at once: the torsion alone absorbs the offset (4.3 1/m) and
    fits worse than the pair by Δχ² > ln n + DETECTION_THRESHOLD; the pair finds both."""
    from physval_data.protocols.bend_twist.combinations import fit_offset_pair
    from physval_data.protocols.bend_twist.fit import fit_effect

    measured = _campaign(tmp_path, 11, 2.5, model=functools.partial(_torsion_and_offset, 0.015),
                         rods=MORE_RODS, lengths_per_rod=12)
    data = bend_twist_data(measured)
    tables = build_tables(data, FakeSolver())
    pair, transitions, predicted = fit_offset_pair(data, tables, "intrinsic_torsion")
    single = fit_effect(data, tables, "intrinsic_torsion")[0]
    assert pair.effect == "intrinsic_torsion+length_offset" and pair.n_params == 2
    (tau, delta), (tau_sd, delta_sd) = pair.values, pair.sds
    assert abs(tau - 2.5) < 2 * tau_sd and abs(delta - 0.015) < 2 * delta_sd, pair.values
    assert abs(single.value - 2.5) > 4 * tau_sd  # the single is biased by the offset
    assert single.bic - pair.bic > DETECTION_THRESHOLD
    assert transitions.shape == predicted.shape == (len(data.samples),)
