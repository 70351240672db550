"""Tests of the 3D Cosserat PD rod of ``projective-dynamics`` on Lateral Buckling
(solvers.pd_rod3d, solvers.pd_rod3d_lateral).

Truth: the energy's own derivatives by finite differences; the narrow-strip closed form
(q L³)_c = 12.854 √(B C) (PHYSICS.md: Michell/Prandtl, in this repo's units Γ*_c = 12.854
√(C/B) with B = D w) and ``kirchhoff-rod-3d``'s threshold on the same inputs (reduced
coordinates, Hessian of its own energy: another code); the threshold here comes from the
lowest lateral mode of the linearised local/global iteration.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from physval_data.errors import ConvergenceError, UnknownSolverError
from physval_data.reference.rod3d_stability import lateral_buckling_threshold
from physval_data.registry import registry
from solvers.pd_rod3d import (
    STRONG_RATIO_CAP,
    _free_gradient,
    _pack,
    _unpack,
    energy,
    lateral_threshold,
    make_rod,
    rest_state,
)

G0 = 9.80665


def test_gradient_is_the_energy_derivative():
    rod = make_rod(6, 10.0, 1.3, 50.0, tilt=0.3)
    x, q = rest_state(rod)
    rng = np.random.default_rng(0)
    x[1:] += 0.05 * rng.standard_normal(x[1:].shape)
    q += 0.1 * rng.standard_normal(q.shape)
    u = _pack(x, q)
    g = _free_gradient(rod, u, x, q)
    eps = 1e-6
    fd = np.array([(energy(rod, *_unpack(rod, u + eps * e, x, q))
                    - energy(rod, *_unpack(rod, u - eps * e, x, q))) / (2 * eps)
                   for e in np.eye(u.size)])
    assert np.max(np.abs(fd - g)) < 1e-8 * np.max(np.abs(g))


def test_threshold_matches_the_closed_form_and_kirchhoff_rod_3d_and_converges():
    """C/B = 1.3 (a ν = 0.35 strip), strong ratio 1e3 for both codes. Measured: 14.7774,
    14.7074, 14.6846 at n = 10, 20, 40 (observed order of successive differences 1.62);
    kirchhoff-rod-3d n = 60: 14.6793; closed form (strong ratio → ∞) 14.656 (the cap adds
    +0.14 %). Tolerances: 0.3 % against kirchhoff, 0.5 % against the closed form at n = 40."""
    ratio = 1.3
    values = [lateral_threshold(n, ratio) for n in (10, 20, 40)]
    reference = lateral_buckling_threshold(60, torsion_ratio=ratio,
                                           strong_ratio=STRONG_RATIO_CAP)
    assert values[-1] == pytest.approx(reference, rel=3e-3)
    assert values[-1] == pytest.approx(12.854 * math.sqrt(ratio), rel=5e-3)
    d1, d2 = values[0] - values[1], values[1] - values[2]
    assert d1 > d2 > 0.0
    assert math.log2(d1 / d2) > 1.4


def test_threshold_scales_with_the_torsion_ratio():
    """Another C/B (0.5): the closed form's √(C/B) against kirchhoff-rod-3d at n = 40."""
    found = lateral_threshold(20, 0.5)
    reference = lateral_buckling_threshold(40, torsion_ratio=0.5,
                                           strong_ratio=STRONG_RATIO_CAP)
    assert found == pytest.approx(reference, rel=3e-3)


def _strips(tilts=(0.0, 0.3), lengths=(0.17, 0.23)) -> pd.DataFrame:
    """A lateral sweep of one ν = 0.35 strip (the seed's, w = 10 cm, h = 0.1 mm)."""
    e, nu, h, w, rho = 6.8e9, 0.35, 1e-4, 0.1, 1410.0
    plate = e * h**3 / (12 * (1 - nu**2))
    rows = []
    for length in lengths:
        for tilt in tilts:
            rows.append({"point": len(rows), "sample_id": "P1", "cross_section": "rectangle",
                         "length": length, "tilt": tilt, "thickness": h, "width": w, "density": rho,
                         "young_modulus": e, "poisson_ratio": nu, "natural_torsion": 0.0,
                         "gravity": G0, "bending_rigidity": plate * w,
                         "strong_rigidity": e * h * w**3 / 12,
                         "torsional_rigidity": 2 * (1 - nu) * plate * w,
                         "mass_per_length": rho * h * w,
                         "gamma_star": rho * h * G0 * length**3 / plate,
                         "w_over_L": w / length})
    return pd.DataFrame(rows)


def test_registered_on_lateral_buckling_threshold_only():
    solver = registry().get("projective-dynamics")
    assert solver.name in {s.name for s in registry().for_protocol("lateral_buckling")}
    inputs = _strips()
    ds = solver.run("lateral_buckling", inputs, n_vertices=11)
    tilt0 = inputs["tilt"].to_numpy() == 0.0
    assert np.array_equal(ds["applicable"].to_numpy().astype(bool), tilt0)
    assert ds["converged"].to_numpy()[tilt0].all()
    gc = ds["gamma_star_c"].to_numpy()[tilt0]
    assert gc == pytest.approx(lateral_threshold(10, 1.3), rel=1e-9)
    # L_c = (Γ*_c B / q)^(1/3); L = 17 cm below (Γ* = 12.6), 23 cm above (31.2)
    lc = float(ds["transition_length"].to_numpy()[tilt0][0])
    assert 0.17 < lc < 0.23
    assert list(ds["is_3d"].to_numpy()[tilt0]) == [0, 1]


def test_unconverged_threshold_flags_the_sample(monkeypatch):
    import solvers.pd_rod3d_lateral as lateral

    def fail(*_a, **_k):
        raise ConvergenceError("projective-dynamics: planar state: not static")

    monkeypatch.setattr(lateral, "lateral_threshold", fail)
    ds = registry().get("projective-dynamics").run("lateral_buckling", _strips(),
                                                   n_vertices=11)
    assert not ds["converged"].to_numpy().any()
    assert np.isnan(ds["gamma_star_c"].to_numpy()).all()
    assert "not static" in ds.attrs["convergence_messages"]


@pytest.mark.parametrize("key, value", [("iterations", 30), ("time_step", 1.0)])
def test_lateral_refuses_per_step_variants_in_one_line(key, value):
    with pytest.raises(UnknownSolverError) as info:
        registry().get("projective-dynamics").run("lateral_buckling", _strips(),
                                                  **{key: value})
    message = str(info.value)
    assert key in message and "\n" not in message


def test_lateral_sweep_skips_the_ignored_variants():
    solver = registry().get("projective-dynamics")
    lateral = solver.sweep_variants("lateral_buckling")
    assert {v["n_vertices"] for v in lateral} == {50, 20, 100}
    assert all(v["iterations"] == 300 and v["time_step"] == 0.25 for v in lateral)
