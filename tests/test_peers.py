"""The outside-simulator adapters (PyElastica, MuJoCo) against the exact master curve.

Each adapter test skips, with the reason, when its optional package (``physval[peers]``) is
absent. One n = 20 case per adapter and clamp placement keeps the file fast; the cases are a
silicone-like round rod (d = 5 mm, E = 1 MPa, L/d ≈ 23 at Γ = 10), which explicit stepping can
relax in about a second (a thin PET strip would take millions of steps).
"""

from __future__ import annotations

import importlib

import numpy as np
import pandas as pd
import pytest

from physval_data.errors import ConvergenceError
from physval_data.reference.elastica import master_curve
from solvers.kirchhoff_rod import solve_planar_cantilever
from solvers.peers import EquilibriumMonitor, clamp_layout, section_of

MISSING = "{} not installed: the peer adapters are the optional extra physval[peers]"


def rod_cases(gammas, diameter=5e-3, young_modulus=1e6, density=1100.0, poisson_ratio=0.5,
              natural_curvature_L=0.0, gravity=9.80665) -> pd.DataFrame:
    """Cantilever cases of one round rod whose lengths give these Γ."""
    B = young_modulus * np.pi * diameter**4 / 64
    mu = density * np.pi * diameter**2 / 4
    L = (np.asarray(gammas, dtype=float) * B / (mu * gravity)) ** (1 / 3)
    return pd.DataFrame({
        "point": np.arange(len(L)), "sample_id": "rod", "cross_section": "circle",
        "length": L, "thickness": np.nan, "width": np.nan, "diameter": diameter,
        "density": density, "young_modulus": young_modulus, "poisson_ratio": poisson_ratio,
        "natural_curvature": natural_curvature_L / L, "gravity": gravity,
        "bending_rigidity": B, "mass_per_length": mu, "gamma": mu * gravity * L**3 / B,
    })


def _adapter(package: str, name: str):
    pytest.importorskip(package, reason=MISSING.format(name))
    try:
        return importlib.import_module(f"solvers.peers.{name}")
    except ImportError as exc:  # e.g. MuJoCo 3.x, which has no 1D flex rods
        pytest.skip(f"solvers.peers.{name} cannot be used here: {exc}")


@pytest.fixture(scope="module")
def pyelastica():
    return _adapter("elastica", "pyelastica")


@pytest.fixture(scope="module")
def mujoco():
    return _adapter("mujoco", "mujoco")


# --- shared pieces (no third-party package needed) ----------------------------------------------

def test_section_maps_the_row_exactly():
    circle = rod_cases([10.0]).iloc[0]
    s = section_of(circle)
    assert s.bending_rigidity == circle["bending_rigidity"]
    assert s.mass_per_length == pytest.approx(s.density * s.area, rel=1e-14)
    assert s.twisting_rigidity == pytest.approx(
        circle["young_modulus"] / 3 * np.pi * circle["diameter"] ** 4 / 32, rel=1e-14)
    strip = circle.copy()
    strip["cross_section"], strip["thickness"], strip["width"] = "rectangle", 1e-3, 2e-2
    strip["bending_rigidity"] = 1e6 * 1e-9 * 2e-2 / (12 * 0.75)
    strip["mass_per_length"] = 1100.0 * 2e-5
    s = section_of(strip)
    assert s.bending_rigidity == strip["bending_rigidity"]  # the plate factor is kept
    assert s.lateral_bending_rigidity == pytest.approx(1e6 * 1e-3 * 2e-2**3 / 12)
    assert s.axial_rigidity == pytest.approx(1e6 * 2e-5)


@pytest.mark.parametrize("clamp", ["inside", "centred"])
def test_clamp_layout_puts_the_free_end_at_L(clamp):
    delta, x0 = clamp_layout(0.3, 10, clamp)
    assert x0 + 10 * delta == pytest.approx(0.3)
    midpoint = x0 + delta / 2
    assert midpoint == pytest.approx(0.0 if clamp == "centred" else delta / 2)
    with pytest.raises(ValueError):
        clamp_layout(0.3, 10, "behind")


def test_monitor_does_not_stop_at_a_turning_point():
    # a lightly damped oscillation: at its turning points the velocity vanishes, the change
    # over a whole window does not
    monitor = EquilibriumMonitor(length=1.0, window=1.0, tol=1e-3)
    t = np.arange(0.0, 40.0, 0.01)
    x = np.cos(2 * np.pi * t) * np.exp(-0.01 * t)
    stops = [k for k in range(t.size) if monitor.add(t[k], np.array([x[k], 0.0, 0.0]))]
    assert not stops
    settled = EquilibriumMonitor(length=1.0, window=1.0, tol=1e-3)
    flags = [settled.add(tk, np.array([np.exp(-5 * tk), 0.0, 0.0])) for tk in t]
    first = flags.index(True)
    assert 2.3 <= t[first] < 2.5  # exp(-5 (t - 1)) < 1e-3 from t = 1 + ln(1000)/5 = 2.38
    with pytest.raises(ConvergenceError):
        settled.add(50.0, np.array([np.nan, 0.0, 0.0]))


# --- PyElastica ---------------------------------------------------------------------------------

@pytest.mark.slow  # PyElastica's explicit stepping: ~1.5 min here
def test_pyelastica_clamp_placement(pyelastica):
    solver = pyelastica.PyElasticaSolver()
    cases = rod_cases([10.0, 10.0])
    reference = master_curve([10.0])
    errors = {}
    for clamp in ("centred", "inside"):
        ds = solver.run("cantilever", cases.iloc[:1], n_elements=20, clamp=clamp)
        assert ds.attrs["all_converged"] == 1 and ds.attrs["solver"] == "pyelastica"
        errors[clamp] = float(ds["H_over_L"][0]) - float(reference.H_over_L[0])
    # centred: discretisation + the real stretch of a soft rod (strain ~ 6e-4); measured 3.6e-4
    assert abs(errors["centred"]) < 1.5e-3
    # inside: the clamp acts half an element into the free length, H/L ~ -0.7/n (measured)
    assert -1.0 / 20 < errors["inside"] < -0.5 / 20


@pytest.mark.slow  # the first PyElastica run compiles its numba kernels: ~40 s in a fresh venv
def test_pyelastica_natural_curvature_sign(pyelastica):
    case = rod_cases([1.0], natural_curvature_L=0.5).iloc[0]
    sol = pyelastica.simulate_cantilever(float(case["length"]), section_of(case), 20,
                                         natural_curvature=float(case["natural_curvature"]))
    exact = solve_planar_cantilever(case["length"], case["bending_rigidity"],
                                    case["mass_per_length"], 200,
                                    natural_curvature=case["natural_curvature"])
    assert sol.H < 0  # curls up, above the clamp
    assert sol.H / case["length"] == pytest.approx(exact.H / case["length"], abs=2e-3)


@pytest.mark.slow  # the first PyElastica run compiles its numba kernels: ~40 s in a fresh venv
def test_pyelastica_budget_exceeded_is_a_flagged_point(pyelastica):
    case = rod_cases([10.0]).iloc[0]
    with pytest.raises(ConvergenceError, match="no static equilibrium"):
        pyelastica.simulate_cantilever(float(case["length"]), section_of(case), 10,
                                       max_time=2.0)


# --- MuJoCo -------------------------------------------------------------------------------------

def test_mujoco_clamp_placement_and_dataset(mujoco):
    solver = mujoco.MujocoSolver()
    reference = master_curve([10.0, 100.0])
    errors = {}
    for clamp in ("centred", "inside"):
        ds = solver.run("cantilever", rod_cases([10.0, 100.0]), n_elements=20, clamp=clamp)
        assert ds.attrs["all_converged"] == 1 and ds.attrs["solver"] == "mujoco"
        assert "clamp=" + clamp in ds.attrs["variant"]
        errors[clamp] = ds["H_over_L"].to_numpy() - reference.H_over_L
    # centred: a Discrete Elastic Rod's O(1/n^2) error (measured -2.6e-3, -6.6e-3)
    assert np.all(np.abs(errors["centred"]) < 1e-2)
    # inside: O(1/n), several times larger (measured -3.9e-2, -2.9e-2)
    assert np.all(errors["inside"] < -0.4 / 20)
    assert np.all(np.abs(errors["inside"]) > 3 * np.abs(errors["centred"]))


def test_mujoco_lumped_masses_are_exact(mujoco):
    case = rod_cases([10.0]).iloc[0]
    section = section_of(case)
    model, delta = mujoco.build_model(float(case["length"]), section, 8, clamp="centred",
                                      time_step=1e-3, damping=1.0)
    free = model.body_mass[model.flex_vertbodyid[2:]]
    assert free[:-1] == pytest.approx(section.mass_per_length * delta, rel=1e-12)
    assert free[-1] == pytest.approx(section.mass_per_length * delta / 2, rel=1e-12)
    # the free points carry the weight of the free length less the clamped edge's share
    # (half of it and half of edge 1, which load the pinned vertex 1)
    assert free.sum() == pytest.approx(section.mass_per_length * (case["length"] - delta))


def test_mujoco_refuses_a_stretched_rod(mujoco):
    solver = mujoco.MujocoSolver()
    cases = rod_cases([10.0])
    ds = solver.run("cantilever", cases, n_elements=20, edge_timeconst=0.0)  # MuJoCo defaults
    assert ds.attrs["all_converged"] == 0
    assert int(ds["converged"][0]) == 0 and np.isnan(float(ds["H_over_L"][0]))
    assert "stretched" in ds.attrs["convergence_messages"]
    case = cases.iloc[0]
    with pytest.raises(ConvergenceError, match="stretched"):
        mujoco.simulate_cantilever(float(case["length"]), section_of(case), 20,
                                   edge_timeconst=0.0)


def test_mujoco_curved_rods_not_applicable(mujoco):
    cases = rod_cases([10.0, 10.0])
    cases.loc[1, "natural_curvature"] = 1.0
    ds = mujoco.MujocoSolver().run("cantilever", cases, n_elements=10)
    assert ds["applicable"].to_numpy().tolist() == [1, 0]
    assert ds.attrs["all_converged"] == 1


CAMPAIGN = "experiments/cantilever/synthetic-pet-acetate-vps"


@pytest.fixture(scope="module")
def bundled(tmp_path_factory):
    from physval_data.ingest import ingest_campaign
    from physval_data.protocols.cantilever import reduce as cantilever
    from physval_data.store import Store

    store = Store(tmp_path_factory.mktemp("store"))
    measured = store.get(ingest_campaign(CAMPAIGN, store).put.id)
    return measured, cantilever.sweep_inputs(measured)


@pytest.mark.slow
def test_mujoco_output_is_graded_like_the_built_ins(mujoco, bundled):
    from physval_data.scoring import grade

    measured, inputs = bundled
    solver = mujoco.MujocoSolver()
    grades = {clamp: grade(measured, solver.run("cantilever", inputs, n_elements=20,
                                                  clamp=clamp))
              for clamp in ("centred", "inside")}
    # a bare run has no Richardson u_num, so its grade is refine (u_num unknown); the chi2
    # test alone, at 20 elements without u_num, fails both (measured: chi2 313 centred, 1165
    # inside, 4q = 223; max |E|/u_val 7.6 and 12.7): the clamp inside the first element is
    # the worse by far
    assert grades["centred"].attrs["grade"] == "refine"
    assert grades["inside"].attrs["consistent_grade"] == "fail"
    assert grades["inside"].attrs["chi2"] > 3 * grades["centred"].attrs["chi2"]
    assert (grades["inside"].attrs["max_abs_E_over_uval"]
            > grades["centred"].attrs["max_abs_E_over_uval"])


@pytest.mark.slow
def test_mujoco_centred_passes_at_n50(mujoco, bundled):
    from physval_data.scoring import grade

    measured, inputs = bundled
    ds = mujoco.MujocoSolver().run("cantilever", inputs, n_elements=50)
    # binomial rule: pass (p 0.975); the chi2 rule puts the exact model itself at OK on this
    # campaign (a 4 % tail draw), so within its band the run is pass or OK
    assert grade(measured, ds).attrs["consistent_grade"] in ("pass", "OK")
