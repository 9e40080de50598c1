"""An emulated PA10 servo controller ("driver cabinet") that speaks the ARCNET protocol over UDP.

It stands in for the real controller in tests (``pa10_arcnet_protocol.md`` section 6): frames
exactly as on ARCNET (4-byte hard header included), one per UDP datagram; the controller state
machine (6.2: ``OFFLINE``, ``IDLE``, ``CONTROL``, ``STOPPED``); per-axis behaviour (6.3) on the
suite's arm physics (:class:`pa10_driver.sim.ArmPhysics`: speed loop, torque mode, brakes); its own
clock (6.4: the physics advances once per cycle in its own thread, whatever the frame rate), the
missed-cycle stop and the communication watchdog; and every fault-injection point of 6.5, on demand
(:meth:`ControllerEmulator.inject`), at a frame count or a time, from Python, from the command line
(``--faults``) or over a small JSON-over-UDP control channel.

Layers:

* :class:`ControllerEmulator`: the controller, no sockets, no threads. ``handle_frame(frame, now)``
  returns the replies to send (with their delays); ``tick(now)`` runs one control cycle. Unit tests
  drive it with a fake clock.
* :class:`EmulatorServer`: UDP socket, physics thread at the cycle, delayed-reply sender, control
  channel.
* :func:`main`: the ``arcnet_emulator`` executable (plain options or ``--ros-args -p name:=value``).

Choices where the spec offers several readings: the speed loop is the physics' own servo velocity
loop (a PI loop of configurable bandwidth, ``velocity_loop_gain``) rather than an ideal follower or a
first-order lag; commands arriving faster than one per cycle are all accepted and answered, and the
latest one in force at a tick is applied (the two readings of 6.4 coincide because the physics only
advances per tick); the watchdog time counts frames of any kind, the missed-cycle stop counts ``C``
frames only; a ``6C`` controller uses the 7C model with slot 2 unused.

Axis numbers in the fault API are slots 0..6 (S1..W2). No rclpy here.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import heapq
import json
import logging
import random
import select
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from pa10_driver.arcnet import protocol as p
from pa10_driver.arcnet.transport import Transport
from pa10_driver.backend import N_AXES, AxisCommand, AxisMode

_log = logging.getLogger('pa10_driver.emulator')

#: Entries kept in :attr:`ControllerEmulator.events` (a long injected delay logs every reply).
EVENT_LOG_LENGTH = 10000

#: Slots in use per controller type (a 6C leaves slot 2 zero).
SLOTS_IN_USE = {'7C': np.ones(N_AXES, dtype=bool), '6C': np.array([1, 1, 0, 1, 1, 1, 1], dtype=bool)}


class State:
    """Controller states (6.2)."""

    OFFLINE = 'OFFLINE'
    IDLE = 'IDLE'
    CONTROL = 'CONTROL'
    STOPPED = 'STOPPED'


@dataclasses.dataclass
class EmulatorConfig:
    """Everything the emulator needs (6.6); defaults from the protocol spec.

    Attributes:
        arm: ``'7C'`` or ``'6C'``.
        model_preset, dynamics: Robot model preset and dynamic parameter set for the physics.
        controller_node, pc_node: Own node id and the PC's (0xFE, 0xFF).
        cycle: Control cycle [s].
        missed_cycles: Cycles without a ``C`` after which ``CONTROL`` → ``STOPPED`` (brakes).
        watchdog: Time without any frame after which comm time-out alarms latch (servo 0xFF,
            comm 0x05) [s]; the stop after ``missed_cycles`` counts ``C`` frames only.
        latency, jitter: Reply delay and its uniform random spread [s].
        initial_positions: ``(7,)`` start angles [rad] (``None``: the model's ready pose).
        gear_ratios: ``(7,)`` joint / motor torque (shared with the driver's configuration, Q13).
        velocity_loop_gain: Bandwidth of the servo speed loop of the physics [1/s].
        integration_dt: Largest physics substep [s] (≤ 1 ms).
        viscous_friction: ``(7,)`` [N·m·s/rad].
        hard_stop_margin: Mechanical stops of the physics lie this far beyond the joint limits [rad].
        limit_alarm_margin: Past a joint limit by more than this raises alarm 0x08 [rad].
        overspeed_margin: Above (1 + margin) × speed limit raises alarm 0x0F [fraction].
        speed_deviation_alarm: Raise alarm 0x06 when a free speed-mode axis lags its command.
        speed_deviation_threshold, speed_deviation_time: By more than [rad/s] for longer than [s].
        comm_nominal: Communication-CPU status bits with nothing pressed (0x200C).
        deadman_held: The simulated dead-man switch is held at start (adds 0x0001).
        report_holding_torque: A braked axis reports its holding torque (else 0).
        servo_off_brakes: Servo bit clear holds the axis whatever the brake bit says.
        brake_bit_engages: Command bit 0x0001 set means brake engaged (Q1).
        alarm_to_idle: A latched alarm sends ``CONTROL`` to ``IDLE``.
        start_with_alarm: ``S`` with a latched alarm enters ``CONTROL`` anyway (that axis uncontrollable).
        stopped_resume_on_c: In ``STOPPED`` a fresh ``C`` resumes ``CONTROL`` (else ``S`` is needed).
        stopped_requires_clear: In ``STOPPED``, ``S`` resumes only after an ``A``.
        alarm_clear_base: Axis number of slot 0 in ``A`` (1: Orca's driver; 0: its test program), Q3.
        unused_field_rule: ``'ignore'``, ``'require_zero'`` or ``'require_same'``: frames violating it are
            answered but not applied (Q2).
        ignore_foreign: Drop frames whose ``dst`` is not ours or ``src`` not the PC's.
        reply_to_short: Answer too-short frames with the unchanged status (else drop them).
        reply_pad: Byte 3 of replies (``None``: random, to catch drivers that read it).
    """

    arm: str = '7C'
    model_preset: str = 'pa10_7c'
    dynamics: str = 'thesis'
    controller_node: int = p.CONTROLLER_NODE
    pc_node: int = p.PC_NODE
    cycle: float = 0.002
    missed_cycles: int = 3
    watchdog: float = 0.010
    latency: float = 0.0
    jitter: float = 0.0
    initial_positions: Sequence[float] | None = None
    gear_ratios: Sequence[float] = (50.0,) * N_AXES
    velocity_loop_gain: float = 300.0
    integration_dt: float = 0.0005
    viscous_friction: Sequence[float] = (0.0,) * N_AXES
    hard_stop_margin: float = 0.2
    limit_alarm_margin: float = 0.02
    overspeed_margin: float = 0.1
    speed_deviation_alarm: bool = True
    speed_deviation_threshold: float = 0.2
    speed_deviation_time: float = 0.05
    comm_nominal: int = p.COMM_ST_NOMINAL
    deadman_held: bool = False
    report_holding_torque: bool = True
    servo_off_brakes: bool = True
    brake_bit_engages: bool = True
    alarm_to_idle: bool = False
    start_with_alarm: bool = False
    stopped_resume_on_c: bool = True
    stopped_requires_clear: bool = False
    unused_field_rule: str = 'ignore'
    alarm_clear_base: int = 1
    ignore_foreign: bool = False
    reply_to_short: bool = False
    reply_pad: int | None = 0

    def __post_init__(self) -> None:
        """Validate choices.

        Raises:
            ValueError: unknown choice or non-positive timing.
        """
        if self.arm not in SLOTS_IN_USE:
            raise ValueError(f'arm {self.arm!r} is not 7C or 6C')
        if self.unused_field_rule not in ('ignore', 'require_zero', 'require_same'):
            raise ValueError(f'unused_field_rule {self.unused_field_rule!r} unknown')
        if self.cycle <= 0 or self.watchdog <= 0 or self.missed_cycles < 1:
            raise ValueError('cycle and watchdog must be > 0, missed_cycles >= 1')


#: Fault kinds of :meth:`ControllerEmulator.inject` and their parameters (6.5).
FAULT_KINDS: dict[str, str] = {
    'drop': 'n: drop the next n replies (controller off / cable cut)',
    'offline': 'on: state OFFLINE (no replies at all); off = power back on (restart to IDLE)',
    'delay': 'seconds, n (default: until cleared), jitter: delay replies',
    'wrong_seq': 'n: the next n replies echo a wrong seq',
    'stale': 'n: before each of the next n replies, send a copy with the previous seq',
    'truncate': 'n, length (default 40): the next n replies are cut to length bytes',
    'oversize': 'n, extra (default 10): the next n replies get extra bytes appended',
    'wrong_src': 'n: the next n replies carry a wrong src',
    'wrong_dst': 'n: the next n replies carry a wrong dst',
    'wrong_cmd': 'n: the next n replies echo a wrong cmd',
    'servo_alarm': 'axis, code, sticky (survives A): latch a servo alarm',
    'comm_alarm': 'code: latch a communication-CPU alarm',
    'temperature': 'on: power-supply temperature warning bit 0x0002',
    'limit_warning': 'axis, positive, on: angle-limit warning bit without an alarm',
    'estop': 'pressed: e-stop switch (alarm 0x11 on the comm word and every axis)',
    'deadman': 'held: dead-man switch (released while monitored: alarm 0x12)',
    'limit_switch': 'closed: limit switch (alarm 0x13)',
    'teaching_switch': 'closed: teaching switch bit 0x1000',
    'power_lost': 'axis, on: servo power lost on one axis (0x8000)',
    'uncontrollable': 'axis, on: axis not controllable (0x4000)',
    'arm_uncontrollable': 'on: arm not controllable (comm 0x4000)',
    'stuck': 'axis, on: the axis does not move whatever the command (speed-deviation alarm follows)',
    'restart': 'controller restart: IDLE, alarms and sequence history forgotten',
    'clear': 'cancel every pending reply fault (drop, delay, wrong_*, stale, truncate, oversize)',
}


@dataclasses.dataclass
class _Trigger:
    kind: str
    params: dict[str, Any]
    at_frame: int | None
    at_time: float | None


class ControllerEmulator:
    """The emulated controller: state machine, per-axis rules, watchdog, fault injection.

    Thread-safe: frames and ticks may come from different threads.

    Args:
        config: The emulator configuration.
        model: A :class:`pa10_kinematics.Pa10Model` (default: loaded from ``config``).
        physics_factory: ``(model, q0) -> ArmPhysics``-like object with ``step(AxisCommand, dt)``
            (default :class:`pa10_driver.sim.ArmPhysics`, with the mechanical stops widened by
            ``hard_stop_margin``).
        rng: Random source for jitter and random pad bytes.
    """

    def __init__(self, config: EmulatorConfig | None = None, model: Any = None,
                 physics_factory: Callable[[Any, np.ndarray], Any] | None = None,
                 rng: random.Random | None = None) -> None:
        self.config = cfg = config or EmulatorConfig()
        if model is None:
            from pa10_kinematics import load_model

            model = load_model(cfg.model_preset, dynamics=cfg.dynamics)
        self.model = model
        self._rng = rng or random.Random(0)
        self._lock = threading.RLock()
        self._slots = SLOTS_IN_USE[cfg.arm]
        self._q_min = np.asarray(model.q_min, dtype=float)
        self._q_max = np.asarray(model.q_max, dtype=float)
        self._v_max = np.asarray(model.velocity_limits, dtype=float)
        self._rated = np.asarray(model.rated_motor_torques, dtype=float)
        self._gear = np.asarray(cfg.gear_ratios, dtype=float)
        if self._gear.shape != (N_AXES,) or np.any(self._gear <= 0):
            raise ValueError(f'gear_ratios must be {N_AXES} positive values')
        q0 = np.asarray(model.ready_pose if cfg.initial_positions is None else cfg.initial_positions, dtype=float)
        if q0.shape != (N_AXES,):
            raise ValueError(f'initial_positions must have {N_AXES} values, got {q0.shape}')
        self._q0 = q0
        self._physics_factory = physics_factory or self._default_physics
        #: The emulator's log: ``(time [s], text)``, the newest :data:`EVENT_LOG_LENGTH` entries.
        self.events: collections.deque[tuple[float, str]] = collections.deque(maxlen=EVENT_LOG_LENGTH)
        self.stats = {'frames': 0, 'replies': 0, 'dropped': 0, 'ignored': 0, 'ticks': 0, 'c_frames': 0,
                      'a_frames': 0, 's_frames': 0,
                      'rejected': 0}
        self._triggers: list[_Trigger] = []
        self._t0: float | None = None
        self._now = 0.0
        self._reset_controller(q0, log=False)
        self._clear_reply_faults()
        # Switches (persist across a restart: they are hardware).
        self.estop_pressed = False
        self.deadman_held = cfg.deadman_held
        self.limit_switch_closed = False
        self.teaching_closed = False
        self.temperature_warning = False

    # --- set-up ------------------------------------------------------------------------------------

    def _default_physics(self, model: Any, q0: np.ndarray) -> Any:
        from pa10_driver.sim import ArmPhysics

        m = self.config.hard_stop_margin
        stops = dataclasses.replace(model, q_min=np.asarray(model.q_min) - m, q_max=np.asarray(model.q_max) + m)
        return ArmPhysics(stops, q0, integration_dt=self.config.integration_dt,
                          velocity_loop_gain=self.config.velocity_loop_gain,
                          viscous_friction=np.asarray(self.config.viscous_friction, dtype=float))

    def _reset_controller(self, q0: np.ndarray | None, log: bool = True) -> None:
        """Power-up state: IDLE, no alarms, no command, sequence history forgotten."""
        if q0 is not None:
            self.physics = self._physics_factory(self.model, q0)
            st = self.physics.state
            self._q, self._qd, self._tau = (np.array(st.position, dtype=float), np.array(st.velocity, dtype=float),
                                            np.array(st.effort, dtype=float))
        self.state = State.IDLE
        self.alarms = np.zeros(N_AXES, dtype=int)
        self.sticky = np.zeros(N_AXES, dtype=bool)
        self.comm_alarm = 0
        self.limit_warning = np.zeros((N_AXES, 2), dtype=bool)  # [positive, negative] injected bits
        self.power_lost = np.zeros(N_AXES, dtype=bool)
        self.uncontrollable = np.zeros(N_AXES, dtype=bool)
        self.arm_uncontrollable = False
        self.stuck = np.zeros(N_AXES, dtype=bool)
        self._command = p.MotionFrame.zeros()
        self._comm_command = 0
        self._last_c: float | None = None
        self._last_frame: float | None = None
        self._comm_timeout_latched = False
        self._cleared_since_stop = False
        self._deviation_time = np.zeros(N_AXES)
        self._last_seq: int | None = None
        self._at_limit = np.zeros((N_AXES, 2), dtype=bool)
        if log:
            self._event('controller restart: IDLE, alarms and sequence history cleared')

    def _clear_reply_faults(self) -> None:
        self._drop = 0
        self._delay: tuple[float, int | None, float] | None = None
        self._wrong = {'wrong_seq': 0, 'wrong_src': 0, 'wrong_dst': 0, 'wrong_cmd': 0, 'stale': 0}
        self._truncate: tuple[int, int] = (0, 40)
        self._oversize: tuple[int, int] = (0, 10)

    def _event(self, text: str) -> None:
        self.events.append((self._now, text))
        _log.info('[%.4f s] %s', self._now, text)

    def event_texts(self) -> list[str]:
        """The emulator's log so far (texts only)."""
        with self._lock:
            return [t for _, t in self.events]

    # --- fault injection (6.5) -----------------------------------------------------------------

    def inject(self, kind: str, at_frame: int | None = None, at_time: float | None = None, **params: Any) -> None:
        """Inject a fault now, or when the frame counter reaches ``at_frame`` / at ``at_time``.

        Args:
            kind: One of :data:`FAULT_KINDS`.
            at_frame: Fire when this many frames have been received (counted since start).
            at_time: Fire this many seconds after the emulator's first tick or frame.
            **params: The kind's parameters (see :data:`FAULT_KINDS`).

        Raises:
            ValueError: unknown kind or bad parameters.
        """
        if kind not in FAULT_KINDS:
            raise ValueError(f'unknown fault {kind!r}; known: {sorted(FAULT_KINDS)}')
        with self._lock:
            if at_frame is None and at_time is None:
                self._apply(kind, dict(params))
            else:
                self._triggers.append(_Trigger(kind, dict(params), at_frame, at_time))
                self._event(f'fault {kind} {params} scheduled at frame {at_frame} / time {at_time}')

    def _fire_due(self) -> None:
        due = [t for t in self._triggers if (t.at_frame is not None and self.stats['frames'] >= t.at_frame)
               or (t.at_time is not None and self._elapsed() >= t.at_time)]
        for t in due:
            self._triggers.remove(t)
            self._apply(t.kind, t.params)

    def _elapsed(self) -> float:
        return 0.0 if self._t0 is None else self._now - self._t0

    def _axis(self, params: dict[str, Any]) -> int:
        axis = int(params.get('axis', 0))
        if not 0 <= axis < N_AXES:
            raise ValueError(f'axis {axis} outside 0..{N_AXES - 1}')
        return axis

    def _apply(self, kind: str, prm: dict[str, Any]) -> None:
        n = int(prm.get('n', 1))
        on = bool(prm.get('on', True))
        if kind == 'drop':
            self._drop += n
        elif kind == 'offline':
            if on:
                self.state = State.OFFLINE
            else:
                self._reset_controller(None, log=False)
        elif kind == 'delay':
            count = prm.get('n')
            self._delay = (float(prm.get('seconds', 0.02)), None if count is None else int(count),
                           float(prm.get('jitter', 0.0)))
        elif kind in self._wrong:
            self._wrong[kind] += n
        elif kind == 'truncate':
            self._truncate = (self._truncate[0] + n, int(prm.get('length', 40)))
        elif kind == 'oversize':
            self._oversize = (self._oversize[0] + n, int(prm.get('extra', 10)))
        elif kind == 'servo_alarm':
            axis = self._axis(prm)
            self._raise_alarm(axis, int(prm.get('code', p.ALARM_POSITION_LIMIT)), 'injected')
            if prm.get('sticky', False):
                self.sticky[axis] = True
        elif kind == 'comm_alarm':
            self._raise_comm_alarm(int(prm.get('code', p.COMM_ALARM_PC_TIMEOUT)), 'injected')
        elif kind == 'temperature':
            self.temperature_warning = on
        elif kind == 'limit_warning':
            self.limit_warning[self._axis(prm), 0 if prm.get('positive', True) else 1] = on
        elif kind == 'estop':
            self.estop_pressed = bool(prm.get('pressed', True))
        elif kind == 'deadman':
            self.deadman_held = bool(prm.get('held', True))
        elif kind == 'limit_switch':
            self.limit_switch_closed = bool(prm.get('closed', True))
        elif kind == 'teaching_switch':
            self.teaching_closed = bool(prm.get('closed', True))
        elif kind == 'power_lost':
            self.power_lost[self._axis(prm)] = on
        elif kind == 'uncontrollable':
            self.uncontrollable[self._axis(prm)] = on
        elif kind == 'arm_uncontrollable':
            self.arm_uncontrollable = on
        elif kind == 'stuck':
            self.stuck[self._axis(prm)] = on
        elif kind == 'restart':
            self._reset_controller(None)
        elif kind == 'clear':
            self._clear_reply_faults()
        self._event(f'fault injected: {kind} {prm}')
        self._switch_alarms()

    def _raise_alarm(self, axis: int, code: int, why: str) -> None:
        if not self._slots[axis] or self.alarms[axis] == code:
            return
        if self.alarms[axis] == 0:
            self.alarms[axis] = code
            self._event(f'servo alarm 0x{code:02X} ({p.servo_alarm_text(code)}) on slot {axis}: {why}')
            if self.config.alarm_to_idle and self.state == State.CONTROL:
                self._to_idle('latched alarm')

    def _raise_comm_alarm(self, code: int, why: str) -> None:
        if self.comm_alarm == 0:
            self.comm_alarm = code
            self._event(f'communication-CPU alarm 0x{code:02X} ({p.comm_alarm_text(code)}): {why}')
            if self.config.alarm_to_idle and self.state == State.CONTROL:
                self._to_idle('latched alarm')

    def _switch_alarms(self) -> None:
        """Alarms held by switches: they re-latch as long as the switch stays in its alarm position."""
        monitored = bool(self._comm_command & p.COMM_CMD_MONITOR_DEADMAN)
        for active, code, text in ((self.estop_pressed, p.ALARM_ESTOP, 'e-stop pressed'),
                                   (monitored and not self.deadman_held, p.ALARM_DEADMAN, 'dead-man released'),
                                   (self.limit_switch_closed, p.ALARM_LIMIT_SWITCH, 'limit switch closed')):
            if active:
                self._raise_comm_alarm(code, text)
                for k in range(N_AXES):
                    self._raise_alarm(k, code, text)

    def _to_idle(self, why: str) -> None:
        self.state = State.IDLE
        self._event(f'→ IDLE ({why}): servos off, brakes on')

    # --- frames (6.1, 6.2) -----------------------------------------------------------------------

    def handle_frame(self, frame: bytes, now: float) -> list[tuple[float, bytes]]:
        """Process one received frame.

        Args:
            frame: The frame as received (hard header included).
            now: Emulator clock [s].

        Returns:
            ``[(delay [s], reply frame), ...]``: usually one reply, none when dropped, two for a
            stale-reply injection.
        """
        with self._lock:
            self._now = now
            if self._t0 is None:
                self._t0 = now
            self.stats['frames'] += 1
            self._fire_due()
            cfg = self.config
            if self.state == State.OFFLINE:
                self.stats['dropped'] += 1
                return []
            self._last_frame = now
            if len(frame) < p.HEADER_LEN:
                return self._short(frame, 'shorter than the header')
            h = p.decode_header(frame)
            if cfg.ignore_foreign and (h.dst != cfg.controller_node or h.src != cfg.pc_node):
                self.stats['ignored'] += 1
                self._event(f'ignored frame from 0x{h.src:02X} to 0x{h.dst:02X}')
                return []
            need = {p.CMD_MOTION: p.FRAME_LEN[p.CMD_MOTION], p.CMD_ALARM_CLEAR: p.FRAME_LEN[p.CMD_ALARM_CLEAR]}
            if len(frame) < need.get(h.cmd, p.HEADER_LEN):
                return self._short(frame, f'{chr(h.cmd)} frame of {len(frame)} bytes')
            if h.cmd == p.CMD_ALARM_CLEAR:
                self.stats['a_frames'] += 1
                self._on_alarm_clear(p.decode_alarm_clear(frame))
            elif h.cmd == p.CMD_START:
                self.stats['s_frames'] += 1
                self._on_start()
            elif h.cmd == p.CMD_END:
                self._on_end()
            elif h.cmd == p.CMD_MOTION:
                self._on_motion(p.decode_motion(frame), now)
            else:
                self._event(f'unknown command 0x{h.cmd:02X}: replied, no state change')
            replies = self._replies(h.seq, h.cmd)
            self._last_seq = h.seq
            return replies

    def _short(self, frame: bytes, why: str) -> list[tuple[float, bytes]]:
        self._event(f'short frame ({why})' + (': replied' if self.config.reply_to_short else ': dropped'))
        if not self.config.reply_to_short:
            self.stats['dropped'] += 1
            return []
        seq = frame[4] if len(frame) > 4 else 0
        cmd = frame[5] if len(frame) > 5 else 0
        return self._replies(seq % p.SEQ_MODULO, cmd)

    def _on_alarm_clear(self, axis_number: int) -> None:
        slot = axis_number - self.config.alarm_clear_base
        if not 0 <= slot < N_AXES:
            self._event(f'alarm clear for axis number {axis_number}: no such axis')
        else:
            if self.alarms[slot] and not self.sticky[slot]:
                self._event(f'alarm 0x{self.alarms[slot]:02X} on slot {slot} cleared')
                self.alarms[slot] = 0
            elif self.sticky[slot]:
                self._event(f'alarm 0x{self.alarms[slot]:02X} on slot {slot} survives alarm clear')
            self._deviation_time[slot] = 0.0
        if self.comm_alarm:
            self._event(f'communication-CPU alarm 0x{self.comm_alarm:02X} cleared')
            self.comm_alarm = 0
        self._comm_timeout_latched = False
        self._cleared_since_stop = True
        self._switch_alarms()

    def _on_start(self) -> None:
        cfg = self.config
        if self.state == State.CONTROL:
            return
        if self.state == State.STOPPED and cfg.stopped_requires_clear and not self._cleared_since_stop:
            self._event('S in STOPPED refused: alarm clear required first')
            return
        if np.any(self.alarms[self._slots]) and not cfg.start_with_alarm:
            self._event('S refused: an axis holds a latched alarm')
            return
        self.state = State.CONTROL
        self._last_c = self._now
        self._command = p.MotionFrame.brakes_on(self._slots)
        self._event('→ CONTROL (S)')

    def _on_end(self) -> None:
        if self.state in (State.CONTROL, State.STOPPED):
            self._to_idle('E')

    def _on_motion(self, motion: p.MotionFrame, now: float) -> None:
        self.stats['c_frames'] += 1
        cfg = self.config
        if self.state == State.STOPPED:
            if not cfg.stopped_resume_on_c:
                return
            self.state = State.CONTROL
            self._event('→ CONTROL (fresh C after a stop)')
        if self.state != State.CONTROL:
            return  # IDLE: content ignored, status replied
        self._last_c = now
        if cfg.unused_field_rule != 'ignore':
            torque_mode = (motion.words & p.SERVO_CMD_TORQUE_MODE) != 0
            unused = np.where(torque_mode, motion.speed, motion.torque)
            used = np.where(torque_mode, motion.torque, motion.speed)
            bad = unused != 0 if cfg.unused_field_rule == 'require_zero' else unused != used
            if np.any(bad & self._slots):
                self.stats['rejected'] += 1
                self._event(f'C rejected: unused value field violates {cfg.unused_field_rule}')
                return
        self._command = motion
        self._comm_command = motion.comm_word
        self._switch_alarms()

    # --- replies -----------------------------------------------------------------------------------

    def status_words(self) -> tuple[np.ndarray, int]:
        """``(7,)`` servo status words and the comm status word of the current state."""
        with self._lock:
            words = np.zeros(N_AXES, dtype=np.int64)
            powered = self._powered_axes()
            for k in range(N_AXES):
                if not self._slots[k]:
                    continue
                w = 0
                if self._at_limit[k, 0] or self.limit_warning[k, 0]:
                    w |= p.SERVO_ST_LIMIT_POS
                if self._at_limit[k, 1] or self.limit_warning[k, 1]:
                    w |= p.SERVO_ST_LIMIT_NEG
                if self.alarms[k]:
                    w |= p.alarm_field(int(self.alarms[k]))
                if self.uncontrollable[k] or (self.alarms[k] and self.state == State.CONTROL
                                              and self.config.start_with_alarm):
                    w |= p.SERVO_ST_NOT_CONTROLLABLE
                if not powered[k]:
                    w |= p.SERVO_ST_POWER_OFF
                words[k] = w
            comm = self.config.comm_nominal
            if self.estop_pressed:
                comm &= ~p.COMM_ST_ESTOP_OPEN
            if self.limit_switch_closed:
                comm &= ~p.COMM_ST_LIMIT_SWITCH_OPEN
            if self.deadman_held:
                comm |= p.COMM_ST_DEADMAN_CLOSED
            if self.teaching_closed:
                comm |= p.COMM_ST_TEACHING_CLOSED
            if self.temperature_warning:
                comm |= p.COMM_ST_TEMPERATURE
            if self.arm_uncontrollable:
                comm |= p.COMM_ST_NOT_CONTROLLABLE
            if self.comm_alarm:
                comm |= p.alarm_field(self.comm_alarm)
            return words, comm

    def _powered_axes(self) -> np.ndarray:
        if self.state != State.CONTROL and self.state != State.STOPPED:
            return np.zeros(N_AXES, dtype=bool)
        return ((self._command.words & p.SERVO_CMD_POWER) != 0) & ~self.power_lost & self._slots

    def _status_reply(self, seq: int, cmd: int) -> bytes:
        words, comm = self.status_words()
        used = self._slots
        angle = np.where(used, p.angle_to_counts(self._q), 0)
        speed = np.where(used, p.speed_to_counts(self._qd), 0)
        torque = np.where(used, p.torque_to_counts(self._tau / self._gear, self._rated), 0)
        pad = self._rng.randrange(256) if self.config.reply_pad is None else self.config.reply_pad
        return p.encode_reply(seq, cmd, words, angle, speed, torque, comm, src=self.config.controller_node,
                              dst=self.config.pc_node, pad=pad)

    def _replies(self, seq: int, cmd: int) -> list[tuple[float, bytes]]:
        cfg = self.config
        if self._drop > 0:
            self._drop -= 1
            self.stats['dropped'] += 1
            self._event(f'reply to {chr(cmd) if 32 <= cmd < 127 else hex(cmd)} seq {seq} dropped (injected)')
            return []
        out_seq, out_cmd = seq, cmd
        src, dst = cfg.controller_node, cfg.pc_node
        w = self._wrong
        if w['wrong_seq'] > 0:
            w['wrong_seq'] -= 1
            out_seq = (seq + 64) % p.SEQ_MODULO  # far from any stale window
            self._event(f'reply seq {seq} echoed as {out_seq} (injected)')
        if w['wrong_src'] > 0:
            w['wrong_src'] -= 1
            src = (src - 1) & 0xFF
            self._event('reply with a wrong src (injected)')
        if w['wrong_dst'] > 0:
            w['wrong_dst'] -= 1
            dst = (dst - 1) & 0xFF
            self._event('reply with a wrong dst (injected)')
        if w['wrong_cmd'] > 0:
            w['wrong_cmd'] -= 1
            out_cmd = p.CMD_START if cmd != p.CMD_START else p.CMD_END
            self._event(f'reply cmd echoed as {chr(out_cmd)} (injected)')
        frame = bytearray(self._status_reply(out_seq, out_cmd))
        frame[0], frame[1] = src, dst
        if self._truncate[0] > 0:
            self._truncate = (self._truncate[0] - 1, self._truncate[1])
            frame = frame[:self._truncate[1]]
            self._event(f'reply truncated to {len(frame)} bytes (injected)')
        if self._oversize[0] > 0:
            self._oversize = (self._oversize[0] - 1, self._oversize[1])
            frame += bytes(self._oversize[1])
            self._event(f'reply extended to {len(frame)} bytes (injected)')
        delay = cfg.latency + (self._rng.uniform(0.0, cfg.jitter) if cfg.jitter > 0 else 0.0)
        if self._delay is not None:
            seconds, count, jitter = self._delay
            delay = seconds + (self._rng.uniform(0.0, jitter) if jitter > 0 else 0.0)
            if count is not None:
                count -= 1
                self._delay = None if count <= 0 else (seconds, count, jitter)
            self._event(f'reply seq {seq} delayed {delay * 1e3:.1f} ms (injected)')
        out: list[tuple[float, bytes]] = []
        if w['stale'] > 0 and self._last_seq is not None:
            w['stale'] -= 1
            stale = bytearray(self._status_reply(self._last_seq, out_cmd))
            out.append((delay, bytes(stale)))
            self._event(f'stale reply (seq {self._last_seq}) sent before seq {seq} (injected)')
        out.append((delay, bytes(frame)))
        self.stats['replies'] += len(out)
        return out

    # --- the control cycle (6.3, 6.4) -------------------------------------------------------------

    def tick(self, now: float, dt: float | None = None) -> None:
        """Run one control cycle at emulator time ``now`` [s]: watchdog, commands → physics, checks.

        Args:
            now: Emulator clock [s].
            dt: Physics step [s] (default one cycle).
        """
        with self._lock:
            cfg = self.config
            self._now = now
            if self._t0 is None:
                self._t0 = now
            self.stats['ticks'] += 1
            self._fire_due()
            self._watchdog(now)
            self._switch_alarms()
            command, driven, wanted = self._physics_command()
            st = self.physics.step(command, cfg.cycle if dt is None else dt)
            self._q = np.array(st.position, dtype=float)
            self._qd = np.where(self.stuck, 0.0, np.array(st.velocity, dtype=float))
            tau = np.array(st.effort, dtype=float)
            if not cfg.report_holding_torque:
                locked = np.asarray(command.brake_on, dtype=bool) | ~np.asarray(command.servo_on, dtype=bool)
                tau[locked] = 0.0
            self._tau = tau
            self._checks(driven, wanted, cfg.cycle if dt is None else dt)

    def _watchdog(self, now: float) -> None:
        cfg = self.config
        if self.state not in (State.CONTROL, State.STOPPED) or self._last_c is None:
            return
        silence = now - self._last_c
        quiet = now - (self._last_frame if self._last_frame is not None else self._last_c)
        if self.state == State.CONTROL and silence >= cfg.missed_cycles * cfg.cycle - 1e-9:
            self.state = State.STOPPED
            self._cleared_since_stop = False
            self._event(f'→ STOPPED: no C for {silence * 1e3:.1f} ms (brakes on)')
        if quiet >= cfg.watchdog - 1e-9 and not self._comm_timeout_latched:
            self._comm_timeout_latched = True
            self._event(f'watchdog: no frame for {quiet * 1e3:.1f} ms, communication time-out alarms latched')
            self._raise_comm_alarm(p.COMM_ALARM_PC_TIMEOUT, 'watchdog')
            for k in range(N_AXES):
                self._raise_alarm(k, p.ALARM_COMM_TIMEOUT, 'watchdog')

    def _physics_command(self) -> tuple[AxisCommand, np.ndarray, np.ndarray]:
        """This cycle's physics command; the axes the PC drives in speed mode, and their speed [rad/s]."""
        cfg = self.config
        none = np.zeros(N_AXES, dtype=bool)
        if self.state != State.CONTROL:
            cmd = AxisCommand.hold(brakes=True)
            cmd.servo_on[:] = self._powered_axes()
            return cmd, none, np.zeros(N_AXES)
        words = self._command.words
        servo = ((words & p.SERVO_CMD_POWER) != 0) & ~self.power_lost
        brake_bit = (words & p.SERVO_CMD_BRAKE) != 0
        brake = brake_bit if cfg.brake_bit_engages else ~brake_bit
        if cfg.servo_off_brakes:
            brake = brake | ~servo
        alarmed = (self.alarms != 0) | (self.comm_alarm != 0)
        stop_on_other = (words & p.SERVO_CMD_STOP_ON_OTHER_ALARM) != 0
        brake = brake | alarmed | (stop_on_other & alarmed.any()) | self.uncontrollable
        brake = brake | self.arm_uncontrollable | ~self._slots
        torque_mode = (words & p.SERVO_CMD_TORQUE_MODE) != 0
        speed = np.clip(p.counts_to_speed(self._command.speed), -self._v_max, self._v_max)
        # Stop motion towards a limit whose bit is set.
        speed = np.where((self._at_limit[:, 0] & (speed > 0)) | (self._at_limit[:, 1] & (speed < 0)), 0.0, speed)
        torque = p.counts_to_torque(self._command.torque, self._rated) * self._gear
        driven = ~brake & ~torque_mode
        locked = brake | self.stuck  # a stuck axis does not move, whatever it is told
        value = np.where(torque_mode, torque, speed)
        cmd = AxisCommand(mode=np.where(torque_mode, int(AxisMode.TORQUE), int(AxisMode.SPEED)).astype(int),
                          value=np.where(locked, 0.0, value), servo_on=servo, brake_on=locked)
        return cmd, driven, np.where(driven, speed, 0.0)

    def _checks(self, driven: np.ndarray, wanted: np.ndarray, dt: float) -> None:
        """Limit bits, position-limit, over-speed and speed-deviation alarms after a physics step."""
        cfg = self.config
        q, qd = self._q, self._qd
        self._at_limit[:, 0] = q >= self._q_max - 1e-9
        self._at_limit[:, 1] = q <= self._q_min + 1e-9
        past = (q > self._q_max + cfg.limit_alarm_margin) | (q < self._q_min - cfg.limit_alarm_margin)
        for k in np.flatnonzero(past & self._slots):
            self._raise_alarm(int(k), p.ALARM_POSITION_LIMIT, f'angle {q[k]:.4f} rad past the limit')
        over = np.abs(qd) > self._v_max * (1.0 + cfg.overspeed_margin)
        for k in np.flatnonzero(over & self._slots):
            self._raise_alarm(int(k), p.ALARM_OVER_SPEED, f'speed {qd[k]:.3f} rad/s')
        if cfg.speed_deviation_alarm:
            deviating = driven & (np.abs(wanted - qd) > cfg.speed_deviation_threshold)
            self._deviation_time = np.where(deviating, self._deviation_time + dt, 0.0)
            for k in np.flatnonzero((self._deviation_time >= cfg.speed_deviation_time) & self._slots):
                self._raise_alarm(int(k), p.ALARM_SPEED_DEVIATION,
                                  f'speed {qd[k]:.3f} rad/s, commanded {wanted[k]:.3f} rad/s')

    # --- inspection --------------------------------------------------------------------------------

    def snapshot(self) -> dict[str, Any]:
        """A JSON-friendly summary: state, angles, alarms, counters, recent events."""
        with self._lock:
            words, comm = self.status_words()
            return {
                'state': self.state,
                'position': self._q.tolist(),
                'velocity': self._qd.tolist(),
                'alarms': self.alarms.tolist(),
                'comm_alarm': int(self.comm_alarm),
                'status_words': words.tolist(),
                'command_words': self._command.words.tolist(),
                'command_speed': self._command.speed.tolist(),
                'comm_status': int(comm),
                'stats': dict(self.stats),
                'events': [t for _, t in list(self.events)[-20:]],
            }


# --- in-process link (deterministic tests) ---------------------------------------------------------


class ManualClock:
    """A clock that only moves when told to (``clock()`` returns the time [s])."""

    def __init__(self, start: float = 0.0) -> None:
        self.now = float(start)

    def __call__(self) -> float:
        return self.now

    def advance(self, dt: float) -> None:
        """Move the clock forward by ``dt`` [s] (negative values are ignored)."""
        self.now += max(0.0, float(dt))


class DirectTransport(Transport):
    """A :class:`~pa10_driver.arcnet.transport.Transport` wired straight into a :class:`ControllerEmulator`.

    Sent frames are handed to the emulator at once; replies become receivable at ``send time +
    delay``. With a :class:`ManualClock` a ``recv`` that finds nothing due advances the clock by its
    timeout, so a whole backend-plus-controller exchange runs deterministically in one thread.
    """

    def __init__(self, emulator: ControllerEmulator, clock: ManualClock) -> None:
        self.emulator = emulator
        self.clock = clock
        self.sent: list[bytes] = []
        self._queue: list[tuple[float, int, bytes]] = []
        self._n = 0
        self.closed = False

    def send(self, frame: bytes) -> None:
        """Hand one frame to the emulator."""
        self.sent.append(bytes(frame))
        now = self.clock()
        for delay, reply in self.emulator.handle_frame(bytes(frame), now):
            self._n += 1
            heapq.heappush(self._queue, (now + delay, self._n, reply))

    def recv(self, timeout: float) -> bytes | None:
        """The next reply due within ``timeout`` [s] (the clock jumps to its due time), else ``None``."""
        now = self.clock()
        if self._queue and self._queue[0][0] <= now + timeout:
            due, _, reply = heapq.heappop(self._queue)
            self.clock.advance(due - now)
            return reply
        self.clock.advance(timeout)
        return None

    def close(self) -> None:
        """Nothing to release."""
        self.closed = True


# --- the server: sockets, threads, control channel ----------------------------------------------


class EmulatorServer:
    """Runs a :class:`ControllerEmulator` on UDP in one event-loop thread.

    The thread ticks the physics at the cycle on its own clock and, between ticks, answers every
    frame as soon as it arrives (delayed replies wait in a queue); one thread, so the controller
    never competes with itself for the interpreter lock. An optional control channel (JSON over
    UDP, :func:`handle_control`) injects faults and reports the state.

    Args:
        emulator: The controller.
        host, port: Where to listen for frames (port 0 picks a free one; see :attr:`port`).
        control_port: Control channel port (``None``: none; 0: pick a free one).
        clock: Monotonic clock [s].
    """

    #: Frames handled in a row before the loop checks the tick again.
    MAX_BURST = 32

    def __init__(self, emulator: ControllerEmulator, host: str = '127.0.0.1', port: int = 0,
                 control_port: int | None = None, clock: Callable[[], float] = time.monotonic) -> None:
        self.emulator = emulator
        self._clock = clock
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.control: socket.socket | None = None
        self.control_port: int | None = None
        if control_port is not None:
            self.control = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.control.bind((host, control_port))
            self.control.setblocking(False)
            self.control_port = self.control.getsockname()[1]
        self._stop = threading.Event()
        self._heap: list[tuple[float, int, bytes, Any]] = []
        self._counter = 0
        self._thread: threading.Thread | None = None
        #: Times the loop fell more than 5 cycles behind and restarted its schedule.
        self.tick_overruns = 0

    def start(self) -> EmulatorServer:
        """Start the loop thread; returns self."""
        self._thread = threading.Thread(target=self._run, name='arcnet-emulator', daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close the sockets (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        for s in (self.sock, self.control):
            if s is not None:
                with contextlib.suppress(OSError):
                    s.close()

    def __enter__(self) -> EmulatorServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        cycle = self.emulator.config.cycle
        next_tick = self._clock()
        inputs = [self.sock] + ([self.control] if self.control is not None else [])
        while not self._stop.is_set():
            now = self._clock()
            while self._heap and self._heap[0][0] <= now:
                _, _, reply, addr = heapq.heappop(self._heap)
                self._send(reply, addr)
            if now >= next_tick:
                try:
                    self.emulator.tick(now)
                except Exception:  # noqa: BLE001 - keep the controller alive; the log says what broke
                    _log.exception('emulator tick failed')
                next_tick += cycle
                if self._clock() - next_tick > 5 * cycle:  # far behind (machine stalled): resynchronise
                    self.tick_overruns += 1
                    next_tick = self._clock() + cycle
            wake = next_tick if not self._heap else min(next_tick, self._heap[0][0])
            try:
                ready, _, _ = select.select(inputs, [], [], max(0.0, min(wake - self._clock(), 0.05)))
            except (OSError, ValueError):
                return  # sockets closed under us: stopping
            if self.sock in ready:
                self._serve_frames()
            if self.control is not None and self.control in ready:
                self._serve_control()

    def _serve_frames(self) -> None:
        for _ in range(self.MAX_BURST):
            try:
                frame, addr = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            now = self._clock()
            for delay, reply in self.emulator.handle_frame(frame, now):
                if delay <= 0:
                    self._send(reply, addr)
                else:
                    self._counter += 1
                    heapq.heappush(self._heap, (now + delay, self._counter, reply, addr))

    def _send(self, reply: bytes, addr: Any) -> None:
        with contextlib.suppress(OSError):
            self.sock.sendto(reply, addr)

    def _serve_control(self) -> None:
        assert self.control is not None
        try:
            data, addr = self.control.recvfrom(65536)
        except OSError:
            return
        answer = handle_control(self.emulator, data)
        with contextlib.suppress(OSError):
            self.control.sendto(json.dumps(answer).encode(), addr)


def handle_control(emulator: ControllerEmulator, data: bytes) -> dict[str, Any]:
    """Execute one control-channel request (JSON) and return the JSON answer.

    Requests: ``{"fault": kind, ...params, "at_frame": n, "at_time": s}`` injects a fault;
    ``{"query": "status"}`` returns :meth:`ControllerEmulator.snapshot`. Answers carry ``ok``.
    """
    try:
        req = json.loads(data.decode())
        if not isinstance(req, dict):
            raise ValueError('request must be a JSON object')
        if 'fault' in req:
            kind = req.pop('fault')
            emulator.inject(kind, **req)
            return {'ok': True}
        if req.get('query') == 'status':
            return {'ok': True, **emulator.snapshot()}
        raise ValueError('request needs "fault" or "query": "status"')
    except (ValueError, TypeError, UnicodeDecodeError) as exc:
        return {'ok': False, 'error': str(exc)}


def control_request(port: int, request: dict[str, Any], host: str = '127.0.0.1', timeout: float = 2.0
                    ) -> dict[str, Any]:
    """Send one control-channel request and return the answer (helper for tests and scripts).

    Raises:
        TimeoutError: no answer within ``timeout`` [s].
    """
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(timeout)
        s.sendto(json.dumps(request).encode(), (host, port))
        try:
            data, _ = s.recvfrom(65536)
        except TimeoutError as exc:
            raise TimeoutError(f'no answer from the emulator control port {port}') from exc
    return json.loads(data.decode())


# --- the executable ------------------------------------------------------------------------------


def parse_faults(text: str) -> list[tuple[str, dict[str, Any]]]:
    """Parse ``"kind,key=value,...;kind,..."`` into ``[(kind, params)]`` (values: JSON, else strings).

    Example: ``"drop,n=50,at_time=3.0;servo_alarm,axis=1,code=8,at_frame=2000"``.

    Raises:
        ValueError: an empty kind or a malformed ``key=value``.
    """
    out = []
    for part in filter(None, (s.strip() for s in text.split(';'))):
        kind, *pairs = [x.strip() for x in part.split(',')]
        if not kind:
            raise ValueError(f'fault spec {part!r} has no kind')
        params: dict[str, Any] = {}
        for pair in pairs:
            if '=' not in pair:
                raise ValueError(f'fault parameter {pair!r} is not key=value')
            k, v = pair.split('=', 1)
            try:
                params[k.strip()] = json.loads(v)
            except json.JSONDecodeError:
                params[k.strip()] = v.strip()
        out.append((kind, params))
    return out


def _float_list(text: str) -> list[float]:
    return [float(x) for x in text.strip().strip('[]').split(',') if x.strip()]


def _bool(text: str) -> bool:
    if text.lower() in ('1', 'true', 'yes', 'on'):
        return True
    if text.lower() in ('0', 'false', 'no', 'off'):
        return False
    raise argparse.ArgumentTypeError(f'{text!r} is not a boolean')


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``arcnet_emulator`` (each also accepted as ``--ros-args -p name:=value``)."""
    d = EmulatorConfig()
    ap = argparse.ArgumentParser(prog='arcnet_emulator', description=__doc__.split('\n\n')[0])
    ap.add_argument('--host', default='127.0.0.1', help='listen address (default 127.0.0.1)')
    ap.add_argument('--port', type=int, default=47010, help='UDP port for frames (0: pick a free one)')
    ap.add_argument('--control_port', type=int, default=-1,
                    help='UDP port of the JSON control channel (0: pick a free one, -1: none)')
    ap.add_argument('--port_file', default='', help='write {"port": ..., "control_port": ...} here once bound')
    ap.add_argument('--faults', default='', help='faults to inject: "kind,key=value,...;..." (at_time/at_frame '
                    'to schedule); kinds: ' + ', '.join(FAULT_KINDS))
    ap.add_argument('--initial_positions', type=_float_list, default=None, help='start angles [rad], 7 values')
    ap.add_argument('--log_level', default='info', help='python logging level')
    for f in dataclasses.fields(EmulatorConfig):
        if f.name == 'initial_positions':
            continue
        default = getattr(d, f.name)
        if isinstance(default, bool):
            kind: Any = _bool
        elif isinstance(default, int) and f.name != 'reply_pad':
            kind = int
        elif isinstance(default, float):
            kind = float
        elif isinstance(default, tuple):
            kind = _float_list
        elif f.name == 'reply_pad':
            kind = int
        else:
            kind = str
        ap.add_argument(f'--{f.name}', type=kind, default=default, help=f'(default {default})')
    return ap


def normalise_argv(argv: Sequence[str]) -> list[str]:
    """Turn ``--ros-args -p name:=value ...`` into ``--name value`` (other ROS arguments are dropped)."""
    out: list[str] = []
    in_ros = False
    it = iter(argv)
    for a in it:
        if a == '--ros-args':
            in_ros = True
            continue
        if a == '--':
            in_ros = False
            continue
        if in_ros:
            if a == '-p':
                spec = next(it, '')
                if ':=' in spec:
                    k, v = spec.split(':=', 1)
                    out += [f'--{k}', v]
            elif a in ('-r', '--remap', '--log-level', '--params-file', '-e', '--enclave'):
                next(it, None)
            continue
        out.append(a)
    return out


def config_from_args(args: argparse.Namespace) -> EmulatorConfig:
    """The :class:`EmulatorConfig` of parsed options (``--reply_pad -1``: random pad bytes).

    Raises:
        ValueError: an invalid combination (see :class:`EmulatorConfig`).
    """
    fields = {f.name for f in dataclasses.fields(EmulatorConfig)}
    kw = {k: v for k, v in vars(args).items() if k in fields}
    kw['initial_positions'] = args.initial_positions
    if kw.get('reply_pad', 0) is not None and kw['reply_pad'] < 0:
        kw['reply_pad'] = None
    return EmulatorConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in kw.items()})


def main(argv: Sequence[str] | None = None) -> int:
    """The ``arcnet_emulator`` executable: serve until SIGINT/SIGTERM, then exit 0."""
    args = build_parser().parse_args(normalise_argv(sys.argv[1:] if argv is None else argv))
    logging.basicConfig(level=getattr(logging, str(args.log_level).upper(), logging.INFO),
                        format='[arcnet_emulator] %(levelname)s %(message)s')
    config = config_from_args(args)
    emulator = ControllerEmulator(config)
    for kind, params in parse_faults(args.faults):
        emulator.inject(kind, **params)
    server = EmulatorServer(emulator, args.host, args.port, None if args.control_port < 0 else args.control_port)
    stop = threading.Event()

    def _on_signal(signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    try:
        server.start()
        if args.port_file:
            with open(args.port_file + '.tmp', 'w', encoding='utf-8') as f:
                json.dump({'port': server.port, 'control_port': server.control_port}, f)
            import os

            os.replace(args.port_file + '.tmp', args.port_file)
        _log.info('listening on udp %s:%d (control %s), %s controller, cycle %.1f ms', args.host, server.port,
                  server.control_port, config.arm, config.cycle * 1e3)
        while not stop.wait(0.1):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
        snap = emulator.snapshot()
        _log.info('stopped in state %s after %d frames, %d replies', snap['state'], snap['stats']['frames'],
                  snap['stats']['replies'])
    return 0


if __name__ == '__main__':
    sys.exit(main())
