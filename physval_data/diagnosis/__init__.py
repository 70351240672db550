"""Missing-physics diagnosis: locate a mismatch, name the effect left out, refit, benchmark.

Every protocol: :func:`diagnose` dispatches on the dataset's protocol (cantilever:
:mod:`~physval_data.diagnosis.effects` and :mod:`~physval_data.diagnosis.report`; lateral
buckling: :mod:`~physval_data.diagnosis.lateral`; bend-twist:
:mod:`~physval_data.diagnosis.bend_twist`; stick-slip: :mod:`~physval_data.diagnosis.stick_slip`).
A solver variant as the model: :mod:`~physval_data.diagnosis.against_solver`.
"""

from physval_data.diagnosis.benchmark import BenchmarkResult, run_benchmark
from physval_data.diagnosis.blinded import HIDDEN_EFFECTS, write_blinded_campaign
from physval_data.diagnosis.effects import CANTILEVER_EFFECTS
from physval_data.diagnosis.report import (
    DEGENERACY_THRESHOLD,
    DETECTION_THRESHOLD,
    DIAGNOSABLE,
    Diagnosis,
    diagnose,
    diagnose_data,
    diagnose_simulated,
)

__all__ = [
    "CANTILEVER_EFFECTS",
    "DEGENERACY_THRESHOLD",
    "DETECTION_THRESHOLD",
    "DIAGNOSABLE",
    "HIDDEN_EFFECTS",
    "BenchmarkResult",
    "Diagnosis",
    "diagnose",
    "diagnose_data",
    "diagnose_simulated",
    "run_benchmark",
    "write_blinded_campaign",
]
