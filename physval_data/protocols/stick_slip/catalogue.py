"""The stick-slip catalogue: the candidate effects of the diagnosis and their prior ranges.

Each :class:`StickSlipEffect` says which input of the stuck / sliding model its parameter is
(:func:`effect_input`); the fits are in :mod:`physval_data.protocols.stick_slip.fit` and the
diagnosis is described in :mod:`physval_data.protocols.stick_slip.diagnose`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from physval_data.diagnosis.contract import NamedEffect

if TYPE_CHECKING:
    from physval_data.protocols.stick_slip.readings import StickSlipData

__all__ = ["CLAMP_ANGLE", "CLAMP_ANGLE_BOUNDS", "DISPLACEMENT_OFFSET", "FRICTION_BOUNDS",
           "FRICTION_COEFFICIENT", "STICK_SLIP_EFFECTS", "StickSlipEffect", "effect_input",
           "effect_spec", "registered_effects"]

FRICTION_BOUNDS = (0.01, 2.0)
"""Prior range of the friction coefficient. [-]"""

CLAMP_ANGLE_BOUNDS = (-np.radians(10.0), np.radians(10.0))
"""Prior range of the clamp angle offset. [rad]"""


@dataclass(frozen=True)
class StickSlipEffect(NamedEffect):
    """A stick-slip effect with the input of the stuck/sliding model its parameter is.

    Attributes
    ----------
    enters : str
        ``"friction"``: the parameter is μ itself, freed from the stated μ's prior (its sd from
        the profile of χ²(μ)); ``"clamp_angle"``: an offset added to the stated clamp angle
        (the model re-solved at each value); ``"readings"``: it acts on the readings and is
        fitted in :mod:`physval_data.protocols.stick_slip.effects` (there by its own fit, or
        through ``apply``).
    apply : callable or None
        ``apply(data, value) -> data``: the campaign as the model sees it
        (:class:`~physval_data.protocols.stick_slip.readings.StickSlipData`: the stated Γ per
        sample, the clamp angle, the Δy/L of every path and termination step, ...) with the
        effect of parameter ``value`` [``units``]; ``value = null`` must give the data
        unchanged. A registered effect with an ``apply`` is fitted like the displacement
        offset (:func:`~physval_data.protocols.stick_slip.effects.fit_data_effect`).
    """

    enters: str = "readings"
    apply: Callable[[StickSlipData, float], StickSlipData] | None = None


STICK_SLIP_EFFECTS: dict[str, StickSlipEffect] = {
    "friction_coefficient": StickSlipEffect(
        "friction_coefficient", "1",
        "the true friction coefficient of the tip on the floor differs from the stated one; "
        "the parameter is the fitted coefficient itself", FRICTION_BOUNDS,
        protocols=("stick_slip",), order=0, enters="friction"),
    "clamp_angle": StickSlipEffect(
        "clamp_angle", "rad",
        "clamp angle offset: the clamp points at the stated angle plus this below the "
        "horizontal (positive: further down toward the floor)", CLAMP_ANGLE_BOUNDS,
        protocols=("stick_slip",), order=1, enters="clamp_angle"),
    "displacement_offset": StickSlipEffect(
        "displacement_offset", "1",
        "zero offset of the clamp displacement, in units of L: the clamp is this much further "
        "below first contact than read (positive: first contact was taken too late, too "
        "low); fitted in physval_data.protocols.stick_slip.effects",
        (-0.05, 0.05), protocols=("stick_slip",), order=2, enters="readings"),
}
"""The stick-slip catalogue, by name."""

FRICTION_COEFFICIENT = STICK_SLIP_EFFECTS["friction_coefficient"]
CLAMP_ANGLE = STICK_SLIP_EFFECTS["clamp_angle"]
DISPLACEMENT_OFFSET = STICK_SLIP_EFFECTS["displacement_offset"]
# the three above are registered in the ``physval.effects`` entry-point group


def registered_effects() -> dict[str, NamedEffect]:
    """Every registered stick-slip effect (built-in and plug-in, entry-point group
    ``physval.effects``), in catalogue order."""
    from physval_data.diagnosis.catalogue import effects_for

    return effects_for("stick_slip")


def effect_spec(name: str) -> NamedEffect | None:
    """A stick-slip effect by name: a built-in one without touching the registry (the fits ask
    on every residual), else the registered plug-in, else None."""
    return STICK_SLIP_EFFECTS.get(name) or registered_effects().get(name)


def effect_input(effect: str) -> str:
    """The model input an effect's parameter is (``"none"`` for the reference, and for a
    combination or a name outside the catalogue)."""
    if effect == "none" or "+" in effect:
        return "none"
    spec = effect_spec(effect)
    return getattr(spec, "enters", "none") if spec is not None else "none"
