"""Report tables as plain data, rendered to Markdown and LaTeX (booktabs).

Every table is built from rows read out of the store (:mod:`physval_data.report.build`), never
typed in. A :class:`Table` holds text cells; :func:`markdown` and :func:`latex` render it with
deterministic formatting (no timestamps, fixed number formats, sorted rows), so the same store
gives byte-identical files.

Tables:

* :func:`results_table` — solver variants × protocols, each cell the grade and the
  probability of that grade (or, for refine, the u_num share); several campaigns of a protocol
  are combined into the worst grade.
* :func:`protocol_table` — every solver, variant, resolution and campaign of one protocol (the
  seed's Figure 28 for the cantilever).
* :func:`configurations_table` — how each code takes parameters and solves (the seed's Table 1).
* :func:`convergence_summary_table`, :func:`convergence_table` — convergence studies.
* :func:`campaigns_table` — the campaigns scored, with their synthetic flag.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

GRADE_ORDER = {"pass": 0, "OK": 1, "refine": 2, "fail": 3}
"""Grades from best to worst (refine: not validated, the numerical error decides; a fail is
a definite inconsistency, so it is the worst)."""

MISSING = "—"
"""Cell text of an absent value (rendered ``---`` in LaTeX)."""


@dataclass(frozen=True)
class Column:
    """A table column: Markdown header, LaTeX header (raw LaTeX) and alignment (l, r, c)."""

    markdown: str
    latex: str
    align: str = "l"


@dataclass(frozen=True)
class Table:
    """A rendered-agnostic table of text cells.

    Attributes
    ----------
    key : str
        File stem of the table (``results`` → ``results.md``, ``results.tex``).
    caption : str
        One-line caption (plain text; escaped for LaTeX).
    columns : tuple of Column
        Headers and alignment.
    rows : tuple of tuple of str
        Cell texts, one tuple per row, as many cells as columns.
    notes : tuple of str
        Plain-text notes printed under the table.
    """

    key: str
    caption: str
    columns: tuple[Column, ...]
    rows: tuple[tuple[str, ...], ...]
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        width = len(self.columns)
        for row in self.rows:
            if len(row) != width:
                raise ValueError(f"table {self.key}: row {row!r} has {len(row)} cells,"
                                 f" expected {width}")


@dataclass(frozen=True)
class ScoreRow:
    """One stored grade, flattened for the tables.

    Attributes
    ----------
    protocol : str
        Protocol name.
    campaign_id : int
        Campaign id in the store.
    campaign : str
        Short campaign label (``C1``).
    solver : str
        Solver name.
    variant : dict
        Full variant of the simulation.
    grade : str
        pass, OK, fail or refine.
    probabilities : dict
        Probability of each grade under the data's uncertainty. [-]
    max_abs_E_over_uval : float
        Largest |E| / u_val over the points. [-]
    area_metric : float
        u-pooling area metric. [-]
    n_points : int
        Points graded.
    n_unconverged : int
        Points where the solver did not converge.
    resolution_key : str or None
        The variant key that is the solver's resolution (None: unknown, outside code).
    default : bool
        Whether this is the solver's default variant.
    u_num_share : float
        Median share of the validation variance that is numerical, u_num²/u_val² (NaN where
        the grade has none, or u_num is unknown). [-]
    consistent_grade : str
        The χ² test's own pass / OK / fail (what a refine grade would be within its band).
    failed_criteria : str
        A protocol's own failed criteria ("none"; "" when it has none: stick-slip's tip that
        moved where the reference sticks, or held where it slides).
    """

    protocol: str
    campaign_id: int
    campaign: str
    solver: str
    variant: dict[str, Any]
    grade: str
    probabilities: dict[str, float]
    max_abs_E_over_uval: float
    area_metric: float
    n_points: int
    n_unconverged: int
    resolution_key: str | None = None
    default: bool = False
    u_num_share: float = float("nan")
    consistent_grade: str = ""
    failed_criteria: str = ""


@dataclass(frozen=True)
class CodeRow:
    """What the configurations table says of one code (strings; "unknown" when not stated)."""

    solver: str
    origin: str
    parameters: str
    time: str
    adaptive: str
    protocols: str
    variants: str
    reference: str = ""


@dataclass(frozen=True)
class ConvergenceRow:
    """One convergence study, flattened.

    Attributes
    ----------
    solver : str
        Solver name.
    resolution_key : str
        Variant key of the resolution.
    resolutions : tuple of int or float
        Resolutions run (element counts, or time steps for a stick-slip study). [-] or [s]
    max_error : tuple of float
        Max |error| of H/L and W/L against the master curve at each resolution. [-]
    observed_order : tuple of float
        Observed order from each refinement (NaN at the first). [-]
    tolerance : float
        Max error for a resolution to pass. [-]
    coarsest_passing : int or float
        Coarsest passing resolution (-1: none).
    no_refine_from : str
        Per protocol, the coarsest graded resolution from which no finer graded one is
        ``refine`` (from the report's grades; "" when none were graded).
    protocol : str
        The protocol whose reference the error is measured against.
    note : str
        What its error is, when the summary table's own note does not say
        (:attr:`~physval_data.protocols.contract.Protocol.convergence_note`).
    tip_slip : tuple of float
        Stick-slip studies: max |tip slip| along the floor at each resolution (empty for
        others). [L]
    """

    solver: str
    resolution_key: str
    resolutions: tuple[int | float, ...]
    max_error: tuple[float, ...]
    observed_order: tuple[float, ...]
    tolerance: float
    coarsest_passing: int | float
    no_refine_from: str = ""
    protocol: str = "cantilever"
    note: str = ""
    tip_slip: tuple[float, ...] = ()


@dataclass(frozen=True)
class CampaignRow:
    """One scored campaign."""

    campaign_id: int
    label: str
    protocol: str
    title: str
    version: int
    synthetic: bool
    n_points: int
    superseded: tuple[int, ...] = field(default_factory=tuple)


# -- formatting ---------------------------------------------------------------------------------
def fmt_number(value: float, spec: str = ".3g") -> str:
    """A float as fixed-format text; NaN → "—", ±inf → "∞"."""
    value = float(value)
    if math.isnan(value):
        return MISSING
    if math.isinf(value):
        return "∞" if value > 0 else "-∞"
    return format(value, spec)


def _value_key(value: Any) -> tuple:
    """Sort key mixing numbers and strings (numbers first, by value)."""
    if isinstance(value, bool):
        return (1, str(value))
    if isinstance(value, int | float):
        return (0, float(value), "")
    return (1, str(value))


def variant_key(variant: dict[str, Any]) -> tuple:
    """Deterministic sort key of a variant dictionary (keys, then values numerically)."""
    return tuple((k, _value_key(variant[k])) for k in sorted(variant))


def variant_text(variant: dict[str, Any], exclude: Iterable[str] = ()) -> str:
    """``key=value`` pairs in key order, comma separated; "—" when nothing is left."""
    skip = set(exclude)
    parts = [f"{k}={variant[k]}" for k in sorted(variant) if k not in skip]
    return ", ".join(parts) if parts else MISSING


def grade_cell(grade: str, probabilities: dict[str, float],
               u_num_share: float = float("nan"), consistent_grade: str = "") -> str:
    """``grade (p)``: the grade and its probability; for refine, ``refine (u_num 0.83)`` (the
    u_num share of u_val²) or ``refine (u_num unknown)``, with the χ² test's own verdict
    (``within band: pass``) when it is known."""
    if grade == "refine":
        share = "unknown" if math.isnan(u_num_share) else f"{u_num_share:.2f}"
        within = f", within band: {consistent_grade}" if consistent_grade else ""
        return f"refine (u_num {share}{within})"
    return f"{grade} ({probabilities[grade]:.2f})"


# -- rendering ----------------------------------------------------------------------------------
def escape_markdown(text: str) -> str:
    """Escape a cell for a Markdown pipe table (pipes, backslashes, newlines)."""
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


_LATEX_SPECIALS = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
    "<": r"\textless{}", ">": r"\textgreater{}",
    "—": "---", "–": "--", "Γ": r"$\Gamma$", "±": r"$\pm$", "≤": r"$\leq$", "≥": r"$\geq$",
    "×": r"$\times$", "∞": r"$\infty$", "|": r"\textbar{}",
}
_LATEX_PATTERN = re.compile("|".join(re.escape(k) for k in _LATEX_SPECIALS))


def escape_latex(text: str) -> str:
    """Escape LaTeX specials (``\\ & % $ # _ { } ~ ^ < > |``) and map a few Unicode symbols."""
    return _LATEX_PATTERN.sub(lambda m: _LATEX_SPECIALS[m.group(0)], text)


def markdown(table: Table, heading_level: int = 2) -> str:
    """The table as a Markdown section: heading (caption), pipe table, notes."""
    align = {"l": ":---", "r": "---:", "c": ":---:"}
    lines = [f"{'#' * heading_level} {table.caption}", ""]
    lines.append("| " + " | ".join(escape_markdown(c.markdown) for c in table.columns) + " |")
    lines.append("|" + "|".join(align[c.align] for c in table.columns) + "|")
    for row in table.rows:
        lines.append("| " + " | ".join(escape_markdown(cell) for cell in row) + " |")
    if not table.rows:
        lines.append("| " + " | ".join([MISSING] * len(table.columns)) + " |")
    if table.notes:
        lines.append("")
        lines.extend(f"{note}" if note.startswith("- ") else f"- {note}" for note in table.notes)
    return "\n".join(lines) + "\n"


def latex(table: Table) -> str:
    """The table as a LaTeX ``table`` float with booktabs rules (needs ``booktabs``)."""
    spec = "".join(c.align for c in table.columns)
    lines = [
        r"\begin{table}[htbp]",
        r"\centering",
        r"\small",
        rf"\caption{{{escape_latex(table.caption)}}}",
        rf"\label{{tab:{table.key}}}",
        rf"\begin{{tabular}}{{{spec}}}",
        r"\toprule",
        " & ".join(c.latex for c in table.columns) + r" \\",
        r"\midrule",
    ]
    for row in table.rows or ((MISSING,) * len(table.columns),):
        lines.append(" & ".join(escape_latex(cell) for cell in row) + r" \\")
    lines.append(r"\bottomrule")
    lines.append(r"\end{tabular}")
    if table.notes:
        lines.append(r"\par\medskip")
        lines.append(r"\begin{minipage}{0.95\linewidth}\footnotesize")
        lines.extend(escape_latex(note.removeprefix("- ")) + r"\par" for note in table.notes)
        lines.append(r"\end{minipage}")
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"


def latex_document(tables: Sequence[Table], preamble_notes: Sequence[str] = (),
                   title: str = "physval report") -> str:
    """A standalone LaTeX document holding every table (``booktabs``, UTF-8)."""
    lines = [
        r"\documentclass[a4paper]{article}",
        r"\usepackage[utf8]{inputenc}",
        r"\usepackage[T1]{fontenc}",
        r"\usepackage{booktabs}",
        r"\usepackage[margin=2cm,landscape]{geometry}",
        rf"\title{{{escape_latex(title)}}}",
        r"\date{}",
        r"\begin{document}",
        r"\maketitle",
    ]
    for note in preamble_notes:
        lines.append(escape_latex(note) + r"\par")
    for table in tables:
        lines.append(r"\input{" + table.key + r".tex}")
    lines.append(r"\end{document}")
    return "\n".join(lines) + "\n"


# -- the tables ---------------------------------------------------------------------------------
def _row_label(row: ScoreRow) -> str:
    text = variant_text(row.variant)
    return f"{text} (default)" if row.default else text


def combine_campaigns(rows: Sequence[ScoreRow]) -> tuple[ScoreRow, int]:
    """The worst-graded of several campaigns' grades of one variant, and how many there are.

    Ties between equally bad campaigns go to the one with the highest probability of that grade,
    then the lowest campaign id.
    """
    if not rows:
        raise ValueError("no grades to combine")
    worst = min(rows, key=lambda r: (-GRADE_ORDER[r.grade], -r.probabilities[r.grade],
                                     r.campaign_id))
    return worst, len({r.campaign_id for r in rows})


def sort_scores(rows: Iterable[ScoreRow]) -> list[ScoreRow]:
    """Grades in report order: protocol, solver, default variant first, variant, campaign."""
    return sorted(rows, key=lambda r: (r.protocol, r.solver, not r.default,
                                       variant_key(r.variant), r.campaign_id))


def results_table(rows: Sequence[ScoreRow], extra_notes: Sequence[str] = ()) -> Table:
    """Solver variants × protocols; each cell the grade and the probability of that grade.

    Parameters
    ----------
    rows : sequence of ScoreRow
        Every grade of the report (one per protocol, campaign, solver and variant).
    extra_notes : sequence of str
        Further notes (the grade rule, the synthetic-data notice).

    Returns
    -------
    Table
    """
    protocols = sorted({r.protocol for r in rows})
    groups: dict[tuple, dict[str, list[ScoreRow]]] = {}
    labels: dict[tuple, tuple[str, str, bool, tuple]] = {}
    for r in rows:
        key = (r.solver, variant_text(r.variant))
        groups.setdefault(key, {}).setdefault(r.protocol, []).append(r)
        labels[key] = (r.solver, _row_label(r), r.default, variant_key(r.variant))
    order = sorted(groups, key=lambda k: (labels[k][0], not labels[k][2], labels[k][3]))
    body = []
    multi = False
    for key in order:
        cells = [labels[key][0], labels[key][1]]
        for protocol in protocols:
            found = groups[key].get(protocol)
            if not found:
                cells.append(MISSING)
                continue
            worst, count = combine_campaigns(found)
            text = grade_cell(worst.grade, worst.probabilities, worst.u_num_share,
                              worst.consistent_grade)
            if count > 1:
                multi = True
                text += f", worst of {count} campaigns ({worst.campaign})"
            cells.append(text)
        body.append(tuple(cells))
    notes = ["Cell: grade (probability of that grade under the data's correlated"
             " uncertainty); refine (u_num s, within band g): the solver's own numerical error"
             " decides (its median share s of u_val^2 is above 0.5, the verdict g holds only"
             " with u_num, or u_num is unknown): refine before trusting it; never a pass."]
    if multi:
        notes.append("Where a protocol has several campaigns, the cell shows the worst grade"
                     " and the campaign it comes from.")
    notes.extend(extra_notes)
    columns = (Column("Solver", "Solver"), Column("Variant", "Variant"),
               *(Column(p, escape_latex(p)) for p in protocols))
    return Table("results", "Results: grade per solver variant and protocol", columns,
                 tuple(body), tuple(notes))


def protocol_table(rows: Sequence[ScoreRow], protocol: str) -> Table:
    """Every solver, variant, resolution and campaign of one protocol (the seed's Figure 28).

    Parameters
    ----------
    rows : sequence of ScoreRow
        Grades; those of other protocols are ignored.
    protocol : str
        The protocol.

    Returns
    -------
    Table
    """
    body = []
    for r in sort_scores(x for x in rows if x.protocol == protocol):
        key = r.resolution_key
        resolution = (f"{key}={r.variant[key]}" if key is not None and key in r.variant
                      else MISSING)
        other = variant_text(r.variant, exclude=[key] if key else [])
        if r.default:
            other = "default" if other == MISSING else f"{other} (default)"
        p = r.probabilities
        within = (f" (within band: {r.consistent_grade})"
                  if r.grade == "refine" and r.consistent_grade else "")
        body.append((r.solver, other, resolution, r.campaign, r.grade + within,
                     f"{p['pass']:.2f}", f"{p['OK']:.2f}", f"{p['fail']:.2f}",
                     fmt_number(r.max_abs_E_over_uval), fmt_number(r.area_metric, ".3f"),
                     fmt_number(r.u_num_share, ".2f"), str(r.n_points),
                     str(r.n_unconverged), r.failed_criteria))
    criteria = any(r[-1] for r in body)  # stick-slip: which hold, which creep or hop
    body = [r if criteria else r[:-1] for r in body]
    columns = (
        Column("Solver", "Solver"), Column("Variant", "Variant"),
        Column("Resolution", "Resolution"), Column("Campaign", "Campaign"),
        Column("Grade", "Grade"),
        Column("p(pass)", r"$p_\mathrm{pass}$", "r"), Column("p(OK)", r"$p_\mathrm{OK}$", "r"),
        Column("p(fail)", r"$p_\mathrm{fail}$", "r"),
        Column("max |E|/u_val", r"$\max|E|/u_\mathrm{val}$", "r"),
        Column("area metric", "Area metric", "r"),
        Column("u_num share", r"$u_\mathrm{num}$ share", "r"),
        Column("points", "Points", "r"), Column("unconverged", "Unconverged", "r"),
    ) + ((Column("failed criteria", "Failed criteria"),) if criteria else ())
    notes = ("Grade: pass / OK / fail / refine by the grade rule (chi2 with the correlated"
             " covariance of E); p: probability of each grade for a fresh campaign; area metric:"
             " u-pooling (0 = perfect).",
             "u_num share: median u_num^2/u_val^2, the part of the validation uncertainty that"
             " is the solver's own discretisation error; above 0.5 (or u_num unknown, shown"
             " as —) the grade is refine, never pass or OK; 'within band' is what the chi2"
             " test alone says.")
    name = protocol.replace("_", " ").replace("-", " ").capitalize()
    return Table(protocol, f"{name}: every solver, variant, resolution and"
                 " campaign", columns, tuple(body), notes)


def configurations_table(codes: Sequence[CodeRow]) -> Table:
    """How each code takes its parameters and solves (the seed's Table 1)."""
    body = tuple((c.solver, c.origin, c.parameters, c.time, c.adaptive, c.protocols,
                  c.variants, c.reference or MISSING)
                 for c in sorted(codes, key=lambda c: (c.origin != "built-in", c.solver)))
    columns = (Column("Code", "Code"), Column("Origin", "Origin"),
               Column("Parameters", "Parameters"), Column("Time", "Time"),
               Column("Adaptive", "Adaptive"), Column("Protocols", "Protocols"),
               Column("Variant parameters", "Variant parameters"),
               Column("Reference", "Reference"))
    notes = ("Parameters: whether the code takes dimensional (SI) or dimensionless inputs;"
             " time: static equilibrium or dynamic relaxation; adaptive: whether the"
             " discretisation adapts. Outside codes are described by their own results files"
             " (unknown when not stated).",)
    return Table("configurations", "Code configurations", columns, body, notes)


def convergence_summary_table(studies: Sequence[ConvergenceRow]) -> Table:
    """One row per solver: resolutions, finest error, last observed order, coarsest passing."""
    body = []
    for s in sorted(studies, key=lambda s: s.solver):
        body.append((s.solver, s.resolution_key, ", ".join(str(n) for n in s.resolutions),
                     fmt_number(s.max_error[-1], ".2e"), fmt_number(s.observed_order[-1], ".2f"),
                     fmt_number(s.tolerance, ".0e"),
                     str(s.coarsest_passing) if s.coarsest_passing >= 0 else "none",
                     s.no_refine_from or MISSING))
    columns = (Column("Solver", "Solver"), Column("Resolution", "Resolution"),
               Column("Resolutions", "Resolutions"),
               Column("finest max error", "Finest max error", "r"),
               Column("observed order", "Observed order", "r"),
               Column("tolerance", "Tolerance", "r"),
               Column("coarsest passing", "Coarsest passing", "r"),
               Column("no refine from", "No refine from"))
    notes = ("Error: max |error| of H/L and W/L against the elastica master curve over"
             " Γ = 0.1 … 1000; observed order from the last refinement.",
             "No refine from: per protocol, the coarsest graded resolution from which no"
             " finer graded variant is 'refine' (u_num > half of u_val^2 or unknown), i.e."
             " where the solver stops needing refinement on the report's campaigns.")
    notes += tuple(dict.fromkeys(s.note for s in sorted(studies, key=lambda s: s.solver)
                                 if s.note))
    return Table("convergence", "Convergence studies", columns, tuple(body), notes)


def convergence_table(study: ConvergenceRow) -> Table:
    """One solver's convergence study: resolution, max error, observed order, passing."""
    slips = [(fmt_number(t, ".2e"),) for t in study.tip_slip] or [()] * len(study.resolutions)
    body = tuple(
        (str(n), fmt_number(e, ".3e"), fmt_number(o, ".2f"),
         "yes" if e <= study.tolerance else "no", *slip)
        for n, e, o, slip in zip(study.resolutions, study.max_error, study.observed_order,
                                 slips, strict=True))
    columns = (Column(study.resolution_key, escape_latex(study.resolution_key), "r"),
               Column("max error", "Max error", "r"),
               Column("observed order", "Observed order", "r"),
               Column(f"error <= {study.tolerance:g}",
                      rf"Error $\leq$ {escape_latex(format(study.tolerance, 'g'))}", "c"))
    if study.tip_slip:  # stick-slip: how far the stuck tip moved (a hop or creep)
        columns += (Column("max tip slip / L", "Max tip slip / $L$", "r"),)
    passing = (str(study.coarsest_passing) if study.coarsest_passing >= 0 else "none")
    notes = (f"Coarsest passing {study.resolution_key}: {passing}.",
             "Stops needing refine (graded campaigns) from:"
             f" {study.no_refine_from or 'none graded'}.")
    key = "convergence-" + re.sub(r"[^A-Za-z0-9]+", "-", study.solver).strip("-")
    return Table(key, f"Convergence of {study.solver}", columns, body, notes)


def campaigns_table(campaigns: Sequence[CampaignRow]) -> Table:
    """The campaigns the grades come from, with the synthetic flag."""
    body = []
    for c in sorted(campaigns, key=lambda c: c.campaign_id):
        body.append((c.label, c.protocol, c.title, str(c.version),
                     "yes" if c.synthetic else "no", str(c.n_points)))
    columns = (Column("Label", "Label"), Column("Protocol", "Protocol"),
               Column("Title", "Title"), Column("Version", "Version", "r"),
               Column("Synthetic", "Synthetic"), Column("Points", "Points", "r"))
    notes = []
    superseded = sorted({v for c in campaigns for v in c.superseded})
    if superseded:
        notes.append("Earlier versions of these campaigns (store campaigns "
                     + ", ".join(str(i) for i in superseded) + ") are superseded and not shown.")
    return Table("campaigns", "Campaigns", columns, tuple(body), tuple(notes))


def no_refine_from(rows: Sequence[ScoreRow], solver: str) -> str:
    """Per protocol, the coarsest graded resolution of a solver from which no finer graded
    variant is ``refine``: ``"cantilever: 20; bend_twist: none (refine at 32)"``.

    Parameters
    ----------
    rows : sequence of ScoreRow
        The report's grades.
    solver : str
        The solver.

    Returns
    -------
    str
        "" when the solver has no graded resolution.
    """
    parts = []
    mine = [r for r in rows if r.solver == solver and r.resolution_key
            and r.resolution_key in r.variant]
    for protocol in sorted({r.protocol for r in mine}):
        graded: dict[float, bool] = {}
        for r in mine:
            if r.protocol == protocol:
                n = float(r.variant[r.resolution_key])
                graded[n] = graded.get(n, False) or r.grade == "refine"
        resolutions = sorted(graded)
        free = None
        for n in reversed(resolutions):
            if graded[n]:
                break
            free = n
        text = MISSING if free is None else f"{free:g}"
        if free is None:
            text = f"none (refine at {resolutions[-1]:g})"
        parts.append(f"{protocol}: {text}")
    return "; ".join(parts)


def refine_table(rows: Sequence[ScoreRow]) -> Table:
    """Per solver with a resolution: from which graded resolution on it stops needing refine."""
    body = []
    for solver in sorted({r.solver for r in rows if r.resolution_key}):
        key = next(r.resolution_key for r in rows if r.solver == solver and r.resolution_key)
        text = no_refine_from(rows, solver)
        for part in (text.split("; ") if text else []):
            protocol, value = part.split(": ", 1)
            graded = sorted({float(r.variant[key]) for r in rows if r.solver == solver
                             and r.protocol == protocol and key in r.variant})
            body.append((solver, protocol, key, ", ".join(f"{n:g}" for n in graded), value))
    columns = (Column("Solver", "Solver"), Column("Protocol", "Protocol"),
               Column("Resolution", "Resolution"), Column("Graded", "Graded"),
               Column("no refine from", "No refine from"))
    notes = ("No refine from: the coarsest graded resolution from which no finer graded"
             " variant (any campaign) is 'refine' (u_num above half of u_val^2, or unknown).",)
    return Table("refine", "Where each solver stops needing refinement", columns,
                 tuple(body), notes)
