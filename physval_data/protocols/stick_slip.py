"""Stick-Slip protocol: a strip pushed against a rough floor while a load cell reads Q and P.

Observable: Q/P against Δy/L, descending to Δy = 0.33 L in steps then ascending; a run that slid
ends early. Raw 1 kHz load-cell series (a ``step`` column) are averaged per step: mean and
standard error of the samples of each step.

Conventions (shared with :mod:`physval_data.reference.stuck_elastica`): ``clamp_angle`` is the
clamp direction below the horizontal, pointing toward the floor; Δy is measured from the first
contact of the hanging strip's tip with the floor, and ``clamp_height`` is the clamp height at
that moment (informative: the reference derives it from the strip's sag). Q is the tangential
force of the strip on the floor, positive away from the clamp; P the normal force, positive
pressing down.

Grades (:func:`grade_stick_slip`): a solver must (1) keep the tip still where the reference
sticks (tip displacement from first contact below ``DRIFT_TOLERANCE`` L up to the reference
onset of sliding), (2) have moved it by more than that where the reference has slid, and
(3) follow Q/P within u_val (the rule of :mod:`physval_data.scoring`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from physval_data.errors import CampaignError, Problem
from physval_data.io.campaign import Campaign
from physval_data.protocols.base import (
    add_reduced,
    add_with_sd,
    check_physical_bound,
    provenance_attrs,
)
from physval_data.schema import sample_columns
from physval_data.uncertainty import propagate
from physval_data.units import SI_UNITS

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
    n = out["count"].to_numpy().astype(float)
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
    values = {n: meas[n].to_numpy().astype(float)
              for n in ("clamp_displacement", "Q", "P", "length")}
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
    _check_bounds(campaign, meas["row"].to_numpy(), values, sds)
    ds.attrs.update(provenance_attrs(campaign))
    slid = []
    for sample, group in meas.groupby("sample_id", sort=False):
        dy = (group["clamp_displacement"] / group["length"]).to_numpy(dtype=float)
        deepest = float(dy.max())
        steps = np.diff(dy[: int(np.argmax(dy)) + 1])
        step = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.0
        # A run that slid stopped its descent more than one step short of the full one (a
        # complete descent in steps of s ends within s of FULL_DESCENT).
        if deepest < FULL_DESCENT - max(step, 0.005):
            slid.append(f"{sample} at Delta_y/L = {deepest:.3f}")
    ds.attrs["slid"] = "; ".join(slid) if slid else "none"
    ds.attrs["observables"] = ",".join(OBSERVABLES)
    ds.attrs["control"] = "clamp_displacement_over_L"
    _add_samples(ds, campaign)
    return ds


def _check_bounds(campaign: Campaign, rows: np.ndarray, values: dict, sds: dict) -> None:
    """Physical bounds of a step: the floor only pushes (P ≥ 0), the clamp stays above it (Δy ≤
    clamp height). Not |Q| ≤ μ P: the stated μ is an input the diagnosis tests, not a bound."""
    P, Q = values["P"], values["Q"]
    check_physical_bound(
        campaign, rows, -P, sds["P"], "normal force pulling on the strip", "P >= 0",
        np.where(np.abs(Q) > np.abs(P), "Q and P typed in each other's columns?",
                 "P's sign reversed (positive pressing down)?"), unit="N")
    check_physical_bound(
        campaign, rows, values["clamp_displacement"] - campaign.settings["clamp_height"],
        sds["clamp_displacement"], "clamp moved below the floor",
        "clamp_displacement <= clamp_height", "a unit mistake in clamp_displacement or"
        " clamp_height?")


def _add_samples(ds: xr.Dataset, campaign: Campaign) -> None:
    """The ``sample`` dimension: material and geometry of each sample, SI, with sds."""
    samples = campaign.samples.reset_index(drop=True)
    ds.coords["sample"] = ("sample", samples["sample_id"].astype(str).to_numpy(),
                           {"long_name": "sample identifier"})
    for name, spec in sample_columns().items():
        if name == "sample_id" or name not in samples.columns:
            continue
        if spec.is_text:
            ds[name] = ("sample", samples[name].astype(str).to_numpy(),
                        {"long_name": spec.long_name})
            continue
        sd = samples.get(name + "_sd", pd.Series(0.0, index=samples.index))
        add_with_sd(ds, name, "sample", samples[name].to_numpy().astype(float),
                    np.nan_to_num(sd.to_numpy(dtype=float)), SI_UNITS[spec.dimension],
                    spec.long_name)


# --- simulation interface and grades ------------------------------------------------------------

SCORED_OBSERVABLE = "Q_over_P"
GRADE_RULE_VERSION = "stick-slip v3"
"""Version of :func:`grade_stick_slip`'s rule (part of a stored grade's digest)."""
"""The observable the z-part of the grade is computed on."""

DRIFT_TOLERANCE = 1e-3
"""Largest tip displacement along the floor, as a fraction of L, of a tip that sticks
(0.2 mm on the seed's 0.2 m strip, about what the rig's camera resolves)."""

MIN_NORMAL_SD = 3.0
"""Q/P is scored only where the measured P exceeds this many of its sds (at Δy ≈ 0 both
forces vanish and their ratio is noise)."""

REFERENCE_DEGREE = 24
"""Chebyshev degree of the reference used in grades (Q/P converged to ~1e-7 there)."""


def step_duration(dy: np.ndarray, duration: float) -> float:
    """Duration of one loading step when a full 0 → 0.33 L → 0 cycle lasts ``duration``.

    Parameters
    ----------
    dy : array
        The sample's clamp displacements over L, in loading order. [-]
    duration : float
        Simulated time of a full cycle (the seed simulates 60 s). [s]

    Returns
    -------
    float
        ``duration / (2 · 0.33 / δ + 1)`` with δ the median non-zero step of ``dy``. [s]
    """
    steps = np.abs(np.diff(np.concatenate(([0.0], np.asarray(dy, dtype=float)))))
    steps = steps[steps > 1e-9]
    delta = float(np.median(steps)) if len(steps) else FULL_DESCENT
    return float(duration / (2.0 * round(FULL_DESCENT / delta) + 1.0))


def sweep_inputs(measured: xr.Dataset) -> pd.DataFrame:
    """The cases a simulator must run: one row per measured point, in loading order.

    Parameters
    ----------
    measured : xarray.Dataset
        A reduced stick-slip dataset.

    Returns
    -------
    pandas.DataFrame
        SI columns ``point``, ``sample_id``, ``phase``, ``clamp_displacement`` [m], ``length``
        [m], ``thickness`` [m], ``width`` [m], ``density`` [kg/m^3], ``young_modulus`` [Pa],
        ``poisson_ratio``, ``gravity`` [m/s^2], ``clamp_angle`` [rad] (below the horizontal),
        ``friction_coefficient``, and the derived ``bending_rigidity`` [N m^2] (plate rigidity
        times width), ``mass_per_length`` [kg/m] and ``gamma``. A simulator goes through each
        sample's rows in order (the loading path) and reports Q/P at each.
    """
    rows = pd.DataFrame({
        "point": measured["point"].to_numpy(),
        "sample_id": measured["sample_id"].to_numpy().astype(str),
        "phase": measured["phase"].to_numpy().astype(str),
        "clamp_displacement": measured["clamp_displacement"].to_numpy().astype(float),
        "length": measured["length"].to_numpy().astype(float),
    })
    samples = measured.drop_dims("point").to_dataframe() if "sample" in measured.dims else None
    for column in ("thickness", "width", "density", "young_modulus", "poisson_ratio"):
        if samples is None or column not in samples.columns:
            rows[column] = np.nan
        else:
            rows[column] = samples[column].reindex(rows["sample_id"]).to_numpy()
    rows["gravity"] = float(measured.attrs.get("gravity", 9.80665))
    rows["clamp_angle"] = float(measured.attrs["setting_clamp_angle"])
    rows["friction_coefficient"] = float(measured.attrs["setting_friction_coefficient"])
    rows["bending_rigidity"] = (rows["young_modulus"] * rows["thickness"] ** 3
                                / (12 * (1 - rows["poisson_ratio"] ** 2)) * rows["width"])
    rows["mass_per_length"] = rows["density"] * rows["thickness"] * rows["width"]
    rows["gamma"] = (rows["mass_per_length"] * rows["gravity"] * rows["length"] ** 3
                     / rows["bending_rigidity"])
    return rows


def simulated_dataset(inputs: pd.DataFrame, runs: dict, solver: str, variant: dict) -> xr.Dataset:
    """A simulated stick-slip dataset on the measured ``point`` grid, with the time series.

    Parameters
    ----------
    inputs : pandas.DataFrame
        The sweep of :func:`sweep_inputs`.
    runs : dict
        sample_id -> ``(run, time_unit, force_unit)``: a :class:`solvers.friction.StickSlipRun`
        like object (dimensionless per-point ``Q_over_P``, ``drift``, ``slip``, ``converged``,
        ``message``; series ``time``, ``tip_x``, ``tip_z``, ``Q``, ``P``, ``case``), the time
        unit [s] and the force unit [N] it is expressed in.
    solver : str
        Solver name.
    variant : dict
        Variant parameters it ran with.

    Returns
    -------
    xarray.Dataset
        Per point ``Q_over_P``, ``tip_drift_over_L`` (over the hold), ``tip_slip_over_L``
        (from first contact), ``converged``, ``applicable``; along ``time``:
        ``series_sample_id``, ``series_time`` [s], ``tip_x`` [m] (from first contact),
        ``tip_z`` [m], ``series_Q``, ``series_P`` [N], ``contact_case``.
    """
    n = len(inputs)
    per_point = {k: np.full(n, np.nan) for k in ("Q_over_P", "drift", "slip")}
    converged = np.zeros(n, dtype=bool)
    positions = pd.Series(np.arange(n), index=inputs.index)
    series: dict[str, list] = {k: [] for k in ("sample", "time", "tip_x", "tip_z", "Q", "P",
                                               "case")}
    messages = []
    for sample, rows in inputs.groupby("sample_id", sort=False):
        run, t_unit, f_unit = runs[sample]
        where = positions[rows.index].to_numpy()
        length = float(rows["length"].iloc[0])
        per_point["Q_over_P"][where] = run.Q_over_P
        per_point["drift"][where] = run.drift
        per_point["slip"][where] = run.slip
        converged[where] = run.converged
        if run.message:
            messages.append(f"{sample}: {run.message}")
        series["sample"] += [sample] * len(run.time)
        series["time"].append(np.asarray(run.time) * t_unit)
        series["tip_x"].append(np.asarray(run.tip_x) * length)
        series["tip_z"].append(np.asarray(run.tip_z) * length)
        series["Q"].append(np.asarray(run.Q) * f_unit)
        series["P"].append(np.asarray(run.P) * f_unit)
        series["case"].append(np.asarray(run.case).astype(str))
    ds = xr.Dataset(coords={"point": inputs["point"].to_numpy()})
    ds["sample_id"] = ("point", inputs["sample_id"].to_numpy().astype(str))
    ds["clamp_displacement_over_L"] = ("point", (inputs["clamp_displacement"]
                                                 / inputs["length"]).to_numpy(), {"units": "1"})
    ds["Q_over_P"] = ("point", np.where(converged, per_point["Q_over_P"], np.nan),
                      {"units": "1", "long_name": "simulated hold-mean Q over hold-mean P"})
    ds["tip_drift_over_L"] = ("point", per_point["drift"], {
        "units": "1", "long_name": "tip displacement along the floor over the hold, over L"})
    ds["tip_slip_over_L"] = ("point", per_point["slip"], {
        "units": "1", "long_name": "tip displacement from first contact at the end of the"
                                   " hold, over L"})
    ds["converged"] = ("point", converged.astype(np.int8))
    ds["applicable"] = ("point", np.ones(n, dtype=np.int8))
    join = (lambda parts: np.concatenate(parts) if parts else np.zeros(0))  # noqa: E731
    ds["series_sample_id"] = ("time", np.asarray(series["sample"], dtype=str))
    ds["series_time"] = ("time", join(series["time"]), {"units": "s"})
    ds["tip_x"] = ("time", join(series["tip_x"]), {
        "units": "m", "long_name": "tip position along the floor from first contact"})
    ds["tip_z"] = ("time", join(series["tip_z"]), {"units": "m",
                                                   "long_name": "tip height above the floor"})
    ds["series_Q"] = ("time", join(series["Q"]), {"units": "N"})
    ds["series_P"] = ("time", join(series["P"]), {"units": "N"})
    ds["contact_case"] = ("time", join(series["case"]).astype(str))
    ds.attrs.update({
        "protocol": NAME, "kind": "simulated", "solver": solver,
        "variant": ",".join(f"{k}={v}" for k, v in variant.items()),
        "all_converged": int(converged.all()),
        "convergence_messages": "; ".join(messages) or "none",
    })
    return ds


def reference_for(measured: xr.Dataset, *, degree: int = REFERENCE_DEGREE) -> pd.DataFrame:
    """The stuck / sliding elastica at every measured point (per sample, in loading order).

    Returns
    -------
    pandas.DataFrame
        Per point: ``point``, ``sample_id``, ``dy`` (Δy/L), ``Q_over_P``, ``state`` of
        :func:`physval_data.reference.stuck_elastica.stick_slip_path`, ``first_onset``
        (Δy/L of the sample's first onset, inf if none) and ``gamma``.
    """
    from physval_data.reference.stuck_elastica import stick_slip_path

    inputs = sweep_inputs(measured)
    out = []
    for _, rows in inputs.groupby("sample_id", sort=False):
        dy = (rows["clamp_displacement"] / rows["length"]).to_numpy()
        first = rows.iloc[0]
        path = stick_slip_path(float(first["gamma"]), float(first["clamp_angle"]),
                               float(first["friction_coefficient"]), np.maximum(dy, 0.0),
                               degree=degree)
        out.append(pd.DataFrame({
            "point": rows["point"].to_numpy(), "sample_id": rows["sample_id"].to_numpy(),
            "dy": dy, "Q_over_P": path.Q_over_P, "state": path.state,
            "first_onset": path.onsets[0] if path.onsets else np.inf,
            "gamma": float(first["gamma"])}))
    return pd.concat(out, ignore_index=True)


def _stuck_tables(measured: xr.Dataset, gamma_factor: float = 1.0
                  ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per sample: a fine tabulation (Δy/L step 0.0025) of Q/P on the stuck (μ = ∞) branch,
    at the sample's Γ times ``gamma_factor``."""
    from physval_data.reference.stuck_elastica import stuck_curve

    inputs = sweep_inputs(measured)
    tables = {}
    for sample, rows in inputs.groupby("sample_id", sort=False):
        first = rows.iloc[0]
        top = float((rows["clamp_displacement"] / rows["length"]).max())
        grid = np.arange(0.0025, max(top, 0.01) + 0.0050, 0.0025)
        curve = stuck_curve(float(first["gamma"]) * gamma_factor, float(first["clamp_angle"]),
                            grid, degree=REFERENCE_DEGREE)
        tables[sample] = (grid, curve.Q_over_P)
    return tables


def gamma_sd(measured: xr.Dataset) -> dict[str, float]:
    """Relative sd of Γ = 12 (1 − ν²) ρ g L³ / (E h²) per sample (first-order, independent
    inputs: thickness, density, Young's modulus, Poisson's ratio, length)."""
    inputs = sweep_inputs(measured)
    out = {}
    for sample, rows in inputs.groupby("sample_id", sort=False):
        first = rows.iloc[0]

        def rel(name: str, value: float, sample: str = sample) -> float:
            sd = measured[f"{name}_sd"].sel(sample=sample).item() if f"{name}_sd" in measured \
                else 0.0
            return float(sd) / value if value else 0.0

        nu = float(first["poisson_ratio"])
        nu_sd = rel("poisson_ratio", nu) * nu
        length_sd = float(measured["length_sd"].to_numpy().astype(float).max()) \
            if "length_sd" in measured else 0.0
        out[sample] = float(np.sqrt(
            (2 * rel("thickness", float(first["thickness"]))) ** 2
            + rel("density", float(first["density"])) ** 2
            + rel("young_modulus", float(first["young_modulus"])) ** 2
            + (2 * nu * nu_sd / (1 - nu**2)) ** 2
            + (3 * length_sd / float(first["length"])) ** 2))
    return out


def _interp_tables(measured: xr.Dataset, tables, derivative: bool) -> np.ndarray:
    dy = measured["clamp_displacement_over_L"].to_numpy().astype(float)
    ids = measured["sample_id"].to_numpy().astype(str)
    out = np.zeros(len(dy))
    for sample, (grid, ratio) in tables.items():
        here = ids == sample
        values = np.gradient(ratio, grid) if derivative else ratio
        out[here] = np.where(dy[here] >= grid[0], np.interp(dy[here], grid, values), 0.0)
    return out


def input_uncertainty_parts(measured: xr.Dataset, name: str = "Q_over_P"
                            ) -> tuple[np.ndarray, np.ndarray]:
    """u_input of Q/P split into its per-point and its per-sample (shared) part.

    The Δy reading sd is each point's own; the material sd (through Γ) is one draw per sample
    that moves all its points together, so its part is signed (the slope's sign). Both are
    propagated with the slopes of the stuck reference (the clamp angle and μ have no sd here:
    μ enters the grade through the onset, see :func:`grade_stick_slip`).

    Returns
    -------
    per_point : array
        |∂(Q/P)/∂(Δy/L)| × sd of Δy/L. [-]
    shared : array
        ∂(Q/P)/∂Γ × sd of Γ from the sample's material, signed. [-]
    """
    slope_dy = model_sensitivity(measured)
    rel = gamma_sd(measured)
    plus = _interp_tables(measured, _stuck_tables(measured, 1.02), derivative=False)
    minus = _interp_tables(measured, _stuck_tables(measured, 0.98), derivative=False)
    gamma = sweep_inputs(measured)["gamma"].to_numpy()
    slope_gamma = (plus - minus) / (0.04 * gamma)
    ids = measured["sample_id"].to_numpy().astype(str)
    sd_gamma = np.array([rel[i] for i in ids]) * gamma
    sd_dy = measured["clamp_displacement_over_L_sd"].to_numpy().astype(float)
    return np.abs(slope_dy * sd_dy), slope_gamma * sd_gamma


def model_sensitivity(measured: xr.Dataset, name: str = SCORED_OBSERVABLE) -> np.ndarray:
    """∂(Q/P)/∂(Δy/L) of the stuck reference at the measured points (for u_input).

    Derivative of a fine tabulation of the stuck (μ = ∞) branch, interpolated linearly; 0
    below Δy/L = 0.0025 (where Q/P is not defined at Δy = 0).
    """
    return _interp_tables(measured, _stuck_tables(measured), derivative=True)


def grade_stick_slip(measured: xr.Dataset, simulated: xr.Dataset, *, seed: int = 0,
                     drift_tolerance: float = DRIFT_TOLERANCE) -> xr.Dataset:
    """Grade a simulated stick-slip dataset: sticking, sliding, and Q/P within u_val.

    Parameters
    ----------
    measured : xarray.Dataset
        Reduced campaign.
    simulated : xarray.Dataset
        Output of a stick-slip solver (:func:`simulated_dataset`) on the same points.
    seed : int
        Seed of the friction-coefficient draws (the stick/slide criteria probabilities).
    drift_tolerance : float
        Largest tip displacement of a sticking tip, over L. [-]

    Returns
    -------
    xarray.Dataset
        As :func:`physval_data.scoring.grade` (``E``, ``u_D``, ``u_input``, ``u_num``,
        ``u_val``, ``z`` per point, NaN where Q/P is not scored) plus per point
        ``expected_state`` (reference), ``stick_ok`` / ``slide_ok`` (1, 0, or -1 where the
        criterion does not apply), ``tip_slip_over_L``; attributes ``grade``,
        ``p_pass/OK/fail``, ``failed_criteria``, ``max_tip_slip_where_stuck``,
        ``reference_onset``, ``drift_tolerance`` and the rule text.

    Notes
    -----
    Rule: the variant **fails** if at any point before the reference's first onset of
    sliding the simulated tip has moved by more than ``drift_tolerance`` L (creep or early
    sliding), or if at any point where the reference has slid it has not (no sliding).
    Otherwise the χ² rule of :mod:`physval_data.scoring` on E = S − D of the scored Q/P
    points (per-point reading and Δy parts, per-sample material part shared) gives pass / OK
    / fail, or refine when u_num dominates or is unknown (a failed criterion stays a fail: the
    drift tolerance is not a band of u_num). Q/P is scored where the measured P exceeds
    ``MIN_NORMAL_SD`` sds and the reference has a quasi-static state (not ``slipped``).
    Probabilities: μ is redrawn within its sd (400 draws, fixed seed; the reference onset moves
    along the tabulated stuck curve, so the stick/slide expectations move with it), giving the
    probability f that a criterion fails; the Q/P part has the χ² probabilities of
    :func:`physval_data.scoring.verdict_probabilities`, and p(pass) = (1 − f) p_χ²(pass), etc.
    """
    from physval_data.reference.stuck_elastica import onset_from_curve
    from physval_data.scoring import (
        GRADE_RULE,
        GRADES,
        RULE_VERSION,
        area_metric,
        judge,
        numerical_uncertainty_of,
    )

    if simulated.sizes["point"] != measured.sizes["point"]:
        raise CampaignError([Problem("simulated dataset", None, None,
                                     "not on the measured points")])
    reference = reference_for(measured)
    tables = _stuck_tables(measured)
    mu = float(measured.attrs["setting_friction_coefficient"])
    mu_sd = float(measured.attrs.get("setting_friction_coefficient_sd", 0.0))
    ids = measured["sample_id"].to_numpy().astype(str)
    dy = measured["clamp_displacement_over_L"].to_numpy().astype(float)
    D = measured[SCORED_OBSERVABLE].to_numpy().astype(float)
    u_D = measured[f"{SCORED_OBSERVABLE}_sd"].to_numpy().astype(float)
    u_point_input, u_shared = input_uncertainty_parts(measured)
    u_input = np.hypot(u_point_input, u_shared)
    S = simulated[SCORED_OBSERVABLE].to_numpy().astype(float)
    u_num_stated = numerical_uncertainty_of(simulated, SCORED_OBSERVABLE)
    u_num = (np.zeros(len(S)) if u_num_stated is None
             else np.where(np.isnan(u_num_stated), 0.0, u_num_stated))
    u_val = np.sqrt(u_D**2 + u_input**2 + u_num**2)
    slip = np.abs(simulated["tip_slip_over_L"].to_numpy().astype(float))
    converged = simulated["converged"].to_numpy().astype(bool)
    P = measured["P"].to_numpy().astype(float)
    P_sd = measured["P_sd"].to_numpy().astype(float)
    state = reference["state"].to_numpy().astype(str)
    resolved = (P > MIN_NORMAL_SD * P_sd) & (state != "slipped") & np.isfinite(D)

    def expectations(mu_value: float) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
        """Points expected stuck (before the first onset) and slid, for a friction value."""
        before = np.zeros(len(dy), dtype=bool)
        after = np.zeros(len(dy), dtype=bool)
        onsets = {}
        for sample, (grid, ratio) in tables.items():
            here = np.flatnonzero(ids == sample)
            onset = onset_from_curve(grid, ratio, mu_value)
            onsets[sample] = onset
            reached = np.maximum.accumulate(dy[here]) > onset
            before[here] = ~reached & (state[here] != "free")
            after[here] = reached
        return before, after, onsets

    def criteria(before, after) -> list[str]:
        failed = []
        stuck_bad = before & ~(converged & (slip <= drift_tolerance))
        slide_bad = after & converged & (slip <= drift_tolerance)
        if stuck_bad.any():
            failed.append(f"tip moved where the reference sticks ({int(stuck_bad.sum())}"
                          f" points, up to {np.nanmax(np.where(before, slip, np.nan)):.3g} L)")
        if slide_bad.any():
            failed.append(f"tip did not slide where the reference slides"
                          f" ({int(slide_bad.sum())} points)")
        return failed

    before, after, onsets = expectations(mu)
    z_all = np.where(converged, (S - D) / u_val, np.nan)
    scored = resolved
    failed = criteria(before, after)
    E_all = np.where(converged, S - D, np.nan)
    if scored.any():
        verdict = judge(E_all[scored], np.hypot(u_D, u_point_input)[scored],
                        u_shared[scored], ids[scored],
                        None if u_num_stated is None else u_num_stated[scored],
                        converged[scored])
    else:
        verdict = judge(np.zeros(1), np.ones(1), np.zeros(1), ids[:1],
                        None if u_num_stated is None else np.zeros(1), np.ones(1, bool))
    observed = "fail" if failed else verdict.grade
    rng = np.random.default_rng(seed)
    draws = 400
    f = np.mean([bool(criteria(*expectations(mu + mu_sd * rng.standard_normal())[:2]))
                 for _ in range(draws)]) if mu_sd > 0 else float(bool(failed))
    probabilities = {g: (1.0 - f) * verdict.probabilities[g] for g in GRADES}
    probabilities["fail"] += f
    E = S - D
    z = np.where(scored, z_all, np.nan)
    ds = xr.Dataset(coords={"point": measured["point"].to_numpy()})
    ds["sample_id"] = ("point", ids)
    ds["clamp_displacement_over_L"] = ("point", dy, {"units": "1"})
    for key, value, long in (("D", D, "measured"), ("S", S, "simulated"),
                             ("E", E, "comparison error S - D"), ("u_D", u_D, "data sd"),
                             ("u_input", u_input, "input sd through the model"),
                             ("u_num", u_num if u_num_stated is not None
                              else np.full(len(S), np.nan), "numerical uncertainty (NaN: unknown)"),
                             ("u_val", u_val, "validation uncertainty"),
                             ("z", z, "E / u_val (NaN: not scored)")):
        ds[key] = ("point", value, {"units": "1", "long_name": f"{long} (Q_over_P)"})
    ds["reference_Q_over_P"] = ("point", reference["Q_over_P"].to_numpy(), {"units": "1"})
    ds["expected_state"] = ("point", state)
    ds["tip_slip_over_L"] = ("point", slip, {"units": "1"})
    ds["stick_ok"] = ("point", np.where(before, (converged & (slip <= drift_tolerance))
                                        .astype(int), -1).astype(np.int8))
    ds["slide_ok"] = ("point", np.where(after, (slip > drift_tolerance).astype(int), -1)
                      .astype(np.int8))
    finite = np.abs(z[np.isfinite(z)])
    stuck_slip = slip[before & np.isfinite(slip)]
    ds.attrs.update({
        "protocol": NAME, "kind": "score", "observable": SCORED_OBSERVABLE, **verdict.attrs(),
        "grade": observed, **{f"p_{g}": float(probabilities[g]) for g in GRADES},
        "failed_criteria": "; ".join(failed) or "none",
        "max_tip_slip_where_stuck": float(stuck_slip.max()) if len(stuck_slip) else 0.0,
        "reference_onset": "; ".join(f"{k}: {v:.4g}" for k, v in onsets.items()),
        "drift_tolerance": drift_tolerance,
        "max_abs_E_over_uval": float(finite.max()) if len(finite) else float("inf"),
        "n_points": int(scored.sum()), "n_unconverged": int(np.sum(scored & ~converged)),
        "area_metric": area_metric(z[scored]) if scored.any() else float("nan"),
        "grade_rule": ("stick-slip: fail if the tip moves > drift_tolerance L before the"
                       " reference onset or has not moved where the reference slid; else "
                       + GRADE_RULE),
        "rule_version": "stick-slip " + RULE_VERSION, "friction_draws": draws,
        "friction_seed": seed, "solver": str(simulated.attrs.get("solver", "")),
        "variant": str(simulated.attrs.get("variant", "")),
    })
    return ds
