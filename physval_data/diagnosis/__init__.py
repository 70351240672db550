"""Missing-physics diagnosis: locate a mismatch, name the effect left out, refit, benchmark.

The catalogue is open: effects register through the ``physval.effects`` entry-point group
(:mod:`~physval_data.diagnosis.catalogue`), and every diagnosis ends with a goodness-of-fit
test of the model it settles on (:mod:`~physval_data.diagnosis.selection`): when nothing in the
catalogue (nor, for the cantilever, a pair of effects) fits, the verdict is ``unexplained``.

Every protocol: :func:`diagnose` dispatches on the dataset's protocol (cantilever:
:mod:`~physval_data.diagnosis.effects` and :mod:`~physval_data.diagnosis.report`; lateral
buckling: :mod:`~physval_data.diagnosis.lateral`; bend-twist:
:mod:`~physval_data.diagnosis.bend_twist`; stick-slip: :mod:`~physval_data.diagnosis.stick_slip`).
A solver variant as the model: :mod:`~physval_data.diagnosis.against_solver`.
"""

from physval_data.diagnosis.benchmark import BenchmarkResult, run_benchmark
from physval_data.diagnosis.bend_twist import BEND_TWIST_EFFECTS, diagnose_bend_twist
from physval_data.diagnosis.blinded import HIDDEN_EFFECTS, write_blinded_campaign
from physval_data.diagnosis.catalogue import effects_for
from physval_data.diagnosis.effects import CANTILEVER_EFFECTS
from physval_data.diagnosis.lateral import LATERAL_EFFECTS, diagnose_lateral
from physval_data.diagnosis.report import (
    DEGENERACY_THRESHOLD,
    DETECTION_THRESHOLD,
    DIAGNOSABLE,
    Diagnosis,
    diagnose,
    diagnose_data,
    diagnose_simulated,
)
from physval_data.diagnosis.stick_slip import STICK_SLIP_EFFECTS, diagnose_stick_slip

CATALOGUES = {"cantilever": CANTILEVER_EFFECTS, "lateral_buckling": LATERAL_EFFECTS,
              "bend_twist": BEND_TWIST_EFFECTS, "stick_slip": STICK_SLIP_EFFECTS}
"""The built-in effects of every protocol's catalogue, by protocol and name (the registered
ones, plug-ins included: :func:`effects_for`)."""

__all__ = [
    "BEND_TWIST_EFFECTS",
    "CANTILEVER_EFFECTS",
    "CATALOGUES",
    "DEGENERACY_THRESHOLD",
    "DETECTION_THRESHOLD",
    "DIAGNOSABLE",
    "HIDDEN_EFFECTS",
    "LATERAL_EFFECTS",
    "STICK_SLIP_EFFECTS",
    "BenchmarkResult",
    "Diagnosis",
    "diagnose",
    "diagnose_bend_twist",
    "diagnose_lateral",
    "diagnose_data",
    "diagnose_simulated",
    "diagnose_stick_slip",
    "effects_for",
    "run_benchmark",
    "write_blinded_campaign",
]
