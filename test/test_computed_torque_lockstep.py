"""The computed_torque node (a process) against an in-test effort-mode arm that runs in lock-step.

The arm (pinocchio ABA on :func:`pa10_kinematics.urdf.pinocchio_model`, RK4) keeps its own clock:
it publishes ``joint_states`` stamped with simulated time, waits for the ``command/effort`` computed
from exactly that state (the node stamps each command with the state it used), integrates one 2 ms
cycle with it, and repeats. The loop is therefore deterministic whatever the load of the machine,
and the issue's tracking target (1e-3 rad, nominal model) is asserted strictly. It also checks that
the node follows the clock of its measurements (references are stamped in simulated time).
test_computed_torque.py runs the same move on the real driver in real time.
"""

import threading

import numpy as np
import pinocchio as pin
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from pa10_dynamics.control import Reference
from pa10_dynamics.trajectories import point_to_point
from pa10_kinematics import load_model
from pa10_kinematics.urdf import pinocchio_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import fill_joint_state, joint_field, ns_to_time, time_to_ns
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration

TRACKING_TARGET = 1e-3  # [rad] (issue 5)
CYCLE_NS = 2_000_000  # 2 ms cycle (500 Hz)
T0_NS = 100_000_000_000  # the simulated clock starts at 100 s


class LockstepArm(Node):
    """A simulated PA10 in effort mode that advances one cycle per received command."""

    def __init__(self, model, q0, **kwargs) -> None:
        super().__init__('lockstep_arm', **kwargs)
        self.pm = pinocchio_model(model)
        self.data = self.pm.createData()
        self.q, self.qd = np.array(q0, dtype=float), np.zeros(7)
        self.t_ns = T0_NS
        self.log: list[tuple[int, np.ndarray]] = []
        self.max_effort = np.zeros(7)
        self._cond = threading.Condition()
        self._tau: np.ndarray | None = None
        self._stop = threading.Event()
        self.error: str = ''
        self.pub = self.create_publisher(JointState, names.JOINT_STATES, names.STATE_QOS)
        self.create_subscription(JointState, names.COMMAND_EFFORT, self._on_effort, names.COMMAND_QOS)
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _on_effort(self, msg: JointState) -> None:
        with self._cond:
            if time_to_ns(msg.header.stamp) == self.t_ns:
                idx, tau = joint_field(msg, 'effort', require_all=True)
                self._tau = np.empty(7)
                self._tau[idx] = tau
                self._cond.notify_all()

    def _publish(self) -> None:
        msg = fill_joint_state(JointState(), self.q, self.qd, np.zeros(7))
        msg.header.stamp = ns_to_time(self.t_ns)
        self.pub.publish(msg)

    def _fd(self, q, qd, tau):
        return pin.aba(self.pm, self.data, q, qd, tau)

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._cond:
                self._tau = None
            self.log.append((self.t_ns, self.q.copy()))
            self._publish()
            with self._cond:
                # republish while waiting: the node may have missed the state (best effort is allowed)
                while self._tau is None and not self._stop.is_set():
                    if not self._cond.wait(0.05):
                        self._publish()
                tau = self._tau
            if tau is None:
                return
            self.max_effort = np.maximum(self.max_effort, np.abs(tau))
            h = CYCLE_NS * 1e-9 / 4
            for _ in range(4):  # classical RK4 on (q, q̇), torque held over the cycle
                q, v = self.q, self.qd
                a1 = self._fd(q, v, tau)
                v2 = v + 0.5 * h * a1
                a2 = self._fd(q + 0.5 * h * v, v2, tau)
                v3 = v + 0.5 * h * a2
                a3 = self._fd(q + 0.5 * h * v2, v3, tau)
                v4 = v + h * a3
                a4 = self._fd(q + h * v3, v4, tau)
                self.q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
                self.qd = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            with self._cond:
                self.t_ns += CYCLE_NS

    def stop(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self.thread.join(5.0)


def test_tracks_in_lockstep_with_simulated_time():
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint

    model = load_model()
    q0 = model.ready_pose
    traj = point_to_point(q0, q0 + np.array([0.25, -0.2, 0.3, 0.3, 0.5, -0.4, 0.6]), 500.0, model)
    with RosHarness() as ros:
        status = ros.collect(names.COMPUTED_TORQUE_STATUS, DiagnosticStatus, keep=3)
        ros.run('pa10_dynamics', 'computed_torque', parameters={'state_timeout': 5.0, 'request_driver_hold': False})
        arm = ros.add_node(LockstepArm(model, q0, **ros.node_kwargs()))
        ros.wait_for_subscribers(arm.pub, 1, 30.0)
        arm.thread.start()
        try:
            status.wait_for(lambda m: bool(m) and {kv.key: kv.value for kv in m[-1].values}['status'] == 'HOLDING',
                            30.0, 'the node holding')
            pub = ros.publisher(names.COMPUTED_TORQUE_REFERENCE, JointTrajectory, names.TRAJECTORY_QOS)
            ros.wait_for_subscribers(pub, 1, 20.0)
            with arm._cond:
                start_ns = arm.t_ns + 100_000_000  # 0.1 s of simulated time from now
            msg = JointTrajectory(joint_names=list(names.JOINT_NAMES))
            msg.header.stamp = ns_to_time(start_ns)
            for t, q, v, a in zip(traj.t, traj.q, traj.qd, traj.qdd):
                msg.points.append(JointTrajectoryPoint(
                    positions=q.tolist(), velocities=v.tolist(), accelerations=a.tolist(),
                    time_from_start=Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))
            pub.publish(msg)
            end_ns = start_ns + int((traj.duration + 0.3) * 1e9)
            ros.wait_until(lambda: arm.t_ns > end_ns or not arm.thread.is_alive(), 120.0, 'the end of the move')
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
