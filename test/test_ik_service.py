"""Integration tests of the ik_service node: a real process over real DDS (launch-free).

The node is started as ``ros2 run pa10_kinematics ik_service`` would start it, through
``RosHarness.run``; the test calls ``solve_ik`` and publishes ``joint_states``. Tolerances: joint
values 1e-9 rad, poses 1e-9 m (float64 end to end; quaternions add ~1e-15).
"""

import math

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from pa10_kinematics import (
    IKCode,
    arm_angle,
    configuration_index,
    feasible_arm_angles,
    fk,
    global_configuration,
    jacobian,
    load_model,
    manipulability,
    max_margin_arm_angle,
)
from pa10_kinematics.model import pose_matrix
from pa10_msgs_py import names
from pa10_msgs_py.conversions import fill_joint_state, matrix_to_pose, pose_to_matrix
from pa10_msgs_py.msg import KinematicState
from pa10_msgs_py.srv import SolveIK
from pa10_msgs_py.testing import RosHarness, WaitTimeout

pytestmark = pytest.mark.integration

Q0 = np.array([0.3, 0.6, -0.4, 1.2, 0.5, -0.9, 0.7])


def request(T=None, mode=SolveIK.Request.FIXED, psi=0.0, configuration=-1, seed=(), pose=None):
    r = SolveIK.Request()
    r.target = pose if pose is not None else matrix_to_pose(T)
    r.arm_angle = float(psi)
    r.arm_angle_mode = mode
    r.configuration = configuration
    r.seed = [float(v) for v in seed]
    return r


def wait_until_serving(ros, cli, attempts=5):
    """Wait for the service and for a first answer.

    ``wait_for_service`` only proves that the server's request reader matched ours; under load its
    response writer may not have matched our response reader yet, and Fast DDS then drops that
    first response. So the first (harmless) request is retried with a bound.
    """
    ros.wait_for_service(cli, timeout=20.0)
    for _ in range(attempts):
        try:
            return ros.call(cli, request(np.eye(4)), timeout=3.0)
        except WaitTimeout:
            continue
    raise WaitTimeout(f'solve_ik gave no answer to {attempts} requests')


def test_codes_equal_the_service_constants():
    R = SolveIK.Response
    assert [R.OK, R.UNREACHABLE, R.JOINT_LIMITS, R.SINGULAR, R.INVALID_INPUT] == [int(c) for c in IKCode]


def test_solve_ik_modes_and_every_error_code():
    with RosHarness() as ros:
        ros.run('pa10_kinematics', 'ik_service')
        cli = ros.client(SolveIK, names.SOLVE_IK)
        wait_until_serving(ros, cli)
        T = fk(Q0)
        psi0, gc0 = arm_angle(Q0), global_configuration(Q0)

        r = ros.call(cli, request(T, psi=psi0, configuration=configuration_index(gc0), seed=Q0))
        assert r.success and r.error_code == SolveIK.Response.OK, r.message
        np.testing.assert_allclose(r.positions, Q0, atol=1e-9)
        assert r.arm_angle == pytest.approx(psi0) and r.configuration == configuration_index(gc0)
        iv = np.reshape(r.feasible_arm_angles, (-1, 2))
        np.testing.assert_allclose(iv, feasible_arm_angles(T, gc0), atol=1e-12)
        assert any(a <= psi0 <= b for a, b in iv)

        # any configuration, arm angle of the seed: the seed itself comes back
        seed = Q0 + 0.01
        r = ros.call(cli, request(T, SolveIK.Request.NEAREST_TO_SEED, configuration=-1, seed=seed))
        assert r.success, r.message
        assert r.configuration == configuration_index(gc0)
        np.testing.assert_allclose(fk(np.array(r.positions)), T, atol=1e-9)
        assert r.arm_angle == pytest.approx(arm_angle(seed), abs=1e-9)

        # max limit margin for configuration 0
        r = ros.call(cli, request(T, SolveIK.Request.MAX_LIMIT_MARGIN, configuration=0))
        assert r.success, r.message
        assert r.arm_angle == pytest.approx(max_margin_arm_angle(T, (1, 1, 1))[0], abs=1e-9)
        np.testing.assert_allclose(fk(np.array(r.positions)), T, atol=1e-9)

        # failures: every code, a message, no positions
        far = np.eye(4)
        far[:3, 3] = [3.0, 0.0, 0.5]
        over = Q0.copy()
        over[3] = math.radians(150.0)  # E1 beyond 137 deg for every arm angle
        cases = [
            (request(far), SolveIK.Response.UNREACHABLE),
            (request(fk(over), configuration=0), SolveIK.Response.JOINT_LIMITS),
            (request(fk(over), SolveIK.Request.MAX_LIMIT_MARGIN), SolveIK.Response.JOINT_LIMITS),
            (request(fk(np.zeros(7))), SolveIK.Response.SINGULAR),
        ]
        zero_q = matrix_to_pose(T)
        zero_q.orientation.x = zero_q.orientation.y = zero_q.orientation.z = zero_q.orientation.w = 0.0
        long_q = matrix_to_pose(T)
        long_q.orientation.w *= 2.0
        nan_p = matrix_to_pose(T)
        nan_p.position.y = float('nan')
        for bad in (request(pose=zero_q), request(pose=long_q), request(pose=nan_p),
                    request(T, seed=np.zeros(6)), request(T, seed=[0, 0, float('nan'), 0, 0, 0, 0]),
                    request(T, configuration=8), request(T, configuration=-2), request(T, mode=7),
                    request(T, psi=float('nan')), request(T, SolveIK.Request.NEAREST_TO_SEED)):
            cases.append((bad, SolveIK.Response.INVALID_INPUT))
        for req, code in cases:
            r = ros.call(cli, req)
            assert not r.success and r.error_code == code, (code, r.error_code, r.message)
            assert r.message and list(r.positions) == []
        # still serving after all of that
        r = ros.call(cli, request(T, psi=psi0, configuration=configuration_index(gc0), seed=Q0))
        assert r.success


def test_kinematic_state_from_joint_states():
    with RosHarness() as ros:
        ros.run('pa10_kinematics', 'ik_service', parameters={'near_elbow_threshold': 0.1})
        states = ros.collect(names.KINEMATIC_STATE, KinematicState)
        pub = ros.publisher(names.JOINT_STATES, JointState, names.STATE_QOS)
        ros.wait_for_subscribers(pub, timeout=20.0)
        ros.wait_for_publishers(names.KINEMATIC_STATE, timeout=20.0)

        def send(q, stamp_sec):
            msg = fill_joint_state(JointState(), position=q)
            msg.header.stamp.sec = stamp_sec
            pub.publish(msg)
            return states.wait_for_message(lambda m: m.header.stamp.sec == stamp_sec, timeout=10.0)

        m = send(Q0, 1)
        np.testing.assert_allclose(m.positions, Q0)
        assert m.header.frame_id == names.BASE_FRAME
        np.testing.assert_allclose(pose_to_matrix(m.flange_pose), fk(Q0), atol=1e-9)
        assert m.arm_angle_valid and m.arm_angle == pytest.approx(arm_angle(Q0), abs=1e-12)
        assert m.configuration == configuration_index(global_configuration(Q0))
        J = jacobian(Q0)
        sv = np.linalg.svd(J, compute_uv=False)
        assert m.manipulability == pytest.approx(manipulability(J), rel=1e-9)
        assert m.condition_number == pytest.approx(sv[0] / sv[-1], rel=1e-9)
        assert m.min_singular_value == pytest.approx(sv[-1], rel=1e-9)
        assert not (m.near_elbow_singularity or m.near_wrist_singularity or m.near_shoulder_singularity)

        near = Q0.copy()
        near[3] = 0.08  # |sin q4| < 0.1 (the threshold set above)
        near[5] = 0.02
        m = send(near, 2)
        assert m.near_elbow_singularity and m.near_wrist_singularity and not m.near_shoulder_singularity

        m = send(np.zeros(7), 3)  # home: stretched, wrist on the S1 axis, rank 3
        assert not m.arm_angle_valid and math.isnan(m.arm_angle)
        assert m.near_shoulder_singularity and m.min_singular_value < 1e-9
        assert math.isinf(m.condition_number) or m.condition_number > 1e9

        bad = JointState(name=['pa10_s1', 'nope'], position=[0.0, 0.0])
        pub.publish(bad)
        m = send(Q0, 4)  # a malformed message is dropped, the node keeps going
        assert m.configuration == configuration_index(global_configuration(Q0))


def test_model_preset_length_override_and_tool_offset_parameters():
    model = load_model('pa10_choreonoid', d_ew=0.49)
    tool = pose_matrix([0.0, 0.02, 0.1], [0.0, 0.0, math.sin(0.25), math.cos(0.25)])
    params = {'model_preset': 'pa10_choreonoid', 'd_ew': 0.49, 'tool_xyz': [0.0, 0.02, 0.1],
              'tool_quat_xyzw': [0.0, 0.0, math.sin(0.25), math.cos(0.25)]}
    with RosHarness() as ros:
        ros.run('pa10_kinematics', 'ik_service', parameters=params)
        cli = ros.client(SolveIK, names.SOLVE_IK)
        wait_until_serving(ros, cli)
        T_tcp = fk(Q0, model) @ tool
        gc = global_configuration(Q0)
        r = ros.call(cli, request(T_tcp, psi=arm_angle(Q0, model), configuration=configuration_index(gc), seed=Q0))
        assert r.success, r.message
        np.testing.assert_allclose(r.positions, Q0, atol=1e-9)
        # the default model would give another answer for the same target
        r0 = ros.call(cli, request(fk(Q0), psi=arm_angle(Q0), configuration=configuration_index(gc), seed=Q0))
        assert not r0.success or np.abs(np.array(r0.positions) - Q0).max() > 1e-3


def test_parameter_surface_matches_the_schema():
    """In-process: every schema row is declared with its default, range and read-only flag."""
    from rclpy.parameter import Parameter

    from pa10_kinematics.nodes.ik_service import SCHEMA, IKServiceNode

    with RosHarness() as ros:
        node = ros.add_node(IKServiceNode(parameter_overrides=[Parameter('near_wrist_threshold', value=0.2)],
                                          **ros.node_kwargs()))
        for p in SCHEMA:
            assert node.has_parameter(p.name), p.name
            d = node.describe_parameter(p.name)
            assert d.read_only == p.read_only, p.name
            if p.name != 'near_wrist_threshold':
                v = node.get_parameter(p.name).value
                assert (list(v) if isinstance(p.default, list) else v) == p.default, p.name
        assert node.get_parameter('near_wrist_threshold').value == 0.2
        assert not node.set_parameters([Parameter('model_preset', value='pa10_choreonoid')])[0].successful
        assert not node.set_parameters([Parameter('near_elbow_threshold', value=5.0)])[0].successful
        assert node.set_parameters([Parameter('near_elbow_threshold', value=0.2)])[0].successful
        assert node.get_parameter('near_elbow_threshold').value == 0.2
