"""Open-world cantilever diagnosis: adequacy, combinations, ``unexplained``, pluggable effects,
suggested measurements — on data made by the independent ``solve_bvp`` generator
(:mod:`physval_data.protocols.cantilever.bvp_generator`), not by the elastica the diagnosis fits."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from physval_data.cli import main
from physval_data.diagnosis import catalogue as effect_catalogue
from physval_data.diagnosis.selection import (
    DETECTION_THRESHOLD,
    OUTSIDE_CATALOGUE,
    UNEXPLAINED,
    Adequacy,
)
from physval_data.errors import PhysvalError
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.cantilever.blinded import (
    DesignSample,
    campaign_files,
    design_data,
    draw_design,
    strip_mechanics,
)
from physval_data.protocols.cantilever.bvp_generator import (
    Physics,
    SampleMechanics,
    generate_readings,
)
from physval_data.protocols.cantilever.combinations import fit_combinations, predicted_pair_chi2
from physval_data.protocols.cantilever.consistency import nuisance_pulls, sample_consistency
from physval_data.protocols.cantilever.diagnose import (
    RIVAL_MARGIN,
    _fit_singles,
    adequate_rivals,
    diagnose_data,
)
from physval_data.protocols.cantilever.effects import (
    CANTILEVER_EFFECTS,
    CantileverData,
    data_from_measured,
    observe,
)
from physval_data.protocols.cantilever.fit import fit_candidate, predict, whitener
from physval_data.protocols.cantilever.open_world import draw_open_world_case, separation
from physval_data.protocols.cantilever.suggest import suggest_measurements
from physval_data.protocols.cantilever.synth import CANTILEVER_SAMPLES
from physval_data.reference.elastica import solve_cantilever

PLUGINS = Path(__file__).parent / "plugins"

MECH = SampleMechanics(bending=1.0e-4, linear_density=0.01, width=0.03, thickness=2.5e-4,
                       poisson_ratio=0.4)


@pytest.mark.parametrize("physics, kwargs", [
    (Physics(), {}),
    (Physics(natural_curvature=2.0), {"rest_curvature": 2.0}),
    (Physics(clamp_angle=0.05), {"clamp_angle": 0.05}),
    (Physics(length_offset=0.003), {"length_offset": 0.003}),
    (Physics(clamp_stiffness_per_width=0.5), {"compliance": 1e-4 / 0.03 / 0.5}),
    (Physics(rigidity_scale=1.3), {"rigidity_scale": 1.3}),
    (Physics(tip_mass=1e-3), {"tip_load": 1e-3 / 0.01}),
])
def test_independent_generator_agrees_with_the_reference(physics, kwargs):
    # Two codes (scipy solve_bvp on the moment form; Chebyshev collocation on θ) agree.
    L = np.array([0.05, 0.15, 0.3, 0.45])
    gamma = MECH.linear_density * 9.80665 * L**3 / MECH.bending
    args = {"gamma": gamma / kwargs.pop("rigidity_scale", 1.0)}
    for key, value in kwargs.items():
        args[key] = {"rest_curvature": value * L, "length_offset": value / L,
                     "compliance": value / L, "tip_load": value / L}.get(key, value)
    H, W = generate_readings(physics, MECH, L)
    ref = solve_cantilever(**args)
    assert np.max(np.abs(H / L - ref.H_over_L)) < 1e-7
    assert np.max(np.abs(W / L - ref.W_over_L)) < 1e-7


def test_independent_generator_agrees_with_every_effect_at_once():
    physics = Physics(natural_curvature=1.2, clamp_angle=0.03, clamp_stiffness_per_width=0.8,
                      rigidity_scale=0.9, length_offset=0.002, tip_mass=5e-4,
                      frame_tilt=0.02, height_offset=0.001)
    L = np.array([0.06, 0.2, 0.4])
    gamma = MECH.linear_density * 9.80665 * L**3 / (MECH.bending * 0.9)
    H, W = generate_readings(physics, MECH, L)
    ref = solve_cantilever(gamma, rest_curvature=1.2 * L, clamp_angle=0.03,
                           compliance=MECH.bending * 0.9 / (0.8 * MECH.width * L),
                           length_offset=0.002 / L, tip_load=5e-4 / (MECH.linear_density * L))
    seen = observe(ref.H_over_L, ref.W_over_L, np.full(3, 0.02), 0.001 / L)
    assert np.max(np.abs(H / L - seen[:, 0])) < 1e-8
    assert np.max(np.abs(W / L - seen[:, 1])) < 1e-8


@pytest.mark.slow
def test_effect_free_campaigns_are_adequate_about_99_percent_of_the_time(tmp_path):
    # The pipeline's adequacy test (χ² with the residual scan, after the nuisance fit) on
    # effect-free campaigns made by the independent generator (true materials and lengths
    # drawn within their stated sds, reading noise): calibrated, not too strict.
    flagged = 0
    campaigns = 40
    for seed in range(100, 100 + campaigns):
        diagnosis = diagnose_data(_data(_write_campaign(tmp_path / str(seed), Physics(), WIDE,
                                                        seed=seed)))
        flagged += diagnosis.effect != "none" or not diagnosis.adequacy_before.adequate
    assert flagged <= 3  # at the 1 % level 0.4 are expected of 40; P(≥ 4) < 0.1 %


def test_tip_load_small_gamma_closed_form():
    # Linear theory: self-weight gives Γ/8, a tip weight m (over the strip's) gives m Γ/3.
    gamma, m = 1e-4, np.array([0.0, 0.5, 2.0])
    solution = solve_cantilever(gamma, tip_load=m)
    assert np.allclose(solution.H_over_L / gamma, 1 / 8 + m / 3, rtol=1e-4)


def test_observation_effects_are_a_rotation_and_a_shift():
    ref = solve_cantilever(np.array([1.0, 10.0, 100.0]))
    phi, offset = 0.03, 0.004
    seen = observe(ref.H_over_L, ref.W_over_L, np.full(3, phi), np.full(3, offset))
    c, s = np.cos(phi), np.sin(phi)
    assert np.allclose(seen[:, 0], c * ref.H_over_L + s * ref.W_over_L + offset)
    assert np.allclose(seen[:, 1], c * ref.W_over_L - s * ref.H_over_L)
    # rotation preserves the distance of the free end from the clamp
    assert np.allclose(np.hypot(seen[:, 0] - offset, seen[:, 1]),
                       np.hypot(ref.H_over_L, ref.W_over_L))


def _write_campaign(tmp_path: Path, physics: Physics, lengths: dict[str, np.ndarray],
                    seed: int = 5, reading_sd: float = 1e-3, length_sd: float = 5e-4) -> Path:
    """A campaign whose true readings come from the independent generator."""
    strips = {s.sample_id: s for s in CANTILEVER_SAMPLES}
    samples = [DesignSample(strips[name], np.asarray(ls)) for name, ls in lengths.items()]

    def respond(strip, size, density, modulus, nu, true_length):
        bending, weight, _ = strip_mechanics(strip, size, density, modulus, nu)
        mech = (SampleMechanics(bending, weight, float(size[0])) if strip.cross_section
                == "circle" else SampleMechanics(bending, weight, float(size[1]),
                                                 float(size[0]), float(nu)))
        return generate_readings(physics, mech, true_length)

    files = campaign_files(samples, reading_sd, length_sd, respond, seed,
                           np.random.default_rng(seed), "tests: independent solve_bvp", "test")
    tmp_path.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return tmp_path


def _data(folder: Path) -> CantileverData:
    return data_from_measured(reduce_campaign(read_campaign(folder)))


WIDE = {"PET-250": np.round(np.geomspace(0.05, 0.30, 9), 3),
        "ACE-200": np.round(np.geomspace(0.05, 0.30, 9), 3),
        "PET-100": np.round(np.geomspace(0.04, 0.20, 9), 3)}


@pytest.fixture(scope="module")
def curl_and_tilt(tmp_path_factory) -> CantileverData:
    """A downward curl beside a clamp tilt (κ₀ = -2 1/m, 0.05 rad) on the wide design: made and
    read once for the two-effect diagnosis and the pair screen."""
    physics = Physics(natural_curvature=-2.0, clamp_angle=0.05)
    return _data(_write_campaign(tmp_path_factory.mktemp("curl-tilt"), physics, WIDE))


def test_two_effects_at_once_are_named_together(curl_and_tilt):
    # (a tilt down beside an upward curl: with the curl and tilt of opposite signs the curl
    # alone can absorb the pair on this design — an identifiability limit, not a test case)
    diagnosis = diagnose_data(curl_and_tilt)
    assert diagnosis.effect == "natural_curvature+clamp_angle"
    assert diagnosis.mismatch and diagnosis.adequacy_after.adequate
    assert not diagnosis.adequacy_before.adequate
    # the best single alone is not adequate; each member's parameter is reported
    best_single = max((c for c in diagnosis.candidates if "+" not in c[0] and c[0] != "none"),
                      key=lambda c: c[1])[0]
    assert not diagnosis.candidate_adequacy[best_single].adequate
    curvature = diagnosis.parameters["natural_curvature"]
    angle = diagnosis.parameters["clamp_angle"]
    assert abs(curvature["value"] + 2.0) < 3 * curvature["sd"]
    assert abs(angle["value"] - 0.05) < 3 * angle["sd"]
    out = json.loads(diagnosis.to_json())
    assert out["effect"] == "natural_curvature+clamp_angle"
    assert set(out["parameters"]) == {"natural_curvature", "clamp_angle"}


def test_physics_outside_the_catalogue_is_unexplained(tmp_path):
    # A 2 g clip at mid-length is in no catalogue (a tip mass is; it explains part of it).
    physics = Physics(point_mass=0.002, point_position=0.5)
    diagnosis = diagnose_data(_data(_write_campaign(tmp_path, physics, WIDE)))
    assert diagnosis.effect == UNEXPLAINED and diagnosis.mismatch
    assert diagnosis.parameters == {}
    assert not diagnosis.adequacy_after.adequate and diagnosis.adequacy_after.p_value < 0.01
    assert diagnosis.located, "the residual of the best partial explanation is located"
    out = json.loads(diagnosis.to_json())
    assert out["effect"] == UNEXPLAINED and out["fit_after"]["adequate"] is False
    assert all(c["partial"] for c in out["candidates"])
    assert "unexplained" in diagnosis.format().lower()


def test_leaving_the_true_effect_out_gives_no_confident_wrong_name(tmp_path):
    # A compliant clamp, named with the full catalogue; without clamp_compliance in the
    # catalogue nothing else fits (some left-out effects are mimicked adequately by others,
    # e.g. a height datum offset by a clamp angle: see the README's benchmark numbers).
    folder = _write_campaign(tmp_path, Physics(clamp_stiffness_per_width=0.3), WIDE)
    full = diagnose_data(_data(folder))
    assert full.effect == "clamp_compliance"
    catalogue = {k: v for k, v in CANTILEVER_EFFECTS.items() if k != "clamp_compliance"}
    without = diagnose_data(_data(folder), catalogue=catalogue)
    assert without.effect == UNEXPLAINED and without.mismatch


def test_an_adequate_rival_within_strong_evidence_makes_the_answer_not_confident():
    # ΔBIC over none: a leads b by 4 (positive, not strong evidence), c by 9; b and c fit.
    delta = {"none": 0.0, "a": 30.0, "b": 26.0, "c": 21.0, "d": 28.5}
    fits = {name: Adequacy(0.5, True, "chi2") for name in delta}
    fits["d"] = Adequacy(0.001, False, "chi2")  # close but does not fit: no rival
    assert adequate_rivals(delta, fits, "a", [], list(delta)) == ["b"]
    assert adequate_rivals(delta, fits, "a", ["b"], list(delta)) == []
    assert adequate_rivals(delta, fits, "a", [], ["a", "c"]) == []  # only comparable ones
    assert RIVAL_MARGIN == DETECTION_THRESHOLD


def test_left_out_compliance_named_as_a_lip_is_not_confident(tmp_path):
    # Benchmark case 2008: a compliant clamp (k = 1.4 N m/rad/m, expected Δχ² 30), diagnosed
    # with a catalogue that lacks clamp_compliance. A clamp lip fits adequately, but so does a
    # clamp angle 3 behind it in ΔBIC: not a confident name (it was, before the rival rule).
    files, truth = draw_open_world_case(2008, "leave-one-out", "clamp_compliance")
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    catalogue = {k: v for k, v in CANTILEVER_EFFECTS.items() if k != "clamp_compliance"}
    diagnosis = diagnose_data(_data(tmp_path), catalogue=catalogue)
    assert truth["expected_delta_chi2"] >= 25
    assert diagnosis.effect == UNEXPLAINED or diagnosis.degenerate_with
    assert "clamp_compliance" not in diagnosis.fits  # left out means left out
    assert any("not confident" in note for note in diagnosis.notes)


@pytest.mark.slow
def test_separation_is_the_best_wrong_names_noise_free_misfit():
    # Benchmark case 4007: a 26-Δχ² clamp angle left out. On its noise-free readings the
    # full catalogue's clamp_angle leaves nothing (the solve_bvp generator and the fitted
    # elastica agree), and without it the best mimic, height_offset, leaves about 14: below
    # the 25 from which the targets count, so no test of the readings alone can refuse it.
    _, truth = draw_open_world_case(4007, "leave-one-out", "clamp_angle", CANTILEVER_EFFECTS)
    assert truth["expected_delta_chi2"] >= 25
    assert truth["mimic"] == "height_offset" and 10 < truth["separation"] < 20
    assert truth["separation"] < truth["expected_delta_chi2"]
    rng = np.random.default_rng(4007)  # the same design, drawn as the benchmark draws it
    samples = draw_design(rng)
    base = design_data(samples, float(f"{rng.uniform(0.5e-3, 2e-3):.2g}"),
                       float(f"{rng.uniform(0.2e-3, 1e-3):.2g}"), "none", None)
    physics = Physics(**{k: v for k, v in truth["physics"].items()})
    chi2, mimic = separation(samples, base, physics,
                             {"clamp_angle": CANTILEVER_EFFECTS["clamp_angle"]})
    assert mimic == "clamp_angle" and chi2 < 1e-3


def _drawn(folder: Path, seed: int, kind: str, which: str) -> CantileverData:
    """An open-world benchmark case (the independent solve_bvp generator), written and read."""
    files, _ = draw_open_world_case(seed, kind, which)
    for name, text in files.items():
        (folder / name).write_text(text)
    return _data(folder)


def test_a_lip_mimicked_by_a_compliant_clamp_fails_the_per_sample_check(tmp_path):
    # Benchmark case 2021: a 71-Δχ² clamp lip diagnosed without length_offset in the
    # catalogue. A compliant clamp fits the whole campaign adequately (it acts as a lip of
    # B/(k w) to first order), but that lip differs per sample: refitted with one stiffness per
    # sample the χ² drops beyond chance, so the answer is not confident.
    data = _drawn(tmp_path, 2021, "leave-one-out", "length_offset")
    catalogue = {k: v for k, v in CANTILEVER_EFFECTS.items() if k != "length_offset"}
    diagnosis = diagnose_data(data, catalogue=catalogue)
    assert diagnosis.effect == "clamp_compliance" and diagnosis.adequacy_after.adequate
    assert OUTSIDE_CATALOGUE in diagnosis.degenerate_with
    assert any("one shared value does not fit every sample" in n for n in diagnosis.notes)
    check = sample_consistency(data, whitener(data), CANTILEVER_EFFECTS["clamp_compliance"],
                               diagnosis.fits["clamp_compliance"])
    assert check.dof == len(data.samples) - 1 and check.p_value < 0.01
    stiffness = [1 / v for v in check.values]  # ψ = 1/k per sample: they disagree
    assert max(stiffness) > 3 * min(stiffness)


@pytest.mark.parametrize(("seed", "kind", "found", "flagged"), [
    (3021, "leave-one-out", "height_offset", True), (3017, "single", "length_offset", False)])
def test_an_answer_that_leans_on_every_samples_materials_is_not_confident(tmp_path, seed, kind,
                                                                          found, flagged):
    # Benchmark cases 3021 and 3017, made by the independent generator with a 52- and a
    # 65-Δχ² clamp lip (length_offset). Without length_offset in the catalogue (3021) a
    # height datum fits adequately (p 0.07) and passes the per-sample check, but only with
    # the three samples' Γ pulled by about -1.6 to -2.6 of their material sds at once: the
    # nuisance test rejects it, so the name is not confident. With it (3017) the lip is named
    # and its pulls are within their priors.
    data = _drawn(tmp_path, seed, kind, "length_offset")
    left_out = "length_offset" if kind == "leave-one-out" else ""
    catalogue = {k: v for k, v in CANTILEVER_EFFECTS.items() if k != left_out}
    diagnosis = diagnose_data(data, catalogue=catalogue)
    assert diagnosis.effect == found and diagnosis.adequacy_after.adequate
    pulls = nuisance_pulls(data, diagnosis.fits[found])
    stated = data.eta_sd > 0
    expected = diagnosis.fits[found].eta[stated] / data.eta_sd[stated]
    assert pulls.dof == stated.sum() and np.allclose(pulls.pulls, expected)
    assert np.isclose(pulls.statistic, np.sum(expected**2))
    noted = any("materials moved beyond their stated sds" in n for n in diagnosis.notes)
    assert (OUTSIDE_CATALOGUE in diagnosis.degenerate_with) is flagged and noted is flagged
    if flagged:
        assert pulls.p_value < 0.01 and np.all(np.sign(expected) == np.sign(expected[0]))
    else:
        assert pulls.p_value > 0.05
    unstated = dataclasses.replace(data, eta_sd=np.zeros_like(data.eta_sd))
    assert nuisance_pulls(unstated, diagnosis.fits[found]) is None  # simulated data: no prior


def test_a_shared_effect_that_is_the_physics_passes_the_per_sample_check(tmp_path):
    data = _data(_write_campaign(tmp_path, Physics(clamp_stiffness_per_width=0.3), WIDE))
    white = whitener(data)
    none = fit_candidate(data, white, None)
    spec = CANTILEVER_EFFECTS["clamp_compliance"]
    shared = fit_candidate(data, white, spec, eta_start=none.eta)
    check = sample_consistency(data, white, spec, shared)
    assert check.consistent and check.p_value > 0.05  # (thin samples barely feel the clamp)


def test_a_per_sample_refit_that_fails_leaves_the_name_unconfirmed(tmp_path, monkeypatch):
    from physval_data.protocols.cantilever import consistency

    data = _data(_write_campaign(tmp_path, Physics(clamp_stiffness_per_width=0.3), WIDE))
    white = whitener(data)
    spec = CANTILEVER_EFFECTS["clamp_compliance"]
    shared = fit_candidate(data, white, spec, eta_start=fit_candidate(data, white, None).eta)
    monkeypatch.setattr(consistency, "safe_fit", lambda *args, **kwargs: None)
    check = sample_consistency(data, white, spec, shared)
    assert check is not None and np.isnan(check.p_value) and not check.consistent
    # Whatever else the diagnosis says, a declared adequate name is not a confident one.
    diagnosis = diagnose_data(data)
    assert diagnosis.mismatch and diagnosis.adequacy_after.adequate, diagnosis.format()
    assert OUTSIDE_CATALOGUE in diagnosis.degenerate_with, diagnosis.format()


def test_pair_screen_keeps_the_pairs_that_matter(curl_and_tilt):
    # One Gauss-Newton step from each member's single fit ranks the pairs; the screened search
    # fits every pair that the full search (all 28) finds within the rival margin of its best.
    data = curl_and_tilt
    white = whitener(data)
    none = fit_candidate(data, white, None)
    singles, specs = _fit_singles(data, white, none, CANTILEVER_EFFECTS,
                                  list(CANTILEVER_EFFECTS), [])
    predicted = predicted_pair_chi2(data, white, specs, singles, none, list(singles))
    full = fit_combinations(data, white, specs, singles, none, screen=False)
    screened = fit_combinations(data, white, specs, singles, none)
    assert len(full.fits) == len(predicted) == 28 and len(screened.fits) < 28
    best = min(fit.chi2 for fit in full.fits.values())
    close = {key for key, fit in full.fits.items() if fit.chi2 <= best + RIVAL_MARGIN}
    assert "natural_curvature+clamp_angle" in close
    assert close <= set(screened.fits)
    for key in screened.fits:  # the same fits, whichever search made them
        assert screened.fits[key].chi2 == pytest.approx(full.fits[key].chi2, abs=1e-6)


def test_effect_free_campaign_stays_none_and_adequate(tmp_path):
    diagnosis = diagnose_data(_data(_write_campaign(tmp_path, Physics(), WIDE, seed=8)))
    assert diagnosis.effect == "none" and not diagnosis.mismatch
    assert diagnosis.adequacy_before.adequate and diagnosis.adequacy_after.adequate


def test_too_few_points_for_a_combination_is_a_note(tmp_path):
    # 3 samples × 2 lengths: 12 readings, too few for two effects and three nuisances
    lengths = {"PET-250": np.array([0.10, 0.25]), "ACE-200": np.array([0.10, 0.25]),
               "PET-100": np.array([0.06, 0.15])}
    diagnosis = diagnose_data(_data(_write_campaign(
        tmp_path, Physics(point_mass=0.003, point_position=0.5), lengths, reading_sd=5e-4)))
    assert not diagnosis.candidate_adequacy[diagnosis.candidates[0][0]].adequate
    assert any("too few" in note for note in diagnosis.notes)
    assert not any("+" in name for name in diagnosis.fits)


def test_suggested_readings_resolve_a_degeneracy(tmp_path):
    # One stiff sample over a narrow range of short lengths: a tilted clamp, a tilted camera
    # and a height datum offset all shift H/L alike and cannot be told apart. Each round takes
    # the two best suggested lengths, read from the truth (a clamp tilt, made by the
    # independent generator), until the answer is clear.
    lengths = np.array([0.08, 0.085, 0.09, 0.095, 0.10])
    physics = Physics(clamp_angle=0.04)
    first = diagnose_data(_data(_write_campaign(tmp_path / "r0", physics,
                                                {"PET-250": lengths})))
    assert first.mismatch and first.degenerate_with
    assert "clamp_angle" in {first.effect, *first.degenerate_with}
    diagnosis = first
    for round_ in range(1, 4):
        suggested = suggest_measurements(diagnosis)
        if not suggested:
            break
        ranked = [row["expected_delta_chi2"] for row in suggested]
        assert ranked == sorted(ranked, reverse=True) and ranked[0] > 9
        assert all(row["length"] > lengths.max() for row in suggested[:2])
        lengths = np.array(sorted({*lengths, *(round(r["length"], 3) for r in suggested[:2])}))
        diagnosis = diagnose_data(_data(_write_campaign(tmp_path / f"r{round_}", physics,
                                                        {"PET-250": lengths})))
    assert diagnosis.effect == "clamp_angle" and not diagnosis.degenerate_with
    assert suggest_measurements(diagnosis) == []


def test_suggest_on_a_clear_answer_says_none_needed(tmp_path, capsys):
    folder = _write_campaign(tmp_path / "c", Physics(), WIDE, seed=8)
    assert main(["--store", str(tmp_path / "s"), "diagnose", str(folder), "--suggest"]) == 0
    assert "none needed" in capsys.readouterr().out
    assert main(["--store", str(tmp_path / "s"), "diagnose", str(folder), "--suggest",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["suggested_measurements"] == []


@pytest.fixture()
def plugged(tmp_path, monkeypatch):
    """Install the test effects as an outside distribution (a .dist-info on sys.path)."""
    dist = tmp_path / "site" / "physval_test_effects-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: physval-test-effects\n"
                                   "Version: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[physval.effects]\n"
        "drop_bias = physval_test_effects:DROP_BIAS\n"
        "broken = physval_test_effects:BROKEN\n"
        "not_finite = physval_test_effects:NOT_FINITE\n"
        "missing = physval_test_effects_missing:NOTHING\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.syspath_prepend(str(PLUGINS))
    effect_catalogue.reload()
    yield effect_catalogue.catalogue()
    sys.modules.pop("physval_test_effects", None)
    monkeypatch.undo()
    effect_catalogue.reload()


def test_an_effect_from_another_package_takes_part(plugged, tmp_path):
    cantilever = plugged.for_protocol("cantilever")
    assert {"drop_bias", "broken_effect", "nan_effect"} <= set(cantilever)
    assert set(CANTILEVER_EFFECTS) <= set(cantilever)
    assert "missing" in plugged.errors and "ModuleNotFoundError" in plugged.errors["missing"]
    # data with the plugged-in effect (its own apply), diagnosed with the whole catalogue
    folder = _write_campaign(tmp_path, Physics(), WIDE, seed=8)
    data = _data(folder)
    drop_bias = cantilever["drop_bias"]
    shifted = predict(data, np.zeros(len(data.samples)), drop_bias, 0.02)
    noisy = data.y + (shifted - predict(data, np.zeros(len(data.samples)), None, 0.0))
    from dataclasses import replace

    diagnosis = diagnose_data(replace(data, y=noisy))
    assert diagnosis.effect == "drop_bias" or "drop_bias" in diagnosis.degenerate_with
    broken = [n for n in diagnosis.notes if n.startswith("broken_effect left out")]
    assert len(broken) == 1 and "\n" not in broken[0] and "RuntimeError" in broken[0]
    assert any(n.startswith("nan_effect left out") for n in diagnosis.notes)
    assert "broken_effect" not in diagnosis.fits and "nan_effect" not in diagnosis.fits


def test_two_effects_under_one_name_is_an_error(tmp_path, monkeypatch):
    dist = tmp_path / "site" / "dup-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: dup\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[physval.effects]\nmine = physval_data.protocols.cantilever.effects:CLAMP_ANGLE\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    with pytest.raises(PhysvalError, match="registered twice.*cantilever.clamp_angle.*mine"):
        effect_catalogue.EffectCatalogue.load()
