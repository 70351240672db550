"""The report: tables regenerated from the store, byte-identical reruns, and the HTML page
rendered in a real headless Chromium (skipped, with the reason, where Chromium is missing)."""

from __future__ import annotations

import base64
import dataclasses
import io
import json
import re
import shutil
import subprocess
from html import unescape
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg

from physval_data.pipeline import run_pipeline
from physval_data.report import tables as tb
from physval_data.report.build import build_report, collect
from physval_data.scoring import score_protocol
from physval_data.store import Store

REPO = Path(__file__).resolve().parents[1]
CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync",
                  "--force-device-scale-factor=1", "--window-size=1400,4000")
OUTSIDE = "outside-fortran"


# -- fixtures -----------------------------------------------------------------------------------
def _scored_store(folder: Path, diagnose: bool) -> Store:
    """kirchhoff-rod on the bundled campaigns, plus an outside code scored from its results on
    only part of the points (5 not applicable) with partly stated configuration attrs."""
    store = Store(folder / "store")
    run_pipeline(store, REPO / "experiments", solvers=["kirchhoff-rod"], progress=False,
                 diagnose=diagnose)
    measured = store.entries(kind="measured", protocol="cantilever")[0]
    source = next(e for e in store.entries(kind="simulated", solver="kirchhoff-rod")
                  if e.variant == {"n_elements": 5})
    ds = store.get(source.id)
    applicable = np.ones(ds.sizes["point"], dtype="int8")
    applicable[:5] = 0
    ds["applicable"] = ("point", applicable)
    ds.attrs.update({"solver": OUTSIDE, "variant": "mesh=coarse", "parameters": "dimensionless",
                     "time": "dynamic"})  # adaptive deliberately not stated
    store.put_result(ds, "simulated", campaign_id=measured.campaign_id, solver=OUTSIDE,
                     variant={"mesh": "coarse"}, input_digest="outside-test",
                     parents=[measured.id])
    score_protocol(store, "cantilever", solver=OUTSIDE)
    return store


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Store:
    """The scored store without the campaign diagnoses (the fast tier)."""
    return _scored_store(tmp_path_factory.mktemp("report"), diagnose=False)


@pytest.fixture(scope="module")
def report(store: Store, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    out = tmp_path_factory.mktemp("out") / "reports"
    return out, build_report(store, out)


@pytest.fixture(scope="module")
def diagnosed_store(tmp_path_factory: pytest.TempPathFactory) -> Store:
    """The same store as the main job leaves it: every campaign diagnosed (minutes: the slow
    tier)."""
    return _scored_store(tmp_path_factory.mktemp("report-diagnosed"), diagnose=True)


@pytest.fixture(scope="module")
def diagnosed_report(diagnosed_store: Store,
                     tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    out = tmp_path_factory.mktemp("out-diagnosed") / "reports"
    return out, build_report(diagnosed_store, out)


def _md_rows(path: Path) -> list[list[str]]:
    """Body rows of the first pipe table of a Markdown file."""
    lines = [line for line in path.read_text().splitlines() if line.startswith("|")]
    return [[c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]] for line in lines[2:]]


def _cantilever_label(out: Path) -> str:
    """Label of the (single) cantilever campaign, from the campaigns table."""
    labels = [r[0] for r in _md_rows(out / "campaigns.md") if r[1] == "cantilever"]
    assert len(labels) == 1
    return labels[0]


def _latest_scores(store: Store) -> dict[tuple, dict]:
    out = {}
    for e in store.entries(kind="score"):
        out[(e.solver, tb.variant_text(e.variant))] = store.get(e.id).attrs
    return out


# -- the files ----------------------------------------------------------------------------------
def _assert_every_table_and_figure(report: tuple[Path, list[Path]], stems: tuple[str, ...]
                                   ) -> None:
    out, written = report
    assert written == sorted(written) and all(p.is_file() for p in written)
    names = {p.relative_to(out).as_posix() for p in written}
    for stem in stems:
        assert {f"{stem}.md", f"{stem}.tex"} <= names
    label = _cantilever_label(out)
    assert {"index.html", "report.md", "report.tex", f"figures/cantilever-{label}.png",
            f"figures/cantilever-{label}.pdf", "figures/convergence.png"} <= names


TABLES = ("results", "cantilever", "configurations", "convergence", "campaigns",
          "convergence-kirchhoff-rod", "seed_codes")


def test_report_writes_every_table_and_figure(report: tuple[Path, list[Path]]) -> None:
    _assert_every_table_and_figure(report, TABLES)


@pytest.mark.slow
def test_diagnosed_report_writes_every_table_and_figure(
        diagnosed_report: tuple[Path, list[Path]]) -> None:
    _assert_every_table_and_figure(diagnosed_report, TABLES + ("campaign_diagnosis",))


@pytest.mark.slow  # a second report build (~40 s); the tables' identity is in the fast tier's
# test_results_table_cells_come_from_the_score_datasets and the pipeline's slow cold/warm test
def test_same_store_gives_byte_identical_files(store: Store, report: tuple[Path, list[Path]],
                                               tmp_path: Path) -> None:
    out, written = report
    again = build_report(store, tmp_path / "again")
    first = {p.relative_to(out): p.read_bytes() for p in written if p.suffix in (".md", ".tex")}
    second = {p.relative_to(tmp_path / "again"): p.read_bytes() for p in again
              if p.suffix in (".md", ".tex")}
    assert first and first == second
    assert (out / "index.html").read_bytes() == (tmp_path / "again" / "index.html").read_bytes()


def test_results_table_cells_come_from_the_score_datasets(store: Store,
                                                          report: tuple[Path, list[Path]]) -> None:
    out, _ = report
    rows = _md_rows(out / "results.md")
    scores = _latest_scores(store)
    assert len(rows) == len(scores)
    for solver, variant, cell in rows:
        attrs = scores[(solver, variant.removesuffix(" (default)"))]
        grade = attrs["grade"]
        if grade == "refine":
            share = float(attrs["u_num_share"])
            assert cell == tb.grade_cell(grade, {}, share, str(attrs["consistent_grade"]))
            assert cell.startswith("refine (u_num ")
            assert 'class="l grade-refine"' in (out / "index.html").read_text()
        else:
            assert cell == f"{grade} ({float(attrs[f'p_{grade}']):.2f})"
    assert rows[0][:2] == ["kirchhoff-rod", "n_elements=50 (default)"]
    assert [r[1] for r in rows[1:6]] == [f"n_elements={n}" for n in (5, 10, 20, 100, 200)]


def test_cantilever_table_lists_every_variant_resolution_and_campaign(
        store: Store, report: tuple[Path, list[Path]]) -> None:
    out, _ = report
    rows = _md_rows(out / "cantilever.md")
    scores = _latest_scores(store)
    assert len(rows) == len(scores) == 7
    by_resolution = {r[2]: r for r in rows if r[0] == "kirchhoff-rod"}
    assert set(by_resolution) == {f"n_elements={n}" for n in (5, 10, 20, 50, 100, 200)}
    for resolution, row in by_resolution.items():
        attrs = scores[("kirchhoff-rod", resolution)]
        assert row[3] == _cantilever_label(out) and row[4].split(" ")[0] == attrs["grade"]
        assert row[8] == format(float(attrs["max_abs_E_over_uval"]), ".3g")
        assert row[9] == format(float(attrs["area_metric"]), ".3f")
        assert row[10] == format(float(attrs["u_num_share"]), ".2f")
    # the coarsest rod's pass is mostly its own numerical uncertainty; the finest's is not
    assert float(by_resolution["n_elements=5"][10]) > float(by_resolution["n_elements=200"][10])
    outside = next(r for r in rows if r[0] == OUTSIDE)
    assert outside[1] == "mesh=coarse" and outside[2] == "—" and outside[11] == "35"


def test_configurations_table_has_builtins_and_the_outside_code(
        report: tuple[Path, list[Path]]) -> None:
    out, _ = report
    rows = {r[0]: r for r in _md_rows(out / "configurations.md")}
    assert rows["kirchhoff-rod"][1:5] == ["built-in", "dimensional", "static", "no"]
    assert rows["discrete-elastic-rod"][3] == "dynamic"
    assert rows[OUTSIDE][1:5] == ["outside (results)", "dimensionless", "dynamic", "unknown"]


def test_convergence_table_matches_the_study(store: Store,
                                             report: tuple[Path, list[Path]]) -> None:
    out, _ = report
    entry = [e for e in store.entries(kind="convergence") if e.solver == "kirchhoff-rod"][-1]
    study = store.get(entry.id)
    rows = _md_rows(out / "convergence-kirchhoff-rod.md")
    assert [int(r[0]) for r in rows] == list(study["resolution"].to_numpy())
    for row, error in zip(rows, study["max_error"].to_numpy(), strict=True):
        assert row[1] == format(float(error), ".3e")
        assert row[3] == ("yes" if error <= study.attrs["tolerance"] else "no")
    summary = {r[0]: r for r in _md_rows(out / "convergence.md")}
    assert summary["kirchhoff-rod"][6] == str(study.attrs["coarsest_passing"])


def test_grade_rule_and_synthetic_notice_appear(store: Store,
                                                report: tuple[Path, list[Path]]) -> None:
    out, _ = report
    rule = store.get(store.entries(kind="score")[0].id).attrs["grade_rule"]
    html = unescape((out / "index.html").read_text())
    for text in ((out / "report.md").read_text(), (out / "results.md").read_text(), html):
        assert rule in text
        assert "SYNTHETIC DATA" in text
    assert "Grade rule" in (out / "report.tex").read_text()


def test_latex_is_booktabs_and_escaped(report: tuple[Path, list[Path]]) -> None:
    out, written = report
    for path in written:
        if path.suffix != ".tex" or path.name == "report.tex":
            continue
        text = path.read_text()
        assert text.count(r"\toprule") == text.count(r"\midrule") == 1, path.name
        assert text.count(r"\bottomrule") == 1, path.name
        body = text.split(r"\midrule")[1].split(r"\bottomrule")[0]
        spec = re.search(r"\\begin\{tabular\}\{(\w+)\}", text).group(1)
        for line in body.strip().splitlines():
            outside_math = re.sub(r"\$[^$]*\$", "", line.replace(r"\$", "").replace(r"\_", ""))
            assert "_" not in outside_math and "%" not in outside_math.replace(r"\%", "")
            assert len(re.findall(r"(?<!\\)&", line)) == len(spec) - 1, line


def test_escape_helpers() -> None:
    assert tb.escape_latex("a_b & 5% #1 {x} ~ ^ $ \\") == (
        r"a\_b \& 5\% \#1 \{x\} \textasciitilde{} \textasciicircum{} \$ \textbackslash{}")
    assert tb.escape_latex("Γ ± —") == r"$\Gamma$ $\pm$ ---"
    assert tb.escape_markdown("a|b") == r"a\|b"
    table = tb.Table("t", "T", (tb.Column("x", "x"),), (("a|b",),))
    assert "| a\\|b |" in tb.markdown(table)
    with pytest.raises(ValueError):
        tb.Table("t", "T", (tb.Column("x", "x"),), (("a", "b"),))


def _row(campaign: int, grade: str, p: float) -> tb.ScoreRow:
    probabilities = dict.fromkeys(tb.GRADE_ORDER, (1 - p) / 2) | {grade: p}
    return tb.ScoreRow("cantilever", campaign, f"C{campaign}", "code", {"n": 5}, grade,
                       probabilities, 1.0, 0.1, 10, 0)


def test_several_campaigns_show_the_worst_grade_and_their_number() -> None:
    rows = [_row(1, "pass", 0.9), _row(2, "fail", 0.7), _row(3, "OK", 0.99),
            _row(4, "fail", 0.6)]
    worst, count = tb.combine_campaigns(rows)
    assert (worst.campaign_id, count) == (2, 4)
    table = tb.results_table(rows)
    assert table.rows == (("code", "n=5", "fail (0.70), worst of 4 campaigns (C2)"),)
    single = tb.results_table(rows[:1])
    assert single.rows == (("code", "n=5", "pass (0.90)"),)


def test_a_protocols_failed_criteria_get_a_column_only_where_it_has_them() -> None:
    # Stick-slip's own criteria (a tip that moved where the reference sticks) say which
    # solver holds and which creeps; the other protocols have none and no such column.
    holds = dataclasses.replace(_row(1, "OK", 0.8), protocol="stick_slip",
                                failed_criteria="none")
    creeps = dataclasses.replace(holds, solver="creeper", grade="fail",
                                 failed_criteria="tip moved where the reference sticks (3 "
                                                 "points, up to 0.0046 L)")
    table = tb.protocol_table([holds, creeps], "stick_slip")
    assert table.columns[-1].markdown == "failed criteria"
    assert [r[-1] for r in table.rows] == ["none", creeps.failed_criteria]
    plain = tb.protocol_table([_row(1, "pass", 0.9)], "cantilever")
    assert "failed criteria" not in [c.markdown for c in plain.columns]


def test_empty_store_still_reports(tmp_path: Path) -> None:
    written = build_report(Store(tmp_path / "empty"), tmp_path / "out")
    assert "No grades in the store" in (tmp_path / "out" / "report.md").read_text()
    assert (tmp_path / "out" / "index.html") in written
    assert collect(Store(tmp_path / "empty")).scores == []


# -- the browser --------------------------------------------------------------------------------
def _chromium() -> str:
    for candidate in CHROMIUM_CANDIDATES:
        found = shutil.which(candidate)
        if found:
            return found
    pytest.skip(f"headless Chromium not found (looked for {', '.join(CHROMIUM_CANDIDATES)}):"
                " install Debian's 'chromium' package (apt-get update && apt-get install -y"
                " chromium) to run the browser test")


def _run_chromium(binary: str, profile: Path, *args: str) -> subprocess.CompletedProcess:
    command = [binary, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args]
    return subprocess.run(command, capture_output=True, timeout=120, check=False)


class _DomProbe(HTMLParser):
    """Rows per report table, embedded image sources and the probe attribute of <body>."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: dict[str, int] = {}
        self.images: list[str] = []
        self.probe: str | None = None
        self._table: str | None = None
        self._in_body_rows = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "table":
            self._table = a.get("data-table")
            self.rows.setdefault(self._table or "", 0)
        elif tag == "tbody":
            self._in_body_rows = True
        elif tag == "tr" and self._in_body_rows and self._table is not None:
            self.rows[self._table] += 1
        elif tag == "img":
            self.images.append(a.get("src") or "")
        elif tag == "body":
            self.probe = a.get("data-probe")

    def handle_endtag(self, tag: str) -> None:
        if tag == "tbody":
            self._in_body_rows = False
        elif tag == "table":
            self._table = None


PROBE = """<script>window.addEventListener("load", () => {
  const boxes = [...document.images].map(i => { const b = i.getBoundingClientRect();
    return [i.naturalWidth, i.naturalHeight, b.left, b.top, b.width, b.height]; });
  document.body.setAttribute("data-probe", JSON.stringify(boxes)); });</script>"""


def test_html_report_renders_in_headless_chromium(store: Store, report: tuple[Path, list[Path]],
                                                  tmp_path: Path) -> None:
    _check_html_in_chromium(store, report, tmp_path, min_diagnosis_figures=0)


@pytest.mark.slow
def test_diagnosed_html_report_renders_in_headless_chromium(
        diagnosed_store: Store, diagnosed_report: tuple[Path, list[Path]], tmp_path: Path
) -> None:
    # the tilted-clamp campaign's imperfection gives at least one diagnosis figure
    _check_html_in_chromium(diagnosed_store, diagnosed_report, tmp_path,
                            min_diagnosis_figures=1)


def _check_html_in_chromium(store: Store, report: tuple[Path, list[Path]], tmp_path: Path,
                            min_diagnosis_figures: int) -> None:
    binary = _chromium()
    out, _ = report
    page = out / "index.html"
    shot = tmp_path / "shot.png"
    result = _run_chromium(binary, tmp_path / "profile1", f"--screenshot={shot}", page.as_uri())
    assert result.returncode == 0 and shot.is_file(), result.stderr.decode()[-2000:]
    pixels = mpimg.imread(shot)[..., :3]
    assert pixels.shape[:2] == (4000, 1400)
    assert float(pixels.var()) > 1e-3, "screenshot is blank"
    assert float(np.mean(pixels.mean(axis=2) < 0.9)) > 0.01, "screenshot is almost all white"

    # the same page plus a probe that records, after load, each image's decoded size and box
    probed = tmp_path / "probed.html"
    probed.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    result = _run_chromium(binary, tmp_path / "profile2", "--dump-dom", probed.as_uri())
    assert result.returncode == 0, result.stderr.decode()[-2000:]
    dom = _DomProbe()
    dom.feed(result.stdout.decode())
    n_scores = len(store.entries(kind="score"))
    assert dom.rows["results"] == n_scores and dom.rows["cantilever"] == n_scores
    assert dom.rows["configurations"] >= 4 and dom.rows["convergence"] >= 1
    n_diagnosis_figures = sum("figure_png" in store.get(e.id)
                              for e in store.entries(kind="diagnosis"))
    assert n_diagnosis_figures >= min_diagnosis_figures
    assert len(dom.images) == 2 + n_diagnosis_figures
    assert all(s.startswith("data:image/png;base64,") for s in dom.images)
    for src in dom.images:
        embedded = mpimg.imread(io.BytesIO(base64.b64decode(src.split(",", 1)[1])), format="png")
        assert float(embedded[..., :3].var()) > 1e-3, "an embedded figure is blank"
    assert dom.probe is not None, "the probe script did not run"
    boxes = json.loads(dom.probe)
    assert len(boxes) == 2 + n_diagnosis_figures
    for natural_w, natural_h, left, top, width, height in boxes:
        assert natural_w > 100 and natural_h > 100, "Chromium did not decode a figure"
        x0, y0 = int(max(left, 0)), int(max(top, 0))
        x1, y1 = int(min(left + width, 1400)), int(min(top + height, 4000))
        assert x1 - x0 > 100 and y1 - y0 > 100, "a figure is outside the screenshot"
        region = pixels[y0:y1, x0:x1]
        assert float(region.var()) > 1e-3, "a figure renders blank in the screenshot"


# -- stick-slip, bend-twist, lateral-buckling figures ----------------------------------------------
TEST_CODE = "figure-test-code"


def _stick_slip_dataset(measured) -> object:
    """A stick-slip simulation from the reference (no solver): the tip holds, Q/P on the
    reference; one time series sample per point."""
    from types import SimpleNamespace

    from physval_data.protocols.stick_slip import grade as ss_grade
    from physval_data.protocols.stick_slip import reduce as ss

    inputs = ss.sweep_inputs(measured)
    reference = ss_grade.reference_for(measured)["Q_over_P"].to_numpy()
    runs = {}
    for sample, rows in inputs.groupby("sample_id", sort=False):
        where = rows.index.to_numpy()
        n = len(where)
        runs[sample] = (SimpleNamespace(
            Q_over_P=reference[where], drift=np.zeros(n), slip=np.zeros(n),
            converged=np.ones(n, bool), message="", time=np.arange(1.0, n + 1),
            tip_x=np.full(n, 1e-9), tip_z=np.zeros(n), Q=reference[where], P=np.ones(n),
            case=np.array(["stick"] * n)), 1.0, 1.0)
    return ss.simulated_dataset(inputs, runs, TEST_CODE, {"mesh": "fine"})


def _bend_twist_dataset(measured) -> object:
    from physval_data.protocols.bend_twist import reduce as bt

    inputs = bt.sweep_inputs(measured)
    lc = np.zeros(len(inputs))
    for sample in inputs["sample_id"].unique():  # the middle of each observed bracket
        here = (inputs["sample_id"] == sample).to_numpy()
        shape = measured["is_3d"].to_numpy()[here]
        lengths = inputs["length"].to_numpy()[here]
        lc[here] = 0.5 * (lengths[shape == 0].max() + lengths[shape == 1].min())
    return bt.simulated_dataset(inputs, (inputs["length"].to_numpy() > lc).astype(int), lc,
                                0.02 * lc, 0.001 * lc, np.ones(len(lc), bool), TEST_CODE,
                                {"mesh": "fine"})


def _lateral_dataset(measured) -> object:
    from physval_data.protocols.lateral_buckling import reduce as lb
    from physval_data.protocols.lateral_buckling.reference import gamma_star_c

    inputs = lb.sweep_inputs(measured)
    length = inputs["length"].to_numpy()
    lateral = measured["lateral_displacement_over_L"].to_numpy() * length
    gc = gamma_star_c(inputs["w_over_L"].to_numpy(), 0.35)
    return lb.simulated_dataset(inputs, lateral, np.zeros(len(length)), gc,
                                np.full(len(length), 0.22), np.full(len(length), 0.01),
                                np.zeros(len(length)), np.ones(len(length), bool), TEST_CODE,
                                {"mesh": "fine"})


@pytest.fixture(scope="module")
def protocol_report(tmp_path_factory: pytest.TempPathFactory
                    ) -> tuple[Store, Path, list[Path]]:
    """The three protocols' bundled campaigns, each with one graded simulation built from the
    reference or the data (no solver runs), and their report."""
    from physval_data.ingest import ingest_campaign

    store = Store(tmp_path_factory.mktemp("protocols") / "store")
    makers = {"stick_slip": _stick_slip_dataset, "bend_twist": _bend_twist_dataset,
              "lateral_buckling": _lateral_dataset}
    for protocol in makers:
        for folder in sorted((REPO / "experiments" / protocol).iterdir()):
            ingest_campaign(folder, store)
    for protocol, make in makers.items():
        for measured in store.entries(kind="measured", protocol=protocol):
            store.put_result(make(store.get(measured.id)), "simulated",
                             campaign_id=measured.campaign_id, solver=TEST_CODE,
                             variant={"mesh": "fine"}, input_digest=f"test-{measured.id}",
                             parents=[measured.id])
        score_protocol(store, protocol, solver=TEST_CODE)
    out = tmp_path_factory.mktemp("protocol-out") / "reports"
    return store, out, build_report(store, out)


def _ink(png: Path) -> float:
    """Fraction of pixels that are not (near) white."""
    pixels = mpimg.imread(png)[..., :3]
    return float(np.mean(pixels.min(axis=-1) < 0.9))


def test_protocol_figures_are_written_non_blank_and_embedded(
        protocol_report: tuple[Store, Path, list[Path]]) -> None:
    _, out, written = protocol_report
    labels: dict[str, list[str]] = {}
    for row in _md_rows(out / "campaigns.md"):
        labels.setdefault(row[1], []).append(row[0])
    stems = ([f"stick_slip-{c}" for c in labels["stick_slip"]]
             + [f"stick_slip-drift-{c}" for c in labels["stick_slip"]]
             + [f"bend_twist-{c}" for c in labels["bend_twist"]]
             + [f"lateral_buckling-{c}" for c in labels["lateral_buckling"]]
             + [f"tilted_clamp-{c}" for c in labels["lateral_buckling"]])
    assert len(stems) == 2 * len(labels["stick_slip"]) + len(labels["bend_twist"]) + 2 * len(
        labels["lateral_buckling"]) >= 5
    html = (out / "index.html").read_text()
    for stem in stems:
        png, pdf = out / "figures" / f"{stem}.png", out / "figures" / f"{stem}.pdf"
        assert png in written and pdf in written
        assert pdf.read_bytes().startswith(b"%PDF")
        ink = _ink(png)
        assert 0.01 < ink < 0.6, (stem, ink)  # axes, data and text, not an empty canvas
        assert f'id="figure-{stem}"' in html


@pytest.mark.slow  # a second report build: ~45 s here
def test_protocol_figures_are_byte_identical_on_rebuild(
        protocol_report: tuple[Store, Path, list[Path]], tmp_path: Path) -> None:
    store, out, written = protocol_report
    again = build_report(store, tmp_path / "again")
    first = {p.relative_to(out): p.read_bytes() for p in written
             if p.parent.name == "figures" or p.name == "index.html"}
    second = {p.relative_to(tmp_path / "again"): p.read_bytes() for p in again
              if p.parent.name == "figures" or p.name == "index.html"}
    assert len(first) > 10 and first == second


@pytest.mark.slow  # a third build of the protocols' report, on two processes (~25 s)
def test_figures_drawn_on_two_processes_are_byte_identical(
        protocol_report: tuple[Store, Path, list[Path]], tmp_path: Path) -> None:
    """``jobs=2`` draws the campaigns' figures on forked processes: the same files, byte for
    byte, as the serial build (PNG, PDF and the page embedding them)."""
    store, out, written = protocol_report
    again = build_report(store, tmp_path / "two", jobs=2)
    first = {p.relative_to(out): p.read_bytes() for p in written
             if p.parent.name == "figures" or p.name == "index.html"}
    second = {p.relative_to(tmp_path / "two"): p.read_bytes() for p in again
              if p.parent.name == "figures" or p.name == "index.html"}
    assert len(first) > 10 and first == second
