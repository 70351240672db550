"""The seed-codes table: every code of the seed's Table 1, its analogue here, grades, diagnosis."""

from __future__ import annotations

from typing import ClassVar

from physval_data.registry import Solver, SolverInfo, Variant, registry
from physval_data.report import tables as tb
from physval_data.report.seed_codes import SEED_NAMES, SEED_TABLE_1, seed_codes_table


def test_the_seed_table_has_its_17_codes_in_five_families() -> None:
    assert len(SEED_TABLE_1) == 17 and len(SEED_NAMES) == 17
    assert {c.family for c in SEED_TABLE_1} == {"rod", "ribbon", "plate", "contact & friction",
                                                "reference"}


def test_every_declared_seed_code_is_one_of_the_seed_table() -> None:
    declared = {code for cls in registry().solvers.values()
                for code, _ in getattr(cls.info, "seed_codes", ())}
    assert declared, "no registered solver declares a seed code"
    assert declared <= SEED_NAMES, declared - SEED_NAMES


def test_every_declared_variant_is_a_valid_variant_of_its_solver() -> None:
    for name, cls in registry().solvers.items():
        for code, partial in cls.info.seed_codes:
            variant = cls().resolve_variant(dict(partial))
            assert set(partial.items()) <= set(variant.items()), (name, code)


class _Toy(Solver):
    name = "toy-arcsim"
    protocols: ClassVar[tuple[str, ...]] = ("cantilever", "lateral_buckling")
    variants: ClassVar[dict[str, Variant]] = {
        "bending": Variant("grinspun", ("grinspun", "arcsim"), choices=("grinspun", "arcsim")),
        "mesh_x": Variant(20, (10, 20)),
    }
    info = SolverInfo(parameters="dimensional", time="static", adaptive=False,
                      seed_codes=(("Arcsim", {"bending": "arcsim"}),
                                  ("Discrete Shell (+ LibShell)", {}),
                                  ("Not A Seed Code", {})))


def _score(protocol: str, campaign_id: int, variant: dict, grade: str) -> tb.ScoreRow:
    return tb.ScoreRow(protocol=protocol, campaign_id=campaign_id, campaign=f"C{campaign_id}",
                       solver="toy-arcsim", variant=variant, grade=grade, probabilities={},
                       max_abs_E_over_uval=0.0, area_metric=0.0, n_points=9,
                       n_unconverged=0)


def test_grades_are_read_for_the_exact_declared_variant_per_campaign() -> None:
    arcsim = {"bending": "arcsim", "mesh_x": 20}
    grinspun = {"bending": "grinspun", "mesh_x": 20}
    scores = [_score("cantilever", 1, arcsim, "fail"),
              _score("cantilever", 2, arcsim, "OK"),
              _score("cantilever", 1, {"bending": "arcsim", "mesh_x": 10}, "pass"),
              _score("cantilever", 1, grinspun, "pass")]
    diagnosed = {("toy-arcsim", tb.variant_text(arcsim)): "rigidity_scale"}
    table = seed_codes_table(scores, {"toy-arcsim": _Toy}, diagnosed,
                             ["bend_twist", "cantilever", "lateral_buckling", "stick_slip"])
    headers = [c.markdown for c in table.columns]
    # Only protocols some analogue offers get a column.
    assert "Cantilever" in headers and "Lateral buckling" in headers
    assert "Stick slip" not in headers and "Bend twist" not in headers
    rows = {r[0] + " | " + r[3]: dict(zip(headers, r, strict=True)) for r in table.rows}
    arc = rows["Arcsim | toy-arcsim (bending=arcsim, mesh_x=20)"]
    assert arc["Cantilever"] == "C1 fail, C2 OK"  # mesh_x=10 is another configuration
    assert arc["Lateral buckling"] == "not run"
    assert arc["Output diagnosed as"] == "rigidity_scale"
    ds = rows["Discrete Shell (+ LibShell) | toy-arcsim (bending=grinspun, mesh_x=20)"]
    assert ds["Cantilever"] == "pass" and ds["Output diagnosed as"] == tb.MISSING
    # Every seed code is a row; those without an analogue say so.
    assert {r[0] for r in table.rows} >= SEED_NAMES
    assert rows["Abaqus | none"]["Cantilever"] == tb.MISSING
    assert rows["FEniCS-Shells | " + next(r[3] for r in table.rows
                                          if r[0] == "FEniCS-Shells")]["Analogue here"].startswith(
        "fe-plate")
    # A declared name that is not the seed's shows as its own row, not silently dropped.
    assert any(r[0] == "Not A Seed Code" and r[1] == "not in the seed's Table 1"
               for r in table.rows)


def test_a_solver_left_out_of_the_report_says_how_to_grade_it() -> None:
    class Slow(_Toy):
        in_report = False

    table = seed_codes_table([], {"toy-arcsim": Slow}, {}, ["cantilever"])
    (row,) = [r for r in table.rows if r[0] == "Arcsim"]
    assert row[5] == "not in report (--include toy-arcsim)"


def test_a_plugin_that_declares_an_invalid_variant_is_shown_with_the_reason() -> None:
    class Broken(_Toy):
        info = SolverInfo(seed_codes=(("Arcsim", {"bending": "no-such"}),))

    table = seed_codes_table([], {"toy-arcsim": Broken}, {}, ["cantilever"])
    (row,) = [r for r in table.rows if r[0] == "Arcsim"]
    assert row[3].startswith("toy-arcsim (bending=no-such): invalid declaration (")
    assert "no-such" in row[3] and row[5] == tb.MISSING


def test_a_solver_without_variants_is_named_alone() -> None:
    class Bare(Solver):
        name = "bare"
        protocols: ClassVar[tuple[str, ...]] = ("cantilever",)
        info = SolverInfo(seed_codes=(("Super-Clothoid", {}),))

    table = seed_codes_table([], {"bare": Bare}, {}, ["cantilever"])
    assert [r[3] for r in table.rows if r[0] == "Super-Clothoid"] == ["bare"]
