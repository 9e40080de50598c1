"""The ``servo`` node: twist, joint-jog, pose and arm-angle-rate commands → the driver's velocity command.

Interfaces (names and QoS from :mod:`pa10_msgs_py.names`, relative to the node's namespace):

* subscribes ``servo/twist`` (``geometry_msgs/TwistStamped``, ``header.frame_id`` ``pa10_base_link``
  or ``pa10_flange``; empty means the base), ``servo/joint_jog`` (``sensor_msgs/JointState``, named
  joint velocities [rad/s]), ``servo/pose`` (``geometry_msgs/PoseStamped``, flange target in
  ``pa10_base_link``), ``servo/arm_angle_rate`` (``std_msgs/Float64``, ψ̇ [rad/s]): best effort,
  depth 1. A command's age comes from its header stamp (a zero stamp, and the Float64, count from
  reception); older than ``incoming_command_timeout`` brings a smooth halt.
* subscribes ``joint_states`` to initialise and resynchronise the commanded state.
* publishes ``command/velocity`` (``sensor_msgs/JointState``: velocity = the cycle's command;
  in normal mode with ``command_position`` also position = the commanded state, stamped with the
  time it is for, one period after the cycle: the driver servos the arm to it) every servo cycle
  while there is motion to command, and
  ``servo/status`` (``pa10_msgs_py/msg/ServoStatus``) at ``status_rate`` and on every code change.
* service ``servo/pause`` (``std_srvs/SetBool``): true pauses (smooth halt, then hold), false resumes.
* calls the driver's ``set_mode`` (VELOCITY) once, when the first motion command arrives, if
  ``switch_driver_mode`` is set.

Callbacks only convert, validate and store (style.md item 3); the servo core
(:class:`pa10_kinematics.servo.Servo`) runs in a dedicated loop thread at ``rate`` with absolute
deadlines, under SCHED_FIFO ``realtime_priority`` where allowed. The input streams (the four command
topics and ``joint_states``) are subscribed by an input node, ``<name>_input``, that the loop
thread spins between its cycles, so their callbacks and the cycles never wait for each other's
interpreter lock; this node's executor keeps the service, the parameters and the driver's mode
client. With ``cycle_on_command`` the first motion command after idle (nothing published) runs its
cycle at once, in its callback (at least half a period after the previous cycle), and the schedule
restarts from it; while moving, the cycles keep the fixed schedule (a regular stream to the driver).
Invalid commands (NaN, unknown frame or joint) are refused, counted and logged; the
status then reports ``INVALID_COMMAND`` for ``invalid_status_hold`` seconds.
"""

from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

from pa10_kinematics.model import N_JOINTS, available_presets, load_model
from pa10_kinematics.servo import (
    TWIST_FRAMES,
    CommandKind,
    Servo,
    ServoCode,
    ServoCommand,
    ServoParams,
    future_stamp_error,
)
from pa10_msgs_py import names
from pa10_msgs_py.conversions import (
    MessageError,
    fill_joint_state,
    joint_field,
    joint_state_arrays,
    ns_to_time,
    pose_to_matrix,
    time_to_ns,
    twist_to_array,
)
from pa10_msgs_py.msg import ServoStatus
from pa10_msgs_py.node_main import GIL_SWITCH_INTERVAL, run_node
from pa10_msgs_py.params import Param, declare, values
from pa10_msgs_py.realtime import set_realtime
from pa10_msgs_py.srv import SetMode

_D = ServoParams()

#: Longest cycle the core integrates over [s] (the driver's default command timeout).
MAX_CYCLE = 0.1
#: The loop waits on its inputs only when the next cycle is at least this far [s]: rclpy's wait
#: itself takes ~0.15 ms here, and the cycle must not start late behind it.
INPUT_SPIN_MIN = 0.0003
#: The loop logs its period and compute statistics this often [s].
STATS_INTERVAL = 10.0

SCHEMA: tuple[Param, ...] = (
    Param('model_preset', 'pa10_7c', 'robot model preset (pa10_model.yaml)', read_only=True,
          choices=available_presets()),
    Param('rate', 500.0, 'servo cycle rate (command/velocity publish rate)', 'Hz', (10.0, 1000.0), read_only=True),
    Param('realtime_priority', 40, 'SCHED_FIFO priority of the servo loop thread (below the driver loop\'s); 0: normal '
          'scheduling. Needs CAP_SYS_NICE; if refused, the loop runs at normal priority and a warning says why', '',
          (0, 98), read_only=True),
    Param('gil_switch_interval', GIL_SWITCH_INTERVAL, 'interpreter-lock switch interval of this process: the '
          'longest the loop thread waits for the lock while the executor runs Python', 's', (1e-5, 0.005),
          read_only=True),
    Param('cycle_on_command', True, 'when idle, run a cycle as soon as a motion command arrives (at least half '
          'a period after the last) and restart the schedule from it, instead of waiting for the next tick',
          read_only=True),
    Param('mode', _D.mode, 'normal, or thesis (open-loop J^T (J J^T)^-1 v, for comparison)',
          choices=('normal', 'thesis')),
    Param('status_rate', 50.0, 'servo/status publish rate (also published on every code change)', 'Hz',
          (1.0, 1000.0), read_only=True),
    Param('incoming_command_timeout', _D.incoming_command_timeout, 'commands older than this (header stamp) '
          'bring a smooth halt', 's', (0.001, 10.0)),
    Param('max_linear_speed', _D.max_linear_speed, 'clip of the commanded linear speed', 'm/s', (0.001, 2.0)),
    Param('max_angular_speed', _D.max_angular_speed, 'clip of the commanded angular speed', 'rad/s', (0.001, 10.0)),
    Param('position_gain', _D.position_gain, 'anti-drift feedback on the position error against the reference',
          '1/s', (0.0, 100.0)),
    Param('orientation_gain', _D.orientation_gain, 'anti-drift feedback on the orientation error', '1/s',
          (0.0, 100.0)),
    Param('max_reference_error', _D.max_reference_error, 'a larger pose error restarts the reference', 'm',
          (1e-4, 1.0)),
    Param('hold_arm_angle', _D.hold_arm_angle, 'hold/steer the arm angle in the null space'),
    Param('arm_angle_gain', _D.arm_angle_gain, 'feedback on the arm-angle error', '1/s', (0.0, 100.0)),
    Param('damping_threshold', _D.damping_threshold, 'damping starts below this smallest singular value', '',
          (1e-6, 1.0)),
    Param('max_damping', _D.max_damping, 'damping factor at a zero singular value', '', (0.0, 1.0)),
    Param('singularity_lower', _D.singularity_lower, 'condition number (along the motion) of the executed task '
          'where deceleration starts', '', (1.0, 1e6)),
    Param('singularity_hard', _D.singularity_hard, 'condition number (along the motion) of the executed task '
          'where the motion halts', '', (1.0, 1e6)),
    Param('held_arm_angle_singularity_multiplier', _D.held_arm_angle_singularity_multiplier, 'with the arm '
          'angle held, the two thresholds above apply to the condition number of [J; J_psi] times this', '',
          (1.0, 100.0)),
    Param('elbow_singularity_lower', _D.elbow_singularity_lower, 'condition number (along the motion) of the '
          'wrist-centre position task (stretched/folded elbow) where deceleration starts', '', (1.0, 1e6)),
    Param('elbow_singularity_hard', _D.elbow_singularity_hard, 'condition number of the wrist-centre position '
          'task where the motion halts', '', (1.0, 1e6)),
    Param('leaving_singularity_multiplier', _D.leaving_singularity_multiplier, 'both thresholds are multiplied '
          'by this when the motion leads away from the singularity', '', (1.0, 100.0)),
    Param('joint_limit_margins', list(_D.joint_limit_margins), 'stop distance inside each position limit', 'rad',
          (0.0, 1.0)),
    Param('joint_limit_slowdown', list(_D.joint_limit_slowdown), 'zone before the stop point in which the '
          'approach speed falls to zero', 'rad', (0.0, 2.0)),
    Param('velocity_limit_scale', _D.velocity_limit_scale, 'fraction of the model velocity limits', '',
          (0.01, 1.0)),
    Param('acceleration_limit_scale', _D.acceleration_limit_scale, 'fraction of the model acceleration limits',
          '', (0.01, 1.0)),
    Param('jerk_limit_scale', _D.jerk_limit_scale, 'fraction of the model jerk limits', '', (0.01, 1.0)),
    Param('cartesian_linear_acceleration', _D.cartesian_linear_acceleration, 'twist ramp: linear acceleration '
          'per axis', 'm/s^2', (0.01, 100.0)),
    Param('cartesian_linear_jerk', _D.cartesian_linear_jerk, 'twist ramp: linear jerk per axis', 'm/s^3',
          (0.1, 10000.0)),
    Param('cartesian_angular_acceleration', _D.cartesian_angular_acceleration, 'twist ramp: angular '
          'acceleration per axis', 'rad/s^2', (0.01, 1000.0)),
    Param('cartesian_angular_jerk', _D.cartesian_angular_jerk, 'twist ramp: angular jerk per axis', 'rad/s^3',
          (0.1, 100000.0)),
    Param('pose_linear_tolerance', _D.pose_linear_tolerance, 'pose target reached within this distance', 'm',
          (1e-6, 0.1)),
    Param('pose_angular_tolerance', _D.pose_angular_tolerance, 'pose target reached within this angle', 'rad',
          (1e-6, 1.0)),
    Param('pose_gain', _D.pose_gain, 'pose tracking gain', '1/s', (0.01, 100.0)),
    Param('tracking_gain', _D.tracking_gain, 'joint-space feedback on the arm\'s tracking error (the commanded '
          'state at the measurement\'s stamp minus the measurement), added to the published velocity; 0: off',
          '1/s', (0.0, 100.0)),
    Param('resync_tolerance', _D.resync_tolerance, 'commanded state reset to joint_states beyond this '
          'difference', 'rad', (1e-4, 1.0)),
    Param('arm_angle_rate_timeout', _D.arm_angle_rate_timeout, 'arm-angle rate older than this counts as zero',
          's', (0.001, 10.0)),
    Param('joint_state_timeout', 0.5, 'no joint_states for this long: NO_JOINT_STATE, no command', 's',
          (0.01, 10.0)),
    Param('command_position', True, 'normal mode: fill command/velocity\'s position with the commanded state '
          '(a position + velocity command: the driver servos the arm to it on its own cycle); false, and always '
          'in thesis mode: velocity only'),
    Param('switch_driver_mode', True, 'ask the driver for VELOCITY mode when the first motion command arrives'),
    Param('invalid_status_hold', 0.5, 'the status reports INVALID_COMMAND this long after a refusal', 's',
          (0.0, 10.0)),
)

#: Schema names that map 1:1 onto ServoParams fields.
_CORE_FIELDS = tuple(p.name for p in SCHEMA if hasattr(_D, p.name))


class ServoNode(Node):
    """The servo node (module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('servo', **kwargs)
        declare(self, SCHEMA)
        cfg = values(self, SCHEMA)
        self.model = load_model(cfg['model_preset'])
        self._period = 1.0 / float(cfg['rate'])
        self._status_period = 1.0 / float(cfg['status_rate'])
        self._cfg = cfg
        sys.setswitchinterval(float(cfg['gil_switch_interval']))
        self.servo = Servo(self._core_params(cfg), self.model, self._period)
        self._lock = threading.Lock()
        self._command = ServoCommand()
        self._measured: np.ndarray | None = None
        self._measured_time = -math.inf
        self._measured_stamp = -math.inf
        self._pause_request: bool | None = None
        self._invalid = 0
        self._invalid_time = -math.inf
        self._invalid_message = ''
        self._params_dirty = False
        self._mode_requested = False
        self._cmd_pub = self.create_publisher(JointState, names.COMMAND_VELOCITY, names.COMMAND_PUB_QOS)
        self._status_pub = self.create_publisher(ServoStatus, names.SERVO_STATUS, names.STATE_QOS)
        # The streams (commands, joint_states) arrive on an input node that the loop thread spins
        # between its cycles: their callbacks and the cycles share one thread, so neither waits for
        # the other's interpreter lock, and a command that finds the servo idle starts its cycle at
        # once, at the loop's priority. This node's own executor keeps the service, the parameters
        # and the driver's mode client.
        # Its name from this node's, whatever the remapping (a global __node rule would otherwise give
        # both nodes one name); global topic remaps reach it, node-prefixed ones for this node do not.
        input_name = f'{self.get_name()}_input'
        self._input = Node(input_name, namespace=self.get_namespace(), context=self.context,
                           cli_args=['--ros-args', '-r', f'__node:={input_name}'], start_parameter_services=False)
        self._input.create_subscription(TwistStamped, names.SERVO_TWIST, self._on_twist, names.COMMAND_QOS)
        self._input.create_subscription(JointState, names.SERVO_JOINT_JOG, self._on_jog, names.COMMAND_QOS)
        self._input.create_subscription(PoseStamped, names.SERVO_POSE, self._on_pose, names.COMMAND_QOS)
        self._input.create_subscription(Float64, names.SERVO_ARM_ANGLE_RATE, self._on_arm_angle_rate,
                                        names.COMMAND_QOS)
        self._input.create_subscription(JointState, names.JOINT_STATES, self._on_joint_states, names.COMMAND_QOS)
        self._input_executor = SingleThreadedExecutor(context=self.context)
        self._input_executor.add_node(self._input)
        self.create_service(SetBool, names.SERVO_PAUSE, self._on_pause)
        self._mode_client = self.create_client(SetMode, names.SET_MODE)
        self.add_post_set_parameters_callback(self._on_params_set)
        # Loop statistics (seconds).
        self.periods: list[float] = []
        self.computes: list[float] = []
        self._stop = threading.Event()
        self._cycle_on_command = bool(cfg['cycle_on_command'])
        # Loop state (the loop thread's alone: the input callbacks run on it too).
        self._next_t = self._last_t = self._last_stats = time.monotonic()
        self._last_status = -math.inf
        self._last_code = None
        self._publish_tail = 0
        self._idle = True
        # Commands stored so far, and as many as the last cycle saw: an idle servo with nothing new
        # cycles only at status_rate (its cycles otherwise hold the interpreter lock for nothing).
        self._command_seq = 0
        self._seen_seq = 0
        self._last_idle_cycle = -math.inf
        self._thread = threading.Thread(target=self._loop, name='servo-loop', daemon=True)
        self._thread.start()
        self.get_logger().info(f'servo running at {cfg["rate"]:.0f} Hz, mode {cfg["mode"]}')

    # ------------------------------------------------------------------ parameters
    @staticmethod
    def _core_params(cfg: dict) -> ServoParams:
        kw = {n: cfg[n] for n in _CORE_FIELDS}
        kw['joint_limit_margins'] = tuple(float(x) for x in cfg['joint_limit_margins'])
        kw['joint_limit_slowdown'] = tuple(float(x) for x in cfg['joint_limit_slowdown'])
        return ServoParams(**kw)

    def _on_params_set(self, params) -> None:
        with self._lock:
            self._cfg = values(self, SCHEMA)
            self._params_dirty = True

    # ------------------------------------------------------------------ callbacks: convert, validate, store
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self, header) -> float:
        """The command's time: its stamp, or the arrival time for a zero stamp.

        Raises:
            MessageError: a stamp further in the future than ``incoming_command_timeout`` (another
                clock, or this one stepped back): its age would never reach the timeout.
        """
        ns = time_to_ns(header.stamp)
        now = self._now()
        if ns == 0:
            return now
        future = future_stamp_error(ns * 1e-9, now, self._cfg['incoming_command_timeout'])
        if future:
            raise MessageError(future)
        return ns * 1e-9

    def _refuse(self, what: str, reason: str) -> None:
        with self._lock:
            self._invalid += 1
            self._invalid_time = self._now()
            self._invalid_message = f'{what} refused: {reason}'
        self.get_logger().warning(f'{what} refused: {reason}', throttle_duration_sec=1.0)

    def _store(self, cmd: ServoCommand) -> None:
        with self._lock:
            prev = self._command
            cmd.arm_angle_rate, cmd.arm_angle_rate_stamp = prev.arm_angle_rate, prev.arm_angle_rate_stamp
            self._command = cmd
            self._command_seq += 1
        if self._cycle_on_command:
            self._cycle_now()

    def _on_twist(self, msg: TwistStamped) -> None:
        frame = msg.header.frame_id or names.BASE_FRAME
        try:
            v = twist_to_array(msg.twist)
            if frame.lstrip('/') not in TWIST_FRAMES:
                raise MessageError(f'unknown frame {frame!r}; expected one of {list(TWIST_FRAMES)}')
            stamp = self._stamp(msg.header)
        except MessageError as exc:
            self._refuse('twist', str(exc))
            return
        self._store(ServoCommand(kind=CommandKind.TWIST, stamp=stamp, twist=v, frame=frame.lstrip('/')))

    def _on_jog(self, msg: JointState) -> None:
        try:
            idx, vel = joint_field(msg, 'velocity', self.model.joint_names)
            stamp = self._stamp(msg.header)
        except MessageError as exc:
            self._refuse('joint_jog', str(exc))
            return
        qd = np.zeros(N_JOINTS)
        qd[idx] = vel
        self._store(ServoCommand(kind=CommandKind.JOINT_JOG, stamp=stamp, joint_velocity=qd))

    def _on_pose(self, msg: PoseStamped) -> None:
        frame = msg.header.frame_id or names.BASE_FRAME
        try:
            if frame.lstrip('/') != names.BASE_FRAME:
                raise MessageError(f'pose must be in {names.BASE_FRAME!r}, got {frame!r}')
            T = pose_to_matrix(msg.pose)
            stamp = self._stamp(msg.header)
        except MessageError as exc:
            self._refuse('pose', str(exc))
            return
        self._store(ServoCommand(kind=CommandKind.POSE, stamp=stamp, pose=T))

    def _on_arm_angle_rate(self, msg: Float64) -> None:
        if not math.isfinite(msg.data):
            self._refuse('arm_angle_rate', f'non-finite value {msg.data!r}')
            return
        now = self._now()
        with self._lock:
            self._command.arm_angle_rate = float(msg.data)
            self._command.arm_angle_rate_stamp = now
            self._command_seq += 1

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            q, _, _ = joint_state_arrays(msg, self.model.joint_names)
        except MessageError as exc:
            self.get_logger().warning(f'joint_states ignored: {exc}', throttle_duration_sec=5.0)
            return
        now = self._now()
        ns = time_to_ns(msg.header.stamp)
        with self._lock:
            self._measured = q
            self._measured_time = now
            self._measured_stamp = now if ns == 0 else ns * 1e-9

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        with self._lock:
            self._pause_request = bool(request.data)
        response.success = True
        response.message = 'paused' if request.data else 'resumed'
        return response

    # ------------------------------------------------------------------ the loop
    def _loop(self) -> None:
        """Cycles on the absolute-deadline schedule (:attr:`_next_t`), which an on-command cycle moves."""
        priority = int(self._cfg['realtime_priority'])
        refused = set_realtime(priority) if priority > 0 else ''
        if refused:
            self.get_logger().warning(f'servo loop at normal priority: {refused}')
        self._next_t = self._last_t = self._last_stats = self._last_spin = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            delay = self._next_t - now
            if 0 < delay < INPUT_SPIN_MIN:
                time.sleep(delay)  # too close to the deadline for a wait on the inputs (it costs ~0.15 ms)
                continue
            if delay > 0 or now - self._last_spin > self._period:
                # Input callbacks until the deadline (an on-command cycle may move it), then look again;
                # a loop behind its schedule still reads its inputs once a period.
                self._last_spin = now
                try:
                    self._input_executor.spin_once(timeout_sec=max(delay, 0.0))
                except ExternalShutdownException:
                    return
                except Exception as exc:  # noqa: BLE001 - an input callback must never end the loop
                    self.get_logger().error(f'servo input failed: {exc!r}', throttle_duration_sec=1.0)
                continue
            deadline = self._next_t
            now = time.monotonic()
            # far behind (a stall): restart the schedule instead of a catch-up burst
            self._next_t = now + self._period if now - deadline > 5 * self._period else deadline + self._period
            if (self._idle and self._command_seq == self._seen_seq and not self._params_dirty
                    and self._pause_request is None and now - self._last_idle_cycle < self._status_period):
                continue  # idle, nothing new: the next idle cycle at the status rate
            self._run_cycle(now)

    def _cycle_now(self) -> None:
        """The first motion command after idle: its cycle runs now (in the loop thread, which runs the
        input callbacks), unless the loop is moving or cycled less than half a period ago. The
        schedule restarts one period after this cycle."""
        now = time.monotonic()
        if self._idle and not self._stop.is_set() and now - self._last_t >= 0.5 * self._period:
            self._next_t = now + self._period
            self._run_cycle(now)

    def _run_cycle(self, t0: float) -> None:
        """One servo cycle at ``t0`` (in the loop thread)."""
        # The measured cycle (the driver applies each command until the next one arrives),
        # bounded: beyond the driver's own command timeout the arm has stopped anyway. After idle
        # (nothing commanded, cycles at the status rate) the nominal one: nothing moved meanwhile.
        was_idle = self._idle
        dt = self._period if was_idle else min(max(t0 - self._last_t, 0.25 * self._period), MAX_CYCLE)
        if not was_idle:
            self.periods.append(t0 - self._last_t)  # the loop's period while it commands motion
        else:
            self._last_idle_cycle = t0
        self._last_t = t0
        self._seen_seq = self._command_seq
        try:
            _code, self._publish_tail, self._last_status, self._last_code = self._cycle(
                dt, self._publish_tail, self._last_status, self._last_code)
        except Exception as exc:  # noqa: BLE001 - the loop must survive anything a cycle raises
            self.get_logger().error(f'servo cycle failed: {exc!r}', throttle_duration_sec=1.0)
        self._idle = self._publish_tail == 0
        self.computes.append(time.monotonic() - t0)
        if t0 - self._last_stats >= STATS_INTERVAL:
            self._last_stats = t0
            self._log_stats()

    def _log_stats(self) -> None:
        per = np.array(self.periods[1:]) * 1e3
        comp = np.array(self.computes) * 1e6
        if per.size:
            self.get_logger().info(
                f'loop: period median {np.median(per):.3f} ms, p99 {np.percentile(per, 99):.3f} ms, max '
                f'{per.max():.3f} ms; cycle compute median {np.median(comp):.0f} us, p99 '
                f'{np.percentile(comp, 99):.0f} us ({per.size} cycles)')
        self.periods.clear()
        self.computes.clear()

    def _cycle(self, dt: float, publish_tail: int, last_status: float, last_code) -> tuple:
        now = self._now()
        with self._lock:
            cmd = self._command
            cmd_copy = ServoCommand(cmd.kind, cmd.stamp, cmd.twist, cmd.frame, cmd.joint_velocity, cmd.pose,
                                    cmd.arm_angle_rate, cmd.arm_angle_rate_stamp)
            measured = self._measured
            measured_age = now - self._measured_time
            measured_stamp = self._measured_stamp
            pause = self._pause_request
            self._pause_request = None
            invalid, invalid_time, invalid_message = self._invalid, self._invalid_time, self._invalid_message
            dirty, cfg = self._params_dirty, self._cfg
            self._params_dirty = False
        if dirty:
            try:
                self.servo.apply_params(self._core_params(cfg))
            except ValueError as exc:
                self.get_logger().error(f'parameters not applied: {exc}')
        if pause is not None:
            self.servo.set_paused(pause)
        if measured is None or measured_age > cfg['joint_state_timeout']:
            code = ServoCode.NO_JOINT_STATE
            self._publish_status(now, code, 'no joint_states', '', invalid, None)
            return code, 0, now, code
        out = self.servo.step(cmd_copy, now, dt, measured, measured_stamp)
        active = out.active_input != '' and out.code not in (ServoCode.COMMAND_TIMEOUT, ServoCode.PAUSED)
        if active and cfg['switch_driver_mode'] and not self._mode_requested and self._mode_client.service_is_ready():
            self._mode_requested = True
            self._mode_client.call_async(SetMode.Request(mode=SetMode.Request.VELOCITY))
        if out.moving or active:
            publish_tail = int(0.1 / self._period) + 1  # keep publishing (zeros) a little after the motion
        if publish_tail > 0:
            publish_tail -= 1
            with_position = cfg['command_position'] and cfg['mode'] == 'normal'
            msg = fill_joint_state(JointState(), out.position if with_position else None, out.velocity, None,
                                   self.model.joint_names)
            msg.header.stamp = ns_to_time(int((now + self._period) * 1e9))  # the time the position is for
            self._cmd_pub.publish(msg)
        code, message = out.code, out.message
        if out.active_input == '' and cmd_copy.kind is CommandKind.NONE and code is ServoCode.OK:
            code, message = ServoCode.IDLE, 'no command yet'
        if now - invalid_time <= cfg['invalid_status_hold']:
            code, message = ServoCode.INVALID_COMMAND, invalid_message
        if code != last_code or now - last_status >= self._status_period:
            self._publish_status(now, code, message, out.active_input, invalid, out)
            last_status = now
        return code, publish_tail, last_status, code

    def _publish_status(self, now: float, code: ServoCode, message: str, active: str, invalid: int, out) -> None:
        st = ServoStatus()
        st.header.stamp = ns_to_time(int(now * 1e9))
        st.header.frame_id = names.BASE_FRAME
        st.code = int(code)
        st.message = message
        st.active_input = active
        st.invalid_commands = int(invalid)
        if out is not None:
            st.condition_number = float(out.condition_number)
            st.arm_angle = float(out.arm_angle)
            st.arm_angle_target = float(out.arm_angle_target)
            st.velocity_scale = float(out.velocity_scale)
            st.position_error = float(out.position_error)
            st.orientation_error = float(out.orientation_error)
        else:
            st.condition_number = st.arm_angle = st.arm_angle_target = math.nan
        self._status_pub.publish(st)

    def destroy_node(self) -> None:
        """Stop the loop thread, then destroy the input node and this one."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._input_executor.shutdown(timeout_sec=1.0)
        self._input.destroy_node()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the servo node until SIGINT (style.md item 4)."""
    return run_node(ServoNode, args, schema=SCHEMA)


if __name__ == '__main__':
    sys.exit(main())
