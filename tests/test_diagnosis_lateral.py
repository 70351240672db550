"""Lateral-buckling diagnosis (``imperfection``): fast checks on an analytic imperfect
pitchfork, and the seed's tilted-clamp campaign with the 3D rod solver (slow)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from physval_data.diagnosis import diagnose
from physval_data.diagnosis.scan import best_segment
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.lateral_buckling.catalogue import IMPERFECTION_BOUNDS, LATERAL_EFFECTS
from physval_data.protocols.lateral_buckling.diagnose import diagnose_lateral
from physval_data.protocols.lateral_buckling.locate import locate_lateral
from physval_data.protocols.lateral_buckling.model import lateral_data
from physval_data.protocols.lateral_buckling.synth import lateral_buckling_campaign

SEED_CAMPAIGN = "experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates"
CONTRACT = {"protocol", "mismatch", "effect", "parameters", "located", "fit_before",
            "fit_after", "candidates"}

# --- an analytic stand-in for the rod: imperfect pitchfork y^3 - mu y = c sin(phi) -------------

GAMMA_C = 22.0
"""Threshold Γ* of the stand-in (the seed plate's lies between 21 and 23 cm lengths)."""


def _pitchfork(gamma_star: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Largest real root of y³ − μ y − c sin φ (μ = Γ*/Γc − 1), times cos φ. [-]"""
    mu = np.asarray(gamma_star, float) / GAMMA_C - 1.0
    force = 0.3 * np.sin(np.asarray(phi, float))
    out = np.empty(np.broadcast(mu, force).shape)
    for i, (m, f) in enumerate(np.broadcast(mu, force)):
        roots = np.roots([1.0, 0.0, -m, -f])
        out.flat[i] = np.max(roots[np.abs(roots.imag) < 1e-9].real)
    return 0.8 * out * np.cos(phi)


def _gamma_star(length, thickness, density, young_modulus, poisson_ratio, gravity):
    plate = young_modulus * thickness**3 / (12 * (1 - poisson_ratio**2))
    return density * thickness * gravity * length**3 / plate


def fake_truth(*, length, tilts, thickness, width, density, young_modulus, poisson_ratio,
               misalignment, gravity):
    """Generator model (misalignment in rad), lateral displacement [m]."""
    gs = _gamma_star(length, thickness, density, young_modulus, poisson_ratio, gravity)
    return _pitchfork(gs, np.asarray(tilts) + misalignment) * length


class FakeSolver:
    """Registry-like ``run`` of the stand-in (misalignment in deg; |d| at tilt 0 when
    perfect, as the rod solver)."""

    def __init__(self):
        self.runs = 0

    def run(self, protocol, inputs, misalignment=0.0, **variant):
        assert protocol == "lateral_buckling"
        self.runs += 1
        tilt = inputs["tilt"].to_numpy(float)
        y = _pitchfork(inputs["gamma_star"].to_numpy(float), tilt + np.radians(misalignment))
        if misalignment == 0.0:
            y = np.where(tilt == 0.0, np.abs(y), y)
        return xr.Dataset({"lateral_displacement_over_L": ("point", y)})


def _campaign(tmp_path, seed, misalignment_deg, name="c"):
    folder = tmp_path / name
    folder.mkdir()
    for file, text in lateral_buckling_campaign(seed, fake_truth,
                                                misalignment_deg=misalignment_deg).items():
        (folder / file).write_text(text)
    return reduce_campaign(read_campaign(folder))


def test_catalogue_entry():
    effect = LATERAL_EFFECTS["imperfection"]
    assert effect.units == "deg" and effect.prior == IMPERFECTION_BOUNDS
    assert IMPERFECTION_BOUNDS[0] < 0 < IMPERFECTION_BOUNDS[1]


def test_data_model_reads_the_campaign(tmp_path):
    data = lateral_data(_campaign(tmp_path, 3, 1.0))
    assert data.n_points == 48 and data.samples == ("P1",)  # 3 sweeps of 15 tilts + 3
    assert np.isclose(np.degrees(data.tilt.max()), 90.0)
    # Γ* ∝ ρ (1 − ν²) / (E h²): the thickness (5 %) dominates the 11 % prior
    assert 0.10 < data.eta_sd[0] < 0.12
    assert np.all(data.tilt_sd > 0) and np.all(data.rel_length_sd > 0)


def test_wrong_protocol_is_refused(tmp_path):
    measured = _campaign(tmp_path, 3, 0.0)
    measured.attrs["protocol"] = "bend_twist"
    with pytest.raises(ValueError, match="lateral_buckling"):
        lateral_data(measured)


@pytest.fixture(scope="module")
def imperfect_diagnosis(tmp_path_factory):
    """``(seed, misalignment [deg]) → (stand-in, its diagnose_lateral result)`` on that seed's
    campaign, each diagnosed once per module ((5, 1.0) serves the recovery and the figure)."""
    diagnosed = {}

    def diagnosis(seed: int, truth: float):
        if (seed, truth) not in diagnosed:
            solver = FakeSolver()
            measured = _campaign(tmp_path_factory.mktemp(f"imperfect-{seed}"), seed, truth)
            diagnosed[seed, truth] = solver, diagnose_lateral(measured, solver=solver)
        return diagnosed[seed, truth]

    return diagnosis


@pytest.mark.parametrize(("seed", "truth"), [(5, 1.0), (6, -1.5)])
def test_imperfection_recovered_on_the_stand_in(imperfect_diagnosis, seed, truth):
    solver, result = imperfect_diagnosis(seed, truth)
    assert result.effect == "imperfection" and result.mismatch
    p = result.parameters["imperfection"]
    assert p["units"] == "deg"
    assert abs(p["value"] - truth) < 2.5 * p["sd"], p
    assert result.fit_after.chi2_per_dof < result.fit_before.chi2_per_dof
    assert result.candidates[0][0] == "imperfection" and result.candidates[0][1] > 6
    assert solver.runs < 80  # a 1-D profile, not a finite-difference Jacobian least squares
    out = json.loads(result.to_json())
    assert set(out) == CONTRACT and out["protocol"] == "lateral_buckling"


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_null_gives_none_on_the_stand_in(tmp_path, seed):
    result = diagnose_lateral(_campaign(tmp_path, seed, 0.0), solver=FakeSolver())
    assert result.effect == "none" and not result.mismatch
    assert result.parameters == {}
    assert result.fit_after is result.fit_before
    assert json.loads(result.to_json())["effect"] == "none"


def test_locate_flags_a_coherent_run_only(tmp_path):
    data = lateral_data(_campaign(tmp_path, 3, 0.0))
    rng = np.random.default_rng(0)
    z = rng.standard_normal(data.n_points) * 0.5
    assert locate_lateral(data, z) == []
    # a coherent +2.5 sd run at small tilts of the 23 cm sweep
    sweep = np.flatnonzero(np.isclose(data.length, 0.23) & (np.degrees(data.tilt) <= 10.5))
    z[sweep] = 2.5
    found = locate_lateral(data, z)
    assert found and found[0].variable == "tilt" and np.isclose(found[0].length, 0.23)
    assert found[0].start == 0.0 and found[0].stop <= 10.0
    assert found[0].to_dict()["units"] == "deg"
    # one large reading alone is not a systematic range
    z = rng.standard_normal(data.n_points) * 0.5
    z[3] = 4.0
    assert all(loc.points >= 3 for loc in locate_lateral(data, z))
    assert best_segment(np.array([0.0, 3.0, 3.0, 3.0, 0.0]), 3)[:2] == (1, 3)


def test_diagnose_dispatches_lateral_buckling(tmp_path, monkeypatch):
    import physval_data.protocols.lateral_buckling.diagnose as lateral

    calls = []
    monkeypatch.setattr(lateral, "diagnose_lateral", lambda measured: calls.append(measured))
    measured = _campaign(tmp_path, 3, 0.0)
    diagnose(measured)
    assert calls and calls[0] is measured


def test_figure(tmp_path, imperfect_diagnosis):
    _, result = imperfect_diagnosis(5, 1.0)
    path = result.plot(tmp_path / "lateral.png")
    assert path.stat().st_size > 10_000


# --- the seed's tilted-clamp campaign with the 3D rod (registry) --------------------------------


@pytest.mark.slow
def test_seed_tilted_clamp_campaign(tmp_path):
    measured = reduce_campaign(read_campaign(SEED_CAMPAIGN))
    result = diagnose(measured)
    assert result.protocol == "lateral_buckling"
    assert result.effect == "imperfection" and result.mismatch
    p = result.parameters["imperfection"]
    # generated with a 1 deg misalignment
    assert abs(p["value"] - 1.0) < 2 * p["sd"] and p["sd"] < 0.5, p
    assert result.candidates[0][0] == "imperfection" and result.candidates[0][1] > 20
    assert result.fit_before.chi2_per_dof > 1.5 and result.fit_after.chi2_per_dof < 1.2
    # the seed's finding: the mismatch sits at small tilt near the threshold (physval's model
    # puts the threshold of these plates at L ~ 21 cm: the tilt-0 readings at 17-21 cm and the
    # small-tilt end of the sweeps), where the imperfect pitchfork parts from the perfect one
    strongest = result.located[0]
    small_tilt = [loc for loc in result.located
                  if (loc.variable == "tilt" and loc.stop <= 10.0)
                  or (loc.variable == "length" and loc.start < 0.215)]
    assert small_tilt and strongest in small_tilt, [loc.to_dict() for loc in result.located]
    assert all(loc.mean_z > 0 for loc in small_tilt)  # the data deflect more than the model
    assert result.plot(tmp_path / "seed.png").stat().st_size > 10_000


@pytest.mark.slow
def test_seed_campaign_without_misalignment_gives_none(tmp_path):
    from physval_data.protocols.lateral_buckling.strip_reference import lateral_truth as truth

    folder = tmp_path / "null"
    folder.mkdir()
    for file, text in lateral_buckling_campaign(2021, truth, misalignment_deg=0.0).items():
        (folder / file).write_text(text)
    result = diagnose(reduce_campaign(read_campaign(folder)))
    assert result.effect == "none" and not result.mismatch, result.format()
