"""The discrete-shell Newton's faster path (predictor, dof order, factorisation, sweep ratio)
against the reference path, and its parts."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import solvers.discrete_shell.solve as shell_solve
from physval_data.reference.elastica import master_curve
from solvers.discrete_shell import gravito_bending, simulate_cantilever_plate
from solvers.discrete_shell.membrane import membrane_hessian_blocks, membrane_model
from solvers.discrete_shell.mesh import block_pattern, ordered_block_pattern, plate_mesh
from solvers.discrete_shell.predictor import elastica_tip, matching_gamma

H_PET, E_PET, NU_PET, RHO_PET, G0 = 2.5e-4, 5e9, 0.4, 1380.0, 9.80665


def _length(gamma: float) -> float:
    return (gamma / gravito_bending(1.0, H_PET, RHO_PET, E_PET, NU_PET, G0)) ** (1.0 / 3.0)


@pytest.mark.parametrize("gamma", [6.0, 7.5, 9.0])
def test_predictor_elastica_between_5_and_10(gamma):
    """The predictor's elastica is continued to Γ itself (it stopped at Γ = 5 for 5 < Γ < 10),
    checked against the reference elastica (another code)."""
    ref = master_curve(np.array([gamma]))
    hl, wl = elastica_tip(gamma, n=401)
    assert hl == pytest.approx(float(ref.H_over_L[0]), abs=1e-4)
    assert wl == pytest.approx(float(ref.W_over_L[0]), abs=1e-4)


@pytest.mark.parametrize("gamma", [0.5, 7.0, 40.0, 900.0])
def test_matching_gamma_recovers_the_elastica(gamma):
    hl, wl = elastica_tip(gamma)
    assert matching_gamma(hl, wl, gamma * 1.3) == pytest.approx(gamma, rel=0.02)


def test_ordered_pattern_is_a_symmetric_permutation():
    pm = plate_mesh(0.2, 0.08, 8, "irregular", seed=2)
    free = np.flatnonzero(np.repeat(~pm.clamped, 3))
    mem = membrane_model(pm.rest, pm.triangles, 1e-3, 1e9, 0.3)
    x = pm.rest + 1e-3 * np.random.default_rng(0).standard_normal(pm.rest.shape)
    blocks = [membrane_hessian_blocks(mem, x)]
    natural = block_pattern((pm.triangles,), len(pm.rest), free).matrix(blocks).toarray()
    ordered_free, pattern = ordered_block_pattern((pm.triangles,), len(pm.rest), free)
    assert sorted(ordered_free) == list(free) and not np.array_equal(ordered_free, free)
    pos = np.searchsorted(free, ordered_free)
    assert np.array_equal(pattern.matrix(blocks).toarray(), natural[np.ix_(pos, pos)])


def testnewton_direction_falls_back_when_diagonal_pivots_fail():
    """A zero diagonal (an indefinite matrix the diagonal-pivot factorisation cannot take):
    the threshold-pivoting solve answers."""
    h = sp.csc_matrix(np.array([[0.0, 2.0, 0.0], [2.0, 0.0, 1.0], [0.0, 1.0, 3.0]]))
    assert shell_solve._diagonal_solve(h, np.ones(3)) is None
    g = h @ np.array([0.0, 0.0, 1.0])  # gᵀ H⁻¹ g = 3 > 0: the unshifted step descends
    d, shifted, _ = shell_solve.newton_direction(h, g)
    assert not shifted
    assert np.allclose(d, [0.0, 0.0, -1.0])


def _reference(monkeypatch, lengths, **kw):
    """Each length solved alone by the reference path: threshold pivoting, imposed-cylinder
    predictor ratio."""
    with monkeypatch.context() as m:
        m.setattr(shell_solve, "_USE_DIAGONAL", False)
        m.setattr(shell_solve, "_FIT_RATIO", False)
        return [simulate_cantilever_plate(v, 0.4125 * v, H_PET, RHO_PET, E_PET, NU_PET,
                                          gravity=G0, **kw) for v in lengths]


@pytest.mark.parametrize("bending", ["grinspun", "linear"])
def test_sweep_matches_reference_path(monkeypatch, bending):
    """The sweep (with the fitted predictor ratio; diagonal pivots on the ordered dofs) reaches
    the reference path's equilibria: H and W within 1e-8 relative. Γ = 20 has its predictor's
    Γ* in (5, 10)."""
    lengths = [_length(g) for g in (1.0, 20.0, 60.0)]
    kw = {"mesh_x": 10, "bending": bending}
    monkeypatch.setattr(shell_solve, "_FIT_RATIO", True)
    new = shell_solve.simulate_cantilever_plate_sweep(lengths, None, H_PET, RHO_PET, E_PET,
                                                      NU_PET, gravity=G0, **kw)
    assert np.isfinite(new[-1].predictor_ratio)
    assert new[-1].predictor_ratio != pytest.approx(new[0].predictor_ratio, rel=1e-3)
    ref = _reference(monkeypatch, lengths, **kw)
    for a, b in zip(new, ref, strict=True):
        assert a.H == pytest.approx(b.H, rel=1e-8)
        assert a.W == pytest.approx(b.W, rel=1e-8)
