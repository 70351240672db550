"""Seeded synthetic campaigns of the threshold protocols: Bend-Twist and Lateral Buckling.

As in :mod:`physval_data.synth`: stated material values with sds, "true" values drawn within
them, lengths set to the millimetre, the response of a reference model at the true values, and
reading noise. The response of these tests needs a 3D rod solver, which lives in the
``solvers`` package (the core never imports it): the generators take the model as a callable,
and ``solvers.rod3d_protocols`` provides the built-in one (``bend_twist_truth``,
``lateral_truth``). Every campaign written says ``synthetic = true`` with its generator, the
model used and the seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from physval_data.units import STANDARD_GRAVITY

GENERATOR = "physval.synth_rods3d"

BendTwistModel = Callable[..., float]
"""``model(diameter=, density=, young_modulus=, poisson_ratio=, natural_curvature=,
natural_torsion=, gravity=) -> transition length [m]`` (inf when there is none)."""

LateralModel = Callable[..., np.ndarray]
"""``model(length=, tilts=, thickness=, width=, density=, young_modulus=, poisson_ratio=,
misalignment=, gravity=) -> lateral displacement of the free end per tilt [m]``."""


@dataclass(frozen=True)
class CurlyRod:
    """Stated values (and sds) of a synthetic curly rod, SI."""

    sample_id: str
    diameter: float
    diameter_sd: float
    density: float
    density_sd: float
    young_modulus: float
    young_modulus_sd: float
    poisson_ratio: float
    poisson_ratio_sd: float
    natural_curvature: float
    natural_curvature_sd: float
    natural_torsion: float
    natural_torsion_sd: float


CURLY_RODS = (
    CurlyRod("VPS-A", 3.6e-3, 0.1e-3, 1170.0, 30.0, 1.3e6, 0.15e6, 0.49, 0.005, 40.0, 1.0, 0.0,
             0.5),
    CurlyRod("VPS-B", 3.6e-3, 0.1e-3, 1170.0, 30.0, 1.3e6, 0.15e6, 0.49, 0.005, 57.0, 1.0, 0.0,
             0.5),
    CurlyRod("VPS-C", 3.0e-3, 0.1e-3, 1170.0, 30.0, 1.3e6, 0.15e6, 0.49, 0.005, 80.0, 1.5, 0.0,
             0.5),
)
"""Stated values of the synthetic bend-twist rods (VPS, plausible for the seed's material)."""


def _draw(rng: np.random.Generator, value: float, sd: float) -> float:
    return float(value + sd * rng.standard_normal())


def bend_twist_campaign(seed: int, model: BendTwistModel, *, lengths_per_rod: int = 8,
                        spread: float = 0.25, length_sd: float = 1e-3,
                        model_name: str = "kirchhoff-rod-3d", torsion_offset: float = 0.0,
                        rods: tuple[CurlyRod, ...] = CURLY_RODS) -> dict[str, str]:
    """Texts of a synthetic bend-twist campaign (campaign.toml, samples.csv, measurements.csv).

    Each rod is observed at ``lengths_per_rod`` lengths spread by ``spread`` (relative) around
    its true transition length; the shape is 3D where the true length (setting plus a length
    error of sd ``length_sd``) exceeds the transition.

    ``torsion_offset`` [1/m] adds a hidden natural torsion, common to every rod, to the true
    values given to ``model`` (the stated values do not show it; the generator line does): the
    missing physics of the bend-twist diagnosis. It acts only if ``model`` uses the natural
    torsion (``bend_twist_truth(..., use_torsion=True)``). ``rods`` replaces the stated rods
    (:data:`CURLY_RODS`).
    """
    rng = np.random.default_rng(seed)
    sample_lines = ["sample_id,material,cross_section,diameter [mm],density [kg/m^3],"
                    "young_modulus [MPa],poisson_ratio,natural_curvature [1/m],"
                    "natural_torsion [1/m],diameter_sd [mm],density_sd [kg/m^3],"
                    "young_modulus_sd [MPa],poisson_ratio_sd,natural_curvature_sd [1/m],"
                    "natural_torsion_sd [1/m]"]
    rows = ["sample_id,length [cm],shape"]
    for rod in rods:
        true = {name: _draw(rng, getattr(rod, name), getattr(rod, name + "_sd"))
                for name in ("diameter", "density", "young_modulus", "poisson_ratio",
                             "natural_curvature", "natural_torsion")}
        true["natural_torsion"] += torsion_offset
        lc = float(model(gravity=STANDARD_GRAVITY, **true))
        settings = np.round(lc * np.linspace(1 - spread, 1 + spread, lengths_per_rod), 3)
        actual = settings + length_sd * rng.standard_normal(len(settings))
        rows += [f"{rod.sample_id},{s * 100:.1f},{'3D' if a > lc else '2D'}"
                 for s, a in zip(settings, actual, strict=True)]
        sample_lines.append(
            f"{rod.sample_id},VPS,circle,{rod.diameter * 1e3:g},{rod.density:g},"
            f"{rod.young_modulus / 1e6:g},{rod.poisson_ratio:g},{rod.natural_curvature:g},"
            f"{rod.natural_torsion:g},{rod.diameter_sd * 1e3:g},{rod.density_sd:g},"
            f"{rod.young_modulus_sd / 1e6:g},{rod.poisson_ratio_sd:g},"
            f"{rod.natural_curvature_sd:g},{rod.natural_torsion_sd:g}")
    toml = (
        'protocol = "bend_twist"\n'
        f'title = "Synthetic curly VPS rods (seed {seed})"\n'
        "synthetic = true\n"
        f'generator = "{GENERATOR}.bend_twist_campaign v1: planar/3D transition of the'
        f' {model_name} model at true values drawn within the stated sds, length error'
        + (f", natural torsion offset by {torsion_offset:g} 1/m (hidden)"
           if torsion_offset else "") + '"\n'
        f"seed = {seed}\n\n[uncertainty]\n"
        f'length = "{length_sd * 1e3:g} mm"\n')
    return {"campaign.toml": toml, "samples.csv": "\n".join(sample_lines) + "\n",
            "measurements.csv": "\n".join(rows) + "\n"}


SEED_PLATES = {"thickness": (0.10e-3, 0.005e-3), "width": (0.10, 0.5e-3),
               "density": (1410.0, 20.0), "young_modulus": (7.75e9 * (1 - 0.35**2), 0.3e9),
               "poisson_ratio": (0.35, 0.02)}
"""The seed's section-5 plates (h = 0.10 mm, w = 10 cm, rho = 1410, E/(1-nu^2) = 7.75 GPa,
nu = 0.35), with stated sds chosen here (the seed gives none)."""

SEED_LENGTHS = (0.17, 0.23, 0.27)
"""Free lengths of the seed's three plates. [m]"""

SEED_TILTS = (90, 75, 60, 45, 30, 20, 15, 10, 8, 6, 4, 3, 2, 1, 0)
"""Clamp tilts of a synthetic sweep, in visiting order (dense near 0, where an imperfect
pitchfork shows). [deg]"""


def lateral_buckling_campaign(seed: int, model: LateralModel, *,
                              tilts_deg: tuple[float, ...] = SEED_TILTS,
                              extra_lengths: tuple[float, ...] = (0.19, 0.21, 0.25),
                              misalignment_deg: float = 1.0, reading_sd: float = 2e-3,
                              length_sd: float = 0.5e-3, tilt_sd_deg: float = 0.2,
                              model_name: str = "kirchhoff-rod-3d plate-strip"
                              ) -> dict[str, str]:
    """Texts of the synthetic tilted-clamp campaign of the seed's section 5.

    One plate sample with the seed's values (true values drawn within the stated sds), at the
    lengths 17, 23, 27 cm turned from 90 deg down to 0 (``tilts_deg``, dense at small tilt
    where the seed's curves part), plus tilt-0 readings at ``extra_lengths`` to bracket the
    threshold. The clamp of the synthetic rig is misaligned by ``misalignment_deg`` about its
    axis (the imperfection of the seed's discussion): the model receives it, the campaign
    states it in its generator line only. Every tilt is set with an independent error of sd
    ``tilt_sd_deg`` (the stated tilt sd), every length with one of sd ``length_sd``, and
    every reading has Gaussian noise of sd ``reading_sd``.
    """
    rng = np.random.default_rng(seed)
    true = {k: _draw(rng, *v) for k, v in SEED_PLATES.items()}
    rows = ["sample_id,length [cm],tilt [deg],lateral_displacement [cm]"]
    for length in SEED_LENGTHS + tuple(extra_lengths):
        tilts = tilts_deg if length in SEED_LENGTHS else (0.0,)
        actual = length + length_sd * rng.standard_normal()
        set_tilts = np.asarray(tilts, float) + tilt_sd_deg * rng.standard_normal(len(tilts))
        values = np.asarray(model(length=actual, tilts=np.radians(set_tilts),
                                  misalignment=np.radians(misalignment_deg),
                                  gravity=STANDARD_GRAVITY, **true), dtype=float)
        noisy = values + reading_sd * rng.standard_normal(len(values))
        rows += [f"P1,{length * 100:.1f},{t:g},{d * 100:.2f}"
                 for t, d in zip(tilts, noisy, strict=True)]
    stated = {k: v[0] for k, v in SEED_PLATES.items()}
    sds = {k: v[1] for k, v in SEED_PLATES.items()}
    samples = (
        "sample_id,material,cross_section,thickness [mm],width [cm],density [kg/m^3],"
        "young_modulus [GPa],poisson_ratio,thickness_sd [mm],width_sd [cm],density_sd [kg/m^3],"
        "young_modulus_sd [GPa],poisson_ratio_sd\n"
        f"P1,polystyrene,rectangle,{stated['thickness'] * 1e3:g},{stated['width'] * 100:g},"
        f"{stated['density']:g},{stated['young_modulus'] / 1e9:.6g},{stated['poisson_ratio']:g},"
        f"{sds['thickness'] * 1e3:g},{sds['width'] * 100:g},{sds['density']:g},"
        f"{sds['young_modulus'] / 1e9:g},{sds['poisson_ratio']:g}\n")
    toml = (
        'protocol = "lateral_buckling"\n'
        f'title = "Synthetic tilted clamp, the seed\'s three plates (seed {seed})"\n'
        "synthetic = true\n"
        f'generator = "{GENERATOR}.lateral_buckling_campaign v2: {model_name} model at true'
        f' values drawn within the stated sds, clamp misaligned by {misalignment_deg:g} deg,'
        f' tilt set within {tilt_sd_deg:g} deg, Gaussian reading noise"\n'
        f"seed = {seed}\n\n[uncertainty]\n"
        f'length = "{length_sd * 1e3:g} mm"\ntilt = "{tilt_sd_deg:g} deg"\n'
        f'lateral_displacement = "{reading_sd * 1e3:g} mm"\n')
    return {"campaign.toml": toml, "samples.csv": samples,
            "measurements.csv": "\n".join(rows) + "\n"}
