"""The Stick-Slip grade: drift before onset, sliding after it, Q/P against the stuck/sliding
elastica reference (:mod:`physval_data.protocols.stick_slip.reference`), with the input
uncertainty split into per-point and per-sample parts."""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd
import xarray as xr

from physval_data.errors import CampaignError, Problem
from physval_data.protocols.stick_slip.reduce import NAME, SCORED_OBSERVABLE, sweep_inputs
from physval_data.protocols.stick_slip.reference import (
    onset_from_curve,
    stick_slip_path,
    stuck_curve,
)
from physval_data.scoring import (
    GRADE_RULE,
    GRADES,
    RULE_VERSION,
    area_metric,
    judge,
    numerical_uncertainty_of,
)

GRADE_RULE_VERSION = "stick-slip v3"
"""Version of :func:`grade_stick_slip`'s rule (part of a stored grade's digest)."""

DRIFT_TOLERANCE = 1e-3
"""Largest tip displacement along the floor, as a fraction of L, of a tip that sticks
(0.2 mm on the seed's 0.2 m strip, about what the rig's camera resolves)."""

MIN_NORMAL_SD = 3.0
"""Q/P is scored only where the measured P exceeds this many of its sds (at Δy ≈ 0 both
forces vanish and their ratio is noise)."""

REFERENCE_DEGREE = 24
"""Chebyshev degree of the reference used in grades (Q/P converged to ~1e-7 there)."""


def reference_for(measured: xr.Dataset, *, degree: int = REFERENCE_DEGREE) -> pd.DataFrame:
    """The stuck / sliding elastica at every measured point (per sample, in loading order).

    Returns
    -------
    pandas.DataFrame
        Per point: ``point``, ``sample_id``, ``dy`` (Δy/L), ``Q_over_P``, ``state`` of
        :func:`physval_data.protocols.stick_slip.reference.stick_slip_path`, ``first_onset``
        (Δy/L of the sample's first onset, inf if none) and ``gamma``.
    """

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


def input_uncertainty_parts(measured: xr.Dataset, name: str = "Q_over_P", *,
                            tables: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
                            ) -> tuple[np.ndarray, np.ndarray]:
    """u_input of Q/P split into its per-point and its per-sample (shared) part.

    The Δy reading sd is each point's own; the material sd (through Γ) is one draw per sample
    that moves all its points together, so its part is signed (the slope's sign). Both are
    propagated with the slopes of the stuck reference (the clamp angle and μ have no sd here:
    μ enters the grade through the onset, see :func:`grade_stick_slip`).

    Parameters
    ----------
    measured : xarray.Dataset
        Reduced campaign.
    name : str
        The scored observable (Q/P only).
    tables : dict, optional
        :func:`_stuck_tables` of ``measured`` at its own Γ, when already computed (else
        computed here).

    Returns
    -------
    per_point : array
        |∂(Q/P)/∂(Δy/L)| × sd of Δy/L. [-]
    shared : array
        ∂(Q/P)/∂Γ × sd of Γ from the sample's material, signed. [-]
    """
    slope_dy = (model_sensitivity(measured) if tables is None
                else _interp_tables(measured, tables, derivative=True))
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


_CAMPAIGN_PARTS: dict[str, tuple] = {}
_CAMPAIGN_PARTS_KEPT = 8


def _dataset_digest(ds: xr.Dataset) -> str:
    """sha256 of a dataset's variables (names, dtypes, shapes, values) and attributes."""
    digest = hashlib.sha256(repr(sorted(ds.attrs.items())).encode())
    for name in sorted(map(str, ds.variables)):
        values = np.asarray(ds[name].to_numpy())
        digest.update(f"{name}|{values.dtype}|{values.shape}".encode())
        digest.update(values.tobytes() if values.dtype != object else repr(values.tolist())
                      .encode())
    return digest.hexdigest()


def campaign_parts(measured: xr.Dataset) -> tuple[pd.DataFrame, dict, np.ndarray, np.ndarray]:
    """What a grade needs of the campaign alone: :func:`reference_for`, :func:`_stuck_tables`
    and :func:`input_uncertainty_parts` (per-point, shared), computed once per campaign.

    Every solver variant is graded against the same campaign (twelve stick-slip sweeps in the
    default report), and these are about 90 % of a grade's time; they depend on the measured
    dataset only, so they are kept by its content digest (the last few campaigns) and
    returned as copies.
    """
    key = _dataset_digest(measured)
    if key not in _CAMPAIGN_PARTS:
        if len(_CAMPAIGN_PARTS) >= _CAMPAIGN_PARTS_KEPT:
            _CAMPAIGN_PARTS.pop(next(iter(_CAMPAIGN_PARTS)))
        tables = _stuck_tables(measured)
        _CAMPAIGN_PARTS[key] = (reference_for(measured), tables,
                                *input_uncertainty_parts(measured, tables=tables))
    reference, tables, per_point, shared = _CAMPAIGN_PARTS[key]
    return (reference.copy(), {k: (g.copy(), r.copy()) for k, (g, r) in tables.items()},
            per_point.copy(), shared.copy())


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

    if simulated.sizes["point"] != measured.sizes["point"]:
        raise CampaignError([Problem("simulated dataset", None, None,
                                     "not on the measured points")])
    reference, tables, u_point_input, u_shared = campaign_parts(measured)
    mu = float(measured.attrs["setting_friction_coefficient"])
    mu_sd = float(measured.attrs.get("setting_friction_coefficient_sd", 0.0))
    ids = measured["sample_id"].to_numpy().astype(str)
    dy = measured["clamp_displacement_over_L"].to_numpy().astype(float)
    D = measured[SCORED_OBSERVABLE].to_numpy().astype(float)
    u_D = measured[f"{SCORED_OBSERVABLE}_sd"].to_numpy().astype(float)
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
