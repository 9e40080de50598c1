"""A simulated PA10 in effort mode that runs in lock-step with a torque controller over ROS.

For tests and experiments (not a driver): :class:`LockstepArm` keeps its own clock. It publishes
``joint_states`` stamped with simulated time, waits for the ``command/effort`` whose stamp is exactly
that state's (the ``computed_torque`` node stamps each command with the state it used), integrates
one cycle with that torque (pinocchio ABA on :func:`pa10_kinematics.urdf.pinocchio_model`, RK4,
4 substeps, no joint limits, no friction), and repeats. The closed loop is then deterministic whatever
the load of the machine. Units: rad, rad/s, N·m; simulated time in ns.
"""

from __future__ import annotations

import threading

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from pa10_kinematics.urdf import pinocchio_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import fill_joint_state, joint_field, ns_to_time, time_to_ns

CYCLE_NS = 2_000_000  # 2 ms cycle (500 Hz)
T0_NS = 100_000_000_000  # the simulated clock starts at 100 s


class LockstepArm(Node):
    """A simulated PA10 in effort mode that advances one cycle per received command.

    Args:
        model: The plant's :class:`pa10_kinematics.Pa10Model`.
        q0: ``(7,)`` initial joint angles [rad] (at rest).
        cycle_ns: Simulated cycle [ns]. t0_ns: Simulated start time [ns].

    Attributes:
        log: ``(t_ns, q)`` of every published state. t_ns: Current simulated time [ns].
        max_effort: ``(7,)`` largest |τ| applied [N·m].
    """

    def __init__(self, model, q0, cycle_ns: int = CYCLE_NS, t0_ns: int = T0_NS, **kwargs) -> None:
        super().__init__('lockstep_arm', **kwargs)
        import pinocchio as pin

        self._aba = pin.aba
        self.cycle_ns = int(cycle_ns)
        self.pm = pinocchio_model(model)
        self.data = self.pm.createData()
        self.q, self.qd = np.array(q0, dtype=float), np.zeros(7)
        self.t_ns = int(t0_ns)
        self.log: list[tuple[int, np.ndarray]] = []
        self.max_effort = np.zeros(7)
        self._cond = threading.Condition()
        self._tau: np.ndarray | None = None
        self._stop = threading.Event()
        self.pub = self.create_publisher(JointState, names.JOINT_STATES, names.STATE_QOS)
        self.create_subscription(JointState, names.COMMAND_EFFORT, self._on_effort, names.COMMAND_QOS)
        self.thread = threading.Thread(target=self._run, name='lockstep-arm', daemon=True)

    def start(self) -> None:
        """Start stepping (publishes the first state)."""
        self.thread.start()

    def now_ns(self) -> int:
        """Current simulated time [ns]."""
        with self._cond:
            return self.t_ns

    def _on_effort(self, msg: JointState) -> None:
        try:
            idx, tau = joint_field(msg, 'effort', require_all=True)
        except ValueError:
            return
        with self._cond:
            if time_to_ns(msg.header.stamp) == self.t_ns:
                self._tau = np.empty(7)
                self._tau[idx] = tau
                self._cond.notify_all()

    def _publish(self) -> None:
        msg = fill_joint_state(JointState(), self.q, self.qd, np.zeros(7))
        msg.header.stamp = ns_to_time(self.t_ns)
        self.pub.publish(msg)

    def _fd(self, q, qd, tau):
        return self._aba(self.pm, self.data, q, qd, tau)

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
            h = self.cycle_ns * 1e-9 / 4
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
                self.t_ns += self.cycle_ns

    def stop(self) -> None:
        """Stop stepping and join the thread."""
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self.thread.join(5.0)
