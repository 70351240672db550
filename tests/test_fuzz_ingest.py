"""Fuzzing ingest with extreme magnitudes: every numeric cell of every protocol, and settings.

Whatever magnitude a cell holds (1e±308, subnormals, -0, hundreds of digits), ``physval
ingest`` either stores a dataset whose reduced quantities and sds are all finite (and that holds
no infinity anywhere), or refuses it with exit status 2 and one ``error:`` line per problem.
Never a traceback, never a RuntimeWarning.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import write_campaign
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from physval_data.cli import main
from physval_data.schema import REDUCED_INPUTS
from physval_data.store import Store

SAMPLE_HEADER = ("sample_id,material,cross_section,thickness [mm],width [mm],diameter [mm],"
                 "density [kg/m^3],young_modulus [GPa],poisson_ratio,natural_curvature [1/m],"
                 "natural_torsion [1/m],thickness_sd [mm],width_sd [mm],diameter_sd [mm],"
                 "density_sd [kg/m^3],young_modulus_sd [GPa],poisson_ratio_sd")
STRIP = "S1,PET,rectangle,0.25,30,,1380,5,0.4,20,0.5,0.004,0.15,,14,0.15,0.03"
ROD = "R1,VPS,circle,,,3.6,1170,0.0013,0.5,57,2.6,,,0.3,40,0.0003,0.02"
STRIPS = "\n".join([SAMPLE_HEADER, STRIP, STRIP.replace("S1", "S2").replace(",30,", ",12,")])

CAMPAIGNS = {
    "cantilever": (
        'protocol = "cantilever"\ntitle = "fuzz"\n[uncertainty]\nlength = "0.5 mm"\n',
        "\n".join([SAMPLE_HEADER, STRIP, ROD]),
        "sample_id,length [cm],H [cm],W [cm],H_sd [mm],W_sd [mm]\n"
        "S1,13.3,1.42,13.29,1,1\nS1,22.4,9.78,19.88,1,1\nR1,9.0,6.1,5.2,1,1\n",
    ),
    "lateral_buckling": (
        'protocol = "lateral_buckling"\ntitle = "fuzz"\n[uncertainty]\nlength = "0.5 mm"\n'
        'tilt = "0.2 deg"\n',
        STRIPS,
        "sample_id,length [cm],tilt [deg],lateral_displacement [cm],lateral_displacement_sd"
        " [mm]\nS1,17,90,-0.15,2\nS1,17,75,2.76,2\nS2,23,0,3.0,2\n",
    ),
    "bend_twist": (
        'protocol = "bend_twist"\ntitle = "fuzz"\n',
        "\n".join([SAMPLE_HEADER, ROD]),
        "sample_id,length [cm],shape,length_sd [mm]\nR1,9.0,2D,1\nR1,9.6,3D,1\n",
    ),
    "stick_slip": (
        'protocol = "stick_slip"\ntitle = "fuzz"\nclamp_angle = "85 deg"\n'
        'clamp_height = "19.96 cm"\nfriction_coefficient = "0.45"\n'
        'friction_coefficient_sd = "0.02"\nlength = "20 cm"\n',
        STRIPS,
        "sample_id,step,time [s],clamp_displacement [mm],Q [N],P [N],clamp_displacement_sd"
        " [mm],Q_sd [N],P_sd [N]\n"
        "S1,0,0.0,0.02,-0.00006,0.00003,0.05,0.00005,0.00005\n"
        "S1,0,0.1,0.02,-0.00004,0.00002,0.05,0.00005,0.00005\n"
        "S1,1,1.0,2.0,0.00049,0.0399,0.05,0.00005,0.00005\n"
        "S1,1,1.1,2.0,0.00051,0.0401,0.05,0.00005,0.00005\n"
        "S2,0,0.0,4.0,0.0011,0.061,0.05,0.00005,0.00005\n",
    ),
}
SETTINGS = ("clamp_angle", "clamp_height", "friction_coefficient", "friction_coefficient_sd",
            "length")

signs = st.sampled_from(["", "-", "+"])
extreme = st.one_of(
    st.sampled_from(["1e308", "1.7976931348623157e308", "1e309", "1e-308", "2.2e-308",
                     "5e-324", "4.9e-324", "1e-320", "1e-400", "-0", "-0.0", "0", "0e0",
                     "1e-9", "1e13", "1e3"]),
    st.builds(lambda s, n: s + "9" * n, signs, st.integers(300, 420)),
    st.builds(lambda s, n: s + "0." + "0" * n + "1", signs, st.integers(300, 420)),
    st.builds(lambda s, n, e: s + "1" * n + f"e{e}", signs, st.integers(20, 120),
              st.integers(-450, 350)),
    st.builds(lambda s, x: s + repr(x), signs,
              st.floats(min_value=1e290, allow_infinity=False)),
    st.builds(lambda s, x: s + repr(x), signs,
              st.floats(min_value=0.0, max_value=1e-300, allow_subnormal=True)),
)


def _numeric_cells(protocol: str) -> list[tuple[str, int, int]]:
    """(file, data row, column) of every numeric cell of a protocol's base campaign."""
    _, samples, measurements = CAMPAIGNS[protocol]
    cells = []
    for name, text in (("samples", samples), ("measurements", measurements)):
        header, *rows = text.strip().splitlines()
        for column, title in enumerate(header.split(",")):
            if title.split(" [")[0] in ("sample_id", "material", "cross_section", "shape"):
                continue
            cells += [(name, row, column) for row in range(len(rows))]
    return cells


def _edit(text: str, row: int, column: int, value: str) -> str:
    header, *rows = text.strip().splitlines()
    cells = rows[row].split(",")
    cells[column] = value
    rows[row] = ",".join(cells)
    return "\n".join([header, *rows]) + "\n"


@st.composite
def edited_campaigns(draw, protocol: str):
    """A protocol's base campaign with 1-3 numeric cells (or stick-slip settings) replaced."""
    toml, samples, measurements = CAMPAIGNS[protocol]
    texts = {"samples": samples, "measurements": measurements}
    cells = _numeric_cells(protocol)
    for _ in range(draw(st.integers(1, 3))):
        value = draw(extreme)
        if protocol == "stick_slip" and draw(st.integers(0, 4)) == 0:
            key = draw(st.sampled_from(SETTINGS))
            unit = {"clamp_angle": "deg", "clamp_height": "cm", "length": "cm"}.get(key, "")
            quantity = f"{value} {unit}".strip()
            toml = "\n".join(f'{key} = "{quantity}"' if line.startswith(f"{key} =") else line
                             for line in toml.splitlines()) + "\n"
            continue
        name, row, column = draw(st.sampled_from(cells))
        texts[name] = _edit(texts[name], row, column, value)
    return toml, texts["samples"], texts["measurements"]


def _assert_stored_finite(store: Store, dataset_id: int) -> None:
    ds = store.get(dataset_id)
    for name in REDUCED_INPUTS:
        for variable in (name, f"{name}_sd"):
            if variable in ds:
                assert np.all(np.isfinite(ds[variable].values)), variable
    for name, var in ds.data_vars.items():
        if var.dtype.kind == "f":
            assert not np.any(np.isinf(var.values)), name
            if var.dims == ("point",):
                assert not np.any(np.isnan(var.values)), name


@pytest.mark.parametrize("protocol", [  # the cantilever's in the fast tier, ~8 s each
    p if p == "cantilever" else pytest.param(p, marks=pytest.mark.slow) for p in sorted(CAMPAIGNS)])
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_extreme_magnitudes_are_stored_finite_or_refused_in_one_line(protocol, data):
    toml, samples, measurements = data.draw(edited_campaigns(protocol))
    root = Path(tempfile.mkdtemp())
    try:
        folder = write_campaign(root / protocol, toml, samples, measurements)
        err = io.StringIO()
        with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stderr(err), \
                contextlib.redirect_stdout(io.StringIO()):
            warnings.simplefilter("always")
            status = main(["--store", str(root / "store"), "ingest", str(folder)])
        runtime = [w for w in caught if issubclass(w.category, RuntimeWarning)]
        assert not runtime, [str(w.message) for w in runtime]
        lines = err.getvalue().splitlines()
        assert all(line.startswith(("error: ", "warning: ")) for line in lines), lines
        store = Store(root / "store")
        stored = store.entries(kind="measured")
        event(f"exit status {status}")
        if status == 0:
            assert len(stored) == 1
            _assert_stored_finite(store, stored[0].id)
        else:
            assert status == 2
            assert any(line.startswith("error: ") for line in lines)
            assert not stored
    finally:
        shutil.rmtree(root)


def test_base_campaigns_ingest_cleanly(tmp_path, capsys):
    """The unedited base campaigns are valid: the fuzz edits are what gets refused."""
    for protocol, (toml, samples, measurements) in CAMPAIGNS.items():
        folder = write_campaign(tmp_path / protocol, toml, samples, measurements)
        assert main(["--store", str(tmp_path / "store"), "ingest", str(folder)]) == 0, protocol
    assert "error" not in capsys.readouterr().err
