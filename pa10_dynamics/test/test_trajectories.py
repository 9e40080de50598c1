"""Trajectories: the thesis's E4 trapezoid and ruckig point-to-point moves within the model's limits."""

import numpy as np
import pytest

from pa10_dynamics.trajectories import (
    E4_START_CONFIGURATIONS,
    e4_profile,
    finite_difference_check,
    point_to_point,
    trapezoid,
    trapezoid_duration,
)
from pa10_kinematics import load_model

RATE = 500.0  # [Hz]


@pytest.mark.parametrize('start', sorted(E4_START_CONFIGURATIONS))
def test_e4_profile(start):
    q0 = np.array(E4_START_CONFIGURATIONS[start])
    t, q, qd, qdd = e4_profile(q0, RATE)
    # 0.625 s acceleration (0.5 / 0.8), 1.375 s cruise, 0.625 s deceleration
    assert t[-1] == pytest.approx(2.625, abs=1e-12)
    assert np.allclose(np.diff(t)[:-1], 1 / RATE) and 0 < t[-1] - t[-2] <= 1 / RATE  # the end is a sample
    moving = [0, 1, 3, 4, 5, 6]
    np.testing.assert_allclose(q[-1, moving] - q0[moving], 1.0, atol=1e-12)
    np.testing.assert_array_equal(q[:, 2], 0.0)  # S3 locked
    np.testing.assert_array_equal(qd[:, 2], 0.0)
    assert np.abs(qd).max() == pytest.approx(0.5) and np.abs(qdd).max() == pytest.approx(0.8)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    mid = np.searchsorted(t, 1.3)
    np.testing.assert_allclose(qd[mid, moving], 0.5)
    assert finite_difference_check(e4_profile(q0, RATE)) < 1e-3  # trapezoid: qd is piecewise linear


def test_e4_rejects_unlocked_s3():
    with pytest.raises(ValueError, match='S3'):
        e4_profile([0, 0, 0.1, 0, 0, 0, 0])


def test_trapezoid_triangle_and_duration():
    assert trapezoid_duration(1.0, 0.5, 0.8) == pytest.approx(2.625)
    # too short to cruise: triangle with peak sqrt(d a)
    d = 0.1
    traj = trapezoid(np.zeros(7), [d] + [0] * 6, 0.5, 0.8, 1000.0)
    assert traj.duration == pytest.approx(2 * np.sqrt(d / 0.8), abs=1e-3)
    assert traj.qd[:, 0].max() < 0.5 and traj.q[-1, 0] == pytest.approx(d)
    # negative displacement
    neg = trapezoid(np.zeros(7), [-1.0] * 7, 0.5, 0.8, RATE)
    np.testing.assert_allclose(neg.q[-1], -1.0)
    assert neg.qd.max() <= 0


def test_point_to_point_respects_model_limits():
    m = load_model()
    q0 = m.ready_pose
    q1 = q0 + np.array([0.8, -0.4, 0.5, -0.6, 1.5, -1.0, 2.0])
    t, q, qd, qdd = point_to_point(q0, q1, RATE, m)
    np.testing.assert_allclose(q[0], q0, atol=1e-12)
    np.testing.assert_allclose(q[-1], q1, atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
    tol = 1e-9
    assert np.all(np.abs(qd) <= m.velocity_limits + tol)
    assert np.all(np.abs(qdd) <= m.acceleration_limits + tol)
    jerk = np.diff(qdd, axis=0) / np.diff(t)[:, None]
    assert np.all(np.abs(jerk) <= m.jerk_limits * (1 + 1e-6))
    # time-synchronised and at least one joint limited by its constraints
    assert np.max(np.abs(qd) / m.velocity_limits) > 0.5
    assert finite_difference_check(point_to_point(q0, q1, RATE, m)) < 1e-3


def test_point_to_point_custom_limits_and_errors():
    m = load_model()
    slow = point_to_point(m.ready_pose, m.ready_pose + 0.2, RATE, m, velocity_limits=0.1)
    assert np.abs(slow.qd).max() <= 0.1 + 1e-9
    with pytest.raises(ValueError, match='outside the position limits'):
        point_to_point(m.ready_pose, m.q_max + 0.1, RATE, m)
    with pytest.raises(ValueError, match='q_goal'):
        point_to_point(m.ready_pose, [np.nan] * 7, RATE, m)
    with pytest.raises(ValueError, match='rate'):
        point_to_point(m.ready_pose, m.ready_pose, 0.0, m)
    with pytest.raises(ValueError, match='jerk_limits'):
        point_to_point(m.ready_pose, m.ready_pose + 0.1, RATE, m, jerk_limits=-1.0)
