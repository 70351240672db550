"""Registration of the ``discrete-shell`` solver with physval."""

from __future__ import annotations

import numpy as np

from physval_data.protocols.cantilever import reduce as _cantilever
from physval_data.registry import Solver, SolverInfo, Variant
from solvers._sweep import run_by_sample

from .bending import BENDING_MODELS
from .mesh import MESH_KINDS
from .solve import DEFAULT_WIDTH_RATIO, simulate_cantilever_plate_sweep


class PlateStripSolver(Solver):
    """Base of the triangle-mesh plate solvers (``discrete-shell``, ``koiter-shell``): strips
    only, each sample's lengths solved by one warm-started sweep (:meth:`sweep`), with the
    plate width of the ``width`` variant (``seed``: 0.4125 L; ``sample``: its own)."""

    def sweep(self, lengths, width, sample, variant) -> list:
        """Solve one sample: ``lengths`` [m], ``width`` [m] (scalar or per length), the
        sample's first input row, the resolved variant; a list of ShellSolution."""
        raise NotImplementedError

    def applicable(self, protocol: str, inputs):
        """Strips only: a circular rod is not a plate."""
        return inputs["cross_section"] == "rectangle"

    def run(self, protocol: str, inputs, **variant):
        variant = self.resolve_variant(variant)
        applicable = self.applicable(protocol, inputs)
        if not applicable.all():
            full = inputs
            inputs = inputs[applicable]

        def solve_sample(rows):
            first = rows.iloc[0]
            lengths = rows["length"].to_numpy()
            width = (DEFAULT_WIDTH_RATIO * lengths if variant["width"] == "seed"
                     else float(first["width"]))
            return [(s.H, s.W) for s in self.sweep(lengths, width, first, variant)]

        H, W, ok, messages = run_by_sample(inputs, solve_sample)
        if not applicable.all():
            H, W, ok = (_cantilever.expand(applicable, x, fill) for x, fill in
                        ((H, np.nan), (W, np.nan), (ok, False)))
            inputs = full
        return _cantilever.simulated_dataset(inputs, H, W, ok, self.name, variant, messages,
                                             applicable=applicable.to_numpy())


class DiscreteShellSolver(PlateStripSolver):
    """``discrete-shell``: triangle-mesh plate, StVK membrane, hinge or quadratic bending,
    static Newton with a sparse Hessian (:func:`simulate_cantilever_plate`).

    Bending variants: ``grinspun`` k_B (3 L²/A)(θ − θ̄)², k_B = D/2 (the supplementary's
    eq. (1)); ``grinspun-heights`` the same with its "equivalent" coefficient L/((h1+h2)/2)
    = L²/A, which is in fact 3 times smaller; ``arcsim`` Arcsim's (k_E/2)(L²/(4A))(θ − θ̄)² fed
    with k_E = D; ``arcsim-fixed`` Grinspun's energy in the Arcsim pipeline (current edge length
    in the coefficient); ``linear`` the quadratic isometric bending of Bergou et al. 2006.
    ``width=seed`` simulates a plate of width 0.4125 L as the seed's meshes (Γ does not depend
    on w); ``width=sample`` uses each sample's own width.

    Lateral buckling (the seed's Fig. 14 comparison): the threshold and the tilted clamp, on
    the sample's own plate (:func:`solvers.discrete_shell.lateral.hinge_lateral_model` through
    the shared :func:`solvers._plate_lateral.run_lateral`, as ``koiter-shell``). With
    ``tilt_path=on`` every reading of a strip, the tilted ones along the tilt path of
    :mod:`solvers.discrete_shell.lateral_tilt`; with ``tilt_path=off`` (the default) the
    threshold and the tilt-0 readings only, the tilted readings not applicable. The path costs
    about 3x the threshold-only sweep (76.7 against 25.2 s of CPU for the default on the bundled
    campaign; 160 s for ``arcsim``), so the report runs it once, on the default variant.
    """

    name = "discrete-shell"
    protocols = ("cantilever", "lateral_buckling")
    variants = {
        "bending": Variant("grinspun", values=tuple(b for b in BENDING_MODELS
                                                     if b != "grinspun"),
                           choices=BENDING_MODELS, description="bending energy"),
        "mesh": Variant("regular", values=("irregular",), choices=MESH_KINDS,
                        description="triangulation"),
        "mesh_x": Variant(20, values=(10, 40), description="mesh points along L"),
        "width": Variant("seed", choices=("seed", "sample"),
                         description="plate width: seed (0.4125 L) or the sample's"),
        "tilt_path": Variant("off", values=("on",), choices=("off", "on"),
                             description="lateral buckling: the tilted readings along the"
                                         " tilt path (on) or the tilt-0 readings only (off)"),
    }
    ignored_variants = {"cantilever": ("tilt_path",)}
    info = SolverInfo(parameters="dimensional", time="static", adaptive=False,
                      reference="Grinspun et al. 2003; Arcsim (Narain et al. 2012) hinge forms",
                      seed_codes=(("Discrete Shell (+ LibShell)", {"bending": "grinspun"}),
                                  ("Arcsim", {"bending": "arcsim"}),
                                  ("Discrete Shell + Arcsim", {"bending": "arcsim-fixed"})))
    resolution = "mesh_x"
    order = 1.0
    convergence_resolutions = (10, 20, 40)

    def run(self, protocol: str, inputs, **variant):
        """Cantilever: :meth:`PlateStripSolver.run`; lateral buckling: the hinge threshold
        through :func:`solvers._plate_lateral.run_lateral`."""
        if protocol != "lateral_buckling":
            return super().run(protocol, inputs, **variant)
        from solvers._plate_lateral import run_lateral

        from .lateral import hinge_lateral_model

        variant = self.resolve_variant(variant)
        tilt_path = variant["tilt_path"] == "on"
        model = hinge_lateral_model(int(variant["mesh_x"]), str(variant["bending"]),
                                    str(variant["mesh"]), tilt_path=tilt_path)
        answered = self.applicable(protocol, inputs).to_numpy()
        if not tilt_path:  # a threshold-only model: the tilted readings are not applicable
            answered = answered & (inputs["tilt"].to_numpy() == 0.0)
        return run_lateral(inputs, answered, variant, self.name, model)

    def sweep(self, lengths, width, sample, variant):
        """The solutions of one sample's lengths (see :meth:`PlateStripSolver.sweep`)."""
        return simulate_cantilever_plate_sweep(
            lengths, width, float(sample["thickness"]), float(sample["density"]),
            float(sample["young_modulus"]), float(sample["poisson_ratio"]),
            mesh_x=int(variant["mesh_x"]), bending=variant["bending"],
            mesh=variant["mesh"], gravity=float(sample["gravity"]))
