"""The teleop bridge's core: validation, state machine, mapping, force feedback (ROS-free).

The node stores what arrives (:meth:`Bridge.sample`, :meth:`Bridge.button`, :meth:`Bridge.robot`,
:meth:`Bridge.robot_status`, :meth:`Bridge.request`) and calls :meth:`Bridge.step` from its loop;
``step`` returns at most one command for the PA10 (always stamped with the device sample it comes
from) and the force for the device. Times are ROS times in s. Device quantities are in
``omni_base``, robot quantities in ``pa10_base_link`` (flange pose), SI units throughout
(docs/phantom_omni.md, "Teleoperation").

States (:class:`TeleopState`): DISABLED → ALIGNING (engage action with a fresh stream and a ready
robot; the latch poses are captured on the next sample) → ENGAGED ⇄ CLUTCHED; any state → DISABLED
on a disengage (toggle or deadman release, stale stream, the deadman volume left, the robot not
ready) and → FAULT on persistent invalid input or a robot fault; FAULT → DISABLED on reset only.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from pa10_teleop import mapping as mp
from pa10_teleop.force import ForceParams, ForceShaper, boundary_force, tracking_force


class TeleopState(enum.IntEnum):
    """Bridge state; the values equal the ``TeleopStatus.msg`` constants."""

    DISABLED = 0
    ALIGNING = 1
    ENGAGED = 2
    CLUTCHED = 3
    FAULT = 4


class Rejection(enum.Enum):
    """Why a device sample was refused (each has a counter)."""

    ZERO_STAMP = 'zero stamp (the driver marks the sample invalid)'
    FUTURE_STAMP = 'stamp in the future'
    STALE = 'stale stamp'
    NOT_INCREASING = 'stamp not after the previous sample'
    NON_FINITE = 'non-finite value'
    BAD_QUATERNION = 'orientation is not a unit quaternion'
    WRONG_FRAME = 'unexpected frame_id'
    UNITS = 'implausible position (unit error)'
    GLITCH = 'jump above the glitch threshold'


#: The fastest a hand moves the stylus [m/s] (our assumption): after a gap in the stream the device
#: may be this far times the gap from its last sample without it being a glitch.
DEVICE_MAX_SPEED = 1.0

#: Rejections that, persisting for ``fault_after``, put the bridge into FAULT.
FAULT_REJECTIONS = (Rejection.NON_FINITE, Rejection.BAD_QUATERNION, Rejection.WRONG_FRAME, Rejection.UNITS,
                    Rejection.GLITCH)


@dataclasses.dataclass(frozen=True)
class BridgeParams:
    """The bridge's settings (the node's parameters; docs/nodes/omni_bridge.md explains each)."""

    mode: str = 'position'  # position, rate, hybrid
    output: str = 'servo_pose'  # servo_pose, ik_position (rate mode: always servo twists)
    scale: tuple[float, float, float] = (3.0, 3.0, 3.0)
    alignment: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    rotation_scale: float = 1.0
    orientation_lock: bool = False
    stale_timeout: float = 0.05
    future_tolerance: float = 0.05
    glitch_threshold: float = 0.005
    glitch_confirm: int = 3
    max_device_distance: float = 1.0
    fault_after: float = 0.1
    lowpass_cutoff: float = 20.0
    max_linear_speed: float = 0.2
    max_angular_speed: float = math.radians(200.0)
    engage_mode: str = 'toggle'  # toggle, hold
    engage_button: int = 2
    clutch_button: int = 1
    engage_hold: float = 0.3
    button_debounce: float = 0.01
    button_stuck_time: float = 10.0
    workspace_centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    workspace_half_extents: tuple[float, float, float] = (0.035, 0.080, 0.060)
    deadman_margin: float = 0.05
    rate_deadband: float = 0.005
    rate_gain: float = 2.0
    rate_max_speed: float = 0.15
    rate_angular_deadband: float = math.radians(5.0)
    rate_angular_gain: float = 1.0
    rate_max_angular_speed: float = 0.5
    bubble_semi_axes: tuple[float, float, float] = (0.030, 0.060, 0.050)
    arm_angle_mode: str = 'hold'  # hold, set, roll
    arm_angle: float = 0.0
    arm_angle_gain: float = 1.0
    arm_angle_max_rate: float = 0.5
    force_feedback: bool = True
    force: ForceParams = ForceParams()
    force_rate: float = 200.0


@dataclasses.dataclass
class DeviceSample:
    """One accepted or candidate device sample (omni_base): stamp [s], position [m], rotation, velocity [m/s]."""

    stamp: float
    p: np.ndarray
    R: np.ndarray
    v: np.ndarray | None = None


@dataclasses.dataclass
class Command:
    """A command for the PA10, stamped with its device sample.

    Attributes:
        kind: ``pose`` (servo pose target or IK target) or ``twist`` (servo twist).
        T: (4, 4) flange pose in pa10_base_link (pose).
        twist: (6,) base twist [m/s, rad/s] (twist).
        arm_angle: Arm angle for the IK path [rad] (NaN on the servo path).
        arm_angle_rate: Arm-angle rate for the servo [rad/s] (NaN: none, the servo holds ψ).
    """

    stamp: float
    kind: str
    T: np.ndarray | None = None
    twist: np.ndarray | None = None
    arm_angle: float = math.nan
    arm_angle_rate: float = math.nan


@dataclasses.dataclass
class StepOutput:
    """What one loop step produces (the force comes from :meth:`Bridge.force_step`)."""

    command: Command | None
    state: TeleopState
    reason: str
    changed: bool
    transitions: list[str]
    logs: list[str]


class Button:
    """A debounced button: a raw state becomes the stable state after ``debounce`` s unchanged.

    Every driver family publishes its buttons on change, so a button starts released: a press
    that happened before the bridge subscribed is never seen (and never engages).
    """

    def __init__(self, debounce: float) -> None:
        self.debounce = debounce
        self.raw = False
        self.raw_since = -math.inf
        self.stable = False
        self.pressed_at = math.inf
        self.chord = False
        self.fired = False
        self.stuck = False

    def set_raw(self, state: bool, now: float) -> None:
        """A raw state from the device."""
        if state != self.raw:
            self.raw, self.raw_since = state, now

    def update(self, now: float) -> str:
        """Debounce; return ``'press'``, ``'release'`` or ``''``."""
        if self.raw == self.stable or now - self.raw_since < self.debounce:
            return ''
        self.stable = self.raw
        if self.stable:
            self.pressed_at, self.chord, self.fired = now, False, False
            return 'press'
        self.pressed_at, self.stuck = math.inf, False
        return 'release'

    def held_for(self, now: float) -> float:
        """How long the stable press has lasted [s] (0 when released)."""
        return now - self.pressed_at if self.stable else 0.0


class Bridge:
    """The teleop bridge (module docstring)."""

    def __init__(self, params: BridgeParams) -> None:
        if params.mode == 'rate' and params.output == 'ik_position':
            raise ValueError('rate mode commands twists through the servo: output must be servo_pose')
        for name in ('mode', 'output', 'engage_mode', 'arm_angle_mode'):
            allowed = {'mode': ('position', 'rate', 'hybrid'), 'output': ('servo_pose', 'ik_position'),
                       'engage_mode': ('toggle', 'hold'), 'arm_angle_mode': ('hold', 'set', 'roll')}[name]
            if getattr(params, name) not in allowed:
                raise ValueError(f'{name}: {getattr(params, name)!r} is not one of {list(allowed)}')
        self.p = params
        self.state = TeleopState.DISABLED
        self.reason = 'started'
        self.transition_time = 0.0
        self.buttons = {1: Button(params.button_debounce), 2: Button(params.button_debounce)}
        self.filter = mp.PoseLowPass(params.lowpass_cutoff)
        self.shaper = ForceShaper(params.force, params.force_rate)
        self.counts = {r: 0 for r in Rejection}
        self.accepted = 0
        self.capped_steps = 0
        self.stuck_events = 0
        self.last_rejection = ''
        self.last: DeviceSample | None = None  # the last accepted raw sample
        self.filtered: DeviceSample | None = None
        self.fresh = False  # a new accepted sample since the last step
        self.discontinuity = False
        self.suspects: list[DeviceSample] = []
        self.invalid_since = math.inf
        self.invalid_reason: Rejection | None = None
        self.robot_T: np.ndarray | None = None
        self.robot_psi = math.nan
        self.robot_stamp = -math.inf
        self.robot_ready, self.robot_why, self.robot_fault = False, 'no robot status yet', ''
        self.engage_request: bool | None = None
        self.reset_request = False
        self.latch: dict[str, np.ndarray | float] = {}
        self.cmd_T: np.ndarray | None = None
        self.cmd_stamp = -math.inf
        self.psi_cmd = math.nan
        self.hybrid_offset = np.zeros(3)
        self.force = np.zeros(3)
        self.engaged_at = math.inf
        self._logs: list[str] = []
        self._transitions_log: list[str] = []
        self._changed = False
        half = np.asarray(params.workspace_half_extents, dtype=float)
        self.ws_centre, self.ws_half = np.asarray(params.workspace_centre, dtype=float), half
        self.scale = np.asarray(params.scale, dtype=float)
        self.R_align = np.asarray(params.alignment, dtype=float)

    # ------------------------------------------------------------------ inputs (store)
    def reject(self, why: Rejection, detail: str, now: float) -> None:
        """Count a refused sample (the node refuses malformed messages with this too)."""
        self.counts[why] += 1
        self.last_rejection = f'{why.value}: {detail}' if detail else why.value
        if why in FAULT_REJECTIONS:
            if self.invalid_reason is None:
                self.invalid_since, self.invalid_reason = now, why
        self._logs.append(f'device sample refused: {self.last_rejection}')

    def sample(self, s: DeviceSample, now: float) -> bool:
        """Validate a device sample (omni_base, SI) received at ``now``; store it if valid."""
        why, detail = self._validate(s, now)
        if why is not None:
            self.reject(why, detail, now)
            return False
        self.accepted += 1
        self.invalid_since, self.invalid_reason = math.inf, None
        self.last = s
        self.fresh = True
        return True

    def _validate(self, s: DeviceSample, now: float) -> tuple[Rejection | None, str]:
        p = self.p
        if s.stamp == 0.0:
            return Rejection.ZERO_STAMP, ''
        if s.stamp > now + p.future_tolerance:
            return Rejection.FUTURE_STAMP, f'{(s.stamp - now) * 1e3:.1f} ms ahead'
        if now - s.stamp > p.stale_timeout:
            return Rejection.STALE, f'{(now - s.stamp) * 1e3:.1f} ms old'
        if self.last is not None and s.stamp <= self.last.stamp:
            return Rejection.NOT_INCREASING, ''
        if not (np.all(np.isfinite(s.p)) and np.all(np.isfinite(s.R))
                and (s.v is None or np.all(np.isfinite(s.v)))):
            return Rejection.NON_FINITE, ''
        dist = float(np.linalg.norm(s.p - self.ws_centre))
        if dist > p.max_device_distance:
            return Rejection.UNITS, (f'{dist:.4g} m from the workspace centre (a device reaches 0.3 m): millimetres '
                                     f'read as metres?')
        return self._glitch(s)

    def _glitch(self, s: DeviceSample) -> tuple[Rejection | None, str]:
        """A jump above the threshold from the last accepted sample is a glitch unless the next samples
        confirm it (a glitch reverts; the device does not). A confirmed jump that a hand could have
        made in the time since that sample (a gap in the stream) is motion, mapped as such; a faster
        one is a discontinuity (an encoder reset): the mapping re-latches so the robot does not jump."""
        last = self.last
        if last is None or s.stamp - last.stamp > self.p.stale_timeout:
            self.suspects.clear()
            self.discontinuity = True  # a new stream: nothing to compare with
            return None, ''
        jump = float(np.linalg.norm(s.p - last.p))
        if jump <= self.p.glitch_threshold:
            self.suspects.clear()
            return None, ''
        if self.suspects and np.linalg.norm(s.p - self.suspects[-1].p) > self.p.glitch_threshold:
            self.suspects.clear()
        self.suspects.append(s)
        if len(self.suspects) < self.p.glitch_confirm:
            return Rejection.GLITCH, f'{jump * 1e3:.1f} mm in one sample'
        first = self.suspects[0]
        self.suspects.clear()
        if float(np.linalg.norm(first.p - last.p)) > DEVICE_MAX_SPEED * (first.stamp - last.stamp) + \
                self.p.glitch_threshold:
            self.discontinuity = True
            self._logs.append(f'device position jumped {jump * 1e3:.1f} mm and stayed: taken as the new position')
        return None, ''

    def button(self, index: int, pressed: bool, stamp: float) -> None:
        """A raw button state (1 or 2) at ``stamp`` [s], the device's time of the edge.

        Buttons are judged on the device samples' timeline (:meth:`step`): an edge takes effect when
        the samples up to it have been mapped, so a clutch that arrives before the last samples of
        a stroke (another topic, another queue) still lets the whole stroke through.
        """
        if index in self.buttons:
            self.buttons[index].set_raw(bool(pressed), stamp)

    def robot(self, T: np.ndarray, psi: float, stamp: float) -> None:
        """The PA10's measured flange pose (4, 4) and arm angle [rad] at ``stamp``."""
        self.robot_T, self.robot_psi, self.robot_stamp = T, psi, stamp

    def robot_status(self, ready: bool, why: str, fault: str) -> None:
        """Whether the PA10 path can take commands (``why`` if not), and a fault ('' = none)."""
        self.robot_ready, self.robot_why, self.robot_fault = ready, why, fault

    def request(self, engage: bool | None = None, reset: bool = False) -> None:
        """An engage/disengage request (a service), or a reset of FAULT."""
        if engage is not None:
            self.engage_request = engage
        self.reset_request = self.reset_request or reset

    # ------------------------------------------------------------------ the loop
    def _go(self, state: TeleopState, reason: str, now: float) -> None:
        if state is self.state and reason == self.reason:
            return
        self._transitions_log.append(f'{self.state.name} -> {state.name}: {reason}')
        self.state, self.reason, self.transition_time, self._changed = state, reason, now, True

    def step(self, now: float) -> StepOutput:
        """Run one loop step at ``now`` [s]: buttons, transitions, the command for a new sample, the force."""
        self._changed = False
        self._logs = logs = []
        self._transitions_log = moves = []
        tb = self.last.stamp if self.last is not None else now  # the buttons' time: the device timeline
        for b in self.buttons.values():
            b.update(tb)
        self._check_buttons(tb)
        stop = self._transitions(now, tb)
        command = stop
        if self.fresh:
            self.fresh = False
            s = self._filter(self.last)
            command = self._command(s, now) or command
        self._logs = []
        return StepOutput(command, self.state, self.reason, self._changed, moves, logs)

    def _filter(self, s: DeviceSample) -> DeviceSample:
        if self.discontinuity:
            self.filter.reset()
        prev = self.filtered
        p, R = self.filter(s.stamp, s.p, s.R)
        v = np.zeros(3) if prev is None or self.discontinuity else (p - prev.p) / max(s.stamp - prev.stamp, 1e-4)
        self.filtered = DeviceSample(s.stamp, p, R, v)
        if self.discontinuity and self.state is TeleopState.ENGAGED and self.cmd_T is not None:
            self._latch(self.filtered, self.cmd_T)  # the device jumped: re-latch so the robot does not
        self.discontinuity = False
        return self.filtered

    def _check_buttons(self, tb: float) -> None:
        for i, b in self.buttons.items():
            if b.stable and not b.stuck and b.held_for(tb) > self.p.button_stuck_time:
                b.stuck = True
                self.stuck_events += 1
                self._logs.append(f'button {i} held for {b.held_for(tb):.1f} s: stuck?')
            other = self.buttons[3 - i]
            if b.stable and other.stable:
                b.chord = True

    def _stream_ok(self, now: float) -> str:
        """'' when the device stream is fresh, else why not."""
        if self.last is None:
            return 'no device sample yet'
        age = now - self.last.stamp
        return '' if age <= self.p.stale_timeout else f'stale stream: no valid sample for {age * 1e3:.0f} ms'

    def _transitions(self, now: float, tb: float) -> Command | None:
        """State changes from faults, readiness, buttons and requests; a stop command on disengage."""
        st, p = self.state, self.p
        persistent = self.invalid_reason is not None and now - self.invalid_since >= p.fault_after
        if persistent and st is not TeleopState.FAULT:
            self._go(TeleopState.FAULT, f'invalid input for {(now - self.invalid_since) * 1e3:.0f} ms: '
                     f'{self.last_rejection}', now)
            return self._stop_command()
        if self.robot_fault and st is not TeleopState.FAULT:
            self._go(TeleopState.FAULT, f'robot fault: {self.robot_fault}', now)
            return self._stop_command()
        if st is TeleopState.FAULT:
            if self.reset_request:
                self.reset_request = False
                self._go(TeleopState.DISABLED, 'reset', now)
            self.engage_request = None
            return None
        self.reset_request = False
        if st is TeleopState.DISABLED:
            self._maybe_engage(now, tb)
            return None
        why = self._disengage_reason(now, tb)
        if why:
            self._go(TeleopState.DISABLED, why, now)
            return self._stop_command()
        clutch = self.buttons[p.clutch_button]
        if st is TeleopState.ENGAGED and clutch.stable:
            self._go(TeleopState.CLUTCHED, f'clutch (button {p.clutch_button}) held', now)
        elif st is TeleopState.CLUTCHED and not clutch.stable and self.filtered is not None and self.cmd_T is not None:
            self._latch(self.filtered, self.cmd_T)
            self._go(TeleopState.ENGAGED, 'clutch released: re-latched at the commanded pose', now)
        return None

    def _engage_action(self, tb: float) -> bool:
        """An explicit engage: a request, or the engage button pressed (after a release, without the
        other button, held ``engage_hold``)."""
        if self.engage_request is not None:
            req, self.engage_request = self.engage_request, None
            return req
        b = self.buttons[self.p.engage_button]
        if b.chord or b.fired or b.stuck:
            return False
        if b.held_for(tb) >= self.p.engage_hold:
            b.fired = True
            return True
        return False

    def _maybe_engage(self, now: float, tb: float) -> None:
        if not self._engage_action(tb):
            return
        why = self._stream_ok(now) or ('' if self.robot_ready else f'robot not ready: {self.robot_why}')
        if not why and self.robot_T is None:
            why = 'no robot state yet'
        if why:
            self.reason = f'engage refused: {why}'
            self._changed = True
            self._logs.append(self.reason)
            return
        self._go(TeleopState.ALIGNING, 'engage', now)

    def _disengage_reason(self, now: float, tb: float) -> str:
        p = self.p
        stream = self._stream_ok(now)
        if stream:
            return stream
        if not self.robot_ready:
            return f'robot not ready: {self.robot_why}'
        if self.engage_request is False:
            self.engage_request = None
            return 'disengage requested'
        self.engage_request = None
        b = self.buttons[p.engage_button]
        if b.stuck:  # it can no longer disengage (toggle) or let go (deadman)
            return f'engage button {p.engage_button} stuck'
        if p.engage_mode == 'hold':
            if not b.stable:
                return f'deadman (button {p.engage_button}) released'
        elif not b.chord and not b.fired and b.held_for(tb) >= p.engage_hold:
            b.fired = True
            return f'engage button {p.engage_button} toggled off'
        if self.filtered is not None:
            out = mp.box_excess(self.filtered.p, self.ws_centre, self.ws_half + p.deadman_margin)
            if np.any(out != 0):
                return 'the stylus left the deadman volume'
        return ''

    def _stop_command(self) -> Command | None:
        """On disengage: hold the last commanded pose (pose outputs) or a zero twist (rate mode)."""
        if self.last is None:
            return None
        if self.p.mode == 'rate':
            return Command(self.last.stamp, 'twist', twist=np.zeros(6))
        if self.cmd_T is None:
            return None
        return Command(self.last.stamp, 'pose', T=self.cmd_T.copy(), arm_angle=self.psi_cmd)

    # ------------------------------------------------------------------ mapping
    def _latch(self, s: DeviceSample, T_robot: np.ndarray) -> None:
        """Latch the device and robot poses the relative mapping starts from."""
        self.latch = {'p_dev': s.p.copy(), 'R_dev': s.R.copy(), 'p_robot': T_robot[:3, 3].copy(),
                      'R_robot': T_robot[:3, :3].copy(), 't': s.stamp}
        self.hybrid_offset = np.zeros(3)

    def _command(self, s: DeviceSample, now: float) -> Command | None:
        st = self.state
        if st is TeleopState.ALIGNING:
            assert self.robot_T is not None
            self._latch(s, self.robot_T)
            self.cmd_T = self.robot_T.copy()
            self.cmd_stamp = s.stamp
            self.psi_cmd = self.robot_psi
            self.engaged_at = now
            self._go(TeleopState.ENGAGED, 'aligned: latched the device and the robot poses', now)
            if self.p.mode == 'rate':
                return Command(s.stamp, 'twist', twist=np.zeros(6))
            return Command(s.stamp, 'pose', T=self.cmd_T.copy(), arm_angle=self.psi_cmd)
        if st is TeleopState.CLUTCHED:
            if self.p.mode == 'rate':
                return Command(s.stamp, 'twist', twist=np.zeros(6))
            if self.cmd_T is None:
                return None
            self.cmd_stamp = s.stamp
            return Command(s.stamp, 'pose', T=self.cmd_T.copy(), arm_angle=self.psi_cmd)
        if st is not TeleopState.ENGAGED:
            return None
        if self.p.mode == 'rate':
            return Command(s.stamp, 'twist', twist=self._rate(s), arm_angle_rate=self._psi_rate(s, 0.0))
        return self._pose_command(s)

    def _rate(self, s: DeviceSample) -> np.ndarray:
        p, L = self.p, self.latch
        d = s.p - L['p_dev']
        w = mp.log_so3(s.R @ L['R_dev'].T)
        if p.orientation_lock:
            w = np.zeros(3)
        return mp.rate_twist(d, w, self.R_align, p.rate_gain, p.rate_deadband, p.rate_max_speed, p.rate_angular_gain,
                             p.rate_angular_deadband, p.rate_max_angular_speed)

    def _pose_command(self, s: DeviceSample) -> Command:
        p, L = self.p, self.latch
        dt = min(max(s.stamp - self.cmd_stamp, 1e-4), p.stale_timeout)
        d = s.p - L['p_dev']
        if p.mode == 'hybrid':
            d, beyond = mp.bubble_split(d, np.asarray(p.bubble_semi_axes))
            v = mp.clip_norm(self.R_align @ (p.rate_gain * beyond), p.rate_max_speed)
            self.hybrid_offset = self.hybrid_offset + v * dt
        pos = L['p_robot'] + self.R_align @ (self.scale * d) + self.hybrid_offset
        if p.orientation_lock:
            R = L['R_robot']
        else:
            R = mp.relative_rotation(s.R, L['R_dev'], L['R_robot'], self.R_align, p.rotation_scale)
        assert self.cmd_T is not None
        pos, R, capped = mp.cap_step(self.cmd_T[:3, 3], self.cmd_T[:3, :3], pos, R, dt, p.max_linear_speed,
                                     p.max_angular_speed)
        self.capped_steps += int(capped)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, pos
        self.cmd_T, self.cmd_stamp = T, s.stamp
        rate = self._psi_rate(s, dt)
        if p.output == 'ik_position':
            return Command(s.stamp, 'pose', T=T.copy(), arm_angle=self.psi_cmd)
        return Command(s.stamp, 'pose', T=T.copy(), arm_angle_rate=rate)

    def _psi_rate(self, s: DeviceSample, dt: float) -> float:
        """Arm-angle rate [rad/s] (NaN when held by the servo); integrates ``psi_cmd`` for the IK path."""
        p = self.p
        if p.arm_angle_mode == 'hold':
            return math.nan
        if p.arm_angle_mode == 'set':
            ref = self.psi_cmd if p.output == 'ik_position' else self.robot_psi
            err = math.remainder(p.arm_angle - ref, 2 * math.pi) if math.isfinite(ref) else 0.0
            rate = p.arm_angle_gain * err
        else:
            rate = p.arm_angle_gain * mp.roll_about_pen(s.R, self.latch['R_dev'])
        rate = max(-p.arm_angle_max_rate, min(p.arm_angle_max_rate, rate))
        self.psi_cmd = self.psi_cmd + rate * dt if math.isfinite(self.psi_cmd) else self.psi_cmd
        return rate

    # ------------------------------------------------------------------ force
    def force_step(self, now: float) -> np.ndarray:
        """The force for the device now (3,) [N] in omni_base; call it at ``force_rate``."""
        p, st = self.p, self.state
        s = self.filtered
        if not p.force_feedback or s is None or st in (TeleopState.DISABLED, TeleopState.FAULT, TeleopState.ALIGNING):
            self.force = self.shaper(np.zeros(3), 0.0)
            return self.force
        fp = p.force
        v = s.v if s.v is not None else np.zeros(3)
        f = boundary_force(s.p, v, self.ws_centre, self.ws_half, fp.boundary_stiffness, fp.boundary_damping)
        if st is TeleopState.ENGAGED:
            f = f + self._mode_force(s, v)
            if p.mode != 'rate' and self.cmd_T is not None and self.robot_T is not None:
                f = f + tracking_force(self.cmd_T[:3, 3], self.robot_T[:3, 3], self.R_align, self.scale,
                                       fp.tracking_stiffness)
        ramp = (now - self.engaged_at) / fp.ramp if fp.ramp > 0 else 1.0
        self.force = self.shaper(f, ramp)
        return self.force

    def _mode_force(self, s: DeviceSample, v: np.ndarray) -> np.ndarray:
        """Rate and hybrid modes: a spring beyond the deadband or bubble, and damping."""
        p, fp = self.p, self.p.force
        if p.mode == 'position':
            return -fp.damping * v
        d = s.p - self.latch['p_dev']
        beyond = mp.deadband(d, p.rate_deadband) if p.mode == 'rate' else mp.bubble_split(
            d, np.asarray(p.bubble_semi_axes))[1]
        return -fp.boundary_stiffness * beyond - fp.rate_damping * v
