"""The compiled (numba) kernels of the friction solvers equal their numpy path.

:mod:`solvers._friction_kernels` replaces the per-step numpy code of :mod:`solvers.friction`
(kinematics, incremental system, weighted Hessian, the Newton iteration of each built-in
contact case) and :mod:`solvers._bridson_kernels` the Newton iterations of ``bridson-harmon``
(penalty step, friction-impulse projection); both paths run here on the same random states and
must agree to round-off.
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
from solvers import _friction_kernels as kernels
from solvers import friction
from solvers import friction_bridson_harmon as bridson
from solvers.friction_bridson_harmon import BridsonHarmonContact, mass_projection
from solvers.kirchhoff_rod import mesh_nodes, solve_planar_cantilever
from solvers.planar_rod_energy import PlanarRodEnergy

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not importable")

TIGHT = 1e-11  # relative, normwise: the sums are reordered, the formulas are the same


def _both(call):
    """``call()`` on the numpy path, then with the kernels."""
    return numpy_then_kernels(kernels, call)


def _close(old, new, tol: float = TIGHT) -> None:
    old, new = np.asarray(old, dtype=float), np.asarray(new, dtype=float)
    assert old.shape == new.shape
    scale = max(float(np.max(np.abs(old), initial=0.0)), 1e-300)
    assert float(np.max(np.abs(old - new), initial=0.0)) <= tol * scale


def _rod(n: int, gamma: float = 3.0, angle: float = 1.3) -> friction.RodOnFloor:
    return friction.RodOnFloor(PlanarRodEnergy(np.diff(mesh_nodes(n, 1.0)), gamma, angle,
                                               np.zeros(n)))


@needs_numba
@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("damping", [0.0, 0.05])
def test_kinematics_and_incremental_system_match_the_numpy_path(seed, damping):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(10, 41))
    rod = _rod(n, gamma=float(rng.uniform(0.5, 20.0)), angle=float(rng.uniform(0.3, 1.5)))
    theta = rod.energy.theta0 + np.cumsum(rng.normal(0.0, 0.15, n))
    theta[n // 2] = theta[n // 2 - 1] + 1e-4  # an element on the small-angle series of sinc
    R = rod.kinematics(theta)[0]
    clamp = np.array([0.0, 0.4])
    step = friction._Step(float(rng.uniform(1e-3, 5e-2)), clamp,
                          R[1:] + clamp + rng.normal(0.0, 0.01, (n, 2)),
                          rng.normal(0.0, 1.0, n), damping, R[-1] + clamp)
    for old, new in zip(*_both(lambda: rod.kinematics(theta)), strict=True):
        _close(old, new)
    for hessian in (True, False):
        old, new = _both(lambda h=hessian: friction.incremental_system(rod, step, theta, h))
        for a, b in zip(old, new, strict=True):
            if a is None:
                assert b is None
            else:
                _close(a, b)
    second = friction.incremental_system(rod, step, theta)[4]
    weights = rng.normal(0.0, 1.0, (n, 2))
    _close(*_both(lambda: rod.weighted_hessian(weights, second)))


_MU, _ETA = 0.1, 2.0
_BRIDSON = BridsonHarmonContact(1000.0 * 0.2**3 / 7.75e-5)  # k = 1000 N/m, the seed's strip


#: One Newton iteration of each kind the kernels compile: (rod, step, angles, last floor force,
#: target positions of a projection) -> its result.
STEPS = {
    "stick": lambda r, s, th, f, _: friction._solve_case(r, s, th, "stick", 0.0, _MU, _ETA, f),
    "slide+": lambda r, s, th, f, _: friction._solve_case(r, s, th, "slide", 1.0, _MU, _ETA, f),
    "slide-": lambda r, s, th, f, _: friction._solve_case(r, s, th, "slide", -1.0, _MU, _ETA, f),
    "viscous": lambda r, s, th, f, _: friction._solve_case(r, s, th, "viscous", 0.0, _MU, _ETA,
                                                           f),
    "free": lambda r, s, th, f, _: friction._solve_case(r, s, th, "free", 0.0, _MU, _ETA, f),
    "bridson penalty on": lambda r, s, th, f, _: _BRIDSON.penalty_step(r, s, th, True),
    "bridson penalty off": lambda r, s, th, f, _: _BRIDSON.penalty_step(r, s, th, False),
    "bridson impulse stuck": lambda r, s, th, f, tg: mass_projection(
        r, s, th, tg, float(s.tip_prev[0]), float(tg[-1, 1])),
    "bridson impulse given": lambda r, s, th, f, tg: mass_projection(
        r, s, th, tg, None, float(tg[-1, 1]), -0.3),
}


@needs_numba
@pytest.mark.parametrize("kind", list(STEPS))
def test_each_contact_step_newton_matches_the_numpy_path(kind):
    """One step of each built-in contact case and of each bridson-harmon solve from a rod at
    first contact, its clamp lowered and shaken."""
    n, gamma, angle = 16, 4.0, 1.4
    rng = np.random.default_rng(7)
    hanging = solve_planar_cantilever(1.0, 1.0, gamma / 9.80665, n, clamp_angle=-angle,
                                      mesh_grading=1.0, tol=1e-12)
    rod = _rod(n, gamma, angle)
    theta = hanging.theta[1:].copy()
    R = rod.kinematics(theta)[0]
    height = -float(R[-1, 1])
    start = np.array([0.0, height])
    dt = 0.02
    velocity = rng.normal(0.0, 0.05, (n, 2))
    step = friction._Step(dt, np.array([0.0, height - 0.003]), R[1:] + start + dt * velocity,
                          np.diff(np.concatenate(([angle], theta))) / rod.energy.h, 0.05,
                          R[-1] + start)
    f_start = np.array([-0.5, 2.0])
    target = None
    if kind.startswith("bridson impulse"):  # after the dynamics step, as solve_step does
        theta = _BRIDSON.penalty_step(rod, step, theta, True)[0]
        target = rod.kinematics(theta)[0][1:] + step.clamp

    def solve():
        try:
            return STEPS[kind](rod, step, theta, f_start, target)
        except ConvergenceError as exc:
            return str(exc)

    old, new = _both(solve)
    assert not isinstance(old, str), old  # the state is chosen so that every case converges
    assert not isinstance(new, str), new
    for a, b in zip(old, new, strict=True):
        _close(a, b, 1e-9)
    tip = new[2]
    if kind.startswith("bridson impulse"):  # the height is held; x too when stuck
        assert abs(tip[1] - target[-1, 1]) < 1e-8
        assert (abs(tip[0] - step.tip_prev[0]) < 1e-8) == kind.endswith("stuck")
        assert abs(new[1][0]) > 1e-3  # a friction impulse: the dynamics step moved the tip
    elif kind == "bridson penalty on":
        assert new[1] > 0.0 and tip[1] < 0.0  # the spring pushes a tip below the floor
    elif kind != "free" and kind != "bridson penalty off":
        assert abs(tip[1]) < 1e-8  # the tip is on the floor


#: A Newton iteration that cannot converge in two steps from a far start: (module whose
#: _MAX_NEWTON it reads, call on (rod, step, angles), the error it raises).
FAR_STARTS = {
    "stick": (friction, lambda r, s, th: friction._solve_case(r, s, th, "stick", 0.0, 0.3, 0.0,
                                                              np.zeros(2)),
              "friction rod: stick step did not converge in 2"),
    "bridson penalty": (bridson, lambda r, s, th: _BRIDSON.penalty_step(r, s, th, True),
                        "bridson-harmon: penalty step did not converge in 2"),
    "bridson impulse": (bridson, lambda r, s, th: mass_projection(
        r, s, th, r.kinematics(th)[0][1:] + s.clamp, float(s.tip_prev[0]) + 0.1, 0.2),
                        "bridson-harmon: friction impulse did not converge in 2"),
}


@needs_numba
@pytest.mark.parametrize("kind", list(FAR_STARTS))
def test_a_newton_that_cannot_converge_raises_on_both_paths(monkeypatch, kind):
    """Two Newton iterations are not enough from a far start: both paths raise."""
    module, call, message = FAR_STARTS[kind]
    monkeypatch.setattr(module, "_MAX_NEWTON", 2)
    rod = _rod(12)
    theta = np.full(12, 0.2)
    R = rod.kinematics(theta)[0]
    step = friction._Step(0.01, np.array([0.0, 0.5]), R[1:], np.zeros(12), 0.0,
                          R[-1] + [0.0, 0.5])
    for flag in (False, True):
        previous = kernels.set_enabled(flag)
        try:
            with pytest.raises(ConvergenceError, match=message):
                call(rod, step, theta)
        finally:
            kernels.set_enabled(previous)


def test_without_numba_the_numpy_path_runs():
    """numba is optional: with it unimportable the solvers run on their numpy path."""
    code = ("import sys; sys.modules['numba'] = None\n"
            "from solvers import _friction_kernels as k, friction as f\n"
            "from solvers.friction_bridson_harmon import BridsonHarmonContact\n"
            "from solvers.friction_projective import ProjectiveFrictionContact\n"
            "assert not k.AVAILABLE and not k.enabled() and not k.set_enabled(True)\n"
            "for law in ('coulomb', BridsonHarmonContact(100.0), ProjectiveFrictionContact(8)):\n"
            "    run = f.simulate_stick_slip(2.0, 1.4, 0.5, [0.01], law=law, n_elements=6,"
            " step_time=0.2, dt=0.05)\n"
            "    assert run.converged.all(), run.message\n")
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(root)})
    assert done.returncode == 0, done.stderr
