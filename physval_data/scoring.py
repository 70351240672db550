"""Grades: comparison error E = S − D, validation uncertainty u_val, pass / OK / fail.

ASME V&V 20: at every measured point, E = S − D and u_val = √(u_D² + u_input² + u_num²), with
u_D the reading sd of the observable, u_input the material and length sd propagated through the
model (``model_sensitivity`` × sd of the control parameter), and u_num the solver's Richardson
discretisation error. With z = E / u_val:

GRADE RULE (stated in every score dataset's ``grade_rule`` attribute): with n scored points,
k1 = #{|z| > 1} and k2 = #{|z| > 2}; a variant **passes** when k1 ≤ b(n, 0.3173) and
k2 ≤ b(n, 0.0455), where b(n, p) is the 95 % quantile of a Binomial(n, p) — i.e. no more points
outside 1 and 2 u_val than Gaussian noise would put there 19 times in 20. It is **OK** when
the same test passes with u_val doubled (|E| ≤ 2 u_val in that sense), and **fail** otherwise.
A point where the solver did not converge counts as outside every band.

Probabilities beside the grade come from a bootstrap over the points: the n points (with
their z) are resampled with replacement 400 times with a fixed seed and the rule is applied to
each resample; p(grade) is how often each grade comes out, i.e. how robust the grade is to
which points happened to be measured. A parametric redraw of the data within their sds was
tried first and rejected: a redrawn datum carries its noise twice (once measured, once drawn),
so either a correct model "passes" only about a third of the time, or, standardizing by the
doubled noise, the probabilities contradict the observed grade.
``u_num_share`` is the median share u_num²/u_val² of the validation variance that is the
solver's own discretisation error: a pass with a share above one half is a pass within the
solver's numerical uncertainty (refine before trusting it), which the report shows.

The area metric is the u-pooling area (Ferson & Oberkampf): the
1-Wasserstein distance between the values Φ(z_i) and the uniform distribution.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np
import xarray as xr
from scipy import stats

from physval_data.errors import PhysvalError
from physval_data.protocols import PROTOCOL_MODULES
from physval_data.store import Store

GRADES = ("pass", "OK", "fail")
RULE_VERSION = "binomial-95 v4"
GRADE_RULE = (
    "pass: #{|E|>u_val} <= Binom95(n,0.3173) and #{|E|>2u_val} <= Binom95(n,0.0455);"
    " OK: the same with u_val doubled; fail otherwise; unconverged points are outside every"
    " band. Binom95 = 95% quantile of the binomial count."
)
BOOTSTRAP_DRAWS = 400


def grade_from_z(z: np.ndarray) -> str:
    """Apply the grade rule to standardized errors z = E / u_val (NaN = not converged)."""
    z = np.where(np.isfinite(z), np.abs(z), np.inf)
    n = len(z)
    if n == 0:
        raise PhysvalError("nothing to grade: no points")

    def consistent(scale: float) -> bool:
        k1 = int(np.sum(z > scale))
        k2 = int(np.sum(z > 2 * scale))
        return (k1 <= stats.binom.ppf(0.95, n, 0.3173)
                and k2 <= stats.binom.ppf(0.95, n, 0.0455))

    if consistent(1.0):
        return "pass"
    if consistent(2.0):
        return "OK"
    return "fail"


def area_metric(z: np.ndarray) -> float:
    """u-pooling area metric: W1 distance between Φ(z) and U(0, 1) (0 = perfect)."""
    finite = z[np.isfinite(z)]
    if len(finite) == 0:
        return float("nan")
    u = stats.norm.cdf(finite)
    return float(stats.wasserstein_distance(u, np.linspace(0.0, 1.0, 2001)))


def protocol_grade(protocol: str):
    """A protocol's own grade function (``grade`` or ``grade_<protocol>`` in its module), for
    protocols whose answer is not a curve (thresholds, stick/slip), else None."""
    module = PROTOCOL_MODULES[protocol]
    return getattr(module, "grade", None) or getattr(module, f"grade_{protocol}", None)


def rule_version(protocol: str) -> str:
    """The version of the rule that grades a protocol (part of a stored grade's digest)."""
    module = PROTOCOL_MODULES[protocol]
    custom = [getattr(module, n) for n in ("GRADE_RULE_VERSION", "THRESHOLD_RULE_VERSION")
              if hasattr(module, n)]
    return f"{custom[0]} / {RULE_VERSION}" if custom else RULE_VERSION


def grade(measured: xr.Dataset, simulated: xr.Dataset, *, seed: int = 0) -> xr.Dataset:
    """Grade a simulated dataset against a measured one.

    Parameters
    ----------
    measured : xarray.Dataset
        Reduced campaign.
    simulated : xarray.Dataset
        Simulated dataset on the same ``point`` grid.
    seed : int
        Seed of the bootstrap (fixed: a rerun gives the same probabilities).

    Returns
    -------
    xarray.Dataset
        Per point ``E``, ``u_D``, ``u_input``, ``u_num``, ``u_val``, ``z``; attributes
        ``grade``, ``p_pass``, ``p_OK``, ``p_fail``, ``max_abs_E_over_uval``,
        ``area_metric``, ``grade_rule``.
    """
    protocol = str(measured.attrs["protocol"])
    module = PROTOCOL_MODULES[protocol]
    custom = protocol_grade(protocol)
    if custom is not None:
        return custom(measured, simulated, seed=seed)
    name = module.SCORED_OBSERVABLE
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
    slope = module.model_sensitivity(measured, name)
    control = str(measured.attrs["control"])
    u_input = np.abs(slope * measured[f"{control}_sd"].to_numpy().astype(float))
    unum_name = f"{name}_unum"
    u_num = simulated[unum_name].to_numpy().astype(float) if unum_name in simulated else 0 * S
    u_num = np.nan_to_num(u_num)
    u_val = np.sqrt(u_D**2 + u_input**2 + u_num**2)
    E = S - D
    z = E / u_val
    observed = grade_from_z(z)
    rng = np.random.default_rng(seed)
    counts = dict.fromkeys(GRADES, 0)
    for _ in range(BOOTSTRAP_DRAWS):
        counts[grade_from_z(z[rng.integers(0, len(z), len(z))])] += 1
    finite = np.abs(z[np.isfinite(z)])
    ds = xr.Dataset(coords={"point": measured["point"].to_numpy()})
    ds["sample_id"] = ("point", measured["sample_id"].to_numpy())
    ds[control] = ("point", measured[control].to_numpy(), measured[control].attrs)
    for key, value, long in (("D", D, "measured"), ("S", S, "simulated"),
                             ("E", E, "comparison error S - D"), ("u_D", u_D, "data sd"),
                             ("u_input", u_input, "input sd through the model"),
                             ("u_num", u_num, "numerical uncertainty"),
                             ("u_val", u_val, "validation uncertainty"),
                             ("z", z, "E / u_val")):
        ds[key] = ("point", value, {"units": "1", "long_name": f"{long} ({name})"})
    ds.attrs.update({
        "protocol": protocol, "kind": "score", "observable": name, "grade": observed,
        **{f"p_{g}": counts[g] / BOOTSTRAP_DRAWS for g in GRADES},
        "max_abs_E_over_uval": float(finite.max()) if len(finite) else float("inf"),
        "u_num_share": float(np.median((u_num / u_val) ** 2)) if len(u_val) else float("nan"),
        "n_points": len(D), "n_unconverged": int(np.sum(~np.isfinite(z))),
        "area_metric": area_metric(z), "grade_rule": GRADE_RULE, "rule_version": RULE_VERSION,
        "bootstrap_draws": BOOTSTRAP_DRAWS, "bootstrap_seed": seed,
        "bootstrap": "resampling of points with replacement",
        "solver": str(simulated.attrs.get("solver", "")),
        "variant": str(simulated.attrs.get("variant", "")),
    })
    return ds


def score_row(entry_solver: str, variant: dict, campaign: int | None, score: xr.Dataset,
              score_id: int) -> dict[str, Any]:
    """The JSON object of one grade (the CLI contract)."""
    a = score.attrs
    return {"solver": entry_solver, "variant": variant, "campaign": campaign,
            "grade": a["grade"], "probabilities": {g: float(a[f"p_{g}"]) for g in GRADES},
            "max_abs_E_over_uval": float(a["max_abs_E_over_uval"]),
            "area_metric": float(a["area_metric"]), "n_points": int(a["n_points"]),
            "score_dataset": score_id}


def score_protocol(store: Store, protocol: str, campaign: int | None = None,
                   solver: str | None = None) -> list[dict[str, Any]]:
    """Grade every stored simulated dataset of a protocol against its campaign; store grades."""
    simulated = store.entries(protocol=protocol, kind="simulated", solver=solver,
                              campaign_id=campaign)
    if not simulated:
        raise PhysvalError(f"no simulated {protocol} dataset to score in {store.path}:"
                           " run 'physval simulate' first")
    rows = []
    for entry in simulated:
        measured_id = entry.parents[0]
        digest = hashlib.sha256(json.dumps(
            [store.entry(measured_id).sha256, entry.sha256, rule_version(protocol)]
        ).encode()).hexdigest()
        found = store.find("score", protocol, entry.solver, entry.variant, digest,
                           [measured_id, entry.id])
        if found is not None:
            score, score_id = store.get(found.id), found.id
        else:
            score = grade(store.get(measured_id), store.get(entry.id))
            score_id = store.put_result(score, "score", campaign_id=entry.campaign_id,
                                        solver=entry.solver, variant=entry.variant,
                                        input_digest=digest,
                                        parents=[measured_id, entry.id]).id
        rows.append(score_row(entry.solver or "", entry.variant, entry.campaign_id, score,
                              score_id))
    return rows
