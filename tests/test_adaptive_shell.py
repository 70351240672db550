"""Tests of the adaptive-shell solver (solvers.discrete_shell.adaptive, .remesh): the remeshed
mesh is a valid clamped manifold, refinement follows curvature, coarsening removes vertices
where the plate is flat, the non-adaptive fix is the discrete-shell solve, and what the
adaptive mesh does to the answer against the elastica (physval_data.reference.elastica)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from physval_data.errors import ConvergenceError, PhysvalError
from physval_data.protocols.cantilever.convergence import cantilever_cases
from physval_data.reference.elastica import master_curve
from physval_data.registry import registry
from solvers.discrete_shell.adaptive import (
    coarse_mesh_x,
    simulate_adaptive_plate,
    sizing_parameters,
)
from solvers.discrete_shell.mesh import plate_mesh
from solvers.discrete_shell.remesh import check_mesh, face_curvature, remesh
from solvers.discrete_shell.solve import gravito_bending, simulate_cantilever_plate

H_PET, E_PET, NU_PET, RHO_PET, G0 = 2.5e-4, 5e9, 0.4, 1380.0, 9.80665
WL = 0.4125


def length_for(gamma: float) -> float:
    return (gamma / gravito_bending(1.0, H_PET, RHO_PET, E_PET, NU_PET, G0)) ** (1.0 / 3.0)


def solve(gamma: float, **kw):
    length = length_for(gamma)
    return simulate_adaptive_plate(length, WL * length, H_PET, RHO_PET, E_PET, NU_PET, **kw)


def bent_like_a_cantilever(rest: np.ndarray, length: float, kappa0: float) -> np.ndarray:
    """Isometric bending with curvature κ(s) = κ0 (1 − s/L)², highest at the clamp."""
    s = np.linspace(0.0, length, 2001)
    u = s / length
    angle = kappa0 * length * (u - u**2 + u**3 / 3.0)
    ds = np.diff(s)
    cx = np.concatenate([[0.0], np.cumsum(np.cos(0.5 * (angle[1:] + angle[:-1])) * ds)])
    cz = np.concatenate([[0.0], np.cumsum(-np.sin(0.5 * (angle[1:] + angle[:-1])) * ds)])
    x = rest.copy()
    inside = rest[:, 0] > 0
    x[inside, 0] = np.interp(rest[inside, 0], s, cx)
    x[inside, 2] = np.interp(rest[inside, 0], s, cz)
    return x


def _independent_mesh_checks(rest, triangles, clamp_row_y):
    """Manifold and orientation counted directly: every directed edge once, every interior
    edge in exactly two faces with opposite directions; positive areas; clamp row kept."""
    directed = {}
    for t in triangles:
        for k in range(3):
            key = (int(t[k]), int(t[(k + 1) % 3]))
            assert key not in directed, "a directed edge twice: faces flipped or duplicated"
            directed[key] = True
    undirected = {}
    for a, b in directed:
        undirected.setdefault((min(a, b), max(a, b)), []).append((a, b))
    for edge, uses in undirected.items():
        assert len(uses) in (1, 2)
        if len(uses) == 1:  # boundary edge: on the outline of the plate + ghost strip
            p, q = rest[list(edge), :2]
            on_outline = [np.allclose([p[0], q[0]], v) for v in (rest[:, 0].min(),
                                                                   rest[:, 0].max())]
            on_outline += [np.allclose(np.abs([p[1], q[1]]), 0.5 * np.ptp(rest[:, 1]))]
            assert any(on_outline)
    p = rest[triangles][:, :, :2]
    cross = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
             - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    assert np.all(cross > 0)
    row = rest[np.abs(rest[:, 0]) < 1e-12]
    for y in clamp_row_y:
        assert np.any(np.abs(row[:, 1] - y) < 1e-12), "a clamp-row vertex was removed"


@pytest.fixture(scope="module")
def refined():
    length, width = 1.0, WL
    pm = plate_mesh(length, width, 5)
    x = bent_like_a_cantilever(pm.rest, length, kappa0=3.0)
    _, size_min, size_max = sizing_parameters(20, length)
    out = remesh(pm.rest, x, pm.triangles, refine_angle=0.05, size_min=size_min,
                 size_max=size_max)
    return pm, out


def test_face_curvature_of_an_imposed_cylinder_is_its_curvature():
    """Arcsim's per-face tensor on a regular mesh bent into a cylinder of radius R: 1/R on
    every face with three interior edges (closed form), 0 on the flat ghost strip except its
    faces along the clamp line (they see the kink of the clamp hinge)."""
    pm = plate_mesh(1.0, WL, 20)
    radius = 5.0
    x = pm.rest.copy()
    x[:, 0] = radius * np.sin(pm.rest[:, 0] / radius)
    x[:, 2] = radius * (1.0 - np.cos(pm.rest[:, 0] / radius))
    kappa = face_curvature(pm.rest, x, pm.triangles)
    centroid_x = pm.rest[pm.triangles][:, :, 0].mean(axis=1)
    inner = (centroid_x > pm.dx) & (centroid_x < 1.0 - pm.dx)
    ys = pm.rest[pm.triangles][:, :, 1]
    inner &= np.all(np.abs(ys) < 0.5 * WL - 1e-9, axis=1) | (np.ptp(ys, axis=1) > 0)
    assert np.median(kappa[inner]) * radius == pytest.approx(1.0, rel=1e-4)
    on_clamp_line = np.sum(np.abs(pm.rest[pm.triangles][:, :, 0]) < 1e-12, axis=1)
    assert np.all(kappa[(centroid_x < 0) & (on_clamp_line < 2)] == 0.0)
    assert np.all(kappa[(centroid_x < 0) & (on_clamp_line == 2)] > 0.0)


def test_remeshed_mesh_is_a_valid_clamped_manifold(refined):
    pm, (rest, x, tris, stats) = refined
    assert stats.splits > 0
    check_mesh(rest, tris, WL)
    clamp_row_y = pm.rest[np.abs(pm.rest[:, 0]) < 1e-12, 1]
    _independent_mesh_checks(rest, tris, clamp_row_y)
    # clamped vertices sit at their rest positions, new vertices on their edges' midpoints
    clamped = rest[:, 0] <= 0
    np.testing.assert_allclose(x[clamped], rest[clamped], atol=1e-15)


def test_refinement_concentrates_vertices_where_curvature_is_high(refined):
    """κ = 3 (1 − s)²/L: the clamp third carries far more vertices than the tip third."""
    _, (rest, _, _, _) = refined
    near = np.sum((rest[:, 0] > 0) & (rest[:, 0] <= 1 / 3))
    far = np.sum(rest[:, 0] >= 2 / 3)
    assert near > 3 * far


def test_coarsening_merges_vertices_where_the_plate_is_flat(refined):
    """The refined mesh remeshed in its flat state: edges collapse, the mesh stays valid and
    every clamp-row vertex stays."""
    pm, (rest, _, tris, _) = refined
    _, size_min, size_max = sizing_parameters(20, 1.0)
    rest2, _, tris2, stats = remesh(rest, rest.copy(), tris, refine_angle=0.05,
                                    size_min=size_min, size_max=size_max)
    assert stats.splits == 0 and stats.collapses > 0
    assert len(rest2) < 0.7 * len(rest)
    check_mesh(rest2, tris2, WL)
    _independent_mesh_checks(rest2, tris2, rest[np.abs(rest[:, 0]) < 1e-12, 1])


def test_coarse_start_has_near_square_cells_and_short_edges():
    for n in (5, 10, 20, 40):
        _, _, size_max = sizing_parameters(n, 1.0)
        pm = plate_mesh(1.0, WL, coarse_mesh_x(1.0, WL, size_max))
        p = pm.rest[pm.triangles]
        edges = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2)
        assert edges.max() <= size_max * (1 + 1e-9)
        dy = WL / (pm.ny - 1)
        assert 0.8 < dy / pm.dx < 1.25


def test_fixed_mode_is_the_discrete_shell_solve():
    """The non-adaptive fix is the discrete-shell solve: the adaptive solver's own plate
    (mesh, clamp, lumped weights, Hessian pattern), predictor and stages on the regular mesh
    give discrete-shell's solution (both use discrete-shell's Newton, ``newton_at_load``)."""
    fixed = solve(3.0, sizing=10, remesh_mode="fixed")
    length = length_for(3.0)
    ref = simulate_cantilever_plate(length, WL * length, H_PET, RHO_PET, E_PET, NU_PET,
                                    mesh_x=10)
    assert fixed.stages == 1 and fixed.n_vertices == ref.n_vertices
    assert fixed.H == pytest.approx(ref.H, rel=1e-6)
    assert fixed.W == pytest.approx(ref.W, rel=1e-8)


def test_small_gamma_is_linear_like_the_elastica():
    """Elastica small-Γ limit H/L → Γ/8: in the linear regime the adaptive plate's H/L is
    proportional to Γ too (Γ = 0.01 and 0.1, same mesh: the sizing is at ℓ_max there), at
    the stiffness factor of its hinges on that mesh: between 2 and 3x the continuum (the
    discrete-shell finding)."""
    a = solve(0.01, sizing=20)
    b = solve(0.1, sizing=20)
    ha, hb = a.H / length_for(0.01), b.H / length_for(0.1)
    assert a.n_vertices == b.n_vertices
    assert hb / ha == pytest.approx(10.0, rel=2e-3)
    assert float(master_curve([0.1]).H_over_L[0]) == pytest.approx(0.1 / 8, rel=1e-3)
    factor = (0.1 / 8) / hb
    assert 2.0 < factor < 3.0


def test_bad_sizing_is_one_line_naming_the_variant():
    solver = registry().get("adaptive-shell")
    for bad in (0, -3):
        with pytest.raises(PhysvalError, match=r"^variant sizing=.*adaptive-shell") as info:
            solver.resolve_variant({"sizing": bad})
        assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="variant sizing=0"):
        sizing_parameters(0, 1.0)
    with pytest.raises(ValueError, match="variant remesh="):
        solve(1.0, remesh_mode="sometimes")


def test_non_convergence_raises():
    with pytest.raises(ConvergenceError, match="adaptive-shell"):
        solve(30.0, sizing=10, max_newton_iterations=1)


def test_unsettled_mesh_raises():
    with pytest.raises(ConvergenceError, match="did not settle"):
        solve(30.0, sizing=10, max_stages=1)


def test_solver_on_cantilever_cases_flags_rods_not_applicable():
    solver = registry().get("adaptive-shell")
    assert solver.info.adaptive and solver.protocols == ("cantilever",)
    cases = cantilever_cases(np.array([0.5]))
    rod = cases.assign(cross_section="circle", sample_id="rod", point=1, diameter=2e-3)
    ds = solver.run("cantilever", pd.concat([cases, rod], ignore_index=True), sizing=5)
    assert bool(ds["converged"][0]) and np.isfinite(float(ds["H_over_L"][0]))
    assert np.isnan(float(ds["H_over_L"][1]))


def test_adaptive_mesh_is_stiffer_than_its_non_adaptive_fix():
    """The finding (module doc of solvers.discrete_shell.adaptive): at Γ = 10 the adapted mesh
    refines near the clamp and the hinge energy gets stiffer there; its H/L is more than 20 %
    below the fixed regular mesh at the adaptive mesh's finest spacing (measured 0.305 against
    0.450), both below the elastica's 0.700 (the hinge's known over-stiffness), and the adapted
    mesh costs more than the regular one in an imposed cylinder (3.68 against 2.9)."""
    from solvers.discrete_shell.bending import hinge_model
    from solvers.discrete_shell.mesh import build_hinges
    from solvers.discrete_shell.predictor import cylinder_stiffness_ratio

    length = length_for(10.0)
    adaptive = solve(10.0, sizing=10)
    fixed = solve(10.0, sizing=20, remesh_mode="fixed")
    exact = float(master_curve([10.0]).H_over_L[0])
    assert adaptive.splits > 0 and adaptive.stages >= 2
    assert adaptive.H < 0.8 * fixed.H < 0.8 * exact * length

    def ratio(rest, tris):
        model = hinge_model(rest, tris, build_hinges(tris), "grinspun", 1.0)
        return cylinder_stiffness_ratio(rest, model, 1.0)

    pm = plate_mesh(length, WL * length, 20)
    assert ratio(adaptive.rest, adaptive.triangles) > 1.1 * ratio(pm.rest, pm.triangles)
