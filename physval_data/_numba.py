"""Optional numba for the compiled kernels of physval and its built-in solvers.

numba is optional (the ``fast`` extra). :func:`njit` is numba's decorator when numba is
importable and otherwise leaves the function a plain (slow) Python function, so a kernel
module imports either way and its caller keeps a numpy path. The environment variable
``PHYSVAL_NUMBA=0`` switches every kernel off at import (:func:`allowed`).
"""

from __future__ import annotations

import os
from collections.abc import Callable

try:  # numba is optional
    from numba import njit
    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised only without numba
    AVAILABLE = False

    def njit(*args, **kwargs) -> Callable:
        """Stand-in decorator: the kernels stay plain (slow) Python functions."""
        if args and callable(args[0]):
            return args[0]
        return lambda func: func

__all__ = ["AVAILABLE", "KernelSwitch", "allowed", "njit"]


def allowed() -> bool:
    """Whether compiled kernels may be used: numba importable and ``PHYSVAL_NUMBA`` not 0."""
    return AVAILABLE and os.environ.get("PHYSVAL_NUMBA", "1") != "0"


class KernelSwitch:
    """On/off switch of one family of compiled kernels (on when :func:`allowed` at import).

    A kernel module exposes its bound methods as its own ``enabled`` and ``set_enabled``;
    tests and benchmarks switch a family off to compare both paths in one process.
    """

    def __init__(self) -> None:
        self._on = allowed()

    def enabled(self) -> bool:
        """Whether the kernels are used."""
        return self._on

    def set_enabled(self, flag: bool) -> bool:
        """Use the kernels (when numba is importable) or the numpy path; returns the previous
        setting."""
        previous = self._on
        self._on = bool(flag) and AVAILABLE
        return previous
