"""Tests of the built-in koiter-shell solver (solvers.koiter_shell): the discrete Koiter energy
against closed forms and finite differences, and the cantilever against the exact elastica (a
different code: physval_data.reference.elastica)."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from conftest import bundled_plate_rows

from physval_data.errors import ConvergenceError, PhysvalError
from physval_data.protocols.cantilever.convergence import cantilever_cases
from physval_data.reference.elastica import master_curve
from physval_data.registry import registry
from solvers.discrete_shell.membrane import membrane_energy, membrane_model
from solvers.discrete_shell.mesh import plate_mesh
from solvers.discrete_shell.solve import gravito_bending
from solvers.koiter_shell import solve as koiter_solve
from solvers.koiter_shell.bending import (
    face_energies,
    koiter_bending,
    koiter_energy,
    koiter_gradient,
    koiter_hessian,
    relax_directors,
    state,
)

H_PET, E_PET, RHO_PET, G0 = 1e-4, 5e9, 1380.0, 9.80665


def _length(gamma: float, nu: float) -> float:
    return (gamma / gravito_bending(1.0, H_PET, RHO_PET, E_PET, nu, G0)) ** (1.0 / 3.0)


def _solve(gamma: float, nu: float, mesh_x: int, **kw):
    length = _length(gamma, nu)
    s = koiter_solve.simulate_cantilever_koiter(length, 0.4125 * length, H_PET, RHO_PET, E_PET,
                                                nu, mesh_x=mesh_x, **kw)
    return s.H / length, s.W / length


def _cylinder(rest: np.ndarray, radius: float, axis: int) -> np.ndarray:
    """The flat mesh bent isometrically into a cylinder of this radius along ``axis``."""
    x = rest.copy()
    u = rest[:, axis].copy()
    x[:, axis] = radius * np.sin(u / radius)
    x[:, 2] = radius * (1.0 - np.cos(u / radius))
    return x


@pytest.mark.parametrize("axis", [0, 1])
def test_imposed_cylinder_costs_the_continuum_plate_energy(axis):
    """Average normals: D/2 κ² per area on every face whose three edges are interior (closed
    form; a hinge with k_B = D/2 costs 3× this). Regular mesh, both orientations, κ L = 1e-2."""
    nu = 0.35
    pm = plate_mesh(0.1, 0.04, 12, "regular")
    model = koiter_bending(pm.rest, pm.triangles, H_PET, E_PET, nu, normals="average")
    radius = 10.0
    faces = face_energies(model, state(model, _cylinder(pm.rest, radius, axis)))
    rigidity = E_PET * H_PET**3 / (12.0 * (1.0 - nu**2))
    area = model.weight / (H_PET**3 / 12.0)
    inside = model.interior.all(axis=1)
    ratio = faces[inside] / (0.5 * rigidity / radius**2 * area[inside])
    assert np.allclose(ratio, 1.0, atol=1e-5)


@pytest.mark.parametrize("normals", ["edge-director", "edge-director-tan", "average"])
def test_rest_rigid_motion_and_flat_cost_nothing(normals):
    pm = plate_mesh(0.1, 0.04, 8, "irregular")
    model = koiter_bending(pm.rest, pm.triangles, H_PET, E_PET, 0.35, normals=normals)
    a = 0.7
    rot = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    bent = _cylinder(pm.rest, 0.05, 0)
    angles = 0.1 * np.random.default_rng(1).standard_normal(model.n_edges)
    assert koiter_energy(model, state(model, pm.rest)) == 0.0
    assert koiter_energy(model, state(model, pm.rest @ rot.T + 0.3)) < 1e-25
    # the director angles are measured from the averaged normals: rotation invariant too
    assert koiter_energy(model, state(model, bent @ rot.T, angles)) == pytest.approx(
        koiter_energy(model, state(model, bent, angles)), rel=1e-10)


@pytest.mark.parametrize("normals", ["edge-director", "edge-director-tan", "average"])
def test_gradient_and_hessian_against_finite_differences(normals):
    """Positions and director angles (random, not small), a clamp included. The tangent
    measure is defined only while every director is within 90° of its face's normal, so its
    state is perturbed less (2e-3 instead of 5e-3 m on a 2 cm mesh)."""
    pm = plate_mesh(0.1, 0.04, 6, "irregular")
    clamped = pm.rest[:, 0] <= 0.0
    model = koiter_bending(pm.rest, pm.triangles, H_PET, E_PET, 0.35, clamped=clamped,
                           normals=normals)
    rng = np.random.default_rng(3)
    amplitude = 2e-3 if normals == "edge-director-tan" else 5e-3
    q = state(model, pm.rest + amplitude * rng.standard_normal(pm.rest.shape),
              0.2 * rng.standard_normal(model.n_edges))
    assert np.isfinite(koiter_energy(model, q))
    g = koiter_gradient(model, q)
    eps = 1e-7
    picks = rng.choice(len(q), 40, replace=False)
    for i in picks:
        qp, qm = q.copy(), q.copy()
        qp[i] += eps
        qm[i] -= eps
        fd = (koiter_energy(model, qp) - koiter_energy(model, qm)) / (2 * eps)
        assert abs(fd - g[i]) <= 1e-6 * np.abs(g).max()
    d = 1e-7 * rng.standard_normal(q.shape)
    fd = (koiter_gradient(model, q + d) - koiter_gradient(model, q - d)) / 2.0
    hd = koiter_hessian(model, q) @ d
    assert np.abs(hd - fd).max() <= 1e-5 * np.abs(fd).max()
    if normals != "average":  # clamped and unused angles do not enter
        fixed = 3 * model.n_vertices + np.flatnonzero(~model.free_edges)
        assert np.all(g[fixed] == 0.0)


def test_membrane_is_the_first_fundamental_form_stvk():
    """The reused CST membrane equals h Ā ‖½ ā⁻¹(a − ā)‖²_SV computed from the edge Gram
    matrices (seed eq. 5)."""
    nu = 0.35
    pm = plate_mesh(0.1, 0.04, 5, "irregular")
    rng = np.random.default_rng(0)
    x = pm.rest + 3e-3 * rng.standard_normal(pm.rest.shape)
    lam, mu = E_PET * nu / (1 - nu**2), E_PET / (2 * (1 + nu))
    total = 0.0
    for tri in pm.triangles:
        def gram(p, tri=tri):
            e = np.column_stack([p[tri[1]] - p[tri[0]], p[tri[2]] - p[tri[0]]])
            return e.T @ e
        a_rest = gram(pm.rest)
        strain = 0.5 * np.linalg.solve(a_rest, gram(x) - a_rest)
        psi = 0.5 * lam * np.trace(strain) ** 2 + mu * np.trace(strain @ strain)
        total += H_PET * 0.5 * math.sqrt(np.linalg.det(a_rest)) * psi
    model = membrane_model(pm.rest, pm.triangles, H_PET, E_PET, nu)
    assert membrane_energy(model, x) == pytest.approx(total, rel=1e-10)


@pytest.mark.parametrize("normals, mesh_x", [("average", 12), ("edge-director", 16),
                                             ("edge-director-tan", 16)])
def test_small_gamma_limit(normals, mesh_x):
    """ν = 0 removes the plate's anticlastic coupling, so the plate is exactly a rod:
    H/L → Γ/8 within 1 % (discretisation error measured 0.8 % for the average normals at
    mesh_x 12, 0.62 % for the edge directors at mesh_x 16)."""
    hl, _ = _solve(1e-2, 0.0, mesh_x, normals=normals)
    assert hl == pytest.approx(1e-2 / 8, rel=1e-2)


@pytest.mark.parametrize("gamma", [1.0, 10.0])
def test_physics_table_rows(gamma):
    """PHYSICS.md rows at Γ = 1, 10, average normals. ν = 0, mesh_x = 16: within 0.6 %
    (measured 0.45 % and 0.52 % on H/L). ν = 0.4, mesh_x = 20: within 1.5 % and 0.5 %; the
    rest is the plate's own physics (softer free edges), not discretisation (measured 1.37 %
    and 0.34 %)."""
    ref = master_curve([gamma])
    hl, wl = _solve(gamma, 0.0, 16, normals="average")
    assert hl == pytest.approx(ref.H_over_L[0], rel=6e-3)
    assert wl == pytest.approx(ref.W_over_L[0], rel=6e-3)
    hl, wl = _solve(gamma, 0.4, 20, normals="average")
    assert hl == pytest.approx(ref.H_over_L[0], rel=1.5e-2 if gamma == 1.0 else 5e-3)


@pytest.mark.parametrize("gamma", [1.0, 10.0])
def test_physics_table_rows_edge_directors(gamma):
    """ν = 0, mesh_x = 20: H/L and W/L within 0.5 % of the PHYSICS.md rows (measured
    0.41 % and 0.42 % on H/L, 0.005 % and 0.29 % on W/L)."""
    ref = master_curve([gamma])
    hl, wl = _solve(gamma, 0.0, 20)
    assert hl == pytest.approx(ref.H_over_L[0], rel=5e-3)
    assert wl == pytest.approx(ref.W_over_L[0], rel=5e-3)


def test_edge_directors_free_edges_converge_at_order_one():
    """ν = 0.4, Γ = 1: the free boundary edges' directors let the boundary row of faces bend
    anticlastically, so the edge directors are softer than the average normals by O(spacing)
    and the two meet under refinement (measured gap in H/L relative to the elastica
    5.9 % and 2.0 % at mesh_x 12 and 24)."""
    gaps = []
    for mesh_x in (12, 24):
        directors, _ = _solve(1.0, 0.4, mesh_x)
        average, _ = _solve(1.0, 0.4, mesh_x, normals="average")
        gaps.append(directors / average - 1.0)
    assert 0.0 < gaps[1] < gaps[0] / 2.0


@pytest.mark.parametrize("normals", ["average", "edge-director", "edge-director-tan"])
def test_convergence_order_against_the_elastica(normals):
    """ν = 0 (plate ≡ rod), Γ = 10, mesh_x 12 → 24: observed order of the H/L error against
    the exact elastica about 2 (average: measured 2.16, 2.08 from 24 → 32; edge directors:
    2.25)."""
    ref = master_curve([10.0]).H_over_L[0]
    coarse = abs(_solve(10.0, 0.0, 12, normals=normals)[0] - ref)
    fine = abs(_solve(10.0, 0.0, 24, normals=normals)[0] - ref)
    order = math.log(coarse / fine) / math.log(2.0)
    assert 1.8 <= order <= 2.5, order


def test_clamp_grading_keeps_the_mesh_and_moves_points_toward_the_clamp():
    """Uniform up to Γ = 10, graded beyond; same triangles, x from 0 to L, first column
    closer to the clamp, the ghost row mirroring it (the clamp's slope)."""
    assert koiter_solve.clamp_grading(1.0) == 1.0 == koiter_solve.clamp_grading(10.0)
    assert 1.0 < koiter_solve.clamp_grading(100.0) < koiter_solve.clamp_grading(1e3) <= 2.5
    length = 0.3
    uniform = plate_mesh(length, 0.1, 20, "regular")
    graded = koiter_solve.koiter_mesh(length, 0.1, 20, "regular", 0, gamma=500.0)
    assert np.array_equal(graded.triangles, uniform.triangles)
    xs = np.unique(graded.rest[:, 0])
    first = xs[xs > 0.0].min()
    assert xs.max() == pytest.approx(length) and first < 0.5 * length / 19
    assert xs.min() == pytest.approx(-first)
    assert np.array_equal(graded.rest[:, 1:], uniform.rest[:, 1:])


@pytest.mark.slow
@pytest.mark.parametrize("normals, coarse_bound, lowest_order",
                         [("edge-director-tan", 0.05, 0.9), ("edge-director", 0.15, 1.8)])
def test_graded_mesh_resolves_the_clamp_layer_at_large_gamma(normals, coarse_bound,
                                                              lowest_order):
    """Γ = 237, ν = 0.4: the clamp layer (length about L/√Γ = 0.065 L) under a uniform mesh
    of 20 points swings the free end behind the clamp (measured W/L −0.047 on the bundled
    campaign, the elastica +0.10); graded, W/L converges to the exact elastica (a different
    code). Measured H/W error: tangent measure (default) +3.48 % at mesh_x 20, +1.47 % at 40,
    order 1.24 (at ν = 0.4 the free edges' directors converge at order 1: the convergence
    table of the solver's docstring); sine measure +11.1 %, +2.15 %, order 2.4 (its coarse
    error is the clamp layer's near-fold)."""
    ref = master_curve([237.0])
    ref_hw = ref.H_over_L[0] / ref.W_over_L[0]
    coarse, fine = (_solve(237.0, 0.4, n, normals=normals) for n in (20, 40))
    assert coarse[1] > 0.0 and fine[1] > 0.0
    errors = [abs(h / w / ref_hw - 1.0) for h, w in (coarse, fine)]
    order = math.log(errors[0] / errors[1]) / math.log(2.0)
    assert errors[0] < coarse_bound and errors[1] < 0.03, errors
    assert lowest_order <= order <= 3.0, (errors, order)


def test_a_tiny_newton_budget_raises():
    with pytest.raises(ConvergenceError, match="koiter-shell"):
        _solve(10.0, 0.4, 8, max_newton_iterations=1, max_load_steps=2)


def test_unconverged_points_are_flagged_not_returned(monkeypatch):
    """The real solver with a starved Newton: every point is flagged, no values returned."""
    starved = functools.partial(koiter_solve.simulate_cantilever_koiter,
                                max_newton_iterations=1, max_load_steps=2)
    monkeypatch.setattr(koiter_solve, "simulate_cantilever_koiter", starved)
    solver = registry().get("koiter-shell")
    ds = solver.run("cantilever", cantilever_cases([10.0, 100.0]), mesh_x=8)
    assert not ds["converged"].to_numpy().any()
    assert np.isnan(ds["H_over_L"].to_numpy()).all()


@pytest.mark.parametrize("variant, word", [({"mesh_x": 2}, "mesh_x"),
                                           ({"mesh": "hexagonal"}, "mesh"),
                                           ({"width": "wide"}, "width"),
                                           ({"bending": "grinspun"}, "bending"),
                                           ({"normals": "exact"}, "normals")])
def test_bad_variants_are_one_line_errors_naming_the_variant(variant, word):
    solver = registry().get("koiter-shell")
    with pytest.raises(PhysvalError) as info:
        solver.run("cantilever", cantilever_cases([1.0]), **variant)
    message = str(info.value)
    assert word in message and "\n" not in message


def test_registered_and_default_run_converges():
    solver = registry().get("koiter-shell")
    assert solver.protocols == ("cantilever", "lateral_buckling")
    ds = solver.run("cantilever", cantilever_cases([1.0, 10.0]), mesh_x=10)
    assert ds["converged"].to_numpy().all()
    assert ds.attrs["all_converged"] == 1


def _twist_energy_ratio(exact_normals: bool) -> float:
    """Average normals: energy of an imposed uniform twist z = τ x y over its continuum value
    D (1 − ν) τ² A."""
    from solvers.koiter_shell import bending as kb

    nu = 0.35
    pm = plate_mesh(1.0, 0.2, 40, "regular")
    model = kb.koiter_bending(pm.rest, pm.triangles, 1e-3, E_PET, nu, normals="average")
    tau = 1e-3
    x = pm.rest.copy()
    x[:, 2] = tau * pm.rest[:, 0] * pm.rest[:, 1]
    rigidity = E_PET * 1e-9 / (12.0 * (1.0 - nu**2))
    continuum = rigidity * (1.0 - nu) * tau**2 * float(np.sum(model.weight)) / (1e-9 / 12.0)
    if not exact_normals:
        return koiter_energy(model, state(model, x)) / continuum
    p = x[model.stencils][:, :3]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    mids = np.stack([(p[:, 1] + p[:, 2]) / 2, (p[:, 2] + p[:, 0]) / 2,
                     (p[:, 0] + p[:, 1]) / 2], axis=1)
    n = np.stack([-tau * mids[..., 1], -tau * mids[..., 0], np.ones(mids.shape[:2])], axis=-1)
    n /= np.linalg.norm(n, axis=-1)[..., None]
    d1, d2 = n[:, 1] - n[:, 0], n[:, 2] - n[:, 0]
    b = np.stack([2 * np.sum(d1 * e1, -1), 2 * np.sum(d2 * e2, -1),
                  np.sum(d1 * e2, -1) + np.sum(d2 * e1, -1)], axis=-1)
    return float(np.sum(model.weight * kb._density(model, kb._shape_change(model, b)))
                 ) / continuum


def test_second_fundamental_form_is_consistent_for_twist_with_exact_normals():
    """The discrete b of the face, fed the surface's exact normals at the edge midpoints,
    gives the continuum twist energy D (1 − ν) τ² per area (closed form)."""
    assert _twist_energy_ratio(exact_normals=True) == pytest.approx(1.0, abs=1e-5)


def test_averaged_mid_edge_normals_overestimate_twist():
    """Measured limitation of the average formulation (documented in solvers.koiter_shell):
    on the alternating-diagonal regular mesh an imposed twist costs about 3x (3.11 at
    mesh_x 40, 3.09 at 80) — why its lateral-buckling threshold comes out too high."""
    assert 2.9 < _twist_energy_ratio(exact_normals=False) < 3.3


def _imposed_ratios(mesh: str, shape: str, mesh_x: int, normals: str = "edge-director-tan"
                    ) -> tuple[float, float]:
    """Edge directors minimised at an imposed shape of a unit square plate: the bending energy
    over its continuum value, on all faces and on the faces 0.2 away from the boundary."""
    nu = 0.35
    pm = plate_mesh(1.0, 1.0, mesh_x, mesh)
    model = koiter_bending(pm.rest, pm.triangles, 1e-3, E_PET, nu, normals=normals)
    rigidity = E_PET * 1e-9 / (12.0 * (1.0 - nu**2))
    if shape == "twist":  # z = τ x y
        tau = 1e-3
        x = pm.rest.copy()
        x[:, 2] = tau * pm.rest[:, 0] * pm.rest[:, 1]
        density = rigidity * (1.0 - nu) * tau**2
    else:  # a cylinder of radius 100 along x or y
        radius = 100.0
        x = _cylinder(pm.rest, radius, 0 if shape == "cylinder-x" else 1)
        density = 0.5 * rigidity / radius**2
    faces = face_energies(model, relax_directors(model, x))
    area = model.weight / (1e-9 / 12.0)
    centre = pm.rest[pm.triangles].mean(axis=1)
    inner = (np.abs(centre[:, 0] - 0.5) < 0.3) & (np.abs(centre[:, 1]) < 0.3)
    return (float(faces.sum() / (density * area.sum())),
            float(faces[inner].sum() / (density * area[inner].sum())))


DIRECTOR_MEASURES = ("edge-director-tan", "edge-director")


@pytest.mark.parametrize("normals", DIRECTOR_MEASURES)
@pytest.mark.parametrize("mesh", ["regular", "irregular"])
def test_edge_directors_give_the_continuum_energy_of_an_imposed_twist(mesh, normals):
    """Closed form D (1 − ν) τ² A: exact (to 1e-6) at every resolution, on both meshes
    (the average normals cost 3.1x on the regular mesh), with either angle measure."""
    for mesh_x in (8, 16):
        total, inner = _imposed_ratios(mesh, "twist", mesh_x, normals)
        assert total == pytest.approx(1.0, abs=1e-6)
        assert inner == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("normals", DIRECTOR_MEASURES)
@pytest.mark.parametrize("mesh, shape", [("regular", "cylinder-x"), ("regular", "cylinder-y"),
                                         ("irregular", "cylinder-x")])
def test_edge_directors_converge_to_the_continuum_energy_of_an_imposed_cylinder(mesh, shape,
                                                                                 normals):
    """Closed form ½ D κ² A. Away from the boundary the ratio is 1 to 1e-3 already at
    mesh_x 20 (measured 0.99991; 0.992 at 10, 1.000000 at 40). The free boundary edges'
    directors relax the curvature across them in the boundary row of faces, so the total is
    below 1 by O(spacing): measured order 1.0 (deficit 0.150, 0.076, 0.038 at mesh_x 10, 20,
    40 on the regular mesh). The average normals cost 1.13x on interior irregular faces."""
    coarse, inner = _imposed_ratios(mesh, shape, 11, normals)
    fine, inner_fine = _imposed_ratios(mesh, shape, 21, normals)
    assert abs(inner - 1.0) < 2e-2 and abs(inner_fine - 1.0) < 1e-3
    assert coarse < fine < 1.0
    order = math.log((1.0 - coarse) / (1.0 - fine)) / math.log(2.0)
    assert 0.85 <= order <= 1.2, order


def test_lateral_threshold_bad_input_is_one_line():
    from solvers.koiter_shell.lateral import lateral_threshold

    for kwargs, word in (({"w_over_l": 1.5, "poisson_ratio": 0.35}, "w_over_l"),
                         ({"w_over_l": 0.2, "poisson_ratio": 0.7}, "poisson_ratio")):
        with pytest.raises(ValueError, match=word) as info:
            lateral_threshold(**kwargs)
        assert "\n" not in str(info.value)


# --- lateral buckling ------------------------------------------------------------------------


def test_lateral_threshold_converges_to_fe_plate_at_order_two():
    """Edge directors, w/L = 0.4, ν = 0.35, against fe-plate (a different code: Morley
    elements in scikit-fem, 19.174): the error falls at order about 2 from mesh_x 10 to 20
    (measured 1.94) and the Richardson value of the pair is within 1 % (measured −0.3 %)."""
    from physval_data.protocols.lateral_buckling.fe_plate import gamma_star_c
    from solvers.koiter_shell.lateral import lateral_threshold

    reference = float(gamma_star_c([0.4], 0.35)[0])
    coarse = lateral_threshold(0.4, 0.35, mesh_x=10)
    fine = lateral_threshold(0.4, 0.35, mesh_x=20)
    order = math.log((reference - coarse) / (reference - fine)) / math.log(2.0)
    assert 1.7 <= order <= 2.4, order
    assert fine + (fine - coarse) / 3.0 == pytest.approx(reference, rel=1e-2)


def test_lateral_threshold_of_average_normals_is_too_high():
    """Measured limitation (a twist costs 3.1x): at mesh_x 20, w/L = 0.4, the average normals
    put Γ*_c more than 35 % above fe-plate (measured AVGLAT)."""
    from physval_data.protocols.lateral_buckling.fe_plate import gamma_star_c
    from solvers.koiter_shell.lateral import lateral_threshold

    reference = float(gamma_star_c([0.4], 0.35)[0])
    assert lateral_threshold(0.4, 0.35, mesh_x=20, normals="average") > 1.35 * reference


@pytest.mark.slow
def test_lateral_buckling_protocol_runs_and_leans_the_right_way():
    """The bundled plate (w = 10 cm) at mesh_x 12 (at mesh_x 8 the edge-director cantilever at
    Γ = 42 does not converge; measured): below the threshold (L = 15 cm) the tilt-0
    state is planar; at 90° the plate is the cantilever (lateral displacement 0.0016 L: the
    alternating-diagonal mesh is not mirror-symmetric; measured), at 30° it
    leans toward the tilt (positive); past the threshold (27 cm) the tilt-0 plate stays
    buckled. Γ*_c per length and the transition length are consistent: Γ*(L_c) =
    Γ*_c(w/L_c) within the fixed-point tolerance."""
    from physval_data.registry import registry

    inputs = bundled_plate_rows({0.15: (0.0,), 0.27: (90.0, 30.0, 0.0)})
    ds = registry().get("koiter-shell").run("lateral_buckling", inputs, mesh_x=12)
    assert ds["converged"].to_numpy().all()
    lateral = ds["lateral_displacement"].to_numpy()
    assert abs(lateral[0]) < 1e-9
    assert abs(lateral[1]) < 1e-2 * 0.27 and lateral[2] > 0.05 * 0.27
    assert abs(lateral[3]) > 1e-3 * 0.27
    gcs = ds["gamma_star_c"].to_numpy()
    gamma = inputs["gamma_star"].to_numpy()
    assert gamma[0] < gcs[0] and gamma[3] > gcs[3]
    lc = float(ds["transition_length"][0])
    a = gamma[0] / 0.15**3
    from solvers.discrete_shell.mesh import n_across
    from solvers.koiter_shell.lateral import lateral_threshold

    width = float(inputs["width"].iloc[0])
    at_lc = lateral_threshold(width / lc, 0.35, mesh_x=12, across=n_across(12, lc, width),
                              guess=a * lc**3)
    assert a * lc**3 == pytest.approx(at_lc, rel=1e-4)


def test_lateral_unconverged_points_are_flagged_not_returned(monkeypatch):
    """The real solver with a starved Newton on the tilt path (one iteration per step): that
    length's points are flagged (no values); the planar tilt-0 length is unaffected."""
    from physval_data.registry import registry
    from solvers.koiter_shell import lateral as kl

    monkeypatch.setattr(kl, "_TILT_ITERATIONS", 1)
    inputs = bundled_plate_rows({0.15: (0.0,), 0.2: (90.0, 30.0)})
    ds = registry().get("koiter-shell").run("lateral_buckling", inputs, mesh_x=8)
    converged = ds["converged"].to_numpy()
    assert converged.tolist() == [True, False, False]
    assert np.isnan(ds["lateral_displacement"].to_numpy()[1:]).all()


def _hinge_face_energies(turn: float, normals: str, director: float = 0.0) -> np.ndarray:
    """Two unit right triangles sharing the edge x = 0, the second turned by ``turn`` about it
    (directors at φ = ``director``; at 0 the shared edge's is the averaged normal, at
    ``turn / 2`` from each face's normal)."""
    rest = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    triangles = np.array([[0, 1, 2], [1, 0, 3]])
    model = koiter_bending(rest, triangles, 1e-3, E_PET, 0.35, normals=normals)
    x = rest.copy()
    x[3] = [math.cos(turn), 0.0, math.sin(turn)]
    return face_energies(model, state(model, x, np.full(model.n_edges, director)))


@pytest.mark.parametrize("turn_degrees", [10.0, 90.0, 130.0, 170.0])
def test_tangent_measure_charges_a_hinge_one_over_cos_squared_of_the_sine_measure(
        turn_degrees):
    """Closed form: a face whose only bent edge is a hinge turned by θ has II ∝ 2 h tan(θ/2)
    with the tangent measure and 2 h sin(θ/2) with the sine one (LibShell's
    MidedgeAngleTan/SinFormulation), so the energies' ratio is 1/cos²(θ/2) at any θ: 5.6 at
    130°, where the sine measure charges 0.64x the quadratic (θ²) energy and the tangent 3.6x."""
    turn = math.radians(turn_degrees)
    tan_faces = _hinge_face_energies(turn, "edge-director-tan")
    sin_faces = _hinge_face_energies(turn, "edge-director")
    assert np.all(sin_faces > 0.0)
    np.testing.assert_allclose(tan_faces / sin_faces, 1.0 / math.cos(turn / 2.0) ** 2,
                               rtol=1e-10)


def test_tangent_measure_refuses_a_director_past_its_face_plane():
    """A hinge turned by 170° with its director rotated 10° toward one face: the other face
    sees it at 95° from its normal, past the pole of tan(α), and the state is not admissible
    (infinite energy, so a line search backs off); the sine measure gives it a finite energy."""
    folded = (math.radians(170.0), "edge-director-tan", math.radians(10.0))
    assert np.isinf(np.sum(_hinge_face_energies(*folded)))
    assert np.isfinite(np.sum(_hinge_face_energies(folded[0], "edge-director", folded[2])))
    assert np.all(np.isfinite(_hinge_face_energies(math.radians(170.0), "edge-director-tan")))


def test_tangent_measure_does_not_fold_the_clamp_layer_at_gamma_489():
    """The bundled campaign's PET-100 point (Γ = 489, ν = 0.4) at the default 20 points: with
    the sine measure the clamp layer (L/√(2Γ) = 0.032 L, three graded elements) folds and the
    free end ends behind the clamp (measured W/L −0.0105, H/L 0.9986); with the tangent
    measure it stays smooth (measured W/L 0.0641, H/L 0.9778; the exact elastica, a different
    code, 0.0666 / 0.9728; 0.0654 / 0.9748 at 40 points)."""
    ref = master_curve([489.0])
    h, w = _solve(489.0, 0.4, 20)
    assert w > 0.0
    assert w == pytest.approx(float(ref.W_over_L[0]), rel=0.06)
    assert h == pytest.approx(float(ref.H_over_L[0]), rel=0.01)


@pytest.mark.slow
def test_sine_measure_folds_the_clamp_layer_at_gamma_489():
    """The other half of the finding above: the sine measure (LibShell's
    MidedgeAngleSinFormulation) at the same point and resolution ends behind the clamp."""
    h, w = _solve(489.0, 0.4, 20, normals="edge-director")
    assert w < 0.0 < h


@pytest.mark.slow
def test_default_resolution_does_not_fold_the_longest_bundled_plates():
    """The bundled campaign's longest PET-100 plates (h = 0.1 mm, ν = 0.4, Γ = 237–2076) at
    the default resolution and normals: the free end stays in front of the clamp and H/W is
    within 8 % of the exact elastica (a different code). Measured at mesh_x 20: +3.5, +4.5,
    +5.5, +6.3 %; at 30: +2.2, +3.0, +2.8, +5.4 % (not falling to 0 at Γ = 2076: the plate's
    clamp layer is not the rod's). With the sine measure the three longest fold (W < 0)."""
    mesh_x = int(registry().get("koiter-shell").resolve_variant()["mesh_x"])
    gammas = [237.19, 489.47, 1005.65, 2076.36]
    ref = master_curve(gammas)
    for k, gamma in enumerate(gammas):
        h, w = _solve(gamma, 0.4, mesh_x)
        assert w > 0.0, gamma
        ref_hw = float(ref.H_over_L[k] / ref.W_over_L[k])
        assert h / w == pytest.approx(ref_hw, rel=0.08), gamma


@pytest.mark.slow
def test_bundled_cantilever_grade_is_at_the_exact_elasticas_level(tmp_path):
    """The bundled cantilever campaign's 30 plate points at the default variant (u_num from
    the half-resolution run), graded by the campaign's χ² rule, against the exact elastica
    (kirchhoff-rod at n = 200, the generator's own model) graded on the same points.

    The synthetic readings' noise puts the exact elastica itself just past the pass line on
    these points (measured χ² 44.05, q95 43.77: OK). koiter-shell must not be worse than
    that (measured at mesh_x 20: χ² 43.04 with u_num, pass with it and OK without, hence
    ``refine``; at 30: 41.24) and must converge at every point; with the sine measure the
    folded clamp layers gave χ² 1637 (fail)."""
    from physval_data.ingest import ingest_campaign
    from physval_data.protocols.cantilever import reduce as cantilever
    from physval_data.scoring import grade, score_entry
    from physval_data.simulate import simulate_entry
    from physval_data.store import Store

    store = Store(tmp_path / "store")
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    measured_id = ingest_campaign(root / "experiments" / "cantilever"
                                  / "synthetic-pet-acetate-vps", store).put.id
    measured = store.entry(measured_id)
    solver = registry().get("koiter-shell")
    dataset_id, _ = simulate_entry(store, measured, solver, solver.resolve_variant())
    simulated = store.get(dataset_id)
    plate = simulated["applicable"].to_numpy().astype(bool)
    assert plate.sum() == 30 and simulated["converged"].to_numpy()[plate].all()
    row = score_entry(store, store.entry(dataset_id))
    shell_chi2 = float(store.get(row["score_dataset"]).attrs["chi2"])

    rod = registry().get("kirchhoff-rod")
    exact = rod.run("cantilever", cantilever.sweep_inputs(store.get(measured_id)),
                    **rod.resolve_variant({"n_elements": 200}))
    exact["applicable"] = simulated["applicable"]
    for name in ("H", "W", "H_over_L", "W_over_L", "H_over_W"):
        values = exact[name].to_numpy().copy()
        values[~plate] = np.nan
        exact[name] = (exact[name].dims, values)
    exact_score = grade(store.get(measured_id), exact)
    assert int(exact_score.attrs["chi2_dof"]) == 30
    assert row["grade"] != "fail" and row["consistent_grade"] in ("pass", "OK")
    assert shell_chi2 <= float(exact_score.attrs["chi2"]), (shell_chi2,
                                                            exact_score.attrs["chi2"])
