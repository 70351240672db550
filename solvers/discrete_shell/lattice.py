"""Hinge bending energies on periodic lattices bent into a cylinder (the hinge finding).

A periodic lattice carries a small quadratic height field
``z = ½ (κxx x² + 2 κxy x y + κyy y²)``. Every hinge of one edge type then has the same
dihedral angle to first order in κ, so the energy per unit area is a sum over the three edge
types of one cell. :func:`energy_density` evaluates it with the solver's own
:func:`~solvers.discrete_shell.bending.hinge_model` and
:func:`~solvers.discrete_shell.bending.bending_energy`. The *factor* is that density over
the continuum cylinder energy ``½ D κ²``.

The closed forms for eq. (1) with k_B = D/2 (``grinspun``), checked in the tests:

- **Imposed cylinder.** The factor is 3 on the equilateral lattice, in every orientation. On
  the right-triangle lattice (square cells cut by one diagonal) it is 3 along the cell axes and
  along the diagonals, and it ranges from 2.25 to 9 in other orientations: that lattice is
  anisotropic.
- **Relaxed (free) strip.** The factor is the minimum over κxy and κyy at fixed κxx. These two
  lattices have one vertex per cell, so no vertex can move off the smooth field. It is
  2.4 on right triangles, reached at κyy = −κxy = κxx/5, and 8/3 on equilateral triangles,
  reached at κyy = κxx/3.

The solver's own ``regular`` mesh (:func:`~solvers.discrete_shell.mesh.plate_mesh`, square
cells with alternating diagonals) has two kinds of vertex. Its 2 × 2 supercell lets the
vertices move off the smooth field, relative to each other. :func:`solver_mesh_factors`
measures it in the bulk of a mesh:

- 3 for an affine imposed cylinder;
- 2.5 for an imposed cylinder once the vertices relax;
- 2.4 for a relaxed strip.

``grinspun-heights`` has the coefficient L/((h1 + h2)/2) = L²/A. That is ⅓ of eq. (1), so
its factors are 1 (imposed), 0.8 (relaxed, right triangles) and 8/9 (relaxed, equilateral).
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from .bending import bending_energy, dihedral_angles, hinge_model
from .mesh import plate_mesh

__all__ = ["LATTICES", "cylinder_factor", "energy_density", "relaxed_factor",
           "solver_mesh_factors"]

LATTICES = ("right", "equilateral")


def _cell_hinges(lattice: str, spacing: float) -> tuple[list[np.ndarray], float]:
    """The three hinges ``(x0, x1, x2, x3)`` (2D) of one periodic cell, and the cell's area."""
    a = spacing
    if lattice == "right":  # square cells, diagonal (0, 0)-(a, a)
        pts = [[(0, 0), (1, 0), (1, 1), (0, -1)],   # horizontal edge
               [(0, 0), (0, 1), (-1, 0), (1, 1)],   # vertical edge
               [(0, 0), (1, 1), (0, 1), (1, 0)]]    # diagonal
        return [a * np.asarray(p, float) for p in pts], a * a
    if lattice == "equilateral":
        u, v = np.array([a, 0.0]), np.array([0.5 * a, 0.5 * np.sqrt(3.0) * a])
        o = np.zeros(2)
        hinges = [np.array(h) for h in ((o, u, v, u - v), (o, v, v - u, u), (u, v, o, u + v))]
        return hinges, 0.5 * np.sqrt(3.0) * a * a
    raise ValueError(f"lattice must be one of {LATTICES}, got {lattice!r}")


def energy_density(lattice: str, curvature: tuple[float, float, float], bending: str = "grinspun",
                   angle: float = 0.0, spacing: float = 1e-2, rigidity: float = 1.0) -> float:
    """Hinge bending energy per unit area of a periodic lattice under a quadratic height field.

    Parameters
    ----------
    lattice : str
        ``"right"`` or ``"equilateral"``.
    curvature : tuple of float
        (κxx, κxy, κyy) of the height field. [1/m]
    bending : str
        A hinge model of :data:`solvers.discrete_shell.bending.BENDING_MODELS`.
    angle : float
        Rotation of the lattice relative to the curvature axes. [rad]
    spacing : float
        Edge length of the lattice. [m]
    rigidity : float
        Plate rigidity D. [N·m]

    Returns
    -------
    float
        Energy per area. [J/m²]
    """
    hinges, area = _cell_hinges(lattice, spacing)
    kxx, kxy, kyy = curvature
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    triangles = np.array([[0, 1, 2], [1, 0, 3]])
    total = 0.0
    for hinge in hinges:
        p = hinge @ rot.T
        z = 0.5 * (kxx * p[:, 0] ** 2 + 2.0 * kxy * p[:, 0] * p[:, 1] + kyy * p[:, 1] ** 2)
        rest = np.column_stack([p, np.zeros(4)])
        model = hinge_model(rest, triangles, np.array([[0, 1, 2, 3]]), bending, rigidity)
        total += bending_energy(model, np.column_stack([p, z]))
    return total / area


def cylinder_factor(lattice: str, bending: str = "grinspun", angle: float = 0.0,
                    curvature: float = 1e-3) -> float:
    """Imposed cylinder (κxx = κ, κxy = κyy = 0): energy density over ½ D κ². [-]

    Parameters
    ----------
    lattice, bending, angle
        As in :func:`energy_density`.
    curvature : float
        κ. Keep κ · spacing small: the factor is exact to first order. [1/m]
    """
    return energy_density(lattice, (curvature, 0.0, 0.0), bending, angle) / (0.5 * curvature**2)


def relaxed_factor(lattice: str, bending: str = "grinspun",
                   curvature: float = 1e-3) -> tuple[float, float, float]:
    """Free strip: the minimum over κxy and κyy at fixed κxx = κ, over ½ D κ².

    Returns
    -------
    (float, float, float)
        The factor [-], and κxy/κ and κyy/κ at the minimum [-].
    """
    def factor(p):
        return energy_density(lattice, (curvature, p[0] * curvature, p[1] * curvature),
                              bending) / (0.5 * curvature**2)
    # the density is a quadratic form in (κxy, κyy): Nelder–Mead finds its minimum to 1e-10
    res = scipy.optimize.minimize(factor, [0.0, 0.0], method="Nelder-Mead",
                                  options={"xatol": 1e-10, "fatol": 1e-13, "maxiter": 4000})
    return float(res.fun), float(res.x[0]), float(res.x[1])


def solver_mesh_factors(bending: str = "grinspun", cells: int = 20,
                        curvature: float = 1e-3) -> dict[str, float]:
    """Cylinder factors of the solver's ``regular`` mesh, with the vertices free to relax.

    The mesh is a square plate of ``cells`` square cells per side, built by
    :func:`~solvers.discrete_shell.mesh.plate_mesh`. The energy is counted on the hinges whose
    edge midpoint lies in a central window of 8 × 8 cells, which is a whole number of 2 × 2
    supercells. The height field is
    ``½ (κxx x² + 2 κxy x y + κyy y²) + δ_s``, where δ_s is a constant offset of each of the
    four vertex classes (i mod 2, j mod 2) of the supercell. The hinge angles are linear in
    (κxy, κyy, δ) to first order, so every minimum is a weighted linear least-squares problem.

    Parameters
    ----------
    bending : str
        A hinge model of :data:`solvers.discrete_shell.bending.BENDING_MODELS`.
    cells : int
        Cells per side of the mesh (even, at least 12).
    curvature : float
        κxx. [1/m]

    Returns
    -------
    dict
        The factors over ½ D κ² [-]. ``"imposed"``: κxy = κyy = δ = 0. ``"imposed_relaxed"``:
        κxy = κyy = 0, δ free. ``"relaxed"``: κxy, κyy and δ free.
    """
    if cells < 12 or cells % 2:
        raise ValueError(f"cells must be even and >= 12, got {cells}")
    mesh = plate_mesh(1.0, 1.0, cells + 1, "regular")
    rest = mesh.rest
    model = hinge_model(rest, mesh.triangles, mesh.hinges, bending, 1.0)
    a = mesh.dx
    mid = 0.5 * (rest[mesh.hinges[:, 0], :2] + rest[mesh.hinges[:, 1], :2])
    lo_x, lo_y = a * (cells // 2 - 4), -4 * a
    window = ((mid[:, 0] > lo_x + 1e-9 * a) & (mid[:, 0] <= lo_x + 8 * a + 1e-9 * a)
              & (mid[:, 1] > lo_y + 1e-9 * a) & (mid[:, 1] <= lo_y + 8 * a + 1e-9 * a))
    area = (8 * a) ** 2
    i = np.round(rest[:, 0] / a).astype(int)
    j = np.round((rest[:, 1] + 0.5) / a).astype(int)
    vertex_class = 2 * (i % 2) + (j % 2)
    x, y = rest[:, 0], rest[:, 1]
    # heights per unit parameter: κxx (fixed), κxy, κyy, δ1, δ2, δ3 (δ0 = 0: a translation)
    fields = [0.5 * x**2, x * y, 0.5 * y**2] + [(vertex_class == c) * a**2 for c in (1, 2, 3)]

    def angles(z):
        shape = rest.copy()
        shape[:, 2] = curvature * z
        return (dihedral_angles(shape, mesh.hinges) - model.theta_rest)[window]

    columns = np.column_stack([angles(f) for f in fields])
    weight = np.sqrt(model.coef[window])
    target = weight * columns[:, 0]

    def minimum(free):
        if not free:
            value = float(target @ target)
        else:
            design = weight[:, None] * columns[:, free]
            coef, *_ = np.linalg.lstsq(design, -target, rcond=None)
            res = target + design @ coef
            value = float(res @ res)
        return value / area / (0.5 * curvature**2)

    return {"imposed": minimum([]), "imposed_relaxed": minimum([3, 4, 5]),
            "relaxed": minimum([1, 2, 3, 4, 5])}
