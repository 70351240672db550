"""Stick-slip ``displacement_offset`` (a zero offset of the clamp displacement).

No inverse crime: the readings showing the effect come from the dynamic Coulomb rod of
``solvers/friction.py`` (``simulate_stick_slip``, law ``coulomb``, a reduced-coordinate rod
time-stepped by backward Euler with exact Signorini–Coulomb contact), run at the true clamp
displacements Δy + c, while the diagnosis fits the stuck-elastica collocation of
:mod:`physval_data.protocols.stick_slip.reference`. The campaign layout (samples, lengths, stated
materials, reading sds, the Δy readings) is a synthetic stick-slip campaign whose Q/P column is
replaced by the Coulomb rod's values plus Gaussian noise of the stated Q/P sd.
"""

from __future__ import annotations

import numpy as np
import pytest

from physval_data.diagnosis.selection import DEGENERACY_THRESHOLD, DETECTION_THRESHOLD
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.stick_slip import reduce as protocol
from physval_data.protocols.stick_slip.catalogue import STICK_SLIP_EFFECTS
from physval_data.protocols.stick_slip.diagnose import diagnose_stick_slip
from physval_data.protocols.stick_slip.effects import (
    DISPLACEMENT_OFFSET_BOUNDS,
    MIN_DISPLACEMENT,
    ShiftedModels,
)
from physval_data.protocols.stick_slip.model import StickSlipModel
from physval_data.protocols.stick_slip.readings import stick_slip_data
from physval_data.protocols.stick_slip.reference import stuck_curve
from physval_data.protocols.stick_slip.synth import write_stick_slip_campaign

COARSE_STEP = 3e-3
"""Clamp step of the test campaigns. [m]"""


def coulomb_campaign(tmp_path, seed: int, offset: float = 0.0, angle_offset_deg: float = 0.0,
                     factor: float = 1.0):
    """A never-sliding campaign (μ 0.45 stated and true) whose Q/P readings are the Coulomb
    rod's at ``factor`` Δy + ``offset`` [L] and the stated clamp angle plus
    ``angle_offset_deg`` (material at the stated values), plus the stated noise."""
    from solvers.friction import simulate_stick_slip

    folder = write_stick_slip_campaign(tmp_path / f"c{seed}", seed=seed, step=COARSE_STEP)
    measured = reduce_campaign(read_campaign(folder))
    inputs = protocol.sweep_inputs(measured).reset_index(drop=True)
    ids = inputs["sample_id"].to_numpy().astype(str)
    dy = measured["clamp_displacement_over_L"].to_numpy().astype(float)
    sd = measured["Q_over_P_sd"].to_numpy().astype(float)
    y = np.empty_like(dy)
    rng = np.random.default_rng(seed)
    for sample in dict.fromkeys(ids):
        rows = np.flatnonzero(ids == sample)
        run = simulate_stick_slip(float(inputs["gamma"].iloc[rows[0]]),
                                  float(measured.attrs["setting_clamp_angle"])
                                  + np.radians(angle_offset_deg), 5.0,
                                  np.maximum(factor * dy[rows] + offset, 0.0), law="coulomb",
                                  n_elements=20, step_time=3.0, dt=0.05)
        y[rows] = run.Q_over_P + sd[rows] * rng.standard_normal(rows.size)
    measured["Q_over_P"] = (measured["Q_over_P"].dims, y)
    return measured


def test_catalogue_entry():
    effect = STICK_SLIP_EFFECTS["displacement_offset"]
    assert effect.units == "1" and effect.prior == DISPLACEMENT_OFFSET_BOUNDS
    assert effect.protocols == ("stick_slip",) and effect.order == 2
    assert DISPLACEMENT_OFFSET_BOUNDS[0] < 0 < DISPLACEMENT_OFFSET_BOUNDS[1]


def test_shifted_model_is_the_stuck_curve_at_the_moved_displacements(tmp_path):
    """Closed form of how the effect enters: a never-sliding sample's model Q/P at offset c is
    the stuck elastica at Δy + c (clipped above first contact), solved here directly."""
    folder = write_stick_slip_campaign(tmp_path / "c", seed=0, step=COARSE_STEP)
    data = stick_slip_data(reduce_campaign(read_campaign(folder)))
    models = ShiftedModels(StickSlipModel(data))
    for c in (-0.004, 0.006):
        values, _ = models.at(c).sample(0, 0.0, 5.0, 0.0)
        moved = np.maximum(data.path_dy[0] + c, MIN_DISPLACEMENT)
        direct = stuck_curve(float(data.gamma[0]), data.clamp_angle, moved).Q_over_P
        assert np.allclose(values, direct, atol=1e-8), c
    assert models.at(0.0) is models.base and models.evaluations == 2


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "truth"), [(2, 0.002), (3, -0.0015)])
def test_offset_recovered_from_the_coulomb_rod(tmp_path, seed, truth):
    """A 0.3–0.4 mm first-contact error on the 20 cm strips (a tenth of a clamp step)."""
    result = diagnose_stick_slip(coulomb_campaign(tmp_path, seed, truth))
    assert result.mismatch and result.effect == "displacement_offset", result.format()
    p = result.parameters["displacement_offset"]
    assert abs(p["value"] - truth) < 3 * p["sd"], p
    delta = dict(result.candidates)
    assert delta["displacement_offset"] > DETECTION_THRESHOLD
    assert delta["displacement_offset"] - delta["clamp_angle"] > DEGENERACY_THRESHOLD
    assert result.adequacy_after.adequate


@pytest.mark.slow
def test_coulomb_rod_without_offset_gives_none(tmp_path):
    result = diagnose_stick_slip(coulomb_campaign(tmp_path, 1, 0.0))
    assert not result.mismatch and result.effect == "none", result.format()
    assert dict(result.candidates)["displacement_offset"] < DETECTION_THRESHOLD


@pytest.mark.slow
def test_pair_recovers_a_clamp_angle_and_a_displacement_offset(tmp_path):
    """+0.3 deg and 0.4 mm at once (Coulomb rod): each single absorbs part of the other and
    is biased; the pair recovers both and fits better than either by the criterion."""
    from physval_data.protocols.stick_slip.combinations import fit_pair
    from physval_data.protocols.stick_slip.effects import fit_displacement_offset
    from physval_data.protocols.stick_slip.fit import fit_stick_slip

    truth_angle, truth_offset = np.radians(0.3), 0.002
    measured = coulomb_campaign(tmp_path, 4, truth_offset, angle_offset_deg=0.3)
    model = StickSlipModel(stick_slip_data(measured))
    none = fit_stick_slip(model, "none")
    singles = {"clamp_angle": fit_stick_slip(model, "clamp_angle", start=none),
               "displacement_offset": fit_displacement_offset(model, none)}
    pair = fit_pair(model, ("clamp_angle", "displacement_offset"), singles, none)
    assert pair.effect == "clamp_angle+displacement_offset" and pair.n_params == 2
    (angle, offset), (angle_sd, offset_sd) = pair.values, pair.sds
    assert abs(angle - truth_angle) < 3 * angle_sd, (angle, angle_sd)
    assert abs(offset - truth_offset) < 3 * offset_sd, (offset, offset_sd)
    for single in singles.values():
        assert single.bic - pair.bic > DETECTION_THRESHOLD
