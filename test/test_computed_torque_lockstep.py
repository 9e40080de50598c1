"""The computed_torque node (a process) against an in-test effort-mode arm that runs in lock-step.

The arm (:class:`pa10_dynamics.nodes.lockstep_arm.LockstepArm`: pinocchio ABA on
:func:`pa10_kinematics.urdf.pinocchio_model`, RK4) keeps its own clock: it publishes ``joint_states``
stamped with simulated time, waits for the ``command/effort`` computed from exactly that state (the
node stamps each command with the state it used), integrates one 2 ms cycle with it, and repeats.
The loop is therefore deterministic whatever the load of the machine, and the issue's tracking
target (1e-3 rad, nominal model) is asserted strictly. It also checks that the node follows the
clock of its measurements (references are stamped in simulated time).
test_computed_torque.py runs the same move on the real driver in real time.
"""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from trajectory_msgs.msg import JointTrajectory

from pa10_dynamics.control import Reference
from pa10_dynamics.nodes.lockstep_arm import LockstepArm
from pa10_dynamics.trajectories import point_to_point
from pa10_kinematics import load_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import ns_to_time
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration

TRACKING_TARGET = 1e-3  # [rad] (issue 5)


def test_tracks_in_lockstep_with_simulated_time():
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint

    model = load_model()
    q0 = model.ready_pose
    traj = point_to_point(q0, q0 + np.array([0.25, -0.2, 0.3, 0.3, 0.5, -0.4, 0.6]), 500.0, model)
    with RosHarness() as ros:
        status = ros.collect(names.COMPUTED_TORQUE_STATUS, DiagnosticStatus, keep=3)
        # the lock-step arm applies each torque at its state's time: no delay to predict over
        ros.run('pa10_dynamics', 'computed_torque', parameters={'state_timeout': 5.0, 'request_driver_hold': False,
                                                                'prediction_horizon': 0.0})
        arm = ros.add_node(LockstepArm(model, q0, **ros.node_kwargs()))
        ros.wait_for_subscribers(arm.pub, 1, 30.0)
        arm.start()
        try:
            status.wait_for(lambda m: bool(m) and {kv.key: kv.value for kv in m[-1].values}['status'] == 'HOLDING',
                            30.0, 'the node holding')
            pub = ros.publisher(names.COMPUTED_TORQUE_REFERENCE, JointTrajectory, names.TRAJECTORY_QOS)
            ros.wait_for_subscribers(pub, 1, 20.0)
            start_ns = arm.now_ns() + 100_000_000  # 0.1 s of simulated time from now
            msg = JointTrajectory(joint_names=list(names.JOINT_NAMES))
            msg.header.stamp = ns_to_time(start_ns)
            for t, q, v, a in zip(traj.t, traj.q, traj.qd, traj.qdd):
                msg.points.append(JointTrajectoryPoint(
                    positions=q.tolist(), velocities=v.tolist(), accelerations=a.tolist(),
                    time_from_start=Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))
            pub.publish(msg)
            end_ns = start_ns + int((traj.duration + 0.3) * 1e9)
            ros.wait_until(lambda: arm.now_ns() > end_ns or not arm.thread.is_alive(), 120.0, 'the end of the move')
        finally:
            arm.stop()
    t = np.array([s for s, _ in arm.log]) * 1e-9 - start_ns * 1e-9
    q = np.array([x for _, x in arm.log])
    window = (t >= 0.0) & (t <= traj.duration + 0.3)
    assert window.sum() >= int((traj.duration + 0.3) * 500) - 1  # every cycle, none skipped
    ref = Reference(traj.t, traj.q, traj.qd, traj.qdd)
    err = np.abs(np.array([ref.sample(tt)[0] for tt in t[window]]) - q[window])
    print(f'lock-step tracking: max error per joint [rad] {err.max(axis=0)}')
    assert err.max() < TRACKING_TARGET, f'max error per joint [rad]: {err.max(axis=0)}'
    np.testing.assert_allclose(q[window][-1], traj.q[-1], atol=TRACKING_TARGET)
    assert np.abs(q[window][-1] - q0).max() > 0.5
    assert np.all(arm.max_effort <= model.effort_limits + 1e-9)
