"""Built-in ``discrete-shell`` solver: a clamped triangle-mesh plate sagging under gravity.

StVK constant-strain membrane plus a hinge (dihedral-angle) or quadratic bending energy,
solved statically by Newton's method with load continuation. See :mod:`.solve`.
"""

from .bending import BENDING_MODELS
from .mesh import MESH_KINDS
from .solve import (
    DEFAULT_WIDTH_RATIO,
    ShellSolution,
    gravito_bending,
    simulate_cantilever_plate,
    simulate_cantilever_plate_sweep,
)

__all__ = [
    "BENDING_MODELS",
    "DEFAULT_WIDTH_RATIO",
    "MESH_KINDS",
    "ShellSolution",
    "gravito_bending",
    "simulate_cantilever_plate",
    "simulate_cantilever_plate_sweep",
]
