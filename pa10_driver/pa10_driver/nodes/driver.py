"""The ``driver`` node: the only node that talks to the arm.

Thin layer over the core: parameters from :data:`SCHEMA`, message conversion with
:mod:`pa10_msgs_py.conversions`, names and QoS from :mod:`pa10_msgs_py.names`. The 2 ms servo loop
runs in a process of its own (:mod:`pa10_driver.loop_process`, parameter ``loop_process``) or on a
thread of this one (:class:`pa10_driver.servo_loop.ServoLoop`); both offer the same calls. The
callbacks here only validate messages and hand them to the controller with ``loop.call``, and the
publishers send the loop's latest snapshot.

Publishes ``joint_states`` (sensor_msgs/JointState, ``state_rate``, each a fresh servo-loop state), ``driver_state``
(pa10_msgs_py/DriverState), ``/diagnostics`` (~1 Hz) and ``robot_description`` (latched).
Subscribes ``command/position``, ``command/velocity``, ``command/effort`` (sensor_msgs/JointState,
the named joints' position / velocity / effort field; a ``command/velocity`` that also fills
``position`` is a position + velocity command, dated by its stamp) and ``joint_trajectory``
(trajectory_msgs/JointTrajectory). Services ``set_mode`` (pa10_msgs_py/SetMode), ``enable``,
``disable``, ``estop``, ``reset`` (std_srvs/Trigger).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from pa10_driver.arcnet.params import ARCNET_PARAMS
from pa10_driver.backend import BackendError
from pa10_driver.backends import BACKEND_NAMES
from pa10_driver.controller import CommandRefused, ControllerConfig, Mode, prepare_trajectory
from pa10_driver.loop_process import LoopProcess, LoopSpec, build_loop
from pa10_driver.servo_loop import LoopStatus
from pa10_kinematics import available_presets, load_model
from pa10_kinematics.urdf import urdf_string
from pa10_msgs_py import names
from pa10_msgs_py.conversions import MessageError, duration_to_sec, finite_vector, joint_field, joint_indices
from pa10_msgs_py.msg import DriverState
from pa10_msgs_py.node_main import run_node
from pa10_msgs_py.params import Param, declare, values
from pa10_msgs_py.srv import SetMode

_READY = [float(v) for v in load_model().ready_pose]

#: The driver's parameters (style.md 5). Live-changeable: command_timeout, limit_margin, position_gain.
SCHEMA: tuple[Param, ...] = (
    Param('backend', 'sim', 'arm backend', read_only=True, choices=BACKEND_NAMES),
    Param('model_preset', 'pa10_7c', 'robot model preset (pa10_kinematics config)', read_only=True,
          choices=tuple(available_presets())),
    Param('initial_positions', _READY, 'initial joint angles of the simulated arm (default the ready pose)',
          'rad', (-4.5, 4.5), read_only=True),
    Param('state_rate', 500.0, 'joint_states publish rate (at most one state per servo cycle)', 'Hz',
          (1.0, 1000.0), read_only=True),
    Param('driver_state_rate', 10.0, 'driver_state publish rate', 'Hz', (0.1, 100.0), read_only=True),
    Param('diagnostics_rate', 1.0, '/diagnostics publish rate', 'Hz', (0.1, 10.0), read_only=True),
    Param('cycle_period', 0.002, 'servo loop period (the PA10 controller cycle)', 's', (0.0005, 0.02),
          read_only=True),
    Param('command_timeout', 0.1, 'a velocity/effort stream older than this stops the arm', 's', (0.005, 10.0)),
    Param('limit_margin', 0.05, 'zone before each position limit: targets clamped to it, speeds scaled down',
          'rad', (0.001, 0.5)),
    Param('position_gain', 20.0, 'position loop gain K_p (speed = qd_ref + K_p (q_ref - q)), also of '
          'position + velocity commands on command/velocity', '1/s', (0.1, 200.0)),
    Param('velocity_position_tolerance', 0.02, 'a position + velocity command whose position is farther than '
          'this from the arm is followed as a speed only (counted as clamped)', 'rad', (0.001, 1.0)),
    Param('velocity_position_max_correction', 0.1, 'bound of the position term of a position + velocity command '
          '(a reference that engages away from the arm pulls it back at most this fast)', 'rad/s', (0.0, 2.0)),
    Param('start_enabled', True, 'release the brakes at start (servo power on)', read_only=True),
    Param('loop_process', True, 'run the servo loop in a process of its own (no interpreter lock shared with '
          'the ROS executor; false: a thread of the driver process)', read_only=True),
    Param('publish_in_loop', True, 'publish joint_states from the thread that receives each loop snapshot '
          '(else the executor publishes it on a guard condition)', read_only=True),
    Param('realtime_priority', 50, 'SCHED_FIFO priority of the servo loop (its process also locks its memory); '
          '0: normal scheduling. Needs CAP_SYS_NICE and a memlock limit; if refused, the loop runs at normal '
          'priority and a warning says why', '', (0, 99), read_only=True),
    Param('freeze_gc', True, 'gc.freeze() start-up objects before the servo loop starts', read_only=True),
    # --- sim backend ---------------------------------------------------------------------------
    Param('sim.integration_dt', 0.001, 'largest physics substep (>= 1 kHz)', 's', (1e-5, 1e-3), read_only=True),
    Param('sim.velocity_loop_gain', 300.0, 'bandwidth of the simulated servo velocity loop', '1/s',
          (1.0, 1000.0), read_only=True),
    Param('sim.viscous_friction', [0.0] * 7, 'viscous friction per joint (one value: all joints)', 'N·m·s/rad',
          (0.0, 100.0), read_only=True),
    Param('sim.position_noise_std', 0.0, 'angle sensor noise (standard deviation)', 'rad', (0.0, 0.01),
          read_only=True),
    Param('sim.velocity_noise_std', 0.0, 'speed sensor noise (standard deviation)', 'rad/s', (0.0, 0.1),
          read_only=True),
    Param('sim.seed', 0, 'seed of the sensor noise', '', (0, 2**31 - 1), read_only=True),
    # --- arcnet backend: the ARCNET part of issue 4 adds its Param rows here ---------------------
    *ARCNET_PARAMS,
)

_LIVE = ('command_timeout', 'limit_margin', 'position_gain', 'velocity_position_tolerance',
         'velocity_position_max_correction')


class DriverNode(Node):
    """The PA10 driver node (see the module docstring).

    Raises:
        BackendError: the backend cannot be created or opened.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('pa10_driver', **kwargs)
        declare(self, SCHEMA)
        self.cfg = values(self, SCHEMA)
        self.model = load_model(self.cfg['model_preset'])
        self.joint_names = tuple(self.model.joint_names)
        self._q_min = np.asarray(self.model.q_min, dtype=float)
        self._q_max = np.asarray(self.model.q_max, dtype=float)
        self._v_max = np.asarray(self.model.velocity_limits, dtype=float)
        n = len(self.joint_names)
        if len(self.cfg['initial_positions']) != n:
            raise BackendError(f'initial_positions: expected {n} values, got {len(self.cfg["initial_positions"])}')
        ccfg = ControllerConfig(cycle_period=self.cfg['cycle_period'], command_timeout=self.cfg['command_timeout'],
                                limit_margin=self.cfg['limit_margin'], position_gain=self.cfg['position_gain'],
                                velocity_position_tolerance=self.cfg['velocity_position_tolerance'],
                                velocity_position_max_correction=self.cfg['velocity_position_max_correction'])
        spec = LoopSpec(backend=self.cfg['backend'], model_preset=self.cfg['model_preset'],
                        params=dict(self.cfg),
                        controller=ccfg, enabled=self.cfg['start_enabled'], period=self.cfg['cycle_period'],
                        notify_period=1.0 / self.cfg['state_rate'],
                        realtime_priority=self.cfg['realtime_priority'], freeze_gc=self.cfg['freeze_gc'])
        self.loop = LoopProcess(spec) if self.cfg['loop_process'] else build_loop(spec)
        self.loop.on_refused = self._log_refused
        self.add_post_set_parameters_callback(self._on_params_set)

        self.pub_js = self.create_publisher(JointState, names.JOINT_STATES, names.STATE_QOS)
        self.pub_ds = self.create_publisher(DriverState, names.DRIVER_STATE, names.STATE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, 10)
        self.pub_desc = self.create_publisher(String, names.ROBOT_DESCRIPTION, names.LATCHED_QOS)
        self.pub_desc.publish(String(data=urdf_string(self.model)))

        self.create_subscription(JointState, names.COMMAND_POSITION, self._on_position, names.COMMAND_QOS)
        self.create_subscription(JointState, names.COMMAND_VELOCITY, self._on_velocity, names.COMMAND_QOS)
        self.create_subscription(JointState, names.COMMAND_EFFORT, self._on_effort, names.COMMAND_QOS)
        self.create_subscription(JointTrajectory, names.JOINT_TRAJECTORY, self._on_trajectory, names.TRAJECTORY_QOS)
        self.create_service(SetMode, names.SET_MODE, self._srv_set_mode)
        self.create_service(Trigger, names.ENABLE, self._trigger('enable', 'enabled'))
        self.create_service(Trigger, names.DISABLE, self._trigger('disable', 'disabled: brakes on'))
        self.create_service(Trigger, names.ESTOP, self._trigger('estop', 'e-stop latched: brakes on'))
        self.create_service(Trigger, names.RESET, self._trigger('reset', 'latches cleared; call enable'))

        self._js = JointState()
        self._js.name = list(self.joint_names)
        self._last_cycle = -1
        # joint_states: at most one per cycle, on the loop's time schedule, published by the thread
        # that receives each snapshot (or, with publish_in_loop false, by the executor on a guard
        # condition that thread triggers); no timer beating against the loop, each state published once.
        if self.cfg['publish_in_loop']:
            self.loop.on_snapshot = self._publish_joint_states
        else:
            self._js_guard = self.create_guard_condition(self._publish_joint_states)
            self.loop.on_snapshot = self._js_guard.trigger
        if isinstance(self.loop, LoopProcess):
            self.loop.on_gone = self._log_loop_gone
        self.loop.start()
        if self.cfg['realtime_priority'] > 0:
            status = self.loop.status()
            if not status.realtime or status.error:
                self.get_logger().warning(
                    f'real-time scheduling of the servo loop incomplete: {status.error or "refused"}; a loaded '
                    'machine can delay cycles (see pa10_driver/ARCNET.md, "Real-time loop")')
        self.create_timer(1.0 / self.cfg['driver_state_rate'], self._publish_driver_state)
        self.create_timer(1.0 / self.cfg['diagnostics_rate'], self._publish_diagnostics)
        self.get_logger().info(
            f'driver up: backend {self.loop.backend_name}, preset {self.model.name}, cycle '
            f'{self.cfg["cycle_period"] * 1e3:.1f} ms in {self._loop_where()}, '
            f'joint_states {self.cfg["state_rate"]:.0f} Hz, '
            f'{"enabled" if self.cfg["start_enabled"] else "disabled (call enable)"}')

    def _loop_where(self) -> str:
        if isinstance(self.loop, LoopProcess):
            return f'loop process {self.loop.pid}'
        return 'a thread'

    def _log_loop_gone(self, reason: str) -> None:
        self.get_logger().error(f'{reason}: the arm is no longer commanded (brakes on); restart the driver')

    # ------------------------------------------------------------------------------- parameters
    def _on_params_set(self, params: list) -> SetParametersResult:
        live = {p.name: float(p.value) for p in params if p.name in _LIVE}
        if live:
            self.cfg.update(live)
            try:
                self.loop.call('configure', **live)
            except CommandRefused as exc:
                self.get_logger().error(f'live parameter change not applied: {exc}')
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------------------- commands
    def _log_refused(self, reason: str) -> None:
        self.get_logger().warning(f'command refused: {reason}', throttle_duration_sec=1.0)

    def _reject(self, reason: str) -> None:
        self.loop.call('refuse', reason, reply=False)
        self._log_refused(reason)

    def _store(self, method: str, *args: Any, **kwargs: Any) -> None:
        """Hand a validated command to the controller without waiting (refusals reach ``_log_refused``)."""
        try:
            self.loop.call(method, *args, reply=False, **kwargs)
        except CommandRefused as exc:
            self._log_refused(str(exc))

    def _parse(self, msg: JointState, field: str):
        """``(idx, values)`` of a joint command, or ``None`` after refusing it (logged, counted)."""
        try:
            idx, vals = joint_field(msg, field, self.joint_names)
        except MessageError as exc:
            self._reject(f'{field} command: {exc}')
            return None
        except Exception as exc:  # noqa: BLE001 - a client's message must never end the node
            self._reject(f'{field} command: {type(exc).__name__}: {exc}')
            return None
        if len(idx) == 0:
            self._reject(f'{field} command: no joints')
            return None
        return idx, vals

    def _joint_command(self, msg: JointState, field: str, method: str) -> None:
        parsed = self._parse(msg, field)
        if parsed is not None:
            self._store(method, *parsed, time.monotonic())

    def _dated(self, msg: JointState, now: float, ahead: bool) -> tuple[float, float]:
        """``(stamp, t)``: the header stamp [s] (0 when unset) and the monotonic time it stands for.

        A stamped command is dated by its stamp (same-host system clock), so a sample delivered late
        is placed at its own time, not at its arrival; a stamp from the future is accepted only with
        ``ahead`` (a position + velocity command is stamped with the time its position is for). An
        offset beyond ``command_timeout`` (a foreign or wrong clock) falls back to the arrival ``now``.
        """
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if not stamp:
            return 0.0, now
        latency = time.time() - stamp
        lowest = -self.cfg['command_timeout'] if ahead else 0.0
        return stamp, (now - latency if lowest <= latency <= self.cfg['command_timeout'] else now)

    def _on_position(self, msg: JointState) -> None:
        stamp, t = self._dated(msg, time.monotonic(), ahead=False)
        parsed = self._parse(msg, 'position')
        if parsed is not None:
            self._store('command_position', *parsed, t, stamp=stamp)

    def _on_velocity(self, msg: JointState) -> None:
        if not msg.position:
            self._joint_command(msg, 'velocity', 'command_velocity')
            return
        # Position + velocity (the servo node's command): the arm is servoed to the sender's
        # commanded state, dated by the stamp.
        now = time.monotonic()
        _, t_pos = self._dated(msg, now, ahead=True)
        parsed = self._parse(msg, 'velocity')
        if parsed is None:
            return
        try:
            _, pos = joint_field(msg, 'position', self.joint_names)
        except MessageError as exc:
            self._reject(f'velocity command: {exc}')
            return
        self._store('command_velocity', *parsed, now, position=pos, position_time=t_pos)

    def _on_effort(self, msg: JointState) -> None:
        self._joint_command(msg, 'effort', 'command_effort')

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        try:
            idx = joint_indices(msg.joint_names, self.joint_names)
            k = len(idx)
            if k == 0 and msg.points:
                raise MessageError('no joint names')
            times = np.array([duration_to_sec(p.time_from_start) for p in msg.points], dtype=float)
            pos = np.array([finite_vector(p.positions, k, f'points[{i}].positions')
                            for i, p in enumerate(msg.points)]).reshape(len(msg.points), k)
            with_vel = [len(p.velocities) > 0 for p in msg.points]
            vel = None
            if any(with_vel):
                if not all(with_vel):
                    raise MessageError('velocities given for some points but not all')
                vel = np.array([finite_vector(p.velocities, k, f'points[{i}].velocities')
                                for i, p in enumerate(msg.points)]).reshape(len(msg.points), k)
        except MessageError as exc:
            self._reject(f'trajectory: {exc}')
            return
        except Exception as exc:  # noqa: BLE001 - a client's message must never end the node
            self._reject(f'trajectory: {type(exc).__name__}: {exc}')
            return
        # validated, clamped and with its waypoint velocities here, in the node's process: the loop
        # only swaps the arrays in (a long trajectory never holds the loop lock)
        try:
            prepared = prepare_trajectory(idx, times, pos, vel, self._q_min, self._q_max, self._v_max,
                                          self.cfg['limit_margin'])
        except CommandRefused as exc:
            self._reject(str(exc))
            return
        self._store('command_prepared_trajectory', prepared)

    # ------------------------------------------------------------------------------- services
    def _srv_set_mode(self, request: SetMode.Request, response: SetMode.Response) -> SetMode.Response:
        try:
            response.mode = self.loop.call('request_mode', int(request.mode))
            response.success, response.message = True, f'mode {Mode(response.mode).name}'
        except CommandRefused as exc:
            response.success, response.message = False, str(exc)
            response.mode = self.loop.status().controller.requested_mode
        return response

    def _trigger(self, method: str, ok_message: str):
        def callback(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
            try:
                self.loop.call(method)
                response.success, response.message = True, ok_message
            except CommandRefused as exc:
                response.success, response.message = False, str(exc)
            return response
        return callback

    # ------------------------------------------------------------------------------- publishing
    def _publish_joint_states(self) -> None:
        snap = self.loop.snapshot
        if snap is None or snap.cycle == self._last_cycle:
            return
        self._last_cycle = snap.cycle
        js = self._js
        sec, nsec = divmod(snap.wall_time_ns, 1_000_000_000)
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
        js.position = snap.state.position.tolist()
        js.velocity = snap.state.velocity.tolist()
        js.effort = snap.state.effort.tolist()
        self.pub_js.publish(js)

    def driver_state(self, status: LoopStatus | None = None) -> DriverState:
        """Build the DriverState message from the loop's snapshot and ``status`` (default: asked now)."""
        snap = self.loop.snapshot
        status = self.loop.status() if status is None else status
        c, stats = status.controller, status.stats
        msg = DriverState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.backend = self.loop.backend_name
        msg.mode = c.mode
        msg.enabled = c.enabled
        msg.estop_latched, msg.fault = c.estop_latched, c.fault_latched
        msg.fault_message = c.fault_message
        msg.command_timed_out, msg.trajectory_active = c.command_timed_out, c.trajectory_active
        k = c.counters
        msg.commands_accepted, msg.commands_rejected = k.commands_accepted, k.commands_rejected
        msg.commands_wrong_mode, msg.commands_clamped = k.commands_wrong_mode, k.commands_clamped
        msg.command_timeouts, msg.last_rejection = k.command_timeouts, k.last_rejection
        if snap is not None:
            s = snap.state
            msg.brakes_engaged = bool(np.any(s.brake_on))
            msg.alarm_codes = [int(v) & 0xFFFF for v in s.alarm_codes]
            msg.comm_alarm_code = int(s.comm_alarm_code) & 0xFFFF
            near = ~self.model.within_limits(s.position, c.config.limit_margin)
            msg.at_limit = [bool(v) for v in (np.asarray(s.at_limit, dtype=bool) | near)]
        msg.cycles, msg.missed_cycles = stats.cycles, stats.missed_cycles
        msg.max_consecutive_missed = stats.max_consecutive_missed
        msg.period_target, msg.period_mean = stats.period_target, stats.period_mean
        msg.period_p99, msg.period_max = stats.period_p99, stats.period_max
        msg.compute_mean = stats.compute_mean
        return msg

    def _publish_driver_state(self) -> None:
        self.pub_ds.publish(self.driver_state())

    def _publish_diagnostics(self) -> None:
        status = self.loop.status()
        ds = self.driver_state(status)
        st = DiagnosticStatus(name='pa10_driver: arm', hardware_id=f'pa10/{ds.backend}')
        if ds.fault or ds.estop_latched:
            st.level, st.message = DiagnosticStatus.ERROR, ds.fault_message or 'e-stop latched'
        elif ds.max_consecutive_missed >= 3 or ds.command_timed_out:
            st.level = DiagnosticStatus.WARN
            st.message = 'command stream timed out' if ds.command_timed_out else 'servo loop missed 3 cycles in a row'
        else:
            st.level, st.message = DiagnosticStatus.OK, f'mode {Mode(ds.mode).name}'
        kv = {
            'mode': Mode(ds.mode).name, 'enabled': ds.enabled, 'brakes_engaged': ds.brakes_engaged,
            'cycles': ds.cycles, 'missed_cycles': ds.missed_cycles,
            'max_consecutive_missed': ds.max_consecutive_missed,
            'period_mean_ms': f'{ds.period_mean * 1e3:.3f}', 'period_p99_ms': f'{ds.period_p99 * 1e3:.3f}',
            'period_max_ms': f'{ds.period_max * 1e3:.3f}', 'compute_mean_ms': f'{ds.compute_mean * 1e3:.3f}',
            'commands_accepted': ds.commands_accepted, 'commands_rejected': ds.commands_rejected,
            'commands_wrong_mode': ds.commands_wrong_mode, 'command_timeouts': ds.command_timeouts,
            'loop_process': self._loop_where(),
            'realtime_scheduling': status.realtime, 'loop_error': status.error,
        }
        st.values = [KeyValue(key=k, value=str(v)) for k, v in kv.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = ds.header.stamp
        self.pub_diag.publish(arr)

    def destroy_node(self) -> None:
        """Stop the servo loop (brakes on, backend closed), then destroy the node."""
        self.loop.on_snapshot = None
        self.loop.on_refused = None
        self.loop.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pa10_driver driver``."""
    return run_node(DriverNode, args, startup_errors=(BackendError, ValueError), schema=SCHEMA)


if __name__ == '__main__':
    sys.exit(main())
