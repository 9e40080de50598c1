"""The ``computed_torque`` node: joint-space torque control of the PA10 through the driver's effort mode.

Interfaces (names from :mod:`pa10_msgs_py.names`, relative to the node's namespace):

* subscribes ``joint_states`` (``sensor_msgs/JointState``; all seven joints with positions and
  velocities) and ``computed_torque/reference`` (``trajectory_msgs/JointTrajectory``: all seven
  joints in any order; ``time_from_start`` strictly increasing; velocities and accelerations for
  every point or for none; ``header.stamp`` zero = start on receipt). References are evaluated at the
  stamps of the joint states, so the node follows the clock of its measurements (the driver's wall
  clock, or a simulation's clock; "on receipt" means at the newest state's stamp). Points are
  interpolated by quintic (with accelerations) or cubic Hermite polynomials. A new reference that does not start
  where the current reference is at the switch time is blended in over ``blend_time``.
* publishes ``command/effort`` (``sensor_msgs/JointState``, efforts [N·m], every control cycle;
  ``header.stamp`` = the stamp of the joint state the torque was computed from) and
  ``computed_torque/status`` (``diagnostic_msgs/DiagnosticStatus`` at ``status_rate``: status,
  counters, loop and compute-time statistics).
* serves ``inverse_dynamics`` (``pa10_msgs_py/srv/InverseDynamics``): torques, and on request the
  mass matrix and gravity vector; ``INVALID_INPUT`` for bad arrays.
* calls the driver's ``set_mode`` (HOLD) when it enters a fault hold (see below).

Control loop. Callbacks only parse and store the newest state and reference; a control cycle
feeds them to the ROS-free :class:`pa10_dynamics.control.ComputedTorqueController`, publishes its
torque and keeps statistics. By default (``loop`` = state) a cycle runs as each ``joint_states``
message arrives, so the torque goes out one DDS hop after the measurement and reaches the driver
before its next cycle (a watchdog timer runs a cycle when no state came for two periods, for the
stale hold). The alternatives run cycles on their own clock, a dedicated thread with absolute
deadlines or an executor timer, and so add up to one period of sampling delay and beat against
the driver's cycle (``bench/bench_dynamics.py`` compares the three).

Safe hold. A stale ``joint_states`` stream (nothing valid for ``state_timeout``) or an invalid
message (NaN, wrong size, unknown names) drops the reference and commands PD plus gravity about the
last good position evaluated at the last good state with zero velocity: that keeps the arm up
(zero effort in effort mode would let it fall). As only the driver has fresh measurements, the node
also asks it to HOLD (its own position hold), once per fault. Valid states end the fault; the node
then holds that position with feedback until a new reference arrives (it never resumes the old
one, which would jump). Each fault is logged, counted and shown in the status.

Parameters: see :data:`SCHEMA` (``python -m pa10_dynamics.nodes.computed_torque --params-md``).
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from pa10_dynamics.control import (
    STATUS_MESSAGES,
    ComputedTorqueController,
    ControlLaw,
    Gains,
    LoopStats,
    Reference,
    Status,
)
from pa10_dynamics.dynamics import IMPLEMENTATIONS, load_dynamics
from pa10_kinematics.model import available_presets
from pa10_msgs_py import names
from pa10_msgs_py.conversions import (
    MessageError,
    duration_to_sec,
    finite_vector,
    joint_indices,
    joint_state_arrays,
    time_to_ns,
    time_to_sec,
)
from pa10_msgs_py.node_main import run_node
from pa10_msgs_py.params import Param, declare, values
from pa10_msgs_py.srv import InverseDynamics, SetMode

N = len(names.JOINT_NAMES)
LAWS = tuple(law.value for law in ControlLaw)
GAIN_MODES = ('natural_frequency', 'per_joint')
LOOPS = ('state', 'thread', 'timer')

SCHEMA: tuple[Param, ...] = (
    Param('model_preset', 'pa10_7c', 'robot model preset (pa10_model.yaml)', read_only=True,
          choices=available_presets()),
    Param('parameter_set', 'thesis', 'dynamic parameter set of the controller model (a name in '
          'dynamic_parameter_sets of parameter_file)', read_only=True),
    Param('parameter_file', '', 'YAML file with dynamic_parameter_sets; empty = the installed model file',
          read_only=True),
    Param('implementation', 'pinocchio', 'equations of motion on the control path (pinocchio is ~50x faster)',
          read_only=True, choices=IMPLEMENTATIONS),
    Param('payload_mass', 0.0, 'point payload at the flange', 'kg', (0.0, 20.0), read_only=True),
    Param('payload_com', [0.0, 0.0, 0.0], 'payload centre of mass in the flange frame', 'm', (-1.0, 1.0),
          read_only=True),
    Param('mass_factor', 1.0, 'scale the model masses and inertias (a deliberately wrong model, E4)', '',
          (0.1, 10.0), read_only=True),
    Param('law', ControlLaw.COMPUTED_TORQUE.value, 'control law: computed_torque (B(q)(qdd_d + Kd e_dot + '
          'Kp e) + C qd + g), pd_gravity (diag(B_ready)(Kp e + Kd e_dot) + g) or gravity (g only)',
          choices=LAWS),
    Param('gains_mode', 'natural_frequency', 'gains from natural_frequency/damping_ratio, or kp/kd per joint',
          choices=GAIN_MODES),
    Param('natural_frequency', [30.0] * N, 'natural frequency of the error dynamics per joint', 'rad/s',
          (0.1, 500.0)),
    Param('damping_ratio', [1.0] * N, 'damping ratio of the error dynamics per joint', '', (0.0, 10.0)),
    Param('kp', [900.0] * N, 'position gain per joint (acceleration level; gains_mode per_joint)', '1/s^2',
          (0.0, 250000.0)),
    Param('kd', [60.0] * N, 'velocity gain per joint (acceleration level; gains_mode per_joint)', '1/s',
          (0.0, 1000.0)),
    Param('prediction_horizon', 0.004, 'delay from measurement to torque on the arm (DDS round trip, the wait for '
          'the driver\'s next cycle, half a cycle): the feedback uses the state predicted this far ahead against '
          'the reference there; 0 for a plant that applies each torque at the state\'s own time (lock-step)', 's',
          (0.0, 0.05)),
    Param('effort_limit_scale', 1.0, 'fraction of the model torque limits the command is clipped to', '',
          (0.01, 1.0), read_only=True),
    Param('control_rate', 500.0, 'control rate of the thread and timer loops; with loop state, the rate of the '
          'watchdog that keeps commanding the hold when joint_states stop', 'Hz', (1.0, 2000.0), read_only=True),
    Param('loop', 'state', 'when a control cycle runs: on each joint_states message (state; lowest latency, '
          'in step with the driver), on a dedicated thread or on an executor timer at control_rate',
          read_only=True, choices=LOOPS),
    Param('state_timeout', 0.1, 'joint_states older than this trigger the safe hold (the driver times out '
          'commands after 0.1 s too)', 's', (0.001, 10.0)),
    Param('blend_time', 0.2, 'blend duration when a new reference does not start at the current one', 's',
          (0.001, 10.0)),
    Param('blend_tolerance', 1e-3, 'position [rad] / velocity [rad/s] mismatch above which a new reference '
          'is blended in; a smaller step is taken directly (the feedback absorbs it)', '', (0.0, 1.0)),
    Param('request_driver_hold', True, 'call the driver set_mode(HOLD) when entering a fault hold'),
    Param('status_rate', 10.0, 'computed_torque/status publish rate', 'Hz', (0.1, 100.0), read_only=True),
)

_LEVELS = {
    Status.NO_STATE: DiagnosticStatus.WARN,
    Status.HOLDING: DiagnosticStatus.OK,
    Status.TRACKING: DiagnosticStatus.OK,
    Status.STALE_HOLD: DiagnosticStatus.ERROR,
    Status.INVALID_HOLD: DiagnosticStatus.ERROR,
}


def gains_from_config(cfg: dict) -> Gains:
    """Build the gains from the node parameters (``gains_mode`` and its values)."""
    if cfg['gains_mode'] == 'per_joint':
        return Gains(kp=np.asarray(cfg['kp'], dtype=float), kd=np.asarray(cfg['kd'], dtype=float))
    return Gains.from_natural_frequency(np.asarray(cfg['natural_frequency'], dtype=float),
                                        np.asarray(cfg['damping_ratio'], dtype=float))


def reference_from_msg(msg: JointTrajectory, start: float, q_min: np.ndarray, q_max: np.ndarray,
                       joint_names=names.JOINT_NAMES) -> Reference:
    """Convert a ``JointTrajectory`` into a :class:`Reference` in joint order.

    Args:
        start: Absolute time of ``time_from_start = 0`` on the node clock [s].
        q_min, q_max: ``(7,)`` position limits [rad]; a point outside them is refused.

    Raises:
        MessageError: missing or unknown joints, ragged or non-finite points, positions out of range.
        ValueError: times not strictly increasing (from :class:`Reference`).
    """
    n = len(joint_names)
    idx = joint_indices(msg.joint_names, joint_names)
    if len(idx) != n:
        missing = sorted(set(joint_names) - {joint_names[i] for i in idx})
        raise MessageError(f'reference must name all {n} joints; missing {missing}')
    if not msg.points:
        raise MessageError('reference has no points')
    k = len(msg.points)
    t = np.array([duration_to_sec(p.time_from_start) for p in msg.points])
    has_v = [len(p.velocities) > 0 for p in msg.points]
    has_a = [len(p.accelerations) > 0 for p in msg.points]
    if any(has_v) and not all(has_v):
        raise MessageError('velocities given for some points but not all')
    if any(has_a) and not all(has_a):
        raise MessageError('accelerations given for some points but not all')
    if all(has_a) and not all(has_v):
        raise MessageError('accelerations need velocities')
    q_msg = _points_array(msg.points, 'positions', n)
    qd_msg = _points_array(msg.points, 'velocities', n) if all(has_v) else None
    qdd_msg = _points_array(msg.points, 'accelerations', n) if all(has_a) else None
    # message column order -> joint order
    q = np.empty((k, n))
    q[:, idx] = q_msg
    qd = qdd = None
    if qd_msg is not None:
        qd = np.empty((k, n))
        qd[:, idx] = qd_msg
    if qdd_msg is not None:
        qdd = np.empty((k, n))
        qdd[:, idx] = qdd_msg
    out = (q < q_min) | (q > q_max)
    if np.any(out):
        i, j = np.argwhere(out)[0]
        raise MessageError(f'points[{i}].positions: {joint_names[j]} = {q[i, j]:.6g} rad outside the limits '
                           f'[{q_min[j]:.6g}, {q_max[j]:.6g}]')
    return Reference(t, q, qd, qdd, start=start)


def _points_array(points, field: str, n: int) -> np.ndarray:
    """``(len(points), n)`` array of one field of every trajectory point, validated in one pass.

    Raises:
        MessageError: a point with the wrong number of values, or a non-finite value (named by index).
    """
    rows = [getattr(p, field) for p in points]
    bad = [i for i, r in enumerate(rows) if len(r) != n]
    if bad:
        raise MessageError(f'points[{bad[0]}].{field}: expected {n} values, got {len(rows[bad[0]])}')
    arr = np.array(rows, dtype=float).reshape(len(rows), n)
    if not np.isfinite(arr).all():
        i, j = np.argwhere(~np.isfinite(arr))[0]
        raise MessageError(f'points[{i}].{field}: non-finite value at index {[int(j)]}')
    return arr


class ComputedTorqueNode(Node):
    """Thin ROS layer over :class:`ComputedTorqueController` (see the module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('computed_torque', **kwargs)
        declare(self, SCHEMA)
        cfg = values(self, SCHEMA)
        kw = dict(preset=cfg['model_preset'], payload_mass=cfg['payload_mass'], payload_com=cfg['payload_com'],
                  parameter_file=cfg['parameter_file'] or None, mass_factor=cfg['mass_factor'])
        # Two instances: pinocchio's data buffers are not shared between the loop and the service.
        self.dyn = load_dynamics(cfg['implementation'], cfg['parameter_set'], **kw)
        self._srv_dyn = load_dynamics(cfg['implementation'], cfg['parameter_set'], **kw)
        self.model = self.dyn.model
        self.controller = ComputedTorqueController(
            self.dyn, cfg['law'], gains_from_config(cfg),
            effort_limits=self.model.effort_limits * cfg['effort_limit_scale'],
            state_timeout=cfg['state_timeout'], blend_time=cfg['blend_time'],
            blend_tolerance=cfg['blend_tolerance'], prediction_horizon=cfg['prediction_horizon'])
        self.period = 1.0 / cfg['control_rate']
        self.stats = LoopStats(self.period)
        self.driver_hold_requests = 0
        self._lock = threading.Lock()
        self._latest_state: tuple | None = None
        self._invalid: list[str] = []
        self._pending_ref: Reference | None = None
        self._ref_receipt = 0.0
        self._meas_stamp_ns = 0
        self._cmd = JointState()
        self._cmd.name = list(names.JOINT_NAMES)
        self._last_status = Status.NO_STATE
        self._last_error = np.zeros(N)

        self.pub = self.create_publisher(JointState, names.COMMAND_EFFORT, names.COMMAND_PUB_QOS)
        self.pub_status = self.create_publisher(DiagnosticStatus, names.COMPUTED_TORQUE_STATUS, names.STATE_QOS)
        self.create_subscription(JointState, names.JOINT_STATES, self._on_joint_states, names.FEEDBACK_QOS)
        self.create_subscription(JointTrajectory, names.COMPUTED_TORQUE_REFERENCE, self._on_reference,
                                 names.TRAJECTORY_QOS)
        self.create_service(InverseDynamics, names.INVERSE_DYNAMICS, self._on_inverse_dynamics)
        self.set_mode = self.create_client(SetMode, names.SET_MODE)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.create_timer(1.0 / cfg['status_rate'], self._publish_status)

        self._stop = threading.Event()
        # Held by every callback that publishes; destroy_node takes it to close, so that no callback
        # publishes on a destroyed node (the executor may still run one during teardown).
        self._pub_lock = threading.Lock()
        self._closing = False
        self._thread: threading.Thread | None = None
        self._on_state_cycle = cfg['loop'] == 'state'
        self._last_cycle = time.monotonic()
        if cfg['loop'] == 'state':
            # a cycle per measurement; the watchdog runs one when none came for 2 periods, so that a
            # stale stream still ends in the commanded hold
            self.create_timer(self.period, self._watchdog)
        elif cfg['loop'] == 'timer':
            self.create_timer(self.period, self._cycle)
        else:
            self._thread = threading.Thread(target=self._run_thread, name='computed_torque-loop', daemon=True)
            self._thread.start()
        p = self.dyn.parameters
        self.get_logger().info(
            f'computed_torque ready: law {cfg["law"]}, {cfg["implementation"]} dynamics, parameter set '
            f'{p.name} (payload {p.payload_mass} kg), {cfg["control_rate"]:g} Hz from a {cfg["loop"]}; '
            f'kp {self.controller.gains.kp.round(3).tolist()} 1/s^2, '
            f'kd {self.controller.gains.kd.round(3).tolist()} 1/s')
        for w in p.warnings:
            self.get_logger().info(f'parameter set {p.name}: {w}')

    # --- callbacks: parse and store ---------------------------------------------------------------

    def _on_joint_states(self, msg: JointState) -> None:
        t_recv = time.monotonic()
        try:
            q, qd, _ = joint_state_arrays(msg)
            if len(msg.velocity) == 0:
                raise MessageError('velocity: required by the controller, got none')
        except MessageError as exc:
            with self._lock:
                self._invalid.append(str(exc))
            self.get_logger().warning(f'joint_states rejected: {exc}', throttle_duration_sec=2.0)
            return
        stamp_ns = time_to_ns(msg.header.stamp)
        if stamp_ns == 0:
            stamp_ns = self.get_clock().now().nanoseconds
        with self._lock:
            self._latest_state = (q, qd, stamp_ns * 1e-9, t_recv, stamp_ns)
        if self._on_state_cycle:
            self._cycle()

    def _on_reference(self, msg: JointTrajectory) -> None:
        # "Now" on the reference clock is the stamp of the newest state (the measurement clock; the
        # driver's wall clock, or a simulation's clock); the node clock before the first state.
        t_meas = self.controller.measurement_time
        now = self.get_clock().now().nanoseconds * 1e-9 if t_meas is None else t_meas
        start = time_to_sec(msg.header.stamp) or now
        try:
            ref = reference_from_msg(msg, start, self.model.q_min, self.model.q_max)
        except ValueError as exc:  # MessageError included
            self.controller.counters.references_rejected += 1
            self.get_logger().warning(f'reference rejected: {exc}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._pending_ref = ref
            self._ref_receipt = now

    def _on_parameters_set(self, params) -> None:
        changed = {p.name for p in params}
        cfg = values(self, SCHEMA)
        if changed & {'gains_mode', 'natural_frequency', 'damping_ratio', 'kp', 'kd'}:
            self.controller.gains = gains_from_config(cfg)
        if 'law' in changed:
            self.controller.law = ControlLaw(cfg['law'])
        if 'state_timeout' in changed:
            self.controller.state_timeout = float(cfg['state_timeout'])
        if 'blend_time' in changed:
            self.controller.blend_time = float(cfg['blend_time'])
        if 'blend_tolerance' in changed:
            self.controller.blend_tolerance = float(cfg['blend_tolerance'])
        if 'prediction_horizon' in changed:
            self.controller.prediction_horizon = float(cfg['prediction_horizon'])

    # --- the loop ------------------------------------------------------------------------------

    def _run_thread(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            next_t += self.period
            self._cycle()
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -self.period:
                next_t = time.monotonic()  # late by more than a cycle: re-anchor, never burst

    def _watchdog(self) -> None:
        if time.monotonic() - self._last_cycle > 2.0 * self.period:
            self._cycle()

    def _cycle(self) -> None:
        t0 = self._last_cycle = time.monotonic()
        with self._pub_lock:
            if self._closing or not self.context.ok():
                return  # shutting down (Ctrl-C shuts the context down before destroy_node)
            try:
                compute = self._cycle_body(t0)
            except Exception as exc:  # noqa: BLE001 - the loop must keep running and report
                if not self.context.ok():
                    return  # the context went down during the cycle
                self.get_logger().error(f'control cycle failed: {type(exc).__name__}: {exc}',
                                        throttle_duration_sec=1.0)
                compute = time.monotonic() - t0
        self.stats.record(t0, compute, time.monotonic() - t0)

    def _cycle_body(self, t0: float) -> float:
        """One cycle; returns the controller's compute time [s] (state intake to torque, no publishing)."""
        ctl = self.controller
        with self._lock:
            st, self._latest_state = self._latest_state, None
            invalid, self._invalid = self._invalid, []
            ref, self._pending_ref = self._pending_ref, None
        for reason in invalid:
            ctl.reject_state(reason)
        if st is not None:
            ctl.update_state(*st[:4])
            self._meas_stamp_ns = st[4]  # copied exactly into the command's stamp
        if ref is not None:
            t_meas = ctl.measurement_time
            how = ctl.set_reference(ref, self._ref_receipt if t_meas is None else t_meas)
            if how == 'refused':
                self.get_logger().warning('reference refused: a fault hold is active; send it again once '
                                          'joint_states are valid')
        out = ctl.step(t0)
        compute = time.monotonic() - t0
        if out.tau is not None:
            cmd = self._cmd
            cmd.header.stamp.sec, cmd.header.stamp.nanosec = divmod(self._meas_stamp_ns, 1_000_000_000)
            cmd.effort = out.tau
            self.pub.publish(cmd)
        self._last_error = out.error
        if out.status != self._last_status:
            self.get_logger().info(f'status {out.status.name}: {STATUS_MESSAGES[out.status]}')
            self._last_status = out.status
        if out.entered_fault:
            c = ctl.counters
            self.get_logger().error(
                f'{out.status.name}: holding the last good position (stale events {c.stale_events}, '
                f'rejected states {c.states_rejected})')
            if self.get_parameter('request_driver_hold').value:
                self._request_driver_hold()
        return compute

    def _request_driver_hold(self) -> None:
        if not self.set_mode.service_is_ready():
            self.get_logger().warning('driver set_mode service not available: cannot ask it to HOLD')
            return
        self.driver_hold_requests += 1
        self.set_mode.call_async(SetMode.Request(mode=SetMode.Request.HOLD))

    # --- status ----------------------------------------------------------------------------------

    def status_message(self) -> DiagnosticStatus:
        """The ``computed_torque/status`` message: level, message and key-value figures."""
        ctl = self.controller
        status = ctl.status
        c = ctl.counters
        comp = self.stats.compute_summary()
        busy = self.stats.busy_summary()
        per = self.stats.period_summary()
        kv = {
            'status': status.name,
            'law': ctl.law.value,
            'cycles': c.cycles,
            'states_accepted': c.states_accepted,
            'states_rejected': c.states_rejected,
            'stale_events': c.stale_events,
            'fault_holds': c.fault_holds,
            'references_accepted': c.references_accepted,
            'references_rejected': c.references_rejected,
            'saturated_cycles': c.saturated_cycles,
            'driver_hold_requests': self.driver_hold_requests,
            'max_abs_error_rad': f'{float(np.max(np.abs(self._last_error))):.3e}',
            'compute_median_us': f'{comp["median"] * 1e6:.1f}',
            'compute_p99_us': f'{comp["p99"] * 1e6:.1f}',
            'cycle_busy_median_us': f'{busy["median"] * 1e6:.1f}',
            'cycle_busy_p99_us': f'{busy["p99"] * 1e6:.1f}',
            'period_median_ms': f'{per["median"] * 1e3:.3f}',
            'period_p99_ms': f'{per["p99"] * 1e3:.3f}',
            'period_max_ms': f'{per["max"] * 1e3:.3f}',
            'missed_cycles': self.stats.missed,
            'max_consecutive_missed': self.stats.max_consecutive_missed,
        }
        return DiagnosticStatus(level=_LEVELS[status], name=self.get_fully_qualified_name(),
                                message=STATUS_MESSAGES[status], hardware_id='pa10',
                                values=[KeyValue(key=k, value=str(v)) for k, v in kv.items()])

    def _publish_status(self) -> None:
        with self._pub_lock:
            if self._closing or not self.context.ok():
                return
            try:
                self.pub_status.publish(self.status_message())
            except Exception:
                if self.context.ok():
                    raise
                # the context went down between the check and the publish (Ctrl-C): nothing to report

    # --- inverse_dynamics service -------------------------------------------------------------------

    def _on_inverse_dynamics(self, request: InverseDynamics.Request,
                             response: InverseDynamics.Response) -> InverseDynamics.Response:
        try:
            q = finite_vector(request.position, N, 'position')
            qd = np.zeros(N) if len(request.velocity) == 0 else finite_vector(request.velocity, N, 'velocity')
            qdd = (np.zeros(N) if len(request.acceleration) == 0
                   else finite_vector(request.acceleration, N, 'acceleration'))
            dyn = self._srv_dyn
            response.effort = dyn.inverse_dynamics(q, qd, qdd).tolist()
            if request.want_mass_matrix:
                response.mass_matrix = dyn.mass_matrix(q).ravel().tolist()
            if request.want_gravity:
                response.gravity = dyn.gravity(q).tolist()
            response.success = True
            response.error_code = InverseDynamics.Response.OK
            response.message = f'{dyn.implementation} dynamics, parameter set {dyn.parameter_set}'
        except ValueError as exc:  # MessageError and InputError
            response.success = False
            response.error_code = InverseDynamics.Response.INVALID_INPUT
            response.message = str(exc)
            response.effort, response.mass_matrix, response.gravity = [], [], []
        return response

    def destroy_node(self) -> None:
        """Stop the loop thread, then destroy the node."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        with self._pub_lock:
            self._closing = True
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the node (``ros2 run pa10_dynamics computed_torque``); exits 0 on Ctrl-C."""
    return run_node(ComputedTorqueNode, args, schema=SCHEMA)


if __name__ == '__main__':
    sys.exit(main())
