"""Saint-Venant–Kirchhoff membrane energy on constant-strain triangles.

Per triangle, with the rest shape matrix ``Dm = [X1 - X0, X2 - X0]`` (2×2, in the flat rest
plane) and the deformed one ``Ds = [x1 - x0, x2 - x0]`` (3×2), the deformation gradient is
``F = Ds Dm⁻¹`` (3×2), the Green strain ``E = ½ (FᵀF − I)``, and the energy

    Ψ = h A₀ [ (λ/2) tr(E)² + μ tr(E²) ],   λ = E ν / (1 − ν²),  μ = E / (2 (1 + ν)),

i.e. plane-stress isotropic elasticity ``c11 = c22 = λ + 2μ = E/(1 − ν²)``, ``c12 = λ =
ν E/(1 − ν²)`` and shear ``σ12 = 2 μ ε12`` (``c33 = E/(1 + ν)`` on the tensor shear strain).
Gradient ``∂Ψ/∂Ds = h A₀ P Dm⁻ᵀ`` with ``P = F S``, ``S = λ tr(E) I + 2 μ E``. With ``G_a``
the rest gradient of vertex a's shape function (2-vector) and ``F_c`` row c of F, the exact
Hessian is, in closed form,

    ∂²Ψ/∂x_ac ∂x_bd = h A₀ [δ_cd G_aᵀ S G_b + λ (G_a·F_c)(G_b·F_d)
                             + μ ((G_a·G_b)(F_c·F_d) + (G_a·F_d)(G_b·F_c))]

(:func:`membrane_hessian_blocks`; :func:`membrane_hessian_blocks_directional`, the former
implementation — the directional derivative of the gradient along each of the nine
coordinates — checks it in the tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernels


@dataclass(frozen=True)
class MembraneModel:
    """Precomputed rest data of the membrane energy.

    Attributes
    ----------
    triangles : numpy.ndarray
        Shape (m, 3).
    grad_shape : numpy.ndarray
        Shape (m, 3, 2): gradients of the three linear shape functions in the rest plane.
        [1/m]
    volume : numpy.ndarray
        Shape (m,): ``h A₀``. [m³]
    lam, mu : float
        Plane-stress Lamé parameters. [Pa]
    """

    triangles: np.ndarray
    grad_shape: np.ndarray
    volume: np.ndarray
    lam: float
    mu: float


def membrane_model(
    rest: np.ndarray,
    triangles: np.ndarray,
    thickness: float,
    young_modulus: float,
    poisson_ratio: float,
) -> MembraneModel:
    """Build the membrane model of a flat rest mesh.

    Parameters
    ----------
    rest : numpy.ndarray
        Rest positions, shape (n, 3), in the plane ``z = 0``. [m]
    triangles : numpy.ndarray
        Shape (m, 3), counter-clockwise.
    thickness : float
        Plate thickness h. [m]
    young_modulus : float
        Young's modulus E. [Pa]
    poisson_ratio : float
        Poisson's ratio ν. [-]

    Returns
    -------
    MembraneModel
    """
    p = rest[triangles][:, :, :2]
    dm = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (m, 2, 2) columns = edges
    area = 0.5 * np.abs(np.linalg.det(dm))
    bm = np.linalg.inv(dm)  # (m, 2, 2)
    # F = sum_a x_a ⊗ G_a with G = [[-1,-1],[1,0],[0,1]] Bm
    sel = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    grad_shape = np.einsum("ak,mkj->maj", sel, bm)
    e, nu = young_modulus, poisson_ratio
    lam = e * nu / (1.0 - nu**2)
    mu = e / (2.0 * (1.0 + nu))
    return MembraneModel(np.asarray(triangles), grad_shape, thickness * area, lam, mu)


def _kinematics(model: MembraneModel, x: np.ndarray):
    xt = x[model.triangles]  # (m, 3, 3) [tri, vertex, coord]
    f = np.einsum("mac,maj->mcj", xt, model.grad_shape)  # (m, 3, 2)
    c = np.einsum("mci,mcj->mij", f, f)
    strain = 0.5 * (c - np.eye(2))
    tr = strain[:, 0, 0] + strain[:, 1, 1]
    s = 2.0 * model.mu * strain
    s[:, 0, 0] += model.lam * tr
    s[:, 1, 1] += model.lam * tr
    return f, strain, tr, s


def membrane_energy(model: MembraneModel, x: np.ndarray) -> float:
    """Total membrane energy. [J]

    Parameters
    ----------
    model : MembraneModel
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    """
    if _kernels.enabled():
        psi = _kernels.membrane_energy_density(model, x)
        return float(np.dot(model.volume, psi))
    _, strain, tr, _ = _kinematics(model, x)
    psi = 0.5 * model.lam * tr**2 + model.mu * np.einsum("mij,mij->m", strain, strain)
    return float(np.dot(model.volume, psi))


def membrane_gradient(model: MembraneModel, x: np.ndarray) -> np.ndarray:
    """Gradient of the membrane energy, shape (n, 3). [N]"""
    if _kernels.enabled():
        return _kernels.membrane_gradient(model, x)
    f, _, _, s = _kinematics(model, x)
    p = np.einsum("mci,mij->mcj", f, s)
    g_loc = model.volume[:, None, None] * np.einsum("mcj,maj->mac", p, model.grad_shape)
    g = np.zeros_like(x, dtype=float)
    np.add.at(g, model.triangles, g_loc)
    return g


def membrane_hessian_blocks(model: MembraneModel, x: np.ndarray) -> np.ndarray:
    """Exact per-triangle Hessian blocks, shape (m, 9, 9), dof order ``3 a + c``. [N/m]

    The closed form of the module docstring (with numba computed by
    :func:`._kernels.membrane_blocks`: the same formulas and bits; so are
    :func:`membrane_energy` and :func:`membrane_gradient`).

    Parameters
    ----------
    model : MembraneModel
    x : numpy.ndarray
        Positions, shape (n, 3). [m]
    """
    if _kernels.enabled():  # the same formulas and bits, compiled
        return _kernels.membrane_blocks(model, x)
    f, _, _, s = _kinematics(model, x)
    gs = model.grad_shape  # (m, 3, 2): G_a
    m = len(gs)
    ga_fc = np.einsum("maj,mcj->mac", gs, f)  # G_a·F_c
    ga_gb = np.einsum("maj,mbj->mab", gs, gs)
    fc_fd = np.einsum("mcj,mdj->mcd", f, f)
    gsg = np.einsum("maj,mjk,mbk->mab", gs, s, gs)
    h = np.empty((m, 3, 3, 3, 3))  # [triangle, a, c, b, d]
    h[:] = model.lam * ga_fc[:, :, :, None, None] * ga_fc[:, None, None, :, :]
    h += model.mu * ga_gb[:, :, None, :, None] * fc_fd[:, None, :, None, :]
    h += model.mu * ga_fc[:, :, None, None, :] * np.swapaxes(ga_fc, 1, 2)[:, None, :, :, None]
    for c in range(3):
        h[:, :, c, :, c] += gsg
    h *= model.volume[:, None, None, None, None]
    return h.reshape(m, 9, 9)


def membrane_hessian_blocks_directional(model: MembraneModel, x: np.ndarray) -> np.ndarray:
    """Per-triangle Hessian blocks as :func:`membrane_hessian_blocks`, the former (slower)
    way: the exact directional derivative of the gradient along each of the nine coordinates.
    An independent check of the closed form (tests). [N/m]
    """
    f, _, _, s = _kinematics(model, x)
    gs = model.grad_shape
    m = len(gs)
    h = np.empty((m, 9, 9))
    for a in range(3):
        for c in range(3):
            # dF = e_c ⊗ G_a
            df = np.zeros((m, 3, 2))
            df[:, c, :] = gs[:, a, :]
            ftdf = np.einsum("mci,mcj->mij", f, df)
            de = 0.5 * (ftdf + np.swapaxes(ftdf, 1, 2))
            dtr = de[:, 0, 0] + de[:, 1, 1]
            ds = 2.0 * model.mu * de
            ds[:, 0, 0] += model.lam * dtr
            ds[:, 1, 1] += model.lam * dtr
            dp = np.einsum("mci,mij->mcj", df, s) + np.einsum("mci,mij->mcj", f, ds)
            col = np.einsum("mcj,mbj->mbc", dp, gs) * model.volume[:, None, None]
            h[:, :, 3 * a + c] = col.reshape(m, 9)
    return h
