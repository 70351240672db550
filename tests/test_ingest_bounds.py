"""Ingest refuses what cannot be physical: inputs beyond their bounds, reductions that overflow,
and readings far beyond a physical bound (unless told to keep them)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import EXAMPLE_SAMPLES, EXAMPLE_TOML, write_campaign

from physval_data.cli import main
from physval_data.errors import CampaignError
from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.store import Store

HEADER = "sample_id,length [cm],H [cm],W [cm]\n"


def _ingest(tmp_path, capsys, folder, *options):
    """Run ``physval ingest`` on a folder; (exit status, stderr lines, measured entries)."""
    store = tmp_path / "store"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        status = main(["--store", str(store), "ingest", *options, str(folder)])
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]
    err = capsys.readouterr().err.strip().splitlines()
    return status, err, Store(store).entries(kind="measured")


def _chord_z(length, H, W, sd_length=0.05, sd_reading=0.1):
    """(|(H, W)| - L) / sd, first order by hand, all in cm (the example's sds)."""
    chord = np.hypot(H, W)
    sd = np.sqrt((H / chord * sd_reading) ** 2 + (W / chord * sd_reading) ** 2 + sd_length**2)
    return (chord - length) / sd


def test_a_length_of_1e308_cm_is_one_error_naming_the_column_and_the_bound(tmp_path, capsys):
    folder = write_campaign(tmp_path / "c", measurements=HEADER + "PET-1,1e308,1.42,13.29\n"
                                                                  "PET-1,22.415,9.78,19.88\n")
    status, err, stored = _ingest(tmp_path, capsys, folder)
    assert status == 2 and stored == []
    assert err == [f"error: {folder / 'measurements.csv'}, row 2, column 'length [cm]': beyond"
                   " the physical bound |length| <= 1000 m"]


@pytest.mark.parametrize(("column", "cell", "bound"), [
    ("young_modulus [GPa]", "2e4", "|young_modulus| <= 1e+13 Pa"),
    ("thickness [mm]", "2e6", "|thickness| <= 1000 m"),
    ("thickness [mm]", "1e-7", "thickness >= 1e-09 m"),
    ("density [kg/m^3]", "1e6", "|density| <= 100000 kg m-3"),
    ("thickness_sd [mm]", "1e7", "thickness_sd <= 1000 m"),
    ("poisson_ratio_sd", "2", "poisson_ratio_sd <= 1.5"),
])
def test_sample_values_beyond_a_physical_bound_are_refused(tmp_path, column, cell, bound):
    header, row = EXAMPLE_SAMPLES.strip().splitlines()
    cells = row.split(",")
    cells[header.split(",").index(column)] = cell
    folder = write_campaign(tmp_path / "c", samples=f"{header}\n{','.join(cells)}\n")
    with pytest.raises(CampaignError) as info:
        read_campaign(folder)
    assert [str(p) for p in info.value.problems] == [
        f"{folder / 'samples.csv'}, row 2, column '{column}': beyond the physical bound {bound}"
        if ">=" not in bound else
        f"{folder / 'samples.csv'}, row 2, column '{column}': below the physical bound {bound}"]


def test_settings_and_uncertainty_table_are_bounded(tmp_path):
    toml = EXAMPLE_TOML.replace('length = "0.5 mm"', 'length = "2 km"')
    with pytest.raises(CampaignError, match=r"uncertainty.length.*length_sd <= 1000 m"):
        read_campaign(write_campaign(tmp_path / "a", toml=toml))
    stick = ('protocol = "stick_slip"\ntitle = "t"\nclamp_angle = "85 deg"\n'
             'clamp_height = "1e308 cm"\nfriction_coefficient = "40"\nlength = "20 cm"\n')
    with pytest.raises(CampaignError) as info:
        read_campaign(write_campaign(tmp_path / "b", toml=stick,
                                     measurements="sample_id,clamp_displacement [mm],Q [N],P [N]"
                                                  "\nPET-1,1,0.001,0.04\n"))
    reasons = {p.column: p.reason for p in info.value.problems}
    assert reasons["clamp_height"] == "beyond the physical bound |value| <= 1000 m"
    assert reasons["friction_coefficient"] == "outside the physical range [0, 10]"


def test_a_reduction_that_divides_by_zero_names_row_column_and_quantity(tmp_path, capsys):
    # W = 0 is within every bound (a strip hanging straight down), but H/W is not a number.
    folder = write_campaign(tmp_path / "c", measurements=HEADER + "PET-1,13.316,1.42,13.29\n"
                                                                  "PET-1,10,10,0\n")
    status, err, stored = _ingest(tmp_path, capsys, folder)
    assert status == 2 and stored == []
    assert err == [f"error: {folder / 'measurements.csv'}, row 3, column 'W [cm]': not a finite"
                   " number: H/W (inf) and the sd of H/W (nan), from W = 0 m (overflow or"
                   " division by zero)"]


def test_an_overflowing_gamma_is_a_problem_not_a_warning(tmp_path):
    # Past the reader's bounds (set directly), Γ = 12 (1 - ν²) ρ g L³ / (E h²) overflows:
    # the reduction names Γ and its sd, the row and the length column, and numpy says nothing.
    campaign = read_campaign(write_campaign(tmp_path / "c"))
    campaign.measurements.loc[1, "length"] = 1e306
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(CampaignError) as info:
            reduce_campaign(campaign)
    problem, = [p for p in info.value.problems if "Γ" in p.reason]
    assert (problem.row, problem.column) == (3, "length [cm]")
    assert problem.reason.startswith("not a finite number: Γ (inf) and the sd of Γ (nan)")
    thin = read_campaign(write_campaign(tmp_path / "d"))
    thin.samples.loc["PET-1", "thickness"] = 1e-200  # h² underflows to 0
    with pytest.raises(CampaignError) as info:
        reduce_campaign(thin)
    assert {(p.file.endswith("samples.csv"), p.row, p.column) for p in info.value.problems} \
        == {(True, 2, "thickness [mm]")}
    assert "at measurements.csv row 2" in str(info.value)


def test_free_end_beyond_L_three_bands(tmp_path):
    rows = [(13.316, 0.05, 13.35), (22.415, 0.1, 23.0), (22.415, 0.1, 25.0)]
    z = [_chord_z(*r) for r in rows]
    assert z[0] < 3 < z[1] < 10 < z[2]  # silent, warned, refused
    text = HEADER + "".join(f"PET-1,{L},{H},{W}\n" for L, H, W in rows)
    folder = write_campaign(tmp_path / "c", measurements=text)
    campaign = read_campaign(folder)
    with pytest.raises(CampaignError) as info:
        reduce_campaign(campaign)
    problem, = info.value.problems
    assert problem.row == 4
    assert f"{z[2]:.1f} sd beyond the bound sqrt(H^2 + W^2) <= L (over 10 sd)" in problem.reason
    assert "W larger than L: L and W typed in each other's columns?" in problem.reason
    assert problem.reason.endswith("keep it with 'physval ingest --keep-outliers'")
    campaign = read_campaign(folder)
    ds = reduce_campaign(campaign, keep_outliers=True)
    bound = [w for w in campaign.warnings if "farther than L" in w]
    assert [w.split(":")[0] for w in bound] == ["measurements.csv, row 3",
                                                "measurements.csv, row 4"]
    assert f"{z[1]:.1f} sd" in bound[0] and bound[0].endswith("; kept")
    assert bound[1].endswith("kept (--keep-outliers)")
    assert ds.attrs["keep_outliers"] == 1
    assert ds.attrs["outliers_kept"].startswith("row 4: free end farther than L")


def test_H_of_15_cm_at_L_of_10_cm_is_refused_unless_kept(tmp_path, capsys):
    assert _chord_z(10, 15, 2) == pytest.approx(45.9, abs=0.05)
    folder = write_campaign(tmp_path / "c", measurements=HEADER + "PET-1,13.316,1.42,13.29\n"
                                                                  "PET-1,10,15,2\n")
    status, err, stored = _ingest(tmp_path, capsys, folder)
    assert status == 2 and stored == []
    assert err == [f"error: {folder / 'measurements.csv'}, row 3: free end farther than L from"
                   " the clamp by 0.0513 m, 45.9 sd beyond the bound sqrt(H^2 + W^2) <= L (over"
                   " 10 sd): H larger than L: L and H typed in each other's columns?; refused:"
                   " correct it, or keep it with 'physval ingest --keep-outliers'"]
    status, err, stored = _ingest(tmp_path, capsys, folder, "--keep-outliers")
    assert status == 0 and len(stored) == 1
    assert len(err) == 1 and err[0].startswith("warning: measurements.csv, row 3: free end")
    attrs = Store(tmp_path / "store").get(stored[0].id).attrs
    assert attrs["keep_outliers"] == 1
    assert attrs["outliers_kept"].startswith("row 3: free end farther than L from the clamp by"
                                             " 0.0513 m, 45.9 sd")


def test_a_clean_campaign_records_that_nothing_was_kept(tmp_path, capsys, example_campaign):
    status, err, stored = _ingest(tmp_path, capsys, example_campaign)
    assert status == 0 and err == []
    attrs = Store(tmp_path / "store").get(stored[0].id).attrs
    assert (attrs["keep_outliers"], attrs["outliers_kept"]) == (0, "none")


LATERAL_TOML = 'protocol = "lateral_buckling"\ntitle = "t"\n[uncertainty]\nlength = "0.5 mm"\n' \
               'tilt = "0.2 deg"\nlateral_displacement = "2 mm"\n'


def test_lateral_displacement_beyond_L_three_bands(tmp_path):
    # |d| - L with sd sqrt(0.2² + 0.05²) = 0.206 cm: 0.3 cm over is 1.5 sd (silent), 2 cm over
    # is 9.7 sd (kept, warned), 8 cm over is 38.8 sd (refused).
    measurements = ("sample_id,length [cm],tilt [deg],lateral_displacement [cm]\n"
                    "PET-1,17,75,2.76\nPET-1,17,75,-17.3\nPET-1,17,75,-19\n")
    campaign = read_campaign(write_campaign(tmp_path / "c", LATERAL_TOML,
                                            measurements=measurements))
    reduce_campaign(campaign)
    assert [w for w in campaign.warnings if "bound" in w] == [
        "measurements.csv, row 4: free end moved sideways farther than L by 0.02 m, 9.7 sd"
        " beyond the bound |lateral displacement| <= L; kept"]
    measurements += "PET-1,17,75,25\n"
    with pytest.raises(CampaignError) as info:
        reduce_campaign(read_campaign(write_campaign(tmp_path / "d", LATERAL_TOML,
                                                     measurements=measurements)))
    problem, = info.value.problems
    assert problem.row == 5
    assert "38.8 sd beyond the bound |lateral displacement| <= L (over 10 sd)" in problem.reason


def test_lateral_buckling_refuses_circular_samples(tmp_path):
    samples = ("sample_id,material,cross_section,diameter [mm],density [kg/m^3],"
               "young_modulus [GPa],poisson_ratio\nR1,VPS,circle,3,1170,0.0013,0.5\n")
    folder = write_campaign(tmp_path / "c", LATERAL_TOML, samples,
                            "sample_id,length [cm],tilt [deg],lateral_displacement [cm]\n"
                            "R1,17,75,2.76\n")
    with pytest.raises(CampaignError, match="needs rectangular strips, not circles"):
        reduce_campaign(read_campaign(folder))


STICK_TOML = ('protocol = "stick_slip"\ntitle = "t"\nclamp_angle = "85 deg"\n'
              'clamp_height = "19.96 cm"\nfriction_coefficient = "0.45"\n'
              'friction_coefficient_sd = "0.02"\nlength = "20 cm"\n'
              '[uncertainty]\nclamp_displacement = "0.05 mm"\nQ = "0.002 N"\nP = "0.002 N"\n')


@pytest.mark.parametrize(("row", "bound", "cause"), [
    ("PET-1,4,0.001,-0.04", "P >= 0", "P's sign reversed (positive pressing down)?"),
    ("PET-1,4,-0.04,0.001", None, None),
    ("PET-1,4,0.04,-0.001", None, None),
    ("PET-1,210,0.001,0.04", "clamp_displacement <= clamp_height", "a unit mistake in"),
])
def test_stick_slip_bounds(tmp_path, row, bound, cause):
    # P = -0.04 N with sd 0.002 N is 20 sd below 0; |Q| = 0.04 N > μ P is not a bound (the
    # stated μ is what the diagnosis tests); P = -0.001 N is 0.5 sd; 210 mm is 10.2 cm (2040
    # sd of 0.05 mm) below the floor.
    measurements = f"sample_id,clamp_displacement [mm],Q [N],P [N]\nPET-1,2,0.0005,0.04\n{row}\n"
    campaign = read_campaign(write_campaign(tmp_path / "c", STICK_TOML,
                                            measurements=measurements))
    if bound is None:
        ds = reduce_campaign(campaign)
        assert not [w for w in campaign.warnings if "bound" in w]
        assert np.all(np.isfinite(ds["Q_over_P"]))
        return
    with pytest.raises(CampaignError) as info:
        reduce_campaign(campaign)
    problem, = info.value.problems
    assert problem.row == 3 and f"the bound {bound} (over 10 sd): {cause}" in problem.reason


def test_exact_readings_beyond_a_bound_ask_for_their_uncertainty(tmp_path):
    # Without an uncertainty the readings are exact: 0.5 mm beyond L is then beyond any sd.
    toml = 'protocol = "cantilever"\ntitle = "no uncertainty"\n'
    campaign = read_campaign(write_campaign(tmp_path / "c", toml=toml))
    with pytest.raises(CampaignError) as info:
        reduce_campaign(campaign)
    problem, = info.value.problems
    assert problem.row == 2
    assert "readings without uncertainty (over 10 sd): state the readings' uncertainty" \
        in problem.reason


def test_extra_columns_keep_empty_cells_and_never_store_infinity(tmp_path, capsys):
    measurements = (HEADER.strip() + ",temperature [degC],note\n"
                    "PET-1,13.316,1.42,13.29,21.5,1e999\nPET-1,22.415,9.78,19.88,,2\n")
    folder = write_campaign(tmp_path / "c", measurements=measurements)
    status, err, stored = _ingest(tmp_path, capsys, folder)
    assert status == 0
    ds = Store(tmp_path / "store").get(stored[0].id)
    assert np.isnan(ds["extra_temperature"].values[1])  # an empty cell stays missing
    assert ds["extra_note"].values.tolist() == ["1e999", "2"]  # kept as text, not inf
