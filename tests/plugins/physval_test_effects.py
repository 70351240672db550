"""Effects of an outside package, registered through the ``physval.effects`` entry-point group
by the tests (a ``.dist-info`` folder written at test time): one that works and one that fails."""

from __future__ import annotations

import numpy as np

from physval_data.protocols.cantilever.effects import Effect


def _apply_drop_bias(data, inputs, value, e):
    inputs["height_offset"] = inputs["height_offset"] + value


DROP_BIAS = Effect(
    "drop_bias", "1",
    "every drop H read too large by ε L (a drop scale tied to the free length, e.g. a "
    "grid behind the sample drawn at the wrong pitch); positive reads lower",
    (-0.1, 0.1), 0.005, lambda data: (-0.1, 0.1), lambda v, sd: (float(v), float(sd)), float,
    apply=_apply_drop_bias, note="like a clamp angle at small Γ, not at large Γ", order=50)


def _apply_broken(data, inputs, value, e):
    raise RuntimeError("this plugged-in effect is broken on purpose")


BROKEN = Effect("broken_effect", "1", "raises whenever it is applied", (-1.0, 1.0), 0.1,
                lambda data: (-1.0, 1.0), lambda v, sd: (float(v), float(sd)), float,
                apply=_apply_broken, order=60)


def _apply_nan(data, inputs, value, e):
    inputs["gamma"] = inputs["gamma"] * np.nan


NOT_FINITE = Effect("nan_effect", "1", "makes the model non-finite", (-1.0, 1.0), 0.1,
                    lambda data: (-1.0, 1.0), lambda v, sd: (float(v), float(sd)), float,
                    apply=_apply_nan, order=70)


# --- bend-twist: an effect with its physics (fitted), and one without (left out) -------------
from physval_data.diagnosis.contract import NamedEffect  # noqa: E402
from physval_data.protocols.bend_twist.catalogue import BendTwistEffect  # noqa: E402

GRAVITY_SCALE = BendTwistEffect(
    "gravity_scale", "1",
    "the weight per length (or the local gravity) is this factor times the stated one",
    (0.6, 1.6), 1.0, "Γ = w g L³ / B: the inverse of a rigidity_scale, which it cannot be told "
    "from", protocols=("bend_twist",), order=50,
    apply=lambda tables, value: tables.with_rigidity_factor(1.0 / value))

BARE_BEND_TWIST = NamedEffect("bare_effect", "1", "a bend-twist effect without physics",
                              (0.0, 1.0), protocols=("bend_twist",), order=60)


# --- lateral buckling: an effect on the solver inputs (fitted), one that raises, one non-finite
from physval_data.protocols.lateral_buckling.catalogue import LateralEffect  # noqa: E402


def _scale_tilts(inputs, value):
    inputs["tilt"] = inputs["tilt"] * value
    return inputs


TILT_SCALE = LateralEffect(
    "tilt_scale", "1",
    "the clamp stands at c times every stated tilt (a protractor or goniometer scale misread); "
    "above 1 the strip is tilted further than stated", (0.8, 1.25), 1.0,
    note="leaves tilt 0 as it is; a misalignment shifts every tilt instead", order=50,
    protocols=("lateral_buckling",), apply=_scale_tilts)


def _raise(inputs, value):
    raise RuntimeError("this plugged-in lateral effect is broken on purpose")


LATERAL_BROKEN = LateralEffect("lateral_broken", "1", "raises whenever it is applied",
                               (0.0, 1.0), 0.0, protocols=("lateral_buckling",), order=60,
                               apply=_raise)


def _not_finite(inputs, value):
    inputs["gamma_star"] = inputs["gamma_star"] * (np.nan if value else 1.0)
    return inputs


LATERAL_NOT_FINITE = LateralEffect("lateral_nan", "1", "makes the solver inputs non-finite",
                                   (0.0, 1.0), 0.0, protocols=("lateral_buckling",), order=70,
                                   apply=_not_finite)

# --- stick-slip: an effect on the data the model sees (fitted), one that raises, one non-finite
from dataclasses import replace  # noqa: E402

from physval_data.protocols.stick_slip.catalogue import StickSlipEffect  # noqa: E402


def _scale_displacements(data, value):
    return replace(data, path_dy=[p * value for p in data.path_dy],
                   next_dy=data.next_dy * value)


DISPLACEMENT_SCALE = StickSlipEffect(
    "displacement_scale", "1",
    "the clamp moved c times every read displacement below first contact (a lead-screw pitch "
    "or a scale stated wrong); above 1 it went further than read", (0.8, 1.25), 1.0,
    note="near first contact like a displacement offset of c - 1 times the reading", order=50,
    protocols=("stick_slip",), apply=_scale_displacements)


def _raise_data(data, value):
    raise RuntimeError("this plugged-in stick-slip effect is broken on purpose")


STICK_SLIP_BROKEN = StickSlipEffect("stick_slip_broken", "1", "raises whenever it is applied",
                                    (0.0, 1.0), 0.0, protocols=("stick_slip",), order=60,
                                    apply=_raise_data)


def _not_finite_data(data, value):
    return replace(data, gamma=data.gamma * (np.nan if value else 1.0))


STICK_SLIP_NOT_FINITE = StickSlipEffect("stick_slip_nan", "1", "makes the model's Γ non-finite",
                                        (0.0, 1.0), 0.0, protocols=("stick_slip",), order=70,
                                        apply=_not_finite_data)
