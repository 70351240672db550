"""Stick-Slip protocol: a strip pushed against a rough floor while a load cell reads Q and P.

Observable: Q/P against Δy/L, descending to Δy = 0.33 L in steps then ascending; a run that slid
ends early. Raw 1 kHz load-cell series (a ``step`` column) are averaged per step: mean and
standard error of the samples of each step.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from physval_data.errors import CampaignError, Problem
from physval_data.io.campaign import Campaign
from physval_data.protocols.base import add_reduced, add_with_sd, provenance_attrs
from physval_data.uncertainty import propagate

NAME = "stick_slip"
OBSERVABLES = ("Q_over_P",)
FULL_DESCENT = 0.33
"""Maximum clamp displacement of a complete descent, as a fraction of L (seed, section 4.2)."""


def average_steps(measurements: pd.DataFrame) -> pd.DataFrame:
    """Average a raw load-cell series per (sample, step): mean and standard error.

    Parameters
    ----------
    measurements : pandas.DataFrame
        Rows with ``sample_id``, ``step``, ``clamp_displacement`` [m], ``Q`` [N], ``P`` [N]
        and their ``_sd`` columns (reading sds of single samples).

    Returns
    -------
    pandas.DataFrame
        One row per step, in first-seen order: means of the readings, and as sd of Q and P
        the standard error of the mean combined with the per-sample reading sd / √n.
    """
    frame = measurements.assign(_order=np.arange(len(measurements)))
    grouped = frame.groupby(["sample_id", "step"], sort=False)
    out = grouped.agg(
        clamp_displacement=("clamp_displacement", "mean"),
        clamp_displacement_sd=("clamp_displacement_sd", "mean"),
        Q=("Q", "mean"), Q_std=("Q", "std"), Q_sd=("Q_sd", "mean"),
        P=("P", "mean"), P_std=("P", "std"), P_sd=("P_sd", "mean"),
        count=("Q", "size"), row=("row", "min"), _order=("_order", "min"),
    )
    n = out["count"].to_numpy(dtype=float)
    for force in ("Q", "P"):
        scatter = np.nan_to_num(out[f"{force}_std"].to_numpy()) ** 2
        out[f"{force}_sd"] = np.sqrt((scatter + out[f"{force}_sd"].to_numpy() ** 2) / n)
    out = out.drop(columns=["Q_std", "P_std"]).sort_values("_order").reset_index()
    return out.drop(columns="_order")


def _phases(displacement: np.ndarray) -> np.ndarray:
    """Descending up to the deepest step, ascending after it."""
    phase = np.full(len(displacement), "descending", dtype=object)
    if len(displacement):
        phase[int(np.argmax(displacement)) + 1:] = "ascending"
    return phase


def reduce(campaign: Campaign) -> xr.Dataset:
    """Reduce a stick-slip campaign to Δy/L and Q/P per step with propagated sds.

    Parameters
    ----------
    campaign : Campaign
        A campaign of protocol ``stick_slip``; L comes from a ``length`` column or setting.

    Returns
    -------
    xarray.Dataset
        One point per loading step: ``clamp_displacement_over_L``, ``Q_over_P`` (with
        ``_sd``), ``phase``, the step means in SI; attribute ``slid`` says whether a run ended
        before the full descent, and where.
    """
    meas = campaign.measurements
    if "step" in meas.columns and meas["step"].notna().any():
        meas = average_steps(meas)
    if "length" not in meas.columns or meas["length"].isna().any():
        if "length" not in campaign.settings:
            raise CampaignError([Problem(str(campaign.path / "campaign.toml"), None, "length",
                                         "stick-slip needs the free length: a 'length' setting"
                                         " or a 'length' column")])
        meas = meas.assign(length=campaign.settings["length"], length_sd=0.0)
    pieces = []
    for _, group in meas.groupby("sample_id", sort=False):
        group = group.copy()
        if "phase" not in group.columns or (group["phase"] == "").any():
            group["phase"] = _phases(group["clamp_displacement"].to_numpy())
        pieces.append(group)
    meas = pd.concat(pieces, ignore_index=True)
    values = {n: meas[n].to_numpy(dtype=float) for n in ("clamp_displacement", "Q", "P", "length")}
    sds = {n: meas.get(n + "_sd", pd.Series(0.0, index=meas.index)).to_numpy(dtype=float)
           for n in values}
    ds = xr.Dataset(coords={"point": np.arange(len(meas))})
    ds["sample_id"] = ("point", meas["sample_id"].astype(str).to_numpy())
    ds["phase"] = ("point", meas["phase"].astype(str).to_numpy())
    ds["source_row"] = ("point", meas["row"].to_numpy(dtype=np.int64))
    for name, units in (("clamp_displacement", "m"), ("Q", "N"), ("P", "N"), ("length", "m")):
        add_with_sd(ds, name, "point", values[name], sds[name], units, name)
    add_reduced(ds, "clamp_displacement_over_L", *propagate(
        lambda clamp_displacement, length, **_: clamp_displacement / length, values, sds))
    add_reduced(ds, "Q_over_P", *propagate(lambda Q, P, **_: Q / P, values, sds))
    ds.attrs.update(provenance_attrs(campaign))
    slid = []
    for sample, group in meas.groupby("sample_id", sort=False):
        deepest = float((group["clamp_displacement"] / group["length"]).max())
        if deepest < FULL_DESCENT - 0.5 * float((group["clamp_displacement_sd"] if
                                                  "clamp_displacement_sd" in group else 0).max()
                                                 / group["length"].min() + 0.01):
            slid.append(f"{sample} at Delta_y/L = {deepest:.3f}")
    ds.attrs["slid"] = "; ".join(slid) if slid else "none"
    ds.attrs["observables"] = ",".join(OBSERVABLES)
    ds.attrs["control"] = "clamp_displacement_over_L"
    return ds
