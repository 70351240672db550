"""Bend-Twist protocol: a naturally curved rod hanging from a vertical clamp, 2D or 3D.

Observable: the planar/3D shape against the free length; axes Γ = ρ g S L³ / B and κ ℓ_g with
ℓ_g = (B / (ρ g S))^(1/3) (Miller et al. 2014).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from physval_data.errors import CampaignError, Problem
from physval_data.io.campaign import Campaign
from physval_data.protocols.base import add_reduced, gravito_bending, new_dataset, per_point
from physval_data.uncertainty import propagate

NAME = "bend_twist"
OBSERVABLES = ("is_3d",)


def reduce(campaign: Campaign) -> xr.Dataset:
    """Reduce a bend-twist campaign to Γ, κ ℓ_g and the observed shape.

    Parameters
    ----------
    campaign : Campaign
        A campaign of protocol ``bend_twist``; samples need ``natural_curvature``.

    Returns
    -------
    xarray.Dataset
        Measured dataset with ``gamma``, ``kappa_lg`` (each with ``_sd``), ``shape`` and
        ``is_3d`` (1 for 3D, 0 for planar).
    """
    if "natural_curvature" not in campaign.samples.columns or campaign.samples[
        "natural_curvature"
    ].isna().any():
        raise CampaignError([Problem(str(campaign.path / "samples.csv"), None,
                                     "natural_curvature", "required for the bend-twist protocol")])
    meas = campaign.measurements
    values = {"length": meas["length"].to_numpy(dtype=float)}
    sds = {"length": meas["length_sd"].to_numpy(dtype=float)}
    for name in ("density", "young_modulus", "poisson_ratio", "thickness", "diameter",
                 "natural_curvature"):
        values[name], sds[name] = per_point(campaign, name, default=np.nan)
    section = campaign.samples["cross_section"].reindex(meas["sample_id"]).to_numpy()
    values["is_circle"] = (section == "circle").astype(float)

    def gamma(length, density, young_modulus, poisson_ratio, thickness, diameter, is_circle, **_):
        return gravito_bending(length, density, young_modulus, poisson_ratio, thickness,
                               diameter, is_circle > 0.5)

    def kappa_lg(natural_curvature, length, **kw):
        return natural_curvature * length * gamma(length=length, **kw) ** (-1.0 / 3.0)

    ds = new_dataset(campaign)
    add_reduced(ds, "gamma", *propagate(gamma, values, sds))
    add_reduced(ds, "kappa_lg", *propagate(kappa_lg, values, sds))
    ds["is_3d"] = ("point", (meas["shape"] == "3D").to_numpy(dtype=np.int8),
                   {"units": "1", "long_name": "observed 3D shape (1) or planar (0)"})
    ds.attrs["observables"] = ",".join(OBSERVABLES)
    ds.attrs["control"] = "gamma"
    return ds
