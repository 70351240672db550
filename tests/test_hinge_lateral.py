"""``discrete-shell`` on the Lateral Buckling protocol (the seed's Fig. 14 comparison): the hinge
threshold through the protocol route ``koiter-shell`` uses (solvers._plate_lateral), checked
against fe-plate (a different code: scikit-fem Morley elements)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from physval_data.ingest import ingest_campaign
from physval_data.protocols.lateral_buckling import reduce as lateral_buckling
from physval_data.protocols.lateral_buckling.fe_plate import gamma_star_c
from physval_data.registry import registry
from physval_data.store import Store
from solvers.discrete_shell.lateral import hinge_lateral_threshold
from solvers.discrete_shell.mesh import n_across

CAMPAIGN = (Path(__file__).resolve().parents[1] / "experiments" / "lateral_buckling"
            / "synthetic-tilted-clamp-seed-plates")


@pytest.fixture(scope="module")
def bundled(tmp_path_factory):
    store = Store(tmp_path_factory.mktemp("store"))
    measured = store.get(ingest_campaign(str(CAMPAIGN), store).put.id)
    return measured, lateral_buckling.sweep_inputs(measured)


def test_discrete_shell_offers_lateral_buckling():
    assert "lateral_buckling" in registry().get("discrete-shell").protocols


def test_a_fixed_topology_threshold_is_the_scaled_mesh():
    """``across`` equal to the points the width gives anyway changes nothing; another count
    is a different mesh of the same plate (a fixed-topology threshold for the fixed point)."""
    wl, mesh_x = 0.4, 10
    plain = hinge_lateral_threshold(wl, 0.35, mesh_x=mesh_x, guess=60.0)
    same = hinge_lateral_threshold(wl, 0.35, mesh_x=mesh_x, guess=60.0,
                                   across=n_across(mesh_x, 1.0, wl))
    assert same == pytest.approx(plain, rel=1e-9)
    other = hinge_lateral_threshold(wl, 0.35, mesh_x=mesh_x, guess=60.0, across=6)
    assert other != pytest.approx(plain, rel=1e-6)


@pytest.mark.slow  # hinge-shell transitions of the bundled campaign: ~30 s here
def test_hinge_transition_on_the_bundled_campaign_is_far_too_long(bundled):
    """Grinspun's k_B = D/2 at mesh_x 10: Γ*_c ≈ 4x fe-plate's, so the predicted transition
    length is about 4^(1/3) = 1.6x the plate's; Γ*(L_c) = Γ*_c(w/L_c) at the fixed point;
    without its u_num the threshold misses the bracket (at mesh_x 10 u_num, from mesh_x 5, is
    most of the band: refine). fe-plate's transition from the same fixed point on its
    Γ*_c(w/L). The campaign's tilt-0 readings only (the tilt path's cost stays out of the fast
    tier): no tilted reading, so no tilt grade; far below the hinge threshold every plate is
    planar (lateral displacement 0)."""
    from physval_data.scoring import grade

    measured, inputs = bundled
    flat = (inputs["tilt"] == 0.0).to_numpy()
    measured, inputs = measured.isel(point=np.flatnonzero(flat)), inputs[flat]
    ds = registry().get("discrete-shell").run("lateral_buckling", inputs, mesh_x=10,
                                              tilt_path="on")
    applicable = ds["applicable"].to_numpy().astype(bool)
    assert applicable.all() and ds["converged"].to_numpy().all()
    assert np.abs(ds["lateral_displacement"].to_numpy()).max() < 1e-9
    lc = float(ds["transition_length"].to_numpy()[applicable][0])
    row = inputs.iloc[0]
    rigidity = (float(row["young_modulus"]) * float(row["thickness"]) ** 3
                / (12.0 * (1.0 - float(row["poisson_ratio"]) ** 2)))
    a = float(row["density"]) * float(row["gravity"]) * float(row["thickness"]) / rigidity
    width, nu = float(row["width"]), float(row["poisson_ratio"])
    assert a * lc**3 == pytest.approx(hinge_lateral_threshold(
        width / lc, nu, mesh_x=10, across=n_across(10, lc, width), guess=a * lc**3), rel=1e-4)
    plate = 0.2
    for _ in range(30):
        plate = (float(gamma_star_c([width / plate], nu)[0]) / a) ** (1.0 / 3.0)
    assert lc > 1.4 * plate
    score = grade(measured, ds)
    assert score.attrs["grade_without_unum"] == "fail"
    assert "tilt_grade" not in score.attrs


@pytest.mark.slow
def test_hinge_grades_on_the_bundled_campaign(bundled):
    """The default resolution (mesh_x 20) with its Richardson u_num (mesh_x 10), as the
    pipeline runs it: Grinspun's eq. (1) fails (Γ*_c ≈ 4x fe-plate's, L_c about 1.5x the
    bracket); the heights form, 3x softer, grades better (measured: OK, L_c 23.0 cm against
    the observed bracket 19–21 cm). Every reading converges, the tilted ones along the tilt
    path, and gets a tilt grade."""
    from physval_data.scoring import grade as grade_of
    from physval_data.simulate import numerical_uncertainty

    measured, inputs = bundled
    solver = registry().get("discrete-shell")
    grades = []
    for bending in ("grinspun", "grinspun-heights"):
        variant = solver.resolve_variant({"bending": bending, "tilt_path": "on"})
        ds = solver.run("lateral_buckling", inputs, **variant)
        for name, unum in numerical_uncertainty(solver, "lateral_buckling", inputs, variant,
                                                ds).items():
            ds[f"{name}_unum"] = ("point", unum)
        assert ds["converged"].to_numpy().all()
        score = grade_of(measured, ds)
        assert score.attrs["tilt_grade"] in ("pass", "OK", "fail", "refine")
        grades.append(score.attrs["grade"])
    assert grades[0] == "fail"
    assert grades[1] in ("pass", "OK")
