"""What every figure shares (matplotlib, PNG and PDF): saving, grade labels and colours; and the
convergence figure. Each protocol draws its own figures
(``physval_data/protocols/<name>/figures.py``).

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


def save_figure(fig: plt.Figure, path: Path) -> list[Path]:
    """Write a figure as PNG and PDF beside each other (no timestamps: reruns give the same
    bytes) and close it; the paths written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for suffix in (".png", ".pdf"):
        target = path.with_suffix(suffix)
        fig.savefig(target, dpi=150, bbox_inches="tight",
                    metadata={"CreationDate": None} if suffix == ".pdf" else {"Software": None})
        written.append(target)
    plt.close(fig)
    return written


def convergence_figure(studies: list[xr.Dataset], path: Path) -> list[Path]:
    """Max error against the protocol's exact reference vs resolution, log-log, one line per
    solver, one panel per protocol (in protocol order, labelled by
    :attr:`~physval_data.protocols.contract.Protocol.convergence_axes`)."""
    groups: dict[str, list[xr.Dataset]] = {}
    for study in studies:
        groups.setdefault(str(study.attrs.get("protocol", "cantilever")), []).append(study)
    from physval_data.protocols.registry import get_protocol

    names = sorted(groups, key=lambda name: (get_protocol(name).order, name)) or ["cantilever"]
    fig, axes = plt.subplots(1, len(names), figsize=(4.8 * len(names), 3.6), squeeze=False)
    colour = 0
    for ax, name in zip(axes[0], names, strict=True):
        group = groups.get(name, [])
        for study in group:
            n = study["resolution"].to_numpy()
            key = "" if len(names) == 1 else f"{study.attrs.get('resolution_key', '')}, "
            ax.loglog(n, study["max_error"].to_numpy(), "o-", color=f"C{colour}",
                      label=f"{study.attrs['solver']} ({key}order "
                            f"{float(study['observed_order'][-1]):.2f})")
            colour += 1
        ax.axhline(group[0].attrs["tolerance"] if group else 1e-3, color="0.4", ls="--",
                   lw=0.8, label="pass tolerance")
        ticks = sorted({float(n) for study in group for n in study["resolution"].to_numpy()})
        if ticks:
            ax.xaxis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
            ax.xaxis.set_major_formatter(matplotlib.ticker.FixedFormatter(
                [f"{t:g}" for t in ticks]))
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        xlabel, ylabel = get_protocol(name).convergence_axes
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if len(names) > 1:
            ax.set_title(name, fontsize=9)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)
