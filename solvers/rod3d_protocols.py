"""physval solver ``kirchhoff-rod-3d``: the 3D reduced-coordinate rod on Bend-Twist and
Lateral Buckling (threshold protocols).

For each sample the solver predicts the planar/3D transition length with the rod's own
stability analysis (:mod:`solvers.rod3d_stability`), its numerical uncertainty (Richardson from
n and n/2 elements, order 2) and its band from the sample's material sds (first-order
propagation, derivatives of the threshold by finite differences), and classifies every measured
length. On Lateral Buckling it also solves the full 3D equilibrium at every (length, tilt) and
reports the lateral displacement of the free end (tilts visited from pi/2 down to 0, each solve
warm-started from the previous one, as the seed's experiment turns the clamp).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import scipy.optimize

from physval_data.errors import ConvergenceError
from physval_data.protocols import bend_twist as _bend_twist
from physval_data.protocols import lateral_buckling as _lateral
from physval_data.registry import Solver, SolverInfo, Variant
from solvers.kirchhoff_rod_3d import solve_equilibrium
from solvers.rod3d_stability import (
    bend_twist_transition,
    lateral_buckling_problem,
    lateral_buckling_threshold,
    lateral_displacement,
    tilted_clamp_sweep,
)

__all__ = ["STRONG_RATIO_CAP", "KirchhoffRod3DSolver", "bend_twist_prediction",
           "bend_twist_truth", "lateral_transition", "lateral_truth"]

STRONG_RATIO_CAP = 1e4
"""In-plane over weak bending rigidity used for strips (the real ratio, (1 - nu^2) (w/h)^2, is
~1e6 for the seed's plates; capping it at 1e4 changes thresholds by < (B + C) / (2e4 B) =
1.2e-4 relative and keeps Newton well conditioned in post-buckling)."""

_ORDER = 2.0


def _richardson(fine: float, coarse: float) -> float:
    return abs(fine - coarse) / (2.0**_ORDER - 1.0)


def _gravito_length(row: pd.Series, **change: float) -> float:
    """l_g = (B / (w g))^(1/3) of a sample row, with material values optionally changed. [m]"""
    v = {k: float(row[k]) for k in ("young_modulus", "poisson_ratio", "density", "diameter",
                                    "thickness", "width")}
    v.update(change)
    if row["cross_section"] == "circle":
        bending = v["young_modulus"] * np.pi * v["diameter"] ** 4 / 64
        weight = v["density"] * np.pi * v["diameter"] ** 2 / 4
    else:
        bending = (v["young_modulus"] * v["thickness"] ** 3 / (12 * (1 - v["poisson_ratio"] ** 2))
                   * v["width"])
        weight = v["density"] * v["thickness"] * v["width"]
    return float((bending / (weight * float(row["gravity"]))) ** (1 / 3))


def bend_twist_prediction(row: pd.Series, n: int, use_torsion: bool) -> tuple[float, float,
                                                                              float]:
    """Transition length of one bend-twist sample, its material sd and numerical uncertainty.

    Returns ``(L_c, sd, u_num)`` in metres; ``L_c = inf`` when the planar branch stays stable
    up to Gamma = 2000 (no transition).
    """
    ratio = float(row["torsional_rigidity"] / row["bending_rigidity"])
    second = min(float(row["second_bending_rigidity"] / row["bending_rigidity"]),
                 STRONG_RATIO_CAP)
    ell = float(row["gravito_length"])
    kappa, tau = float(row["natural_curvature"]), float(row["natural_torsion"])
    tau = tau if use_torsion else 0.0

    def gamma_t(k_lg: float, t_lg: float, elements: int) -> float:
        try:
            return bend_twist_transition(k_lg, t_lg, elements, torsion_ratio=ratio,
                                         second_bending=second)
        except ConvergenceError as exc:
            if "stable up to" in str(exc) or "below" in str(exc):
                return float("inf")
            raise

    g_fine = gamma_t(kappa * ell, tau * ell, n)
    if not np.isfinite(g_fine):
        return float("inf"), 0.0, 0.0
    g_coarse = gamma_t(kappa * ell, tau * ell, max(4, n // 2))
    lc = ell * g_fine ** (1 / 3)
    unum = _richardson(lc, ell * g_coarse ** (1 / 3))
    # d ln Gamma_t / d ln(kappa l_g) and d ln Gamma_t / d ln(tau l_g), 2 % steps
    step = 0.02
    s_k = np.log(gamma_t(kappa * ell * (1 + step), tau * ell, n) / g_fine) / np.log1p(step)
    s_t = 0.0
    if tau != 0.0:
        s_t = np.log(gamma_t(kappa * ell, tau * ell * (1 + step), n) / g_fine) / np.log1p(step)
    var = 0.0
    for name in ("young_modulus", "density", "diameter", "thickness", "width", "poisson_ratio"):
        sd = float(row.get(name + "_sd", 0.0) or 0.0)
        value = float(row[name])
        if sd <= 0.0 or not np.isfinite(value):
            continue
        dl = np.log(_gravito_length(row, **{name: value + sd}) / ell)
        var += (dl * (1 + (s_k + s_t) / 3)) ** 2
    for name, slope in (("natural_curvature", s_k), ("natural_torsion", s_t)):
        value, sd = float(row[name]), float(row.get(name + "_sd", 0.0) or 0.0)
        if value != 0.0 and sd > 0.0:
            var += (slope / 3 * sd / abs(value)) ** 2
    return lc, lc * float(np.sqrt(var)), unum


def lateral_transition(row: pd.Series, n: int, model: str, misalignment: float = 0.0
                       ) -> tuple[float, float, float]:
    """Tilt-0 transition length of one strip sample, its material sd and numerical uncertainty.

    Perfect strip (no misalignment, no natural twist): solves ``Gamma*(L) = Gamma*_c(w / L)``
    for L (Brent, relative tolerance 1e-6), the threshold computed by the rod's own stability
    analysis. Imperfect strip: the length at which the tilt-0 lateral displacement reaches
    :data:`physval_data.protocols.lateral_buckling.DETECT_LEVEL` times L (the rule that
    classifies the readings), along a continuation in length. The band propagates
    ``L^3 = (B / q) Gamma*_c(w/L, nu)`` to first order in both cases (the nu-dependence of
    Gamma*_c taken as that of the rod limit, sqrt(1 - nu)).
    """
    nu = float(row["poisson_ratio"])
    a = float(row["bending_rigidity"] / (row["mass_per_length"] * row["gravity"]))
    w = float(row["width"])
    ratio = float(row["torsional_rigidity"] / row["bending_rigidity"])
    strong = min(float(row["strong_rigidity"] / row["bending_rigidity"]), STRONG_RATIO_CAP)
    twist = float(row["natural_torsion"])

    def warping_of(length: float) -> float:
        return (w / length) ** 2 / 12.0 if model == "plate-strip" else 0.0

    def gc(length: float, elements: int) -> float:
        return lateral_buckling_threshold(elements, torsion_ratio=ratio, strong_ratio=strong,
                                          warping=warping_of(length))

    def lateral_at(length: float, elements: int, start):
        problem = lateral_buckling_problem(length**3 / a, elements, torsion_ratio=ratio,
                                           strong_ratio=strong, warping=warping_of(length),
                                           tilt=misalignment, natural_twist=twist * length)
        frames, _, _ = solve_equilibrium(problem, start)
        return abs(lateral_displacement(frames, problem.s_nodes)), frames

    def solve(elements: int) -> float:
        rod = (a * gc(1e6 * w, elements)) ** (1 / 3)
        if misalignment == 0.0 and twist == 0.0:
            if model == "rod":
                return rod
            return float(scipy.optimize.brentq(lambda L: L**3 / a - gc(L, elements), rod,
                                               4 * rod, rtol=1e-6))
        frames, below = None, None
        for length in rod * np.linspace(0.5, 4.0, 36):
            value, new = lateral_at(length, elements, frames)
            if value >= _lateral.DETECT_LEVEL:
                break
            below, frames = length, new
        else:
            raise ConvergenceError("imperfect strip stays below the detection level")
        if below is None:
            raise ConvergenceError("imperfect strip above the detection level at L_c / 2")
        base = frames
        return float(scipy.optimize.brentq(
            lambda L: lateral_at(L, elements, base)[0] - _lateral.DETECT_LEVEL, below, length,
            rtol=1e-6))

    lc = solve(n)
    unum = _richardson(lc, solve(max(4, n // 2)))
    s = 0.0
    if model == "plate-strip":
        s = float(np.log(gc(lc / 1.02, n) / gc(lc, n)) / np.log(1.02))
    dlna = {"young_modulus": 1.0, "density": -1.0, "thickness": 2.0, "width": 0.0}
    var = 0.0
    for name, coeff in dlna.items():
        value, sd = float(row[name]), float(row.get(name + "_sd", 0.0) or 0.0)
        coeff_w = s if name == "width" else 0.0
        var += ((coeff + coeff_w) * sd / value / (3 + s)) ** 2
    nu_sd = float(row.get("poisson_ratio_sd", 0.0) or 0.0)
    c_nu = 2 * nu / (1 - nu**2) - 1 / (2 * (1 - nu))
    var += (c_nu * nu_sd / (3 + s)) ** 2
    return lc, lc * float(np.sqrt(var)), unum


class KirchhoffRod3DSolver(Solver):
    """``kirchhoff-rod-3d``: 3D inextensible Kirchhoff rod in reduced coordinates.

    Nodal frames, exact gradient and Hessian, shifted Newton + Armijo with load continuation,
    stability from the smallest eigenvalues of the constrained Hessian; thresholds by
    continuation of the planar branch and Brent's method (:mod:`solvers.rod3d_stability`).
    """

    name = "kirchhoff-rod-3d"
    protocols = ("bend_twist", "lateral_buckling")
    variants = {
        "n_elements": Variant(30, values=(16, 60), description="number of elements"),
        "model": Variant("plate-strip", values=("rod",), choices=("plate-strip", "rod"),
                         description="lateral buckling: finite-width plate strip (restrained "
                                     "warping D w^3/12) or narrow rod"),
        "natural_torsion": Variant("ignore", values=("include",),
                                   choices=("ignore", "include"),
                                   description="bend-twist: use the samples' natural torsion "
                                               "(an imperfection: smoothed transition)"),
        "misalignment": Variant(0.0, values=(1.0,),
                                description="lateral buckling: clamp misalignment about its "
                                            "axis, an imperfection [deg]"),
    }
    info = SolverInfo(parameters="dimensional", time="static", adaptive=False,
                      reference="reduced-coordinate 3D Kirchhoff rod, stability by Hessian")
    resolution = "n_elements"
    order = _ORDER

    @staticmethod
    def reference_models() -> dict:
        """Models for the synthetic generators of :mod:`physval_data.synth_rods3d`, by protocol
        (reachable through the registry, so the core needs not import ``solvers``)."""
        return {"bend_twist": bend_twist_truth, "lateral_buckling": lateral_truth}

    def applicable(self, protocol: str, inputs: pd.DataFrame) -> pd.Series:
        """Lateral buckling needs rectangular strips; bend-twist takes both sections."""
        if protocol == "lateral_buckling":
            return inputs["cross_section"] == "rectangle"
        return pd.Series(True, index=inputs.index)

    def run(self, protocol: str, inputs: pd.DataFrame, **variant):
        variant = self.resolve_variant(variant)
        if protocol == "bend_twist":
            return self._run_bend_twist(inputs, variant)
        if protocol == "lateral_buckling":
            return self._run_lateral(inputs, variant)
        raise ValueError(f"{self.name} does not run {protocol}")

    def _run_bend_twist(self, inputs: pd.DataFrame, variant: dict):
        n = int(variant["n_elements"])
        size = len(inputs)
        lc, sd, unum = (np.full(size, np.nan) for _ in range(3))
        converged = np.zeros(size, bool)
        messages = []
        positions = np.arange(size)
        for sid, rows in inputs.groupby("sample_id", sort=False):
            where = positions[inputs.index.get_indexer(rows.index)]
            try:
                values = bend_twist_prediction(rows.iloc[0], n,
                                               variant["natural_torsion"] == "include")
            except ConvergenceError as exc:
                messages.append(f"{sid}: {exc}")
                continue
            lc[where], sd[where], unum[where] = values
            converged[where] = True
        is_3d = (inputs["length"].to_numpy() > lc).astype(int)
        return _bend_twist.simulated_dataset(inputs, is_3d, lc, sd, unum, converged, self.name,
                                             variant, messages)

    def _run_lateral(self, inputs: pd.DataFrame, variant: dict):
        n = int(variant["n_elements"])
        model = str(variant["model"])
        misalign = np.radians(float(variant["misalignment"]))
        size = len(inputs)
        applicable = self.applicable("lateral_buckling", inputs).to_numpy()
        lateral, gcs, lc, sd, unum = (np.full(size, np.nan) for _ in range(5))
        converged = np.zeros(size, bool)
        messages = []
        positions = np.arange(size)
        for sid, rows in inputs[applicable].groupby("sample_id", sort=False):
            first = rows.iloc[0]
            ratio = float(first["torsional_rigidity"] / first["bending_rigidity"])
            strong = min(float(first["strong_rigidity"] / first["bending_rigidity"]),
                         STRONG_RATIO_CAP)
            try:
                sample_values = lateral_transition(first, n, model, misalign)
            except (ConvergenceError, ValueError) as exc:
                messages.append(f"{sid}: transition: {exc}")
                sample_values = (np.nan, np.nan, np.nan)
            for length, group in rows.groupby("length", sort=True):
                where = positions[inputs.index.get_indexer(group.index)]
                warping = ((float(first["width"]) / length) ** 2 / 12.0
                           if model == "plate-strip" else 0.0)
                gamma = float(group["gamma_star"].iloc[0])
                twist = float(first["natural_torsion"]) * length
                try:
                    order = np.argsort(-group["tilt"].to_numpy(), kind="stable")
                    tilts = group["tilt"].to_numpy()[order]
                    if tilts[0] > 0.0:
                        values, _ = tilted_clamp_sweep(
                            gamma, tilts, n, torsion_ratio=ratio, strong_ratio=strong,
                            warping=warping, misalignment=misalign, natural_twist=twist)
                    else:
                        problem = lateral_buckling_problem(
                            gamma, n, torsion_ratio=ratio, strong_ratio=strong,
                            warping=warping, tilt=misalign, natural_twist=twist)
                        frames, _, _ = solve_equilibrium(problem)
                        values = np.full(len(tilts), lateral_displacement(frames,
                                                                          problem.s_nodes))
                    if misalign == 0.0 and twist == 0.0:
                        values = np.where(tilts == 0.0, np.abs(values), values)
                    threshold = lateral_buckling_threshold(n, torsion_ratio=ratio,
                                                           strong_ratio=strong, warping=warping)
                except ConvergenceError as exc:
                    messages.append(f"{sid} L={length:.4g} m: {exc}")
                    continue
                lateral[where[order]] = values * length
                gcs[where] = threshold
                lc[where], sd[where], unum[where] = sample_values
                converged[where] = True
        return _lateral.simulated_dataset(inputs, lateral, np.zeros(size), gcs, lc, sd, unum,
                                          converged, self.name, variant, messages, applicable)


# --- reference models for the synthetic generators (physval_data.synth_rods3d) ------------------


def bend_twist_truth(*, diameter: float, density: float, young_modulus: float,
                     poisson_ratio: float, natural_curvature: float, natural_torsion: float,
                     gravity: float, n: int = 40, use_torsion: bool = False) -> float:
    """Transition length of a round curly rod (for :func:`bend_twist_campaign`). [m]"""
    bending = young_modulus * np.pi * diameter**4 / 64
    weight = density * np.pi * diameter**2 / 4
    ell = (bending / (weight * gravity)) ** (1 / 3)
    tau = natural_torsion if use_torsion else 0.0
    try:
        gamma = bend_twist_transition(natural_curvature * ell, tau * ell, n,
                                      torsion_ratio=1 / (1 + poisson_ratio))
    except ConvergenceError:
        return float("inf")
    return float(ell * gamma ** (1 / 3))


def lateral_truth(*, length: float, tilts: np.ndarray, thickness: float, width: float,
                  density: float, young_modulus: float, poisson_ratio: float,
                  misalignment: float, gravity: float, n: int = 30,
                  model: str = "plate-strip") -> np.ndarray:
    """Lateral displacement of the free end per tilt, tilts visited in the given order. [m]"""
    plate = young_modulus * thickness**3 / (12 * (1 - poisson_ratio**2))
    gamma = density * thickness * gravity * length**3 / plate
    strong = min((1 - poisson_ratio**2) * (width / thickness) ** 2, STRONG_RATIO_CAP)
    warping = (width / length) ** 2 / 12.0 if model == "plate-strip" else 0.0
    tilts = np.asarray(tilts, dtype=float)
    if tilts[0] > 0.0:
        values, _ = tilted_clamp_sweep(gamma, tilts, n, torsion_ratio=2 * (1 - poisson_ratio),
                                       strong_ratio=strong, warping=warping,
                                       misalignment=misalignment)
    else:
        problem = lateral_buckling_problem(gamma, n, torsion_ratio=2 * (1 - poisson_ratio),
                                           strong_ratio=strong, warping=warping,
                                           tilt=misalignment)
        frames, _, _ = solve_equilibrium(problem)
        values = np.full(len(tilts), lateral_displacement(frames, problem.s_nodes))
    return values * length
