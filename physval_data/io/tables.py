"""Reading one CSV table with unit-bearing headers into SI values, collecting every problem.

``parse_table`` maps headers like ``"length [cm]"`` to canonical names, converts values to SI,
pairs ``<name>_sd`` columns with their values and reports each problem as a
:class:`~physval_data.errors.Problem` naming the file, the row as a spreadsheet shows it (the
header is row 1), the column and the reason. Domain checks (positivity, bounds, choices,
uniqueness) are declared once per column and, when any of them fails, run through a pandera
schema whose failure cases become the problems; a table every check passes skips pandera
(imported only then: its validation and first use cost more than the rest of a read).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from physval_data.errors import Problem
from physval_data.schema import ColumnSpec, sd_ceiling, value_limits
from physval_data.units import SI_UNITS, UnitProblem, parse_header, si_factor

SD_SUFFIX = "_sd"


@dataclass
class ParsedTable:
    """A table in SI with canonical column names.

    Attributes
    ----------
    data : pandas.DataFrame
        Canonical columns (SI floats or text), ``<name>_sd`` columns where given, extra columns.
    headers : dict
        Canonical name -> the header exactly as written (for messages).
    extra : list of str
        Unknown columns kept as extra variables.
    warnings : list of str
        Non-fatal remarks (unknown columns, ...).
    """

    data: pd.DataFrame
    headers: dict[str, str] = field(default_factory=dict)
    extra: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def spreadsheet_row(index: int) -> int:
    """Row number of a data row as a spreadsheet shows it (header is row 1)."""
    return int(index) + 2


def read_csv_text(raw: bytes, filename: str, problems: list[Problem]) -> pd.DataFrame | None:
    """Decode and split a CSV file into a frame of strings, or record why it cannot be read.

    Every row must have as many fields as the header; a ragged row is a problem naming it.
    """
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        problems.append(Problem(filename, None, None, f"not UTF-8 text ({exc.reason})"))
        return None
    if "\x00" in text:
        problems.append(Problem(filename, None, None, "not a text file (NUL bytes)"))
        return None
    try:
        rows = list(csv.reader(io.StringIO(text, newline=""), skipinitialspace=True))
    except csv.Error as exc:
        problems.append(Problem(filename, None, None, f"not a readable CSV table: {exc}"))
        return None
    rows = [row for row in rows if any(cell.strip() for cell in row)]
    if not rows:
        problems.append(Problem(filename, None, None, "file is empty"))
        return None
    header = [cell.strip() for cell in rows[0]]
    body = rows[1:]
    ragged = False
    for number, row in enumerate(body, start=2):
        if len(row) != len(header):
            ragged = True
            problems.append(Problem(filename, number, None,
                                    f"{len(row)} fields where the header has {len(header)}"))
    if ragged:
        return None
    frame = pd.DataFrame(body, columns=range(len(header)), dtype=str)
    frame.columns = header
    return frame


def _to_number(cell: str) -> float | None:
    """A cell as a float, or None when it is not a number (NaN text is a number here)."""
    try:
        return float(cell)
    except (TypeError, ValueError):
        return None


def parse_table(
    frame: pd.DataFrame,
    specs: dict[str, ColumnSpec],
    filename: str,
    problems: list[Problem],
) -> ParsedTable:
    """Convert a frame of strings to SI with canonical names, recording every problem.

    Parameters
    ----------
    frame : pandas.DataFrame
        The table as strings (from :func:`read_csv_text`).
    specs : dict
        Canonical column name -> :class:`~physval_data.schema.ColumnSpec`.
    filename : str
        Name used in messages.
    problems : list of Problem
        Problems are appended here.

    Returns
    -------
    ParsedTable
        The converted table; columns with problems hold NaN where the cell was bad.
    """
    out = pd.DataFrame(index=frame.index)
    parsed = ParsedTable(out)
    seen: dict[str, str] = {}
    for position, header in enumerate(frame.columns):
        header_text = str(header)
        column = frame.iloc[:, position]
        try:
            name, unit = parse_header(header_text)
        except UnitProblem as exc:
            problems.append(Problem(filename, 1, header_text, str(exc)))
            continue
        if name in seen:
            problems.append(
                Problem(filename, 1, header_text, f"duplicated column (also '{seen[name]}')")
            )
            continue
        seen[name] = header_text
        base = name[: -len(SD_SUFFIX)] if name.endswith(SD_SUFFIX) else name
        spec = specs.get(base)
        if spec is None or (name != base and not spec.has_sd):
            parsed.extra.append(name)
            parsed.warnings.append(
                f"{filename}: unknown column '{header_text}' kept as an extra variable"
            )
            out[name] = _extra_column(column, unit)
            parsed.headers[name] = header_text
            continue
        parsed.headers[name] = header_text
        if spec.is_text:
            if unit is not None:
                problems.append(Problem(filename, 1, header_text, "a text column takes no unit"))
            out[name] = column.astype(str).str.strip()
            continue
        factor = _unit_factor(spec, unit, header_text, filename, problems)
        out[name] = _numeric_column(column, factor, header_text, filename, problems)
    for spec in specs.values():
        if spec.required and spec.name not in out.columns:
            problems.append(Problem(filename, None, spec.name, "missing required column"))
    return parsed


def _unit_factor(
    spec: ColumnSpec, unit: str | None, header: str, filename: str, problems: list[Problem]
) -> float | None:
    """SI factor of a column's unit, or None (and a problem) when it is wrong or missing."""
    if unit is None:
        if spec.dimension in ("dimensionless",):
            return 1.0
        if spec.dimension == "angle":
            problems.append(
                Problem(filename, 1, header, "missing unit: write e.g. 'tilt [deg]' or '[rad]'")
            )
            return None
        problems.append(
            Problem(filename, 1, header, f"missing unit: write e.g. '{spec.name} [m]'-style header")
        )
        return None
    try:
        return si_factor(unit, spec.dimension)
    except UnitProblem as exc:
        problems.append(Problem(filename, 1, header, str(exc)))
        return None


def _numeric_column(
    column: pd.Series, factor: float | None, header: str, filename: str, problems: list[Problem]
) -> pd.Series:
    """Cells as SI floats; empty cells become NaN, non-numeric and NaN cells are problems."""
    text = column.astype(str).str.strip()
    present = text != ""
    numbers = pd.to_numeric(text.where(present), errors="coerce").astype(float)
    bad = present & ~np.isfinite(numbers)
    for index in np.flatnonzero(bad.to_numpy()):
        label = column.index[index]
        cell = text.iloc[index]
        if cell.lower().lstrip("+-") == "nan":
            reason = "NaN is not a value: leave the cell empty or give a number"
        elif _to_number(cell) is not None:
            reason = f"not a finite number: {cell!r}"
        else:
            reason = f"not a number: {cell!r}"
        problems.append(Problem(filename, spreadsheet_row(label), header, reason))
    numbers[bad] = np.nan
    if factor is None:
        return pd.Series(np.nan, index=column.index)
    with np.errstate(over="ignore", under="ignore"):
        # A product beyond the float range is inf: the physical bounds refuse it.
        return numbers * factor


def _extra_column(column: pd.Series, unit: str | None) -> pd.Series:
    """An unknown column: numbers where every cell is a number, else text."""
    numbers = column.map(lambda c: _to_number(str(c)) if str(c).strip() else np.nan)
    finite = np.isfinite(numbers.astype(float))
    if finite.sum() == (column.astype(str).str.strip() != "").sum():
        return numbers.astype(float)
    # Text, or a number beyond the float range: kept as written, never stored as inf or NaN.
    return column.astype(str)


def check_values(
    parsed: ParsedTable,
    specs: dict[str, ColumnSpec],
    filename: str,
    problems: list[Problem],
    required_rows: dict[str, pd.Series] | None = None,
    unique: tuple[str, ...] = (),
) -> None:
    """Declared domain checks; any failure is run through a pandera schema whose failure cases
    become problems.

    Parameters
    ----------
    parsed : ParsedTable
        The converted table.
    specs : dict
        Column specs by canonical name.
    filename : str
        Name used in messages.
    problems : list of Problem
        Problems are appended here.
    required_rows : dict, optional
        Column name -> boolean mask of rows where that column must have a value (for columns
        required only for some rows, such as thickness for rectangles). Columns with
        ``required=True`` need a value on every row.
    unique : tuple of str
        Columns whose values must be unique.
    """
    data = parsed.data
    required_rows = dict(required_rows or {})
    declared: dict[str, list[_Check]] = {}
    for name, spec in specs.items():
        for col in (name, name + SD_SUFFIX):
            if col not in data.columns:
                continue
            checks = []
            if col == name and spec.is_text:
                mask = required_rows.get(name)
                if spec.required or mask is not None:
                    checks.append(
                        _check(lambda s: s != "", error="missing value", ignore_na=False)
                    )
                if spec.choices:
                    checks.append(
                        _check(
                            lambda s, c=spec.choices: s.isin(c) | (s == ""),
                            error=f"must be one of {', '.join(spec.choices)}",
                        )
                    )
            elif col == name:
                mask = required_rows.get(name)
                if spec.required or mask is not None:
                    checks.append(
                        _check(
                            lambda s, m=mask: s.notna() | (~m if m is not None else False),
                            error="missing value", ignore_na=False,
                        )
                    )
                if spec.positive:
                    checks.append(
                        _check(lambda s: (s > 0) | s.isna(), error="must be strictly positive")
                    )
                if spec.bounds is not None:
                    low, high = spec.bounds
                    checks.append(
                        _check(
                            lambda s, lo=low, hi=high: s.between(lo, hi) | s.isna(),
                            error=f"outside the physical range [{low:g}, {high:g}] (SI)",
                        )
                    )
                else:
                    checks.extend(_limit_checks(spec))
            else:
                checks.append(
                    _check(lambda s: (s >= 0) | s.isna(), error="a standard deviation is >= 0")
                )
                ceiling = sd_ceiling(spec)
                if ceiling is not None:
                    checks.append(_check(
                        lambda s, c=ceiling: (s <= c) | s.isna(),
                        error=f"beyond the physical bound {name}_sd <= {ceiling:g}"
                              f" {unit_label(spec.dimension)}".rstrip(),
                    ))
            declared[col] = checks
    if all(_passes(data[col], checks, col in unique) for col, checks in declared.items()):
        return  # what pandera would find too: nothing
    import pandera.pandas as pa

    columns = {col: pa.Column(None, checks=[pa.Check(fn, error=error, ignore_na=ignore_na)
                                            for fn, error, ignore_na in checks],
                              nullable=True, unique=col in unique, required=False)
               for col, checks in declared.items()}
    schema = pa.DataFrameSchema(columns, strict=False, coerce=False)
    try:
        schema.validate(data, lazy=True)
    except pa.errors.SchemaErrors as exc:
        _collect_failures(exc.failure_cases, parsed, filename, problems)


_Check = tuple[Callable[[pd.Series], pd.Series], str, bool]
"""A declared check: a vectorised test of a column (True where a cell passes), its message and
whether empty (NA) cells are left out of it (pandera's ``ignore_na``)."""


def _check(fn: Callable[[pd.Series], pd.Series], error: str, ignore_na: bool = True) -> _Check:
    return fn, error, ignore_na


def _passes(column: pd.Series, checks: list[_Check], unique: bool) -> bool:
    """Whether every check holds on every cell of ``column`` (NA cells included, so a True is
    also pandera's verdict) and, for a unique column, no value repeats (NA included)."""
    if unique and column.duplicated().any():
        return False
    for fn, _, _ in checks:
        try:
            result = np.asarray(fn(column))
        except Exception:  # noqa: BLE001 - pandera reports a check that raises as a failure
            return False
        if result.dtype != bool or result.shape != column.shape or not result.all():
            return False
    return True




def unit_label(dimension: str) -> str:
    """The SI unit of a dimension as messages write it (nothing for dimensionless)."""
    unit = SI_UNITS.get(dimension, "")
    return "" if unit == "1" else unit


def _limit_checks(spec: ColumnSpec) -> list[_Check]:
    """Checks of the physical bounds of :data:`~physval_data.schema.PHYSICAL_LIMITS`."""
    limits = value_limits(spec.dimension, spec.positive)
    if limits is None:
        return []
    low, high = limits
    unit = unit_label(spec.dimension)
    checks = [_check(lambda s, hi=high: (s.abs() <= hi) | s.isna(),
                       error=f"beyond the physical bound |{spec.name}| <= {high:g} {unit}")]
    if spec.positive:
        # Zero and negative values are the positivity check's.
        checks.append(_check(lambda s, lo=low: (s >= lo) | (s <= 0) | s.isna(),
                               error=f"below the physical bound {spec.name} >= {low:g} {unit}"))
    return checks


def limit_problem(value: float, dimension: str, positive: bool = False,
                  bounds: tuple[float, float] | None = None) -> str | None:
    """Why a single SI value (a setting, an [uncertainty] entry) is beyond its physical
    bound, or None when it is within.

    Parameters
    ----------
    value : float
        The value in SI.
    dimension : str
        Its dimension (key of :data:`~physval_data.schema.PHYSICAL_LIMITS`).
    positive : bool
        Whether it must be strictly positive (the floor applies).
    bounds : tuple of float, optional
        Explicit bounds ``(low, high)`` [SI] replacing the dimension's.
    """
    unit = unit_label(dimension)
    if bounds is not None:
        low, high = bounds
        if not low <= value <= high:
            return f"outside the physical range [{low:g}, {high:g}] {unit}".rstrip()
        return None
    limits = value_limits(dimension, positive)
    if limits is None:
        return None
    low, high = limits
    if abs(value) > high:
        return f"beyond the physical bound |value| <= {high:g} {unit}".rstrip()
    if positive and 0 < value < low:
        return f"below the physical bound value >= {low:g} {unit}".rstrip()
    return None


def _collect_failures(
    failures: pd.DataFrame, parsed: ParsedTable, filename: str, problems: list[Problem]
) -> None:
    """Turn pandera's failure cases into problems with spreadsheet rows."""
    for record in failures.itertuples(index=False):
        column = getattr(record, "column", None)
        index = getattr(record, "index", None)
        check = str(getattr(record, "check", ""))
        header = parsed.headers.get(str(column), str(column)) if column is not None else None
        if check.startswith("field_uniqueness"):
            reason = f"duplicated value {getattr(record, 'failure_case', '')!r}"
        else:
            reason = check
        row = spreadsheet_row(index) if index is not None and not pd.isna(index) else None
        problem = Problem(filename, row, header, reason)
        if problem not in problems:
            problems.append(problem)
