"""Building a dimensionless dataset from a campaign: what every protocol's reduction shares.

The dataset has a ``point`` dimension (one measurement row each, with its ``sample_id``) and a
``sample`` dimension (material and geometry of each sample). Every variable ``X`` with an
uncertainty has a sibling ``X_sd`` linked through the CF ``ancillary_variables`` attribute.
"""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np
import pandas as pd
import xarray as xr

import physval_data
from physval_data.io.campaign import Campaign
from physval_data.schema import REDUCED_VARIABLES, measurement_columns, sample_columns
from physval_data.uncertainty import FIRST_ORDER_METHOD
from physval_data.units import SI_UNITS, STANDARD_GRAVITY

MATERIAL_INPUTS = ("thickness", "width", "diameter", "density", "young_modulus", "poisson_ratio")
"""Sample values whose standard deviations are propagated into the reduced quantities."""


def per_point(campaign: Campaign, name: str, default: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A sample column broadcast to the measurement points, with its standard deviation."""
    samples = campaign.samples
    ids = campaign.measurements["sample_id"]
    if name not in samples.columns:
        return np.full(len(ids), default), np.zeros(len(ids))
    value = samples[name].reindex(ids).to_numpy(dtype=float)
    value = np.where(np.isnan(value), default, value)
    sd_name = name + "_sd"
    sd = samples[sd_name].reindex(ids).to_numpy(dtype=float) if sd_name in samples else 0 * value
    return value, np.nan_to_num(sd)


def gravito_bending(
    length: np.ndarray, density: np.ndarray, young_modulus: np.ndarray, poisson_ratio: np.ndarray,
    thickness: np.ndarray, diameter: np.ndarray, is_circle: np.ndarray,
    gravity: float = STANDARD_GRAVITY,
) -> np.ndarray:
    """Gravito-bending parameter Γ = ρ g S L³ / B.

    Parameters
    ----------
    length : array
        Free length L. [m]
    density : array
        Mass density ρ. [kg/m^3]
    young_modulus : array
        Young's modulus E. [Pa]
    poisson_ratio : array
        Poisson's ratio ν (used for rectangles: plate rigidity). [-]
    thickness : array
        Thickness h of rectangles. [m]
    diameter : array
        Diameter d of circles. [m]
    is_circle : array of bool
        True for circular sections (B = E π d⁴/64), False for strips (B = D w,
        D = E h³/(12(1 − ν²))).
    gravity : float
        Acceleration of gravity. [m/s^2]

    Returns
    -------
    array
        Γ = 12 (1 − ν²) ρ g L³ / (E h²) for strips, 16 ρ g L³ / (E d²) for circles. [-]
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        strip = 12.0 * (1.0 - poisson_ratio**2) * density * gravity * length**3 / (
            young_modulus * thickness**2
        )
        rod = 16.0 * density * gravity * length**3 / (young_modulus * diameter**2)
    return np.where(is_circle, rod, strip)


def new_dataset(campaign: Campaign) -> xr.Dataset:
    """An empty dataset with the campaign's provenance, points, samples and readings in SI."""
    meas = campaign.measurements.reset_index(drop=True)
    samples = campaign.samples.reset_index(drop=True)
    ds = xr.Dataset(
        coords={
            "point": ("point", np.arange(len(meas)), {"long_name": "measurement point"}),
            "sample": ("sample", samples["sample_id"].astype(str).to_numpy(),
                       {"long_name": "sample identifier"}),
        }
    )
    ds["sample_id"] = ("point", meas["sample_id"].astype(str).to_numpy(),
                       {"long_name": "sample of each measurement point"})
    ds["source_row"] = ("point", meas["row"].to_numpy(dtype=np.int64),
                        {"long_name": "row of measurements.csv as a spreadsheet shows it"})
    specs = measurement_columns(campaign.protocol)
    for name, spec in specs.items():
        if name == "sample_id" or name not in meas.columns:
            continue
        if spec.is_text:
            ds[name] = ("point", meas[name].astype(str).to_numpy(), {"long_name": spec.long_name})
            continue
        units = SI_UNITS[spec.dimension]
        add_with_sd(ds, name, "point", meas[name].to_numpy(dtype=float),
                    meas[name + "_sd"].to_numpy(dtype=float) if spec.has_sd else None,
                    units, spec.long_name)
    for name, spec in sample_columns().items():
        if name == "sample_id" or name not in samples.columns:
            continue
        if spec.is_text:
            ds[name] = ("sample", samples[name].astype(str).to_numpy(),
                        {"long_name": spec.long_name})
            continue
        add_with_sd(ds, name, "sample", samples[name].to_numpy(dtype=float),
                    samples[name + "_sd"].to_numpy(dtype=float), SI_UNITS[spec.dimension],
                    spec.long_name)
    for file, columns in campaign.extra_columns.items():
        table = meas if file == "measurements.csv" else samples
        dim = "point" if file == "measurements.csv" else "sample"
        for column in columns:
            ds[f"extra_{column}"] = (dim, table[column].to_numpy(),
                                     {"long_name": f"extra column '{column}' of {file}"})
    ds.attrs.update(provenance_attrs(campaign))
    return ds


def add_with_sd(
    ds: xr.Dataset, name: str, dim: str, value: np.ndarray, sd: np.ndarray | None,
    units: str, long_name: str,
) -> None:
    """Add ``name`` (and ``name_sd`` linked by ``ancillary_variables``) to a dataset."""
    attrs = {"units": units, "long_name": long_name}
    if sd is not None:
        attrs["ancillary_variables"] = f"{name}_sd"
        ds[f"{name}_sd"] = (dim, np.asarray(sd, dtype=float), {
            "units": units, "long_name": f"standard deviation of {long_name}",
            "standard_name_modifier": "standard_error",
        })
    ds[name] = (dim, np.asarray(value, dtype=float), attrs)


def add_reduced(ds: xr.Dataset, name: str, value: np.ndarray, sd: np.ndarray) -> None:
    """Add a dimensionless reduced variable of :data:`REDUCED_VARIABLES` with its sd."""
    units, long_name = REDUCED_VARIABLES[name]
    add_with_sd(ds, name, "point", value, sd, units, long_name)


def provenance_attrs(campaign: Campaign) -> dict[str, str | int]:
    """Global attributes: what, from which files (sha256), by which version, when, synthetic."""
    attrs: dict[str, str | int] = {
        "Conventions": "CF-1.8",
        "title": campaign.title,
        "protocol": campaign.protocol,
        "kind": "measured",
        "source": "synthetic" if campaign.synthetic else "measured",
        "synthetic": int(campaign.synthetic),
        "physval_version": physval_data.__version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "campaign_digest": campaign.content_digest(),
        "uncertainty_method": FIRST_ORDER_METHOD,
    }
    for key in ("generator", "seed"):
        if key in campaign.metadata:
            attrs[key] = str(campaign.metadata[key])
    for file, digest in campaign.sources.items():
        attrs[f"sha256_{file}"] = digest
    for key, value in campaign.settings.items():
        attrs[f"setting_{key}"] = float(value)
    return attrs


def out_of_bounds_warnings(
    campaign: Campaign, excess: np.ndarray, excess_sd: np.ndarray, what: str
) -> list[str]:
    """Warnings for readings beyond a physical bound by more than 3 sd (never dropped)."""
    rows = campaign.measurements["row"].to_numpy()
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(excess_sd > 0, excess / excess_sd, np.where(excess > 0, np.inf, 0.0))
    return [
        f"measurements.csv, row {int(r)}: {what} by {e:.3g} m ({zz:.1f} sd); kept"
        for r, e, zz in zip(rows, excess, z, strict=True)
        if e > 0 and zz > 3
    ]


def as_frame(ds: xr.Dataset) -> pd.DataFrame:
    """The point-indexed variables of a dataset as a table (for export)."""
    return ds.drop_dims("sample", errors="ignore").to_dataframe()
