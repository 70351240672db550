"""The compiled kernels of the stick-slip collocated rod against its numpy path.

These are equivalence checks (numpy against compiled, the same formulas); the physics of the
collocated rod is tested in ``test_stuck_branch`` and ``test_stick_slip`` against closed forms
and the independent friction rods.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import numpy_then_kernels

from physval_data.errors import ConvergenceError
from physval_data.protocols.stick_slip import _collocation_kernels as kernels
from physval_data.protocols.stick_slip.branch import STUCK_MAP, CollocatedRod, slide_map

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not importable")

STATES = {"free": (np.zeros((2, 0)), ()), "stuck": (STUCK_MAP, (0, 1)),
          "sliding": (slide_map(1.0, 0.3), (1,))}


def _both(call):
    """``call()`` on the numpy path, then with the kernels."""
    return numpy_then_kernels(kernels, call)


@needs_numba
@pytest.mark.parametrize("degree", [8, 24, 40])
@pytest.mark.parametrize("state", list(STATES))
def test_system_tangent_and_clearance_match_the_numpy_path(degree, state):
    rng = np.random.default_rng(degree)
    force_map, constrained = STATES[state]
    rod = CollocatedRod(gamma=7.3, clamp_angle=np.radians(85.0), degree=degree)
    for _ in range(5):
        theta = rod.clamp_angle + 0.4 * rng.standard_normal(degree + 1)
        u = rng.standard_normal(force_map.shape[1]) * 5.0
        target = rng.standard_normal(len(constrained)) * 0.3
        plain, compiled = _both(
            lambda t=theta, v=u, x=target: rod.system(t, v, force_map, constrained, x))
        np.testing.assert_allclose(compiled[0], plain[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(compiled[1], plain[1], rtol=1e-12, atol=1e-12)
        assert compiled[2] == pytest.approx(plain[2], rel=1e-14)
        plain, compiled = _both(lambda t=theta: rod.clearance(t, 0.1))
        assert compiled == pytest.approx(plain, rel=1e-13, abs=1e-15)
        if constrained:
            plain, compiled = _both(lambda t=theta, v=u: rod.tangent(t, v, force_map, constrained))
            assert (plain is None) == (compiled is None)
            if plain is not None:
                for a, b in zip(plain, compiled, strict=True):
                    np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * np.max(np.abs(a)))


@needs_numba
@pytest.mark.parametrize("state", ["stuck", "sliding"])
def test_newton_reaches_the_same_equilibrium(state):
    force_map, constrained = STATES[state]
    rod = CollocatedRod(gamma=12.0, clamp_angle=np.radians(60.0), degree=32)
    hanging = rod.free()
    tip = rod.tip(hanging)
    target = np.array([tip[0], tip[1] + 0.05])[list(constrained)]
    start_u = np.zeros(len(force_map[0]))
    plain, compiled = _both(lambda: rod.solve(hanging, start_u, force_map, constrained, target))
    np.testing.assert_allclose(compiled[0], plain[0], atol=1e-11)
    np.testing.assert_allclose(compiled[1], plain[1], atol=1e-9)
    assert np.max(np.abs(rod.tip(compiled[0])[list(constrained)] - target)) < 1e-10


@needs_numba
def test_both_paths_refuse_alike():
    """A target out of reach (the tip 3 L away) fails on both paths with ConvergenceError."""
    rod = CollocatedRod(gamma=5.0, clamp_angle=0.3, degree=16)
    hanging = rod.free()
    for flag in (False, True):
        previous = kernels.set_enabled(flag)
        try:
            with pytest.raises(ConvergenceError, match="stuck elastica"):
                rod.solve(hanging, np.zeros(2), STUCK_MAP, (0, 1), np.array([3.0, 0.0]))
        finally:
            kernels.set_enabled(previous)


def test_without_numba_the_numpy_path_runs():
    """numba is optional: with it unimportable the rod runs on its numpy path."""
    code = ("import sys; sys.modules['numba'] = None\n"
            "from physval_data.protocols.stick_slip import _collocation_kernels as k\n"
            "from physval_data.protocols.stick_slip.branch import CollocatedRod\n"
            "assert not k.AVAILABLE and not k.enabled() and not k.set_enabled(True)\n"
            "theta = CollocatedRod(4.0, 0.5, 12).free()\n"
            "assert abs(theta[0] - 0.5) < 1e-12 and theta[-1] > 0.5\n")
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(root)})
    assert done.returncode == 0, done.stderr
