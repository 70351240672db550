"""physval solver ``ribbon``: a developable ribbon (Wunderlich, or Sadowsky's narrow limit) in
reduced coordinates, on the Cantilever and Lateral Buckling protocols (tilted clamp included).

The energy, its regularisation at zero curvature and its discretisation are in
:mod:`solvers.ribbon_energy`; statics, load continuation and stability (smallest eigenvalues of
the constrained Hessian) are those of :mod:`physval_data.reference.rod3d`, reused as they are.

Protocols
---------
* **Cantilever** (rectangular strips): the planar equilibrium (rotations about the world y axis
  only; the ribbon's twist stays zero by symmetry), lengths of a sample visited shortest first,
  each warm-started; H and W from the centreline. Circular rods are not applicable.
* **Lateral buckling**: two thresholds per sample. The *linear* one, the loss of stability of
  the flat branch from the Hessian (:func:`linear_threshold`): with the finite-thickness
  regularisation the flat strip has the Hessian of the narrow rod, so it is the rod's
  ``12.854 sqrt(2 (1 - nu)(1 - nu^2))`` whatever w/L (13.74 at nu = 0.35). The *visible* one
  (:func:`visible_transition`): past the linear threshold the ribbon's stable branch stays at
  a lateral displacement of order ``e L`` (a strip can twist without bending only by
  stretching, which the regularisation bounds) until the developable ribbon's own, nonlinear
  threshold, where it jumps to |d|/L ~ 0.5. The transition graded is the visible one: the
  length at which the tilt-0 lateral displacement, followed along increasing length, reaches
  :data:`physval_data.protocols.lateral_buckling.reduce.DETECT_LEVEL` L (the level that classifies
  the readings). ``gamma_star_c`` is that transition's Gamma*; the linear threshold is kept as
  ``gamma_star_c_linear``. Tilted readings: the full 3D equilibrium at each tilt, tilts from
  pi/2 down to 0, each warm-started from the previous shape turned with the clamp.

Observed orders (``tests/test_ribbon.py``; w/L = 0.43, e L = 0.019, n = 15 to 120):

* order 2.0 for the cantilever (twist-free, so both models are Sadowsky's), the linear
  threshold, and Sadowsky's visible threshold and tilted-clamp displacements;
* Wunderlich: order 2 at tilts 60 and 20 deg (Gamma* = 26), about 1 at 45 deg (1.1 from
  n = 60 to 120) and for the visible threshold (0.7; changes of 0.1 to 0.2 % per doubling of
  n). The cause is not identified. The steepest part of these solutions is the clamp layer,
  where eta goes from 0 to its interior value: |w eta'| there is 1.35 at 45 deg, against the
  bound 2. The normal curvature keeps its sign along the strip.

Numerical uncertainty: Richardson from n and n/2 elements. The solver's ``order = 2`` is the
one physval applies to the tilted readings; for Wunderlich near an inflection that
under-estimates u_num by up to 3x. The transition's own u_num uses order 2 for Sadowsky and
order 1 for Wunderlich (:data:`TRANSITION_ORDER`). Material band of the transition length:
``L^3 = (D w / q) Gamma*`` to first order with Gamma* held fixed (its own dependence on h and
w through e and w/L is left out: a stated under-estimate).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pandas as pd

from physval_data.errors import ConvergenceError, UnknownSolverError
from physval_data.protocols.cantilever import reduce as _cantilever
from physval_data.protocols.lateral_buckling import reduce as _lateral
from physval_data.reference.rod3d import (
    centreline_3d,
    lateral_clamp_frame,
    solve_equilibrium,
    solve_restricted,
)
from physval_data.reference.rod3d_stability import (
    PLANE_AXIS,
    lateral_displacement,
    threshold_on_branch,
)
from physval_data.registry import Solver, SolverInfo, Variant
from solvers.ribbon_energy import MODELS, RibbonEnergy, build_ribbon, regularization_length

__all__ = ["STRONG_RATIO", "TRANSITION_ORDER", "RibbonSolver", "cantilever_shapes",
           "first_crossing", "linear_threshold", "ribbon_problem", "tilt_sweep",
           "visible_threshold", "visible_transition"]

STRONG_RATIO = 1e4
"""Penalty on the geodesic (in-plane) curvature over D w, as ``kirchhoff-rod-3d``'s cap."""

CANTILEVER_GRADING = 2.0
"""Node map exponent of the cantilever mesh (refined at the clamp). Measured against the
elastica (e -> 0, Gamma up to 2077): uniform meshes need n > 60 before the clamp element's
rotation is resolved (n = 30 folds at Gamma >= 490, H/W = 59 instead of 15); with grading 2
the max error of H/L, W/L is 4.0e-4, 9.8e-5, 2.4e-5 at n = 30, 60, 120 (order 2.0)."""

_ORDER = 2.0

TRANSITION_ORDER = {"sadowsky": 2.0, "wunderlich": 1.0}
"""Order of the Richardson u_num of the visible transition, per model (module docstring)."""


def ribbon_problem(gamma: float, n: int, *, poisson_ratio: float, regularization: float,
                   width: float, model: str, tilt: float = 0.0,
                   strong_ratio: float = STRONG_RATIO, mesh_grading: float = 1.0
                   ) -> RibbonEnergy:
    """Dimensionless ribbon clamped horizontally, width tilted ``tilt`` from the vertical.

    Parameters
    ----------
    gamma : float
        q L^3 / (D w). [-]
    n : int
        Number of elements.
    poisson_ratio : float
        nu. [-]
    regularization : float
        e L. [-]
    width : float
        w / L. [-]
    model : str
        ``"wunderlich"`` or ``"sadowsky"``.
    tilt : float
        Clamp tilt from the vertical (pi/2: the cantilever, surface normal vertical). [rad]
    strong_ratio : float
        Geodesic-curvature penalty over D w. [-]
    mesh_grading : float
        Node map exponent (1 uniform, > 1 refined at the clamp).
    """
    return build_ribbon(gamma, n, poisson_ratio=poisson_ratio, regularization=regularization,
                        width=width, model=model, clamp=lateral_clamp_frame(tilt),
                        strong_ratio=strong_ratio, mesh_grading=mesh_grading)


def _e_times_L(row: pd.Series, length: float, factor: float) -> float:
    return factor * length * regularization_length(float(row["thickness"]), float(row["width"]),
                                                   float(row["poisson_ratio"]))


def cantilever_shapes(gammas: np.ndarray, n: int, *, poisson_ratio: float,
                      regularizations: np.ndarray, widths: np.ndarray, model: str,
                      max_iter: int = 60, mesh_grading: float = CANTILEVER_GRADING
                      ) -> tuple[np.ndarray, np.ndarray]:
    """H/L and W/L of ribbon cantilevers, visited in the given order, each warm-started.

    Raises ConvergenceError on the first case that does not converge.
    """
    frames = None
    H, W = np.empty(len(gammas)), np.empty(len(gammas))
    for k, (g, e, w) in enumerate(zip(gammas, regularizations, widths, strict=True)):
        problem = ribbon_problem(g, n, poisson_ratio=poisson_ratio, regularization=e, width=w,
                                 model=model, tilt=0.5 * np.pi, mesh_grading=mesh_grading)
        frames, _, _ = solve_restricted(problem, PLANE_AXIS, frames, max_iter=max_iter)
        end = centreline_3d(frames, problem.s_nodes)[-1]
        H[k], W[k] = -end[2], end[0]
    return H, W


def linear_threshold(n: int, *, poisson_ratio: float, regularization: float, width: float,
                     model: str, strong_ratio: float = STRONG_RATIO) -> float:
    """Gamma*_c where the flat branch (tilt 0) loses stability (Hessian; module docstring)."""
    def make(g: float) -> RibbonEnergy:
        return ribbon_problem(g, n, poisson_ratio=poisson_ratio, regularization=regularization,
                              width=width, model=model, strong_ratio=strong_ratio)
    guess = 12.854 * math.sqrt(2.0 * (1.0 - poisson_ratio) * (1.0 - poisson_ratio**2))
    gamma_c, _ = threshold_on_branch(make, 0.5 * guess, 3.0 * guess, steps=10)
    return gamma_c


def first_crossing(lateral_at: Callable[[float, np.ndarray | None], tuple[float, np.ndarray]],
                   grid: np.ndarray, level: float, rtol: float = 1e-6) -> float:
    """First control value of ``grid`` (increasing) where ``lateral_at`` reaches ``level``.

    ``lateral_at(x, start)`` returns |lateral displacement| / L and the frames of the stable
    equilibrium reached from ``start``. The grid is followed, each solve warm-started from the
    last one; the bracket of the first crossing is then bisected to relative width ``rtol``,
    every step started from the highest state still below the level, so that the branch is
    followed up to its fold (a jump) or to the level (a smooth growth).

    Raises
    ------
    ConvergenceError
        When the level is reached at the first grid value or not at all.
    """
    frames, below = None, None
    for x in grid:
        value, new = lateral_at(float(x), frames)
        if value >= level:
            break
        below, frames = float(x), new
    else:
        raise ConvergenceError(f"lateral displacement below {level} L up to {grid[-1]:.6g}")
    if below is None:
        raise ConvergenceError(f"lateral displacement above {level} L already at {grid[0]:.6g}")
    lo, hi = below, float(x)
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        value, new = lateral_at(mid, frames)
        if value < level:
            lo, frames = mid, new
        else:
            hi = mid
    return 0.5 * (lo + hi)


def visible_threshold(n: int, *, poisson_ratio: float, regularization: float, width: float,
                      model: str, level: float = _lateral.DETECT_LEVEL,
                      gamma_high: float = 120.0, max_iter: int = 60) -> float:
    """Gamma* at which the tilt-0 |lateral displacement| / L reaches ``level`` at fixed w/L.

    The stable equilibrium is followed along increasing Gamma* (:func:`first_crossing` on 40
    geometric loads from 6 to ``gamma_high``, relative tolerance 1e-6).
    """
    def lateral_at(g: float, start):
        problem = ribbon_problem(g, n, poisson_ratio=poisson_ratio,
                                 regularization=regularization, width=width, model=model)
        frames, _, _ = solve_equilibrium(problem, start, max_iter=max_iter)
        return abs(lateral_displacement(frames, problem.s_nodes)), frames

    return first_crossing(lateral_at, np.geomspace(6.0, gamma_high, 40), level)


def _why(exc: Exception) -> str:
    """A failure message without the 3D rod's solver name (its Newton is reused here)."""
    return str(exc).replace("kirchhoff-rod-3d: ", "")


def _rotate_about_x(frames: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])[None] @ frames


def tilt_sweep(gamma: float, tilts: np.ndarray, n: int, *, poisson_ratio: float,
               regularization: float, width: float, model: str, misalignment: float = 0.0,
               max_iter: int = 60) -> np.ndarray:
    """Lateral displacement / L of the free end per tilt, tilts visited in the given order."""
    out, frames, previous = [], None, None
    for alpha in np.asarray(tilts, dtype=float):
        angle = float(alpha) + misalignment
        problem = ribbon_problem(gamma, n, poisson_ratio=poisson_ratio,
                                 regularization=regularization, width=width, model=model,
                                 tilt=angle)
        start = None if frames is None else _rotate_about_x(frames, angle - previous)
        frames, _, _ = solve_equilibrium(problem, start, max_iter=max_iter)
        previous = angle
        out.append(lateral_displacement(frames, problem.s_nodes))
    return np.array(out)


def visible_transition(row: pd.Series, n: int, model: str, factor: float,
                       misalignment: float = 0.0, max_iter: int = 60) -> float:
    """Length at which the tilt-0 |lateral displacement| / L reaches the detection level. [m]

    Lengths followed upward (the strip lengthened as in the experiment) by
    :func:`first_crossing`, 40 geometric lengths from half the rod threshold's length to 4
    times it, relative tolerance 1e-6.
    """
    a = float(row["bending_rigidity"] / (row["mass_per_length"] * row["gravity"]))
    nu, w = float(row["poisson_ratio"]), float(row["width"])

    def problem_at(length: float) -> RibbonEnergy:
        return ribbon_problem(length**3 / a, n, poisson_ratio=nu,
                              regularization=_e_times_L(row, length, factor), width=w / length,
                              model=model, tilt=misalignment)

    def lateral_at(length: float, start):
        problem = problem_at(length)
        frames, _, _ = solve_equilibrium(problem, start, max_iter=max_iter)
        return abs(lateral_displacement(frames, problem.s_nodes)), frames

    guess = (a * 13.7) ** (1 / 3)
    return first_crossing(lateral_at, guess * np.geomspace(0.5, 4.0, 40), _lateral.DETECT_LEVEL)


class RibbonSolver(Solver):
    """``ribbon``: developable ribbon (Wunderlich; Sadowsky as a variant) in reduced
    coordinates, regularised at zero curvature by the strip's finite thickness
    (:mod:`solvers.ribbon_energy`); statics and stability of :mod:`physval_data.reference.rod3d`.
    """

    name = "ribbon"
    protocols = ("cantilever", "lateral_buckling")
    variants = {
        "n_elements": Variant(30, values=(16, 60), description="number of elements"),
        "model": Variant("wunderlich", values=("sadowsky",), choices=MODELS,
                         description="ribbon energy: Wunderlich (finite width) or Sadowsky "
                                     "(narrow limit)"),
        "regularization": Variant(1.0, description="factor on the finite-thickness "
                                                   "regularisation curvature e (> 0; 1: the "
                                                   "strip's own)"),
        "misalignment": Variant(0.0, description="lateral buckling: clamp misalignment about "
                                                 "its axis, an imperfection [deg]"),
        "max_newton": Variant(60, description="Newton steps per continuation stage"),
    }
    info = SolverInfo(parameters="dimensional", time="static", adaptive=False,
                      reference="Wunderlich / Sadowsky developable ribbon (Super-Ribbon "
                                "analogue), reduced coordinates",
                      seed_codes=(("Super-Ribbon", {}),))
    resolution = "n_elements"
    order = _ORDER
    convergence_resolutions = (10, 20, 40)
    """The report's cantilever study (measured 2026-12-24, 3.6 s of CPU): max error against
    the elastica master curve 5.5e-3, 5.3e-3, 5.4e-3 at n = 10, 20, 40, so no observed order:
    the default regularisation's model error (a curvature-dependent rigidity) is above the
    discretisation error from n = 10 on; with e -> 0 the order is 2
    (:data:`CANTILEVER_GRADING`)."""

    def resolve_variant(self, given=None):
        """As the base class, then range checks naming the variant."""
        variant = super().resolve_variant(given)
        if variant["n_elements"] < 4:
            raise UnknownSolverError(
                f"variant n_elements={variant['n_elements']}: must be at least 4")
        if not (variant["regularization"] > 0 and math.isfinite(variant["regularization"])):
            raise UnknownSolverError(f"variant regularization={variant['regularization']}: "
                                     "must be positive and finite")
        if not (math.isfinite(variant["misalignment"]) and abs(variant["misalignment"]) < 90):
            raise UnknownSolverError(f"variant misalignment={variant['misalignment']}: "
                                     "must be within (-90, 90) deg")
        if variant["max_newton"] < 1:
            raise UnknownSolverError(
                f"variant max_newton={variant['max_newton']}: must be at least 1")
        return variant

    def applicable(self, protocol: str, inputs: pd.DataFrame) -> pd.Series:
        """Rectangular strips only (a ribbon has a width), flat at rest: the ribbon energy here
        has no natural curvature or twist, so such samples are not applicable rather than
        silently simulated as flat."""
        ok = inputs["cross_section"] == "rectangle"
        for column in ("natural_curvature", "natural_torsion"):
            if column in inputs:
                ok &= inputs[column].fillna(0.0) == 0.0
        return ok

    def run(self, protocol: str, inputs: pd.DataFrame, **variant):
        variant = self.resolve_variant(variant)
        if protocol == "cantilever":
            return self._run_cantilever(inputs, variant)
        if protocol == "lateral_buckling":
            return self._run_lateral(inputs, variant)
        raise ValueError(f"{self.name} does not run {protocol}")

    def _run_cantilever(self, inputs: pd.DataFrame, variant: dict):
        n, model = int(variant["n_elements"]), str(variant["model"])
        factor, max_iter = float(variant["regularization"]), int(variant["max_newton"])
        size = len(inputs)
        applicable = self.applicable("cantilever", inputs).to_numpy()
        H, W = np.full(size, np.nan), np.full(size, np.nan)
        converged = np.zeros(size, bool)
        messages = []
        positions = np.arange(size)
        for sid, rows in inputs[applicable].groupby("sample_id", sort=False):
            rows = rows.sort_values("length", kind="stable")
            where = positions[inputs.index.get_indexer(rows.index)]
            first = rows.iloc[0]
            lengths = rows["length"].to_numpy(float)
            e = np.array([_e_times_L(first, L, factor) for L in lengths])
            try:
                h, w = cantilever_shapes(rows["gamma"].to_numpy(float), n,
                                         poisson_ratio=float(first["poisson_ratio"]),
                                         regularizations=e, widths=first["width"] / lengths,
                                         model=model, max_iter=max_iter)
            except ConvergenceError as exc:
                messages.append(f"{sid}: {_why(exc)}")
                continue
            H[where], W[where] = h * lengths, w * lengths
            converged[where] = True
        return _cantilever.simulated_dataset(inputs, H, W, converged, self.name, variant,
                                             messages, applicable)

    def _sample_transition(self, first: pd.Series, variant: dict) -> tuple[float, float, float]:
        """Visible transition length, its material sd and numerical uncertainty. [m]"""
        n, model = int(variant["n_elements"]), str(variant["model"])
        factor, max_iter = float(variant["regularization"]), int(variant["max_newton"])
        misalign = math.radians(float(variant["misalignment"]))
        lc = visible_transition(first, n, model, factor, misalign, max_iter)
        coarse = visible_transition(first, max(4, n // 2), model, factor, misalign, max_iter)
        unum = abs(lc - coarse) / (2.0 ** TRANSITION_ORDER[model] - 1.0)
        var = 0.0
        for name, coeff in {"young_modulus": 1.0, "density": -1.0, "thickness": 2.0}.items():
            value, sd = float(first[name]), float(first.get(name + "_sd", 0.0) or 0.0)
            var += (coeff * sd / value / 3.0) ** 2
        nu, nu_sd = float(first["poisson_ratio"]), float(first.get("poisson_ratio_sd", 0) or 0)
        var += (2 * nu / (1 - nu**2) * nu_sd / 3.0) ** 2
        return lc, lc * math.sqrt(var), unum

    def _run_lateral(self, inputs: pd.DataFrame, variant: dict):
        n, model = int(variant["n_elements"]), str(variant["model"])
        factor, max_iter = float(variant["regularization"]), int(variant["max_newton"])
        misalign = math.radians(float(variant["misalignment"]))
        size = len(inputs)
        applicable = self.applicable("lateral_buckling", inputs).to_numpy()
        lateral, gcs, linear, lc, sd, unum = (np.full(size, np.nan) for _ in range(6))
        converged = np.zeros(size, bool)
        messages = []
        positions = np.arange(size)
        for sid, rows in inputs[applicable].groupby("sample_id", sort=False):
            first = rows.iloc[0]
            nu = float(first["poisson_ratio"])
            a = float(first["bending_rigidity"] / (first["mass_per_length"] * first["gravity"]))
            try:
                values = self._sample_transition(first, variant)
            except (ConvergenceError, ValueError) as exc:
                messages.append(f"{sid}: transition: {_why(exc)}")
                continue
            for length, group in rows.groupby("length", sort=True):
                where = positions[inputs.index.get_indexer(group.index)]
                e, width = _e_times_L(first, length, factor), float(first["width"]) / length
                kwargs = dict(poisson_ratio=nu, regularization=e, width=width, model=model)
                order = np.argsort(-group["tilt"].to_numpy(), kind="stable")
                tilts = group["tilt"].to_numpy()[order]
                try:
                    values_d = tilt_sweep(float(group["gamma_star"].iloc[0]), tilts, n,
                                          misalignment=misalign, max_iter=max_iter, **kwargs)
                    threshold = linear_threshold(n, **kwargs)
                except ConvergenceError as exc:
                    messages.append(f"{sid} L={length:.4g} m: {_why(exc)}")
                    continue
                if misalign == 0.0:
                    values_d = np.where(tilts == 0.0, np.abs(values_d), values_d)
                lateral[where[order]] = values_d * length
                gcs[where] = values[0] ** 3 / a
                linear[where] = threshold
                lc[where], sd[where], unum[where] = values
                converged[where] = True
        ds = _lateral.simulated_dataset(inputs, lateral, np.zeros(size), gcs, lc, sd, unum,
                                        converged, self.name, variant, messages, applicable)
        ds["gamma_star_c_linear"] = ("point", np.where(converged, linear, np.nan), {
            "units": "1", "long_name": "loss of stability of the flat strip (Hessian)"})
        return ds
