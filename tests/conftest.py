"""Shared fixtures: writing campaign folders and stores in temporary directories."""

from __future__ import annotations

from pathlib import Path

import pytest

from physval_data import _blas_threads  # noqa: F401  (before numpy: one BLAS thread)

EXAMPLE_TOML = """protocol = "cantilever"
title = "PET strips, clamp A"
[uncertainty]
length = "0.5 mm"
H = "1 mm"
W = "1 mm"
"""
EXAMPLE_SAMPLES = (
    "sample_id,material,cross_section,thickness [mm],width [mm],density [kg/m^3],"
    "young_modulus [GPa],poisson_ratio,thickness_sd [mm],width_sd [mm],density_sd [kg/m^3],"
    "young_modulus_sd [GPa],poisson_ratio_sd\n"
    "PET-1,PET,rectangle,0.2500,30.000,1380.0,5.0000,0.400,0.00375,0.1500,13.80,0.1500,0.030\n"
)
EXAMPLE_MEASUREMENTS = (
    "sample_id,length [cm],H [cm],W [cm]\nPET-1,13.316,1.4205,13.293\nPET-1,22.415,9.7753,19.875\n"
)
DATA = Path(__file__).parent / "data"


def numpy_then_kernels(kernels, call):
    """``call()`` on the numpy path, then with the compiled ``kernels`` module switched on
    (its previous setting restored): ``(numpy result, kernel result)``."""
    previous = kernels.set_enabled(False)
    try:
        plain = call()
        kernels.set_enabled(True)
        compiled = call()
    finally:
        kernels.set_enabled(previous)
    return plain, compiled


def write_campaign(folder: Path, toml: str = EXAMPLE_TOML, samples: str = EXAMPLE_SAMPLES,
                   measurements: str = EXAMPLE_MEASUREMENTS) -> Path:
    """Write a campaign folder; a None part is left out."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in (("campaign.toml", toml), ("samples.csv", samples),
                       ("measurements.csv", measurements)):
        if text is not None:
            (folder / name).write_text(text)
    return folder


@pytest.fixture
def example_campaign(tmp_path: Path) -> Path:
    """The foundation issue's example campaign, exactly as written."""
    return write_campaign(tmp_path / "pet")


@pytest.fixture
def store_path(tmp_path: Path) -> Path:
    """A fresh store directory."""
    return tmp_path / "store"


def bundled_plate_rows(lengths_tilts: dict[float, tuple[float, ...]]):
    """Sweep rows of the bundled tilted-clamp campaign's first plate at these lengths [m]
    and tilts [deg] (Γ* scaled as L³, w/L with L)."""
    import math

    import numpy as np
    import pandas as pd

    from physval_data.io.campaign import read_campaign
    from physval_data.protocols import reduce_campaign
    from physval_data.protocols.lateral_buckling import reduce as lateral_buckling

    root = Path(__file__).resolve().parents[1]
    measured = reduce_campaign(read_campaign(
        root / "experiments" / "lateral_buckling" / "synthetic-tilted-clamp-seed-plates"))
    first = lateral_buckling.sweep_inputs(measured).iloc[0]
    rows = []
    for length, tilts in lengths_tilts.items():
        for tilt in tilts:
            row = first.copy()
            row["length"], row["tilt"] = length, math.radians(tilt)
            row["gamma_star"] = first["gamma_star"] * (length / first["length"]) ** 3
            row["w_over_L"] = first["width"] / length
            rows.append(row)
    out = pd.DataFrame(rows).reset_index(drop=True)
    out["point"] = np.arange(len(out))
    return out
