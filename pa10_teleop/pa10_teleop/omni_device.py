"""The simulated Omni's device model (docs/phantom_omni.md, "The simulator"), ROS-free.

A 1 kHz joint-space state: the scripted hand pulls the stylus through a spring-damper coupling,
the commanded force pushes it (so force feedback is visible in the pose), the position is projected
onto the reachable set (device IK with the joint ranges), and the sensors read it as the device
does: quantised encoders on the three actuated joints, noisy and offset gimbal potentiometers,
the velocity either from the model plus noise (saw, CRTK) or as the omni_msgs-family drivers compute
it (backward difference and a 20 Hz Butterworth). The force path has the device's cap and a
thermal guard. Frames ``omni_base``; units m, rad, s, N.
"""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np

from pa10_teleop.omni_model import OmniGeometry, clamp_joints, fk, fk_position, gimbal_from_rotation, ik_position

#: Third-order Butterworth, 20 Hz at 1 kHz (the omni_msgs drivers' velocity filter): b, a.
BUTTER_B = (0.2196e-3, 0.6588e-3, 0.6588e-3, 0.2196e-3)
BUTTER_A = (1.0, -2.7488, 2.5282, -0.7776)


@dataclasses.dataclass(frozen=True)
class DeviceParams:
    """The device model's constants (defaults: docs/phantom_omni.md).

    Attributes:
        hand_stiffness, hand_damping: Hand-stylus coupling [N/m], [N·s/m].
        mass: Hand plus device mass at the gimbal centre [kg].
        rigid_hand: The stylus follows the script exactly (no coupling, forces have no effect).
        encoder_step: Quantisation of the actuated joints [rad] (0.055 mm at 133 mm).
        gimbal_noise: White noise of the gimbal angles [rad].
        gimbal_walk: Random walk of the gimbal angles [rad/√s].
        gimbal_offset: Largest constant offset per run of each gimbal angle [rad].
        velocity_noise: Noise of the model velocity [m/s].
        max_force: Force cap [N]; above it ``exceeded_max_force`` is raised.
        continuous_force, warm_time: A 1 s RMS above this [N] for this long [s] warms the motors.
        cool_force, cool_time: The output stays off until the RMS has been below this [N] this long [s].
        force_watchdog: A force older than this [s] is dropped; 0 = held forever, as the real drivers do.
        seed: Random seed of the noise.
    """

    geometry: OmniGeometry = OmniGeometry()
    hand_stiffness: float = 300.0
    hand_damping: float = 8.0
    mass: float = 0.345
    rigid_hand: bool = False
    encoder_step: float = 2.0 * math.pi / 15000.0
    gimbal_noise: float = 1.5e-3
    gimbal_walk: float = 0.5e-3
    gimbal_offset: float = math.radians(2.0)
    velocity_noise: float = 0.002
    max_force: float = 3.3
    continuous_force: float = 0.88
    warm_time: float = 10.0
    cool_force: float = 0.5
    cool_time: float = 5.0
    force_watchdog: float = 0.0
    seed: int = 0


@dataclasses.dataclass
class Reading:
    """What the device's sensors read at one sample (omni_base, SI)."""

    t: float
    q: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    driver_velocity: np.ndarray
    force: np.ndarray
    exceeded_max_force: bool
    warm_motors: bool
    at_limit: bool


class ForceGuard:
    """The device's force path: cap, 1 s RMS, thermal guard (motors warm → output off)."""

    def __init__(self, p: DeviceParams, dt: float) -> None:
        self.p = p
        self.window = max(1, int(round(1.0 / dt)))
        self.sq = np.zeros(self.window)
        self.k = 0
        self.sum_sq = 0.0
        self.hot_for = 0.0
        self.cool_for = 0.0
        self.warm = False
        self.exceeded = False

    @property
    def rms(self) -> float:
        """RMS of the applied force over the last second [N]."""
        return math.sqrt(max(self.sum_sq, 0.0) / self.window)

    def apply(self, f: np.ndarray, dt: float) -> np.ndarray:
        """The force the motors produce (3,) [N] for the commanded ``f`` over one step."""
        n = float(np.linalg.norm(f))
        self.exceeded = n > self.p.max_force
        out = f * (self.p.max_force / n) if self.exceeded else np.array(f, dtype=float)
        rms = self.rms
        self.hot_for = self.hot_for + dt if rms > self.p.continuous_force else 0.0
        self.cool_for = self.cool_for + dt if rms < self.p.cool_force else 0.0
        if self.hot_for >= self.p.warm_time:
            self.warm = True
        elif self.warm and self.cool_for >= self.p.cool_time:
            self.warm = False
        if self.warm:
            out = np.zeros(3)
        s = float(out @ out)
        self.sum_sq += s - self.sq[self.k]
        self.sq[self.k] = s
        self.k = (self.k + 1) % self.window
        return out


class OmniDevice:
    """The simulated device: :meth:`step` advances one internal sample (1 ms by default)."""

    def __init__(self, p: DeviceParams, p0: np.ndarray, R0: np.ndarray, dt: float = 0.001) -> None:
        self.p = p
        self.dt = dt
        self.rng = random.Random(p.seed)
        q0, _ = self._project(np.asarray(p0, dtype=float), R0)
        self.q = q0
        self.pos = fk_position(q0, p.geometry)
        self.vel = np.zeros(3)
        self.target_prev = self.pos.copy()
        self.guard = ForceGuard(p, dt)
        self.force_cmd = np.zeros(3)
        self.force_time = -math.inf
        self.offset = np.array([self.rng.uniform(-p.gimbal_offset, p.gimbal_offset) for _ in range(3)])
        self.walk = np.zeros(3)
        self.encoders_zero = False
        self.hist = [self.pos.copy()] * 2
        self.filt_x = [np.zeros(3)] * 3
        self.filt_y = [np.zeros(3)] * 3
        self.at_limit = False

    def _project(self, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, bool]:
        qa, reachable = ik_position(p, self.p.geometry)
        q = np.concatenate([qa, gimbal_from_rotation(qa, R)])
        qc, limited = clamp_joints(q, self.p.geometry)
        return qc, limited or not reachable

    def command_force(self, f_base: np.ndarray, t: float) -> None:
        """Store a commanded force (3,) [N] in omni_base; it is held until the next one."""
        self.force_cmd = np.array(f_base, dtype=float)
        self.force_time = t

    def _hand(self, target: np.ndarray, force: np.ndarray) -> None:
        """Spring-damper hand coupling plus the motor force, semi-implicit Euler."""
        dt, p = self.dt, self.p
        v_target = (target - self.target_prev) / dt
        self.target_prev = target.copy()
        if p.rigid_hand:
            self.vel = (target - self.pos) / dt
            self.pos = target.copy()
            return
        a = (p.hand_stiffness * (target - self.pos) + p.hand_damping * (v_target - self.vel) + force) / p.mass
        self.vel = self.vel + dt * a
        self.pos = self.pos + dt * self.vel

    def _sensed_joints(self) -> np.ndarray:
        """Joint angles as the sensors read them: quantised encoders, noisy offset gimbal."""
        p = self.p
        th = np.array([-self.q[0], self.q[1], self.q[1] + self.q[2]])
        th = np.zeros(3) if self.encoders_zero else np.round(th / p.encoder_step) * p.encoder_step
        self.walk += np.array([self.rng.gauss(0.0, p.gimbal_walk * math.sqrt(self.dt)) for _ in range(3)])
        noise = np.array([self.rng.gauss(0.0, p.gimbal_noise) for _ in range(3)])
        gimbal = self.q[3:] + self.offset + self.walk + noise
        return np.concatenate([[-th[0], th[1], th[2] - th[1]], gimbal])

    def _driver_velocity(self, pos: np.ndarray) -> np.ndarray:
        """Backward difference over 2 samples, then the 3rd-order Butterworth (per axis)."""
        raw = (pos - self.hist[0]) / (2.0 * self.dt)
        self.hist = [self.hist[1], pos.copy()]
        b, a = BUTTER_B, BUTTER_A
        y = (b[0] * raw + b[1] * self.filt_x[0] + b[2] * self.filt_x[1] + b[3] * self.filt_x[2]
             - a[1] * self.filt_y[0] - a[2] * self.filt_y[1] - a[3] * self.filt_y[2])
        self.filt_x = [raw, self.filt_x[0], self.filt_x[1]]
        self.filt_y = [y, self.filt_y[0], self.filt_y[1]]
        return y

    def step(self, t: float, target_p: np.ndarray, target_R: np.ndarray) -> Reading:
        """Advance one sample to time ``t`` [s] toward the hand's target pose; return the sensor reading."""
        p = self.p
        f_cmd = self.force_cmd
        if p.force_watchdog > 0 and t - self.force_time > p.force_watchdog:
            f_cmd = np.zeros(3)
        force = self.guard.apply(f_cmd, self.dt)
        self._hand(np.asarray(target_p, dtype=float), force)
        q, self.at_limit = self._project(self.pos, target_R)
        if self.at_limit:  # a joint stop or the end of reach: the stylus stays on the reachable set
            projected = fk_position(q, p.geometry)
            self.vel = np.zeros(3) if p.rigid_hand else self.vel * 0.0
            self.pos = projected
        self.q = q
        qs = self._sensed_joints()
        pos, R = fk(qs, p.geometry)
        v = self.vel + np.array([self.rng.gauss(0.0, p.velocity_noise) for _ in range(3)])
        return Reading(t, qs, pos, R, v, self._driver_velocity(pos), force, self.guard.exceeded, self.guard.warm,
                       self.at_limit)
