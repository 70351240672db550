"""``projective-dynamics`` on the Lateral Buckling protocol: the 3D Cosserat PD rod of
:mod:`solvers.pd_rod3d` (threshold from the lowest lateral mode of the linearised
local/global iteration; tilted readings relaxed by the iteration).

A threshold-only model (as ``discrete-shell``): it answers the tilt-0 readings (their 3D/planar
shape is Γ* against Γ*_c) and its solver marks the tilted readings not applicable.

The rod is narrow (no warping term: the ``kirchhoff-rod-3d`` variant ``model="rod"``), so Γ*_c
depends on C/B and the (capped) strong ratio only, not on the length. Per sample: Γ*_c at
``n`` and ``n // 2`` edges (u_num: Richardson at the observed order :data:`ORDER`), the
transition length ``L_c = (Γ*_c B / q)^(1/3)`` and its band (as the rod reference's,
:func:`physval_data.protocols.lateral_buckling.strip_reference.transition_band`). A sample
whose threshold does not converge flags all its points (no values).

Why no tilted readings: the tilted clamp bends the rod about its weak axis by rotations of
order 1, and the constant global matrix (the rest Hessian) does not follow the stiff
stretch-shear constraint as it rotates. Measured (n = 20, C/B = 1.3, tilt 90°, from the
straight rod): not static after 3000 local/global iterations at Γ* = 1 and 10.5 for strong
ratios 10, 100 and 1000 — the gradient zig-zags (max |∇E| 3.5, 2.1, 1.0, 1.9, 0.13, 1.6, …)
with line-search steps 1/4–1/2. The planar states of the threshold (in-plane sag under the
strong rigidity, 2e−3 L) relax in 5 iterations. A rotation-invariant global
matrix with Soler et al.'s projected stretch-shear targets would be needed for the tilt path.
Two other constant matrices were tried and dropped (not in the code): the Hessian at the last
static state, refactorised per tilt, with a 6-step load ramp at the first tilt (n = 30, Γ* =
10.5 and 26.05: not static after 2000 iterations already at the ramp's first load, Γ* = 0.33);
and a block-diagonal matrix in world positions and material-frame rotation increments (the
bend-twist anisotropy is constant in the material frame; the position–frame coupling left
out, as Soler et al. do): the first tilt (90°, n = 30, Γ* = 10.5) was not static within a
20000-iteration budget (no tilt finished in 500 s).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from physval_data.errors import ConvergenceError
from physval_data.protocols.lateral_buckling import reduce as _lateral
from physval_data.protocols.lateral_buckling.strip_reference import transition_band
from solvers.pd_rod3d import (
    STRONG_RATIO_CAP,
    lateral_threshold,
)

ORDER = 1.8
"""Observed order of Γ*_c under refinement: successive differences at n = 10, 20, 40, 80
(C/B = 1.3, strong ratio 1e3) give 1.62 then 1.83; against the ``kirchhoff-rod-3d`` limit
(14.676) the errors 0.101, 0.031, 0.0086, 0.0022 give 1.68, 1.87, 1.97. [-]"""


def run_lateral(inputs: pd.DataFrame, applicable: np.ndarray, n: int, name: str,
                variant: dict):
    """The simulated lateral-buckling dataset of the PD rod with ``n`` edges (module
    docstring); ``applicable`` marks the tilt-0 readings of strips."""
    size = len(inputs)
    lateral, gcs, lc, sd, unum = (np.full(size, np.nan) for _ in range(5))
    converged = np.zeros(size, bool)
    messages: list[str] = []
    positions = np.arange(size)
    for sid, rows in inputs[applicable].groupby("sample_id", sort=False):
        first = rows.iloc[0]
        ratio = float(first["torsional_rigidity"] / first["bending_rigidity"])
        strong = min(float(first["strong_rigidity"] / first["bending_rigidity"]),
                     STRONG_RATIO_CAP)
        a = float(first["bending_rigidity"] / (first["mass_per_length"] * first["gravity"]))
        try:
            gamma_c = lateral_threshold(n, ratio, strong)
            coarse = lateral_threshold(max(4, n // 2), ratio, strong, guess=gamma_c)
        except (ConvergenceError, ValueError) as exc:
            messages.append(f"{sid}: transition: {exc}")
            continue  # without the sample's threshold none of its points is usable
        length_c = (a * gamma_c) ** (1.0 / 3.0)
        coarse_length = (a * coarse) ** (1.0 / 3.0)
        sample_values = (length_c, transition_band(first, length_c, 0.0),
                         abs(length_c - coarse_length) / (2.0**ORDER - 1.0))
        where = positions[inputs.index.get_indexer(rows.index)]
        gcs[where] = gamma_c
        lc[where], sd[where], unum[where] = sample_values
        converged[where] = True
    return _lateral.simulated_dataset(inputs, lateral, np.zeros(size), gcs, lc, sd, unum,
                                      converged, name, variant, messages, applicable)
