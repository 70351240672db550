"""Built-in ``koiter-shell`` solver: the discrete Koiter shell of Chen et al. 2018.

StVK membrane from the discrete first fundamental form per face and bending from the discrete
second fundamental form per face with mid-edge normals (:mod:`.bending`), solved statically by
Newton's method (:mod:`.solve`). Reuses the mesh, membrane and predictor of
:mod:`solvers.discrete_shell`.
"""

from .bending import KoiterBending, face_energies, koiter_bending
from .solve import simulate_cantilever_koiter, simulate_cantilever_koiter_sweep

__all__ = ["KoiterBending", "face_energies", "koiter_bending", "simulate_cantilever_koiter",
           "simulate_cantilever_koiter_sweep"]
