"""Missing-physics diagnosis: locate a mismatch, name the effect left out, refit, benchmark.

Cantilever only so far; see :mod:`physval_data.diagnosis.report` for the selection criterion
and :mod:`physval_data.diagnosis.effects` for the catalogue.
"""

from physval_data.diagnosis.benchmark import BenchmarkResult, run_benchmark
from physval_data.diagnosis.blinded import HIDDEN_EFFECTS, write_blinded_campaign
from physval_data.diagnosis.effects import CANTILEVER_EFFECTS
from physval_data.diagnosis.report import (
    DEGENERACY_THRESHOLD,
    DETECTION_THRESHOLD,
    Diagnosis,
    diagnose,
    diagnose_data,
    diagnose_simulated,
)

__all__ = [
    "CANTILEVER_EFFECTS",
    "DEGENERACY_THRESHOLD",
    "DETECTION_THRESHOLD",
    "HIDDEN_EFFECTS",
    "BenchmarkResult",
    "Diagnosis",
    "diagnose",
    "diagnose_data",
    "diagnose_simulated",
    "run_benchmark",
    "write_blinded_campaign",
]
