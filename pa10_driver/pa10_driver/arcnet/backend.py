"""The real PA10 controller as a :class:`~pa10_driver.backend.Backend`: ARCNET protocol over a transport.

Sequence (protocol spec 4.3, 4.4, with Orca's defects 5.5 fixed):

* :meth:`ArcnetBackend.open`: ``A`` for every axis in use, ``S``, one brakes-on ``C`` (its reply is
  the initial state; on an alarm the clear is tried once more), then ``E``: control is left
  stopped, so that a late start of the servo loop cannot trip the controller's watchdog.
* :meth:`ArcnetBackend.exchange` (every cycle): ``S`` first if control is stopped, then one ``C``
  with every count saturated, and the reply validated (spec 2.8). A missing, late or invalid reply
  never raises: the cycle is reported ``missed`` with the last known values, and after
  ``max_missed`` consecutive misses a fault is latched. Any alarm, an uncontrollable axis or lost
  servo power also latches a fault. While a fault is latched every axis is sent brakes-on, speed 0.
* :meth:`ArcnetBackend.clear_alarms`: ``A`` per axis, then ``S``; the fault latch is released and
  re-latched at once if the controller still reports an alarm.
* :meth:`ArcnetBackend.close`: brakes-on ``C``, servos-off ``C``, ``E``, close the transport.

``T`` is never sent (Q4). The open questions of spec section 7 that change what goes on the wire
(brake polarity Q1, the unused value field Q2, alarm-clear numbering Q3, ``cmd`` echo Q5, sequence
step Q7, gear ratios and reply torque side Q13) are fields of :class:`ArcnetConfig`.

Units at this interface: rad, rad/s, joint-side N·m; axis order S1 S2 S3 E1 E2 W1 W2.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pa10_driver.arcnet import protocol as p
from pa10_driver.arcnet.transport import RawArcnetTransport, Transport, TransportError, UdpTransport
from pa10_driver.backend import N_AXES, ArmState, AxisCommand, AxisMode, Backend, BackendError

_log = logging.getLogger('pa10_driver.arcnet')

#: Shortest interval between two protocol warnings in the log [s] (a flood would load the loop).
WARN_INTERVAL = 1.0

#: Slots the arm uses, per arm type (3.4: a 6C leaves slot 2, S3, zero).
SLOTS_IN_USE = {
    '7C': np.ones(p.N_SLOTS, dtype=bool),
    '6C': np.array([True, True, False, True, True, True, True]),
}


@dataclasses.dataclass
class ArcnetConfig:
    """Settings of the ARCNET backend (defaults from the protocol spec; see :data:`ARCNET_PARAMS`).

    Attributes:
        transport: ``'raw'`` (ARCNET interface) or ``'udp'`` (emulator or bridge).
        interface: ARCNET interface name for ``raw``.
        udp_host, udp_port: Peer for ``udp``.
        pc_node, controller_node: Node ids (0xFF, 0xFE).
        arm: ``'7C'`` or ``'6C'`` (slots in use).
        reply_timeout: Wait for a ``C`` reply [s]; keep ``(1 + retries) × reply_timeout`` below the cycle.
        retries: Resends (each with a new seq) of a ``C`` whose reply timed out or was invalid, per cycle.
        max_missed: Consecutive missed cycles that latch a fault (the controller brakes after 3).
        startup_timeout: Wait for replies to ``A``, ``S``, ``E`` and the start-up ``C`` [s].
        startup_retries: Resends of a start-up frame.
        gear_ratios: ``(7,)`` joint torque / motor torque (unknown, Q13).
        torque_mode: Allow torque-mode commands (off: a torque command brakes the axis and faults).
        reply_torque_motor_side: The reply's torque is motor-side (multiply by the gear ratio), Q13.
        brake_bit_engages: Servo command bit 0x0001 set = brake engaged (Q1).
        unused_field: ``'zero'`` or ``'same'`` (Orca): what goes in the value field the mode does not select (Q2).
        alarm_clear_base: Axis number sent in ``A`` for slot 0 (1 = Orca's driver, 0 = its test program), Q3.
        check_cmd_echo: Require the ``C`` reply to echo ``'C'`` (Q5).
        seq_start, seq_step: Sequence counter (Q7).
        stop_on_other_alarm: Set option bit 0x0010 on every axis (an alarm anywhere stops all).
        monitor_deadman: Set comm command bit 0x0008 (the controller monitors the dead-man switch).
        limit_horizon: Speed-mode guard: a speed that would pass a joint limit within this time is zeroed [s].
        torque_limit_margin: Torque-mode guard: within this distance of a limit [rad], torque towards
            it brakes the axis.
        power_grace_cycles: Cycles an axis may report power off after servo-on was commanded.
    """

    transport: str = 'udp'
    interface: str = 'arc0'
    udp_host: str = '127.0.0.1'
    udp_port: int = 47010
    pc_node: int = p.PC_NODE
    controller_node: int = p.CONTROLLER_NODE
    arm: str = '7C'
    reply_timeout: float = 0.0015
    retries: int = 0
    max_missed: int = 3
    startup_timeout: float = 0.05
    startup_retries: int = 3
    gear_ratios: Sequence[float] = (50.0,) * N_AXES
    torque_mode: bool = False
    reply_torque_motor_side: bool = True
    brake_bit_engages: bool = True
    unused_field: str = 'zero'
    alarm_clear_base: int = 1
    check_cmd_echo: bool = True
    seq_start: int = 1
    seq_step: int = 1
    stop_on_other_alarm: bool = False
    monitor_deadman: bool = False
    limit_horizon: float = 0.006
    torque_limit_margin: float = 0.05
    power_grace_cycles: int = 50

    def __post_init__(self) -> None:
        """Validate choices and shapes.

        Raises:
            ValueError: an unknown choice or a wrong length.
        """
        if self.transport not in ('raw', 'udp'):
            raise ValueError(f'arcnet transport {self.transport!r} is not raw or udp')
        if self.arm not in SLOTS_IN_USE:
            raise ValueError(f'arcnet arm {self.arm!r} is not one of {sorted(SLOTS_IN_USE)}')
        if self.unused_field not in ('zero', 'same'):
            raise ValueError(f'arcnet unused_field {self.unused_field!r} is not zero or same')
        g = np.asarray(self.gear_ratios, dtype=float)
        if g.shape != (N_AXES,) or not np.all(np.isfinite(g)) or np.any(g <= 0):
            raise ValueError(f'arcnet gear_ratios must be {N_AXES} positive numbers, got {list(self.gear_ratios)}')
        if self.reply_timeout <= 0 or self.startup_timeout <= 0 or self.max_missed < 1 or self.retries < 0:
            raise ValueError('arcnet timeouts must be > 0, max_missed >= 1, retries >= 0')

    @classmethod
    def from_params(cls, params: Mapping[str, Any], prefix: str = 'arcnet.') -> ArcnetConfig:
        """Build from a parameter dict (``{'arcnet.reply_timeout': 0.0015, ...}``); missing keys keep defaults."""
        kw = {}
        for f in dataclasses.fields(cls):
            key = prefix + f.name
            if key in params:
                v = params[key]
                kw[f.name] = tuple(v) if isinstance(v, list) else v
        return cls(**kw)


@dataclasses.dataclass
class ArcnetStats:
    """Counters of the backend since :meth:`ArcnetBackend.open` (read them; do not write).

    Attributes:
        exchanges: ``C`` exchanges attempted (one per cycle).
        replies: Valid ``C`` replies.
        missed: Cycles without a valid reply.
        consecutive_missed, max_consecutive_missed: Current and longest run of missed cycles.
        timeouts: Attempts that timed out.
        invalid: Attempts answered by an invalid frame (wrong seq, truncated, wrong cmd, too short).
        stale, foreign: Discarded frames (late reply of an older request; wrong src/dst).
        retries: Resends used.
        saturated: Count values that hit their field's range.
        guarded: Axis commands changed by the limit guard.
        rtt: The last round-trip times of valid ``C`` replies [s].
    """

    exchanges: int = 0
    replies: int = 0
    missed: int = 0
    consecutive_missed: int = 0
    max_consecutive_missed: int = 0
    timeouts: int = 0
    invalid: int = 0
    stale: int = 0
    foreign: int = 0
    retries: int = 0
    saturated: int = 0
    guarded: int = 0
    rtt: collections.deque = dataclasses.field(default_factory=lambda: collections.deque(maxlen=100000))


class ArcnetBackend(Backend):
    """The PA10 controller over ARCNET (raw socket) or over UDP (emulator, bridge).

    Args:
        model: A :class:`pa10_kinematics.Pa10Model` (joint names, limits, rated motor torques).
        config: The settings.
        transport: Use this transport instead of building one from ``config`` (tests).
        clock: Monotonic clock for stamps [s].
    """

    name = 'arcnet'

    def __init__(self, model: Any, config: ArcnetConfig | None = None, transport: Transport | None = None,
                 clock=time.monotonic) -> None:
        self.model = model
        self.config = config or ArcnetConfig()
        self._given_transport = transport
        self._transport: Transport | None = None
        self._clock = clock
        self._lock = threading.RLock()
        self._seq = p.SeqCounter(self.config.seq_start, self.config.seq_step)
        self._slots = SLOTS_IN_USE[self.config.arm]
        self._labels = tuple(model.joint_names)
        self._q_min = np.asarray(model.q_min, dtype=float)
        self._q_max = np.asarray(model.q_max, dtype=float)
        self._v_max = np.asarray(model.velocity_limits, dtype=float)
        self._tau_max = np.asarray(model.effort_limits, dtype=float)
        self._rated = np.asarray(model.rated_motor_torques, dtype=float)
        self._gear = np.asarray(self.config.gear_ratios, dtype=float)
        self._in_control = False
        self._fault = ''
        self._cleared_at_cycle = -1
        self._power_cycles = np.zeros(N_AXES, dtype=int)
        self._last = ArmState(position=np.zeros(N_AXES), velocity=np.zeros(N_AXES), effort=np.zeros(N_AXES),
                              brake_on=np.ones(N_AXES, dtype=bool))
        self.stats = ArcnetStats()
        self.last_error = ''
        self._last_warn = -math.inf
        self._suppressed = 0

    # --- Backend interface ---------------------------------------------------------------------

    def open(self) -> ArmState:
        """Clear alarms, start control, read the state with brakes on, then stop control again.

        Returns:
            The initial state (``fault`` set if the controller reports an alarm that two clears did
            not remove).

        Raises:
            BackendError: the transport cannot be opened, or the controller does not answer.
        """
        with self._lock:
            self._close_transport()
            try:
                self._transport = self._given_transport or self._make_transport()
            except TransportError as exc:
                raise BackendError(str(exc)) from exc
            self.stats = ArcnetStats()
            self._fault = ''
            self._in_control = False
            try:
                self._transport.drain()
            except TransportError as exc:
                self._close_transport()
                raise BackendError(f'the ARCNET transport is unusable: {exc}') from exc
            state = None
            for attempt in range(2):  # Orca repeats the start-up once on a fault (4.3)
                self._startup_clear('open')
                frame = self._transact_startup(p.CMD_MOTION, lambda s: p.encode_motion(
                    s, self._brakes_frame(), **self._addr()))
                if frame is None:
                    self._close_transport()
                    raise BackendError(f'the controller did not answer the start-up C ({self.last_error})')
                reply = p.decode_reply(frame)
                state = self._state_from_reply(reply, np.ones(N_AXES, dtype=bool))
                faults = p.describe_faults(reply, self._slots, self._labels)
                if not faults:
                    break
                _log.warning('start-up reply reports %s (attempt %d)', '; '.join(faults), attempt + 1)
                if attempt == 1:
                    self._latch('at start-up: ' + '; '.join(faults))
            self._end_control()
            assert state is not None
            state.fault = self._fault
            self._last = state
            return dataclasses.replace(state)

    def exchange(self, command: AxisCommand, dt: float) -> ArmState:
        """Send this cycle's ``C`` and return the decoded reply (never raises for a transient fault).

        Args:
            command: Per-axis mode, value (rad/s or joint N·m), servo and brake flags.
            dt: Time since the previous exchange [s] (unused: the controller keeps its own cycle).

        Returns:
            The measured state; ``missed`` when no valid reply came, ``fault`` while one is latched.
        """
        with self._lock:
            try:
                return self._exchange(command)
            except Exception as exc:  # noqa: BLE001 - the contract: report, never raise (brakes follow)
                return self._missed(f'internal error in the ARCNET exchange: {type(exc).__name__}: {exc}',
                                    count=False)

    def _exchange(self, command: AxisCommand) -> ArmState:
        """One cycle: ``S`` if control is stopped, then ``C`` and its validated reply (lock held)."""
        if self._transport is None:
            return self._missed('backend is not open', count=False)
        if not self._in_control and not self._start_control(in_loop=True):
            return self._missed(f'no reply to S ({self.last_error})')
        motion, brakes = self.encode_command(command)
        self.stats.exchanges += 1
        frame = self._transact(p.CMD_MOTION, lambda s: p.encode_motion(s, motion, **self._addr()),
                               self.config.reply_timeout, self.config.retries)
        if frame is None:
            return self._missed(self.last_error)
        self.stats.replies += 1
        self.stats.consecutive_missed = 0
        reply = p.decode_reply(frame)
        state = self._state_from_reply(reply, brakes)
        self._check_reply(reply, motion)
        state.fault = self._fault
        self._last = state
        return dataclasses.replace(state)

    def clear_alarms(self) -> None:
        """Send ``A`` for every axis in use, then ``S``, and release the fault latch.

        If the controller still reports an alarm, the next :meth:`exchange` latches the fault again
        ("could not clear"). If ``A`` or ``S`` gets no answer the fault stays latched.
        """
        with self._lock:
            if self._transport is None:
                return
            if self._startup_clear('reset') and self._start_control():
                _log.info('alarms cleared, control restarted')
                self._fault = ''
                self.stats.consecutive_missed = 0
                self._power_cycles[:] = 0
                self._cleared_at_cycle = self.stats.exchanges
            else:
                self._latch(f'could not clear alarms: {self.last_error}')

    def close(self) -> None:
        """Brakes on, servos off, ``E``, close the transport. Safe to call twice; never raises."""
        with self._lock:
            if self._transport is None:
                return
            try:
                if self._in_control:
                    brakes = self._brakes_frame()
                    self._transact_startup(p.CMD_MOTION, lambda s: p.encode_motion(s, brakes, **self._addr()))
                    off = self._brakes_frame()
                    off.words[:] = self._brake_word(np.ones(N_AXES, dtype=bool)) * self._slots
                    self._transact_startup(p.CMD_MOTION, lambda s: p.encode_motion(s, off, **self._addr()))
                    self._end_control()
            except TransportError as exc:
                _log.warning('error while stopping the controller: %s', exc)
            finally:
                self._close_transport()

    # --- Command encoding (pure apart from the counters) -----------------------------------------

    def encode_command(self, command: AxisCommand) -> tuple[p.MotionFrame, np.ndarray]:
        """Turn a joint-side command into wire counts: guards, limits, saturation, fault brakes.

        Returns:
            The motion frame and the ``(7,)`` effective brake flags.
        """
        cfg = self.config
        mode = np.asarray(command.mode, dtype=int)
        value = np.asarray(command.value, dtype=float)
        brake = np.asarray(command.brake_on, dtype=bool).copy()
        servo = np.asarray(command.servo_on, dtype=bool).copy()
        if mode.shape != (N_AXES,) or value.shape != (N_AXES,) or brake.shape != (N_AXES,) \
                or servo.shape != (N_AXES,):
            self._latch(f'malformed command (shapes {mode.shape}, {value.shape}, {brake.shape}, {servo.shape})')
            mode, value = np.zeros(N_AXES, dtype=int), np.zeros(N_AXES)
            brake, servo = np.ones(N_AXES, dtype=bool), np.ones(N_AXES, dtype=bool)
        finite = np.isfinite(value)
        value = np.where(finite, value, 0.0)
        brake |= ~finite  # a non-finite value (the servo loop should never pass one) brakes its axis
        torque_mode = mode == int(AxisMode.TORQUE)
        if np.any(torque_mode & self._slots) and not cfg.torque_mode:
            self._latch('torque command refused: torque mode is disabled (arcnet.torque_mode)')
        speed_cmd = np.zeros(N_AXES)
        torque_cmd = np.zeros(N_AXES)
        q = self._last.position
        # Speed mode: limit, then the look-ahead guard (zero a speed that would pass a limit).
        v = np.clip(value, -self._v_max, self._v_max)
        pred = q + v * cfg.limit_horizon
        outward = ((pred > self._q_max) & (v > 0)) | ((pred < self._q_min) & (v < 0))
        guard_v = outward & ~torque_mode
        v = np.where(guard_v, 0.0, v)
        speed_cmd[~torque_mode] = v[~torque_mode]
        # Torque mode: limit, brake an axis pushed towards a near limit (joint → motor side).
        tau = np.clip(value, -self._tau_max, self._tau_max)
        near = ((q > self._q_max - cfg.torque_limit_margin) & (tau > 0)) | \
               ((q < self._q_min + cfg.torque_limit_margin) & (tau < 0))
        guard_t = near & torque_mode
        brake |= guard_t
        torque_cmd[torque_mode] = tau[torque_mode] / self._gear[torque_mode]
        self.stats.guarded += int(np.count_nonzero((guard_v | guard_t) & self._slots))
        if self._fault or not cfg.torque_mode:
            # Faulted: every axis brakes at speed 0. Torque mode disabled: the torque axes do.
            stop = np.ones(N_AXES, dtype=bool) if self._fault else torque_mode
            brake |= stop
            speed_cmd[stop] = 0.0
            torque_cmd[stop] = 0.0
            torque_mode = torque_mode & ~stop
        sp_raw = speed_cmd * p.SPEED_COUNTS_PER_RAD_S
        tq_raw = torque_cmd / self._rated * p.TORQUE_COUNTS_PER_RATED
        speed_counts = p.speed_to_counts(speed_cmd)
        torque_counts = p.torque_to_counts(torque_cmd, self._rated)
        self.stats.saturated += int(np.count_nonzero((np.abs(sp_raw) > p.S16[1]) | (np.abs(tq_raw) > p.S16[1])))
        selected = np.where(torque_mode, torque_counts, speed_counts)
        if cfg.unused_field == 'same':
            speed_counts = torque_counts = selected
        else:
            speed_counts = np.where(torque_mode, 0, speed_counts)
            torque_counts = np.where(torque_mode, torque_counts, 0)
        words = self._brake_word(brake)
        words |= np.where(servo, p.SERVO_CMD_POWER, 0)
        words |= np.where(torque_mode, p.SERVO_CMD_TORQUE_MODE, 0)
        if cfg.stop_on_other_alarm:
            words |= p.SERVO_CMD_STOP_ON_OTHER_ALARM
        used = self._slots
        motion = p.MotionFrame(words=np.where(used, words, 0), torque=np.where(used, torque_counts, 0),
                               speed=np.where(used, speed_counts, 0),
                               comm_word=p.COMM_CMD_MONITOR_DEADMAN if cfg.monitor_deadman else 0)
        return motion, brake

    # --- internals ------------------------------------------------------------------------------

    def _make_transport(self) -> Transport:
        cfg = self.config
        if cfg.transport == 'raw':
            return RawArcnetTransport(cfg.interface)
        return UdpTransport(cfg.udp_host, int(cfg.udp_port))

    def _close_transport(self) -> None:
        if self._transport is not None:
            self._transport.close()
        self._transport = None
        self._in_control = False

    def _addr(self) -> dict[str, int]:
        return {'src': self.config.pc_node, 'dst': self.config.controller_node}

    def _brake_word(self, brake: np.ndarray) -> np.ndarray:
        engaged = brake if self.config.brake_bit_engages else ~brake
        return np.where(engaged, p.SERVO_CMD_BRAKE, 0).astype(np.int64)

    def _brakes_frame(self) -> p.MotionFrame:
        """Servos on, brakes engaged, speed 0, on the slots in use (brake polarity applied)."""
        f = p.MotionFrame.zeros()
        word = self._brake_word(np.ones(N_AXES, dtype=bool)) | p.SERVO_CMD_POWER
        f.words[:] = np.where(self._slots, word, 0)
        return f

    def _warn(self, text: str) -> None:
        """Log a protocol warning, at most once per :data:`WARN_INTERVAL` (the rest are counted)."""
        now = self._clock()
        if now - self._last_warn >= WARN_INTERVAL:
            extra = f' ({self._suppressed} similar suppressed)' if self._suppressed else ''
            _log.warning('%s%s', text, extra)
            self._last_warn, self._suppressed = now, 0
        else:
            self._suppressed += 1

    def _latch(self, text: str) -> None:
        if not self._fault:
            _log.error('ARCNET fault: %s', text)
            self._fault = text

    def _missed(self, why: str, count: bool = True) -> ArmState:
        if count:
            st = self.stats
            st.missed += 1
            st.consecutive_missed += 1
            st.max_consecutive_missed = max(st.max_consecutive_missed, st.consecutive_missed)
            if st.consecutive_missed >= self.config.max_missed:
                self._latch(f'no valid reply for {st.consecutive_missed} consecutive cycles ({why})')
        else:
            self._latch(why)
        state = dataclasses.replace(self._last, missed=True, fault=self._fault, stamp=self._clock())
        return state

    def _transact(self, cmd: int, build, timeout: float, retries: int) -> bytes | None:
        """Send a request and wait for its valid reply; resend with a new seq up to ``retries`` times.

        Returns:
            The reply frame, or ``None`` (reason in :attr:`last_error`).
        """
        assert self._transport is not None
        cfg = self.config
        for attempt in range(retries + 1):
            if attempt:
                self.stats.retries += 1
            # Whatever arrived before this request cannot be its reply: late answers to earlier
            # requests. Discard them now, so that a backlog never shifts the seq window.
            try:
                self.stats.stale += self._transport.drain()
            except TransportError as exc:
                self.last_error = str(exc)
            seq = self._seq.next()
            frame = build(seq)
            t0 = self._clock()
            try:
                self._transport.send(frame)
            except TransportError as exc:
                self.last_error = str(exc)
                continue
            deadline = t0 + timeout
            while True:
                remaining = deadline - self._clock()
                try:
                    got = self._transport.recv(max(0.0, remaining))
                except TransportError as exc:
                    self.last_error = str(exc)
                    break
                if got is None:
                    self.stats.timeouts += 1
                    self.last_error = f'no reply to {chr(cmd)} seq {seq} within {timeout * 1e3:.2f} ms'
                    break
                verdict = p.validate_reply(got, seq, cmd, cfg.pc_node, cfg.controller_node, cfg.check_cmd_echo)
                if verdict is p.ReplyCheck.OK:
                    if cmd == p.CMD_MOTION:
                        self.stats.rtt.append(self._clock() - t0)
                    return got
                if verdict is p.ReplyCheck.STALE:
                    self.stats.stale += 1
                    continue
                if verdict is p.ReplyCheck.FOREIGN:
                    self.stats.foreign += 1
                    continue
                self.stats.invalid += 1
                self.last_error = f'invalid reply to {chr(cmd)} seq {seq}: {verdict.value} ({len(got)} bytes)'
                self._warn(self.last_error)
                break
        return None

    def _transact_startup(self, cmd: int, build) -> bytes | None:
        return self._transact(cmd, build, self.config.startup_timeout, self.config.startup_retries)

    def _startup_clear(self, when: str) -> bool:
        """``A`` for every axis in use; then ``S``. Returns False if any went unanswered."""
        for k in np.flatnonzero(self._slots):
            axis = int(k) + self.config.alarm_clear_base
            if self._transact_startup(p.CMD_ALARM_CLEAR, lambda s, a=axis: p.encode_alarm_clear(
                    s, a, **self._addr())) is None:
                if when == 'open':
                    self._close_transport()
                    raise BackendError(f'the controller did not answer alarm clear of axis {axis} '
                                       f'({self.last_error})')
                return False
        if when == 'open' and not self._start_control():
            self._close_transport()
            raise BackendError(f'the controller did not answer S ({self.last_error})')
        return True

    def _start_control(self, in_loop: bool = False) -> bool:
        """Send ``S``; inside the servo loop with the cycle's reply timeout, else the start-up one."""
        build = lambda s: p.encode_start(s, **self._addr())  # noqa: E731
        if in_loop:
            ok = self._transact(p.CMD_START, build, self.config.reply_timeout, self.config.retries) is not None
        else:
            ok = self._transact_startup(p.CMD_START, build) is not None
        self._in_control = ok
        return ok

    def _end_control(self) -> None:
        self._transact_startup(p.CMD_END, lambda s: p.encode_end(s, **self._addr()))
        self._in_control = False

    def _state_from_reply(self, reply: p.Reply, brakes: np.ndarray) -> ArmState:
        used = self._slots
        effort = p.counts_to_torque(reply.torque, self._rated)
        if self.config.reply_torque_motor_side:
            effort = effort * self._gear  # motor → joint side (Orca did not, 5.5 item 5)
        powered = (reply.status & p.SERVO_ST_POWER_OFF) == 0
        return ArmState(
            position=np.where(used, p.counts_to_angle(reply.angle), 0.0),
            velocity=np.where(used, p.counts_to_speed(reply.speed), 0.0),
            effort=np.where(used, effort, 0.0),
            stamp=self._clock(),
            powered=np.where(used, powered, False),
            brake_on=np.asarray(brakes, dtype=bool).copy(),
            alarm_codes=np.where(used, reply.alarm_codes, 0).astype(int),
            comm_alarm_code=reply.comm_alarm_code,
            at_limit=np.where(used, (reply.status & (p.SERVO_ST_LIMIT_POS | p.SERVO_ST_LIMIT_NEG)) != 0, False),
            fault=self._fault,
            missed=False,
        )

    def _check_reply(self, reply: p.Reply, sent: p.MotionFrame) -> None:
        """Latch a fault for alarms, uncontrollable axes, and servo power lost while commanded on."""
        faults = p.describe_faults(reply, self._slots, self._labels)
        commanded_on = (sent.words & p.SERVO_CMD_POWER) != 0
        self._power_cycles = np.where(commanded_on, self._power_cycles + 1, 0)
        off = (reply.status & p.SERVO_ST_POWER_OFF) != 0
        lost = off & (self._power_cycles > self.config.power_grace_cycles) & self._slots
        faults += [f'{self._labels[k]} servo power lost' for k in np.flatnonzero(lost)]
        if faults:
            text = '; '.join(faults)
            if self.stats.exchanges - self._cleared_at_cycle <= 1:
                text = 'could not clear: ' + text
            self._latch(text)
