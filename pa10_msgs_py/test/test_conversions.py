"""Message ↔ numpy conversions: round trips and the errors bad messages get."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Pose
from sensor_msgs.msg import JointState

from pa10_msgs_py import names
from pa10_msgs_py.conversions import (
    MessageError,
    duration_to_sec,
    fill_joint_state,
    joint_field,
    joint_state_arrays,
    matrix_to_pose,
    matrix_to_quaternion,
    ns_to_time,
    pose_to_matrix,
    quaternion_to_matrix,
    sec_to_duration,
    time_to_ns,
)

RNG = np.random.default_rng(3)


def random_rotation():
    q = RNG.normal(size=4)
    q /= np.linalg.norm(q)
    return quaternion_to_matrix(*q)


def test_quaternion_round_trip_covers_all_branches():
    for _ in range(500):
        R = random_rotation()
        q = matrix_to_quaternion(R)
        assert q[3] >= 0 and math.isclose(sum(v * v for v in q), 1.0, abs_tol=1e-12)
        np.testing.assert_allclose(quaternion_to_matrix(*q), R, atol=1e-12)
    for R in (np.diag([1, -1, -1.0]), np.diag([-1, 1, -1.0]), np.diag([-1, -1, 1.0])):  # 180° turns
        np.testing.assert_allclose(quaternion_to_matrix(*matrix_to_quaternion(R)), R, atol=1e-12)


def test_pose_round_trip():
    T = np.eye(4)
    T[:3, :3] = random_rotation()
    T[:3, 3] = [0.6, -0.1, 0.4]
    np.testing.assert_allclose(pose_to_matrix(matrix_to_pose(T)), T, atol=1e-12)


@pytest.mark.parametrize('quat, match', [((0, 0, 0, 0), 'not unit'), ((0, 0, 0, 2), 'not unit'),
                                         ((float('nan'), 0, 0, 1), 'non-finite')])
def test_bad_pose_is_refused(quat, match):
    p = Pose()
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = quat
    with pytest.raises(MessageError, match=match):
        pose_to_matrix(p)


def test_joint_state_by_name_in_any_order():
    msg = JointState(name=list(reversed(names.JOINT_NAMES)), position=[7.0, 6, 5, 4, 3, 2, 1])
    q, qd, tau = joint_state_arrays(msg)
    np.testing.assert_array_equal(q, [1, 2, 3, 4, 5, 6, 7])
    np.testing.assert_array_equal(qd, 0)
    idx, v = joint_field(JointState(name=['pa10_e1'], velocity=[0.5]), 'velocity')
    assert idx.tolist() == [3] and v.tolist() == [0.5]


@pytest.mark.parametrize('msg, match', [
    (JointState(name=['pa10_s1', 'elbow'], position=[0.0, 0.0]), 'unknown joint name'),
    (JointState(name=['pa10_s1', 'pa10_s1'], position=[0.0, 0.0]), 'repeated'),
    (JointState(name=['pa10_s1', 'pa10_s2'], position=[0.0]), '2 joint names but 1 values'),
    (JointState(name=['pa10_s1'], position=[float('nan')]), 'non-finite'),
    (JointState(name=[], position=[0.0] * 6), 'expected 7 values'),
])
def test_bad_joint_states_are_refused(msg, match):
    with pytest.raises(MessageError, match=match):
        joint_field(msg, 'position')


def test_partial_joint_state_refused_when_all_required():
    with pytest.raises(MessageError, match='missing joints'):
        joint_state_arrays(JointState(name=['pa10_s1'], position=[0.0]))


def test_fill_and_time_helpers():
    msg = fill_joint_state(JointState(), position=np.arange(7.0))
    assert msg.name == list(names.JOINT_NAMES) and msg.position[6] == 6.0
    assert time_to_ns(ns_to_time(1_234_567_890_123)) == 1_234_567_890_123
    assert duration_to_sec(sec_to_duration(2.625)) == pytest.approx(2.625)
