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
    angles that the energy is minimised over (``normals=edge-director``, the default: Chen et
    al.'s extra degrees of freedom, LibShell's ``MidedgeAngleSinFormulation``) or averaged from
    the adjacent face normals (``normals=average``: an imposed twist costs 3.1x, so its
    lateral-buckling threshold is about √3 too high); static Newton with an exact sparse
    Hessian (analytic membrane, complex step of the hand-derived bending gradient), see
    :mod:`solvers.koiter_shell.solve`. The clamp prescribes the directors of its edge.
    ``width=seed`` simulates a cantilever plate of width 0.4125 L as the seed's meshes (Γ does
    not depend on w); ``width=sample`` each sample's own width (lateral buckling always uses
    the sample's plate, :mod:`solvers.koiter_shell.lateral_protocol`).

    The cantilever mesh is graded toward the clamp by Γ (:func:`.solve.clamp_grading`), so that
    the clamp layer of a hanging plate (length about L/√Γ) is resolved.

    Observed orders (regular mesh): the cantilever convergence table (``physval convergence
    cantilever``: Γ = 0.1–1000, ν = 0.4, the largest error of H/L and W/L against the exact
    elastica) 0.217, 0.046, 0.0054 at mesh_x 10, 20, 40: order 2.24, then 3.09 (on the uniform
    mesh the free end swung behind the clamp from Γ ≈ 240 at mesh_x 20); at ν = 0 2.2; the
    lateral-buckling threshold against fe-plate 1.9–2.1. ``order`` is 2.0, the smallest of
    them, for u_num.
    """

    name = "koiter-shell"
    protocols = ("cantilever", "lateral_buckling")
    variants = {
        "normals": Variant(NORMALS[0], values=NORMALS[1:], choices=NORMALS,
                           description="mid-edge normals: edge directors (Chen et al.'s"
                                       " per-edge angle unknowns) or face-normal averages"),
        "mesh": Variant("regular", values=("irregular",), choices=MESH_KINDS,
                        description="triangulation"),
        "mesh_x": Variant(20, values=(10, 40), description="mesh points along L (at least 3)"),
        "width": Variant("seed", choices=("seed", "sample"),
                         description="plate width: seed (0.4125 L) or the sample's"),
    }
    info = SolverInfo(parameters="dimensional", time="static", adaptive=False,
                      reference="Chen et al. 2018 discrete Koiter shell (LibShell's mid-edge"
                                " angle formulation: edge directors)",
                      seed_codes=(("LibShell", {}),))
    resolution = "mesh_x"
    order = 2.0
    in_report = False
    not_in_report_reason = ("its lateral-buckling sweep takes minutes: the bundled tilted-clamp"
                            " campaign 300 s of CPU (1005 s wall on the loaded 2-core machine)"
                            " before u_num's run (thin plates: Newton takes damped steps of"
                            " about h); the cantilever sweep fits (104.5 s of CPU plus 27.2 s"
                            " for u_num's mesh_x 10 run, measured under load); run it with"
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
