"""Lateral Buckling protocol: a strip clamped with its width vertical (or tilted by α).

Observable: the lateral displacement of the free end against Γ* = ρ g h L³ / D and w/L; the
tilted variant records it against the clamp tilt α from the vertical (seed, section 5).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import xarray as xr

from physval_data.errors import CampaignError, Problem
from physval_data.protocols.bend_twist.grade import threshold_grade
from physval_data.protocols.bend_twist.reduce import sample_table
from physval_data.protocols.bend_twist.reduce import simulated_dataset as bend_twist_dataset
from physval_data.protocols.reduction import (
    add_reduced,
    check_physical_bound,
    gravito_bending,
    new_dataset,
    per_point,
)
from physval_data.schema import SAMPLE_ID, ColumnSpec
from physval_data.uncertainty import propagate

NAME = "lateral_buckling"
OBSERVABLES = ("lateral_displacement_over_L",)

MEASUREMENT_COLUMNS = (
    SAMPLE_ID,
    ColumnSpec("length", "length", "free length L", positive=True),
    ColumnSpec("tilt", "angle", "clamp tilt from the vertical alpha", bounds=(0.0, 1.5708)),
    ColumnSpec("lateral_displacement", "length", "lateral displacement of the free end"),
)

if TYPE_CHECKING:
    from physval_data.io.campaign import Campaign
"""Columns of ``measurements.csv``."""


def reduce(campaign: Campaign) -> xr.Dataset:
    """Reduce a lateral-buckling campaign to Γ*, w/L, tilt and lateral displacement / L.

    Parameters
    ----------
    campaign : Campaign
        A campaign of protocol ``lateral_buckling`` (rectangular samples).

    Returns
    -------
    xarray.Dataset
        Measured dataset with ``gamma_star``, ``w_over_L``, ``lateral_displacement_over_L``
        (each with ``_sd``) and the readings in SI (``tilt`` in rad).
    """
    meas = campaign.measurements
    circles = campaign.samples.index[campaign.samples["cross_section"] == "circle"]
    if len(circles):
        raise CampaignError([Problem(str(campaign.path / "samples.csv"), None, "cross_section",
                                     "the lateral-buckling protocol needs rectangular strips,"
                                     f" not circles ({', '.join(map(str, circles))})")])
    values = {n: meas[n].to_numpy(dtype=float) for n in ("length", "lateral_displacement")}
    sds = {n: meas[n + "_sd"].to_numpy(dtype=float) for n in values}
    for name in ("density", "young_modulus", "poisson_ratio", "thickness", "width"):
        values[name], sds[name] = per_point(campaign, name, default=np.nan)

    def gamma_star(length, density, young_modulus, poisson_ratio, thickness, **_):
        return gravito_bending(length, density, young_modulus, poisson_ratio, thickness,
                               np.nan, np.zeros_like(length, dtype=bool))

    ds = new_dataset(campaign)
    add_reduced(ds, "gamma_star", *propagate(gamma_star, values, sds))
    add_reduced(ds, "w_over_L", *propagate(lambda width, length, **_: width / length, values, sds))
    add_reduced(ds, "lateral_displacement_over_L", *propagate(
        lambda lateral_displacement, length, **_: lateral_displacement / length, values, sds))
    def reach(lateral_displacement, length, **_):
        return np.abs(lateral_displacement) - length

    check_physical_bound(campaign, meas["row"].to_numpy(), *propagate(reach, values, sds),
                         "free end moved sideways farther than L",
                         "|lateral displacement| <= L",
                         "L and the lateral displacement typed in each other's columns, or a"
                         " unit mistake?")
    ds.attrs["observables"] = ",".join(OBSERVABLES)
    ds.attrs["control"] = "gamma_star"
    return ds


# --- simulation inputs, simulated datasets, grades -----------------------------------------------

DETECT_LEVEL = 0.1
"""A tilt-0 reading counts as 3D when |lateral displacement| / L exceeds this level and three
reading sds: an operational definition (the same level as the bend-twist out-of-plane level of
``physval_data.reference.rod3d_stability``). The perfect pitchfork is steep (|d|/L ~ 0.3
already 6 % past the threshold) while a small imperfection gives a few per cent below it, so
this level separates the two branches of an imperfect bifurcation better than a noise-based
one would."""


def sweep_inputs(measured: xr.Dataset) -> pd.DataFrame:
    """The physical cases a simulator runs to match a measured lateral-buckling dataset.

    Returns
    -------
    pandas.DataFrame
        One row per measured point, SI: ``point``, ``sample_id``, ``length`` (+ ``_sd``),
        ``tilt`` [rad], sample values with ``_sd`` (thickness, width, density, young_modulus,
        poisson_ratio, natural_torsion), ``gravity``, and the derived ``bending_rigidity``
        B = D w (weak, plate bending) [N m^2], ``strong_rigidity`` E h w^3 / 12 [N m^2],
        ``torsional_rigidity`` C = 2 (1 - nu) D w [N m^2], ``warping_rigidity`` D w^3 / 12
        [N m^4], ``mass_per_length`` [kg/m], ``gamma_star`` and ``w_over_L``.
    """
    rows = sample_table(measured, ("thickness", "width", "density", "young_modulus",
                                   "poisson_ratio", "natural_torsion"))
    rows["natural_torsion"] = rows["natural_torsion"].fillna(0.0)
    rows["tilt"] = measured["tilt"].to_numpy().astype(float)
    E, nu, h, w = (rows[k] for k in ("young_modulus", "poisson_ratio", "thickness", "width"))
    plate = E * h**3 / (12 * (1 - nu**2))
    rows["bending_rigidity"] = plate * w
    rows["strong_rigidity"] = E * h * w**3 / 12
    rows["torsional_rigidity"] = 2 * (1 - nu) * plate * w
    rows["warping_rigidity"] = plate * w**3 / 12
    rows["mass_per_length"] = rows["density"] * h * w
    rows["gamma_star"] = (rows["mass_per_length"] * rows["gravity"] * rows["length"] ** 3
                          / rows["bending_rigidity"])
    rows["w_over_L"] = w / rows["length"]
    return rows


def simulated_dataset(
    inputs: pd.DataFrame, lateral: np.ndarray, lateral_unum: np.ndarray, gamma_star_c: np.ndarray,
    transition_length: np.ndarray, transition_sd: np.ndarray, transition_unum: np.ndarray,
    converged: np.ndarray, solver: str, variant: dict, messages: list[str] | None = None,
    applicable: np.ndarray | None = None,
) -> xr.Dataset:
    """A simulated lateral-buckling dataset on the measured ``point`` grid.

    Parameters
    ----------
    inputs : pandas.DataFrame
        The sweep of :func:`sweep_inputs`.
    lateral : array
        Simulated lateral displacement of the free end per case. [m]
    lateral_unum : array
        Its numerical uncertainty. [m]
    gamma_star_c : array
        The solver's threshold Gamma*_c at each case's w/L. [-]
    transition_length, transition_sd, transition_unum : array
        Predicted transition length of each point's sample (tilt 0), its material band and
        numerical uncertainty. [m]
    converged, solver, variant, messages, applicable
        As in :func:`physval_data.protocols.bend_twist.reduce.simulated_dataset`.
    """
    length = inputs["length"].to_numpy(dtype=float)
    converged = np.asarray(converged, dtype=bool)
    gs = inputs["gamma_star"].to_numpy(dtype=float)
    ds = bend_twist_dataset(inputs, (gs > np.asarray(gamma_star_c)).astype(int),
                            transition_length, transition_sd, transition_unum, converged,
                            solver, variant, messages, applicable, protocol=NAME)
    lateral = np.where(converged, lateral, np.nan)
    ds["lateral_displacement"] = ("point", lateral, {"units": "m"})
    ds["lateral_displacement_over_L"] = ("point", lateral / length, {"units": "1"})
    ds["lateral_displacement_over_L_unum"] = ("point", np.asarray(lateral_unum) / length,
                                              {"units": "1"})
    ds["gamma_star"] = ("point", gs, {"units": "1"})
    ds["gamma_star_c"] = ("point", np.where(converged, gamma_star_c, np.nan),
                          {"units": "1", "long_name": "threshold Gamma*_c at the case's w/L"})
    ds["tilt"] = ("point", inputs["tilt"].to_numpy(dtype=float), {"units": "rad"})
    return ds


def observed_shape(measured: xr.Dataset) -> np.ndarray:
    """Observed shape of each tilt-0 reading: 1 (3D), 0 (planar); -1 for tilted readings."""
    d = np.abs(measured["lateral_displacement_over_L"].to_numpy().astype(float))
    sd = measured["lateral_displacement_over_L_sd"].to_numpy().astype(float)
    level = np.maximum(DETECT_LEVEL, 3.0 * sd)
    flat = np.isclose(measured["tilt"].to_numpy().astype(float), 0.0, atol=1e-9)
    return np.where(flat, (d > level).astype(int), -1)


SCORED_OBSERVABLE = "transition_length"
"""Graded by :func:`grade` on the transition (tilt 0) and, for tilted readings, on
``lateral_displacement_over_L``."""


def grade(measured: xr.Dataset, simulated: xr.Dataset, *, seed: int = 0) -> xr.Dataset:
    """Grade a simulated lateral-buckling dataset.

    The grade is the threshold grade of
    :func:`physval_data.protocols.bend_twist.grade.threshold_grade` on the tilt-0 readings. Tilted
    readings (the seed's section 5) are compared point by point, E = S - D on |lateral| / L with
    u_val = sqrt(u_D^2 + u_num^2) (no input uncertainty: see the limitations), graded by the
    χ² rule of :mod:`physval_data.scoring` into the attribute ``tilt_grade`` (only those the
    solver declares applicable: a threshold-only solver gets none); when the campaign has no
    tilt-0 bracket, that is the grade.
    """
    from physval_data.scoring import GRADE_RULE, judge

    shape = observed_shape(measured)
    tilted = shape < 0
    if "applicable" in simulated:  # a threshold-only solver does not answer tilted readings
        tilted &= simulated["applicable"].to_numpy().astype(bool)
    out = None
    if np.any(shape >= 0):
        out = threshold_grade(measured, simulated, shape, seed=seed)
    if tilted.any():
        D = np.abs(measured["lateral_displacement_over_L"].to_numpy()[tilted])
        S = np.abs(simulated["lateral_displacement_over_L"].to_numpy()[tilted])
        u_d = measured["lateral_displacement_over_L_sd"].to_numpy()[tilted]
        unum_name = "lateral_displacement_over_L_unum"
        u_n = simulated[unum_name].to_numpy()[tilted] if unum_name in simulated else None
        u_used = np.zeros_like(u_d) if u_n is None else np.where(np.isnan(u_n), 0.0, u_n)
        u_val = np.sqrt(u_d**2 + u_used**2)
        z = (S - D) / u_val
        tilt = judge(S - D, u_d, np.zeros_like(u_d), measured["sample_id"].to_numpy()[tilted],
                     u_n, np.isfinite(S))
        if out is None:
            out = xr.Dataset()
            out.attrs.update({"protocol": NAME, "kind": "score", **tilt.attrs(),
                              "max_abs_E_over_uval": float(np.nanmax(np.abs(z))),
                              "area_metric": float("nan"), "n_points": int(tilted.sum()),
                              "grade_rule": "tilted readings: " + GRADE_RULE,
                              "solver": str(simulated.attrs.get("solver", "")),
                              "variant": str(simulated.attrs.get("variant", ""))})
        out["tilt_point"] = ("tilt_point", np.flatnonzero(tilted))
        out["tilt_E"] = ("tilt_point", S - D, {"long_name": "S - D of |lateral| / L"})
        out["tilt_z"] = ("tilt_point", z)
        out.attrs["tilt_grade"] = tilt.grade
    return out
