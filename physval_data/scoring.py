"""Grades: comparison error E = S − D, its covariance, pass / OK / fail / refine.

ASME V&V 20: at every measured point, E = S − D and u_val = √(u_D² + u_input² + u_num²), with
u_D the reading sd of the observable, u_input the material and length sd propagated through the
model (``model_sensitivity`` × sd of the control parameter), and u_num the solver's Richardson
discretisation error.

GRADE RULE ``chi2-covariance v1`` (stated in every score dataset's ``grade_rule``): the errors
E are not independent. The reading noise (and the length reading, and u_num) is per point, but
the material part of u_input is shared by every point of a sample: one draw of the sample's
material moves all its points together. The covariance of E is therefore

    C = diag(u_point²) + Σ_samples a_s a_sᵀ,

with ``u_point² = u_D² + u_length² + u_num²`` and ``a_s`` the signed material sd of the
observable at the sample's points (zero elsewhere). The statistic is the generalised
χ² = Eᵀ C⁻¹ E over the k answered points (Woodbury: each sample is a rank-one update, so no
matrix is built). It equals the profiled χ² of the diagnosis: minimising, per sample, over a
shared material offset δ_s with its Gaussian prior N(0, 1) the sum
Σ (E_i − a_i δ_s)²/u_point,i² + δ_s² gives exactly Eᵀ C⁻¹ E, so grade and diagnosis agree on
the same data. Under a correct model χ² ~ χ²(k), and

* **pass**: χ² ≤ q, q = the 95 % quantile of χ²(k) (consistent at u_val);
* **OK**: χ² ≤ 4 q (consistent with every sd doubled, C → 4 C);
* **fail**: neither;
* **refine**: the solver's own numerical error decides, so refine before trusting it; such a
  variant is never pass or OK. That is when the u_num share of u_val² (median of
  u_num²/u_val² over the answered points) exceeds one half, or when the verdict rests on
  u_num (the χ² test without u_num gives a worse grade than with it: the coarse solution would
  not stand on its own), or when u_num is unknown (no Richardson half-resolution run, or NaN
  at an answered point). With the second condition a coarser variant cannot gain a grade from
  its own wider band. "Rests on u_num" needs u_num to lower χ² by more than one unit
  (:data:`DECISIVE_CHI2`); a smaller drop across a boundary means the data sit on the boundary,
  and the grade is the one without u_num (so a negligible u_num of a fine variant does not
  turn its OK into refine).

A point where the solver did not converge is not in χ²; up to Binom95(n, 0.0455) of them (as
many points as Gaussian noise puts beyond 2 u_val 19 times in 20) are tolerated, more fail.

Probabilities are parametric with the same covariance: a fresh campaign's χ² is non-central
χ²(k, λ) with λ = μᵀ C⁻¹ μ for the model's bias μ (the exact law of redrawing the correlated
errors C^{1/2} ξ around a fixed bias, so no random draw and no seed is needed). The bias size
b = √λ is not known, only the observed χ²: with a flat prior on b its posterior is
∝ ncx2.pdf(χ²; k, b²), and p(grade) is the posterior mean of the probability of that grade
for a fresh campaign (:func:`verdict_probabilities`); p(refine) = 1 for a refine grade.
Point resampling, which ignored that points of a sample move together, is gone. (Plugging in
λ̂ = max(χ² − k, 0) instead was overconfident: campaigns given 0.8 passed 73 % of the time.)
``u_num_share`` is the median share u_num²/u_val² over the answered points.

The area metric is the u-pooling area (Ferson & Oberkampf): the
1-Wasserstein distance between the values Φ(z_i) and the uniform distribution.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from physval_data.errors import PhysvalError
from physval_data.protocols.registry import get_protocol

if TYPE_CHECKING:
    from physval_data.store import Entry, Store

GRADES = ("pass", "OK", "fail", "refine")
"""Every grade word; ``refine`` says the solver's numerical error decides."""
VERDICTS = ("pass", "OK", "fail")
"""The grades of the consistency test itself."""
RULE_VERSION = "chi2-covariance v1"
LEVEL = 0.95
"""Probability of a correct model passing (the χ² quantile of pass)."""
REFINE_SHARE = 0.5
"""Median u_num²/u_val² above which the grade is ``refine``."""
DECISIVE_CHI2 = 1.0
"""Drop of χ² that u_num must bring to decide a verdict (one unit: a one-sd shift of one
parameter); a smaller drop across a boundary leaves the grade without u_num."""
GRADE_RULE = (
    f"{RULE_VERSION}: chi2 = E^T C^-1 E over the k answered points, C = diag(u_D^2 + u_length^2"
    " + u_num^2) + per-sample rank-one material part a_s a_s^T (shared by the sample's points;"
    " = the chi2 profiled over one material offset per sample within its prior);"
    " pass: chi2 <= q = chi2_0.95(k); OK: chi2 <= 4q (sds doubled); fail otherwise;"
    " refine (never pass/OK) when median u_num^2/u_val^2 > 0.5, when the verdict rests"
    " on u_num (worse without it, chi2 lowered by > 1), or when u_num is unknown; a smaller"
    " drop across a boundary keeps the grade without u_num;"
    " more than Binom95(n, 0.0455) unconverged points fail; p(grade) for a fresh campaign:"
    " non-central chi2(k, b^2) averaged over the posterior of the bias size b (flat prior)."
)
UNKNOWN_UNUM = "u_num unknown: no Richardson half-resolution run"
UNKNOWN_UNUM_OUTSIDE = ("u_num unknown: the results file gives no H_unum, W_unum (or"
                        " H_over_L_unum, W_over_L_unum) columns")


def covariance_chi2(E: np.ndarray, u_point: np.ndarray, shared: np.ndarray,
                    group: np.ndarray) -> np.ndarray:
    """Generalised χ² = Eᵀ C⁻¹ E with C = diag(u_point²) + Σ_g a_g a_gᵀ (Woodbury).

    Parameters
    ----------
    E : array, shape (..., n)
        Comparison errors S − D (leading dimensions: independent campaigns). [observable]
    u_point : array, shape (n,) or (..., n)
        Per-point sd (reading, length, numerical), all > 0. [observable]
    shared : array, shape (n,) or (..., n)
        Signed sd of the part shared by a group (the sample's material), per point.
        [observable]
    group : array, shape (n,)
        Group (sample) label of each point.

    Returns
    -------
    array, shape (...)
        χ²; under a correct model it is χ²(n) distributed.
    """
    E = np.asarray(E, dtype=float)
    d = np.asarray(u_point, dtype=float) ** 2
    a = np.asarray(shared, dtype=float)
    codes = np.unique(np.asarray(group).astype(str), return_inverse=True)[1].ravel()
    onehot = (codes[:, None] == np.arange(codes.max() + 1 if codes.size else 0)).astype(float)
    w = a / d
    proj = (E * w) @ onehot
    norm = 1.0 + (a * w) @ onehot
    return np.sum(E**2 / d, axis=-1) - np.sum(proj**2 / norm, axis=-1)


def chi2_quantile(dof: int | np.ndarray) -> np.ndarray:
    """The pass quantile q: 95 % of χ²(dof)."""
    from scipy import stats  # lazy: scipy.stats takes ~0.4 s to import

    return stats.chi2.ppf(LEVEL, dof)


def verdict_from_chi2(chi2: np.ndarray, dof: int) -> np.ndarray:
    """pass (χ² ≤ q), OK (χ² ≤ 4 q) or fail, elementwise (NaN / inf χ² fail)."""
    chi2 = np.nan_to_num(np.asarray(chi2, dtype=float), nan=np.inf)
    q = chi2_quantile(dof)
    return np.where(chi2 <= q, "pass", np.where(chi2 <= 4.0 * q, "OK", "fail"))


def verdict_probabilities(chi2: np.ndarray | float, dof: int,
                          grid_points: int = 401) -> dict[str, np.ndarray | float]:
    """p(pass), p(OK), p(fail) of a fresh campaign, given the observed χ² (module doc).

    A fresh campaign's χ² is non-central χ²(dof, λ), λ = μᵀ C⁻¹ μ for the model's bias μ.
    The bias size b = √λ is unknown; with a flat prior on b ≥ 0 its posterior given the
    observed χ² is ∝ ncx2.pdf(χ²; dof, b²), and p(grade) is the posterior mean of the
    probability of that grade, P(χ²(dof, b²) ≤ q) and P(q < χ²(dof, b²) ≤ 4 q).

    Parameters
    ----------
    chi2 : float or array
        Observed χ² of one or many campaigns. [-]
    dof : int
        Answered points k. [-]
    grid_points : int
        Points of the quadrature over b (uniform on [0, √χ² + 12]).

    Returns
    -------
    dict
        ``pass``, ``OK``, ``fail``: floats for a float χ², arrays for an array.
    """
    from scipy import stats  # lazy: scipy.stats takes ~0.4 s to import

    scalar = np.ndim(chi2) == 0
    chi2 = np.atleast_1d(np.asarray(chi2, dtype=float))
    q = float(chi2_quantile(dof))
    finite = np.isfinite(chi2)
    safe = np.maximum(np.where(finite, chi2, dof), 1e-9)  # χ² = 0: density finite nearby
    top = np.sqrt(np.maximum(safe, dof)) + 12.0
    b = top[:, None] * np.linspace(0.0, 1.0, grid_points)[None, :]
    lam = np.maximum(b**2, 1e-9)
    log_like = stats.ncx2.logpdf(safe[:, None], dof, lam)
    log_like = np.where(np.isfinite(log_like), log_like, -np.inf)
    peak = np.max(log_like, axis=1, keepdims=True)
    weight = np.exp(log_like - np.where(np.isfinite(peak), peak, 0.0))
    weight /= np.maximum(weight.sum(axis=1, keepdims=True), 1e-300)
    p_pass = np.sum(weight * stats.ncx2.cdf(q, dof, lam), axis=1)
    p_ok = np.sum(weight * stats.ncx2.cdf(4.0 * q, dof, lam), axis=1)
    lost = ~finite | ~np.isfinite(peak[:, 0])
    p_pass = np.where(lost, np.where(safe <= q, 1.0, 0.0), p_pass)
    p_ok = np.where(lost, np.where(safe <= 4.0 * q, 1.0, 0.0), p_ok)
    p_pass = np.where(finite, p_pass, 0.0)
    p_ok = np.where(finite, p_ok, 0.0)
    out = {"pass": p_pass, "OK": p_ok - p_pass, "fail": 1.0 - p_ok}
    return {g: float(v[0]) for g, v in out.items()} if scalar else out


def unconverged_allowance(n: int) -> int:
    """Unconverged points tolerated among n: Binom95(n, 0.0455) (the 2-sd outliers of noise)."""
    from scipy import stats  # lazy: scipy.stats takes ~0.4 s to import

    return int(stats.binom.ppf(LEVEL, n, 0.0455))


@dataclass(frozen=True)
class Verdict:
    """The grade of one variant and what decided it.

    Attributes
    ----------
    grade : str
        pass, OK, fail or refine.
    probabilities : dict
        Probability of each of :data:`GRADES` under the data's uncertainty. [-]
    chi2 : float
        Eᵀ C⁻¹ E over the answered points. [-]
    dof : int
        Number of answered points k. [-]
    consistent_grade : str
        The χ² test's own pass / OK / fail (the grade a refine variant would get if its u_num
        were as stated and did not dominate).
    u_num_share : float
        Median share u_num²/u_val² over the answered points (NaN when u_num is unknown). [-]
    refine_reason : str
        Why the grade is refine ("" otherwise).
    grade_without_unum : str
        The χ² test's pass / OK / fail with u_num left out.
    """

    grade: str
    probabilities: dict[str, float]
    chi2: float
    dof: int
    consistent_grade: str
    u_num_share: float
    refine_reason: str
    grade_without_unum: str = ""

    def attrs(self) -> dict[str, Any]:
        """The score-dataset attributes of this verdict."""
        return {"grade": self.grade, **{f"p_{g}": self.probabilities[g] for g in GRADES},
                "chi2": self.chi2, "chi2_dof": self.dof,
                "chi2_q95": float(chi2_quantile(max(self.dof, 1))),
                "consistent_grade": self.consistent_grade, "u_num_share": self.u_num_share,
                "grade_without_unum": self.grade_without_unum,
                "refine_reason": self.refine_reason or "none",
                "u_num_known": int(not self.refine_reason.startswith("u_num unknown"))}


def judge(E: np.ndarray, u_other: np.ndarray, shared: np.ndarray, group: np.ndarray,
          u_num: np.ndarray | None, converged: np.ndarray,
          unknown_reason: str = UNKNOWN_UNUM) -> Verdict:
    """Apply the grade rule (module doc) to one variant's points.

    Parameters
    ----------
    E : array
        S − D per point (NaN where the solver did not converge). [observable]
    u_other : array
        Per-point sd of E other than u_num (reading, length). [observable]
    shared : array
        Signed per-sample (material) sd of E, as :func:`covariance_chi2`. [observable]
    group : array
        Sample of each point.
    u_num : array or None
        Numerical uncertainty per point; None (or NaN at an answered point) = unknown; +inf
        = unbounded (its share is 1). [observable]
    converged : array of bool
        Points the solver answered.
    unknown_reason : str
        The refine reason when u_num is unknown.

    Returns
    -------
    Verdict
    """
    E = np.asarray(E, dtype=float)
    converged = np.asarray(converged, dtype=bool) & np.isfinite(E)
    n = len(E)
    if n == 0:
        raise PhysvalError("nothing to grade: no points")
    known = u_num is not None and not np.any(np.isnan(np.asarray(u_num, float)[converged]))
    u_num_used = (np.zeros(n) if u_num is None
                  else np.nan_to_num(np.asarray(u_num, float), nan=0.0, posinf=np.inf))
    k = int(converged.sum())

    def chi2_with(numerical: np.ndarray) -> float:
        if not k or n - k > unconverged_allowance(n):
            return float("inf")
        ok = converged
        return float(covariance_chi2(E[ok], np.sqrt(u_other[ok] ** 2 + numerical[ok] ** 2),
                                     shared[ok], np.asarray(group)[ok]))

    chi2 = chi2_with(u_num_used)
    chi2_bare = chi2_with(np.zeros(n))
    consistent = str(verdict_from_chi2(chi2, max(k, 1)))
    bare = str(verdict_from_chi2(chi2_bare, max(k, 1)))
    graded, graded_chi2 = consistent, chi2
    if consistent != bare and not chi2_bare - chi2 > DECISIVE_CHI2:
        # u_num moves chi2 by less than one unit across a boundary: the data sit on the
        # boundary, u_num does not decide; the grade is the one without it
        graded, graded_chi2 = bare, chi2_bare
    probabilities = {**verdict_probabilities(graded_chi2, max(k, 1)), "refine": 0.0}
    reason, share = "", float("nan")
    if not known:
        reason = unknown_reason
    else:
        u_val2 = u_other**2 + np.asarray(shared, float) ** 2 + u_num_used**2
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio2 = np.where(np.isinf(u_num_used), 1.0, u_num_used**2 / u_val2)[converged]
        share = float(np.median(ratio2)) if k else 0.0
        if share > REFINE_SHARE:
            reason = f"u_num is {share:.0%} of u_val^2 (median over points, > 50 %)"
        elif graded != bare:
            reason = (f"the verdict rests on u_num: {consistent} with it, {bare} without")
    if reason:
        probabilities = {g: float(g == "refine") for g in GRADES}
    return Verdict("refine" if reason else graded, probabilities, graded_chi2, k, consistent,
                   share, reason, bare)


def area_metric(z: np.ndarray) -> float:
    """u-pooling area metric: W1 distance between Φ(z) and U(0, 1) (0 = perfect)."""
    from scipy import stats  # lazy: scipy.stats takes ~0.4 s to import

    finite = z[np.isfinite(z)]
    if len(finite) == 0:
        return float("nan")
    u = stats.norm.cdf(finite)
    return float(stats.wasserstein_distance(u, np.linspace(0.0, 1.0, 2001)))


def rule_version(protocol: str) -> str:
    """The version of the rule that grades a protocol (part of a stored grade's digest)."""
    custom = get_protocol(protocol).grade_rule_version
    return f"{custom} / {RULE_VERSION}" if custom else RULE_VERSION


def numerical_uncertainty_of(simulated: xr.Dataset, name: str,
                             keep: np.ndarray | None = None) -> np.ndarray | None:
    """The simulated dataset's ``<name>_unum`` (None when it has none: u_num unknown)."""
    variable = f"{name}_unum"
    if variable not in simulated:
        return None
    values = simulated[variable].to_numpy().astype(float)
    return values if keep is None else values[keep]


def input_parts(protocol, measured: xr.Dataset, name: str) -> tuple[np.ndarray, np.ndarray]:
    """u_input split into its per-point part and its per-sample (signed, shared) part.

    A protocol states the split with ``input_uncertainty_parts``; without one, u_input is
    taken as per point (independent), ``model_sensitivity`` × sd of the control.
    """
    parts = protocol.input_uncertainty_parts(measured, name)
    if parts is not None:
        return parts
    slope = protocol.model_sensitivity(measured, name)
    control = str(measured.attrs["control"])
    per_point = np.abs(slope * measured[f"{control}_sd"].to_numpy().astype(float))
    return per_point, np.zeros_like(per_point)


def grade(measured: xr.Dataset, simulated: xr.Dataset, *, seed: int = 0) -> xr.Dataset:
    """Grade a simulated dataset against a measured one (rule: module doc).

    Parameters
    ----------
    measured : xarray.Dataset
        Reduced campaign.
    simulated : xarray.Dataset
        Simulated dataset on the same ``point`` grid.
    seed : int
        Seed of any random draw a protocol's grade makes (the curve rule makes none).

    Returns
    -------
    xarray.Dataset
        Per point ``E``, ``u_D``, ``u_input`` (with its parts ``u_input_point`` and the
        signed, per-sample ``u_input_shared``), ``u_num``, ``u_val``, ``z``; attributes
        ``grade``, ``p_pass``, ``p_OK``, ``p_fail``, ``p_refine``, ``chi2``, ``chi2_dof``,
        ``consistent_grade``, ``refine_reason``, ``u_num_share``, ``max_abs_E_over_uval``,
        ``area_metric``, ``grade_rule``.
    """
    module = get_protocol(str(measured.attrs["protocol"]))
    custom = module.grade(measured, simulated, seed=seed)
    if custom is not None:
        return custom
    name = module.scored_observable
    if simulated.sizes["point"] != measured.sizes["point"]:
        raise PhysvalError("simulated and measured datasets are not on the same points")
    if "applicable" in simulated:
        keep = simulated["applicable"].to_numpy().astype(bool)
        if not keep.any():
            raise PhysvalError(f"solver {simulated.attrs.get('solver')} applies to no point")
        measured = measured.isel(point=keep)
        simulated = simulated.isel(point=keep)
    D = measured[name].to_numpy().astype(float)
    S = simulated[name].to_numpy().astype(float)
    u_D = measured[f"{name}_sd"].to_numpy().astype(float)
    control = str(measured.attrs["control"])
    u_point_input, u_shared = input_parts(module, measured, name)
    u_input = np.hypot(u_point_input, u_shared)
    u_num = numerical_uncertainty_of(simulated, name)
    u_num_used = np.zeros_like(S) if u_num is None else np.where(np.isnan(u_num), 0.0, u_num)
    u_val = np.sqrt(u_D**2 + u_input**2 + u_num_used**2)
    E = S - D
    z = E / u_val
    unknown = (UNKNOWN_UNUM_OUTSIDE if int(simulated.attrs.get("outside", 0))
               else UNKNOWN_UNUM)
    verdict = judge(E, np.hypot(u_D, u_point_input), u_shared,
                    measured["sample_id"].to_numpy(), u_num, np.isfinite(E), unknown)
    finite = np.abs(z[np.isfinite(z)])
    ds = xr.Dataset(coords={"point": measured["point"].to_numpy()})
    ds["sample_id"] = ("point", measured["sample_id"].to_numpy())
    ds[control] = ("point", measured[control].to_numpy(), measured[control].attrs)
    for key, value, long in (("D", D, "measured"), ("S", S, "simulated"),
                             ("E", E, "comparison error S - D"), ("u_D", u_D, "data sd"),
                             ("u_input", u_input, "input sd through the model"),
                             ("u_input_point", u_point_input,
                              "per-point part of u_input (length reading)"),
                             ("u_input_shared", u_shared,
                              "signed per-sample part of u_input (material, shared)"),
                             ("u_num", u_num_used if u_num is not None else np.full_like(S, np.nan),
                              "numerical uncertainty (NaN: unknown)"),
                             ("u_val", u_val, "validation uncertainty"),
                             ("z", z, "E / u_val")):
        ds[key] = ("point", value, {"units": "1", "long_name": f"{long} ({name})"})
    ds.attrs.update({
        "protocol": module.name, "kind": "score", "observable": name, **verdict.attrs(),
        "max_abs_E_over_uval": float(finite.max()) if len(finite) else float("inf"),
        "n_points": len(D), "n_unconverged": int(np.sum(~np.isfinite(z))),
        "area_metric": area_metric(z), "grade_rule": GRADE_RULE, "rule_version": RULE_VERSION,
        "probability_method": "non-central chi2 of the covariance (parametric, correlated)",
        "solver": str(simulated.attrs.get("solver", "")),
        "variant": str(simulated.attrs.get("variant", "")),
    })
    return ds


def score_row(entry_solver: str, variant: dict, campaign: int | None, score: xr.Dataset,
              score_id: int) -> dict[str, Any]:
    """The JSON object of one grade (the CLI contract)."""
    a = score.attrs
    return {"solver": entry_solver, "variant": variant, "campaign": campaign,
            "grade": a["grade"],
            "probabilities": {g: float(a.get(f"p_{g}", 0.0)) for g in GRADES},
            "max_abs_E_over_uval": float(a["max_abs_E_over_uval"]),
            "area_metric": float(a["area_metric"]), "n_points": int(a["n_points"]),
            "score_dataset": score_id,
            "consistent_grade": str(a.get("consistent_grade", a["grade"])),
            "refine_reason": str(a.get("refine_reason", "none")),
            "u_num_share": share if np.isfinite(share := float(a.get("u_num_share", np.nan)))
            else None,
            "grade_rule_version": str(a.get("rule_version", RULE_VERSION))}


def score_entry(store: Store, entry: Entry) -> dict[str, Any]:
    """Grade one stored simulated dataset against its campaign (reused when stored with the
    same inputs and rule); its score row.

    Parameters
    ----------
    store : Store
        The store holding the simulated dataset and its measured parent; the grade is put
        there.
    entry : Entry
        The simulated dataset's catalog entry.

    Returns
    -------
    dict
        The score row (:func:`score_row`).
    """
    measured_id = entry.parents[0]
    digest = hashlib.sha256(json.dumps(
        [store.entry(measured_id).sha256, entry.sha256, rule_version(entry.protocol)]
    ).encode()).hexdigest()
    found = store.find("score", entry.protocol, entry.solver, entry.variant, digest,
                       [measured_id, entry.id])
    if found is not None:
        score, score_id = store.get(found.id), found.id
    else:
        score = grade(store.get(measured_id), store.get(entry.id))
        score_id = store.put_result(score, "score", campaign_id=entry.campaign_id,
                                    solver=entry.solver, variant=entry.variant,
                                    input_digest=digest, parents=[measured_id, entry.id]).id
    return score_row(entry.solver or "", entry.variant, entry.campaign_id, score, score_id)


def score_protocol(store: Store, protocol: str, campaign: int | None = None,
                   solver: str | None = None) -> list[dict[str, Any]]:
    """Grade every stored simulated dataset of a protocol against its campaign; store grades."""
    simulated = store.entries(protocol=protocol, kind="simulated", solver=solver,
                              campaign_id=campaign)
    if not simulated:
        raise PhysvalError(f"no simulated {protocol} dataset to score in {store.path}:"
                           " run 'physval simulate' first")
    return [score_entry(store, entry) for entry in simulated]
