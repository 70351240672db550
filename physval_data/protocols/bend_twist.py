"""Bend-Twist protocol: a naturally curved rod hanging from a vertical clamp, 2D or 3D.

Observable: the planar/3D shape against the free length; axes Γ = ρ g S L³ / B and κ ℓ_g with
ℓ_g = (B / (ρ g S))^(1/3) (Miller et al. 2014).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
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


# --- simulation inputs, simulated datasets, threshold grades ------------------------------------

MATERIAL = ("thickness", "width", "diameter", "density", "young_modulus", "poisson_ratio",
            "natural_curvature", "natural_torsion")
"""Sample values a 3D-rod simulator needs (with their sds, for the threshold's band)."""


def sample_table(measured: xr.Dataset, columns: tuple[str, ...] = MATERIAL) -> pd.DataFrame:
    """Per point: ``point``, ``sample_id``, ``length`` [m] (and ``length_sd``), ``cross_section``
    and each sample column with its ``_sd`` (NaN / 0 where absent), SI."""
    samples = measured.drop_dims("point").to_dataframe()
    rows = pd.DataFrame({
        "point": measured["point"].to_numpy(),
        "sample_id": measured["sample_id"].to_numpy().astype(str),
        "length": measured["length"].to_numpy().astype(float),
        "length_sd": measured["length_sd"].to_numpy().astype(float)
        if "length_sd" in measured else 0.0,
    })
    ids = rows["sample_id"]
    rows["cross_section"] = samples["cross_section"].reindex(ids).to_numpy().astype(str)
    for column in columns:
        for name in (column, column + "_sd"):
            rows[name] = (samples[name].reindex(ids).to_numpy().astype(float)
                          if name in samples.columns else np.nan)
        rows[column + "_sd"] = rows[column + "_sd"].fillna(0.0)
    for column in ("natural_curvature", "natural_torsion"):
        if column in rows:
            rows[column] = rows[column].fillna(0.0)
    rows["gravity"] = float(measured.attrs.get("gravity", 9.80665))
    return rows


def sweep_inputs(measured: xr.Dataset) -> pd.DataFrame:
    """The physical cases a 3D-rod simulator runs to match a measured bend-twist dataset.

    Returns
    -------
    pandas.DataFrame
        One row per measured point, SI: ``point``, ``sample_id``, ``length`` (+ ``_sd``),
        ``cross_section``, the sample values of :data:`MATERIAL` with their ``_sd``,
        ``gravity`` [m/s^2], and the derived ``bending_rigidity`` B (bending in the plane of
        the natural curvature) [N m^2], ``second_bending_rigidity`` [N m^2],
        ``torsional_rigidity`` C [N m^2] (E J / (2 (1 + nu)) for a circle, 2 (1 - nu) D w for a
        strip), ``mass_per_length`` [kg/m], ``gamma``, ``kappa_lg`` and ``tau_lg``.
    """
    rows = sample_table(measured)
    circle = (rows["cross_section"] == "circle").to_numpy()
    E, nu = rows["young_modulus"], rows["poisson_ratio"]
    d, h, w = rows["diameter"], rows["thickness"], rows["width"]
    plate = E * h**3 / (12 * (1 - nu**2))
    rows["bending_rigidity"] = np.where(circle, E * np.pi * d**4 / 64, plate * w)
    rows["second_bending_rigidity"] = np.where(circle, rows["bending_rigidity"],
                                               E * h * w**3 / 12)
    rows["torsional_rigidity"] = np.where(circle, rows["bending_rigidity"] / (1 + nu),
                                          2 * (1 - nu) * plate * w)
    rows["mass_per_length"] = rows["density"] * np.where(circle, np.pi * d**2 / 4, h * w)
    ell = (rows["bending_rigidity"] / (rows["mass_per_length"] * rows["gravity"])) ** (1 / 3)
    rows["gravito_length"] = ell
    rows["gamma"] = (rows["length"] / ell) ** 3
    rows["kappa_lg"] = rows["natural_curvature"] * ell
    rows["tau_lg"] = rows["natural_torsion"] * ell
    return rows


def simulated_dataset(
    inputs: pd.DataFrame, is_3d: np.ndarray, transition_length: np.ndarray,
    transition_sd: np.ndarray, transition_unum: np.ndarray, converged: np.ndarray,
    solver: str, variant: dict, messages: list[str] | None = None,
    applicable: np.ndarray | None = None, protocol: str = NAME,
) -> xr.Dataset:
    """A simulated threshold dataset on the measured ``point`` grid.

    Parameters
    ----------
    inputs : pandas.DataFrame
        The sweep the solver ran.
    is_3d : array
        Predicted shape per point (1 for 3D, 0 planar; -1 where not converged).
    transition_length : array
        Predicted planar/3D transition length of each point's sample. [m]
    transition_sd : array
        Its standard deviation from the sample's material sds (the uncertainty band). [m]
    transition_unum : array
        Its numerical uncertainty (Richardson, n and n/2). [m]
    converged : array of bool
        Whether each case converged.
    solver : str
        Solver name.
    variant : dict
        Variant parameters.
    messages : list of str, optional
        Why cases did not converge.
    applicable : array of bool, optional
        Cases the solver can run at all.
    protocol : str
        Protocol name written in the attributes.
    """
    n = len(inputs)
    converged = np.asarray(converged, dtype=bool)
    applicable = np.ones(n, bool) if applicable is None else np.asarray(applicable, bool)
    ds = xr.Dataset(coords={"point": inputs["point"].to_numpy()})
    ds["sample_id"] = ("point", inputs["sample_id"].to_numpy().astype(str))
    ds["length"] = ("point", inputs["length"].to_numpy(dtype=float),
                    {"units": "m", "long_name": "free length L"})
    ds["is_3d"] = ("point", np.where(converged, np.asarray(is_3d), -1).astype(np.int8),
                   {"long_name": "predicted 3D shape (1), planar (0), not converged (-1)"})
    for name, value, long in (
            ("transition_length", transition_length, "predicted planar/3D transition length"),
            ("transition_length_sd", transition_sd, "sd of the transition from material sds"),
            ("transition_length_unum", transition_unum,
             "numerical uncertainty of the transition (Richardson)")):
        ds[name] = ("point", np.where(converged, np.asarray(value, dtype=float), np.nan),
                    {"units": "m", "long_name": long})
    ds["converged"] = ("point", (converged & applicable).astype(np.int8))
    ds["applicable"] = ("point", applicable.astype(np.int8))
    ds.attrs.update({
        "protocol": protocol, "kind": "simulated", "solver": solver,
        "variant": ",".join(f"{k}={v}" for k, v in variant.items()),
        "all_converged": int(np.all(converged[applicable])),
        "convergence_messages": "; ".join(messages or []) or "none",
    })
    return ds


SCORED_OBSERVABLE = "transition_length"
"""Threshold protocols are graded on the transition length, by :func:`grade`."""

THRESHOLD_RULE = (
    "per sample, bracket [L_lo, L_hi] = [longest length observed 2D, shortest observed 3D];"
    " predicted transition L_c with sd s = sqrt(sd_material^2 + u_num^2 + sd_L^2) (sd_L: the"
    " bracket ends' length reading); miss d = distance of L_c from the bracket (0 inside);"
    " chi2 = sum over samples of (d/s)^2 (samples independent), k = samples;"
    " pass: chi2 <= chi2_0.95(k); OK: chi2 <= 4 chi2_0.95(k); fail otherwise or if a sample"
    " has no prediction; refine when median u_num^2/s^2 > 0.5, when the verdict rests"
    " on u_num, or when u_num is unknown;"
    " p(grade) as the curve rule (posterior of the bias size, no redraw of the band)."
)
THRESHOLD_RULE_VERSION = "threshold-chi2 v2"


def brackets(sample_id: np.ndarray, length: np.ndarray, is_3d: np.ndarray
             ) -> dict[str, tuple[float, float, bool]]:
    """Per sample: (L_lo, L_hi, consistent) from 2D/3D observations against length.

    ``L_lo`` is the longest length observed planar (0 if none), ``L_hi`` the shortest observed
    3D (inf if none); ``consistent`` is False when some planar observation is longer than a 3D
    one (the bracket is then the swapped pair, and the grade notes it).
    """
    out = {}
    for sid in dict.fromkeys(sample_id):
        mask = sample_id == sid
        flat = length[mask & (is_3d == 0)]
        bent = length[mask & (is_3d == 1)]
        lo = float(flat.max()) if flat.size else 0.0
        hi = float(bent.min()) if bent.size else float("inf")
        out[str(sid)] = (min(lo, hi), max(lo, hi), lo <= hi)
    return out


def threshold_grade(measured: xr.Dataset, simulated: xr.Dataset, observed_3d: np.ndarray,
                    *, seed: int = 0) -> xr.Dataset:
    """Grade a predicted transition against the measured 2D/3D bracket (rule in THRESHOLD_RULE).

    Parameters
    ----------
    measured, simulated : xarray.Dataset
        On the same point grid; ``simulated`` holds ``transition_length`` (+ ``_sd``,
        ``_unum``).
    observed_3d : array
        Observed shape per point: 1 (3D), 0 (planar), -1 (not used, e.g. a tilted reading).

    Returns
    -------
    xarray.Dataset
        Per sample: ``L_lo``, ``L_hi``, ``L_c``, ``band``, ``miss`` (distance of L_c from the
        bracket over the band) and ``sample_grade`` (the same rule on that sample alone);
        attributes ``grade``, ``p_pass``, ``p_OK``, ``p_fail``, ``p_refine``, ``chi2``,
        ``refine_reason`` and the keys the CLI's score rows read.

    Notes
    -----
    The band s enters once, in the test statistic; the probabilities come from the
    non-central χ² of :func:`physval_data.scoring.verdict_probabilities`, not from redrawing
    L_c within the band that also defines OK. Because the truth may lie anywhere inside the
    bracket, d ≤ |L_c − L_true| and a correct model passes at least 95 % of the time.
    """
    from dataclasses import replace

    from physval_data.errors import PhysvalError
    from physval_data.scoring import GRADES, judge, verdict_from_chi2

    if simulated.sizes["point"] != measured.sizes["point"]:
        raise PhysvalError("simulated and measured datasets are not on the same points")
    keep = np.asarray(observed_3d) >= 0
    if "applicable" in simulated:
        keep &= simulated["applicable"].to_numpy().astype(bool)
    if not keep.any():
        raise PhysvalError("nothing to grade: no 2D/3D observation the solver applies to")
    sid = measured["sample_id"].to_numpy().astype(str)[keep]
    length = measured["length"].to_numpy().astype(float)[keep]
    length_sd = (measured["length_sd"].to_numpy().astype(float)[keep]
                 if "length_sd" in measured else np.zeros(keep.sum()))
    obs = np.asarray(observed_3d)[keep]
    lc_all = simulated["transition_length"].to_numpy().astype(float)[keep]
    sd_mat = np.nan_to_num(simulated["transition_length_sd"].to_numpy().astype(float)[keep])
    table = brackets(sid, length, obs)
    names = list(table)
    lo = np.array([table[s][0] for s in names])
    hi = np.array([table[s][1] for s in names])
    first = np.array([np.flatnonzero(sid == s)[0] for s in names])
    lc = lc_all[first]
    sd_l = np.array([float(np.max(length_sd[sid == s], initial=0.0)) for s in names])
    unum = (simulated["transition_length_unum"].to_numpy().astype(float)[keep][first]
            if "transition_length_unum" in simulated else None)
    unum_used = np.zeros(len(names)) if unum is None else np.where(np.isnan(unum), 0.0, unum)
    band = np.sqrt(sd_mat[first] ** 2 + unum_used**2 + sd_l**2)
    with np.errstate(invalid="ignore"):
        distance = np.where(lc < lo, lo - lc, np.where(lc > hi, lc - hi, 0.0))
        miss = np.where(np.isnan(lc), np.inf,
                        np.where(distance == 0.0, 0.0, distance / band))
    verdict = judge(np.where(np.isnan(lc), np.nan, distance), np.hypot(sd_mat[first], sd_l),
                    np.zeros(len(names)), np.array(names), unum, ~np.isnan(lc))
    if np.isnan(lc).any():
        verdict = replace(verdict, grade="fail" if verdict.grade != "refine" else "refine",
                          consistent_grade="fail", chi2=float("inf"))
        if verdict.grade == "fail":
            verdict = replace(verdict, probabilities={**dict.fromkeys(GRADES, 0.0),
                                                      "fail": 1.0})
    grades = [str(g) for g in verdict_from_chi2(miss**2, 1)]
    ds = xr.Dataset(coords={"sample": names})
    for key, value, long in (("L_lo", lo, "longest length observed planar"),
                             ("L_hi", hi, "shortest length observed 3D"),
                             ("L_c", lc, "predicted transition length"),
                             ("band", band, "sd s of the predicted transition's miss")):
        ds[key] = ("sample", value, {"units": "m", "long_name": long})
    ds["miss"] = ("sample", miss, {"units": "1", "long_name": "distance to bracket / band"})
    ds["sample_grade"] = ("sample", np.array(grades))
    finite = miss[np.isfinite(miss)]
    ds.attrs.update({
        "protocol": str(measured.attrs.get("protocol", NAME)), "kind": "score",
        "observable": SCORED_OBSERVABLE, **verdict.attrs(),
        "max_abs_E_over_uval": float(np.max(miss)) if len(miss) else float("inf"),
        "n_points": int(keep.sum()), "n_unconverged": int(np.sum(np.isnan(lc_all))),
        "area_metric": float(np.max(distance / np.where(np.isfinite(lc), lc, 1.0)))
        if finite.size == len(miss) else float("inf"),
        "grade_rule": THRESHOLD_RULE, "rule_version": THRESHOLD_RULE_VERSION,
        "probability_method": "non-central chi2 (parametric), no redraw of the band",
        "inconsistent_brackets": ",".join(s for s in names if not table[s][2]) or "none",
        "solver": str(simulated.attrs.get("solver", "")),
        "variant": str(simulated.attrs.get("variant", "")),
    })
    return ds


def grade(measured: xr.Dataset, simulated: xr.Dataset, *, seed: int = 0) -> xr.Dataset:
    """Grade a simulated bend-twist dataset: predicted transition vs observed bracket."""
    return threshold_grade(measured, simulated, measured["is_3d"].to_numpy(), seed=seed)
