"""Built-in ``projective-dynamics-plate``: Bouaziz et al. 2014's local/global solver on a
triangle-mesh plate (:mod:`solvers.pd_plate`), on the cantilever (:mod:`solvers.pd_plate_relax`)
and on lateral buckling (:mod:`solvers.pd_plate_lateral`).

A separate solver rather than a variant of ``projective-dynamics``: its variants (mesh, mesh
points) and protocols are not the rod's, and the registry gives each solver one variant table.

Measured (``benchmarks/bench_projective_dynamics.py --plate`` reprints these; regular mesh,
w/L = 0.4125, quasi-static, residual ``max |∇E − f| / max |f| < 1e−5``; 2-core machine at load
average 12, so seconds are upper bounds; seconds of the numpy path — the compiled kernels of
:mod:`solvers._pd_plate_kernels` take the same iterations in about a tenth of the time)
------------------------------------------------------------------------------------------------
**Iterations needed** (local/global iterations to the residual test; seconds; largest strain):

======  ===================  ===================  ===================  ====================
mesh_x  Γ = 1                Γ = 10               Γ = 100              Γ = 1000
======  ===================  ===================  ===================  ====================
10      750 (1.0 s, 1.1e−3)  3150 (1.4 s, 8.2e−3) 6450 (3.3 s, 1.5e−2) 16450 (7.8 s, 9.4e−3)
20      750 (0.8 s, 9.6e−4)  3250 (3.7 s, 1.1e−2) 6800 (7.9 s, 1.3e−2) 17500 (23 s, 1.3e−2)
40      750 (3.5 s, 8.9e−4)  3400 (15 s, 1.1e−2)  7100 (30 s, 1.5e−2)  16800 (93 s, 1.5e−2)
======  ===================  ===================  ===================  ====================

The count grows with Γ (the membrane weight Y_pd grows with Γ, and the global matrix treats
every bending mode as if it stretched the membrane), not with the mesh. Implicit Euler with a
fixed count per step (h = T, Γ = 10, mesh_x = 10): 10, 50 and 200 iterations per step never
meet the residual test within 40000 iterations (residual 15, 0.69, 7.1e−3: flagged); 1000 per
step does after 31 steps (the quasi-static H to 3e−6).

**Small Γ** (linear limit, direct solve of the same energy): H/L = c Γ/8 with c = 1.557, 1.379,
1.303 at mesh_x = 10, 20, 40 (first order, extrapolated c ≈ 1.25): the relaxed quadratic hinge
energy is 20 % softer than a plate strip of rigidity D w (the missing boundary hinges and the
anticlastic relaxation a hinge energy allows), and it has no Poisson ratio.

**Convergence under refinement** (H/L at mesh_x = 10, 20, 40; observed order of successive
differences): Γ = 1: 0.18959, 0.16874, 0.15979 (1.22); Γ = 10: 0.81709, 0.78351, 0.76681 (1.01);
Γ = 100: 0.98748, 0.96848, 0.95823 (0.89); Γ = 1000: 1.00452, 1.00260, 0.99722 (−1.5: the soft
membrane's stretch, H/L > 1). ``order = 1``. Against the elastica the limit is c's, not the
master curve (0.12347, 0.70020, 0.93752, 0.98114).

**Linearised bending at large Γ**: H/L minus the elastica at Γ c (the elastica of the PD
plate's own small-Γ rigidity): mesh_x = 40: +2.2e−4, +7.2e−3, +1.2e−2, +1.4e−2 at Γ = 1, 10,
100, 1000 (mesh_x = 20: +3.2e−4, +1.3e−2, +2.1e−2, +1.9e−2): the excess grows with Γ by 60×
from Γ = 1 to 100 and falls under refinement by about 1.7× per doubling at Γ ≤ 100; at Γ = 1000
the stretch (strain 1.5e−2) dominates. The bending part (|K q| = 2|e| sin(θ/2) instead of
|e| θ) and the stretch were not separated.

**Lateral buckling** (:mod:`solvers.pd_plate_lateral`): Γ*_c at w/L = 0.4: 25.01, 26.34, 27.26
at mesh_x = 10, 20, 40 (6, 12, 45 s; observed order 0.5, slow: the torsion of the hinge energy
on a few triangles across); narrow strip (w/L = 0.1, mesh_x = 20) 24.77 against this energy's
12.854 √(B C)/(D w) = 23.78 (B/(D w) = 0.581, C/(D w) = 5.89: a hinge energy's torsion is 3×
a ν = 0 plate's 2 D w), so the threshold is about 1.8× the plate's 13.73 (ν = 0.35).
Brute-force growth of a perturbation is not usable: at w/L = 0.1 the growth rate of max |z|
per iteration changes sign at Γ* ≈ 11 after 4000 iterations and ≈ 15 after 16000 (rates of
order 1e−5; true threshold 24.77).

**Bundled campaigns, default variant** (``benchmarks/bench_default_sweeps.py``, CPU seconds,
2026-12-24, four runs at load average 2–3, the spread is the shared machine's; numba cache
warm — the kernels' first compilation costs about 10 s of CPU once, loading them from the
cache 0.4 s): cantilever (``synthetic-pet-acetate-vps``,
Richardson half-resolution run included) 7.4–12.8 s with the kernels against 135–227 s on the
numpy path, 30/30 strips converged (the 10 circular-rod points are not applicable), grade
**refine** (u_num 93 % of u_val², median): the plate sags 30 % more than the elastica at small
Γ and its own u_num is large; lateral buckling (``synthetic-tilted-clamp-seed-plates``)
54–80 s with the kernels against 976 s on the numpy path, 45/48 points (the
same three flagged as at ``mesh_x=10``), predicted transition length 0.233 m (u_num 0.014 m;
Γ*_c 26.2–28.7 over the lengths), grade **refine** (u_num 72 % of u_val², median). Against
the numpy path's sweeps the kernels change the results by round-off only: max |ΔH/L| 9.6e−13,
|ΔW/L| 7.2e−13, |ΔΓ*_c| 5.7e−10, |Δ lateral/L| 7.1e−12; the same points converge and the
same three are flagged, with the same messages (single points at Γ = 1, 10, 100, 1000: the same
iteration counts, 750 to 17500).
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
    local steps vectorised (compiled with numba, :mod:`solvers._pd_plate_kernels`); implicit
    Euler with ``iterations`` local/global iterations per step or its quasi-static limit
    (``time_step=inf``, the default). A point whose residual of the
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
                      reference="Bouaziz et al. 2014 (Projective Dynamics), triangle plate",
                      seed_codes=(("Projective Dynamics", {}),))
    resolution = "mesh_x"
    order = 1.0
    convergence_resolutions = (10, 20, 40)
    """The report's cantilever study (measured 2026-12-24 with the kernels, 14.3 s of CPU):
    max error against the elastica master curve 0.145, 0.104, 0.085 at mesh_x = 10, 20, 40
    (observed order 0.48, then 0.29): the plate converges at first order to its own limit,
    about 25 % softer than a plate strip at small Γ (module docstring), not to the elastica."""
    ignored_variants = {"lateral_buckling": ("time_step",)}
    """The lateral threshold is an eigen-analysis of the iteration and the tilted readings are
    relaxed quasi-statically: no time step enters."""
    report_variants = "default"
    not_in_report_reason = (
        "the default report runs its default variant only: with the numba kernels its bundled"
        " sweeps take 7-13 s of CPU on the cantilever (Richardson half-resolution run"
        " included) and 54-80 s on lateral buckling (2026-12-24,"
        " benchmarks/bench_default_sweeps.py), within the 2-minute budget; its other"
        " one-at-a-time variants (mesh_x 10 and 40, the irregular mesh, 10 iterations per"
        " step, implicit Euler; not timed: mesh_x = 40 has four times the vertices and twice"
        " the bandwidth of the default's global matrix) run with"
        " --include projective-dynamics-plate;"
        " without numba (PHYSVAL_NUMBA=0) the default sweeps take 135-227 s and"
        " 976 s respectively")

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
        if variant["time_step"] != self.variants["time_step"].default:
            raise UnknownSolverError(
                f"variant time_step={variant['time_step']!r}: {self.name} on lateral_buckling"
                " is quasi-static (threshold by eigen-analysis, tilts relaxed with h = inf)")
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
