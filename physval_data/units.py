"""Units at the edges: one pint registry, parsing of ``name [unit]`` headers and quantity strings.

Inside physval every value is SI; units only appear when reading headers, writing attributes and
labelling plots.
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=1)
def unit_registry():
    """The one pint registry of physval (``ureg``), made on first use: building it costs about
    half a second, which commands that parse no unit (``list``, ``check``, ``migrate``) skip."""
    import pint

    return pint.UnitRegistry()


def __getattr__(name: str):
    if name == "ureg":
        return unit_registry()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity. [m/s^2]"""

_HEADER = re.compile(r"^\s*(?P<name>[^\[\]]*?)\s*(?:\[(?P<unit>[^\[\]]*)\])?\s*$")

DIMENSIONS = {
    "length": "[length]",
    "density": "[mass] / [length] ** 3",
    "pressure": "[mass] / [length] / [time] ** 2",
    "inverse_length": "1 / [length]",
    "angle": "",
    "force": "[mass] * [length] / [time] ** 2",
    "time": "[time]",
    "dimensionless": "",
}
"""Named physical dimensions used by the schema, as pint dimensionality strings."""


class UnitProblem(ValueError):
    """A unit string that pint cannot parse or that has the wrong dimension."""


def parse_header(header: str) -> tuple[str, str | None]:
    """Split a CSV header ``"length [cm]"`` into its name and unit.

    Parameters
    ----------
    header : str
        A column header, with its unit in square brackets or none.

    Returns
    -------
    name : str
        The column name, stripped.
    unit : str or None
        The unit string, or None when the header has no brackets.

    Raises
    ------
    UnitProblem
        When the brackets are malformed (``"length [cm"``) or empty.
    """
    match = _HEADER.match(str(header))
    if match is None:
        raise UnitProblem(f"malformed header {header!r}: expected 'name [unit]' or 'name'")
    unit = match.group("unit")
    if unit is not None and not unit.strip():
        raise UnitProblem(f"empty unit in header {header!r}")
    return match.group("name"), (unit.strip() if unit is not None else None)


@lru_cache(maxsize=512)
def si_factor(unit: str, dimension: str) -> float:
    """Factor converting a value in ``unit`` to SI, after checking its dimension.

    Parameters
    ----------
    unit : str
        Any unit pint understands (``"cm"``, ``"GPa"``, ``"kg/m^3"``, ``"deg"``).
    dimension : str
        One of the keys of :data:`DIMENSIONS`.

    Returns
    -------
    float
        Multiply a value in ``unit`` by this to get it in SI (radians for angles).

    Raises
    ------
    UnitProblem
        When the unit is unknown or does not have the expected dimension.
    """
    ureg = unit_registry()
    try:
        quantity = ureg.Quantity(1.0, unit)
    except Exception as exc:  # pint raises several unrelated types for garbage
        raise UnitProblem(f"unknown unit '{unit}'") from exc
    expected = ureg.Quantity(1.0, "dimensionless").dimensionality
    if DIMENSIONS[dimension]:
        expected = ureg.get_dimensionality(DIMENSIONS[dimension])
    if quantity.dimensionality != expected:
        want = DIMENSIONS[dimension] or "dimensionless"
        raise UnitProblem(
            f"unit '{unit}' has dimension {quantity.dimensionality or 'dimensionless'},"
            f" expected {want} ({dimension})"
        )
    return float(quantity.to_base_units().magnitude)


def parse_quantity(text: str, dimension: str) -> float:
    """Parse a quantity string such as ``"0.5 mm"`` into its SI value.

    Parameters
    ----------
    text : str
        A number followed by a unit (``"1 mm"``, ``"0.03"`` for dimensionless values).
    dimension : str
        One of the keys of :data:`DIMENSIONS`.

    Returns
    -------
    float
        The value in SI.

    Raises
    ------
    UnitProblem
        When the string is not a number with a unit of the right dimension.
    """
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise UnitProblem(f"expected a quantity string like '0.5 mm', got {text!r}")
    ureg = unit_registry()
    try:
        quantity = ureg.Quantity(text) if isinstance(text, str) else ureg.Quantity(float(text))
        magnitude = float(quantity.magnitude)
    except Exception as exc:
        raise UnitProblem(f"cannot read quantity {text!r}") from exc
    if not np.isfinite(magnitude):
        raise UnitProblem(f"quantity {text!r} is not a finite number")
    return magnitude * si_factor(str(quantity.units), dimension)


SI_UNITS = {
    "length": "m",
    "density": "kg m-3",
    "pressure": "Pa",
    "inverse_length": "m-1",
    "angle": "rad",
    "force": "N",
    "time": "s",
    "dimensionless": "1",
}
"""CF-style SI unit strings written into dataset attributes."""
