"""The driver's command logic: modes, limits and safety latches, one servo cycle at a time.

:class:`Controller` turns the active command (stored by the ROS callbacks) and the last measured
:class:`~pa10_driver.backend.ArmState` into the next :class:`~pa10_driver.backend.AxisCommand`. It has
no thread and no clock of its own: :class:`pa10_driver.servo_loop.ServoLoop` calls
:meth:`Controller.compute` every cycle with the time and the (clamped) cycle duration, and the node
calls the ``command_*`` / mode / latch methods. Both sides hold the loop's lock while they do.

The PA10 takes speed commands, so POSITION, TRAJECTORY and HOLD are speed commands
``q̇_ref + K_p (q_ref − q)`` around a jerk-limited ruckig reference (a stamped, consistent stream of
position targets, like the thesis's 10 ms IK samples, is followed by extrapolating the latest
sample with the stream's velocity instead); VELOCITY is the commanded speed, acceleration-limited,
and when the command also carries the sender's commanded positions (position + velocity, as the
servo node sends), the speed ``q̇_cmd + K_p (q_cmd + q̇_cmd (t − t_cmd) − q)`` that servos the arm to
the sender's commanded state at the driver's own cycle (so the arm follows it whatever the timing of
the stream); EFFORT puts the commanded axes in torque mode.

Safety rules (issue 4): wrong-mode commands are refused and counted; speed and torque commands are
clamped to the limits and position targets to the limits minus ``limit_margin``; inside that
margin a speed towards the limit is scaled down to zero at the limit, and a torque towards it is
replaced by a stop; a stale VELOCITY/EFFORT stream (nothing for ``command_timeout``) brings the arm
to a stop within the acceleration limits, then holds; e-stop brakes at once and stays latched until
:meth:`reset`; a backend fault (fault text, alarm codes, 3 missed replies in a row) brakes and
latches until :meth:`reset`.

No rclpy (core module). Units: rad, rad/s, N·m, s; arrays ``(7,)`` in the order S1 … W2.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from pa10_driver import safety
from pa10_driver.backend import N_AXES, ArmState, AxisCommand, AxisMode
from pa10_driver.trajectory import ReferenceGenerator, waypoint_velocities

#: The PA10 controller stops after this many cycles without a command (pa10_arcnet_protocol.md
#: 4.1); the driver treats as many missed replies in a row as a fault.
MISSED_REPLIES_FAULT = 3

#: A position stream is extrapolated for at most this many of its own intervals after the latest
#: sample (rides out a late sample or a stalled cycle; after the stream's end the arm overshoots
#: along the tangent by at most that long, then returns jerk-limited to the last sample and holds).
STREAM_HORIZON_INTERVALS = 5.0


class Mode(enum.IntEnum):
    """Command modes (values of ``DriverState.mode`` and ``SetMode.Request.mode``)."""

    HOLD = 0
    POSITION = 1
    VELOCITY = 2
    EFFORT = 3
    TRAJECTORY = 4


@dataclasses.dataclass
class ControllerConfig:
    """Tunable settings (the node's parameters of the same names).

    Attributes:
        cycle_period: Nominal servo cycle [s].
        command_timeout: A VELOCITY/EFFORT stream older than this is stale [s].
        limit_margin: Width of the zone before each position limit [rad].
        position_gain: K_p of the position loop around the reference [1/s].
        max_dt_factor: The controller integrates at most this many nominal cycles per call (a late
            cycle never produces a jump).
        velocity_position_tolerance: A position + velocity command whose position is farther than
            this from the arm on some axis is followed as a speed only (counted as clamped) [rad].
        velocity_position_max_correction: Bound of the position term ``position_gain·(q_ref − q)``
            of a position + velocity command, per axis [rad/s]: a reference that engages away from
            the arm (after a stop, a stall of the sender) pulls it back at most this fast.
    """

    cycle_period: float = 0.002
    command_timeout: float = 0.1
    limit_margin: float = 0.05
    position_gain: float = 20.0
    max_dt_factor: float = 5.0
    velocity_position_tolerance: float = 0.02
    velocity_position_max_correction: float = 0.1


@dataclasses.dataclass
class Counters:
    """Command statistics since start (DriverState fields of the same names)."""

    commands_accepted: int = 0
    commands_rejected: int = 0
    commands_wrong_mode: int = 0
    commands_clamped: int = 0
    command_timeouts: int = 0
    last_rejection: str = ''


class CommandRefused(ValueError):
    """A command or request the driver refuses; ``reason`` says why."""


@dataclasses.dataclass(frozen=True)
class PreparedTrajectory:
    """A validated trajectory, clamped to the limits, with its waypoint velocities (see :func:`prepare_trajectory`).

    Attributes:
        idx: ``(k,)`` axes named by the trajectory.
        times: ``(n,)`` [s]. positions, velocities: ``(n, k)`` [rad, rad/s].
        clamped: Some value was clamped to a limit.
    """

    idx: np.ndarray
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    clamped: bool


def prepare_trajectory(idx: np.ndarray, times: np.ndarray, positions: np.ndarray, velocities: np.ndarray | None,
                       q_min: np.ndarray, q_max: np.ndarray, v_max: np.ndarray, limit_margin: float,
                       ) -> PreparedTrajectory:
    """Validate and clamp a trajectory and derive its waypoint velocities; no controller state.

    The costly part of a trajectory command, so that a caller can run it outside the loop lock
    (the driver node does, in its own process).

    Args:
        idx: ``(k,)`` axes named; times ``(n,)`` [s]; positions ``(n, k)`` [rad]; velocities ``(n, k)``
            [rad/s] or ``None`` (central differences, zero at the ends).
        q_min, q_max, v_max: ``(7,)`` limits; limit_margin: positions are clamped this far inside [rad].

    Raises:
        CommandRefused: times not non-decreasing or negative.
    """
    idx = np.asarray(idx, dtype=int)
    times = np.asarray(times, dtype=float)
    if len(times) and (np.any(np.diff(times) < 0) or times[0] < 0):
        raise CommandRefused('trajectory refused: time_from_start must be non-decreasing and >= 0')
    pos, clamped = safety.clamp_positions(np.asarray(positions, dtype=float).reshape(len(times), len(idx)),
                                          q_min[idx], q_max[idx], limit_margin)
    if velocities is None:
        vel = waypoint_velocities(times, pos, v_max[idx])
    else:
        vel, c2 = safety.clamp(np.asarray(velocities, dtype=float).reshape(pos.shape), v_max[idx])
        clamped = clamped or c2
    return PreparedTrajectory(idx, times, pos, vel, bool(clamped))


@dataclasses.dataclass(frozen=True)
class ControllerStatus:
    """A copy of the controller's state for reporting (``DriverState`` fields of the same names).

    Attributes:
        mode: The mode in force (:class:`Mode` value).
        requested_mode: The mode requested for the next cycle, else ``mode``.
        enabled: Servo power on and brakes released (no latch).
        estop_latched, fault_latched: The latches.
        fault_message: Text of the latched fault, or ''.
        command_timed_out: A VELOCITY/EFFORT stream went stale and the arm was stopped.
        trajectory_active: A trajectory runs.
        counters: A copy of the command :class:`Counters`.
        config: A copy of the :class:`ControllerConfig`.
    """

    mode: int
    requested_mode: int
    enabled: bool
    estop_latched: bool
    fault_latched: bool
    fault_message: str
    command_timed_out: bool
    trajectory_active: bool
    counters: Counters
    config: ControllerConfig


class Controller:
    """Mode state machine and per-cycle command computation.

    Args:
        model: The :class:`pa10_kinematics.Pa10Model` (limits).
        config: :class:`ControllerConfig`.
        enabled: Start with servo power on and brakes released.
    """

    def __init__(self, model, config: ControllerConfig | None = None, enabled: bool = False) -> None:
        self.model = model
        self.config = config or ControllerConfig()
        self.q_min = np.asarray(model.q_min, dtype=float)
        self.q_max = np.asarray(model.q_max, dtype=float)
        self.v_max = np.asarray(model.velocity_limits, dtype=float)
        self.a_max = np.asarray(model.acceleration_limits, dtype=float)
        self.tau_max = np.asarray(model.effort_limits, dtype=float)
        self.gen = ReferenceGenerator(self.v_max, self.a_max, np.asarray(model.jerk_limits, dtype=float),
                                      self.config.cycle_period)
        self.counters = Counters()
        self.mode = Mode.HOLD
        self._pending_mode: Mode | None = Mode.HOLD
        self.enabled = bool(enabled)
        self.estop_latched = False
        self.fault_latched = False
        self.fault_message = ''
        self.command_timed_out = False
        self.clear_alarms_requested = False
        self._missed_in_row = 0
        self._fault_grace = 0
        self._pos_target = np.zeros(N_AXES)
        self._pos_stream: tuple[float, float | None, np.ndarray] | None = None
        self._pos_follow: tuple[float, np.ndarray, np.ndarray, float] | None = None
        self._vel_target = np.zeros(N_AXES)
        self._vel_out = np.zeros(N_AXES)
        # Position + velocity commands: the sender's commanded positions, at _vel_ref_time, on the
        # axes of _vel_ref_axes (the others follow their speed only).
        self._vel_ref = np.zeros(N_AXES)
        self._vel_ref_axes = np.zeros(N_AXES, dtype=bool)
        self._vel_ref_time = 0.0
        self._eff_target = np.zeros(N_AXES)
        self._eff_active = np.zeros(N_AXES, dtype=bool)
        self._last_command_time: float | None = None
        self._stopping = False
        self._holding = True  # speed axes follow the generator's reference
        self._q = np.zeros(N_AXES)
        self._qd = np.zeros(N_AXES)
        self._have_state = False

    # ------------------------------------------------------------------------------- reporting
    def status(self) -> ControllerStatus:
        """A :class:`ControllerStatus` copy (safe to hand to another thread or process)."""
        return ControllerStatus(
            mode=int(self.mode), requested_mode=int(self.effective_mode),
            enabled=bool(self.enabled and not self.brakes_engaged),
            estop_latched=self.estop_latched, fault_latched=self.fault_latched, fault_message=self.fault_message,
            command_timed_out=self.command_timed_out, trajectory_active=bool(self.trajectory_active),
            counters=dataclasses.replace(self.counters), config=dataclasses.replace(self.config))

    def configure(self, **settings: float) -> None:
        """Change live settings (:class:`ControllerConfig` field names: ``command_timeout``, ...).

        Raises:
            CommandRefused: an unknown setting name.
        """
        fields = {f.name for f in dataclasses.fields(ControllerConfig)}
        unknown = sorted(set(settings) - fields)
        if unknown:
            raise CommandRefused(f'unknown controller settings {unknown}; expected some of {sorted(fields)}')
        for name, value in settings.items():
            setattr(self.config, name, float(value))

    # ------------------------------------------------------------------------------- requests
    @property
    def effective_mode(self) -> Mode:
        """The mode in force, or the one requested for the next cycle."""
        return self._pending_mode if self._pending_mode is not None else self.mode

    @property
    def brakes_engaged(self) -> bool:
        """True when the next command brakes (disabled, e-stop or fault)."""
        return not self.enabled or self.estop_latched or self.fault_latched

    @property
    def trajectory_active(self) -> bool:
        """True while a trajectory runs."""
        return self.mode == Mode.TRAJECTORY and self.gen.trajectory_active

    def request_mode(self, mode: int) -> int:
        """Switch mode, starting from a hold at the current position (the last measured state).

        Returns:
            The mode now in force or requested for the next cycle (:attr:`effective_mode`).

        Raises:
            CommandRefused: unknown mode, or e-stop / fault latched.
        """
        try:
            m = Mode(int(mode))
        except ValueError as exc:
            raise CommandRefused(f'unknown mode {mode}; expected one of {[x.value for x in Mode]}') from exc
        self._refuse_if_latched()
        self._switch(m)
        return int(self.effective_mode)

    def _switch(self, m: Mode) -> None:
        """Enter mode ``m`` now, from a hold at the last measured state (so that a command sent
        right after the switch is kept), or at the next cycle when braked or before any state."""
        if self._have_state and not self.brakes_engaged:
            self.mode = m
            self._pending_mode = None
            self._restart_from(self._q, self._qd)
        else:
            self._pending_mode = m

    def enable(self) -> None:
        """Servo power on, brakes released; hold at the current position.

        Raises:
            CommandRefused: e-stop or fault latched (call :meth:`reset` first).
        """
        self._refuse_if_latched()
        if not self.enabled:
            self.enabled = True
            self._switch(self.effective_mode)

    def disable(self) -> None:
        """Brakes on, servo power off (at once)."""
        self.enabled = False

    def estop(self) -> None:
        """Brake at once and latch until :meth:`reset` (also disables)."""
        self.estop_latched = True
        self.enabled = False

    def reset(self) -> None:
        """Clear the e-stop and fault latches and the backend alarms; mode HOLD, still disabled."""
        self.estop_latched = False
        self.fault_latched = False
        self.fault_message = ''
        self._missed_in_row = 0
        self.clear_alarms_requested = True
        # The state of the next cycle was measured before the alarm clear reached the backend.
        self._fault_grace = 1
        self._pending_mode = Mode.HOLD

    def _refuse_if_latched(self) -> None:
        if self.estop_latched:
            raise CommandRefused('e-stop latched; call reset')
        if self.fault_latched:
            raise CommandRefused(f'backend fault latched ({self.fault_message}); call reset')

    # ------------------------------------------------------------------------------- commands
    def refuse(self, reason: str) -> None:
        """Count a malformed command (the node validates messages and calls this on failure)."""
        self.counters.commands_rejected += 1
        self.counters.last_rejection = reason

    def _accept(self, mode: Mode, what: str) -> None:
        if self.effective_mode != mode:
            self.counters.commands_wrong_mode += 1
            self.counters.last_rejection = f'{what} command refused in mode {self.effective_mode.name}'
            raise CommandRefused(self.counters.last_rejection)
        if self.brakes_engaged:
            reason = 'e-stop latched' if self.estop_latched else ('fault latched' if self.fault_latched else 'disabled')
            self.refuse(f'{what} command refused: {reason}')
            raise CommandRefused(self.counters.last_rejection)

    def _count(self, clamped: bool) -> None:
        self.counters.commands_accepted += 1
        if clamped:
            self.counters.commands_clamped += 1

    def command_position(self, idx: np.ndarray, q: np.ndarray, now: float | None = None,
                         stamp: float | None = None) -> None:
        """Position targets [rad] for the axes ``idx`` (POSITION mode), clamped to the margin.

        A single target is reached and held (the reference stops there). A *stream* of targets (the
        previous one less than ``command_timeout`` ago) is followed: the target velocity is the
        stream's finite difference (over the message stamps when both are set, else the arrival
        times), so the reference tracks the stream instead of stopping at every sample.

        Args:
            idx: ``(k,)`` axes.
            q: ``(k,)`` targets [rad].
            now: Arrival time [s] (monotonic), or ``None`` (no stream velocity).
            stamp: The message's header stamp [s], or ``None`` / 0 when unset.

        Raises:
            CommandRefused: wrong mode, or brakes engaged (counted).
        """
        self._accept(Mode.POSITION, 'position')
        target = self._pos_target.copy()
        target[idx] = q
        target, clamped = safety.clamp_positions(target, self.q_min, self.q_max, self.config.limit_margin)
        velocity = np.zeros(N_AXES)
        prev = self._pos_stream
        if now is not None and prev is not None:
            p_now, p_stamp, p_target = prev
            use_stamps = bool(stamp) and bool(p_stamp)
            dt = (stamp - p_stamp) if use_stamps else (now - p_now)  # type: ignore[operator]
            if 0.0 < dt <= self.config.command_timeout:
                velocity[idx] = (target[idx] - p_target[idx]) / dt
        self._pos_stream = None if now is None else (now, stamp, target.copy())
        self._pos_target = target
        # Follow the stream directly when it is consistent: the new sample lies where the
        # reference extrapolates to within what the acceleration limits cover in one interval,
        # and its velocity is within the limits. Anything else goes through the jerk-limited
        # generator (a single target, the first sample of a stream, a jump).
        follow = False
        if np.any(velocity) and prev is not None and now is not None:
            interval = now - prev[0]
            jump = np.abs(target - self.gen.q)
            follow = bool(np.all(np.abs(velocity) <= self.v_max) and
                          np.all(jump <= self.a_max * interval ** 2 + np.abs(velocity) * 2 * interval))
        if follow:
            horizon = min(STREAM_HORIZON_INTERVALS * interval, self.config.command_timeout)
            self._pos_follow = (now, target.copy(), velocity, horizon)  # compute() follows it
        else:
            self._pos_follow = None
            self.gen.set_target(target, velocity)
        self._count(clamped)

    def command_velocity(self, idx: np.ndarray, v: np.ndarray, now: float, position: np.ndarray | None = None,
                         position_time: float | None = None) -> None:
        """Joint speeds [rad/s] for the axes ``idx`` (VELOCITY mode), clamped to the limits.

        Args:
            idx: ``(k,)`` axes; v: ``(k,)`` speeds [rad/s]; now: arrival time [s] (monotonic).
            position: ``(k,)`` the sender's commanded positions [rad] at ``position_time`` (position +
                velocity), or ``None`` (speed only). The arm is then servoed to ``position + v (t −
                position_time)`` with ``position_gain``. A position farther than
                ``velocity_position_tolerance`` from the arm (or non-finite) is not used: the command is
                followed as a speed only and counted as clamped, so a stale or foreign position never
                makes the arm jump.
            position_time: When ``position`` holds [s] (same clock as ``now``); default ``now``.

        Raises:
            CommandRefused: wrong mode, or brakes engaged (counted).
        """
        self._accept(Mode.VELOCITY, 'velocity')
        v, clamped = safety.clamp(np.asarray(v, dtype=float), self.v_max[idx])
        self._vel_target[idx] = v
        self._vel_ref_axes[idx] = False
        if position is not None:
            pos = np.asarray(position, dtype=float).reshape(v.shape)
            t_pos = now if position_time is None else float(position_time)
            off = np.abs(pos + v * (now - t_pos) - self._q[idx])
            worst = float(np.max(off)) if np.all(np.isfinite(off)) else math.inf
            if worst <= self.config.velocity_position_tolerance:
                self._vel_ref = self._vel_ref_at(now)  # the other axes keep theirs, all dated now
                self._vel_ref[idx] = pos + v * (now - t_pos)
                self._vel_ref_axes[idx] = True
                self._vel_ref_time = now
            else:
                clamped = True
                self.counters.last_rejection = (
                    f'velocity command: position {worst:.3f} rad from the arm (tolerance '
                    f'{self.config.velocity_position_tolerance} rad): followed as a speed only')
        self._fresh_stream(now)
        self._count(clamped)

    def _vel_ref_at(self, now: float) -> np.ndarray:
        """The position + velocity reference extrapolated to ``now`` with the commanded speeds."""
        return self._vel_ref + self._vel_target * (now - self._vel_ref_time)

    def command_effort(self, idx: np.ndarray, tau: np.ndarray, now: float) -> None:
        """Joint torques [N·m] for the axes ``idx`` (EFFORT mode), clamped to the limits.

        Axes never named since the mode switch keep holding their position in speed mode.

        Raises:
            CommandRefused: wrong mode, or brakes engaged (counted).
        """
        self._accept(Mode.EFFORT, 'effort')
        tau, clamped = safety.clamp(np.asarray(tau, dtype=float), self.tau_max[idx])
        self._eff_target[idx] = tau
        self._eff_active[idx] = True
        self._fresh_stream(now)
        self._count(clamped)

    def command_trajectory(self, idx: np.ndarray, times: np.ndarray, positions: np.ndarray,
                           velocities: np.ndarray | None) -> None:
        """Follow a trajectory (TRAJECTORY mode), replacing a running one smoothly.

        :func:`prepare_trajectory` with this controller's limits, then :meth:`command_prepared_trajectory`
        (a caller holding the loop lock can prepare first, without it).

        Args:
            idx: ``(k,)`` axes named by the trajectory; the others keep their current target.
            times: ``(n,)`` time from start of each point [s], non-decreasing, ≥ 0.
            positions: ``(n, k)`` [rad] (clamped to the limits minus the margin).
            velocities: ``(n, k)`` [rad/s], or ``None`` to derive them (zero at the last point).
                An empty trajectory (n = 0) stops and holds.

        Raises:
            CommandRefused: wrong mode, brakes engaged, or times not increasing (counted).
        """
        try:
            prepared = prepare_trajectory(idx, times, positions, velocities, self.q_min, self.q_max, self.v_max,
                                          self.config.limit_margin)
        except CommandRefused as exc:
            self.refuse(str(exc))
            raise
        self.command_prepared_trajectory(prepared)

    def command_prepared_trajectory(self, trajectory: PreparedTrajectory) -> None:
        """Follow a :class:`PreparedTrajectory` (TRAJECTORY mode): O(n) array copies, nothing per point.

        Raises:
            CommandRefused: wrong mode or brakes engaged (counted).
        """
        self._accept(Mode.TRAJECTORY, 'trajectory')
        tr = trajectory
        n = len(tr.times)
        if n == 0:
            self.gen.set_target(self.gen.q)
            self._count(False)
            return
        full = np.empty((n, N_AXES))
        full[:] = self.gen.target  # the axes the trajectory does not name keep their target
        full[:, tr.idx] = tr.positions
        vel = np.zeros((n, N_AXES))
        vel[:, tr.idx] = tr.velocities
        vel[-1] = 0.0
        self.gen.set_waypoint_arrays(tr.times, full, vel)
        self._count(tr.clamped)

    def _fresh_stream(self, now: float) -> None:
        self._last_command_time = now
        self._holding = False
        self.command_timed_out = False
        if self._stopping:
            self._stopping = False
            self.command_timed_out = False  # the speed ramp continues from where the stop was
            if self.mode == Mode.EFFORT:
                self.gen.reset(self._q)  # axes not in torque mode hold where they are now

    # ------------------------------------------------------------------------------- the cycle
    def compute(self, state: ArmState, now: float, dt: float) -> AxisCommand:
        """Return the command for the next cycle.

        Args:
            state: The last measured state.
            now: Monotonic time [s] (same clock as the ``now`` of the command calls).
            dt: Time since the previous call [s] (clamped here to ``max_dt_factor`` cycles).
        """
        cfg = self.config
        dt = min(max(float(dt), 0.0), cfg.max_dt_factor * cfg.cycle_period)
        q = np.asarray(state.position, dtype=float)
        qd = np.asarray(state.velocity, dtype=float)
        self._q, self._qd = q, qd
        self._have_state = True
        self._check_fault(state)
        if self.brakes_engaged:
            self._restart_from(q, np.zeros(N_AXES))
            if self._pending_mode is None:
                self._pending_mode = self.mode
            cmd = AxisCommand.hold(brakes=True)
            cmd.servo_on[:] = self.enabled or self.estop_latched or self.fault_latched
            return cmd
        if self._pending_mode is not None:
            self.mode = self._pending_mode
            self._pending_mode = None
            self._restart_from(q, qd)
        mode_arr = np.full(N_AXES, AxisMode.SPEED, dtype=int)
        value = np.zeros(N_AXES)
        if self.mode in (Mode.VELOCITY, Mode.EFFORT):
            self._check_timeout(now, qd)
        if self._stopping:
            self._vel_out = safety.ramp_towards(self._vel_out, np.zeros(N_AXES), self.a_max, dt)
            v = self._vel_out
            if not np.any(v):
                self._stopping = False
                self._holding = True
                self.gen.reset(q)
        elif self.mode == Mode.VELOCITY and not self._holding:
            target = self._vel_target
            if np.any(self._vel_ref_axes):
                err = np.where(self._vel_ref_axes, self._vel_ref_at(now) - q, 0.0)
                bound = cfg.velocity_position_max_correction
                target = target + np.clip(cfg.position_gain * err, -bound, bound)
            self._vel_out = safety.ramp_towards(self._vel_out, target, self.a_max, dt)
            v = self._vel_out
        else:
            ref = self._follow_stream(now) if self.mode == Mode.POSITION and self._pos_follow else None
            q_ref, qd_ref = ref if ref is not None else self.gen.step(dt)
            v = qd_ref + cfg.position_gain * (q_ref - q)
            if self.mode == Mode.EFFORT and not self._holding:
                torque = self._eff_active
                into = safety.torque_pushes_into_limit(self._eff_target, qd, q, self.q_min, self.q_max,
                                                       cfg.limit_margin)
                torque = torque & ~into
                mode_arr[torque] = AxisMode.TORQUE
                value[torque] = self._eff_target[torque]
                v = np.where(into, 0.0, v)
        v, _ = safety.clamp(v, self.v_max)
        v, _ = safety.limit_speed_near_limits(v, q, self.q_min, self.q_max, self.v_max, cfg.limit_margin)
        speed = mode_arr == AxisMode.SPEED
        value[speed] = v[speed]
        return AxisCommand(mode=mode_arr, value=value, servo_on=np.ones(N_AXES, dtype=bool),
                           brake_on=np.zeros(N_AXES, dtype=bool))

    def _follow_stream(self, now: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Reference of a position stream: the latest target extrapolated with the stream velocity.

        ``q_ref = q_k + v_k (now − t_k)``, ``q̇_ref = v_k`` for at most
        :data:`STREAM_HORIZON_INTERVALS` stream intervals (and at most ``command_timeout``) after the
        sample; then the stream has ended and the jerk-limited generator brings the arm back to the
        stream's last sample, the last position commanded, and holds it there. The generator's state
        is kept equal to the stream reference, so that the return (or a later single target) starts
        smoothly from it.

        Returns:
            ``(q_ref, qd_ref)``, or ``None`` when the generator takes over.
        """
        t_cmd, base, v, horizon = self._pos_follow  # type: ignore[misc]
        age = now - t_cmd
        if age > horizon:
            # No new sample within the horizon: the stream has ended. Return (jerk-limited, from the
            # extrapolated reference state) to the last commanded position and hold it.
            self._pos_follow = None
            self.gen.set_target(self._pos_target)
            return None
        q_ref = base + v * max(age, 0.0)
        q_ref, _ = safety.clamp_positions(q_ref, self.q_min, self.q_max, self.config.limit_margin)
        self.gen.q, self.gen.qd, self.gen.qdd = q_ref, v.copy(), np.zeros(N_AXES)
        self.gen.active = False
        return q_ref, v

    def _restart_from(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Begin the (new) mode with a hold at ``q``, decelerating from ``qd`` jerk-limited."""
        hold = np.clip(q, self.q_min, self.q_max)
        self.gen.reset(hold, qd)
        if np.any(qd):
            self.gen.set_target(hold)
        self._pos_target = hold.copy()
        self._pos_stream = None
        self._pos_follow = None
        self._vel_target = np.zeros(N_AXES)
        self._vel_out = np.zeros(N_AXES)
        self._vel_ref_axes = np.zeros(N_AXES, dtype=bool)
        self._eff_target = np.zeros(N_AXES)
        self._eff_active = np.zeros(N_AXES, dtype=bool)
        self._last_command_time = None
        self._stopping = False
        self._holding = True
        self.command_timed_out = False

    def _check_timeout(self, now: float, qd: np.ndarray) -> None:
        if self._stopping or self._holding or self._last_command_time is None:
            return
        if now - self._last_command_time > self.config.command_timeout:
            self._stopping = True
            self.command_timed_out = True
            self._vel_ref_axes[:] = False
            self.counters.command_timeouts += 1
            if self.mode == Mode.EFFORT:
                self._vel_out = np.clip(qd, -self.v_max, self.v_max)
            self._eff_active[:] = False

    def latch_fault(self, reason: str) -> None:
        """Latch a fault from outside the controller (the loop's own failure): brakes until :meth:`reset`."""
        if not self.fault_latched:
            self.fault_latched = True
            self.fault_message = reason

    def _check_fault(self, state: ArmState) -> None:
        if self._fault_grace > 0:
            self._fault_grace -= 1
            return
        self._missed_in_row = self._missed_in_row + 1 if state.missed else 0
        reason = ''
        if state.fault:
            reason = state.fault
        elif np.any(np.asarray(state.alarm_codes) != 0):
            codes = {int(i): int(c) for i, c in enumerate(state.alarm_codes) if c}
            reason = f'servo alarm codes {codes}'
        elif state.comm_alarm_code:
            reason = f'communication alarm code {state.comm_alarm_code}'
        elif self._missed_in_row >= MISSED_REPLIES_FAULT:
            reason = f'{self._missed_in_row} missed replies in a row'
        if reason and not self.fault_latched:
            self.fault_latched = True
            self.fault_message = reason
