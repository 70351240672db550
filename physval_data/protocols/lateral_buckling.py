"""Lateral Buckling protocol: a strip clamped with its width vertical (or tilted by α).

Observable: the lateral displacement of the free end against Γ* = ρ g h L³ / D and w/L; the
tilted variant records it against the clamp tilt α from the vertical (seed, section 5).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from physval_data.io.campaign import Campaign
from physval_data.protocols.base import add_reduced, gravito_bending, new_dataset, per_point
from physval_data.uncertainty import propagate

NAME = "lateral_buckling"
OBSERVABLES = ("lateral_displacement_over_L",)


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
    ds.attrs["observables"] = ",".join(OBSERVABLES)
    ds.attrs["control"] = "gamma_star"
    return ds
