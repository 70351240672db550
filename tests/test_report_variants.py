"""What the default ``physval report`` plans per solver: all variants, the default only
(``report_variants = "default"``), or nothing (``in_report = False``); and ``--include`` or a
solver list bringing back the full sweep. Planning only: no sweep runs."""

from __future__ import annotations

from typing import ClassVar

import pytest

from physval_data import pipeline, studies
from physval_data.errors import UnknownSolverError
from physval_data.ingest import ingest_campaign
from physval_data.pipeline import PipelineResult
from physval_data.registry import Registry, Solver, SolverInfo, Variant, registry
from physval_data.report import tables as tb
from physval_data.report.seed_codes import seed_codes_table
from physval_data.store import Store


class _Full(Solver):
    name = "toy-full"
    protocols: ClassVar[tuple[str, ...]] = ("cantilever",)
    variants: ClassVar[dict[str, Variant]] = {
        "n": Variant(10, values=(5, 20)), "mode": Variant("a", values=("b",))}
    info = SolverInfo(seed_codes=(("Projective Dynamics", {}),
                                  ("Arcsim", {"mode": "b"})))
    resolution = "n"
    convergence_resolutions: ClassVar[tuple[int, ...]] = (5, 10)


class _DefaultOnly(_Full):
    name = "toy-default"
    report_variants = "default"


class _Out(_Full):
    name = "toy-out"
    in_report = False


SOLVERS = {cls.name: cls for cls in (_Full, _DefaultOnly, _Out)}
DEFAULT = {"n": 10, "mode": "a"}


@pytest.fixture
def toy_store(tmp_path, example_campaign, monkeypatch) -> Store:
    """A store holding one cantilever campaign; the registry replaced by the toy solvers."""
    toys = Registry(solvers=dict(SOLVERS))
    monkeypatch.setattr(pipeline, "registry", lambda: toys)
    monkeypatch.setattr(studies, "registry", lambda: toys)
    store = Store(tmp_path / "store")
    ingest_campaign(example_campaign, store)
    return store


def _planned(store: Store, solvers=None, include=()) -> dict[str, list[dict]]:
    tasks = pipeline._plan(store, PipelineResult(), solvers, include)
    out: dict[str, list[dict]] = {}
    for task in tasks:
        out.setdefault(task.solver, []).append(task.variant)
    return out


def test_the_default_report_plans_the_default_variant_only_of_a_default_only_solver(
        toy_store) -> None:
    planned = _planned(toy_store)
    assert set(planned) == {"toy-full", "toy-default"}  # toy-out: in_report = False
    assert planned["toy-default"] == [DEFAULT]
    assert len(planned["toy-full"]) == 4  # default, n=5, n=20, mode=b
    assert planned["toy-full"] == _Full().sweep_variants("cantilever")


def test_include_and_a_solver_list_plan_every_variant(toy_store) -> None:
    every = _Full().sweep_variants("cantilever")
    included = _planned(toy_store, include=("toy-default", "toy-out"))
    assert included["toy-default"] == every and included["toy-out"] == every
    listed = _planned(toy_store, solvers=["toy-default"])
    assert list(listed) == ["toy-default"] and listed["toy-default"] == every


def test_report_sweep_is_the_default_alone_or_the_full_sweep() -> None:
    solver = _DefaultOnly()
    assert solver.report_sweep("cantilever") == [DEFAULT]
    assert solver.report_sweep("cantilever", full=True) == solver.sweep_variants("cantilever")
    assert _Full().report_sweep("cantilever") == _Full().sweep_variants("cantilever")

    class Typo(_Full):
        report_variants = "defaults"

    with pytest.raises(UnknownSolverError, match="report_variants='defaults'"):
        Typo().report_sweep("cantilever")


def test_the_registry_refuses_an_unknown_report_variants_value(monkeypatch) -> None:
    class Typo(_Full):
        report_variants = "defaults"

    class Point:
        def __init__(self, name, cls):
            self.name, self._cls = name, cls

        def load(self):
            return self._cls

    monkeypatch.setattr("physval_data.registry.entry_points",
                        lambda group: [Point("typo", Typo), Point("toy-default", _DefaultOnly)])
    loaded = Registry.load()
    assert list(loaded.solvers) == ["toy-default"]
    assert "report_variants='defaults'" in loaded.errors["typo"]


def test_a_default_only_solver_keeps_its_convergence_study_one_left_out_has_none(
        toy_store) -> None:
    planned = [t.solver for t in studies.plan_convergence(toy_store, protocols=["cantilever"])]
    assert planned == ["toy-default", "toy-full"]
    planned = [t.solver for t in studies.plan_convergence(
        toy_store, protocols=["cantilever"], include=("toy-out",))]
    assert planned == ["toy-default", "toy-full", "toy-out"]


def test_the_seed_codes_table_says_which_configurations_the_report_leaves_out() -> None:
    table = seed_codes_table([], SOLVERS, {}, ["cantilever"])
    cells = {(r[0], r[3].split(" ")[0]): r[5] for r in table.rows
             if r[3].startswith("toy-")}
    # the default configuration of a solver in the report (all or default only): not run yet
    assert cells["Projective Dynamics", "toy-full"] == "not run"
    assert cells["Projective Dynamics", "toy-default"] == "not run"
    # a non-default configuration: run by the full sweep, left out by a default-only solver
    assert cells["Arcsim", "toy-full"] == "not run"
    assert cells["Arcsim", "toy-default"] == "not in report (--include toy-default)"
    assert cells["Projective Dynamics", "toy-out"] == "not in report (--include toy-out)"
    assert cells["Arcsim", "toy-out"] == "not in report (--include toy-out)"
    # graded: the grade, whichever way the solver is reported
    scores = [tb.ScoreRow(protocol="cantilever", campaign_id=1, campaign="C1", solver=name,
                          variant=variant, grade="OK", probabilities={}, max_abs_E_over_uval=0.0,
                          area_metric=0.0, n_points=2, n_unconverged=0)
              for name in ("toy-default", "toy-out")
              for variant in (DEFAULT, dict(DEFAULT, mode="b"))]
    table = seed_codes_table(scores, SOLVERS, {}, ["cantilever"])
    assert {r[5] for r in table.rows if r[3].startswith(("toy-default", "toy-out"))} == {"OK"}


@pytest.mark.parametrize("name, runs", [("projective-dynamics", "default"),
                                        ("projective-dynamics-plate", "default"),
                                        ("bridson-harmon", "all")])
def test_solvers_made_fast_enough_are_in_the_default_report(name, runs) -> None:
    """Solvers once kept out for time: the two ``projective-dynamics`` solvers with their
    default only, ``bridson-harmon`` (compiled kernels: 65 s of CPU for its full sweep) with
    every variant."""
    cls = registry().solvers[name]
    solver = cls()
    assert cls.in_report and cls.report_variants == runs
    for protocol in cls.protocols:
        full = solver.report_sweep(protocol, full=True)
        assert len(full) > 1
        assert solver.report_sweep(protocol) == (full if runs == "all" else full[:1])
        assert full[0] == solver.resolve_variant()
