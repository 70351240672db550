"""Catalogue of named physical effects a cantilever model may have left out, and the data model.

Each :class:`Effect` is a one-parameter extension of the reference elastica
(:func:`physval_data.reference.elastica.solve_cantilever`) with a physical prior range. The
parameter is fitted in an *internal* coordinate (chosen so that the model is smooth and the
"no effect" value lies inside the range) and reported in physical units:

=====================  ===================  ====================================================
effect                 reported [units]     internal coordinate, model change
=====================  ===================  ====================================================
``natural_curvature``  κ̄ [1/m]              κ̄; rest curvature k̄ = κ̄ L (positive curls up)
``clamp_angle``        α [rad]              α; clamp tilted upward by α
``clamp_compliance``   k [N m/rad/m]        ψ = 1/k; c = (B/w) ψ / L, w the width (diameter of
                                            circular rods)
``rigidity_scale``     s [-]                ln s; Γ → Γ / s (B_true = s B_nominal)
``length_offset``      ΔL [m]               ΔL; δ = ΔL / L, W still read from the clamp edge
``tip_mass``           m [kg]               m; a weight m g at the free end (a tracking marker,
                                            a clip): tip load m / (λ L), λ the mass per length
``frame_tilt``         φ [rad]              φ; the reading frame (camera, ruler) is rotated by φ
                                            from gravity: H' = H cos φ + W sin φ,
                                            W' = W cos φ − H sin φ (positive: the end reads low)
``height_offset``      δH [m]               δH; H is read from a datum δH above the clamped
                                            mid-plane (the top of the clamp jaw): H' = H + δH
=====================  ===================  ====================================================

The last three are how these experiments go wrong in a lab beyond the clamp: a marker glued to
the tip to track it, a camera or ruler not plumb, and H read from the jaw's face rather than
from the strip. The first is mechanics (it enters the elastica's shear); the other two are
the observation model (they act on the computed H/L and W/L).

All effects are shared by every sample of a campaign (one clamp, one sheet, one stated modulus
scale, one marker type, one camera). Several effects can be switched on together (a
combination): each keeps its own parameter, and their ``apply`` functions compose.

The catalogue is pluggable: :mod:`physval_data.diagnosis.catalogue` loads every effect of the
entry-point group ``physval.effects`` (physval's own are registered there too), so an
:class:`Effect` defined in another package takes part in the diagnosis like a built-in one.

The data model, :class:`CantileverData`, is what the fit sees: per point the observed H/L and
W/L with reading sds, the length sd, the nominal Γ, and per sample the prior sd of a free log-Γ
factor (the material nuisance) and the bending rigidity per unit width.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import xarray as xr

from physval_data.diagnosis.contract import PhysicalEffect

__all__ = [
    "CANTILEVER_EFFECTS",
    "RELATIVE_LENGTH_OFFSET",
    "SIMULATOR_EFFECTS",
    "CantileverData",
    "Effect",
    "data_from_measured",
    "data_from_simulated",
    "model_inputs",
    "observe",
]


@dataclass(frozen=True)
class CantileverData:
    """What a cantilever diagnosis fits: observations, noise model and sample properties.

    Attributes
    ----------
    samples : tuple of str
        Sample identifiers, in the order of the per-sample arrays.
    sample_index : numpy.ndarray
        Index into ``samples`` of each point, shape (N,). [-]
    length : numpy.ndarray
        Measured free length per point. [m]
    gamma : numpy.ndarray
        Nominal Γ per point (stated material values, measured length). [-]
    rest_curvature : numpy.ndarray
        Stated natural curvature times length per point (baseline of the reference). [-]
    y : numpy.ndarray
        Observed H/L and W/L, shape (N, 2). [-]
    y_sd : numpy.ndarray
        Reading standard deviation of H/L and W/L (without the length part), shape (N, 2). [-]
    rel_length_sd : numpy.ndarray
        σ_L / L per point (enters both observables and Γ, correlated). [-]
    eta_sd : numpy.ndarray
        Prior sd of the log-Γ factor of each sample from its material sds (0: no nuisance). [-]
    rigidity_per_width : numpy.ndarray
        Nominal bending rigidity over width (over diameter for circular rods) per sample; NaN
        when unknown. [N m]
    width_label : tuple of str
        ``"width"`` or ``"diameter"`` per sample (what the clamp stiffness is per unit of).
    kind : str
        ``"measured"`` or ``"simulated"``.
    notes : list of str
        Remarks on how the data were read (fallbacks taken).
    points : numpy.ndarray or None
        Index, into the dataset's ``point`` dimension, of each point kept (those with finite
        H, W, L and Γ). [-]
    linear_density : numpy.ndarray or None
        Nominal mass per length of each sample (NaN or None when unknown; needed only by
        ``tip_mass``). [kg/m]
    model_offset : callable or None
        Added to the reference's H/L and W/L at every evaluation: called with the Γ each
        point is solved at (shape (m N,), m stacked parameter sets) it returns shape
        (m N, 2) — a solver's discrepancy from the reference at that Γ, when a campaign is
        diagnosed against that solver (:mod:`physval_data.diagnosis.against_solver`). [-]
    """

    samples: tuple[str, ...]
    sample_index: np.ndarray
    length: np.ndarray
    gamma: np.ndarray
    rest_curvature: np.ndarray
    y: np.ndarray
    y_sd: np.ndarray
    rel_length_sd: np.ndarray
    eta_sd: np.ndarray
    rigidity_per_width: np.ndarray
    width_label: tuple[str, ...]
    kind: str = "measured"
    notes: list[str] = field(default_factory=list)
    points: np.ndarray | None = None
    model_offset: Callable[[np.ndarray], np.ndarray] | None = None
    linear_density: np.ndarray | None = None

    @property
    def n_points(self) -> int:
        """Number of measurement points."""
        return int(self.length.size)


@dataclass(frozen=True)
class Effect(PhysicalEffect):
    """One named physical effect: a one-parameter extension of the reference model.

    Attributes
    ----------
    name : str
        Catalogue name (the JSON ``effect``).
    units : str
        Units of the reported parameter.
    description : str
        What the parameter means, with its sign convention.
    prior : tuple of float
        Physical prior range of the *reported* parameter (a stiffness prior is on k). [units]
    scale : float
        Typical size of the internal coordinate (conditioning of the fit).
    bounds : callable
        ``bounds(data) -> (lo, hi)`` of the internal coordinate: the prior range intersected
        with the range where the reference solver was verified, for this campaign.
    to_physical : callable
        ``(internal value, internal sd) -> (value, sd)`` in the reported units (delta method).
    from_physical : callable
        Reported value -> internal coordinate.
    start : float or callable
        Internal value the fit starts from (the "no effect" value), or ``start(data)``.
    note : str
        What the fit cannot tell apart, printed with the diagnosis.
    apply : callable
        ``apply(data, inputs, value, eta_per_point)`` switches the effect on in the solver
        inputs of :func:`model_inputs` (a dict of per-point arrays, modified in place: the
        arguments of :func:`~physval_data.reference.elastica.solve_cantilever` plus the
        observation terms ``frame_tilt`` [rad] and ``height_offset`` [-, over L]). A new
        entry of a catalogue is a new :class:`Effect` with its own ``apply``.
    protocols : tuple of str
        ``("cantilever",)``.
    order : int
        Rank in the catalogue (combinations are named in this order).
    """

    name: str
    units: str
    description: str
    prior: tuple[float, float]
    scale: float
    bounds: Callable[[CantileverData], tuple[float, float]]
    to_physical: Callable[[float, float], tuple[float, float]]
    from_physical: Callable[[float], float]
    start: float | Callable[[CantileverData], float] = 0.0
    note: str = ""
    apply: Callable[[CantileverData, dict, float, np.ndarray], None] | None = None
    protocols: tuple[str, ...] = ("cantilever",)
    order: int = 1000

    def start_value(self, data: CantileverData) -> float:
        """Starting internal value for this campaign."""
        return float(self.start(data) if callable(self.start) else self.start)


def _identity(value: float, sd: float) -> tuple[float, float]:
    return float(value), float(sd)


def _curvature_bounds(data: CantileverData) -> tuple[float, float]:
    # Prior |κ̄| ≤ 10 1/m (radius of curl ≥ 10 cm), and |κ̄ L| ≤ 2 over the campaign (beyond,
    # strongly curled rods may snap between equilibria).
    limit = min(10.0, 2.0 / float(np.max(data.length)))
    return -limit, limit


def _angle_bounds(data: CantileverData) -> tuple[float, float]:
    return -0.3, 0.3


def _compliance_bounds(data: CantileverData) -> tuple[float, float]:
    # ψ = 1/k ≥ 0; the largest ψ keeps c = (B/w) ψ / L ≤ 0.3 and k ≥ 0.01.
    ratio = data.rigidity_per_width[data.sample_index] / data.length
    ratio = ratio[np.isfinite(ratio)]
    if ratio.size == 0:
        return 0.0, 0.0
    return 0.0, min(100.0, 0.3 / float(np.max(ratio)))


def _stiffness(psi: float, sd: float) -> tuple[float, float]:
    if psi <= 0:
        return float("inf"), float("inf")
    return 1.0 / psi, sd / psi**2


def _scale(log_s: float, sd: float) -> tuple[float, float]:
    s = float(np.exp(log_s))
    return s, s * sd


def _length_bounds(data: CantileverData) -> tuple[float, float]:
    # Prior: a clamp lip between −10 mm and +20 mm, and never more than 30 % of the shortest L.
    shortest = float(np.min(data.length))
    return max(-0.010, -0.3 * shortest), min(0.020, 0.3 * shortest)


def _apply_curvature(data: CantileverData, inputs: dict, value: float, e: np.ndarray) -> None:
    inputs["rest_curvature"] = inputs["rest_curvature"] + value * data.length


def _apply_angle(data: CantileverData, inputs: dict, value: float, e: np.ndarray) -> None:
    inputs["clamp_angle"] = inputs["clamp_angle"] + value


def _apply_compliance(data: CantileverData, inputs: dict, value: float, e: np.ndarray) -> None:
    rigidity = np.nan_to_num(data.rigidity_per_width[data.sample_index]) * np.exp(-e)
    inputs["compliance"] = inputs["compliance"] + max(value, 0.0) * rigidity / data.length


def _apply_scale(data: CantileverData, inputs: dict, value: float, e: np.ndarray) -> None:
    inputs["gamma"] = inputs["gamma"] * np.exp(-value)


def _apply_length(data: CantileverData, inputs: dict, value: float, e: np.ndarray) -> None:
    inputs["length_offset"] = inputs["length_offset"] + value / data.length


def _tip_mass_bounds(data: CantileverData) -> tuple[float, float]:
    # Prior: a marker or clip of at most 10 g, and at most the weight of the lightest sample.
    density = data.linear_density
    if density is None or not np.all(np.isfinite(density)):
        return 0.0, 0.0
    lightest = float(np.min(density[data.sample_index] * data.length))
    return 0.0, min(0.010, lightest)


def _apply_tip_mass(data: CantileverData, inputs: dict, value: float, e: np.ndarray) -> None:
    strip_mass = data.linear_density[data.sample_index] * data.length
    inputs["tip_load"] = inputs["tip_load"] + max(value, 0.0) / strip_mass


def _apply_frame_tilt(data: CantileverData, inputs: dict, value: float, e: np.ndarray) -> None:
    inputs["frame_tilt"] = inputs["frame_tilt"] + value


def _height_bounds(data: CantileverData) -> tuple[float, float]:
    # Prior: a datum within ±5 mm of the mid-plane (a clamp jaw is a few mm thick).
    limit = min(0.005, 0.3 * float(np.min(data.length)))
    return -limit, limit


def _apply_height_offset(data: CantileverData, inputs: dict, value: float,
                         e: np.ndarray) -> None:
    inputs["height_offset"] = inputs["height_offset"] + value / data.length


def _apply_relative_length(data: CantileverData, inputs: dict, value: float,
                           e: np.ndarray) -> None:
    inputs["length_offset"] = inputs["length_offset"] + value


CANTILEVER_EFFECTS: dict[str, Effect] = {
    effect.name: replace(effect, order=rank)
    for rank, effect in enumerate((
        Effect(
            "natural_curvature", "1/m",
            "uniform rest curvature shared by the samples; positive curls the free end upward",
            (-10.0, 10.0), 0.3, _curvature_bounds, _identity, float, apply=_apply_curvature,
            note="rest curvature shifts H/L by about −κ̄L/2 at small Γ: on a design with a "
                 "narrow range of lengths it cannot be told from a clamp angle",
        ),
        Effect(
            "clamp_angle", "rad", "tilt of the clamp; positive tilts the sample upward",
            (-0.3, 0.3), 0.01, _angle_bounds, _identity, float, apply=_apply_angle,
            note="a clamp tilt shifts H/L by about −α at small Γ whatever L: on a design with a "
                 "narrow range of lengths it cannot be told from a natural curvature",
        ),
        Effect(
            "clamp_compliance", "N m/rad/m",
            "rotational stiffness of the clamp per unit width (per diameter for circular rods): "
            "the clamp rotates by moment / (stiffness × width)",
            (0.01, float("inf")), 1e-2, _compliance_bounds, _stiffness,
            # Start inside (c ≈ 0.006 at most): the trust region creeps along a bound at 0.
            lambda k: 1.0 / k, start=lambda data: 0.02 * _compliance_bounds(data)[1],
            apply=_apply_compliance,
            note="only stiff samples (large B/w over L) feel the clamp compliance; at a single "
                 "length it is indistinguishable from a lower rigidity",
        ),
        Effect(
            "rigidity_scale", "1",
            "true bending rigidity over the nominal one, common to the campaign",
            (0.3, 3.0), 0.05, lambda data: (float(np.log(0.3)), float(np.log(3.0))), _scale,
            lambda s: float(np.log(s)), apply=_apply_scale,
            note="the sag measures B over the weight only: a scale of E, of h³ (d⁴), of 1/ρ, of "
                 "the plate factor 1/(1 − ν²) or of g cannot be told apart; with one sample it "
                 "is degenerate with that sample's material nuisance",
        ),
        Effect(
            "length_offset", "m",
            "effective free length minus the measured one (a clamp lip); W is still read from "
            "the clamp edge", (-0.010, 0.020), 1e-3, _length_bounds, _identity, float,
            apply=_apply_length,
            note="a lip lengthens every sample by the same ΔL: on one length it mimics a "
                 "rigidity change",
        ),
        Effect(
            "tip_mass", "kg",
            "a mass at the free end of every sample (a tracking marker, a clip), the same "
            "for each; ≥ 0", (0.0, 0.010), 1e-4, _tip_mass_bounds, _identity, float,
            apply=_apply_tip_mass,
            note="a tip mass weighs most on short, light samples; on a single sample it can "
                 "mimic a lower rigidity",
        ),
        Effect(
            "frame_tilt", "rad",
            "rotation of the reading frame (camera, ruler) from the vertical of gravity; "
            "positive makes the free end read lower (H' = H cos φ + W sin φ)",
            (-0.1, 0.1), 0.005, lambda data: (-0.1, 0.1), _identity, float,
            apply=_apply_frame_tilt,
            note="a tilted frame moves H by about φ W and W by about −φ H: at small Γ it mimics "
                 "a clamp angle, at large Γ it shifts W instead",
        ),
        Effect(
            "height_offset", "m",
            "H read from a datum δH above the strip's mid-plane at the clamp (the top of the "
            "jaw, a ruler's zero); positive adds to every H",
            (-0.005, 0.005), 1e-4, _height_bounds, _identity, float,
            apply=_apply_height_offset,
            note="a datum offset adds the same δH to every reading: its weight on H/L falls as "
                 "1/L, unlike a clamp angle",
        ),
    ))
}
"""The cantilever catalogue, by name."""

NATURAL_CURVATURE = CANTILEVER_EFFECTS["natural_curvature"]
CLAMP_ANGLE = CANTILEVER_EFFECTS["clamp_angle"]
CLAMP_COMPLIANCE = CANTILEVER_EFFECTS["clamp_compliance"]
RIGIDITY_SCALE = CANTILEVER_EFFECTS["rigidity_scale"]
LENGTH_OFFSET = CANTILEVER_EFFECTS["length_offset"]
TIP_MASS = CANTILEVER_EFFECTS["tip_mass"]
FRAME_TILT = CANTILEVER_EFFECTS["frame_tilt"]
HEIGHT_OFFSET = CANTILEVER_EFFECTS["height_offset"]
# the eight above are registered in the ``physval.effects`` entry-point group

RELATIVE_LENGTH_OFFSET = Effect(
    "length_offset_relative", "1",
    "effective free length over the measured one minus 1, the same for every length (a "
    "simulator whose clamp sits inside its first element of a fixed element count: half an "
    "element); reported as length_offset in metres at the median length",
    (-0.3, 0.3), 1e-2, lambda data: (-0.3, 0.3), _identity, float,
    note="a lip proportional to L, δ = ΔL/L the same for every length",
    apply=_apply_relative_length,
)
"""Variant of ``length_offset`` for simulated data (the offset scales with the mesh)."""

SIMULATOR_EFFECTS: dict[str, Effect] = {**CANTILEVER_EFFECTS,
                                        RELATIVE_LENGTH_OFFSET.name: RELATIVE_LENGTH_OFFSET}
"""Catalogue used by :func:`~physval_data.diagnosis.report.diagnose_simulated`."""

def model_inputs(data: CantileverData, eta: np.ndarray,
                 effect: Effect | Sequence[Effect] | None,
                 value: float | Sequence[float]) -> dict[str, np.ndarray]:
    """Arguments of :func:`solve_cantilever` per point, and the observation terms, for given
    nuisances and effects.

    Parameters
    ----------
    data : CantileverData
        The campaign.
    eta : numpy.ndarray
        Log-Γ factor per sample (material nuisance): Γ_true = Γ_nominal e^η. [-]
    effect : Effect, sequence of Effect, or None
        The effect(s) switched on, or None for the reference.
    value : float or sequence of float
        The internal coordinate of each effect (see the module docstring).

    Returns
    -------
    dict
        ``gamma``, ``rest_curvature``, ``clamp_angle``, ``compliance``, ``length_offset``,
        ``tip_load`` (solver arguments) and ``frame_tilt``, ``height_offset`` (observation
        terms, see :func:`observe`), arrays of shape (N,). [-]
    """
    e = np.asarray(eta, dtype=float)[data.sample_index]
    zero = np.zeros(data.n_points)
    inputs = {"gamma": data.gamma * np.exp(e), "rest_curvature": data.rest_curvature.copy(),
              **{key: zero.copy() for key in (*SOLVER_TERMS, *OBSERVATION_TERMS)}}
    effects, values = as_effects(effect, value)
    for spec, v in zip(effects, values, strict=True):
        spec.apply(data, inputs, v, e)
    return inputs


SOLVER_TERMS = ("clamp_angle", "compliance", "length_offset", "tip_load")
"""Per-point arguments of the elastica that effects may set besides Γ and the rest curvature."""

OBSERVATION_TERMS = ("frame_tilt", "height_offset")
"""Per-point observation terms that effects may set (applied by :func:`observe`)."""


def as_effects(effect: Effect | Sequence[Effect] | None,
               value: float | Sequence[float]) -> tuple[tuple[Effect, ...], tuple[float, ...]]:
    """Normalise one effect, several or none, and their values, to two tuples."""
    if effect is None:
        return (), ()
    if isinstance(effect, Effect):
        return (effect,), (float(value),)
    values = tuple(float(v) for v in np.atleast_1d(value))
    return tuple(effect), values


def observe(h_over_l: np.ndarray, w_over_l: np.ndarray, frame_tilt: np.ndarray,
            height_offset: np.ndarray) -> np.ndarray:
    """What the readings show of a computed end point: frame rotation, then datum offset.

    Parameters
    ----------
    h_over_l, w_over_l : numpy.ndarray
        Computed drop and reach of the free end over L. [-]
    frame_tilt : numpy.ndarray
        Rotation φ of the reading frame; positive makes the end read lower. [rad]
    height_offset : numpy.ndarray
        Datum offset δH over L added to H/L. [-]

    Returns
    -------
    numpy.ndarray
        Read H/L and W/L, shape (N, 2). [-]
    """
    if not (np.any(frame_tilt) or np.any(height_offset)):
        return np.column_stack([h_over_l, w_over_l])
    c, s = np.cos(frame_tilt), np.sin(frame_tilt)
    return np.column_stack([h_over_l * c + w_over_l * s + height_offset,
                            w_over_l * c - h_over_l * s])


def _log_gamma_sd(ds: xr.Dataset, sample: str, circle: bool) -> tuple[float, float]:
    """Relative sd of Γ from the material sds of one sample, and its B/w. [-], [N m]."""

    def get(name: str) -> tuple[float, float]:
        if name not in ds or "sample" not in ds[name].dims:
            return float("nan"), 0.0
        value = float(ds[name].sel(sample=sample))
        sd_name = name + "_sd"
        sd = float(ds[sd_name].sel(sample=sample)) if sd_name in ds else 0.0
        return value, (0.0 if not np.isfinite(sd) else sd)

    rho, rho_sd = get("density")
    modulus, modulus_sd = get("young_modulus")
    terms = [(rho_sd / rho) ** 2, (modulus_sd / modulus) ** 2]
    if circle:
        d, d_sd = get("diameter")
        terms.append((2 * d_sd / d) ** 2)
        rigidity = modulus * np.pi * d**3 / 64
    else:
        h, h_sd = get("thickness")
        nu, nu_sd = get("poisson_ratio")
        nu = 0.0 if not np.isfinite(nu) else nu
        terms += [(2 * h_sd / h) ** 2, (2 * nu * nu_sd / (1 - nu**2)) ** 2]
        rigidity = modulus * h**3 / (12 * (1 - nu**2))
    return float(np.sqrt(np.nansum(terms))), float(rigidity)


def _linear_density(ds: xr.Dataset, sample: str, circle: bool) -> float:
    """Nominal mass per length of one sample, NaN when a value is missing. [kg/m]"""

    def get(name: str) -> float:
        if name not in ds or "sample" not in ds[name].dims:
            return float("nan")
        return float(ds[name].sel(sample=sample))

    if circle:
        return get("density") * np.pi * get("diameter") ** 2 / 4
    return get("density") * get("thickness") * get("width")


def data_from_measured(measured: xr.Dataset) -> CantileverData:
    """Read a reduced cantilever dataset into the fit's data model.

    The reading sds of H and W and the sd of the length are taken from ``H_sd``, ``W_sd`` and
    ``length_sd``; the material sds of each sample give the prior sd of its log-Γ factor
    (``(σ_ρ/ρ)² + (σ_E/E)² + (2σ_h/h)² + (2νσ_ν/(1−ν²))²`` for strips, ``(2σ_d/d)²`` instead
    of the last two for rods). Where these are missing the reduced ``H_over_L_sd``,
    ``W_over_L_sd`` and the part of ``gamma_sd`` beyond the length are used instead.

    Parameters
    ----------
    measured : xarray.Dataset
        Output of :func:`physval_data.protocols.reduce_campaign` for a cantilever campaign.

    Returns
    -------
    CantileverData
    """
    notes: list[str] = []
    ids = measured["sample_id"].to_numpy().astype(str)
    if "sample" in measured.coords:
        samples = tuple(str(s) for s in measured["sample"].to_numpy())
    else:
        samples = tuple(dict.fromkeys(ids))
    index = np.array([samples.index(i) for i in ids])
    length = measured["length"].to_numpy().astype(float)
    gamma = measured["gamma"].to_numpy().astype(float)
    y = np.column_stack([measured["H_over_L"].to_numpy(), measured["W_over_L"].to_numpy()])
    if all(name in measured for name in ("H_sd", "W_sd", "length_sd")):
        y_sd = np.column_stack([measured["H_sd"].to_numpy() / length,
                                measured["W_sd"].to_numpy() / length])
        rel_length_sd = measured["length_sd"].to_numpy() / length
    else:
        y_sd = np.column_stack([measured["H_over_L_sd"].to_numpy(),
                                measured["W_over_L_sd"].to_numpy()])
        rel_length_sd = np.zeros_like(length)
        notes.append("no H_sd/W_sd/length_sd: the reduced H/L and W/L sds are used as "
                      "independent reading noise")
    sections = (measured["cross_section"].to_numpy().astype(str)
                if "cross_section" in measured else np.array(["rectangle"] * len(samples)))
    eta_sd = np.zeros(len(samples))
    rigidity = np.full(len(samples), np.nan)
    density = np.full(len(samples), np.nan)
    labels = []
    for k, sample in enumerate(samples):
        circle = sections[k] == "circle"
        labels.append("diameter" if circle else "width")
        density[k] = _linear_density(measured, sample, circle)
        sd, b = _log_gamma_sd(measured, sample, circle)
        if not np.isfinite(sd) or sd == 0:
            mine = index == k
            total = measured["gamma_sd"].to_numpy()[mine] / gamma[mine]
            sd = float(np.sqrt(max(0.0, np.median(total**2 - (3 * rel_length_sd[mine]) ** 2))))
            notes.append(f"{sample}: material sds taken from gamma_sd")
        eta_sd[k] = sd
        rigidity[k] = b
    rest = (measured["natural_curvature_L"].to_numpy().astype(float)
            if "natural_curvature_L" in measured else np.zeros_like(length))
    rel_length_sd = np.nan_to_num(rel_length_sd)
    keep = (np.isfinite(y).all(axis=1) & np.isfinite(gamma) & (gamma >= 0)
            & np.isfinite(length) & (length > 0))
    if (~keep).any():
        notes.append(f"{int((~keep).sum())} points without finite H, W, L or Γ left out")
    if not keep.any():
        raise ValueError("no point of the campaign has finite H, W, length and Γ")
    if not (np.isfinite(y_sd[keep]).all() and (y_sd[keep] > 0).all()):
        raise ValueError("the H and W readings need positive standard deviations to be "
                         "diagnosed (state them in [uncertainty] or as _sd columns)")
    return CantileverData(
        samples=samples, sample_index=index[keep], length=length[keep], gamma=gamma[keep],
        rest_curvature=np.nan_to_num(rest)[keep], y=y[keep], y_sd=y_sd[keep],
        rel_length_sd=rel_length_sd[keep], eta_sd=eta_sd,
        rigidity_per_width=rigidity, width_label=tuple(labels), kind="measured", notes=notes,
        points=np.flatnonzero(keep), linear_density=density,
    )


def data_from_simulated(simulated: xr.Dataset, measured: xr.Dataset | None = None,
                        numerical_sd: float | None = 1e-4) -> CantileverData:
    """Read a simulated cantilever dataset as data to diagnose against the reference.

    A simulator is given the nominal Γ exactly: there is no material nuisance and no length
    noise; every simulated H/L and W/L carries the same stated numerical sd.

    Parameters
    ----------
    simulated : xarray.Dataset
        ``sample_id``, ``length``, ``gamma``, ``H_over_L``, ``W_over_L`` per point (the output
        of :func:`physval_data.protocols.cantilever.simulated_dataset`); points whose values
        are not finite (not converged) are left out.
    measured : xarray.Dataset, optional
        The measured dataset the simulation ran on, for the sample geometry (needed only by
        ``clamp_compliance``, which is left out of the catalogue without it).
    numerical_sd : float
        Stated numerical standard deviation of the simulated H/L and W/L. [-]

    Returns
    -------
    CantileverData
    """
    ok = np.isfinite(simulated["H_over_L"].to_numpy()) & np.isfinite(
        simulated["W_over_L"].to_numpy())
    ids = simulated["sample_id"].to_numpy().astype(str)[ok]
    samples = tuple(dict.fromkeys(ids))
    index = np.array([samples.index(i) for i in ids])
    length = simulated["length"].to_numpy().astype(float)[ok]
    rigidity = np.full(len(samples), np.nan)
    labels = ["width"] * len(samples)
    if measured is not None:
        reference = data_from_measured(measured)
        for k, sample in enumerate(samples):
            if sample in reference.samples:
                j = reference.samples.index(sample)
                rigidity[k] = reference.rigidity_per_width[j]
                labels[k] = reference.width_label[j]
    y = np.column_stack([simulated["H_over_L"].to_numpy()[ok],
                         simulated["W_over_L"].to_numpy()[ok]])
    if numerical_sd is None:
        # the solver's own Richardson estimate, floored so that round-off is never "physics"
        floor = 1e-4
        y_sd = np.column_stack([
            np.maximum(np.nan_to_num(simulated[f"{name}_unum"].to_numpy()[ok]), floor)
            if f"{name}_unum" in simulated else np.full(int(ok.sum()), floor)
            for name in ("H_over_L", "W_over_L")])
        notes = ["simulated data: sd of H/L and W/L = the solver's Richardson numerical"
                 f" uncertainty (floor {floor:g}), no material nuisance (the simulator was"
                 " given the nominal values)"]
    else:
        y_sd = np.full_like(y, numerical_sd)
        notes = [f"simulated data: numerical sd {numerical_sd:g} on H/L and W/L, no material "
                 "nuisance (the simulator was given the nominal values)"]
    if (~ok).any():
        notes.append(f"{int((~ok).sum())} non-converged simulated points left out")
    return CantileverData(
        samples=samples, sample_index=index, length=length,
        gamma=simulated["gamma"].to_numpy().astype(float)[ok],
        rest_curvature=np.zeros_like(length), y=y, y_sd=y_sd,
        rel_length_sd=np.zeros_like(length), eta_sd=np.zeros(len(samples)),
        rigidity_per_width=rigidity, width_label=tuple(labels), kind="simulated", notes=notes,
    )
