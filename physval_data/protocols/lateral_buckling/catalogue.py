"""The lateral-buckling catalogue: the candidate effects of the diagnosis and their priors.

``imperfection`` is fitted by :func:`~physval_data.protocols.lateral_buckling.fit.fit_imperfection`,
``rigidity_scale`` by :mod:`physval_data.protocols.lateral_buckling.effects`; the diagnosis is
described in :mod:`physval_data.protocols.lateral_buckling.diagnose`. Any other registered
lateral-buckling effect (entry-point group ``physval.effects``) is a :class:`LateralEffect`
carrying its physics, an ``apply`` on the solver inputs, and is fitted like the imperfection
(a 1-D profile of χ² over its prior, the nuisances re-fitted at each value), and enters the
pairs as the built-ins do (:func:`~physval_data.protocols.lateral_buckling.effects.fit_pair`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

from physval_data.diagnosis.contract import NamedEffect

__all__ = ["IMPERFECTION", "IMPERFECTION_BOUNDS", "IMPERFECTION_NOTE", "LATERAL_EFFECTS",
           "RIGIDITY_SCALE", "LateralEffect", "effect_spec", "registered_effects"]


@dataclass(frozen=True)
class LateralEffect(NamedEffect):
    """A lateral-buckling effect with its physics: how it changes the solver inputs.

    Attributes
    ----------
    apply : callable or None
        ``apply(inputs, value) -> inputs``: the solver inputs of
        :func:`~physval_data.protocols.lateral_buckling.reduce.sweep_inputs` (one row per
        reading, the per-sample nuisance already applied to ``gamma_star``, ``density`` and
        ``mass_per_length``) with the effect of parameter ``value`` [``units``]; keep the
        derived columns consistent (``gamma_star`` with the rigidities). ``value = null`` must
        give the inputs unchanged (the reference is the effect at its null value).
    """

    apply: Callable[[pd.DataFrame, float], pd.DataFrame] | None = None

IMPERFECTION_BOUNDS = (-5.0, 5.0)
"""Prior range of the clamp misalignment. [deg]"""

IMPERFECTION_NOTE = ("a clamp misalignment about its axis is exactly a common zero offset of "
                     "the tilt reading; an initial twist of the strip (or a slight natural "
                     "torsion) imperfects the pitchfork alike and is not told apart here")


LATERAL_EFFECTS: dict[str, NamedEffect] = {
    "imperfection": NamedEffect(
        "imperfection", "deg",
        "clamp misalignment about the clamp axis, common to the campaign (the readings are "
        "solved at tilt alpha + m); positive leans the strip toward positive lateral "
        "displacement", IMPERFECTION_BOUNDS, note=IMPERFECTION_NOTE,
        protocols=("lateral_buckling",), order=0),
    "rigidity_scale": NamedEffect(
        "rigidity_scale", "1",
        "campaign-wide factor c on the plate rigidity D of every strip (Gamma* = stated / c, "
        "the threshold length scales as c^(1/3)); fitted in "
        "physval_data.protocols.lateral_buckling.effects", (0.5, 2.0), 1.0,
        note="with one sample it is the log-Gamma* nuisance freed from its material prior",
        protocols=("lateral_buckling",), order=1),
}
"""The lateral-buckling catalogue, by name (registered through the ``physval.effects`` entry
points)."""

IMPERFECTION = LATERAL_EFFECTS["imperfection"]
RIGIDITY_SCALE = LATERAL_EFFECTS["rigidity_scale"]
# the two above are registered in the ``physval.effects`` entry-point group


def registered_effects() -> dict[str, NamedEffect]:
    """Every registered lateral-buckling effect (built-in and plug-in, entry-point group
    ``physval.effects``), in catalogue order."""
    from physval_data.diagnosis.catalogue import effects_for

    return effects_for("lateral_buckling")


def effect_spec(name: str) -> NamedEffect:
    """A lateral-buckling effect by name: a built-in one without touching the registry, else
    the registered plug-in."""
    return LATERAL_EFFECTS.get(name) or registered_effects()[name]
