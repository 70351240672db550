"""Bend-twist diagnosis (``intrinsic_torsion``): fast checks on an analytic stand-in for the
rod's transition, and the bundled campaigns and a hidden torsion with the 3D rod (slow)."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from physval_data.diagnosis.selection import DETECTION_THRESHOLD
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.bend_twist.catalogue import BEND_TWIST_EFFECTS, TORSION_BOUNDS
from physval_data.protocols.bend_twist.diagnose import diagnose_bend_twist
from physval_data.protocols.bend_twist.readings import bend_twist_data
from physval_data.protocols.bend_twist.synth import CURLY_RODS, CurlyRod, bend_twist_campaign
from physval_data.protocols.bend_twist.tables import build_tables

SYNTHETIC = "experiments/bend_twist/synthetic-curly-vps"
SEED = "experiments/bend_twist/seed-vps-curly-rod"
CONTRACT = {"protocol", "mismatch", "effect", "parameters", "located", "fit_before",
            "fit_after", "candidates"}

# --- an analytic stand-in: a window of 3D in κ ℓ_g, lowered exponentially by τ ℓ_g -------------


def _gamma_t(kappa_lg: float, tau_lg: float) -> float:
    """Stand-in transition Γ: minimum 12 at κ ℓ_g = 2.6, lowered by the torsion. [-]"""
    return (12.0 + 60.0 * (kappa_lg - 2.6) ** 2) * np.exp(-30.0 * abs(tau_lg) / kappa_lg**2)


def _ell(diameter, density, young_modulus, gravity=9.80665):
    bending = young_modulus * np.pi * diameter**4 / 64
    return (bending / (density * np.pi * diameter**2 / 4 * gravity)) ** (1 / 3)


def fake_truth(*, diameter, density, young_modulus, poisson_ratio, natural_curvature,
               natural_torsion, gravity, use_torsion=True):
    """Generator model of the stand-in: transition length (torsion ignored unless
    ``use_torsion``, as the rod's ``bend_twist_truth``). [m]"""
    ell = _ell(diameter, density, young_modulus, gravity)
    tau = natural_torsion if use_torsion else 0.0
    return ell * _gamma_t(natural_curvature * ell, tau * ell) ** (1 / 3)


class FakeSolver:
    """Registry-like ``run`` of the stand-in: transition length and its material band."""

    def __init__(self):
        self.rows = 0

    def run(self, protocol, inputs, natural_torsion="ignore", **variant):
        assert protocol == "bend_twist"
        self.rows += len(inputs)
        lc, sd = [], []
        for _, row in inputs.iterrows():
            values = {name: float(row[name]) for name in (
                "diameter", "density", "young_modulus", "poisson_ratio", "natural_curvature",
                "natural_torsion")}
            if natural_torsion == "ignore":
                values["natural_torsion"] = 0.0
            centre = fake_truth(gravity=9.80665, **values)
            var = 0.0
            for name, value in values.items():
                spread = float(row[name + "_sd"])
                if spread > 0 and value != 0:
                    moved = fake_truth(gravity=9.80665, **{**values, name: value + spread})
                    var += np.log(moved / centre) ** 2
            lc.append(centre)
            sd.append(centre * np.sqrt(var))
        return xr.Dataset({"transition_length": ("point", np.array(lc)),
                           "transition_length_sd": ("point", np.array(sd))})


MORE_RODS = CURLY_RODS + tuple(
    CurlyRod(f"VPS-{name}", d, 0.1e-3, 1170.0, 30.0, 1.3e6, 0.15e6, 0.49, 0.005, kappa, 1.0,
             0.0, 0.5)
    for name, d, kappa in (("D", 3.6e-3, 45.0), ("E", 3.3e-3, 50.0), ("F", 3.0e-3, 60.0)))
"""Six rods: the bundled three and three more across the 3D window."""


def _campaign(tmp_path, seed, torsion, model=None, name="c", **options):
    """A reduced synthetic campaign; torsion used by the stand-in only when hidden."""
    folder = tmp_path / name
    folder.mkdir()
    if model is None:
        model = functools.partial(fake_truth, use_torsion=torsion != 0.0)
    for file, text in bend_twist_campaign(seed, model, torsion_offset=torsion,
                                          **options).items():
        (folder / file).write_text(text)
    return reduce_campaign(read_campaign(folder))


def test_catalogue_entries():
    torsion = BEND_TWIST_EFFECTS["intrinsic_torsion"]
    assert torsion.units == "1/m" and torsion.prior == TORSION_BOUNDS and torsion.null == 0.0
    assert TORSION_BOUNDS[0] == 0.0 < TORSION_BOUNDS[1]  # |τ0| only (mirror symmetry)
    for name in ("natural_curvature_scale", "rigidity_scale"):
        lo, hi = BEND_TWIST_EFFECTS[name].prior
        assert lo < BEND_TWIST_EFFECTS[name].null == 1.0 < hi


def test_data_model_reads_the_bundled_campaign():
    data = bend_twist_data(reduce_campaign(read_campaign(SYNTHETIC)))
    assert data.n_points == 24 and data.samples == ("VPS-A", "VPS-B", "VPS-C")
    assert set(np.unique(data.is_3d)) == {0, 1}
    # probit width: 1 mm length sd and 1 % blur in quadrature
    expected = np.hypot(1e-3, 0.01 * data.length)
    assert np.allclose(data.spread, expected)
    measured = reduce_campaign(read_campaign(SYNTHETIC))
    measured.attrs["protocol"] = "cantilever"
    with pytest.raises(ValueError, match="bend_twist"):
        bend_twist_data(measured)


def test_interpolated_transitions_match_the_stand_in(tmp_path):
    data = bend_twist_data(_campaign(tmp_path, 1, 0.0))
    tables = build_tables(data, FakeSolver())
    ell = data.sample_rows["gravito_length"].to_numpy()
    kappa = data.sample_rows["natural_curvature"].to_numpy()

    def exact(factor: float, tau: float) -> np.ndarray:
        """Stand-in L_c with l_g and κ l_g scaled by ``factor``, natural torsion ``tau``."""
        return np.array([factor * e * _gamma_t(factor * k * e, tau * factor * e) ** (1 / 3)
                         for k, e in zip(kappa, ell, strict=True)])

    for tau in (0.25, 0.7, 1.5, 2.5, 5.0, 8.0):  # off the torsion grid
        assert np.allclose(tables.at("intrinsic_torsion", tau)[0], exact(1.0, tau),
                           rtol=0.01), tau
    for c in (0.875, 0.97, 1.03, 1.125):  # off the factor grid
        curvature = np.array(
            [e * _gamma_t(c * k * e, 0.0) ** (1 / 3) for k, e in zip(kappa, ell, strict=True)])
        assert np.allclose(tables.at("natural_curvature_scale", c)[0], curvature,
                           rtol=0.01), c
        # rigidity: l_g and κ l_g both scale as B^(1/3)
        assert np.allclose(tables.at("rigidity_scale", c**3)[0], exact(c, 0.0), rtol=0.01), c


@pytest.fixture(scope="module")
def torsion_diagnosis(tmp_path_factory):
    """``seed → diagnose_bend_twist`` on the stand-in's campaign of that seed with a hidden
    τ0 = 2.5 1/m (six rods, 12 lengths each), each seed diagnosed once per module (seed 11
    serves the recovery and the contract tests)."""
    diagnosed = {}

    def diagnosis(seed: int):
        if seed not in diagnosed:
            measured = _campaign(tmp_path_factory.mktemp(f"torsion-{seed}"), seed, 2.5,
                                 rods=MORE_RODS, lengths_per_rod=12)
            diagnosed[seed] = diagnose_bend_twist(measured, solver=FakeSolver())
        return diagnosed[seed]

    return diagnosis


@pytest.mark.parametrize("seed", [11, pytest.param(12, marks=pytest.mark.slow),
                                  pytest.param(13, marks=pytest.mark.slow)])  # ~12 s each
def test_hidden_torsion_recovered_on_the_stand_in(torsion_diagnosis, seed):
    truth = 2.5
    result = torsion_diagnosis(seed)
    assert result.mismatch and result.effect == "intrinsic_torsion", result.format()
    p = result.parameters["intrinsic_torsion"]
    assert abs(p["value"] - truth) < max(2 * p["sd"], 0.5), p
    assert result.candidates[0][1] > DETECTION_THRESHOLD
    assert result.fit_after.chi2 < result.fit_before.chi2 - DETECTION_THRESHOLD
    # the reference sees 3D below its transition somewhere
    assert any("3D below" in loc.kind for loc in result.located)
    for loc in result.located:
        assert loc.start <= loc.stop and loc.to_dict()["variable"] == "length"


@pytest.mark.slow  # a bend-twist diagnosis with its bootstrap (~25 s)
def test_a_marginally_adequate_answer_is_flagged_outside_the_catalogue(tmp_path, monkeypatch):
    """Plumbing of the marginal rule (as in the cantilever, lateral and stick-slip diagnoses):
    the stand-in makes and fits the data, and the bootstrap p of the declared fit is replaced
    by one between the two levels (a binary campaign with a given p is not made to order)."""
    from physval_data.diagnosis.selection import (
        MARGINAL_LEVEL,
        OUTSIDE_CATALOGUE,
        Adequacy,
    )
    from physval_data.protocols.bend_twist import diagnose as module

    measured = _campaign(tmp_path, 11, 2.5, rods=MORE_RODS, lengths_per_rod=12)
    clear = diagnose_bend_twist(measured, solver=FakeSolver())
    assert clear.effect == "intrinsic_torsion" and OUTSIDE_CATALOGUE not in clear.degenerate_with
    real = module.deviance_adequacy

    def marginal(data, fit, *args):
        found = real(data, fit, *args)
        if fit.n_params == 0:
            return found
        return Adequacy(p_value=0.5 * MARGINAL_LEVEL, adequate=True, method=found.method)

    monkeypatch.setattr(module, "deviance_adequacy", marginal)
    result = diagnose_bend_twist(measured, solver=FakeSolver())
    assert result.effect == "intrinsic_torsion", result.format()
    assert OUTSIDE_CATALOGUE in result.degenerate_with, result.format()
    assert any(n.startswith("intrinsic_torsion: adequate at the 0.01 level but not at 0.05")
               for n in result.notes)


@pytest.mark.slow  # three null diagnoses: ~1 min here
def test_null_campaigns_give_none_on_the_stand_in(tmp_path):
    alarms, located = 0, 0
    for seed in range(20, 30):
        result = diagnose_bend_twist(_campaign(tmp_path, seed, 0.0, name=f"n{seed}",
                                               rods=MORE_RODS, lengths_per_rod=12),
                                     solver=FakeSolver())
        alarms += result.mismatch
        located += bool(result.located)
        assert result.fits["intrinsic_torsion"].value < 1.5
    assert alarms <= 1 and located <= 2, (alarms, located)


def test_contract_format_and_figure(tmp_path, torsion_diagnosis):
    result = torsion_diagnosis(11)
    out = json.loads(result.to_json())
    assert set(out) == CONTRACT and out["protocol"] == "bend_twist"
    assert out["effect"] == result.effect and out["mismatch"] is True
    assert set(out["parameters"]) >= {"intrinsic_torsion"}
    assert all(set(p) == {"value", "sd", "units"} for p in out["parameters"].values())
    assert all({"sample", "variable", "from", "to"} <= set(loc) for loc in out["located"])
    assert out["candidates"][0]["effect"] == result.candidates[0][0]
    deltas = [c["delta_bic"] for c in out["candidates"]]
    assert deltas == sorted(deltas, reverse=True)
    assert out["fit_after"]["chi2_per_dof"] < out["fit_before"]["chi2_per_dof"]
    extras = json.loads(result.to_json(extras=True))
    assert "degenerate_with" in extras and extras["solver_rows"] > 0
    assert "intrinsic_torsion" in result.format()
    assert result.plot(tmp_path / "bt.png").stat().st_size > 10_000


def test_inconsistent_bracket_is_located(tmp_path):
    measured = _campaign(tmp_path, 3, 0.0)
    is_3d = measured["is_3d"].to_numpy().copy()
    first = np.flatnonzero(measured["sample_id"].to_numpy() == "VPS-B")
    is_3d[first[-1]] = 0  # the longest VPS-B observation seen planar
    measured["is_3d"] = ("point", is_3d)
    result = diagnose_bend_twist(measured, solver=FakeSolver())
    found = [loc for loc in result.located if loc.sample == "VPS-B"]
    assert found and "planar above" in found[0].kind
    assert np.isclose(found[0].stop, measured["length"].to_numpy()[first[-1]])


# --- the 3D rod through the registry (slow) ---------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("campaign", [SYNTHETIC, SEED])
def test_bundled_campaigns(tmp_path, campaign):
    result = diagnose_bend_twist(reduce_campaign(read_campaign(campaign)))
    out = json.loads(result.to_json())
    assert set(out) == CONTRACT
    # generated without torsion / a single 2D-3D pair: nothing to declare
    assert not result.mismatch and result.effect == "none", result.format()
    assert result.plot(tmp_path / "bt.png").stat().st_size > 10_000


@pytest.mark.slow
def test_tables_against_direct_solves():
    from physval_data.registry import registry

    solver = registry().get("kirchhoff-rod-3d")
    data = bend_twist_data(reduce_campaign(read_campaign(SYNTHETIC)))
    tables = build_tables(data, solver)
    rows = data.sample_rows.copy()
    for tau in (0.7, 2.5):
        direct = rows.assign(natural_torsion=tau)
        lc = solver.run("bend_twist", direct, natural_torsion="include")
        interp = tables.at("intrinsic_torsion", tau)[0]
        assert np.allclose(interp, lc["transition_length"].to_numpy(), rtol=0.02), tau
    curved = rows.assign(natural_curvature=rows["natural_curvature"] * 1.03)
    lc = solver.run("bend_twist", curved, natural_torsion="ignore")
    assert np.allclose(tables.at("natural_curvature_scale", 1.03)[0],
                       lc["transition_length"].to_numpy(), rtol=0.02)


@pytest.mark.slow
def test_hidden_torsion_with_the_rod(tmp_path):
    from physval_data.protocols.bend_twist.reference import bend_twist_truth as truth

    model = functools.partial(truth, use_torsion=True)
    result = diagnose_bend_twist(_campaign(tmp_path, 104, 2.65, model=model))
    assert result.mismatch, result.format()
    assert "intrinsic_torsion" in result.parameters, result.format()
    p = result.parameters["intrinsic_torsion"]
    assert abs(p["value"] - 2.65) < max(2 * p["sd"], 1.0), p


@pytest.fixture()
def bend_twist_plugins(tmp_path, monkeypatch):
    """The test package's bend-twist effects installed as an outside distribution."""
    from physval_data.diagnosis import catalogue

    dist = tmp_path / "site" / "physval_test_effects-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: physval-test-effects\n"
                                   "Version: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[physval.effects]\ngravity_scale = physval_test_effects:GRAVITY_SCALE\n"
        "bare = physval_test_effects:BARE_BEND_TWIST\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.syspath_prepend(str(Path(__file__).parent / "plugins"))
    catalogue.reload()
    yield
    monkeypatch.undo()
    catalogue.reload()


def test_a_plugged_in_bend_twist_effect_is_fitted_and_a_bare_one_left_out(bend_twist_plugins,
                                                                          tmp_path):
    """Plumbing, not power: the analytic stand-in makes the data and is the fitted model (the
    power of the bend-twist diagnosis is shown with the 3D rod in the slow tests)."""

    def heavy(**values):  # the rods weigh 1/0.7 of the stated: the same as B × 0.7
        return fake_truth(**{**values, "young_modulus": values["young_modulus"] * 0.7})

    result = diagnose_bend_twist(_campaign(tmp_path, 21, 0.0, model=heavy, rods=MORE_RODS),
                                 solver=FakeSolver())
    assert "gravity_scale" in result.fits and "bare_effect" not in result.fits
    assert any(n.startswith("bare_effect left out") for n in result.notes)
    assert result.mismatch
    named = {result.effect, *result.degenerate_with}
    assert {"gravity_scale", "rigidity_scale"} <= named, result.format()
    assert result.parameters["gravity_scale"]["value"] == pytest.approx(1 / 0.7, rel=0.08)
