"""Each bend-twist sample's transition length, tabulated once per diagnosis and interpolated.

The solver runs every sample on a small grid of natural torsion and of the κ ℓ_g factor
(:func:`build_tables`); :class:`TransitionTables` interpolates ln L_c (PCHIP) between the
nodes for the fits of :mod:`physval_data.protocols.bend_twist.fit`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr
from scipy.interpolate import PchipInterpolator

from physval_data.errors import ConvergenceError
from physval_data.protocols.bend_twist.catalogue import BEND_TWIST_EFFECTS, effect_spec
from physval_data.protocols.bend_twist.readings import BendTwistData

__all__ = ["FACTOR_GRID", "GAMMA_ALREADY_3D", "GAMMA_NO_TRANSITION", "SOLVER", "TABLE_EFFECTS",
           "TORSION_GRID", "TransitionTables", "build_tables"]

SOLVER = "kirchhoff-rod-3d"
"""Registry name of the model."""

TORSION_GRID = (0.0, 0.1, 0.4, 1.0, 2.0, 3.0, 4.5, 6.5, 10.0)
"""Natural torsions at which each sample's transition is solved. [1/m]"""

FACTOR_GRID = (0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2)
"""Factors on κ ℓ_g at which each sample's transition is solved (torsion ignored). [-]"""

GAMMA_NO_TRANSITION = 2000.0
"""Γ standing for "no transition": the top of the solver's search (L_c = ℓ_g 2000^(1/3)). [-]"""

GAMMA_ALREADY_3D = 0.05
"""Γ standing for "3D at any length": the bottom of the solver's search. [-]"""


@dataclass
class TransitionTables:
    """Each sample's transition on a grid of natural torsion and of the κ ℓ_g factor.

    Attributes
    ----------
    torsion, factor : numpy.ndarray
        The grids (:data:`TORSION_GRID` [1/m], :data:`FACTOR_GRID` [-]).
    ln_lc_torsion, ln_sd_torsion : numpy.ndarray
        ln L_c [ln m] and ln of the relative material band per (sample, torsion).
    ln_lc_factor, ln_sd_factor : numpy.ndarray
        The same per (sample, factor) (κ scaled, torsion ignored).
    solver_rows : int
        Rows the solver ran. [-]
    seconds : float
        Wall time of the solver runs. [s]
    """

    torsion: np.ndarray
    factor: np.ndarray
    ln_lc_torsion: np.ndarray
    ln_sd_torsion: np.ndarray
    ln_lc_factor: np.ndarray
    ln_sd_factor: np.ndarray
    solver_rows: int = 0
    seconds: float = 0.0

    def __post_init__(self):
        self._torsion = PchipInterpolator(self.torsion, self.ln_lc_torsion, axis=1)
        self._torsion_sd = PchipInterpolator(self.torsion, self.ln_sd_torsion, axis=1)
        self._factor = PchipInterpolator(self.factor, self.ln_lc_factor, axis=1)
        self._factor_sd = PchipInterpolator(self.factor, self.ln_sd_factor, axis=1)

    @property
    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(L_c [m], relative band [-]) per sample of the reference (no torsion, κ as stated)."""
        return self.at("none", 0.0)

    def at(self, effect: str, value: float) -> tuple[np.ndarray, np.ndarray]:
        """Transition length and relative material band per sample under an effect.

        Parameters
        ----------
        effect : str
            ``"none"`` or a name of :data:`BEND_TWIST_EFFECTS`.
        value : float
            The effect's parameter (ignored for ``none``). [its units]

        Returns
        -------
        lc : numpy.ndarray
            Transition length per sample. [m]
        rel_sd : numpy.ndarray
            Relative sd of L_c from the material sds (the η prior). [-]
        """
        if effect == "none":
            return self.with_curvature_factor(1.0)
        try:
            spec = effect_spec(effect)
        except KeyError:
            spec = None
        if spec is None or spec.apply is None:
            raise ValueError(f"bend-twist effect {effect!r} is not read from the tables")
        return spec.apply(self, value)

    def with_torsion(self, torsion: float) -> tuple[np.ndarray, np.ndarray]:
        """(L_c [m], relative band [-]) per sample with a natural torsion (clipped to the
        grid). [1/m]"""
        t = float(np.clip(torsion, self.torsion[0], self.torsion[-1]))
        return np.exp(self._torsion(t)), np.exp(self._torsion_sd(t))

    def with_curvature_factor(self, factor: float) -> tuple[np.ndarray, np.ndarray]:
        """The same with every natural curvature scaled by ``factor`` (1: the reference)."""
        if factor == 1.0:
            i = int(np.argmin(np.abs(self.factor - 1.0)))
            return np.exp(self.ln_lc_factor[:, i]), np.exp(self.ln_sd_factor[:, i])
        return np.exp(self._factor(float(factor))), np.exp(self._factor_sd(float(factor)))

    def with_rigidity_factor(self, factor: float) -> tuple[np.ndarray, np.ndarray]:
        """The same with the bending rigidity scaled by ``factor``: l_g, and with it L_c and
        κ l_g, scale as factor^(1/3)."""
        f = float(factor) ** (1.0 / 3.0)
        return f * np.exp(self._factor(f)), np.exp(self._factor_sd(f))


TABLE_EFFECTS = tuple(name for name, spec in BEND_TWIST_EFFECTS.items() if spec.apply)
"""The effects :meth:`TransitionTables.at` reads from its tables (those with an ``apply``)."""


def _table_rows(data: BendTwistData, column: str, values: tuple[float, ...]) -> pd.DataFrame:
    """One solver row per (sample, value), each its own ``sample_id``."""
    rows = []
    for k, sample in enumerate(data.samples):
        base = data.sample_rows.iloc[k]
        for value in values:
            row = base.copy()
            row["sample_id"] = f"{sample}|{column}={value:g}"
            if column == "natural_torsion":
                row["natural_torsion"] = value
            else:  # factor on the natural curvature (and its sd: same relative sd)
                row["natural_curvature"] = base["natural_curvature"] * value
                row["natural_curvature_sd"] = base["natural_curvature_sd"] * value
            row["kappa_lg"] = row["natural_curvature"] * row["gravito_length"]
            row["tau_lg"] = row["natural_torsion"] * row["gravito_length"]
            rows.append(row)
    out = pd.DataFrame(rows).reset_index(drop=True)
    out["point"] = np.arange(len(out))
    return out


def _read_table(data: BendTwistData, sim: xr.Dataset, values: tuple[float, ...],
                failed_gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """(ln L_c, ln relative sd) of shape (samples, values) from a solver run of the rows."""
    k, m = len(data.samples), len(values)
    lc = sim["transition_length"].to_numpy().astype(float).reshape(k, m)
    sd = sim["transition_length_sd"].to_numpy().astype(float).reshape(k, m)
    ell = data.sample_rows["gravito_length"].to_numpy(dtype=float)[:, None]
    lc = np.where(np.isnan(lc), ell * failed_gamma ** (1 / 3), lc)
    lc = np.minimum(lc, ell * GAMMA_NO_TRANSITION ** (1 / 3))
    rel = sd / lc
    ok = np.isfinite(rel) & (rel > 1e-4)
    for row in range(k):  # no band where there is no transition: the row's median band
        fallback = np.median(rel[row][ok[row]]) if ok[row].any() else 0.05
        rel[row] = np.where(ok[row], rel[row], fallback)
    return np.log(lc), np.log(rel)


def build_tables(data: BendTwistData, solver=None, variant: dict | None = None,
                 torsion: tuple[float, ...] = TORSION_GRID,
                 factor: tuple[float, ...] = FACTOR_GRID) -> TransitionTables:
    """Solve every sample's transition on the torsion and κ ℓ_g-factor grids (two solver runs).

    Parameters
    ----------
    data : BendTwistData
        The campaign.
    solver : object, optional
        Anything with ``run("bend_twist", inputs, natural_torsion=..., **variant)`` returning
        ``transition_length`` and ``transition_length_sd`` (default: the reference 3D rod,
        :class:`~physval_data.reference.rod3d_model.Rod3DReference`).
    variant : dict, optional
        Further solver variant values (``n_elements``).
    torsion, factor : tuple of float
        The grids; ``torsion`` starts at 0 and ``factor`` contains 1.

    Returns
    -------
    TransitionTables

    Raises
    ------
    ConvergenceError
        If the reference transition (no torsion, κ as stated) cannot be solved.
    """
    if solver is None:
        from physval_data.reference.rod3d_model import Rod3DReference

        solver = Rod3DReference()
    variant = {k: v for k, v in (variant or {}).items() if k != "natural_torsion"}
    run = _transitions_only(solver, variant) or solver.run
    start = time.perf_counter()
    factor_rows = _table_rows(data, "natural_curvature", factor)
    sim_f = run("bend_twist", factor_rows, natural_torsion="ignore", **variant)
    base = int(np.argmin(np.abs(np.asarray(factor) - 1.0)))
    lc_base = sim_f["transition_length"].to_numpy().astype(float).reshape(
        len(data.samples), len(factor))[:, base]
    if np.any(np.isnan(lc_base)):
        raise ConvergenceError(f"{SOLVER} could not solve the reference transition: "
                               f"{sim_f.attrs.get('convergence_messages', '')}")
    ln_lc_f, ln_sd_f = _read_table(data, sim_f, factor, GAMMA_NO_TRANSITION)
    positive = tuple(t for t in torsion if t > 0)
    torsion_rows = _table_rows(data, "natural_torsion", positive)
    sim_t = run("bend_twist", torsion_rows, natural_torsion="include", **variant)
    ln_lc_t, ln_sd_t = _read_table(data, sim_t, positive, GAMMA_ALREADY_3D)
    ln_lc_t = np.column_stack([ln_lc_f[:, base], ln_lc_t])
    ln_sd_t = np.column_stack([ln_sd_f[:, base], ln_sd_t])
    return TransitionTables(np.array((0.0, *positive)), np.asarray(factor, float), ln_lc_t,
                            ln_sd_t, ln_lc_f, ln_sd_f,
                            solver_rows=len(factor_rows) + len(torsion_rows),
                            seconds=time.perf_counter() - start)


def _transitions_only(solver, variant: dict):
    """For the reference 3D rod (its ``run`` unchanged): a ``run`` giving each row's
    ``transition_length`` and ``transition_length_sd`` as the solver's does, without its
    Richardson run at half the elements (the tables use no u_num); else None."""
    from physval_data.protocols.bend_twist.reference import bend_twist_prediction
    from physval_data.reference.rod3d_model import Rod3DReference

    if not (isinstance(solver, Rod3DReference)
            and type(solver)._run_bend_twist is Rod3DReference._run_bend_twist):
        return None
    n = int(solver.resolve_variant(variant)["n_elements"])

    def run(protocol: str, rows: pd.DataFrame, natural_torsion: str, **_) -> xr.Dataset:
        lc, sd = np.full(len(rows), np.nan), np.full(len(rows), np.nan)
        messages = []
        for i in range(len(rows)):
            try:
                lc[i], sd[i], _ = bend_twist_prediction(rows.iloc[i], n,
                                                        natural_torsion == "include",
                                                        numerical_uncertainty=False)
            except ConvergenceError as exc:
                messages.append(f"{rows['sample_id'].iloc[i]}: {exc}")
        return xr.Dataset({"transition_length": ("point", lc),
                           "transition_length_sd": ("point", sd)},
                          attrs={"convergence_messages": "; ".join(messages)})

    return run
