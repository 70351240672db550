"""Cantilever protocol: a strip or rod clamped horizontally sags under its own weight.

Observable: the drop H and reach W of the free end against the gravito-bending parameter Γ
(Romero et al. 2021, section 4.2 of the supplementary).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from physval_data.io.campaign import Campaign
from physval_data.protocols.base import (
    add_reduced,
    gravito_bending,
    new_dataset,
    out_of_bounds_warnings,
    per_point,
)
from physval_data.uncertainty import propagate

NAME = "cantilever"
OBSERVABLES = ("H_over_L", "W_over_L", "H_over_W")
"""Dimensionless observables a simulation is compared on (H/W is the headline one)."""


def _inputs(campaign: Campaign) -> tuple[dict, dict]:
    """Nominal values and sds of every input of the reduction, per point."""
    meas = campaign.measurements
    values: dict[str, np.ndarray] = {}
    sds: dict[str, np.ndarray] = {}
    for name in ("length", "H", "W"):
        values[name] = meas[name].to_numpy(dtype=float)
        sds[name] = meas[name + "_sd"].to_numpy(dtype=float)
    for name in ("density", "young_modulus", "poisson_ratio", "thickness", "diameter"):
        values[name], sds[name] = per_point(campaign, name, default=np.nan)
    section = campaign.samples["cross_section"].reindex(meas["sample_id"]).to_numpy()
    values["is_circle"] = (section == "circle").astype(float)
    return values, sds


def _gamma(length, density, young_modulus, poisson_ratio, thickness, diameter, is_circle, **_):
    return gravito_bending(length, density, young_modulus, poisson_ratio, thickness, diameter,
                           is_circle > 0.5)


def reduce(campaign: Campaign) -> xr.Dataset:
    """Reduce a cantilever campaign to Γ, H/L, W/L, H/W with propagated sds.

    Parameters
    ----------
    campaign : Campaign
        A campaign of protocol ``cantilever``.

    Returns
    -------
    xarray.Dataset
        Measured dataset: readings in SI, sample values, and the dimensionless ``gamma``,
        ``H_over_L``, ``W_over_L``, ``H_over_W`` each with its ``_sd``. ``gamma_sd`` holds the
        material and length uncertainty; the ratios' sds hold the reading uncertainty.
    """
    values, sds = _inputs(campaign)
    ds = new_dataset(campaign)
    add_reduced(ds, "gamma", *propagate(_gamma, values, sds))
    ratios = {
        "H_over_L": lambda H, length, **_: H / length,
        "W_over_L": lambda W, length, **_: W / length,
        "H_over_W": lambda H, W, **_: H / W,
    }
    for name, function in ratios.items():
        add_reduced(ds, name, *propagate(function, values, sds))
    chord = lambda H, W, length, **_: np.hypot(H, W) - length  # noqa: E731
    excess, excess_sd = propagate(chord, values, sds)
    campaign.warnings.extend(
        out_of_bounds_warnings(campaign, excess, excess_sd, "free end farther than L from the clamp")
    )
    natural, natural_sd = per_point(campaign, "natural_curvature", default=0.0)
    ds["natural_curvature_L"] = ("point", natural * values["length"], {
        "units": "1", "long_name": "natural curvature times free length (positive curls up)"})
    ds.attrs["observables"] = ",".join(OBSERVABLES)
    ds.attrs["control"] = "gamma"
    return ds


def sweep_inputs(measured: xr.Dataset) -> pd.DataFrame:
    """The physical cases a simulator must run to match a measured cantilever dataset.

    Parameters
    ----------
    measured : xarray.Dataset
        A reduced cantilever dataset.

    Returns
    -------
    pandas.DataFrame
        One row per measured point, SI columns: ``point``, ``sample_id``, ``cross_section``,
        ``length`` [m], ``thickness`` [m], ``width`` [m], ``diameter`` [m], ``density``
        [kg/m^3], ``young_modulus`` [Pa], ``poisson_ratio``, ``natural_curvature`` [1/m],
        ``gravity`` [m/s^2], and the derived ``bending_rigidity`` [N m^2], ``mass_per_length``
        [kg/m] and ``gamma``. Simulators report ``H`` and ``W`` [m] for each row.
    """
    samples = measured.drop_dims("point").to_dataframe()
    rows = pd.DataFrame({
        "point": measured["point"].to_numpy(),
        "sample_id": measured["sample_id"].to_numpy().astype(str),
        "length": measured["length"].to_numpy(),
    })
    columns = ["cross_section", "thickness", "width", "diameter", "density", "young_modulus",
               "poisson_ratio", "natural_curvature"]
    for column in columns:
        if column in samples.columns:
            rows[column] = samples[column].reindex(rows["sample_id"]).to_numpy()
        else:
            rows[column] = 0.0 if column == "natural_curvature" else np.nan
    rows["natural_curvature"] = rows["natural_curvature"].fillna(0.0)
    rows["gravity"] = float(measured.attrs.get("gravity", 9.80665))
    circle = rows["cross_section"] == "circle"
    plate = rows["young_modulus"] * rows["thickness"] ** 3 / (12 * (1 - rows["poisson_ratio"] ** 2))
    rows["bending_rigidity"] = np.where(
        circle, rows["young_modulus"] * np.pi * rows["diameter"] ** 4 / 64, plate * rows["width"]
    )
    rows["mass_per_length"] = rows["density"] * np.where(
        circle, np.pi * rows["diameter"] ** 2 / 4, rows["thickness"] * rows["width"]
    )
    rows["gamma"] = (
        rows["mass_per_length"] * rows["gravity"] * rows["length"] ** 3 / rows["bending_rigidity"]
    )
    return rows
