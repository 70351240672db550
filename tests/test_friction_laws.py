"""``bridson-harmon`` and ``projective-friction``: against the stuck elastica (an independent
Chebyshev collocation code), at the sliding onset, bad variants, non-convergence flagged."""

from __future__ import annotations

import numpy as np
import pytest

from physval_data.errors import PhysvalError, UnknownSolverError
from physval_data.protocols.stick_slip import grade as ss_grade
from physval_data.protocols.stick_slip.convergence import (
    stick_slip_cases,
    stick_slip_convergence_study,
)
from physval_data.protocols.stick_slip.reference import stick_slip_path
from physval_data.registry import registry
from solvers.friction import simulate_stick_slip
from solvers.friction_bridson_harmon import BridsonHarmonContact
from solvers.friction_projective import ProjectiveFrictionContact, coulomb_local_step

GAMMA = 3.5  # the seed's 0.25 mm PET strip, 0.2 m x 0.01 m
ANGLE = np.radians(85.0)
K_UNIT = 0.2**3 / 7.75e-5  # k [N/m] -> k L^3 / B of that strip
STEP_TIME = 3.37  # 0.9 s a loading step, in T = 0.267 s


def _run(law, mu, dy, dt, n=10):
    return simulate_stick_slip(GAMMA, ANGLE, mu, np.asarray(dy), law=law, n_elements=n,
                               step_time=STEP_TIME, dt=dt)


def test_bridson_harmon_holds_and_converges_to_the_stuck_reference_as_dt_shrinks():
    dy = [0.10]
    reference = stick_slip_path(GAMMA, ANGLE, 0.5, dy).Q_over_P
    law = BridsonHarmonContact(1000.0 * K_UNIT)
    errors = []
    for dt in (0.075, 0.01875):
        run = _run(law, 0.5, dy, dt, n=8)
        assert run.converged.all(), run.message
        # the clamped impulse resets a stuck tip exactly: no creep at any time step
        assert np.max(np.abs(run.slip)) < 1e-8
        errors.append(np.max(np.abs(run.Q_over_P - reference)))
    # the split (dynamics, then friction impulse) is off at the seed's 0.02 s step (0.1 at
    # this point) and approaches the reference as dt shrinks (0.011 at 5 ms)
    assert errors[0] > 0.03 and errors[1] < 0.3 * errors[0], errors
    assert errors[1] < 0.02  # about the bundled campaign's Q/P reading sd


def test_bridson_harmon_slides_at_the_reference_onset():
    mu = 0.15
    dy = np.array([0.14, 0.18])  # the Q/P error at 5 ms (~0.01) moves the onset by ~0.01 L
    reference = stick_slip_path(GAMMA, ANGLE, mu, dy)
    assert 0.16 < reference.onsets[0] < 0.17
    run = _run(BridsonHarmonContact(1000.0 * K_UNIT), mu, dy, 0.01875, n=8)
    assert run.converged.all(), run.message
    moved = np.abs(run.slip) > ss_grade.DRIFT_TOLERANCE
    np.testing.assert_array_equal(moved, dy > reference.onsets[0])
    # the impulse is clamped at mu times the normal one: the hold mean never exceeds mu (the
    # dynamic slip overshoots and re-sticks below it: 0.10 here, where coulomb ends at mu)
    assert abs(run.Q_over_P[-1]) <= mu + 1e-3


def test_projective_friction_converged_is_the_exact_coulomb_law():
    dy = [0.05, 0.10]
    reference = stick_slip_path(GAMMA, ANGLE, 0.5, dy).Q_over_P
    run = _run(ProjectiveFrictionContact(30), 0.5, dy, 0.075)
    exact = _run("coulomb", 0.5, dy, 0.075)
    assert run.converged.all(), run.message
    assert np.max(np.abs(run.slip)) < 1e-8
    # same rod, same step: the fixed point of the local/global iteration is the case solve's
    np.testing.assert_allclose(run.Q_over_P, exact.Q_over_P, atol=1e-6)
    np.testing.assert_allclose(run.Q_over_P, reference, atol=5e-4)  # n = 10 rod error


def test_projective_friction_slides_at_the_reference_onset():
    mu = 0.15
    dy = np.array([0.10, 0.14, 0.16, 0.17, 0.18])
    reference = stick_slip_path(GAMMA, ANGLE, mu, dy)
    run = _run(ProjectiveFrictionContact(30), mu, dy, 0.075)
    moved = np.abs(run.slip) > ss_grade.DRIFT_TOLERANCE
    np.testing.assert_array_equal(moved, dy > reference.onsets[0])
    assert abs(run.Q_over_P[-1]) == pytest.approx(mu, abs=5e-3)


def test_projective_friction_with_one_iteration_is_flagged_not_returned():
    cases = stick_slip_cases([0.05, 0.10])
    ds = registry().get("projective-friction").run("stick_slip", cases, iterations=1,
                                                   n_elements=8, duration=15.0)
    assert not ds["converged"].to_numpy().any()
    assert np.isnan(ds["Q_over_P"].to_numpy()).all()  # never a plausible-looking result
    assert "did not converge" in ds.attrs["convergence_messages"]


def test_bridson_harmon_at_the_seed_time_step_stops_and_flags_the_point():
    # at 0.02 s the chattering strip collapses onto the floor at dy/L = 0.2: the run stops there
    cases = stick_slip_cases()
    ds = registry().get("bridson-harmon").run("stick_slip", cases, time_step=0.02,
                                              n_elements=10, duration=15.0)
    converged = ds["converged"].to_numpy().astype(bool)
    assert not converged.all()
    assert np.isnan(ds["Q_over_P"].to_numpy()[~converged]).all()
    assert "touches the floor away from its tip" in ds.attrs["convergence_messages"]


def test_coulomb_local_step_cases():
    W = np.array([[2.0, 0.5], [0.5, 1.0]])
    free, case = coulomb_local_step(np.array([0.1, 0.2]), W, 0.5)
    assert case == "free" and not free.any()
    force, case = coulomb_local_step(np.array([0.01, -0.2]), W, 0.5)
    assert case == "stick"
    np.testing.assert_allclose(np.array([0.01, -0.2]) + W @ force, 0.0, atol=1e-14)
    force, case = coulomb_local_step(np.array([0.5, -0.2]), W, 0.3)
    assert case == "slide+" and force[0] == pytest.approx(-0.3 * force[1])
    u = np.array([0.5, -0.2]) + W @ force
    assert u[1] == pytest.approx(0.0, abs=1e-14) and u[0] > 0


def test_coulomb_local_step_with_two_solutions_keeps_take_off_or_stick_as_asked():
    """A coupled W where the free displacement leaves the floor and yet the stick force
    pushes (r_n > 0) inside the cone: both are Signorini–Coulomb solutions."""
    W = np.array([[1.0, 0.9], [0.9, 1.0]])
    free = np.array([1.0, 0.1])
    force, case = coulomb_local_step(free, W, 1.5)
    assert case == "free" and not force.any()
    force, case = coulomb_local_step(free, W, 1.5, stick_first=True)
    assert case == "stick" and force[1] > 0 and abs(force[0]) <= 1.5 * force[1]
    np.testing.assert_allclose(free + W @ force, 0.0, atol=1e-14)
    force, case = coulomb_local_step(free, W, 0.5, stick_first=True)  # stick outside the cone
    assert case == "free"


@pytest.mark.slow
def test_projective_friction_persistent_converges_as_coulomb_take_off_hops():
    """Against the stuck elastica (independent collocation code): the persistent choice is
    second order and equals coulomb; the default's first-contact hop moves the tip and
    keeps its error above the study's tolerance at every n (documented, not converged)."""
    solver, dy = registry().get("projective-friction"), (0.05, 0.15)
    persistent = stick_slip_convergence_study(solver, [5, 10], dy=dy,
                                              variant={"contact_choice": "persistent"})
    coulomb = stick_slip_convergence_study(registry().get("coulomb"), [5, 10], dy=dy)
    np.testing.assert_allclose(persistent["max_error"], coulomb["max_error"], rtol=1e-5)
    assert 1.5 < persistent["observed_order"].values[1] < 3.5
    assert persistent["max_tip_slip"].max() < 1e-9
    take_off = stick_slip_convergence_study(solver, [5, 10], dy=dy)
    assert (take_off["max_tip_slip"] > 1e-3).all()
    assert (take_off["max_error"] > persistent.attrs["tolerance"]).all()
    assert np.isnan(take_off.attrs["coarsest_passing"])


@pytest.mark.parametrize("name, key, value", [
    ("projective-friction", "iterations", -1), ("projective-friction", "iterations", 0),
    ("projective-friction", "contact_choice", "sticky"),
    ("bridson-harmon", "penalty_stiffness", 0.0), ("bridson-harmon", "time_step", -0.01),
    ("bridson-harmon", "n_elements", 0),
])
def test_variant_out_of_range_is_a_one_line_error_naming_it(name, key, value):
    solver = registry().get(name)
    with pytest.raises(UnknownSolverError) as caught:
        solver.run("stick_slip", stick_slip_cases([0.05]), **{key: value})
    message = str(caught.value)
    assert isinstance(caught.value, PhysvalError)
    assert key in message and name in message and "\n" not in message


def test_declarations():
    for name in ("bridson-harmon", "projective-friction"):
        solver = registry().get(name)
        assert solver.protocols == ("stick_slip",) and solver.info.time == "dynamic"
        assert solver.resolve_variant()  # defaults are in range


def test_convergence_study_of_coulomb_is_second_order_in_elements():
    study = stick_slip_convergence_study(registry().get("coulomb"), [5, 10],
                                         dy=(0.05, 0.15))
    assert study.attrs["protocol"] == "stick_slip"
    assert study["max_error"].values[1] < study["max_error"].values[0]
    assert 1.5 < study["observed_order"].values[1] < 3.5
