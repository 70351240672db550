"""physval solver ``kirchhoff-rod-3d``: the 3D reduced-coordinate rod on Bend-Twist and
Lateral Buckling (threshold protocols).

The model is the core's reference 3D rod
(:class:`physval_data.reference.rod3d_model.Rod3DReference`,
which documents the method); registering it here grades it like every other solver (a
self-consistency check on the reference's own discretisation and its u_num).
"""

from __future__ import annotations

from dataclasses import replace

from physval_data.reference.rod3d_model import Rod3DReference

__all__ = ["KirchhoffRod3DSolver"]


class KirchhoffRod3DSolver(Rod3DReference):
    """``kirchhoff-rod-3d``: the reference 3D Kirchhoff rod in reduced coordinates, registered
    as a solver."""

    info = replace(Rod3DReference.info, seed_codes=(("Super-Helix", {}),))
