"""Registration of the ``koiter-shell`` solver with physval."""

from __future__ import annotations

from physval_data.registry import SolverInfo, Variant
from solvers.discrete_shell.mesh import MESH_KINDS
from solvers.discrete_shell.solver import PlateStripSolver

from .bending import NORMALS
from .solve import simulate_cantilever_koiter_sweep


class KoiterShellSolver(PlateStripSolver):
    """``koiter-shell``: the discrete Koiter shell of seed eqs. (4)–(6) (Chen et al. 2018).

    StVK membrane from the discrete first fundamental form per face plus bending from the
    discrete second fundamental form per face, with mid-edge normals from per-edge director
    angles that the energy is minimised over, measured by their tangent
    (``normals=edge-director-tan``, the default: Chen et al.'s extra degrees of freedom,
    LibShell's ``MidedgeAngleTanFormulation``), by their sine (``normals=edge-director``,
    ``MidedgeAngleSinFormulation``: a coarse clamp layer of a heavy plate folds, see
    :mod:`solvers.koiter_shell.bending`) or averaged from the adjacent face normals
    (``normals=average``: an imposed twist costs 3.1x, so its lateral-buckling threshold is
    about √3 too high); static Newton with an exact sparse Hessian (analytic membrane, complex
    step of the hand-derived bending gradient; compiled kernels with numba), see
    :mod:`solvers.koiter_shell.solve`. The clamp prescribes the directors of its edge.
    ``width=seed`` simulates a cantilever plate of width 0.4125 L as the seed's meshes (Γ does
    not depend on w); ``width=sample`` each sample's own width (lateral buckling always uses
    the sample's plate, :mod:`solvers.koiter_shell.lateral_protocol`).

    The cantilever mesh is graded toward the clamp by Γ (:func:`.solve.clamp_grading`), so that
    the clamp layer of a hanging plate (length about L/√Γ) is resolved.

    Default resolution mesh_x 30 (session 9; 20 before): the lateral-buckling threshold is then
    within 3 % of fe-plate at w/L 0.2, 0.4, 0.59 (−2.8, −1.9, −1.5 %; −6.4 to −3.5 % at 20).

    Observed orders (regular mesh, tangent measure): the cantilever convergence table
    (``physval convergence cantilever``: Γ = 0.1–1000, ν = 0.4, the largest error of H/L and
    W/L against the exact elastica) 0.0220, 0.0094, 0.0062, 0.0048 at mesh_x 10, 20, 30, 40:
    order 1.23, 1.02, 0.92. At ν = 0.4 the free boundary edges' directors let the boundary row
    of faces bend anticlastically, softer than the rod by O(spacing), so against the rod the
    order is 1; at ν = 0 (plate ≡ rod) it is 2.2 (tested). The lateral-buckling threshold
    against fe-plate: 1.9–2.1 (:data:`.lateral_protocol.ORDER`). ``order`` is 1.0, the
    smallest, for the cantilever's u_num. With the sine measure the same table read 0.217,
    0.046, 0.0054 at mesh_x 10, 20, 40: its coarse clamp layers folded at large Γ.
    """

    name = "koiter-shell"
    protocols = ("cantilever", "lateral_buckling")
    variants = {
        "normals": Variant(NORMALS[0], values=NORMALS[1:], choices=NORMALS,
                           description="mid-edge normals: edge directors (Chen et al.'s"
                                       " per-edge angle unknowns) or face-normal averages"),
        "mesh": Variant("regular", values=("irregular",), choices=MESH_KINDS,
                        description="triangulation"),
        "mesh_x": Variant(30, values=(20, 40), description="mesh points along L (at least 3)"),
        "width": Variant("seed", choices=("seed", "sample"),
                         description="plate width: seed (0.4125 L) or the sample's"),
    }
    info = SolverInfo(parameters="dimensional", time="static", adaptive=False,
                      reference="Chen et al. 2018 discrete Koiter shell (LibShell's mid-edge"
                                " angle tangent formulation: edge directors)",
                      seed_codes=(("LibShell", {}),))
    resolution = "mesh_x"
    order = 1.0
    in_report = False
    not_in_report_reason = ("its lateral-buckling sweep takes minutes: the bundled tilted-clamp"
                            " campaign at the default mesh_x 30, with u_num's mesh_x 15 run,"
                            " 435 s of CPU with the compiled kernels (measured beside the test"
                            " suite; 130 s at mesh_x 20); the cantilever sweep fits (39.9 s of"
                            " CPU plus 9.7 s for u_num's run); run it with"
                            " 'physval report --include koiter-shell'")

    def resolve_variant(self, given=None):
        """As the base class, plus the range of ``mesh_x`` (one line naming the variant)."""
        variant = super().resolve_variant(given)
        if variant["mesh_x"] < 3:
            from physval_data.errors import UnknownSolverError

            raise UnknownSolverError(
                f"variant mesh_x={variant['mesh_x']!r}: koiter-shell needs at least 3")
        return variant

    def run(self, protocol: str, inputs, **variant):
        """Cantilever: :meth:`PlateStripSolver.run`; lateral buckling:
        :func:`solvers.koiter_shell.lateral_protocol.run_lateral`."""
        if protocol != "lateral_buckling":
            return super().run(protocol, inputs, **variant)
        from solvers._plate_lateral import run_lateral

        from .lateral_protocol import koiter_lateral_model

        variant = self.resolve_variant(variant)
        applicable = self.applicable(protocol, inputs).to_numpy()
        model = koiter_lateral_model(int(variant["mesh_x"]), str(variant["mesh"]),
                                     str(variant["normals"]))
        return run_lateral(inputs, applicable, variant, self.name, model)

    def sweep(self, lengths, width, sample, variant):
        """The solutions of one sample's lengths (see :meth:`PlateStripSolver.sweep`)."""
        return simulate_cantilever_koiter_sweep(
            lengths, width, float(sample["thickness"]), float(sample["density"]),
            float(sample["young_modulus"]), float(sample["poisson_ratio"]),
            mesh_x=int(variant["mesh_x"]), mesh=variant["mesh"], normals=variant["normals"],
            gravity=float(sample["gravity"]))
