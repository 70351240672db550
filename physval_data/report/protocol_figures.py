"""Figures of the stick-slip, bend-twist and lateral-buckling protocols (PNG and PDF).

Everything plotted comes from the stored datasets (measured, simulated, score), plus two cheap
reference curves: the lateral-buckling thresholds Γ*_c(w/L) of
:func:`physval_data.reference.buckling.gamma_star_c` (rod and plate-strip models, with a band from
ν ± sd), and, when the ``kirchhoff-rod-3d`` solver is registered, the bend-twist threshold
Γ_c(κ ℓ_g) of the perfect rod through its ``reference_models()`` (the core never imports
``solvers``).

Figures:

``stick_slip_figure``
    Q/P against Δy/L per sample: the stuck/sliding reference, the sliding limit Q/P = ∓μ (± its
    sd), the measured points and each solver variant; below, everything minus the reference.
``tip_drift_figure``
    |tip displacement along the floor| / L against time, per sample and variant, with the
    drift tolerance of the grade.
``bend_twist_figure``
    Phase diagram Γ against κ ℓ_g: observed 2D / 3D points, each variant's predicted transition
    per sample (± its band), the threshold curve of the perfect rod.
``lateral_phase_figure``
    Phase diagram Γ* against w/L: thresholds of both models with their ν bands, the tilt-0
    observations (2D / 3D), each variant's own threshold at the observed w/L.
``tilted_clamp_figure``
    Lateral displacement of the free end / L against the clamp tilt α, one panel per plate
    length (like the seed's Figure 27): measured points and each variant's curve.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from physval_data.report.figures import _save, grade_label  # noqa: E402

SOLVER_MAPS = ("Blues", "Oranges", "Greens", "Purples", "Greys", "Reds")
"""Colour map of each solver (in order of first appearance); variants get its shades."""

LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1.5, 1, 1.5, 1, 1.5)), (0, (1, 1)))
QUALITATIVE = ("C0", "C1", "C2", "C4", "C5", "C6", "C8", "C9")
"""Variant colours when one solver is drawn (C3, red, is kept for reference curves)."""
MARKERS = ("D", "s", "v", "p", "h", "^", "o", "*")

BEND_TWIST_CURVE_ELEMENTS = 40
"""Elements of the rod behind the bend-twist threshold curve (Γ_c within ~1 % of 60 elements
over κ ℓ_g = 2 … 4; fewer elements are off by up to 10 % near the low-κ ℓ_g end)."""


class Run(NamedTuple):
    """One graded solver variant: its simulated and score datasets."""

    simulated: xr.Dataset
    score: xr.Dataset
    variant: dict[str, Any]
    default: bool


# -- shared helpers -----------------------------------------------------------------------------
def variant_labels(runs: Sequence[Run]) -> list[str]:
    """Short legend labels: the solver, then only the parameters that differ from its default
    variant (or, without a default among the runs, those that vary between them)."""
    labels = []
    for run in runs:
        solver = str(run.simulated.attrs.get("solver", "?"))
        same = [r for r in runs if str(r.simulated.attrs.get("solver", "?")) == solver]
        base = next((r.variant for r in same if r.default), None)
        if run.default:
            labels.append(f"{solver} (default)")
            continue
        if base is not None:
            keys = [k for k in sorted(run.variant) if run.variant.get(k) != base.get(k)]
        else:
            keys = [k for k in sorted(run.variant)
                    if len({str(r.variant.get(k)) for r in same}) > 1]
        text = ", ".join(f"{k}={run.variant[k]}" for k in keys)
        labels.append(f"{solver} {text}" if text else solver)
    return labels


def _grade_text(score: xr.Dataset) -> str:
    return grade_label(score.attrs)


def _styles(runs: Sequence[Run]) -> list[dict[str, Any]]:
    """Colour, line style and marker per run: with one solver, a qualitative palette; with
    several, shades of one colour map per solver (the solvers stay apart at a glance)."""
    solvers = list(dict.fromkeys(str(r.simulated.attrs.get("solver", "?")) for r in runs))
    if len(solvers) == 1:
        return [{"color": QUALITATIVE[k % len(QUALITATIVE)],
                 "ls": LINESTYLES[k % len(LINESTYLES)], "marker": MARKERS[k % len(MARKERS)]}
                for k in range(len(runs))]
    counts = {s: sum(str(r.simulated.attrs.get("solver", "?")) == s for r in runs)
              for s in solvers}
    seen = dict.fromkeys(solvers, 0)
    out = []
    for run in runs:
        solver = str(run.simulated.attrs.get("solver", "?"))
        k = seen[solver]
        seen[solver] += 1
        cmap = plt.get_cmap(SOLVER_MAPS[solvers.index(solver) % len(SOLVER_MAPS)])
        shade = 0.9 - 0.5 * (k / max(counts[solver] - 1, 1))
        out.append({"color": cmap(shade), "ls": LINESTYLES[k % len(LINESTYLES)],
                    "marker": MARKERS[k % len(MARKERS)]})
    return out


def distinct(runs: Sequence[Run], names: Sequence[str]) -> list[Run]:
    """Runs whose simulated ``names`` differ from every earlier run's (a variant that changes
    nothing for this protocol, e.g. a lateral-buckling option in a bend-twist sweep, would only
    draw over an earlier one)."""
    kept: list[Run] = []
    for run in runs:
        values = [np.asarray(run.simulated[n].to_numpy(), dtype=float) for n in names
                  if n in run.simulated]
        if not any(all(np.array_equal(a, np.asarray(k.simulated[n].to_numpy(), dtype=float),
                                      equal_nan=True)
                        for a, n in zip(values, names, strict=False))
                   for k in kept):
            kept.append(run)
    return kept


def _legend_below(fig: plt.Figure, axes: Sequence[plt.Axes], ncol: int = 3) -> None:
    """One legend for the figure, below the axes (handles of every axis, deduplicated)."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=ncol,
               fontsize=7, frameon=False)


def _samples(ds: xr.Dataset) -> list[str]:
    return [str(s) for s in dict.fromkeys(ds["sample_id"].to_numpy().astype(str))]


# -- stick-slip ---------------------------------------------------------------------------------
def stick_slip_figure(measured: xr.Dataset, runs: Sequence[Run], path: Path,
                      title: str = "") -> list[Path]:
    """Q/P against Δy/L per sample: reference, μ line, measured points, each variant.

    Parameters
    ----------
    measured : xarray.Dataset
        The reduced stick-slip campaign.
    runs : sequence of Run
        Each graded solver variant (score datasets of
        :func:`physval_data.protocols.stick_slip.grade_stick_slip`).
    path : pathlib.Path
        Output path without suffix; PNG and PDF are written.
    title : str
        Figure title.

    Returns
    -------
    list of pathlib.Path
        Files written.

    Notes
    -----
    Only points where the measured P exceeds ``MIN_NORMAL_SD`` sds are drawn (where the grade
    scores Q/P; at Δy ≈ 0 both forces vanish and their ratio is noise). Filled markers:
    descending phase; open: ascending.
    """
    from physval_data.protocols.stick_slip import MIN_NORMAL_SD

    samples = _samples(measured)
    mu = float(measured.attrs["setting_friction_coefficient"])
    mu_sd = float(measured.attrs.get("setting_friction_coefficient_sd", 0.0))
    ids = measured["sample_id"].to_numpy().astype(str)
    dy = measured["clamp_displacement_over_L"].to_numpy().astype(float)
    D = measured["Q_over_P"].to_numpy().astype(float)
    u_D = measured["Q_over_P_sd"].to_numpy().astype(float)
    resolved = (measured["P"].to_numpy() > MIN_NORMAL_SD * measured["P_sd"].to_numpy()) \
        & np.isfinite(D)
    phase = measured["phase"].to_numpy().astype(str)
    reference = (runs[0].score["reference_Q_over_P"].to_numpy().astype(float) if runs
                 else np.full(len(D), np.nan))
    sign = -1.0 if np.nanmedian(D[resolved]) < 0 else 1.0 if resolved.any() else -1.0
    labels = variant_labels(runs)
    styles = _styles(runs)
    cols = len(samples)
    fig, axes = plt.subplots(2, cols, figsize=(4.6 * cols, 5.6), squeeze=False, sharex="col",
                             gridspec_kw={"height_ratios": [2.2, 1.0]})
    for j, sample in enumerate(samples):
        top, bottom = axes[0, j], axes[1, j]
        here = (ids == sample) & resolved
        order = np.flatnonzero(here)
        residual = np.abs(D - reference)[here] + u_D[here]
        zoom = 1.6 * float(np.nanmax(residual)) if here.any() else 1.0
        clipped: list[str] = []
        top.axhspan(sign * (mu - mu_sd), sign * (mu + mu_sd), color="0.8", lw=0,
                    label=f"sliding limit Q/P = {'−' if sign < 0 else ''}μ ± sd"
                          f" (μ = {mu:.3g} ± {mu_sd:.2g})")
        top.axhline(sign * mu, color="0.35", lw=0.9, ls="--")
        top.plot(dy[order], reference[order], "k-", lw=1.4, label="reference (stuck / sliding"
                                                                  " elastica)", zorder=4)
        bottom.axhline(0.0, color="k", lw=1.0)
        for k, run in enumerate(runs):
            S = run.simulated["Q_over_P"].to_numpy().astype(float)
            label = f"{labels[k]}: {_grade_text(run.score)}"
            line = {"color": styles[k]["color"], "ls": styles[k]["ls"], "lw": 1.0, "zorder": 3}
            top.plot(dy[order], S[order], label=label, **line)
            bottom.plot(dy[order], (S - reference)[order], **line)
            off = np.abs(S - reference)[order] > zoom
            if off.any():
                clipped.append(labels[k])
        for name, fill in (("ascending", False), ("descending", True)):
            sel = here & (phase == name)
            kw = {"fmt": "o", "ms": 2.6 if fill else 5.0, "color": "k", "elinewidth": 0.7,
                  "capsize": 1.2, "zorder": 6 if fill else 5, "mfc": "k" if fill else "none",
                  "mew": 0.7}
            top.errorbar(dy[sel], D[sel], yerr=u_D[sel], label=f"measured ({name})", **kw)
            bottom.errorbar(dy[sel], (D - reference)[sel], yerr=u_D[sel], **kw)
        bottom.set_ylim(-zoom, zoom)
        if clipped:
            bottom.text(0.02, 0.95, "off scale: " + ", ".join(dict.fromkeys(
                lab.split(" ", 1)[0] for lab in clipped)), transform=bottom.transAxes,
                fontsize=6.5, va="top", color="0.3")
        top.set_title(f"sample {sample}", fontsize=9)
        top.grid(True, lw=0.3)
        bottom.grid(True, lw=0.3)
        bottom.set_xlabel("clamp displacement Δy/L  [-]")
    axes[0, 0].set_ylabel("Q/P  [-]")
    axes[1, 0].set_ylabel("Q/P − reference  [-]")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    _legend_below(fig, list(axes[0]), ncol=2 if cols < 2 else 3)
    return _save(fig, path)


def tip_drift_figure(measured: xr.Dataset, runs: Sequence[Run], path: Path,
                     title: str = "") -> list[Path]:
    """|tip displacement along the floor| / L against time, per sample and variant.

    Parameters
    ----------
    measured : xarray.Dataset
        The reduced stick-slip campaign (for the free length of each sample).
    runs : sequence of Run
        Each graded solver variant; the simulated datasets carry ``series_sample_id``,
        ``series_time`` [s] and ``tip_x`` [m] (from first contact).
    path : pathlib.Path
        Output path without suffix; PNG and PDF are written.
    title : str
        Figure title.

    Returns
    -------
    list of pathlib.Path
        Files written.

    Notes
    -----
    Log scale, floored at 1e-12 (round-off of a tip that holds); the dashed line is the drift
    tolerance of the grade (the score's ``drift_tolerance``).
    """
    floor = 1e-12
    samples = _samples(measured)
    ids = measured["sample_id"].to_numpy().astype(str)
    lengths = measured["length"].to_numpy().astype(float)
    labels = variant_labels(runs)
    styles = _styles(runs)
    cols = len(samples)
    fig, axes = plt.subplots(1, cols, figsize=(4.6 * cols, 3.4), squeeze=False, sharey=True)
    tolerance = float(runs[0].score.attrs.get("drift_tolerance", np.nan)) if runs else np.nan
    for j, sample in enumerate(samples):
        ax = axes[0, j]
        length = float(lengths[ids == sample][0])
        for k, run in enumerate(runs):
            sim = run.simulated
            sel = sim["series_sample_id"].to_numpy().astype(str) == sample
            t = sim["series_time"].to_numpy()[sel]
            x = np.abs(sim["tip_x"].to_numpy()[sel]) / length
            ax.plot(t, np.maximum(x, floor), lw=0.9, color=styles[k]["color"],
                    ls=styles[k]["ls"],
                    label=f"{labels[k]}: {_grade_text(run.score)}")
        if np.isfinite(tolerance):
            ax.axhline(tolerance, color="k", ls="--", lw=1.0,
                       label=f"drift tolerance ({tolerance:g} L)")
        ax.set_yscale("log")
        ax.set_ylim(floor / 3, 3.0)
        ax.set_title(f"sample {sample}", fontsize=9)
        ax.set_xlabel("time  [s]")
        ax.grid(True, which="major", lw=0.3)
    axes[0, 0].set_ylabel("|tip displacement along the floor| / L  [-]")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    _legend_below(fig, list(axes[0]), ncol=2 if cols < 2 else 3)
    return _save(fig, path)


# -- bend-twist ---------------------------------------------------------------------------------
def bend_twist_threshold_curve(measured: xr.Dataset, kappa_lg: np.ndarray,
                               elements: int = BEND_TWIST_CURVE_ELEMENTS) -> np.ndarray | None:
    """Γ_c(κ ℓ_g) of the perfect (untwisted) round rod, through the registered 3D rod solver.

    Parameters
    ----------
    measured : xarray.Dataset
        A reduced bend-twist campaign; the curve is drawn for the Poisson's ratio of its first
        round sample (C/B = 1/(1 + ν)).
    kappa_lg : array
        Abscissae κ ℓ_g. [-]
    elements : int
        Elements of the rod.

    Returns
    -------
    ndarray or None
        Γ_c per κ ℓ_g (NaN where the planar branch stays stable); None when the
        ``kirchhoff-rod-3d`` solver is not registered or the campaign has no round sample.
    """
    from physval_data.registry import registry

    try:
        model = registry().get("kirchhoff-rod-3d").reference_models()["bend_twist"]
    except Exception:  # an absent or broken plugin only drops the curve
        return None
    samples = measured.drop_dims("point").to_dataframe()
    round_ = samples[samples["cross_section"].astype(str) == "circle"]
    if round_.empty:
        return None
    first = round_.iloc[0]
    d, rho, E, nu = (float(first[k]) for k in ("diameter", "density", "young_modulus",
                                                 "poisson_ratio"))
    g = float(measured.attrs.get("gravity", 9.80665))
    ell = (E * np.pi * d**4 / 64 / (rho * np.pi * d**2 / 4 * g)) ** (1 / 3)
    out = []
    for k in np.asarray(kappa_lg, dtype=float):
        length = model(diameter=d, density=rho, young_modulus=E, poisson_ratio=nu,
                       natural_curvature=k / ell, natural_torsion=0.0, gravity=g, n=elements)
        out.append((length / ell) ** 3 if np.isfinite(length) else np.nan)
    return np.array(out)


def bend_twist_figure(measured: xr.Dataset, runs: Sequence[Run], path: Path, title: str = "",
                      curve: tuple[np.ndarray, np.ndarray] | None = None) -> list[Path]:
    """Phase diagram Γ against κ ℓ_g: observations, predicted transitions, threshold curve.

    Parameters
    ----------
    measured : xarray.Dataset
        The reduced bend-twist campaign (``gamma``, ``kappa_lg`` with sds, ``is_3d``).
    runs : sequence of Run
        Each graded solver variant (``transition_length`` with ``_sd`` and ``_unum``).
    path : pathlib.Path
        Output path without suffix; PNG and PDF are written.
    title : str
        Figure title.
    curve : (kappa_lg, gamma_c), optional
        Threshold curve of the perfect rod (:func:`bend_twist_threshold_curve`).

    Returns
    -------
    list of pathlib.Path
        Files written.

    Notes
    -----
    A predicted transition length L_c of a sample is drawn at Γ_c = Γ(L) (L_c / L)³ with the
    sample's own Γ(L) (so ℓ_g of the campaign's nominal values), its bar the band
    3 Γ_c s / L_c with s = √(sd² + u_num²); variants with identical predictions are drawn
    once, and the variants of a sample are spread sideways to stay readable.
    """
    ids = measured["sample_id"].to_numpy().astype(str)
    gamma = measured["gamma"].to_numpy().astype(float)
    klg = measured["kappa_lg"].to_numpy().astype(float)
    length = measured["length"].to_numpy().astype(float)
    shape = measured["is_3d"].to_numpy().astype(int)
    runs = distinct(runs, ["transition_length", "transition_length_sd",
                           "transition_length_unum"])
    labels = variant_labels(runs)
    styles = _styles(runs)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    if curve is not None:
        ax.plot(curve[0], curve[1], "k-", lw=1.3,
                label=f"threshold of the perfect rod ({BEND_TWIST_CURVE_ELEMENTS} elements)")
    for value, marker, name in ((0, "o", "observed 2D (planar)"), (1, "^", "observed 3D")):
        sel = shape == value
        ax.errorbar(klg[sel], gamma[sel], xerr=measured["kappa_lg_sd"].to_numpy()[sel],
                    yerr=measured["gamma_sd"].to_numpy()[sel], fmt=marker, ms=4.5,
                    color="k", mfc="white" if value == 0 else "k", mew=0.8, elinewidth=0.6,
                    capsize=1.2, label=name, zorder=4)
    span = float(np.ptp(klg)) if len(klg) > 1 else 1.0
    step = 0.012 * max(span, 0.5)
    for k, run in enumerate(runs):
        sim = run.simulated
        lc = sim["transition_length"].to_numpy().astype(float)
        band = np.hypot(*(np.where(np.isnan(v), 0.0, v) for v in (
            sim["transition_length_sd"].to_numpy().astype(float),
            sim["transition_length_unum"].to_numpy().astype(float))))
        offset = (k - (len(runs) - 1) / 2) * step + 2.5 * step * (len(runs) > 0)
        unbounded = not np.all(np.isfinite(band[np.isfinite(lc)]))
        first = True
        for sample in _samples(measured):
            i = int(np.flatnonzero(ids == sample)[0])
            if not np.isfinite(lc[i]):
                continue
            gc = gamma[i] * (lc[i] / length[i]) ** 3
            bar = 3 * gc * band[i] / lc[i] if np.isfinite(band[i]) else None
            ax.errorbar(klg[i] + offset, gc, yerr=bar, fmt=styles[k]["marker"], ms=4.5,
                        color=styles[k]["color"], mec="k", mew=0.4, elinewidth=1.0,
                        capsize=2, zorder=5,
                        label=f"{labels[k]}: predicted transition, {_grade_text(run.score)}"
                        + (" (no bar: band not finite)" if unbounded else "")
                        if first else None)
            first = False
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(
        lambda v, _: f"{v:g}" if f"{v:.1e}"[0] in "25" else ""))
    ax.set_xlabel("κ ℓ_g  (natural curvature × gravito-bending length)  [-]")
    ax.set_ylabel("Γ = ρ g S L³ / B  [-]")
    ax.grid(True, which="both", lw=0.3)
    if title:
        ax.set_title(title, fontsize=9.5)
    fig.tight_layout()
    _legend_below(fig, [ax], ncol=2)
    return _save(fig, path)


# -- lateral buckling ---------------------------------------------------------------------------
def lateral_phase_figure(measured: xr.Dataset, runs: Sequence[Run], path: Path,
                         title: str = "", points: int = 16) -> list[Path]:
    """Phase diagram Γ* against w/L: both models' thresholds with ν bands, observations.

    Parameters
    ----------
    measured : xarray.Dataset
        The reduced lateral-buckling campaign.
    runs : sequence of Run
        Each graded solver variant (``gamma_star_c`` at each case's w/L).
    path : pathlib.Path
        Output path without suffix; PNG and PDF are written.
    title : str
        Figure title.
    points : int
        Abscissae of the plate-strip curve.

    Returns
    -------
    list of pathlib.Path
        Files written.

    Notes
    -----
    Curves from :func:`physval_data.reference.buckling.gamma_star_c` at the first sample's ν,
    bands at ν ± its sd, and the fe-plate points of
    :func:`physval_data.reference.fe_plate.tabulated_curve` (no band). Observations are the
    tilt-0 readings, 2D / 3D by
    :func:`physval_data.protocols.lateral_buckling.observed_shape`. The solver's own threshold
    (its ``gamma_star_c`` at each observed w/L) is drawn per distinct variant.
    """
    from physval_data.protocols.lateral_buckling import observed_shape
    from physval_data.reference.buckling import gamma_star_c

    samples = measured.drop_dims("point").to_dataframe()
    nu = float(samples["poisson_ratio"].iloc[0])
    nu_sd = float(samples["poisson_ratio_sd"].iloc[0]) if "poisson_ratio_sd" in samples else 0.0
    wl = measured["w_over_L"].to_numpy().astype(float)
    gs = measured["gamma_star"].to_numpy().astype(float)
    shape = observed_shape(measured)
    flat = shape >= 0
    top = float(np.nanmax(wl)) * 1.15 if len(wl) else 1.0
    grid = np.linspace(0.0, top, points)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for model, colour, ls in (("rod", "0.35", "--"), ("plate-strip", "C3", "-")):
        x = grid if model == "plate-strip" else grid[[0, -1]]
        centre = gamma_star_c(x, nu, model)
        lo, hi = (gamma_star_c(x, v, model) for v in (nu + nu_sd, nu - nu_sd))
        ax.fill_between(x, np.minimum(lo, hi), np.maximum(lo, hi), color=colour, alpha=0.3, lw=0,
                        label=f"{model}: band ν = {nu:.2f} ± {nu_sd:.2f}")
        ax.plot(x, centre, color=colour, ls=ls, lw=1.4, label=f"{model} model: Γ*_c (reference)")
    fe_x, fe_y, fe_note = fe_plate_curve(nu, top)
    if len(fe_x):
        ax.plot(fe_x, fe_y, "s-", color="C0", ms=3.5, lw=1.2,
                label="fe-plate (Kirchhoff plate FE, Morley): Γ*_c")
    elif fe_note:
        ax.text(0.02, 0.97, fe_note, transform=ax.transAxes, va="top", fontsize=7.5, color="C0")
    for value, marker, name in ((0, "o", "observed 2D (α = 0)"), (1, "^", "observed 3D (α = 0)")):
        sel = flat & (shape == value)
        ax.errorbar(wl[sel], gs[sel], xerr=measured["w_over_L_sd"].to_numpy()[sel],
                    yerr=measured["gamma_star_sd"].to_numpy()[sel], fmt=marker, ms=5, color="k",
                    mfc="white" if value == 0 else "k", mew=0.8, elinewidth=0.6, capsize=1.2,
                    label=name, zorder=5)
    runs = distinct(runs, ["gamma_star_c"])
    labels = variant_labels(runs)
    styles = _styles(runs)
    marks = ("x", "+", "1", "2", "3", "4")
    order = np.argsort(wl)
    for k, run in enumerate(runs):
        gc = run.simulated["gamma_star_c"].to_numpy().astype(float)
        keep = order[np.isfinite(gc[order])]
        _, first = np.unique(wl[keep], return_index=True)
        keep = keep[np.sort(first)]
        ax.plot(wl[keep], gc[keep], marks[k % len(marks)], ms=6, mew=1.2,
                color=styles[k]["color"], zorder=6,
                label=f"{labels[k]}: its Γ*_c, {_grade_text(run.score)}")
    ax.set_xlim(0.0, top)
    ax.set_xlabel("w/L  (width / free length)  [-]")
    ax.set_ylabel("Γ* = ρ g h L³ / D  [-]")
    ax.grid(True, lw=0.3)
    if title:
        ax.set_title(title, fontsize=9.5)
    fig.tight_layout()
    _legend_below(fig, [ax], ncol=2)
    return _save(fig, path)


def fe_plate_curve(poisson_ratio: float, top: float) -> tuple[np.ndarray, np.ndarray, str]:
    """fe-plate Γ*_c at its tabulated w/L up to ``top``, cached per ν.

    Parameters
    ----------
    poisson_ratio : float
        Poisson's ratio. [-]
    top : float
        Largest w/L drawn. [-]

    Returns
    -------
    (ndarray, ndarray, str)
        w/L [-], Γ*_c [-], and a note that is empty unless no curve is drawn: ν is outside the
        model's range, or an eigen-solve did not converge (said on the figure, never drawn).
    """
    from physval_data.reference import fe_plate

    empty = np.empty(0)
    points = tuple(r for r in fe_plate.FIGURE_W_OVER_L if r <= top)
    if not points:
        return empty, empty, ""
    try:
        x, y = fe_plate.tabulated_curve(round(float(poisson_ratio), 6), points)
    except fe_plate.FEPlateInputError as exc:
        return empty, empty, f"fe-plate not drawn: {exc}"
    except fe_plate.FEPlateSolveError as exc:
        return empty, empty, f"fe-plate NOT CONVERGED: {exc}"
    return x, y, ""


def tilted_lengths(measured: xr.Dataset) -> list[float]:
    """Free lengths [m] read at more than one clamp tilt (the tilted-clamp experiment)."""
    length = measured["length"].to_numpy().astype(float)
    tilt = measured["tilt"].to_numpy().astype(float)
    return [float(L) for L in np.unique(length) if len(np.unique(tilt[length == L])) > 1]


def tilted_clamp_figure(measured: xr.Dataset, runs: Sequence[Run], path: Path,
                        title: str = "") -> list[Path]:
    """Lateral displacement / L against the clamp tilt α, one panel per plate length.

    Parameters
    ----------
    measured : xarray.Dataset
        The reduced lateral-buckling campaign (readings with a ``tilt`` [rad]).
    runs : sequence of Run
        Each graded solver variant (``lateral_displacement_over_L`` per case).
    path : pathlib.Path
        Output path without suffix; PNG and PDF are written.
    title : str
        Figure title.

    Returns
    -------
    list of pathlib.Path
        Files written (none when no length was read at more than one tilt).
    """
    lengths = tilted_lengths(measured)
    if not lengths:
        return []
    length = measured["length"].to_numpy().astype(float)
    tilt = np.degrees(measured["tilt"].to_numpy().astype(float))
    tilt_sd = np.degrees(measured["tilt_sd"].to_numpy().astype(float)) \
        if "tilt_sd" in measured else None
    D = measured["lateral_displacement_over_L"].to_numpy().astype(float)
    u_D = measured["lateral_displacement_over_L_sd"].to_numpy().astype(float)
    gs = measured["gamma_star"].to_numpy().astype(float)
    wl = measured["w_over_L"].to_numpy().astype(float)
    runs = distinct(runs, ["lateral_displacement_over_L"])
    labels = variant_labels(runs)
    styles = _styles(runs)
    cols = len(lengths)
    fig, axes = plt.subplots(1, cols, figsize=(3.9 * cols, 3.6), squeeze=False, sharey=True)
    for j, L in enumerate(lengths):
        ax = axes[0, j]
        sel = np.flatnonzero(length == L)
        sel = sel[np.argsort(tilt[sel], kind="stable")]
        for k, run in enumerate(runs):
            S = run.simulated["lateral_displacement_over_L"].to_numpy().astype(float)
            ax.plot(tilt[sel], S[sel], lw=1.1, ms=3.5, mfc="white", **styles[k],
                    label=f"{labels[k]}: {_grade_text(run.score)}"
                          f" (tilt {run.score.attrs.get('tilt_grade', '?')})")
        ax.errorbar(tilt[sel], D[sel], yerr=u_D[sel],
                    xerr=None if tilt_sd is None else tilt_sd[sel], fmt="o", ms=3.5, color="k",
                    elinewidth=0.7, capsize=1.2, zorder=5, label="measured")
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_title(f"L = {L * 100:.1f} cm: Γ* = {gs[sel[0]]:.1f}, w/L = {wl[sel[0]]:.2f}",
                     fontsize=8.5)
        ax.set_xlabel("clamp tilt α from the vertical  [deg]")
        ax.set_xlim(-3, 93)
        ax.set_xticks([0, 15, 30, 45, 60, 75, 90])
        ax.grid(True, lw=0.3)
    axes[0, 0].set_ylabel("lateral displacement of the free end / L  [-]")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    _legend_below(fig, list(axes[0]), ncol=2 if cols < 3 else 3)
    return _save(fig, path)


# -- the report's entry point -------------------------------------------------------------------
PROTOCOLS = ("stick_slip", "bend_twist", "lateral_buckling")
"""Protocols :func:`campaign_figures` draws."""


def campaign_figures(protocol: str, measured: xr.Dataset, runs: Sequence[Run], folder: Path,
                     label: str, title: str) -> list[tuple[str, Path]]:
    """Every figure of one campaign of a protocol in :data:`PROTOCOLS`; (caption, png) pairs.

    Parameters
    ----------
    protocol : str
        The campaign's protocol.
    measured : xarray.Dataset
        The reduced campaign.
    runs : sequence of Run
        Its graded solver variants, in report order.
    folder : pathlib.Path
        Figures folder.
    label : str
        Campaign label (e.g. ``C5``), used in file names.
    title : str
        Campaign title, used in figure titles and captions.

    Returns
    -------
    list of (str, pathlib.Path)
        Caption and PNG of each figure written (the PDF lies beside it).
    """
    out: list[tuple[str, Path]] = []
    heading = f"{label}: {title}"
    if protocol == "stick_slip":
        png = stick_slip_figure(measured, runs, folder / f"stick_slip-{label}", heading)[0]
        out.append((f"Stick-slip, campaign {label} ({title}): Q/P against Δy/L per sample, with"
                    " the reference, the sliding limit μ ± sd, the measured points (filled:"
                    " descending, open: ascending; only where P exceeds 3 sds) and each solver"
                    " variant; below, everything minus the reference", png))
        png = tip_drift_figure(measured, runs, folder / f"stick_slip-drift-{label}", heading)[0]
        out.append((f"Stick-slip, campaign {label}: tip displacement along the floor over L"
                    " against time per solver variant, with the grade's drift tolerance", png))
    elif protocol == "bend_twist":
        klg = measured["kappa_lg"].to_numpy().astype(float)
        lo = max(0.0, float(klg.min()) - 0.35 * max(float(np.ptp(klg)), 1.0))
        hi = float(klg.max()) + 0.35 * max(float(np.ptp(klg)), 1.0)
        grid = np.linspace(lo, hi, 22)
        gamma_c = bend_twist_threshold_curve(measured, grid)
        curve = None if gamma_c is None else (grid, gamma_c)
        png = bend_twist_figure(measured, runs, folder / f"bend_twist-{label}", heading,
                                curve)[0]
        out.append((f"Bend-twist, campaign {label} ({title}): phase diagram Γ against κ ℓ_g,"
                    " observed 2D / 3D shapes, each solver variant's predicted transition per"
                    " sample (bar: 3 Γ_c s / L_c, s its band)"
                    + ("" if curve is None else ", and the threshold of the perfect rod"), png))
    elif protocol == "lateral_buckling":
        png = lateral_phase_figure(measured, runs, folder / f"lateral_buckling-{label}",
                                   heading)[0]
        out.append((f"Lateral buckling, campaign {label} ({title}): phase diagram Γ* against"
                    " w/L with the threshold of the rod and plate-strip models (bands: ν ± sd),"
                    " the tilt-0 observations and each solver variant's own threshold", png))
        written = tilted_clamp_figure(measured, runs, folder / f"tilted_clamp-{label}", heading)
        if written:
            out.append((f"Tilted clamp, campaign {label}: lateral displacement of the free end"
                        " over L against the clamp tilt α, one panel per plate length, measured"
                        " and each solver variant", written[0]))
    return out
