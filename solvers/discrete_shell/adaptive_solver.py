"""Registration of the ``adaptive-shell`` solver: the discrete shell on an adaptive mesh.

A separate registered solver rather than a ``discrete-shell`` variant because: (1) Table 1's
"adaptive" column is a property of a code (:class:`~physval_data.registry.SolverInfo`), and the
seed lists the adaptive code (Argus, Arcsim) and its fix ("Argus non-adaptive") as rows of
their own; (2) its resolution is a sizing tolerance, not ``mesh_x``, and the Richardson u_num
and the convergence study halve the solver's one resolution key; (3) a ``remesh`` variant in
``discrete-shell`` would add one more one-at-a-time sweep to that solver's report run, whose
time is already its bottleneck. The ``remesh=fixed`` variant is the non-adaptive fix, the same
code on the fixed regular mesh (identical to ``discrete-shell`` at ``mesh_x = sizing``).
"""

from __future__ import annotations

from physval_data.errors import UnknownSolverError
from physval_data.registry import SolverInfo, Variant

from .adaptive import OBSERVED_ORDER, REMESH_MODES, simulate_adaptive_plate_sweep
from .bending import BENDING_MODELS
from .solver import PlateStripSolver


class AdaptiveShellSolver(PlateStripSolver):
    """``adaptive-shell``: triangle-mesh plate (StVK membrane, hinge bending) with Arcsim-style
    curvature-driven refinement and coarsening between static solves
    (:func:`solvers.discrete_shell.adaptive.simulate_adaptive_plate`).

    ``sizing`` N sets the refine angle 1/N rad and edge lengths in [L/(2N), 4L/N];
    ``remesh=fixed`` is the non-adaptive fix on the regular mesh with N points along L.
    Cantilever strips only; elsewhere "not applicable" through ``protocols``.

    No order is observed: refining the sizing makes the hinge stiffer on the graded meshes
    (worst error against the elastica 0.29 / 0.39 / 0.37 at N = 5 / 10 / 20, the fixed mesh
    0.24 / 0.25 / 0.25; :mod:`solvers.discrete_shell.adaptive`); ``order = 1`` only sets the
    Richardson u_num. In the default report: the bundled campaign's default sweep with u_num's
    run takes 66 s of CPU (300 s wall at load 17 on the shared 2-core machine).
    """

    name = "adaptive-shell"
    protocols = ("cantilever",)
    variants = {
        "remesh": Variant("adaptive", values=("fixed",), choices=REMESH_MODES,
                          description="adaptive remeshing, or the fixed regular mesh (its fix)"),
        "sizing": Variant(10, values=(), description="sizing resolution N: refine angle 1/N"
                          " rad, edge lengths in [L/(2N), 4L/N]; the fixed mesh's mesh_x"),
        "bending": Variant("grinspun", choices=BENDING_MODELS, description="bending energy"),
        "width": Variant("seed", choices=("seed", "sample"),
                         description="plate width: seed (0.4125 L) or the sample's"),
    }
    info = SolverInfo(parameters="dimensional", time="static", adaptive=True,
                      reference="Narain et al. 2012 (Arcsim) adaptive remeshing on the"
                                " Grinspun et al. 2003 hinge",
                      seed_codes=(("Argus", {"remesh": "adaptive"}),
                                  ("Argus Non Adaptive", {"remesh": "fixed"})))
    resolution = "sizing"
    order = OBSERVED_ORDER
    convergence_resolutions = (5, 10, 20)

    def resolve_variant(self, given=None):
        """As the base class, plus the range of ``sizing`` (one line naming the variant)."""
        variant = super().resolve_variant(given)
        if variant["sizing"] <= 0:
            raise UnknownSolverError(
                f"variant sizing={variant['sizing']!r}: {self.name} needs a positive sizing"
                " (refine angle 1/sizing rad)")
        return variant

    def sweep(self, lengths, width, sample, variant):
        """The solutions of one sample's lengths (see :meth:`PlateStripSolver.sweep`)."""
        return simulate_adaptive_plate_sweep(
            lengths, width, float(sample["thickness"]), float(sample["density"]),
            float(sample["young_modulus"]), float(sample["poisson_ratio"]),
            sizing=int(variant["sizing"]), remesh_mode=variant["remesh"],
            bending=variant["bending"], gravity=float(sample["gravity"]))
