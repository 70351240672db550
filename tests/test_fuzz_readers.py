"""Fuzzing the CSV and TOML readers: anything thrown at them gives a campaign or our own error."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from conftest import EXAMPLE_MEASUREMENTS, EXAMPLE_SAMPLES, EXAMPLE_TOML, write_campaign
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from physval_data.errors import CampaignError
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign

cells = st.one_of(
    st.text(max_size=12),
    st.sampled_from(["", "nan", "NaN", "inf", "-1", "0", "1e400", "1,5", '"', "PET-1", "[cm]"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)
headers = st.one_of(
    st.sampled_from(["sample_id", "length [cm]", "H [cm]", "W [cm]", "H [kg]", "W [", "length",
                     "H_sd [mm]", "x [furlong]", "W [cm]", "length [cm]"]),
    st.text(max_size=10),
)


def _check(folder: Path) -> None:
    try:
        campaign = read_campaign(folder)
        reduce_campaign(campaign)
    except CampaignError as exc:
        assert exc.problems, "a CampaignError must list its problems"
        for problem in exc.problems:
            assert str(problem).strip()


@pytest.mark.slow  # 150 generated files through the reader (~35 s)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(headers, min_size=1, max_size=5),
       st.lists(st.lists(cells, min_size=0, max_size=6), max_size=5))
def test_measurement_csv_fuzz(header, rows):
    text = ",".join(header) + "\n" + "\n".join(",".join(r) for r in rows)
    root = Path(tempfile.mkdtemp())
    try:
        _check(write_campaign(root / "c", measurements=text))
    finally:
        shutil.rmtree(root)


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=200))
def test_samples_csv_binary_fuzz(data):
    root = Path(tempfile.mkdtemp())
    try:
        folder = write_campaign(root / "c")
        (folder / "samples.csv").write_bytes(data)
        _check(folder)
    finally:
        shutil.rmtree(root)


toml_values = st.one_of(st.text(max_size=15), st.integers().map(str), st.sampled_from(
    ['"cantilever"', '"0.5 mm"', '"1 kg"', "true", "[1, 2]", '"x"', "{a = 1}", '"nan mm"']))


@pytest.mark.slow  # 150 generated campaign.toml files through the reader (~35 s)
@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["protocol", "title", "synthetic", "seed",
                                           "uncertainty", "[uncertainty]", "H", "length"]),
                          toml_values), max_size=6),
       st.text(max_size=40))
def test_campaign_toml_fuzz(pairs, noise):
    text = "\n".join(k if k.startswith("[") else f"{k} = {v}" for k, v in pairs) + "\n" + noise
    root = Path(tempfile.mkdtemp())
    try:
        _check(write_campaign(root / "c", toml=text))
        _check(write_campaign(root / "d", toml=EXAMPLE_TOML + text,
                              samples=EXAMPLE_SAMPLES, measurements=EXAMPLE_MEASUREMENTS))
    finally:
        shutil.rmtree(root)
