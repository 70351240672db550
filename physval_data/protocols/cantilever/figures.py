"""Figures of the Cantilever protocol (PNG and PDF): H/W against Γ per solver variant, with the
master curve of the reference elastica; from the stored datasets only."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.ticker import NullLocator  # noqa: E402

from physval_data.reference.elastica import master_curve  # noqa: E402
from physval_data.report.figures import GRADE_COLOURS, grade_label, save_figure  # noqa: E402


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
        # no minor ticks: with one panel per solver variant (30 in the default report) the
        # log axes' minor ticks were 60 % of the figure's time (86 s for the bundled campaign
        # on this 2-core machine, the bulk of `physval report` after one campaign is edited)
        ax.xaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_minor_locator(NullLocator())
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
    return save_figure(fig, path)
