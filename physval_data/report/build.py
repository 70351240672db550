"""Build the report folder from a store: tables (Markdown, LaTeX), figures, one HTML page.

The report only reads the store. Layout of ``out``::

    report.md            every table, the notices and the grade rule
    report.tex           standalone LaTeX document \\input-ing every table
    <table>.md, .tex     results, <protocol> (e.g. cantilever), configurations, convergence,
                         convergence-<solver>, diagnosis (simulators against the reference),
                         campaign_diagnosis (every campaign against its reference), campaigns
    figures/*.png, .pdf  cantilever figure per campaign; stick-slip (Q/P, tip drift),
                         bend-twist (phase diagram), lateral-buckling (phase diagram, tilted
                         clamp) figures per campaign; convergence figure; the
                         before/after figure of every campaign diagnosis that names an effect
    index.html           one self-contained page (figures embedded as base64 PNG)

Which grades are shown: for every protocol, the latest version of every campaign title; for
every (campaign, solver, variant), the most recent score dataset (highest id). For every solver,
the most recent convergence study. Ordering is by name and value, so the same store always
gives the same bytes.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from physval_data.protocols.registry import get_protocol, protocol_registry
from physval_data.registry import registry
from physval_data.report import figures as figs
from physval_data.report import tables as tb
from physval_data.report.diagnosis_table import (
    campaign_diagnosis_table,
    diagnosed_effects,
    diagnosis_table,
    solver_diagnoses,
    stored_diagnoses,
)
from physval_data.report.figure_cache import cached, figure_digest, remember
from physval_data.report.figure_style import Run
from physval_data.report.html import render_html
from physval_data.report.seed_codes import seed_codes_table
from physval_data.store import Entry, Store
from physval_data.timing import StageClock

UNKNOWN = "unknown"


@dataclass
class ReportData:
    """Everything the report shows, read out of a store."""

    scores: list[tb.ScoreRow] = field(default_factory=list)
    campaigns: list[tb.CampaignRow] = field(default_factory=list)
    codes: list[tb.CodeRow] = field(default_factory=list)
    convergence: list[tb.ConvergenceRow] = field(default_factory=list)
    grade_rules: list[str] = field(default_factory=list)
    score_entries: dict[tuple, Entry] = field(default_factory=dict)
    convergence_ids: list[int] = field(default_factory=list)
    measured_ids: dict[int, int] = field(default_factory=dict)
    stale: dict[str, int] = field(default_factory=dict)
    """Per registered solver, grades left out because their variant has another set of
    parameters than the solver has now (stored by an earlier version of it)."""

    @property
    def synthetic(self) -> list[tb.CampaignRow]:
        """Campaigns whose data are synthetic."""
        return [c for c in self.campaigns if c.synthetic]


def _latest_campaigns(store: Store) -> tuple[list[Entry], dict[str, list[int]]]:
    """Measured entries of the latest version of each (protocol, title); superseded ids."""
    by_title: dict[tuple, list[Entry]] = {}
    for e in store.entries(kind="measured"):
        by_title.setdefault((e.protocol, e.title), []).append(e)
    latest, superseded = [], {}
    for key in sorted(by_title, key=lambda k: (k[0], str(k[1]))):
        versions = sorted(by_title[key], key=lambda e: ((e.version or 0), e.id))
        latest.append(versions[-1])
        superseded[str(versions[-1].campaign_id)] = [v.campaign_id for v in versions[:-1]]
    return sorted(latest, key=lambda e: e.campaign_id or 0), superseded


def _resolution_key(solver: str) -> str | None:
    cls = registry().solvers.get(solver)
    return getattr(cls, "resolution", None) if cls is not None else None


def _float(attrs: dict, key: str) -> float:
    try:
        return float(attrs[key])
    except (KeyError, TypeError, ValueError):
        return float("nan")


def collect(store: Store) -> ReportData:
    """Read every grade, campaign, code and convergence study the report shows.

    Parameters
    ----------
    store : Store
        The store (only read).

    Returns
    -------
    ReportData
    """
    data = ReportData()
    measured, superseded = _latest_campaigns(store)
    labels = {e.campaign_id: f"C{e.campaign_id}" for e in measured}
    rules = set()
    for e in measured:
        ds = store.get(e.id)
        data.measured_ids[e.campaign_id] = e.id
        data.campaigns.append(tb.CampaignRow(
            campaign_id=int(e.campaign_id), label=labels[e.campaign_id], protocol=e.protocol,
            title=str(e.title), version=int(e.version or 1),
            synthetic=bool(int(ds.attrs.get("synthetic", 0))), n_points=int(ds.sizes["point"]),
            superseded=tuple(superseded.get(str(e.campaign_id), []))))
    latest: dict[tuple, Entry] = {}
    for e in store.entries(kind="score"):
        if e.campaign_id not in labels or not e.parents:
            continue
        if e.parents[0] != data.measured_ids[e.campaign_id]:
            continue
        if registry().stale_variant(e.solver or "", e.variant):
            data.stale[e.solver or ""] = data.stale.get(e.solver or "", 0) + 1
            continue
        key = (e.protocol, e.campaign_id, e.solver or "", tb.variant_text(e.variant))
        if key not in latest or e.id > latest[key].id:
            latest[key] = e
    for key in sorted(latest):
        e = latest[key]
        a = store.get(e.id).attrs
        rules.add(str(a.get("grade_rule", "")))
        data.score_entries[key] = e
        data.scores.append(tb.ScoreRow(
            protocol=e.protocol, campaign_id=int(e.campaign_id), campaign=labels[e.campaign_id],
            solver=e.solver or "", variant=dict(e.variant), grade=str(a["grade"]),
            probabilities={g: _float(a, f"p_{g}") for g in tb.GRADE_ORDER},
            max_abs_E_over_uval=_float(a, "max_abs_E_over_uval"),
            area_metric=_float(a, "area_metric"), n_points=int(a.get("n_points", 0)),
            n_unconverged=int(a.get("n_unconverged", 0)),
            resolution_key=_resolution_key(e.solver or ""),
            default=registry().is_default(e.solver or "", e.variant),
            u_num_share=_float(a, "u_num_share"),
            consistent_grade=str(a.get("consistent_grade", "")),
            failed_criteria=str(a.get("failed_criteria", ""))))
    data.grade_rules = sorted(r for r in rules if r)
    data.codes = _codes(store)
    studies: dict[str, Entry] = {}
    for e in store.entries(kind="convergence"):
        if e.solver and (e.solver not in studies or e.id > studies[e.solver].id):
            studies[e.solver] = e
    for name in sorted(studies):
        data.convergence_ids.append(studies[name].id)
        row = _convergence_row(store.get(studies[name].id), name)
        data.convergence.append(replace(row, no_refine_from=tb.no_refine_from(data.scores,
                                                                              row.solver)))
    return data


def _convergence_row(study: xr.Dataset, name: str) -> tb.ConvergenceRow:
    protocol = str(study.attrs.get("protocol", "cantilever"))
    return tb.ConvergenceRow(
        solver=str(study.attrs.get("solver", name)),
        resolution_key=str(study.attrs.get("resolution_key", "resolution")),
        resolutions=tuple(_whole(n) for n in study["resolution"].to_numpy()),
        max_error=tuple(float(x) for x in study["max_error"].to_numpy()),
        observed_order=tuple(float(x) for x in study["observed_order"].to_numpy()),
        tolerance=float(study.attrs.get("tolerance", float("nan"))),
        coarsest_passing=_whole(study.attrs.get("coarsest_passing", -1), missing=-1),
        protocol=protocol, note=get_protocol(protocol).convergence_note,
        tip_slip=tuple(float(x) for x in study["max_tip_slip"].to_numpy())
        if "max_tip_slip" in study else ())


def _whole(value: Any, missing: float = float("nan")) -> int | float:
    """A resolution as stored (an element count, or a time step): an int when it is whole;
    ``missing`` for NaN (a stick-slip study stores NaN for "none passing")."""
    number = float(value)
    if not np.isfinite(number):
        return missing
    return int(number) if number.is_integer() else number


def _yes_no(value: Any) -> str:
    if isinstance(value, str):
        return {"1": "yes", "true": "yes", "yes": "yes", "0": "no", "false": "no",
                "no": "no"}.get(value.strip().lower(), value or UNKNOWN)
    if isinstance(value, bool | int | np.integer):
        return "yes" if bool(value) else "no"
    return UNKNOWN


def _codes(store: Store) -> list[tb.CodeRow]:
    """Registered solvers plus any solver found only in the store (an outside code)."""
    codes = []
    known = registry().solvers
    for name in sorted(known):
        cls = known[name]
        info = cls.info
        module = getattr(cls, "__module__", "")
        origin = "built-in" if module.split(".")[0] == "solvers" else "plugin"
        variants = ", ".join(f"{k} (default {v.default})" for k, v in cls.variants.items())
        codes.append(tb.CodeRow(
            solver=name, origin=origin, parameters=info.parameters, time=info.time,
            adaptive="yes" if info.adaptive else "no", protocols=", ".join(cls.protocols),
            variants=variants or tb.MISSING, reference=info.reference))
    outside: dict[str, list[Entry]] = {}
    for e in store.entries(kind="simulated"):
        if e.solver and e.solver not in known:
            outside.setdefault(e.solver, []).append(e)
    for name in sorted(outside):
        entries = outside[name]
        attrs = store.get(max(e.id for e in entries)).attrs
        variant_keys = sorted({k for e in entries for k in e.variant})
        codes.append(tb.CodeRow(
            solver=name, origin="outside (results)",
            parameters=str(attrs.get("parameters", UNKNOWN)) or UNKNOWN,
            time=str(attrs.get("time", UNKNOWN)) or UNKNOWN,
            adaptive=_yes_no(attrs.get("adaptive", UNKNOWN)),
            protocols=", ".join(sorted({e.protocol for e in entries})),
            variants=", ".join(variant_keys) or tb.MISSING,
            reference=str(attrs.get("reference", ""))))
    return codes


def make_tables(data: ReportData) -> list[tb.Table]:
    """Every table of the report, in report order."""
    tables = [tb.results_table(data.scores, notices(data))]
    for protocol in sorted({s.protocol for s in data.scores}):
        tables.append(tb.protocol_table(data.scores, protocol))
    tables.append(tb.configurations_table(data.codes))
    refine = tb.refine_table(data.scores)
    if refine.rows:
        tables.append(refine)
    if data.convergence:
        tables.append(tb.convergence_summary_table(data.convergence))
        tables.extend(tb.convergence_table(s) for s in data.convergence)
    tables.append(tb.campaigns_table(data.campaigns))
    return tables


def notices(data: ReportData) -> list[str]:
    """The plain-text notices printed at the top of every report format."""
    out = []
    for c in data.synthetic:
        out.append(f"SYNTHETIC DATA: campaign {c.label} '{c.title}' v{c.version} is synthetic"
                   " (generated, not measured); its grades show the method, not the codes'"
                   " accuracy against the lab.")
    for rule in data.grade_rules:
        out.append(f"Grade rule: {rule}")
    for solver, count in sorted(data.stale.items()):
        out.append(f"Left out: {count} stored grade(s) of {solver} made under an earlier set of"
                   " its variant parameters ('physval report' grades its current variants).")
    if not data.scores:
        out.append("No grades in the store: run 'physval report' or 'physval score' first.")
    return out


def _draw_campaign(protocol_name: str, measured: xr.Dataset, runs: list[Run], folder: Path,
                   label: str, title: str) -> list[tuple[str, Path]]:
    """Draw one campaign's figures (in this process or in a pool's); (caption, png) pairs."""
    return get_protocol(protocol_name).campaign_figures(measured, runs, folder, label, title)


def _draw_convergence(studies: list[xr.Dataset], folder: Path) -> list[tuple[str, Path]]:
    """Draw the convergence figure; its (caption, png) pair."""
    written = figs.convergence_figure(studies, folder / "convergence")
    return [("Convergence: max error against the master curve vs resolution", written[0])]


def _run_all(calls: list[tuple[Callable[..., Any], tuple]], jobs: int) -> list[Any]:
    """``f(*args)`` of every call, in order: in this process, or on up to ``jobs`` forked
    processes when there are several calls (each figure is drawn by one process, so the bytes
    are those of a serial build)."""
    if jobs <= 1 or len(calls) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [f(*args) for f, args in calls]
    with ProcessPoolExecutor(max_workers=min(jobs, len(calls)),
                             mp_context=multiprocessing.get_context("fork")) as pool:
        futures = [pool.submit(f, *args) for f, args in calls]
        return [future.result() for future in futures]


def _figures(store: Store, data: ReportData, folder: Path,
             jobs: int = 1) -> list[tuple[str, Path]]:
    """Every graded campaign's figures, drawn by its protocol
    (:meth:`~physval_data.protocols.contract.Protocol.campaign_figures`), and the convergence
    figure; (caption, png) pairs. A campaign whose figures are cached
    (:mod:`~physval_data.report.figure_cache`) is not drawn again; the others are drawn on
    up to ``jobs`` processes."""
    slots: list[list[tuple[str, Path]] | None] = []
    pending: list[tuple[int, str, str]] = []  # (slot, cache key, digest) of each call
    calls: list[tuple[Callable[..., Any], tuple]] = []
    for c in data.campaigns:
        rows = tb.sort_scores(r for r in data.scores if r.campaign_id == c.campaign_id)
        scores = [data.score_entries[(s.protocol, s.campaign_id, s.solver,
                                      tb.variant_text(s.variant))] for s in rows]
        if not scores:
            continue
        protocol = get_protocol(c.protocol)
        measured_id = data.measured_ids[c.campaign_id]
        title = f"{c.title} v{c.version}"
        entries = [store.entry(measured_id)]
        for e in scores:
            entries += [store.entry(e.parents[1]), e]
        key = f"{c.protocol}-{c.label}"
        digest = figure_digest(protocol, entries,
                               [c.label, title, *(str(s.default) for s in rows)])
        slots.append(cached(folder, key, digest))
        if slots[-1] is None:
            runs = [Run(store.get(e.parents[1]), store.get(e.id), dict(s.variant), s.default)
                    for s, e in zip(rows, scores, strict=True)]
            pending.append((len(slots) - 1, key, digest))
            calls.append((_draw_campaign, (c.protocol, store.get(measured_id), runs, folder,
                                           c.label, title)))
    if data.convergence_ids:
        slots.append(None)
        calls.append((_draw_convergence, ([store.get(i) for i in data.convergence_ids],
                                          folder)))
    drawn = _run_all(calls, jobs)
    for (slot, key, digest), figures in zip(pending, drawn, strict=False):
        remember(folder, key, digest, figures)
        slots[slot] = figures
    if data.convergence_ids:
        slots[-1] = drawn[-1]
    return [figure for figures in slots for figure in figures or []]


def _diagnosis_figures(diagnoses: list[tuple], folder: Path) -> list[tuple[str, Path]]:
    """The stored before/after figure of every campaign diagnosis that declared an effect."""
    out = []
    for label, protocol, result, _, figure in diagnoses:
        if result is None or figure is None:
            continue
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"diagnosis-{label}.png"
        path.write_bytes(figure)
        out.append((f"Diagnosis of campaign {label} ({protocol}): {result['effect']}, reference "
                    "fit before (dashed) and after (solid) with residuals", path))
    return out


def build_report(store: Store, out: Path, clock: StageClock | None = None,
                 jobs: int = 1) -> list[Path]:
    """Write the report of a store into a folder.

    Parameters
    ----------
    store : Store
        The store (only read).
    out : pathlib.Path
        Output folder (created; files of the same names are overwritten).
    clock : StageClock, optional
        Where the timings of the stages ``tables``, ``figures`` and ``html`` go.
    jobs : int
        Processes that draw the figures (1: this one).

    Returns
    -------
    list of pathlib.Path
        Every file written, sorted.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clock = clock if clock is not None else StageClock()
    with clock.stage("tables"):
        with clock.stage("tables", "read the store"):
            data = collect(store)
            tables = make_tables(data)
        diagnosed = [c.campaign_id for c in data.campaigns
                     if get_protocol(c.protocol).offers("diagnose_simulated")]
        solver_results = []
        if diagnosed:
            with clock.stage("tables", "simulator diagnosis table"):
                solver_results = solver_diagnoses(store, campaigns=diagnosed)
                table = diagnosis_table(solver_results)
            if table.rows:
                tables.insert(len(tables) - 1, table)
        protocols = [p.name for p in protocol_registry()]
        tables.insert(len(tables) - 1, seed_codes_table(
            data.scores, registry().solvers, diagnosed_effects(solver_results), protocols))
        diagnoses = stored_diagnoses(store, [(data.measured_ids[c.campaign_id], c.label)
                                             for c in data.campaigns])
        if diagnoses:
            tables.insert(len(tables) - 1, campaign_diagnosis_table(diagnoses))
    notes = notices(data)
    written: list[Path] = []

    def write(name: str, text: str) -> None:
        path = out / name
        path.write_text(text, encoding="utf-8", newline="\n")
        written.append(path)

    with clock.stage("tables", "Markdown and LaTeX"):
        for table in tables:
            write(f"{table.key}.md", tb.markdown(table))
            write(f"{table.key}.tex", tb.latex(table))
        head = "# physval report\n\n" + "".join(f"> {n}\n\n" for n in notes)
        write("report.md", head + "\n".join(tb.markdown(t) for t in tables))
        write("report.tex", tb.latex_document(tables, notes))
    with clock.stage("figures"):
        figures = _figures(store, data, out / "figures", jobs=jobs)
        figures.extend(_diagnosis_figures(diagnoses, out / "figures"))
        for _, png in figures:
            written.extend(sorted(png.parent.glob(png.stem + ".*")))
    with clock.stage("html"):
        write("index.html", render_html(tables, notes, figures))
    return sorted(set(written))
