"""The reference of the Bend-Twist protocol: the planar/3D transition of the perfect 3D rod.

A naturally curved rod hangs from a vertical clamp; the transition length is where its planar
branch loses stability (:func:`physval_data.reference.rod3d_stability.bend_twist_transition`),
with its band from the sample's material sds and its Richardson numerical uncertainty. The
core owns this reference; the registered solver ``kirchhoff-rod-3d`` runs the same rod.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from physval_data.errors import ConvergenceError
from physval_data.reference.rod3d_stability import (
    STRONG_RATIO_CAP,
    bend_twist_transition,
    richardson,
)

__all__ = ["bend_twist_prediction", "bend_twist_truth", "gravito_length"]


def gravito_length(row: pd.Series, **change: float) -> float:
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


def bend_twist_prediction(row: pd.Series, n: int, use_torsion: bool,
                          numerical_uncertainty: bool = True) -> tuple[float, float, float]:
    """Transition length of one bend-twist sample, its material sd and numerical uncertainty.

    Returns ``(L_c, sd, u_num)`` in metres; ``L_c = inf`` when the planar branch stays stable
    up to Gamma = 2000 (no transition). ``numerical_uncertainty=False`` skips the run at half
    the elements (u_num is then NaN): a diagnosis's tables need L_c and its band only.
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
    lc = ell * g_fine ** (1 / 3)
    unum = float("nan")
    if numerical_uncertainty:
        g_coarse = gamma_t(kappa * ell, tau * ell, max(4, n // 2))
        unum = richardson(lc, ell * g_coarse ** (1 / 3))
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
        dl = np.log(gravito_length(row, **{name: value + sd}) / ell)
        var += (dl * (1 + (s_k + s_t) / 3)) ** 2
    for name, slope in (("natural_curvature", s_k), ("natural_torsion", s_t)):
        value, sd = float(row[name]), float(row.get(name + "_sd", 0.0) or 0.0)
        if value != 0.0 and sd > 0.0:
            var += (slope / 3 * sd / abs(value)) ** 2
    return lc, lc * float(np.sqrt(var)), unum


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
