"""``omni_bridge``: the Phantom Omni teleoperation bridge (docs/nodes/omni_bridge.md).

Reads the device through one input profile (``input_profile``: ``crtk`` by default, ``saw``,
``omni_msgs`` through its standard-message mirror, ``geomagic_control`` in mm; topic names from
``pa10_msgs_py.names.OMNI_PROFILE_TOPICS``, conversions from :mod:`pa10_teleop.profiles`) and drives
the PA10: pose targets on ``servo/pose`` (default), the thesis's ``solve_ik`` per sample plus
``command/position`` (``output: ik_position``), or ``servo/twist`` in rate mode, each stamped with
its device sample; the arm-angle rate on ``servo/arm_angle_rate``. The force for the device goes
to the profile's force topic at ``force_rate``; the state on ``teleop/status``
(``pa10_msgs_py/TeleopStatus``). Services ``teleop/engage`` (std_srvs/SetBool) and ``teleop/reset``
(std_srvs/Trigger).

Callbacks (device, buttons, ``joint_states``, ``servo/status``, ``driver_state``, IK responses)
convert and store into the core (:class:`pa10_teleop.bridge.Bridge`) and wake the loop
(:class:`pa10_msgs_py.loop.PeriodicLoop`, SCHED_FIFO ``realtime_priority``), which runs the core
once per device sample and at least at ``force_rate``, publishing the commands and the force.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import threading
import time

import numpy as np
import rclpy.duration
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from pa10_kinematics import arm_angle, configuration_index, fk, global_configuration, load_model
from pa10_kinematics.model import available_presets
from pa10_msgs_py import names
from pa10_msgs_py.conversions import (
    MessageError,
    fill_joint_state,
    joint_state_arrays,
    matrix_to_pose,
    ns_to_time,
    pose_to_matrix,
    time_to_ns,
)
from pa10_msgs_py.loop import PeriodicLoop
from pa10_msgs_py.msg import DriverState, ServoStatus, TeleopStatus
from pa10_msgs_py.node_main import run_node
from pa10_msgs_py.params import Param, declare, values
from pa10_msgs_py.realtime import set_realtime
from pa10_msgs_py.srv import SetMode, SolveIK
from pa10_teleop.bridge import Bridge, BridgeParams, Command, DeviceSample, Rejection, TeleopState
from pa10_teleop.force import ForceParams
from pa10_teleop.mapping import rpy_matrix
from pa10_teleop.profiles import LENGTH_UNITS, PROFILES, from_profile, profile, vector_to_profile

_B, _F = BridgeParams(), ForceParams()
#: The servo codes under which the servo takes no pose or twist target.
SERVO_NOT_READY = {ServoStatus.NO_JOINT_STATE: 'servo has no joint_states', ServoStatus.PAUSED: 'servo paused'}
#: A servo/status (50 Hz) or the newest joint_states older than this means the node is gone [s]
#: (a live servo's status was measured 0.5 s late on a loaded machine).
STATUS_TIMEOUT = 1.0

SCHEMA = (
    Param('input_profile', 'crtk', 'device driver family: crtk (omni_base, SI), saw (omni_hd, m), omni_msgs '
          '(standard-message mirror, omni_drv), geomagic_control (omni_hd, mm)', read_only=True,
          choices=tuple(PROFILES)),
    Param('frame_id', '', 'expected header.frame_id of the device pose; empty: the profile\'s (crtk omni_base, '
          'saw base, omni_msgs map, geomagic_control world)', read_only=True),
    Param('pose_unit', '', 'unit of the device pose when the driver is not set up as its family\'s default; '
          'empty: the profile\'s (m; geomagic_control mm). An omni_msgs driver with units: m publishes km',
          read_only=True, choices=('', 'm', 'mm', 'km')),
    Param('saw_front_back', False, 'saw: button topics arm/front and arm/back (the 2025 names)', read_only=True),
    Param('mode', _B.mode, 'position (relative scaled), rate, or hybrid (position inside the bubble, rate '
          'outside)', read_only=True, choices=('position', 'rate', 'hybrid')),
    Param('output', _B.output, 'servo_pose (servo/pose targets) or ik_position (the thesis: solve_ik per '
          'sample, command/position); rate mode always sends servo/twist', read_only=True,
          choices=('servo_pose', 'ik_position')),
    Param('scale', list(_B.scale), 'robot metres per device metre, per device axis (omni_base x, y, z)', '',
          (0.01, 20.0), read_only=True),
    Param('alignment_rpy', [0.0, 0.0, 0.0], 'R_align (omni_base axes → pa10_base_link axes) as roll, pitch, '
          'yaw', 'rad', (-math.pi, math.pi), read_only=True),
    Param('rotation_scale', _B.rotation_scale, 'fraction of the device rotation applied to the flange', '',
          (0.0, 2.0), read_only=True),
    Param('orientation_lock', _B.orientation_lock, 'keep the flange orientation of the engage', read_only=True),
    Param('engage_mode', _B.engage_mode, 'toggle (a held press engages, the next disengages) or hold (a '
          'deadman: engaged while held)', read_only=True, choices=('toggle', 'hold')),
    Param('engage_button', _B.engage_button, 'the engage button (2 = white/back)', '', (1, 2), read_only=True),
    Param('clutch_button', _B.clutch_button, 'the clutch button (1 = grey/front)', '', (1, 2), read_only=True),
    Param('engage_hold', _B.engage_hold, 'a press engages (or toggles off) when held this long', 's',
          (0.0, 5.0), read_only=True),
    Param('button_stuck_time', _B.button_stuck_time, 'a button held longer than this is reported stuck (a stuck '
          'engage button disengages)', 's', (0.5, 600.0), read_only=True),
    Param('stale_timeout', _B.stale_timeout, 'a sample older than this is refused; no valid sample for this '
          'long disengages', 's', (0.005, 1.0), read_only=True),
    Param('glitch_threshold', _B.glitch_threshold, 'a jump above this in one sample is a glitch (unless the '
          'next samples confirm it)', 'm', (0.0005, 0.1), read_only=True),
    Param('max_device_distance', _B.max_device_distance, 'a position farther than this from the workspace '
          'centre is a unit error (millimetres sent as metres)', 'm', (0.3, 100.0), read_only=True),
    Param('lowpass_cutoff', _B.lowpass_cutoff, 'low-pass of the device pose; 0 = off', 'Hz', (0.0, 500.0),
          read_only=True),
    Param('max_linear_speed', _B.max_linear_speed, 'step cap of the commanded flange position', 'm/s',
          (0.001, 2.0), read_only=True),
    Param('max_angular_speed', _B.max_angular_speed, 'step cap of the commanded flange orientation', 'rad/s',
          (0.001, 20.0), read_only=True),
    Param('workspace_centre', list(_B.workspace_centre), 'centre of the device workspace box (omni_base)', 'm',
          (-0.3, 0.3), read_only=True),
    Param('workspace_half_extents', list(_B.workspace_half_extents), 'half extents of the workspace box: '
          'boundary spring outside it', 'm', (0.005, 0.3), read_only=True),
    Param('deadman_margin', _B.deadman_margin, 'beyond the workspace box by more than this disengages', 'm',
          (0.0, 0.3), read_only=True),
    Param('rate_gain', _B.rate_gain, 'rate and hybrid modes: robot speed per device offset', '1/s',
          (0.01, 20.0), read_only=True),
    Param('rate_max_speed', _B.rate_max_speed, 'rate and hybrid modes: largest speed', 'm/s', (0.001, 0.5),
          read_only=True),
    Param('bubble_semi_axes', list(_B.bubble_semi_axes), 'hybrid mode: semi-axes of the position bubble '
          '(omni_base)', 'm', (0.005, 0.3), read_only=True),
    Param('arm_angle_mode', _B.arm_angle_mode, 'hold (the engage arm angle), set (steer to arm_angle) or roll '
          '(the stylus roll drives the arm-angle rate)', read_only=True, choices=('hold', 'set', 'roll')),
    Param('arm_angle', _B.arm_angle, 'arm angle to steer to (arm_angle_mode set)', 'rad', (-math.pi, math.pi)),
    Param('arm_angle_gain', _B.arm_angle_gain, 'arm-angle rate per rad of error (set) or of roll (roll)', '1/s',
          (0.0, 10.0), read_only=True),
    Param('force_feedback', _B.force_feedback, 'send forces to the device (off: zeros)', read_only=True),
    Param('boundary_stiffness', _F.boundary_stiffness, 'workspace-boundary spring', 'N/m', (0.0, 500.0),
          read_only=True),
    Param('tracking_stiffness', _F.tracking_stiffness, 'PA10 tracking-error spring (per device-scaled metre)',
          'N/m', (0.0, 200.0), read_only=True),
    Param('damping', _F.damping, 'viscous damping (position mode)', 'N*s/m', (0.0, 10.0), read_only=True),
    Param('force_cap', _F.cap, 'largest force norm', 'N', (0.0, 3.3), read_only=True),
    Param('force_rms_limit', _F.rms_limit, 'largest 1 s RMS of the force', 'N', (0.0, 3.3), read_only=True),
    Param('force_ramp', _F.ramp, 'force ramp-in after engage', 's', (0.0, 5.0), read_only=True),
    Param('force_rate', _B.force_rate, 'force publish rate (also the loop tick)', 'Hz', (100.0, 1000.0),
          read_only=True),
    Param('status_rate', 20.0, 'teleop/status publish rate (also on every change)', 'Hz', (1.0, 200.0),
          read_only=True),
    Param('model_preset', 'pa10_7c', 'robot model preset (pa10_model.yaml)', read_only=True,
          choices=available_presets()),
    Param('realtime_priority', 35, 'SCHED_FIFO priority of the loop thread (below the servo\'s 40); 0: normal '
          'scheduling', '', (0, 98), read_only=True),
)


def bridge_params(c: dict) -> BridgeParams:
    """The core's settings from the node's parameters."""
    force = ForceParams(boundary_stiffness=c['boundary_stiffness'], tracking_stiffness=c['tracking_stiffness'],
                        damping=c['damping'], cap=c['force_cap'], rms_limit=c['force_rms_limit'],
                        ramp=c['force_ramp'])
    same = ('mode', 'output', 'rotation_scale', 'orientation_lock', 'engage_mode', 'engage_button', 'clutch_button',
            'engage_hold', 'button_stuck_time', 'stale_timeout', 'glitch_threshold', 'max_device_distance',
            'lowpass_cutoff', 'max_linear_speed', 'max_angular_speed', 'deadman_margin', 'rate_gain', 'rate_max_speed',
            'arm_angle_mode', 'arm_angle', 'arm_angle_gain', 'force_feedback', 'force_rate')
    return BridgeParams(scale=tuple(c['scale']), alignment=rpy_matrix(c['alignment_rpy']),
                        workspace_centre=tuple(c['workspace_centre']),
                        workspace_half_extents=tuple(c['workspace_half_extents']),
                        bubble_semi_axes=tuple(c['bubble_semi_axes']), force=force, **{k: c[k] for k in same})


class OmniBridge(Node):
    """The teleop bridge node (module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('omni_bridge', **kwargs)
        declare(self, SCHEMA)
        c = self.cfg = values(self, SCHEMA)
        self.model = load_model(c['model_preset'])
        self.bridge = Bridge(bridge_params(c))
        self.prof = profile(c['input_profile'])
        self.frame_id = c['frame_id'] or self.prof.frame_id
        self.pose_unit = LENGTH_UNITS[c['pose_unit']] if c['pose_unit'] else None
        self.topics = dict(names.OMNI_PROFILE_TOPICS[c['input_profile']])
        if c['input_profile'] == 'saw' and c['saw_front_back']:
            self.topics['buttons'] = names.SAW_RENAMED_BUTTONS
        self.ik = c['output'] == 'ik_position' and c['mode'] != 'rate'
        self._lock = threading.Lock()
        self._js: JointState | None = None
        self._js_new = False
        self._q: np.ndarray | None = None
        self._servo: tuple[float, int] | None = None
        self._driver: tuple[float, DriverState] | None = None
        self._new_sample = False
        self._ik_busy = False
        self._ik_pending: Command | None = None
        self._mode_requested = False
        self._ik_result: tuple[Command, object] | None = None
        self._next_force = 0.0
        self._last_status = -math.inf
        self.process_times: list[float] = []
        self._make_interfaces()
        self.create_service(SetBool, names.TELEOP_ENGAGE, self._on_engage)
        self.create_service(Trigger, names.TELEOP_RESET, self._on_reset)
        self.add_post_set_parameters_callback(self._on_params)
        period = 1.0 / c['force_rate']
        self._loop = PeriodicLoop('omni-bridge', period, self._step, idle_timeout=period,
                                  realtime_priority=int(c['realtime_priority']), on_error=self._loop_error)
        self._loop.start()
        # The executor thread (this one) runs the input callbacks and shares the interpreter lock with
        # the loop: at normal priority, preempted while it holds the lock, it stalled the loop for a
        # time slice (measured: 50-140 ms gaps in the stream on a loaded machine).
        prio = int(c['realtime_priority'])
        refused = set_realtime(prio) if prio > 0 else ''
        if refused:
            self.get_logger().warning(f'running at normal priority: {refused}')
        self.get_logger().info(f'omni_bridge: input {c["input_profile"]}, mode {c["mode"]}, output '
                               f'{"servo_twist" if c["mode"] == "rate" else c["output"]}')

    def _loop_error(self, exc: BaseException) -> bool:
        self.get_logger().error(f'bridge cycle failed: {exc!r}', throttle_duration_sec=1.0)
        return True

    def _make_interfaces(self) -> None:
        n, t = self, self.topics
        n.create_subscription(PoseStamped, t['pose'], self._on_pose, names.COMMAND_QOS)
        if len(t['buttons']) == 1:
            n.create_subscription(Joy, t['buttons'][0], self._on_buttons, names.TRAJECTORY_QOS)
        else:
            for i, topic in enumerate(t['buttons'], start=1):
                n.create_subscription(Joy, topic, lambda m, i=i: self._on_button(i, m), names.TRAJECTORY_QOS)
        n.create_subscription(JointState, names.JOINT_STATES, self._on_joint_states, names.FEEDBACK_QOS)
        n.create_subscription(ServoStatus, names.SERVO_STATUS, self._on_servo_status, names.FEEDBACK_QOS)
        n.create_subscription(DriverState, names.DRIVER_STATE, self._on_driver_state, names.FEEDBACK_QOS)
        self._ik_client = n.create_client(SolveIK, names.SOLVE_IK)
        self._mode_client = n.create_client(SetMode, names.SET_MODE)
        q = names.COMMAND_PUB_QOS
        self.pose_pub = self.create_publisher(PoseStamped, names.SERVO_POSE, q)
        self.twist_pub = self.create_publisher(TwistStamped, names.SERVO_TWIST, q)
        self.psi_pub = self.create_publisher(Float64, names.SERVO_ARM_ANGLE_RATE, q)
        self.position_pub = self.create_publisher(JointState, names.COMMAND_POSITION, q)
        self.force_pub = self.create_publisher(WrenchStamped, t['force'], q)
        self.status_pub = self.create_publisher(TeleopStatus, names.TELEOP_STATUS, names.STATE_QOS)

    # ------------------------------------------------------------------ callbacks: convert and store
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_pose(self, msg: PoseStamped) -> None:
        now = self._now()
        stamp = time_to_ns(msg.header.stamp) * 1e-9
        with self._lock:
            if msg.header.frame_id.lstrip('/') != self.frame_id:
                self.bridge.reject(Rejection.WRONG_FRAME, f'{msg.header.frame_id!r}, expected {self.frame_id!r}',
                                   now)
                return
            try:
                T = pose_to_matrix(msg.pose)
            except MessageError as exc:
                why = Rejection.NON_FINITE if 'non-finite' in str(exc) else Rejection.BAD_QUATERNION
                self.bridge.reject(why, str(exc), now)
                return
            p, R = from_profile(self.prof, T[:3, 3], T[:3, :3], self.pose_unit)
            self._new_sample = self.bridge.sample(DeviceSample(stamp, p, R), now) or self._new_sample
        if self._new_sample:
            self._loop.wake()

    def _button_stamp(self, msg: Joy) -> float:
        ns = time_to_ns(msg.header.stamp)
        return ns * 1e-9 if ns else self._now()

    def _on_button(self, index: int, msg: Joy) -> None:
        if len(msg.buttons) >= 1:
            with self._lock:
                self.bridge.button(index, msg.buttons[0] != 0, self._button_stamp(msg))

    def _on_buttons(self, msg: Joy) -> None:
        if len(msg.buttons) >= 2:
            t = self._button_stamp(msg)
            with self._lock:
                self.bridge.button(1, msg.buttons[0] != 0, t)
                self.bridge.button(2, msg.buttons[1] != 0, t)

    def _on_joint_states(self, msg: JointState) -> None:
        self._js, self._js_new = msg, True

    def _on_servo_status(self, msg: ServoStatus) -> None:
        self._servo = (self._now(), msg.code)

    def _on_driver_state(self, msg: DriverState) -> None:
        self._driver = (self._now(), msg)

    def _on_engage(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        with self._lock:
            self.bridge.request(engage=bool(request.data))
        response.success, response.message = True, 'engage requested' if request.data else 'disengage requested'
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            self.bridge.request(reset=True)
        response.success, response.message = True, 'reset requested'
        return response

    def _on_params(self, params) -> None:
        for p in params:
            if p.name == 'arm_angle':
                with self._lock:
                    self.bridge.p = dataclasses.replace(self.bridge.p, arm_angle=float(p.value))

    # ------------------------------------------------------------------ the loop
    def _step(self, mono: float) -> bool:
        """One cycle: after a device sample (woken) or at the force rate. Always idle: the next cycle
        comes with the next sample, or after one force period."""
        tick = mono >= self._next_force
        if tick:
            period = 1.0 / self.cfg['force_rate']
            self._next_force = max(self._next_force + period, mono + 0.5 * period)
        changed = self._cycle(tick)
        self._ik_output()
        if changed or (tick and mono - self._last_status >= 1.0 / self.cfg['status_rate']):
            self._last_status = mono
            self._publish_status()
        return False

    def _cycle(self, tick: bool) -> bool:
        t0 = time.perf_counter()
        now = self._now()
        if self._js_new and (tick or self.bridge.state is TeleopState.ALIGNING):
            self._robot_state()  # at the force rate: the tracking force and the engage pose need no more
        with self._lock:
            self.bridge.robot_status(*self._readiness(now))
            sample = self._new_sample
            self._new_sample = False
            out = self.bridge.step(now)
            force = self.bridge.force_step(now) if tick else None
        for line in out.transitions:
            self.get_logger().info(line)
        for line in out.logs:
            self.get_logger().warning(line, throttle_duration_sec=1.0)
        if out.command is not None:
            self._send(out.command)
        if sample:
            self.process_times.append(time.perf_counter() - t0)
        if force is not None:
            self._publish_force(force)
        return out.changed

    def _robot_state(self) -> None:
        self._js_new = False
        msg = self._js
        try:
            q, _, _ = joint_state_arrays(msg, self.model.joint_names)
        except MessageError as exc:
            self.get_logger().warning(f'joint_states ignored: {exc}', throttle_duration_sec=5.0)
            return
        self._q = q
        T = fk(q, self.model)
        psi = arm_angle(q, self.model)
        with self._lock:
            self.bridge.robot(T, psi, time_to_ns(msg.header.stamp) * 1e-9)

    def _readiness(self, now: float) -> tuple[bool, str, str]:
        """(ready, why not, fault) of the PA10 command path.

        The driver's state says whether it is faulted, disabled or in which mode; whether the arm is
        alive comes from its joint_states (the servo's status reports them missing): the driver
        publishes driver_state from a normal-priority timer, measured silent for up to 3.6 s on a
        loaded machine while its joint_states kept coming.
        """
        d = self._driver[1] if self._driver is not None else None
        if d is not None and (d.fault or d.estop_latched):
            return False, 'driver fault', d.fault_message or 'e-stop latched'
        if d is not None and not d.enabled:
            return False, 'driver disabled', ''
        if now - self.bridge.robot_stamp > STATUS_TIMEOUT:
            return False, 'no recent joint_states', ''
        if self.ik:
            if d is None:
                return False, 'no driver_state yet', ''
            if d.mode != DriverState.MODE_POSITION:
                self._request_position_mode()
                return False, 'driver not in POSITION mode', ''
            return True, '', ''
        if self._servo is None or now - self._servo[0] > STATUS_TIMEOUT:
            return False, 'no servo/status', ''
        if self._servo[1] in SERVO_NOT_READY:
            return False, SERVO_NOT_READY[self._servo[1]], ''
        return True, '', ''

    def _request_position_mode(self) -> None:
        if not self._mode_requested and self._mode_client.service_is_ready():
            self._mode_requested = True
            self._mode_client.call_async(SetMode.Request(mode=SetMode.Request.POSITION))

    # ------------------------------------------------------------------ outputs
    def _send(self, cmd: Command) -> None:
        stamp = ns_to_time(int(round(cmd.stamp * 1e9)))
        if cmd.kind == 'twist':
            m = TwistStamped()
            m.header.stamp, m.header.frame_id = stamp, names.BASE_FRAME
            v = cmd.twist
            m.twist.linear.x, m.twist.linear.y, m.twist.linear.z = (float(x) for x in v[:3])
            m.twist.angular.x, m.twist.angular.y, m.twist.angular.z = (float(x) for x in v[3:])
            self.twist_pub.publish(m)
        elif self.ik:
            self._solve(cmd)
            return
        else:
            m = PoseStamped()
            m.header.stamp, m.header.frame_id = stamp, names.BASE_FRAME
            m.pose = matrix_to_pose(cmd.T)
            self.pose_pub.publish(m)
        if math.isfinite(cmd.arm_angle_rate):
            self.psi_pub.publish(Float64(data=float(cmd.arm_angle_rate)))

    def _solve(self, cmd: Command) -> None:
        """The thesis path: one solve_ik per sample (the newest waits while one is in flight)."""
        if self._ik_busy:
            self._ik_pending = cmd
            return
        if not self._ik_client.service_is_ready() or self._q is None:
            self.get_logger().warning('solve_ik not available: sample dropped', throttle_duration_sec=1.0)
            return
        req = SolveIK.Request(target=matrix_to_pose(cmd.T), arm_angle=float(cmd.arm_angle),
                              arm_angle_mode=SolveIK.Request.FIXED,
                              configuration=configuration_index(global_configuration(self._q)),
                              seed=[float(x) for x in self._q])
        self._ik_busy = True
        fut = self._ik_client.call_async(req)
        fut.add_done_callback(lambda f, c=cmd: self._on_ik(f, c))

    def _on_ik(self, fut, cmd: Command) -> None:
        self._ik_result = (cmd, fut.result())
        self._loop.wake()

    def _ik_output(self) -> None:
        """Publish a solve_ik answer (in the loop), then send the newest sample that waited."""
        if self._ik_result is None:
            return
        (cmd, res), self._ik_result = self._ik_result, None
        self._ik_busy = False
        if res is not None and res.success:
            m = fill_joint_state(JointState(), res.positions, None, None, self.model.joint_names)
            m.header.stamp = ns_to_time(int(round(cmd.stamp * 1e9)))
            self.position_pub.publish(m)
        else:
            why = res.message if res is not None else 'no response'
            self.get_logger().warning(f'solve_ik failed, the arm holds: {why}', throttle_duration_sec=1.0)
        pending, self._ik_pending = self._ik_pending, None
        if pending is not None:
            self._solve(pending)

    def _publish_force(self, f_base: np.ndarray) -> None:
        f = vector_to_profile(self.prof, f_base)
        m = WrenchStamped()
        m.header.stamp, m.header.frame_id = self.get_clock().now().to_msg(), self.prof.force_frame
        m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = (float(x) for x in f)
        self.force_pub.publish(m)

    def _publish_status(self) -> None:
        with self._lock:
            b = self.bridge
            st = TeleopStatus()
            now = self._now()
            st.header.stamp = ns_to_time(int(now * 1e9))
            st.state, st.reason = int(b.state), b.reason
            st.robot_ready, st.robot_why = b.robot_ready, b.robot_why
            st.transition_stamp = ns_to_time(int(b.transition_time * 1e9))
            st.input_profile, st.mode = self.cfg['input_profile'], self.cfg['mode']
            st.output = 'servo_twist' if self.cfg['mode'] == 'rate' else self.cfg['output']
            if b.last is not None:
                st.last_sample_stamp = ns_to_time(int(b.last.stamp * 1e9))
                st.sample_age = now - b.last.stamp
            if b.filtered is not None:
                st.device_position.x, st.device_position.y, st.device_position.z = (float(x) for x in b.filtered.p)
            st.button1, st.button2 = b.buttons[1].stable, b.buttons[2].stable
            st.button_stuck = b.buttons[1].stuck or b.buttons[2].stuck
            st.force.x, st.force.y, st.force.z = (float(x) for x in b.force)
            if b.cmd_T is not None and b.robot_T is not None and b.state is TeleopState.ENGAGED:
                st.tracking_error = float(np.linalg.norm(b.cmd_T[:3, 3] - b.robot_T[:3, 3]))
            st.samples_accepted = b.accepted
            st.samples_rejected = sum(b.counts.values())
            st.stale_samples = b.counts[Rejection.STALE]
            st.non_finite_samples = b.counts[Rejection.NON_FINITE]
            st.unit_errors = b.counts[Rejection.UNITS]
            st.glitches = b.counts[Rejection.GLITCH]
            st.frame_errors = b.counts[Rejection.WRONG_FRAME]
            st.capped_steps = b.capped_steps
            st.last_rejection = b.last_rejection
        self.status_pub.publish(st)

    def destroy_node(self) -> None:
        """Stop the loop, send three zero forces (the drivers hold the last one), destroy the node."""
        self._loop.stop()
        for _ in range(3):
            self._publish_force(np.zeros(3))
        self.force_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=0.5))
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the bridge until SIGINT or SIGTERM."""
    return run_node(OmniBridge, args, schema=SCHEMA)


if __name__ == '__main__':
    sys.exit(main())
