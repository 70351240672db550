"""Simulated cantilever campaigns for grade-calibration tests: a sampling code of its own.

Independent of the grading code (no inverse crime): the "truth" of every campaign is drawn
here from the physical inputs, and the readings from the exact elastica.

* per sample, one draw of the true material (density, Young's modulus, Poisson's ratio,
  thickness or diameter) within the stated sds, shared by every point of the sample;
* per point, the true free length within the length-reading sd, and Gaussian reading noise on
  H and W;
* H and W from the exact master curve (:mod:`physval_data.reference.elastica`), tabulated once
  on a fine log Γ grid and interpolated by a cubic spline (interpolation error < 1e-6 of H/L,
  W/L, far below every reading sd).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr
from scipy.interpolate import CubicSpline

from physval_data.reference.elastica import master_curve

GRAVITY = 9.80665
"""Standard gravity. [m/s^2]"""


@dataclass(frozen=True)
class MasterTable:
    """H/L and W/L of the exact elastica as cubic splines in log Γ."""

    h_over_l: CubicSpline
    w_over_l: CubicSpline

    @classmethod
    def build(cls, gamma_min: float, gamma_max: float, n: int = 600) -> MasterTable:
        """Tabulate the master curve on n log-spaced Γ in [gamma_min/2, 2 gamma_max]."""
        grid = np.geomspace(gamma_min / 2.0, gamma_max * 2.0, n)
        curve = master_curve(grid)
        log = np.log(grid)
        return cls(CubicSpline(log, curve.H_over_L), CubicSpline(log, curve.W_over_L))

    def h_over_w(self, gamma: np.ndarray) -> np.ndarray:
        """H/W of the exact elastica at Γ."""
        log = np.log(gamma)
        return self.h_over_l(log) / self.w_over_l(log)


def _gamma(length, density, modulus, poisson, thickness, diameter, circle):
    """Γ = 12 (1 − ν²) ρ g L³ / (E h²) for strips, 16 ρ g L³ / (E d²) for rods."""
    strip = 12.0 * (1.0 - poisson**2) * density * GRAVITY * length**3 / (modulus * thickness**2)
    with np.errstate(invalid="ignore", divide="ignore"):
        rod = 16.0 * density * GRAVITY * length**3 / (modulus * diameter**2)
    return np.where(circle, rod, strip)


def draw_readings(measured: xr.Dataset, table: MasterTable, n_campaigns: int,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Readings H and W [m] of ``n_campaigns`` fresh campaigns of one design, shape (m, n).

    The design (samples, nominal materials and sds, lengths, reading sds) is the measured
    dataset's; every campaign redraws the truth and the readings.
    """
    sid = measured["sample_id"].to_numpy().astype(str)
    samples = list(measured["sample"].to_numpy().astype(str))
    index = np.array([samples.index(s) for s in sid])

    def material(name: str) -> np.ndarray:
        if name not in measured:
            return np.full((n_campaigns, len(sid)), np.nan)
        value = measured[name].to_numpy().astype(float)
        sd = np.nan_to_num(measured[f"{name}_sd"].to_numpy().astype(float))
        drawn = value + sd * rng.standard_normal((n_campaigns, len(samples)))
        return drawn[:, index]

    circle = (measured["cross_section"].to_numpy().astype(str) == "circle")[index]
    density, modulus = material("density"), material("young_modulus")
    poisson, thickness, diameter = (material("poisson_ratio"), material("thickness"),
                                    material("diameter"))
    length = measured["length"].to_numpy().astype(float)
    length_sd = measured["length_sd"].to_numpy().astype(float)
    true_length = length + length_sd * rng.standard_normal((n_campaigns, len(sid)))
    gamma = _gamma(true_length, density, modulus, poisson, thickness, diameter, circle)
    log = np.log(gamma)
    H = true_length * table.h_over_l(log)
    W = true_length * table.w_over_l(log)
    H = H + measured["H_sd"].to_numpy() * rng.standard_normal(H.shape)
    W = W + measured["W_sd"].to_numpy() * rng.standard_normal(W.shape)
    return H, W
