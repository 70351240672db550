"""Built-in ``projective-dynamics-plate``: Bouaziz et al. 2014's local/global solver on a
triangle-mesh plate (:mod:`solvers.pd_plate`), on the cantilever (:mod:`solvers.pd_plate_relax`)
and on lateral buckling (:mod:`solvers.pd_plate_lateral`).

A separate solver rather than a variant of ``projective-dynamics``: its variants (mesh, mesh
points) and protocols are not the rod's, and the registry gives each solver one variant table.

Measured (``benchmarks/bench_projective_dynamics.py --plate`` reprints these; regular mesh,
quasi-static, residual ``max |∇E − f| / max |f| < 1e−5``)
------------------------------------------------------------------------------------------------
See the module docstring of :mod:`solvers.pd_plate_relax` and the README's solver section for
the tables (iterations needed, small-Γ factor, convergence under refinement, lateral
thresholds).
"""

from __future__ import annotations

import math

from physval_data.errors import UnknownSolverError
from physval_data.registry import SolverInfo, Variant
from solvers.discrete_shell.mesh import MESH_KINDS
from solvers.discrete_shell.solver import PlateStripSolver
from solvers.pd_plate_relax import cantilever_plate

MAX_ITERATIONS = 40000
"""Local/global iterations (all steps) before a point is flagged unconverged. [-]"""


class ProjectiveDynamicsPlateSolver(PlateStripSolver):
    """``projective-dynamics-plate``: PD on a clamped triangle-mesh plate — triangle strain
    constraints projected onto rotations (a ν = 0 membrane, softened) and Bergou et al.'s
    quadratic cotangent bending (flat rest: linear), one prefactorised global matrix per case,
    local steps vectorised; implicit Euler with ``iterations`` local/global iterations per step
    or its quasi-static limit (``time_step=inf``, the default). A point whose residual of the
    full nonlinear equations stays above 1e−5 after ``MAX_ITERATIONS`` iterations is flagged
    unconverged. Lateral buckling: threshold from the growth of a lateral perturbation under
    the iteration (:mod:`solvers.pd_plate_lateral`).
    """

    name = "projective-dynamics-plate"
    protocols = ("cantilever", "lateral_buckling")
    variants = {
        "mesh_x": Variant(20, values=(10, 40), description="mesh points along L (at least 3)"),
        "mesh": Variant("regular", values=("irregular",), choices=MESH_KINDS,
                        description="triangulation"),
        "iterations": Variant(50, values=(10,),
                              description="local/global iterations per time step"),
        "time_step": Variant(math.inf, values=(1.0,),
                             description="time step in units of the strip's 1/omega (inf:"
                                         " quasi-static)"),
        "width": Variant("seed", choices=("seed", "sample"),
                         description="plate width: seed (0.4125 L) or the sample's"),
    }
    info = SolverInfo(parameters="dimensional", time="dynamic", adaptive=False,
                      reference="Bouaziz et al. 2014 (Projective Dynamics), triangle plate")
    resolution = "mesh_x"
    order = 1.0
    in_report = False
    not_in_report_reason = (
        "its sweeps take minutes on the 2-core machine: thousands of local/global iterations"
        " per point (up to 20000 at Gamma = 1000) to bring the residual below 1e-5")

    def resolve_variant(self, given=None):
        """As the base class, then range checks naming the variant (one line)."""
        variant = super().resolve_variant(given)
        if variant["mesh_x"] < 3:
            raise UnknownSolverError(
                f"variant mesh_x={variant['mesh_x']!r}: {self.name} needs at least 3")
        if variant["iterations"] < 1:
            raise UnknownSolverError(
                f"variant iterations={variant['iterations']!r}: must be at least 1")
        if not variant["time_step"] > 0 or math.isnan(variant["time_step"]):
            raise UnknownSolverError(
                f"variant time_step={variant['time_step']!r}: must be positive (inf:"
                " quasi-static)")
        return variant

    def run(self, protocol: str, inputs, **variant):
        """Cantilever: :meth:`PlateStripSolver.run`; lateral buckling:
        :func:`solvers.pd_plate_lateral.run_lateral`."""
        if protocol != "lateral_buckling":
            return super().run(protocol, inputs, **variant)
        from solvers.pd_plate_lateral import run_lateral

        variant = self.resolve_variant(variant)
        applicable = self.applicable(protocol, inputs).to_numpy()
        return run_lateral(inputs, applicable, variant, self.name)

    def sweep(self, lengths, width, sample, variant):
        """One sample's cantilevers (each from the flat plate)."""
        widths = [width] * len(lengths) if not hasattr(width, "__len__") else list(width)
        iterations = int(variant["iterations"])
        return [cantilever_plate(
            float(length), float(w), float(sample["thickness"]), float(sample["density"]),
            float(sample["young_modulus"]), float(sample["poisson_ratio"]),
            mesh_x=int(variant["mesh_x"]), iterations=iterations,
            time_step=float(variant["time_step"]),
            max_steps=max(1, MAX_ITERATIONS // iterations), mesh=variant["mesh"],
            gravity=float(sample["gravity"])) for length, w in zip(lengths, widths, strict=True)]
