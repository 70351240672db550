"""Lateral-buckling threshold Γ*_c(w/L, ν) of the hinge shells (the seed's Fig. 14 study).

The plate of :mod:`solvers.discrete_shell.solve` (clamped on ``x = 0``, ghost row behind the
clamp) is loaded by its own weight *in its plane* (gravity along −y, the width vertical). The
planar equilibrium is found by Newton's method on the in-plane positions with the membrane
alone (every hinge angle is zero on a planar state, so the bending energy and its gradient
vanish there). Its stability is the algebraically smallest eigenvalue (dense) of the
out-of-plane (z) block of the constrained Hessian, membrane plus hinge bending (the z → −z
symmetry decouples it from the in-plane block). Γ*_c = ρ g h L³ / D is the root of that
eigenvalue in the load (geometric scan, then Brent), on a plate of thickness ``h = 1e-3 L``.
``discrete-shell`` offers the Lateral Buckling protocol through :func:`hinge_lateral_model`
and the shared :func:`solvers._plate_lateral.run_lateral`: the transition length per sample,
the tilt-0 shape per reading and the lateral displacement of every reading, along the tilt
path of :mod:`.lateral_tilt` (the 3D equilibrium with gravity turned by the clamp's tilt).

Measured (ν = 0.35, w/L = 0.2 / 0.4 / 0.59; fe-plate 16.15 / 19.17 / 22.27):

    bending            mesh        mesh_x 20             mesh_x 30
    grinspun           regular     70.1 / 75.8 / 82.3    71.0 / 77.3 / 84.0
    grinspun           irregular   69.1 / 77.1 / 86.9    78.8 / 78.1 / 89.9
    grinspun-heights   regular     23.4 / 25.3 / 27.4    23.7 / 25.8 / 28.0
    grinspun-heights   irregular   23.0 / 25.7 / 29.0    26.3 / 26.0 / 30.0
    arcsim             regular      5.8 /  6.3 /  6.9     5.9 /  6.4 /  7.0
    arcsim             irregular    5.8 /  6.4 /  7.2     6.6 /  6.5 /  7.5

(``linear`` equals ``grinspun`` at the planar state.) Eq. (1) with k_B = D/2 is about 4x too
high; the heights form, 3x softer, about 1.3–1.5x; Arcsim's, 12x softer, about 0.3x.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from physval_data.errors import ConvergenceError
from solvers._plate_lateral import LateralShellModel

from .bending import bending_hessian, hinge_model
from .lateral_tilt import hinge_tilted
from .membrane import membrane_energy, membrane_gradient, membrane_hessian_blocks, membrane_model
from .mesh import assemble_blocks, lumped_masses
from .solve import _build, newton_direction

THICKNESS_RATIO = 1e-3  # h / L of the plate whose threshold is computed [-]


def _planar(p, load: float, x0: np.ndarray, tol: float = 1e-9, max_iter: int = 50):
    """In-plane equilibrium under the in-plane weight ``load`` (membrane only)."""
    free = p.free[p.free % 3 != 2]
    x = x0.copy()

    def energy(y):
        return membrane_energy(p.membrane, y) + load * float(np.dot(p.weight, y[:, 1]))

    e = energy(x)
    for _ in range(max_iter):
        g = membrane_gradient(p.membrane, x)
        g[:, 1] += load * p.weight
        g = g.ravel()[free]
        h = assemble_blocks(p.membrane.triangles, membrane_hessian_blocks(p.membrane, x),
                            len(x))[free][:, free].tocsc()
        d, _, _ = newton_direction(h, g)
        if float(np.max(np.abs(d))) <= tol * p.length:  # converged: below the energy's round-off
            trial = x.copy().reshape(-1)
            trial[free] += d
            return trial.reshape(x.shape)
        allowance = 1e-12 * (abs(e) + load * float(np.dot(p.weight, np.abs(x[:, 1]))))
        alpha = 1.0
        while True:
            trial = x.copy().reshape(-1)
            trial[free] += alpha * d
            trial = trial.reshape(x.shape)
            et = energy(trial)
            if et <= e + 1e-4 * alpha * float(np.dot(g, d)) + allowance:
                break
            alpha *= 0.5
            if alpha < 1e-10:
                raise ConvergenceError("discrete-shell lateral: planar line search failed")
        x, e = trial, et
    raise ConvergenceError(f"discrete-shell lateral: planar Newton failed at load {load:g}")


def _out_of_plane_eigenvalue(p, x: np.ndarray) -> float:
    n = len(x)
    h = assemble_blocks(p.membrane.triangles, membrane_hessian_blocks(p.membrane, x), n)
    h = (h + bending_hessian(p.bending, x)).tocsr()
    z = p.free[p.free % 3 == 2]
    # the algebraically smallest eigenvalue (dense: the z block is small); shift-invert's
    # eigenvalue nearest zero can be another mode's
    return float(scipy.linalg.eigh(h[z][:, z].toarray(), eigvals_only=True,
                                   subset_by_index=[0, 0])[0])


def hinge_lateral_threshold(w_over_l: float, poisson_ratio: float, *, bending: str = "grinspun",
                            mesh: str = "regular", mesh_x: int = 30, seed: int = 0,
                            guess: float = 16.0, rtol: float = 1e-6,
                            across: int | None = None) -> float:
    """Γ*_c of the clamped hinge-shell plate under its own in-plane weight. [-]

    Parameters
    ----------
    w_over_l : float
        Width over length, in (0, 1]. [-]
    poisson_ratio : float
        ν, in (−1, 0.5). [-]
    bending : str
        Hinge energy (:data:`solvers.discrete_shell.bending.BENDING_MODELS`).
    mesh : str
        ``"regular"`` or ``"irregular"``.
    mesh_x : int
        Mesh points along L.
    seed : int
        Seed of the irregular mesh.
    guess : float
        A guess of Γ*_c; the scan starts at 0.8 times it (lowered while unstable). [-]
    rtol : float
        Relative tolerance of Brent on Γ*_c. [-]
    across : int, optional
        Mesh points across w (a mesh of fixed topology, for a threshold smooth in w/L).
    """
    if not 0.0 < w_over_l <= 1.0:
        raise ValueError(f"discrete-shell: w_over_l must be in (0, 1], got {w_over_l!r}")
    length, young, density = 1.0, 1e9, 1000.0
    thickness = THICKNESS_RATIO * length
    rigidity = young * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))
    width = w_over_l * length
    nominal = width if across is None else length * int(across) / int(mesh_x)
    gravity = rigidity / (density * thickness * length**3)  # the g that gives Γ = 1
    p = _build(length, nominal, thickness, density, young, poisson_ratio, mesh_x=mesh_x,
               bending=bending, mesh=mesh, gravity=gravity, seed=seed)
    if across is not None:  # that mesh (round(mesh_x w / L) = across) scaled to this width
        pm = replace(p.mesh, rest=p.mesh.rest * np.array([1.0, width / nominal, 1.0]))
        p = replace(p, mesh=pm,
                    membrane=membrane_model(pm.rest, pm.triangles, thickness, young,
                                            poisson_ratio),
                    bending=hinge_model(pm.rest, pm.triangles, pm.hinges, bending, rigidity),
                    weight=gravity * lumped_masses(pm.rest, pm.triangles, density * thickness))
    cache = {"load": 0.0, "x": p.mesh.rest.copy()}

    def stiffness(load: float) -> float:
        scale = load / cache["load"] if cache["load"] else 0.0
        x = _planar(p, load, p.mesh.rest + (cache["x"] - p.mesh.rest) * scale)
        cache.update(load=load, x=x)
        return _out_of_plane_eigenvalue(p, x)

    low = 0.8 * guess
    while stiffness(low) <= 0.0:
        low *= 0.7
        if low < 1e-3 * guess:
            raise ConvergenceError(f"discrete-shell lateral: unstable even at load {low:g}")
    for _ in range(60):
        high = 1.06 * low
        if stiffness(high) <= 0.0:
            return float(brentq(stiffness, low, high, rtol=rtol, xtol=1e-12))
        low = high
    raise ConvergenceError(f"discrete-shell lateral: no threshold below {low:g}")


ORDER = 1.0
"""Order assumed for the hinge threshold's u_num: the solver's cantilever order (the hinge
thresholds do not converge to the plate's, and not monotonically on irregular meshes)."""


def hinge_lateral_model(mesh_x: int, bending: str, mesh: str,
                        tilt_path: bool = True) -> LateralShellModel:
    """``discrete-shell`` on the Lateral Buckling protocol: the threshold and, with
    ``tilt_path``, the tilt path (:func:`.lateral_tilt.hinge_tilted`).

    Parameters
    ----------
    mesh_x : int
        Mesh points along L.
    bending : str
        Hinge energy.
    mesh : str
        ``"regular"`` or ``"irregular"``.
    tilt_path : bool
        Answer the tilted readings (else a threshold-only model: the caller marks them not
        applicable).
    """
    def threshold(w_over_l, nu, mesh_x, across, guess):
        return hinge_lateral_threshold(w_over_l, nu, bending=bending, mesh=mesh,
                                       mesh_x=mesh_x, guess=guess, across=across)

    def tilted(row, length, tilts):
        return hinge_tilted(row, length, tilts, bending=bending, mesh=mesh, mesh_x=mesh_x)

    return LateralShellModel(threshold, int(mesh_x), ORDER, tilted if tilt_path else None)


__all__ = ["ORDER", "THICKNESS_RATIO", "hinge_lateral_model", "hinge_lateral_threshold"]
