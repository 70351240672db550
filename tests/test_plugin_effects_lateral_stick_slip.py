"""Plugged-in effects for lateral buckling and stick-slip: fitted like the built-ins, and a
plug-in that raises or is not finite reported in one line and left out.

The effects come from the test package ``tests/plugins/physval_test_effects.py``, installed as
an outside distribution (a ``.dist-info`` with its ``physval.effects`` entry points on
``sys.path``), as ``tests/test_open_world.py`` installs the cantilever ones.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from test_diagnosis_lateral import FakeSolver, fake_truth
from test_diagnosis_stick_slip_effects import COARSE_STEP, coulomb_campaign

from physval_data.diagnosis import catalogue as effect_catalogue
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.lateral_buckling.diagnose import diagnose_lateral
from physval_data.protocols.lateral_buckling.synth import lateral_buckling_campaign
from physval_data.protocols.stick_slip.diagnose import diagnose_stick_slip

PLUGINS = Path(__file__).parent / "plugins"

ENTRY_POINTS = {
    "tilt_scale": "TILT_SCALE", "lateral_broken": "LATERAL_BROKEN",
    "lateral_nan": "LATERAL_NOT_FINITE", "displacement_scale": "DISPLACEMENT_SCALE",
    "stick_slip_broken": "STICK_SLIP_BROKEN", "stick_slip_nan": "STICK_SLIP_NOT_FINITE",
}


@pytest.fixture()
def plugged(tmp_path, monkeypatch):
    """The test package's lateral and stick-slip effects installed as an outside
    distribution."""
    dist = tmp_path / "site" / "physval_test_effects-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: physval-test-effects\n"
                                   "Version: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[physval.effects]\n" + "".join(f"{name} = physval_test_effects:{attr}\n"
                                        for name, attr in ENTRY_POINTS.items()))
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.syspath_prepend(str(PLUGINS))
    effect_catalogue.reload()
    yield effect_catalogue.catalogue()
    sys.modules.pop("physval_test_effects", None)
    monkeypatch.undo()
    effect_catalogue.reload()


def _left_out(notes: list[str], name: str) -> list[str]:
    return [n for n in notes if n.startswith(f"{name} left out")]


# --- lateral buckling ----------------------------------------------------------------------------


def _tilt_scaled_campaign(tmp_path, seed: int, factor: float):
    """The stand-in's campaign with the clamp truly at ``factor`` times every stated tilt."""
    def truth(**values):
        return fake_truth(**{**values, "tilts": np.asarray(values["tilts"]) * factor})

    folder = tmp_path / f"lateral{seed}"
    folder.mkdir()
    for file, text in lateral_buckling_campaign(seed, truth, misalignment_deg=0.0).items():
        (folder / file).write_text(text)
    return reduce_campaign(read_campaign(folder))


def test_a_plugged_in_lateral_effect_is_fitted_and_chosen(plugged, tmp_path):
    """Plumbing, not power: the analytic stand-in pitchfork of ``test_diagnosis_lateral``
    makes the data (at 1.15 times every stated tilt) and is the model fitted, so this shows
    that a plugged-in ``apply`` on the solver inputs is fitted, selected and reported like a
    built-in effect, not that the diagnosis would find it in an outside code's data."""
    lateral = plugged.for_protocol("lateral_buckling")
    assert {"imperfection", "rigidity_scale", "tilt_scale"} <= set(lateral)
    result = diagnose_lateral(_tilt_scaled_campaign(tmp_path, 5, 1.15), solver=FakeSolver())
    assert "tilt_scale" in result.fits, result.format()
    assert result.mismatch and (result.effect == "tilt_scale"
                                or "tilt_scale" in result.degenerate_with), result.format()
    p = result.parameters["tilt_scale"]
    assert p["units"] == "1" and abs(p["value"] - 1.15) < 3 * p["sd"], p
    assert result.fits["tilt_scale"].chi2 < result.fits["none"].chi2
    assert result.adequacy_after.adequate
    # the broken plug-ins: one line each, naming the effect, and not among the candidates
    broken = _left_out(result.notes, "lateral_broken")
    assert len(broken) == 1 and "\n" not in broken[0] and "RuntimeError" in broken[0]
    not_finite = _left_out(result.notes, "lateral_nan")
    assert len(not_finite) == 1 and "not finite" in not_finite[0], result.notes
    assert "lateral_broken" not in result.fits and "lateral_nan" not in result.fits
    assert {"imperfection", "rigidity_scale"} <= set(result.fits)


def test_a_plugged_in_lateral_effect_stays_out_of_an_effect_free_campaign(plugged, tmp_path):
    result = diagnose_lateral(_tilt_scaled_campaign(tmp_path, 7, 1.0), solver=FakeSolver())
    assert "tilt_scale" in result.fits
    assert result.effect == "none" and not result.mismatch, result.format()


# --- stick-slip ----------------------------------------------------------------------------------

def test_broken_stick_slip_plug_ins_are_left_out_and_the_others_still_run(plugged, tmp_path):
    from physval_data.protocols.stick_slip.synth import write_stick_slip_campaign

    assert {"displacement_scale", "stick_slip_broken", "stick_slip_nan"} <= set(
        plugged.for_protocol("stick_slip"))
    folder = write_stick_slip_campaign(tmp_path / "s", seed=0, step=COARSE_STEP)
    result = diagnose_stick_slip(reduce_campaign(read_campaign(folder)),
                                 effects=["friction_coefficient", "stick_slip_broken",
                                          "stick_slip_nan"])
    broken = _left_out(result.notes, "stick_slip_broken")
    assert len(broken) == 1 and "\n" not in broken[0] and "RuntimeError" in broken[0]
    not_finite = _left_out(result.notes, "stick_slip_nan")
    assert len(not_finite) == 1 and "not finite" in not_finite[0], result.notes
    assert set(result.fits) == {"none", "friction_coefficient"}
    assert result.effect == "none", result.format()


def test_a_plugged_in_stick_slip_effect_is_fitted_and_chosen(plugged, tmp_path):
    """Plumbing, not power: the synthetic campaign's readings come from the stuck elastica the
    diagnosis fits; its clamp displacements are then read as 1/1.05 of the true ones, so the
    data carry the plug-in's effect (the slow test below takes them from the Coulomb rod)."""
    from physval_data.protocols.stick_slip.synth import write_stick_slip_campaign

    folder = write_stick_slip_campaign(tmp_path / "s", seed=1, step=COARSE_STEP)
    measured = reduce_campaign(read_campaign(folder))
    measured["clamp_displacement_over_L"] = measured["clamp_displacement_over_L"] / 1.05
    result = diagnose_stick_slip(measured, effects=["displacement_offset",
                                                    "displacement_scale"])
    assert result.mismatch and (result.effect == "displacement_scale"
                                or "displacement_scale" in result.degenerate_with), \
        result.format()
    p = result.parameters["displacement_scale"]
    assert p["units"] == "1" and abs(p["value"] - 1.05) < 3 * p["sd"], p
    assert dict(result.candidates)["displacement_scale"] > dict(
        result.candidates)["displacement_offset"], result.format()


@pytest.mark.slow
def test_a_plugged_in_stick_slip_effect_is_found_in_the_coulomb_rod(plugged, tmp_path):
    """No inverse crime: the readings come from the dynamic Coulomb rod at 1.06 times the
    read clamp displacements, the diagnosis fits the stuck elastica with the plug-in's
    ``apply`` on its data; the whole registered catalogue competes."""
    result = diagnose_stick_slip(coulomb_campaign(tmp_path, 2, factor=1.06))
    assert "displacement_scale" in result.fits, result.format()
    assert result.mismatch and (result.effect == "displacement_scale"
                                or "displacement_scale" in result.degenerate_with), \
        result.format()
    p = result.parameters["displacement_scale"]
    assert abs(p["value"] - 1.06) < 3 * p["sd"], p
    assert len(_left_out(result.notes, "stick_slip_broken")) == 1
    assert len(_left_out(result.notes, "stick_slip_nan")) == 1
