"""The computed_torque node in-process: parameter surface, inverse_dynamics service, hold and stale hold.

A fake arm (a publisher on joint_states) stands in for the driver; see test_computed_torque.py for
the closed loop with the real driver.
"""

import threading

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import JointState

from pa10_dynamics.dynamics import load_dynamics
from pa10_dynamics.nodes.computed_torque import SCHEMA, ComputedTorqueNode
from pa10_msgs_py import names
from pa10_msgs_py.conversions import fill_joint_state
from pa10_msgs_py.srv import InverseDynamics
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration

Q0 = np.array([0.0, np.pi / 4, 0, np.pi / 2, 0, np.pi / 4, 0])


def status_values(msg: DiagnosticStatus) -> dict:
    return {kv.key: kv.value for kv in msg.values}


def test_parameters_match_schema():
    with RosHarness() as ros:
        node = ros.add_node(ComputedTorqueNode(**ros.node_kwargs()))
        for p in SCHEMA:
            value = node.get_parameter(p.name).value
            expected = list(p.default) if isinstance(p.default, (list, tuple)) else p.default
            got = list(value) if hasattr(value, '__len__') and not isinstance(value, str) else value
            assert got == expected, p.name
        # read-only and range are enforced by rclpy from the schema's descriptors
        from rclpy.parameter import Parameter
        assert not node.set_parameters([Parameter('control_rate', value=100.0)])[0].successful
        assert not node.set_parameters([Parameter('law', value='magic')])[0].successful
        assert node.set_parameters([Parameter('law', value='pd_gravity')])[0].successful
        assert node.controller.law.value == 'pd_gravity'
        assert node.set_parameters([Parameter('natural_frequency', value=[10.0] * 7)])[0].successful
        np.testing.assert_allclose(node.controller.gains.kp, 100.0)


def test_inverse_dynamics_service():
    with RosHarness() as ros:
        ros.add_node(ComputedTorqueNode(**ros.node_kwargs()))
        client = ros.client(InverseDynamics, names.INVERSE_DYNAMICS)
        dyn = load_dynamics('thesis')
        qd, qdd = np.full(7, 0.3), np.full(7, -0.5)
        req = InverseDynamics.Request(position=Q0.tolist(), velocity=qd.tolist(), acceleration=qdd.tolist(),
                                      want_mass_matrix=True, want_gravity=True)
        res = ros.call(client, req)
        assert res.success and res.error_code == InverseDynamics.Response.OK
        np.testing.assert_allclose(res.effort, dyn.inverse_dynamics(Q0, qd, qdd), atol=1e-9)
        np.testing.assert_allclose(np.reshape(res.mass_matrix, (7, 7)), dyn.mass_matrix(Q0), atol=1e-9)
        np.testing.assert_allclose(res.gravity, dyn.gravity(Q0), atol=1e-9)
        # empty velocity and acceleration mean zeros; no mass matrix unless asked
        res = ros.call(client, InverseDynamics.Request(position=Q0.tolist()))
        assert res.success and len(res.mass_matrix) == 0
        np.testing.assert_allclose(res.effort, dyn.gravity(Q0), atol=1e-9)
        for bad, what in (([0.0] * 6, 'position'), ([0.0, np.nan] + [0.0] * 5, 'position')):
            res = ros.call(client, InverseDynamics.Request(position=bad))
            assert not res.success and res.error_code == InverseDynamics.Response.INVALID_INPUT
            assert what in res.message and len(res.effort) == 0
        res = ros.call(client, InverseDynamics.Request(position=Q0.tolist(), velocity=[1.0] * 3))
        assert res.error_code == InverseDynamics.Response.INVALID_INPUT and 'velocity' in res.message


def test_holds_with_gravity_then_stale_hold_and_invalid_states():
    with RosHarness() as ros:
        node = ros.add_node(ComputedTorqueNode(**ros.node_kwargs(),
                                               parameter_overrides=_overrides(state_timeout=0.1,
                                                                              request_driver_hold=False)))
        efforts = ros.collect(names.COMMAND_EFFORT, JointState, keep=50)
        status = ros.collect(names.COMPUTED_TORQUE_STATUS, DiagnosticStatus, keep=5)
        status.wait_for(lambda m: any(s.values and status_values(s)['status'] == 'NO_STATE' for s in m), 10.0)
        assert efforts.last is None  # no state yet: nothing commanded
        pub = ros.publisher(names.JOINT_STATES, JointState, names.STATE_QOS)
        ros.wait_for_subscribers(pub)
        msg = fill_joint_state(JointState(), Q0, np.zeros(7), np.zeros(7))
        g = load_dynamics().gravity(Q0)
        arm_on = threading.Event()
        done = threading.Event()

        def fake_arm():  # a 200 Hz joint_states stream while arm_on is set
            while not done.is_set():
                if arm_on.is_set():
                    msg.header.stamp = node.get_clock().now().to_msg()
                    pub.publish(msg)
                done.wait(0.005)

        thread = threading.Thread(target=fake_arm, daemon=True)
        thread.start()
        try:
            arm_on.set()
            # holding at the first state: the torque is the gravity torque there
            efforts.wait_for(lambda m: bool(m) and np.allclose(m[-1].effort, g, atol=1e-6), 10.0, 'gravity hold')
            assert list(efforts.last.name) == list(names.JOINT_NAMES)
            # stop the stream: stale hold, reported, still holding the arm up
            arm_on.clear()
            status.wait_for(lambda m: status_values(m[-1])['status'] == 'STALE_HOLD', 10.0, 'STALE_HOLD')
            np.testing.assert_allclose(efforts.last.effort, g, atol=1e-6)
            assert int(status_values(status.last)['stale_events']) >= 1
            assert status.last.level == DiagnosticStatus.ERROR
            # valid again: HOLDING; then an invalid message: a fault hold, counted
            arm_on.set()
            ros.wait_until(lambda: node.controller.status.name == 'HOLDING', 10.0, 'HOLDING')
            holds = node.controller.counters.fault_holds
            # the node takes the newest state only (best effort, depth 1): the stream stops and the
            # invalid message is re-sent until it has been taken
            arm_on.clear()
            bad = fill_joint_state(JointState(), [np.nan] * 7, np.zeros(7))

            def rejected() -> bool:
                pub.publish(bad)
                return node.controller.counters.states_rejected >= 1

            ros.wait_until(rejected, 10.0, 'a rejected state')
            assert node.controller.counters.fault_holds > holds
            assert node.controller.status.name == 'INVALID_HOLD'
        finally:
            done.set()
            thread.join(2.0)


def _overrides(**kw):
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in kw.items()]



def _trajectory(points, joint_names=names.JOINT_NAMES):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory(joint_names=list(joint_names))
    for t, q, v, a in points:
        sec, ns = divmod(int(round(t * 1e9)), 1_000_000_000)
        msg.points.append(JointTrajectoryPoint(positions=list(q), velocities=list(v), accelerations=list(a),
                                               time_from_start=Duration(sec=sec, nanosec=ns)))
    return msg


def test_reference_from_msg_reorders_and_validates():
    from pa10_dynamics.nodes.computed_torque import reference_from_msg
    from pa10_kinematics import load_model
    from pa10_msgs_py.conversions import MessageError

    m = load_model()
    lo, hi = m.q_min, m.q_max
    order = list(reversed(names.JOINT_NAMES))
    q1 = np.arange(7) * 0.1
    ref = reference_from_msg(_trajectory([(0.0, np.zeros(7), [], []), (1.0, q1, [], [])], order), 5.0, lo, hi)
    np.testing.assert_allclose(ref.sample(7.0)[0], q1[::-1])  # message order → joint order
    assert ref.start == 5.0
    cases = [
        (_trajectory([(0.0, np.zeros(7), [], [])], names.JOINT_NAMES[:6]), 'missing'),
        (_trajectory([], names.JOINT_NAMES), 'no points'),
        (_trajectory([(0.0, [np.nan] * 7, [], [])]), 'non-finite'),
        (_trajectory([(0.0, np.zeros(6), [], [])]), 'expected 7'),
        (_trajectory([(0.0, np.zeros(7), np.zeros(7), []), (1.0, q1, [], [])]), 'velocities given for some'),
        (_trajectory([(0.0, np.zeros(7), [], np.zeros(7))]), 'accelerations need velocities'),
        (_trajectory([(0.0, hi + 0.1, [], [])]), 'outside the limits'),
        (_trajectory([(0.0, np.zeros(7), [], []), (0.0, q1, [], [])]), 'strictly increasing'),
    ]
    for msg, what in cases:
        with pytest.raises(ValueError, match=what):
            reference_from_msg(msg, 0.0, lo, hi)
    with pytest.raises(MessageError, match='unknown joint'):
        reference_from_msg(_trajectory([(0.0, np.zeros(7), [], [])], ['x'] * 7), 0.0, lo, hi)
