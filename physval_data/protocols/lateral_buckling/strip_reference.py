"""The 3D rod strip reference of the Lateral Buckling protocol: transition lengths and the
lateral displacement of the tilted clamp, perfect or imperfect.

The strip is the reduced-coordinate 3D rod (:mod:`physval_data.reference.rod3d`) with the
restrained-warping plate-strip term or as a narrow rod; thresholds from the smallest
eigenvalue of the constrained Hessian (:mod:`physval_data.reference.rod3d_stability`). The
core owns this reference; the registered solver ``kirchhoff-rod-3d`` runs the same rod.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import scipy.optimize

from physval_data.errors import ConvergenceError
from physval_data.protocols.lateral_buckling import reduce as _lateral
from physval_data.reference.rod3d import solve_equilibrium
from physval_data.reference.rod3d_stability import (
    STRONG_RATIO_CAP,
    lateral_buckling_problem,
    lateral_buckling_threshold,
    lateral_displacement,
    richardson,
    tilted_clamp_sweep,
)

__all__ = ["lateral_transition", "lateral_truth", "transition_band"]


def lateral_transition(row: pd.Series, n: int, model: str, misalignment: float = 0.0
                       ) -> tuple[float, float, float]:
    """Tilt-0 transition length of one strip sample, its material sd and numerical uncertainty.

    Perfect strip (no misalignment, no natural twist): solves ``Gamma*(L) = Gamma*_c(w / L)``
    for L (Brent, relative tolerance 1e-6), the threshold computed by the rod's own stability
    analysis. Imperfect strip: the length at which the tilt-0 lateral displacement reaches
    :data:`physval_data.protocols.lateral_buckling.reduce.DETECT_LEVEL` times L (the rule that
    classifies the readings), along a continuation in length. The band propagates
    ``L^3 = (B / q) Gamma*_c(w/L, nu)`` to first order in both cases (the nu-dependence of
    Gamma*_c taken as that of the rod limit, sqrt(1 - nu)).
    """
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
    unum = richardson(lc, solve(max(4, n // 2)))
    s = 0.0
    if model == "plate-strip":
        s = float(np.log(gc(lc / 1.02, n) / gc(lc, n)) / np.log(1.02))
    return lc, transition_band(row, lc, s), unum


def transition_band(row: pd.Series, length: float, slope: float) -> float:
    """Material sd of a strip sample's transition length ``length`` [m]: first-order
    propagation of ``L^3 = (B / q) Gamma*_c(w/L, nu)`` with ``slope`` = d ln Gamma*_c /
    d ln(w/L) and the nu-dependence of Gamma*_c taken as the rod limit's, sqrt(1 - nu). [m]"""
    nu = float(row["poisson_ratio"])
    s = float(slope)
    dlna = {"young_modulus": 1.0, "density": -1.0, "thickness": 2.0, "width": 0.0}
    var = 0.0
    for name, coeff in dlna.items():
        value, sd = float(row[name]), float(row.get(name + "_sd", 0.0) or 0.0)
        coeff_w = s if name == "width" else 0.0
        var += ((coeff + coeff_w) * sd / value / (3 + s)) ** 2
    nu_sd = float(row.get("poisson_ratio_sd", 0.0) or 0.0)
    c_nu = 2 * nu / (1 - nu**2) - 1 / (2 * (1 - nu))
    var += (c_nu * nu_sd / (3 + s)) ** 2
    return length * float(np.sqrt(var))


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
