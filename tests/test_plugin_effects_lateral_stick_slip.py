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


def _tilt_scaled_campaign(tmp_path, seed: int, factor: float, misalignment_deg: float = 0.0,
                          truth_of=fake_truth):
    """The campaign of ``truth_of`` (default the stand-in) with the clamp truly at ``factor``
    times every stated tilt (and misaligned by ``misalignment_deg``)."""
    def truth(**values):
        return truth_of(**{**values, "tilts": np.asarray(values["tilts"]) * factor})

    folder = tmp_path / f"lateral{seed}"
    folder.mkdir()
    for file, text in lateral_buckling_campaign(seed, truth,
                                                misalignment_deg=misalignment_deg).items():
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


def _pairs_left_out(notes: list[str], name: str) -> list[str]:
    return [n for n in notes if " left out" in n and name in n.split(" left out")[0]
            and "+" in n.split(" left out")[0]]


def test_a_plugged_in_lateral_effect_enters_the_pairs(plugged, tmp_path):
    """Plumbing, not power (the stand-in makes the data and is the model): tilts 0.9 times
    the stated ones and a 1.5 deg misalignment at once. Every single is inadequate; the pair
    of the plug-in and the built-in is fitted with the other pairs, declared and named in
    full, each member's parameter reported; the broken plug-ins stay out of every pair."""
    from physval_data.protocols.lateral_buckling.effects import fit_pair

    result = diagnose_lateral(_tilt_scaled_campaign(tmp_path, 23, 0.9, 1.5),
                              solver=FakeSolver())
    assert {"imperfection+rigidity_scale", "imperfection+tilt_scale",
            "rigidity_scale+tilt_scale"} <= set(result.fits), result.format()
    assert not any("lateral_broken" in key or "lateral_nan" in key for key in result.fits)
    assert result.effect == "imperfection+tilt_scale", result.format()
    assert not result.candidate_adequacy["tilt_scale"].adequate
    assert result.adequacy_after.adequate
    p = result.parameters
    assert set(p) == {"imperfection", "tilt_scale"} and p["tilt_scale"]["units"] == "1"
    assert abs(p["imperfection"]["value"] - 1.5) < 3 * p["imperfection"]["sd"], p
    assert abs(p["tilt_scale"]["value"] - 0.9) < 3 * p["tilt_scale"]["sd"], p
    assert len(_left_out(result.notes, "lateral_broken")) == 1
    assert len(_left_out(result.notes, "lateral_nan")) == 1
    assert not _pairs_left_out(result.notes, "lateral_"), result.notes
    # a pair with a broken plug-in fitted directly raises (the diagnosis leaves it out)
    with pytest.raises(RuntimeError, match="broken on purpose"):
        fit_pair(result.model, result.noise,
                 {**result.fits, "lateral_broken": result.fits["tilt_scale"]},
                 members=("imperfection", "lateral_broken"))


@pytest.mark.slow
def test_a_plugged_in_lateral_pair_is_found_in_the_strip_reference(plugged, tmp_path):
    """Not the diagnosis model: the readings come from the strip reference's own tilted-clamp
    continuation (:func:`~physval_data.protocols.lateral_buckling.strip_reference.
    lateral_truth`, 60 elements, each tilt warm-started from the previous shape turned with
    the clamp) with the clamp truly at 1.15 times every stated tilt and misaligned by 1 deg;
    the diagnosis fits the 3D rod's sweeps at 30 elements with the plug-in's ``apply``."""
    from physval_data.protocols.lateral_buckling.strip_reference import lateral_truth

    def truth(**values):
        return lateral_truth(**values, n=60)

    result = diagnose_lateral(_tilt_scaled_campaign(tmp_path, 11, 1.15, 1.0, truth))
    assert result.effect == "imperfection+tilt_scale", result.format()
    p = result.parameters
    assert abs(p["imperfection"]["value"] - 1.0) < 3 * p["imperfection"]["sd"], p
    assert abs(p["tilt_scale"]["value"] - 1.15) < 3 * p["tilt_scale"]["sd"], p
    assert not any("lateral_broken" in key or "lateral_nan" in key for key in result.fits)
    assert len(_left_out(result.notes, "lateral_broken")) == 1


# --- stick-slip ----------------------------------------------------------------------------------

@pytest.mark.slow  # a stick-slip diagnosis with plug-ins: ~25 s here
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


@pytest.mark.slow  # a stick-slip diagnosis with plug-ins: ~25 s here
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


@pytest.mark.slow
def test_a_plugged_in_stick_slip_pair_is_found_in_the_coulomb_rod(plugged, tmp_path):
    """No inverse crime: the Coulomb rod at 1.06 times the read clamp displacements and a
    clamp 0.3 deg further down than stated; the pair of the plug-in and the built-in clamp
    angle is named in full, the broken plug-ins left out of every pair."""
    result = diagnose_stick_slip(coulomb_campaign(tmp_path, 4, factor=1.06,
                                                  angle_offset_deg=0.3))
    assert "clamp_angle+displacement_scale" in result.fits, result.format()
    assert not any("broken" in key or "nan" in key for key in result.fits)
    assert result.effect == "clamp_angle+displacement_scale", result.format()
    p = result.parameters
    assert abs(p["clamp_angle"]["value"] - np.radians(0.3)) < 3 * p["clamp_angle"]["sd"], p
    assert abs(p["displacement_scale"]["value"] - 1.06) < 3 * p["displacement_scale"]["sd"], p
    assert p["displacement_scale"]["units"] == "1"
    assert len(_left_out(result.notes, "stick_slip_broken")) == 1
