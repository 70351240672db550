"""``koiter-shell`` on the Lateral Buckling protocol: its threshold and its tilt path.

The protocol's shared part (transition length, its bands, the dataset) is
:mod:`solvers._plate_lateral`, which ``discrete-shell`` uses too; this module gives it the
Koiter plate (:func:`koiter_lateral_model`): Γ*_c from :func:`.lateral.lateral_threshold` and
the lateral displacements from :func:`.lateral.tilted_clamp_sweep` (tilts from the largest
down to 0, each solve started from the previous one) or, for a length read at tilt 0 only,
:func:`.lateral.untilted_state` (the planar equilibrium, or past the threshold the buckled one).
"""

from __future__ import annotations

import numpy as np

from solvers._plate_lateral import LateralShellModel

ORDER = 2.0
"""Observed order of the threshold under mesh refinement (regular mesh, edge directors:
1.9–2.1)."""


def koiter_lateral_model(mesh_x: int, mesh: str, normals: str) -> LateralShellModel:
    """The ``koiter-shell`` plate: its threshold and its tilt path (see the module)."""
    from solvers.discrete_shell.solve import gravito_bending

    from .lateral import lateral_threshold, tilted_clamp_sweep, untilted_state
    from .solve import _build

    def threshold(w_over_l, nu, mesh_x, across, guess):
        return lateral_threshold(w_over_l, nu, mesh_x=mesh_x, mesh=mesh, normals=normals,
                                 across=across, guess=guess)

    def tilted(row, length, tilts):
        args = (length, float(row["width"]), float(row["thickness"]), float(row["density"]),
                float(row["young_modulus"]), float(row["poisson_ratio"]))
        problem = _build(*args, mesh_x=mesh_x, mesh=mesh, gravity=float(row["gravity"]),
                         seed=0, normals=normals)
        if tilts[0] > 0.0:
            gamma = gravito_bending(*args[:1], *args[2:], float(row["gravity"]))
            values = tilted_clamp_sweep(problem, gamma, tilts)
            return np.where(tilts == 0.0, np.abs(values), values)
        value, _ = untilted_state(problem)
        return np.full(len(tilts), abs(value))

    return LateralShellModel(threshold, int(mesh_x), ORDER, tilted)
