"""Shared fixtures: writing campaign folders and stores in temporary directories."""

from __future__ import annotations

from pathlib import Path

import pytest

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
