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

from pa10_teleop.omni_model import OmniGeometry, clamp_arm, clamp_joints, fk, fk_arm, gimbal_from_rotation, ik_arm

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
    """The simulated device: :meth:`step` advances one internal sample (1 ms by default).

    The per-sample physics (hand coupling, force, projection onto the reachable set) is plain float
    arithmetic; the sensors are read only for the samples that are published (``read``), except the
    omni_msgs-family velocity filter, which runs on every sample as the drivers' does
    (``driver_velocity``).
    """

    def __init__(self, p: DeviceParams, p0: np.ndarray, R0: np.ndarray, dt: float = 0.001,
                 driver_velocity: bool = False) -> None:
        self.p = p
        self.dt = dt
        self.driver_velocity = driver_velocity
        self.rng = random.Random(p.seed)
        geo = p.geometry
        w, s, e, _ = ik_arm(float(p0[0]), float(p0[1]), float(p0[2]), geo)
        w, s, e, _ = clamp_arm(w, s, e, geo)
        self.arm = (w, s, e)
        self.pos = list(fk_arm(w, s, e, geo))
        self.vel = [0.0, 0.0, 0.0]
        self.target_prev = list(self.pos)
        self.guard = ForceGuard(p, dt)
        self.force_cmd = np.zeros(3)
        self.force_time = -math.inf
        self.offset = np.array([self.rng.uniform(-p.gimbal_offset, p.gimbal_offset) for _ in range(3)])
        self.walk = np.zeros(3)
        self.walk_time = 0.0
        self.encoders_zero = False
        self.hist = [tuple(self.pos)] * 2
        self.filt_x = [(0.0, 0.0, 0.0)] * 3
        self.filt_y = [(0.0, 0.0, 0.0)] * 3
        self.driver_vel = (0.0, 0.0, 0.0)
        self.at_limit = False
        self.applied = np.zeros(3)

    def command_force(self, f_base: np.ndarray, t: float) -> None:
        """Store a commanded force (3,) [N] in omni_base; it is held until the next one."""
        self.force_cmd = np.array(f_base, dtype=float)
        self.force_time = t

    def _hand(self, target: tuple[float, float, float], force: np.ndarray) -> None:
        """Spring-damper hand coupling plus the motor force, semi-implicit Euler."""
        dt, p = self.dt, self.p
        prev, self.target_prev = self.target_prev, list(target)
        if p.rigid_hand:
            self.vel = [(target[i] - self.pos[i]) / dt for i in range(3)]
            self.pos = list(target)
            return
        k, b, m = p.hand_stiffness, p.hand_damping, p.mass
        for i in range(3):
            vt = (target[i] - prev[i]) / dt
            a = (k * (target[i] - self.pos[i]) + b * (vt - self.vel[i]) + force[i]) / m
            self.vel[i] += dt * a
            self.pos[i] += dt * self.vel[i]

    def _quantised_arm(self) -> tuple[float, float, float]:
        """The actuated joints as the encoders read them (θ1..θ3 quantised, or zero)."""
        if self.encoders_zero:
            return 0.0, 0.0, 0.0
        q = self.p.encoder_step
        w, s, e = self.arm
        t1, t2, t3 = (round(v / q) * q for v in (-w, s, s + e))
        return -t1, t2, t3 - t2

    def _filter_driver_velocity(self) -> None:
        """Backward difference over 2 samples of the sensed position, then the 3rd-order Butterworth."""
        pos = fk_arm(*self._quantised_arm(), self.p.geometry)
        h0, self.hist = self.hist[0], [self.hist[1], pos]
        raw = tuple((pos[i] - h0[i]) / (2.0 * self.dt) for i in range(3))
        b, a = BUTTER_B, BUTTER_A
        x, y = self.filt_x, self.filt_y
        out = tuple(b[0] * raw[i] + b[1] * x[0][i] + b[2] * x[1][i] + b[3] * x[2][i]
                    - a[1] * y[0][i] - a[2] * y[1][i] - a[3] * y[2][i] for i in range(3))
        self.filt_x = [raw, x[0], x[1]]
        self.filt_y = [out, y[0], y[1]]
        self.driver_vel = out

    def step(self, t: float, target_p, target_R: np.ndarray | None = None, read: bool = True) -> Reading | None:
        """Advance one sample to time ``t`` [s] toward the hand's target; return the sensor reading
        (``read``; it needs ``target_R``, the orientation the hand gives the stylus) or None."""
        p, geo = self.p, self.p.geometry
        f_cmd = self.force_cmd
        if p.force_watchdog > 0 and t - self.force_time > p.force_watchdog:
            f_cmd = np.zeros(3)
        self.applied = self.guard.apply(f_cmd, self.dt)
        self._hand((float(target_p[0]), float(target_p[1]), float(target_p[2])), self.applied)
        w, s, e, reachable = ik_arm(self.pos[0], self.pos[1], self.pos[2], geo)
        w, s, e, clamped = clamp_arm(w, s, e, geo)
        self.arm = (w, s, e)
        self.at_limit = clamped or not reachable
        if self.at_limit:  # a joint stop or the end of reach: the stylus stays on the reachable set
            self.pos = list(fk_arm(w, s, e, geo))
            self.vel = [0.0, 0.0, 0.0]
        if self.driver_velocity:
            self._filter_driver_velocity()
        return self.read(t, target_R) if read else None

    def read(self, t: float, target_R: np.ndarray) -> Reading:
        """The sensors now: quantised encoders, the gimbal (following the hand's orientation within
        its ranges) with offset, random walk and noise; the pose by the device's FK."""
        p, geo = self.p, self.p.geometry
        arm = np.array(self.arm)
        gimbal = gimbal_from_rotation(arm, target_R)
        q_true, _ = clamp_joints(np.concatenate([arm, gimbal]), geo)
        elapsed, self.walk_time = t - self.walk_time, t
        if p.gimbal_walk > 0 and elapsed > 0:
            self.walk += np.array([self.rng.gauss(0.0, p.gimbal_walk * math.sqrt(elapsed)) for _ in range(3)])
        noise = np.array([self.rng.gauss(0.0, p.gimbal_noise) for _ in range(3)]) if p.gimbal_noise > 0 else 0.0
        qs = np.concatenate([self._quantised_arm(), q_true[3:] + self.offset + self.walk + noise])
        pos, R = fk(qs, geo)
        v = np.array(self.vel)
        if p.velocity_noise > 0:
            v = v + np.array([self.rng.gauss(0.0, p.velocity_noise) for _ in range(3)])
        return Reading(t, qs, pos, R, v, np.array(self.driver_vel), self.applied, self.guard.exceeded,
                       self.guard.warm, self.at_limit)
