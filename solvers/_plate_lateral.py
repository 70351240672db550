"""Plate solvers on the Lateral Buckling protocol (threshold and tilted clamp), shared code.

Used by ``koiter-shell`` (:mod:`solvers.koiter_shell.lateral_protocol`), by
``discrete-shell`` (:func:`solvers.discrete_shell.lateral.hinge_lateral_model`) and by
``projective-dynamics-plate`` (:func:`solvers.pd_plate_lateral.lateral_model`, with its own
transition prediction and per-tilt flagging through the model's optional hooks): a model gives
its threshold Γ*_c(w/L, ν) on a mesh of fixed topology and, optionally, the lateral
displacements along a tilt path (:class:`LateralShellModel`). For each sample: the tilt-0
transition length ``L_c`` where Γ*(L) = Γ*_c(w/L) (:func:`transition_length`), its numerical
uncertainty (Richardson from ``mesh_x`` and ``mesh_x // 2`` at the model's order) and its band
from the sample's material sds (first-order propagation of ``L³ = Γ*_c(w/L) D / (ρ g h)``, the
w/L-slope of Γ*_c by a finite difference, its ν-slope taken as the narrow limit's,
√((1 − ν)(1 − ν²))). For each measured length: Γ*_c at its w/L and, for a model with a tilt
path, the lateral displacement of the free end at every measured tilt, the tilts visited from
the largest down to 0 as the seed's experiment turns the clamp. A threshold-only model answers
the tilt-0 readings (their 3D/planar shape is Γ* against Γ*_c; no displacement) and its solver
marks the tilted readings not applicable. The plate is the sample's own (length, width,
thickness, material). A solve that does not converge flags its sample's or length's points
(no values).

The tilt path's shared parts: gravity in the plate's frame (:func:`gravity_direction`), the
reading (:func:`lateral_reading`) and the stepping along the tilts, each equilibrium
continued from the previous one, a failed step halved (:func:`follow_tilts`); both plate
models (``koiter-shell``, ``discrete-shell``) use them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from physval_data.errors import ConvergenceError
from physval_data.protocols.lateral_buckling import reduce as _lateral
from solvers.discrete_shell.mesh import n_across

TILT_HALVINGS = 6
"""A tilt step whose solve fails is halved, down to ``2**-TILT_HALVINGS`` of it."""


def gravity_direction(tilt: float) -> np.ndarray:
    """Unit gravity in the plate's frame (x along L, y across w, z normal) for a clamp whose
    width is tilted ``tilt`` [rad] from the vertical: ``(0, −cos α, −sin α)``. [-]"""
    return np.array([0.0, -math.cos(tilt), -math.sin(tilt)])


def lateral_reading(tip: np.ndarray, tilt: float) -> float:
    """Lateral displacement of the free end, ``y sin α − z cos α`` of its midpoint ``tip``:
    the horizontal component normal to the clamp's axis, positive toward the side the tilt
    leans the plate (the world's −y of
    :func:`physval_data.reference.rod3d_stability.lateral_displacement`). [m]"""
    return float(tip[1] * math.sin(tilt) - tip[2] * math.cos(tilt))


def follow_tilts(at_tilt: Callable[[np.ndarray, float], np.ndarray | None], state: np.ndarray,
                 start: float, tilts: np.ndarray,
                 read: Callable[[np.ndarray, float], float], label: str) -> np.ndarray:
    """Readings along a tilt path, each equilibrium continued from the previous one.

    Parameters
    ----------
    at_tilt : callable
        ``at_tilt(state, tilt) -> state`` of the equilibrium at ``tilt`` [rad] from ``state``,
        or None if that solve did not converge.
    state : numpy.ndarray
        The equilibrium at tilt ``start``.
    start : float
        Its tilt. [rad]
    tilts : numpy.ndarray
        Tilts to visit, in order (the seed turns the clamp from π/2 down to 0). [rad]
    read : callable
        ``read(state, tilt) -> reading``.
    label : str
        Solver name for the error message.

    Returns
    -------
    numpy.ndarray
        ``read`` at each tilt.

    Raises
    ------
    ConvergenceError
        When a step fails even after :data:`TILT_HALVINGS` halvings.
    """
    def step(state, a, b, depth):
        new = at_tilt(state, b)
        if new is not None:
            return new
        if depth >= TILT_HALVINGS:
            raise ConvergenceError(f"{label} lateral: Newton failed from tilt"
                                   f" {math.degrees(tilt_from):.3g} to {math.degrees(tilt_to):.3g}"
                                   f" deg (even from {math.degrees(a):.3g} to"
                                   f" {math.degrees(b):.3g} deg)")
        middle = 0.5 * (a + b)
        return step(step(state, a, middle, depth + 1), middle, b, depth + 1)

    out, previous = [], float(start)
    for alpha in np.asarray(tilts, dtype=float):
        if alpha != previous:
            tilt_from, tilt_to = previous, float(alpha)
            state = step(state, previous, float(alpha), 0)
            previous = float(alpha)
        out.append(read(state, float(alpha)))
    return np.array(out)


@dataclass(frozen=True)
class LateralShellModel:
    """What the lateral-buckling protocol needs from a plate model.

    Attributes
    ----------
    threshold : callable
        ``threshold(w_over_l, poisson_ratio, mesh_x, across, guess) -> Γ*_c`` on a mesh of
        ``mesh_x`` points along L and ``across`` points across (None: the default for w/L).
    mesh_x : int
        Mesh points along L of the default solve (the Richardson pair uses ``mesh_x // 2``).
    order : float
        Observed order of the threshold under refinement (for u_num). [-]
    tilted : callable, optional
        ``tilted(row, length, tilts) -> lateral displacements [m]`` for the tilts [rad] in the
        given order (largest first), or ``(displacements, failures)``: a NaN displacement
        flags its point and ``failures`` (messages) say why; None: a threshold-only model.
    transition : callable, optional
        ``transition(row) -> (L_c [m], sd [m], u_num [m], Γ*_c)`` of a sample, instead of
        :func:`transition_prediction`; its Γ*_c is then the first guess of every length's
        threshold (otherwise each length starts from the previous length's threshold).
    """

    threshold: Callable[..., float]
    mesh_x: int
    order: float
    tilted: Callable[[pd.Series, float, np.ndarray], object] | None = None
    transition: Callable[[pd.Series], tuple[float, float, float, float]] | None = None


def transition_length(width: float, weight_over_rigidity: float, poisson_ratio: float,
                      threshold: Callable[..., float], mesh_x: int, rtol: float = 1e-6
                      ) -> tuple[float, float]:
    """Length at which a plate of this width reaches its own threshold, Γ*(L) = Γ*_c(w/L).

    Fixed-point iteration ``L ← (Γ*_c(w/L) D / (ρ g h))^(1/3)`` (a contraction: Γ*_c varies
    slowly with w/L) on a mesh of fixed topology, the points across set at the first length;
    if the converged length would get another count (``n_across``), the iteration goes on with
    that count (unless it was tried before: a length at a rounding boundary keeps the first).

    Parameters
    ----------
    width : float
        Plate width w. [m]
    weight_over_rigidity : float
        ρ g h / D. [1/m³]
    poisson_ratio : float
        ν. [-]
    threshold : callable
        As :attr:`LateralShellModel.threshold`.
    mesh_x : int
        Mesh points along L.
    rtol : float
        Relative tolerance on L. [-]

    Returns
    -------
    (float, float)
        The transition length [m] and Γ*_c there [-].
    """
    gamma_c = 16.0
    length = (gamma_c / weight_over_rigidity) ** (1.0 / 3.0)
    across = n_across(int(mesh_x), length, width)
    tried = {across}
    for _ in range(40):
        gamma_c = threshold(min(width / length, 1.0), poisson_ratio, mesh_x, across, gamma_c)
        new = (gamma_c / weight_over_rigidity) ** (1.0 / 3.0)
        if abs(new - length) <= rtol * new:
            at_new = n_across(int(mesh_x), new, width)
            if at_new in tried:  # the mesh a plate of this length gets (or a 2-cycle of them)
                return new, gamma_c
            across = at_new
            tried.add(across)
        length = new
    raise ConvergenceError("lateral buckling: the transition length did not converge")


def _weight_over_rigidity(row: pd.Series, **change: float) -> float:
    """ρ g h / D of a sample row, with material values optionally changed. [1/m³]"""
    v = {k: float(row[k]) for k in ("young_modulus", "poisson_ratio", "density", "thickness")}
    v.update(change)
    rigidity = v["young_modulus"] * v["thickness"] ** 3 / (12.0 * (1.0 - v["poisson_ratio"] ** 2))
    return v["density"] * float(row["gravity"]) * v["thickness"] / rigidity


def transition_prediction(row: pd.Series, model: LateralShellModel
                          ) -> tuple[float, float, float]:
    """Tilt-0 transition length of one sample, its material sd and numerical uncertainty. [m]"""
    nu, width, mesh_x = float(row["poisson_ratio"]), float(row["width"]), model.mesh_x
    a = _weight_over_rigidity(row)
    lc, gamma_c = transition_length(width, a, nu, model.threshold, mesh_x)
    coarse, _ = transition_length(width, a, nu, model.threshold, max(4, mesh_x // 2))
    unum = abs(lc - coarse) / (2.0**model.order - 1.0)
    # d ln Γ*_c / d ln(w/L) on the same mesh, 2 % step in w/L
    across = n_across(mesh_x, lc, width)
    wl = min(width / lc, 1.0)
    step = 1.02 if 1.02 * wl <= 1.0 else 1.0 / 1.02
    slope = math.log(model.threshold(wl * step, nu, mesh_x, across, gamma_c)
                     / gamma_c) / math.log(step)
    # ln L (3 + s) = ln Γ_ν − ln a + s ln w,  a = 12 ρ g (1 − ν²) / (E h²)
    coefficients = {"density": -1.0, "young_modulus": 1.0, "thickness": 2.0, "width": slope}
    var = 0.0
    for name, coefficient in coefficients.items():
        value, sd = float(row[name]), float(row.get(name + "_sd", 0.0) or 0.0)
        if sd > 0.0 and value:
            var += (coefficient * sd / value / (3.0 + slope)) ** 2
    nu_sd = float(row.get("poisson_ratio_sd", 0.0) or 0.0)
    c_nu = 2.0 * nu / (1.0 - nu**2) - 1.0 / (2.0 * (1.0 - nu)) - nu / (1.0 - nu**2)
    var += (c_nu * nu_sd / (3.0 + slope)) ** 2
    return lc, lc * math.sqrt(var), unum


def run_lateral(inputs: pd.DataFrame, applicable: np.ndarray, variant: dict, name: str,
                model: LateralShellModel):
    """The simulated lateral-buckling dataset of a plate solver (see the module).

    ``applicable`` marks the rows the solver answers (a threshold-only model: the tilt-0
    readings of rectangular samples)."""
    size = len(inputs)
    lateral, gcs, lc, sd, unum = (np.full(size, np.nan) for _ in range(5))
    converged = np.zeros(size, bool)
    messages: list[str] = []
    positions = np.arange(size)
    for sid, rows in inputs[applicable].groupby("sample_id", sort=False):
        first = rows.iloc[0]
        try:
            if model.transition is None:
                sample_values, guess = transition_prediction(first, model), 16.0
            else:
                *sample_values, guess = model.transition(first)
        except (ConvergenceError, ValueError) as exc:
            messages.append(f"{sid}: transition: {exc}")
            continue  # without the sample's threshold none of its points is usable
        width, nu = float(first["width"]), float(first["poisson_ratio"])
        for length, group in rows.groupby("length", sort=True):
            where = positions[inputs.index.get_indexer(group.index)]
            order = np.argsort(-group["tilt"].to_numpy(), kind="stable")
            tilts = group["tilt"].to_numpy(dtype=float)[order]
            failures: list[str] = []
            try:
                here = model.threshold(min(width / float(length), 1.0), nu, model.mesh_x,
                                       None, guess)
                if model.transition is None:
                    guess = here
                if model.tilted is not None:
                    values = model.tilted(first, float(length), tilts)
                    if isinstance(values, tuple):
                        values, failures = values
                    lateral[where[order]] = values
            except (ConvergenceError, ValueError) as exc:
                messages.append(f"{sid} L={length:.4g} m: {exc}")
                continue
            messages.extend(f"{sid} L={length:.4g} m: {text}" for text in failures)
            gcs[where] = here
            lc[where], sd[where], unum[where] = sample_values
            converged[where] = (np.isfinite(lateral[where]) if model.tilted is not None
                                and failures else True)
    return _lateral.simulated_dataset(inputs, lateral, np.zeros(size), gcs, lc, sd, unum,
                                      converged, name, variant, messages, applicable)
