"""Reading campaigns: the contract example, units, and every bad-input case."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import EXAMPLE_MEASUREMENTS, EXAMPLE_SAMPLES, EXAMPLE_TOML, write_campaign

from physval_data.cli import main
from physval_data.errors import CampaignError
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.store import Store


def test_example_campaign_ingests_exactly_as_written(example_campaign):
    campaign = read_campaign(example_campaign)
    assert campaign.protocol == "cantilever"
    assert campaign.title == "PET strips, clamp A"
    sample = campaign.samples.loc["PET-1"]
    assert sample["thickness"] == pytest.approx(0.25e-3)
    assert sample["thickness_sd"] == pytest.approx(3.75e-6)
    assert sample["young_modulus"] == pytest.approx(5e9)
    assert sample["density_sd"] == pytest.approx(13.8)
    meas = campaign.measurements
    assert meas["length"].tolist() == pytest.approx([0.13316, 0.22415])
    assert meas["H_sd"].tolist() == pytest.approx([1e-3, 1e-3])  # from [uncertainty]
    assert meas["row"].tolist() == [2, 3]
    assert not campaign.synthetic


@pytest.mark.parametrize("unit,factor", [("cm", 100.0), ("mm", 1000.0), ("m", 1.0),
                                         ("in", 1 / 0.0254)])
def test_same_campaign_in_any_length_unit_gives_same_dataset(tmp_path, unit, factor):
    reference = reduce_campaign(read_campaign(write_campaign(tmp_path / "ref")))
    lines = EXAMPLE_MEASUREMENTS.strip().splitlines()[1:]
    rows = []
    for line in lines:
        sample, *values = line.split(",")
        rows.append(",".join([sample] + [repr(float(v) / 100 * factor) for v in values]))
    text = f"sample_id,H [{unit}],length [{unit}],W [{unit}]\n"  # columns in another order too
    text += "\n".join(f"{r.split(',')[0]},{r.split(',')[2]},{r.split(',')[1]},{r.split(',')[3]}"
                      for r in rows) + "\n"
    toml = EXAMPLE_TOML.replace('"0.5 mm"', f'"{0.5e-3 * factor} {unit}"')
    toml = toml.replace('"1 mm"', f'"{1e-3 * factor} {unit}"')
    converted = reduce_campaign(read_campaign(write_campaign(tmp_path / unit, toml=toml,
                                                             measurements=text)))
    for name in ("gamma", "gamma_sd", "H_over_L", "W_over_L", "H_over_W", "H_over_W_sd"):
        # 1e-10: the readings pass through a unit factor and decimal text both ways, a few
        # ulps each, which the propagated sds amplify (seen 1.2e-12 with NumPy 2.4 / Pint
        # 0.25); a wrong conversion is off by the factor itself
        np.testing.assert_allclose(converted[name], reference[name], rtol=1e-10, err_msg=name)


def test_extra_columns_are_kept_with_a_warning(tmp_path):
    folder = write_campaign(tmp_path / "c", measurements=EXAMPLE_MEASUREMENTS.replace(
        "W [cm]\n", "W [cm],temperature [degC]\n").replace("13.293\n", "13.293,21\n").replace(
        "19.875\n", "19.875,22\n"))
    campaign = read_campaign(folder)
    assert any("temperature" in w for w in campaign.warnings)
    ds = reduce_campaign(campaign)
    assert ds["extra_temperature"].values.tolist() == [21.0, 22.0]


BAD_CASES = {
    "unknown unit": ({"measurements": EXAMPLE_MEASUREMENTS.replace("H [cm]", "H [furlongz]")},
                     ("measurements.csv", "H [furlongz]", "unknown unit")),
    "wrong dimension": ({"measurements": EXAMPLE_MEASUREMENTS.replace("length [cm]",
                                                                      "length [kg]")},
                        ("measurements.csv", "length [kg]", "dimension")),
    "missing column": ({"measurements": "sample_id,length [cm],H [cm]\nPET-1,13.3,1.4\n"},
                       ("measurements.csv", "'W'", "missing required column")),
    "non-numeric cell": ({"measurements": EXAMPLE_MEASUREMENTS.replace("1.4205", "1,4205")
                          .replace("PET-1,13.316,1,4205", "PET-1,13.316,abc")},
                         ("measurements.csv", "row 2", "not a number")),
    "zero length": ({"measurements": EXAMPLE_MEASUREMENTS.replace("13.316", "0")},
                    ("row 2", "length [cm]", "strictly positive")),
    "negative thickness": ({"samples": EXAMPLE_SAMPLES.replace(",0.2500,", ",-0.25,")},
                           ("samples.csv", "row 2", "thickness [mm]")),
    "zero modulus": ({"samples": EXAMPLE_SAMPLES.replace(",5.0000,", ",0,")},
                     ("samples.csv", "row 2", "young_modulus [GPa]")),
    "NaN": ({"measurements": EXAMPLE_MEASUREMENTS.replace("19.875", "NaN")},
            ("row 3", "W [cm]", "NaN")),
    "unknown sample": ({"measurements": EXAMPLE_MEASUREMENTS.replace("PET-1,22", "PET-9,22")},
                       ("row 3", "sample_id", "unknown sample_id 'PET-9'")),
    "duplicated sample": ({"samples": EXAMPLE_SAMPLES + EXAMPLE_SAMPLES.splitlines()[1] + "\n"},
                          ("samples.csv", "row 3", "duplicated")),
    "unknown protocol": ({"toml": EXAMPLE_TOML.replace('"cantilever"', '"trampoline"')},
                         ("campaign.toml", "protocol", "unknown protocol")),
    "malformed TOML": ({"toml": EXAMPLE_TOML.replace('title = "PET', 'title = PET')},
                       ("campaign.toml", "malformed TOML", "")),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_input_is_reported_with_file_row_column_and_nothing_is_written(tmp_path, case,
                                                                           capsys):
    overrides, expected = BAD_CASES[case]
    folder = write_campaign(tmp_path / "bad", **overrides)
    with pytest.raises(CampaignError) as info:
        read_campaign(folder)
    message = str(info.value)
    for part in expected:
        assert part in message, (case, message)
    for line in message.splitlines():
        assert "\n" not in line and len(line) < 300
    store = tmp_path / "store"
    status = main(["--store", str(store), "ingest", str(folder)])
    assert status == 2
    err = capsys.readouterr().err
    assert all(part in err for part in expected)
    assert Store(store).entries() == []


def test_all_problems_of_a_campaign_are_reported_at_once(tmp_path):
    measurements = ("sample_id,length [kg],H [cm],W [cm]\nPET-9,13.3,abc,13.2\n"
                    "PET-1,-1,1.0,NaN\n")
    folder = write_campaign(tmp_path / "bad",
                            samples=EXAMPLE_SAMPLES.replace(",5.0000,", ",0,"),
                            measurements=measurements)
    with pytest.raises(CampaignError) as info:
        read_campaign(folder)
    reasons = str(info.value)
    for part in ("length [kg]", "not a number", "unknown sample_id", "NaN",
                 "young_modulus [GPa]"):
        assert part in reasons
    assert len(info.value.problems) >= 5


def test_reading_within_uncertainty_of_a_bound_is_accepted_beyond_3sd_warned(tmp_path):
    # W slightly over L (within 1 sd): accepted silently; 5 sd over: kept, with a warning
    # naming the row (beyond 10 sd it is refused: tests/test_ingest_bounds.py).
    measurements = "sample_id,length [cm],H [cm],W [cm]\nPET-1,13.316,0.05,13.35\n" \
                   "PET-1,22.415,0.1,23.0\n"
    campaign = read_campaign(write_campaign(tmp_path / "c", measurements=measurements))
    ds = reduce_campaign(campaign)
    bound = [w for w in campaign.warnings if "farther than L" in w]
    assert len(bound) == 1 and "row 3" in bound[0] and "kept" in bound[0]
    assert ds.sizes["point"] == 2 and ds.attrs["outliers_kept"] == "none"


def test_missing_files_are_problems(tmp_path):
    folder = write_campaign(tmp_path / "c", measurements=None)
    with pytest.raises(CampaignError, match="measurements.csv: missing file"):
        read_campaign(folder)
