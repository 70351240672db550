"""Figures (matplotlib, PNG and PDF): cantilever H/W against Γ per solver variant, convergence.

The report only reads datasets; nothing here runs a solver.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from physval_data.reference.elastica import master_curve  # noqa: E402

GRADE_COLOURS = {"pass": "#1a7f37", "OK": "#b08800", "fail": "#cf222e", "refine": "#8250df"}
"""Grade colours of figures and the HTML page (refine: purple, its own colour)."""


def grade_label(attrs) -> str:
    """A grade as figures write it: ``pass (p=0.93)``, ``refine (u_num 83 %)`` or
    ``refine (u_num unknown)``."""
    grade = str(attrs.get("grade", "?"))
    if grade == "refine":
        share = float(attrs.get("u_num_share", float("nan")))
        return "refine (u_num unknown)" if not np.isfinite(share) else \
            f"refine (u_num {share:.0%} of u_val²)"
    p = attrs.get(f"p_{grade}")
    return f"{grade} (p={float(p):.2f})" if p is not None else grade


def _save(fig: plt.Figure, path: Path) -> list[Path]:
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for suffix in (".png", ".pdf"):
        target = path.with_suffix(suffix)
        fig.savefig(target, dpi=150, bbox_inches="tight",
                    metadata={"CreationDate": None} if suffix == ".pdf" else {"Software": None})
        written.append(target)
    plt.close(fig)
    return written


def _data_points(ax: plt.Axes, measured: xr.Dataset) -> None:
    materials = measured["material"].to_series()
    point_material = materials.reindex(measured["sample_id"].to_numpy()).to_numpy()
    for k, material in enumerate(sorted(set(point_material))):
        sel = point_material == material
        ax.errorbar(measured["gamma"].to_numpy()[sel], measured["H_over_W"].to_numpy()[sel],
                    xerr=measured["gamma_sd"].to_numpy()[sel],
                    yerr=measured["H_over_W_sd"].to_numpy()[sel], fmt="o", ms=3.5,
                    color=f"C{k}", elinewidth=0.8, capsize=1.5, label=f"data: {material}",
                    zorder=3)


def cantilever_figure(measured: xr.Dataset, panels: list[tuple[xr.Dataset, xr.Dataset]],
                      path: Path, title: str = "") -> list[Path]:
    """H/W against Γ: master curve, measured points by material, one panel per variant.

    Parameters
    ----------
    measured : xarray.Dataset
        The reduced campaign.
    panels : list of (simulated, score)
        Each solver variant's dataset and its grade.
    path : pathlib.Path
        Output path without suffix; PNG and PDF are written.
    title : str
        Figure title.

    Returns
    -------
    list of pathlib.Path
        Files written.
    """
    count = max(1, len(panels))
    cols = min(3, count)
    rows = int(np.ceil(count / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False,
                             sharex=True, sharey=True)
    gamma = measured["gamma"].to_numpy()
    grid = np.geomspace(max(gamma.min() / 2, 1e-3), gamma.max() * 2, 200)
    curve = master_curve(grid)
    for ax, item in zip(axes.flat, panels or [(None, None)], strict=False):
        ax.plot(grid, curve.H_over_W, "k-", lw=1.2, label="master curve (elastica)")
        _data_points(ax, measured)
        if item[0] is not None:
            simulated, score = item
            # the score holds only the points the solver applies to, with their own Γ
            g = score["gamma"].to_numpy()
            order = np.argsort(g)
            g = g[order]
            S = score["S"].to_numpy()[order]
            u_val = score["u_val"].to_numpy()[order]
            ax.fill_between(g, S - u_val, S + u_val, color="0.6", alpha=0.35, lw=0,
                            label="simulation ± u_val")
            ax.plot(g, S, "s", ms=3, mfc="none", color="C3", label="simulation")
            grade = str(score.attrs["grade"])
            ax.set_title(f"{simulated.attrs['solver']}\n{simulated.attrs['variant']}: "
                         f"{grade_label(score.attrs)}", fontsize=8.5,
                         color=GRADE_COLOURS.get(grade, "k"))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="major", lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("Γ = ρgSL³/B  [-]")
    for ax in axes[:, 0]:
        ax.set_ylabel("H/W  [-]")
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=6.5, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def convergence_figure(studies: list[xr.Dataset], path: Path) -> list[Path]:
    """Max error against the master curve vs resolution, log-log, one line per solver."""
    fig, ax = plt.subplots(figsize=(4.8, 3.6))
    for k, study in enumerate(studies):
        n = study["resolution"].to_numpy()
        ax.loglog(n, study["max_error"].to_numpy(), "o-", color=f"C{k}",
                  label=f"{study.attrs['solver']} (order {float(study['observed_order'][-1]):.2f})")
    ax.axhline(studies[0].attrs["tolerance"] if studies else 1e-3, color="0.4", ls="--", lw=0.8,
               label="pass tolerance")
    ticks = sorted({int(n) for study in studies for n in study["resolution"].to_numpy()})
    if ticks:
        ax.xaxis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FixedFormatter([str(t) for t in ticks]))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("resolution (elements / vertices)  [-]")
    ax.set_ylabel("max |error| of H/L, W/L  [-]")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)
