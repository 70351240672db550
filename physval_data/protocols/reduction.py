"""Building a dimensionless dataset from a campaign: what every protocol's reduction shares.

The dataset has a ``point`` dimension (one measurement row each, with its ``sample_id``) and a
``sample`` dimension (material and geometry of each sample). Every variable ``X`` with an
uncertainty has a sibling ``X_sd`` linked through the CF ``ancillary_variables`` attribute.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import xarray as xr

import physval_data
from physval_data.errors import Problem
from physval_data.io.tables import unit_label
from physval_data.protocols.registry import get_protocol, protocol_registry
from physval_data.schema import (
    PHYSICAL_LIMITS,
    REDUCED_INPUTS,
    REDUCED_VARIABLES,
    sample_columns,
)
from physval_data.uncertainty import FIRST_ORDER_METHOD
from physval_data.units import SI_UNITS, STANDARD_GRAVITY

if TYPE_CHECKING:
    from physval_data.io.campaign import Campaign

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
    variables: dict[str, tuple] = {}
    variables["sample_id"] = ("point", meas["sample_id"].astype(str).to_numpy(),
                              {"long_name": "sample of each measurement point"})
    variables["source_row"] = ("point", meas["row"].to_numpy(dtype=np.int64),
                               {"long_name": "row of measurements.csv as a spreadsheet shows it"})
    specs = get_protocol(campaign.protocol).column_specs()
    for name, spec in specs.items():
        if name == "sample_id" or name not in meas.columns:
            continue
        if spec.is_text:
            variables[name] = ("point", meas[name].astype(str).to_numpy(),
                               {"long_name": spec.long_name})
            continue
        units = SI_UNITS[spec.dimension]
        variables.update(with_sd(
            name, "point", meas[name].to_numpy(dtype=float),
            meas[name + "_sd"].to_numpy(dtype=float) if spec.has_sd else None,
            units, spec.long_name))
    for name, spec in sample_columns().items():
        if name == "sample_id" or name not in samples.columns:
            continue
        if spec.is_text:
            variables[name] = ("sample", samples[name].astype(str).to_numpy(),
                               {"long_name": spec.long_name})
            continue
        variables.update(with_sd(
            name, "sample", samples[name].to_numpy(dtype=float),
            samples[name + "_sd"].to_numpy(dtype=float), SI_UNITS[spec.dimension],
            spec.long_name))
    for file, columns in campaign.extra_columns.items():
        table = meas if file == "measurements.csv" else samples
        dim = "point" if file == "measurements.csv" else "sample"
        for column in columns:
            variables[f"extra_{column}"] = (dim, table[column].to_numpy(),
                                            {"long_name": f"extra column '{column}' of {file}"})
    ds.update(variables)  # one merge: a merge per variable cost O(variables) each
    ds.attrs.update(provenance_attrs(campaign))
    return ds


def with_sd(name: str, dim: str, value: np.ndarray, sd: np.ndarray | None, units: str,
            long_name: str) -> dict[str, tuple]:
    """``name`` (and ``name_sd``, linked by ``ancillary_variables``) as dataset variables
    ``{name: (dim, values, attrs)}``, the sd first."""
    attrs = {"units": units, "long_name": long_name}
    variables: dict[str, tuple] = {}
    if sd is not None:
        attrs["ancillary_variables"] = f"{name}_sd"
        variables[f"{name}_sd"] = (dim, np.asarray(sd, dtype=float), {
            "units": units, "long_name": f"standard deviation of {long_name}",
            "standard_name_modifier": "standard_error",
        })
    variables[name] = (dim, np.asarray(value, dtype=float), attrs)
    return variables


def add_with_sd(
    ds: xr.Dataset, name: str, dim: str, value: np.ndarray, sd: np.ndarray | None,
    units: str, long_name: str,
) -> None:
    """Add ``name`` (and ``name_sd`` linked by ``ancillary_variables``) to a dataset."""
    ds.update(with_sd(name, dim, value, sd, units, long_name))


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


WARN_SD = 3.0
"""A reading beyond a physical bound by more than this many sds is warned about, and kept."""

REFUSE_SD = 10.0
"""Beyond a physical bound by more than this many sds a reading is refused (a typing mistake:
columns swapped, a wrong unit), unless ingest is told to keep it (``--keep-outliers``)."""

EXACT_CAUSE = ("state the readings' uncertainty ([uncertainty] or a _sd column), or check"
               " them?")
"""The likely cause of an exact reading (sd 0) beyond a physical bound."""

KEEP_OUTLIERS_HINT = "refused: correct it, or keep it with 'physval ingest --keep-outliers'"
"""How a refused outlier's message ends."""


def check_physical_bound(
    campaign: Campaign, rows: np.ndarray, excess: np.ndarray, excess_sd: np.ndarray,
    what: str, bound: str, cause: str | np.ndarray, unit: str = "m",
) -> None:
    """Sort the readings beyond a physical bound into the three bands.

    Within :data:`WARN_SD` sds of the bound a reading is accepted silently; from there to
    :data:`REFUSE_SD` sds it is kept with a warning naming its row (``campaign.warnings``);
    beyond, it is an outlier (``campaign.outliers``) naming the row, the bound and the likely
    cause, which ingest refuses unless told to keep it.

    Parameters
    ----------
    campaign : Campaign
        The campaign being reduced; its ``warnings`` and ``outliers`` grow.
    rows : array of int
        Spreadsheet row of ``measurements.csv`` of each point.
    excess : array
        How far each point is beyond the bound (≤ 0: within it). [unit]
    excess_sd : array
        Standard deviation of ``excess``. [unit]
    what : str
        The violation in words ("free end farther than L from the clamp").
    bound : str
        The bound as a formula ("sqrt(H^2 + W^2) <= L").
    cause : str or array of str
        The likely cause, per point or for all.
    unit : str
        Unit of ``excess`` in messages.
    """
    excess = np.asarray(excess, dtype=float)
    excess_sd = np.asarray(excess_sd, dtype=float)
    causes = np.broadcast_to(np.asarray(cause, dtype=object), excess.shape)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        z = np.where(excess_sd > 0, excess / excess_sd, np.where(excess > 0, np.inf, 0.0))
    label = str(campaign.path / "measurements.csv")
    for row, e, zz, why in zip(rows, excess, z, causes, strict=True):
        if not (e > 0 and zz > WARN_SD):
            continue
        text = f"{what} by {e:.3g} {unit}".rstrip()
        if np.isfinite(zz):
            text += f", {zz:.1f} sd beyond the bound {bound}"
        else:
            text += f" beyond the bound {bound}, readings without uncertainty"
            why = EXACT_CAUSE
        if zz > REFUSE_SD:
            campaign.outliers.append(Problem(label, int(row), None,
                                             f"{text} (over {REFUSE_SD:g} sd): {why}"))
        else:
            campaign.warnings.append(f"measurements.csv, row {int(row)}: {text}; kept")


@dataclass(frozen=True)
class _Input:
    """One input of a point's reduction, located for a message."""

    name: str
    value: float  # SI
    unit: str
    file: str
    row: int | None
    header: str


def _column_specs() -> dict:
    """Every column spec of samples.csv and of every protocol's measurements.csv, by name."""
    specs = dict(sample_columns())
    for protocol in protocol_registry():
        specs.update(protocol.column_specs())
    return specs


def _input_of(ds: xr.Dataset, campaign: Campaign, name: str, point: int) -> _Input | None:
    """The input ``name`` of point ``point``, located in its file, or None if absent."""
    if name not in ds.data_vars:
        return None
    var = ds[name]
    spec = _column_specs().get(name)
    unit = unit_label(spec.dimension) if spec is not None else ""
    if var.dims == ("point",):
        headers = campaign.headers.get("measurements.csv", {})
        if name not in headers and name in campaign.settings:
            return _Input(name, float(campaign.settings[name]), unit, "campaign.toml", None, name)
        return _Input(name, float(var.values[point]), unit, "measurements.csv",
                      int(ds["source_row"].values[point]), headers.get(name, name))
    if var.dims == ("sample",):
        sample = str(ds["sample_id"].values[point])
        position = int(np.flatnonzero(ds["sample"].values.astype(str) == sample)[0])
        return _Input(name, float(var.values[position]), unit, "samples.csv", position + 2,
                      campaign.headers.get("samples.csv", {}).get(name, name))
    return None


def _extremeness(item: _Input) -> float:
    """How far an input is from anything a reduction handles: decades from the middle of its
    dimension's physical range (Poisson's ratio through 1 - ν²); inf for 0 or non-finite."""
    value = 1.0 - item.value**2 if item.name == "poisson_ratio" else item.value
    if not np.isfinite(value) or value == 0.0:
        return np.inf
    spec = _column_specs().get(item.name)
    limits = PHYSICAL_LIMITS.get(spec.dimension) if spec is not None else None
    middle = 0.5 * (np.log10(limits[0]) + np.log10(limits[1])) if limits else 0.0
    return abs(float(np.log10(abs(value))) - middle)


def non_finite_problems(campaign: Campaign, ds: xr.Dataset) -> list[Problem]:
    """One problem per point where a reduced quantity or its sd is not a finite number.

    Each names the file, spreadsheet row and column of the input most likely behind it (a zero
    divisor, Poisson's ratio ±1, or else the value farthest from its physical range), that
    input's value and the quantities that are not finite (Γ, its sd, ...). Any other float
    that is not finite (which no valid input should give) is named by its variable.
    """
    found: dict[tuple, list[str]] = {}
    checked: set[str] = set()
    for name, (symbol, inputs) in REDUCED_INPUTS.items():
        if name not in ds:
            continue
        checked.update((name, f"{name}_sd"))
        value = ds[name].values.astype(float)
        sd = ds[f"{name}_sd"].values.astype(float) if f"{name}_sd" in ds else 0.0 * value
        for point in np.flatnonzero(~np.isfinite(value) | ~np.isfinite(sd)):
            located = [i for i in (_input_of(ds, campaign, n, point) for n in inputs) if i]
            culprit = max(located, key=_extremeness, default=None)
            labels = found.setdefault((int(ds["source_row"].values[point]), culprit), [])
            if not np.isfinite(value[point]):
                labels.append(f"{symbol} ({value[point]})")
            if not np.isfinite(sd[point]):
                labels.append(f"the sd of {symbol} ({sd[point]})")
    meas_label = str(campaign.path / "measurements.csv")
    problems = []
    for (row, culprit), labels in found.items():
        text = f"not a finite number: {' and '.join(labels)}"
        if culprit is None:
            problems.append(Problem(meas_label, row, None, text))
            continue
        if culprit.file != "measurements.csv":
            text += f" at measurements.csv row {row}"
        text += (f", from {culprit.name} = {culprit.value:.3g} {culprit.unit}".rstrip()
                 + " (overflow or division by zero)")
        problems.append(Problem(str(campaign.path / culprit.file), culprit.row, culprit.header,
                                text))
    for name, var in ds.data_vars.items():
        if name in checked or var.dtype.kind != "f":
            continue
        values = var.values
        # NaN is a missing cell of a sample value or of an extra column; never an infinity.
        missing_allowed = var.dims != ("point",) or name.startswith("extra_")
        bad = np.isinf(values) | (False if missing_allowed else np.isnan(values))
        if bad.any():
            problems.append(Problem(meas_label, None, None,
                                    f"variable {name} would hold {int(bad.sum())} value(s) that"
                                    " are not finite numbers"))
    return problems


def as_frame(ds: xr.Dataset) -> pd.DataFrame:
    """The point-indexed variables of a dataset as a table (for export)."""
    return ds.drop_dims("sample", errors="ignore").to_dataframe()
