"""Joint trajectories: jerk-limited point-to-point moves (ruckig) and the thesis's trapezoidal profile.

Every generator returns a :class:`JointTrajectory` of arrays sampled at a fixed rate: times ``t``
``(N,)`` [s] from 0, and ``q`` [rad], ``qd`` [rad/s], ``qdd`` [rad/s²], each ``(N, 7)``. The last
sample is the end of the motion (so the sample spacing of the last interval may be shorter).

ruckig is used only for state-to-state targets computed offline on this machine (its community
version's intermediate waypoints go through a cloud service; we never use them).

No rclpy here (core module).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pa10_kinematics.errors import InputError
from pa10_kinematics.kinematics import check_q
from pa10_kinematics.model import N_JOINTS, Pa10Model, default_model

#: The thesis's E4 profile (pa10_model.md 7.3, thesis_experiments.md E4): displacement of every
#: moving joint [rad], cruise speed [rad/s], acceleration = deceleration [rad/s²], locked joint (0-based).
E4_DISPLACEMENT = 1.0  # [rad]
E4_CRUISE_VELOCITY = 0.5  # [rad/s]
E4_ACCELERATION = 0.8  # [rad/s²]
E4_LOCKED_JOINT = 2  # S3
#: E4 start configurations [rad].
E4_START_CONFIGURATIONS: dict[str, tuple[float, ...]] = {
    'home': (0.0,) * N_JOINTS,
    'bent': (0.0, math.pi / 4, 0.0, math.pi / 2, 0.0, math.pi / 4, 0.0),
}


@dataclasses.dataclass(frozen=True)
class JointTrajectory:
    """A sampled joint trajectory.

    Attributes:
        t: ``(N,)`` sample times from 0 [s], increasing.
        q, qd, qdd: ``(N, 7)`` positions [rad], velocities [rad/s], accelerations [rad/s²].
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return float(self.t[-1])

    def __iter__(self):
        """Unpack as ``t, q, qd, qdd = trajectory``."""
        return iter((self.t, self.q, self.qd, self.qdd))


def _check_rate(rate: float) -> float:
    r = float(rate)
    if not math.isfinite(r) or r <= 0:
        raise InputError(f'rate must be a finite number > 0 [Hz], got {rate!r}')
    return r


def _sample_times(duration: float, rate: float) -> np.ndarray:
    """``0, 1/rate, ...`` up to ``duration``, with ``duration`` itself as the last sample."""
    n = int(math.floor(duration * rate + 1e-9))
    t = np.arange(n + 1) / rate
    if duration - t[-1] > 1e-9:
        t = np.append(t, duration)
    return t


def _limits(name: str, value: object, default: np.ndarray) -> np.ndarray:
    arr = np.asarray(default if value is None else value, dtype=float)
    arr = np.broadcast_to(arr, (N_JOINTS,)).astype(float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InputError(f'{name}: expected 7 finite values > 0, got {arr.tolist()}')
    return arr


def _check_joint_vector(v: object, name: str) -> np.ndarray:
    """A finite ``(7,)`` vector, or :class:`InputError` (the kinematics package's one check)."""
    return check_q(v, name)


def point_to_point(
    q_start: object,
    q_goal: object,
    rate: float,
    model: Pa10Model | None = None,
    *,
    velocity_limits: object = None,
    acceleration_limits: object = None,
    jerk_limits: object = None,
    qd_start: object = None,
    qdd_start: object = None,
) -> JointTrajectory:
    """Time-synchronised jerk-limited move from a state to a goal at rest (ruckig, offline).

    Args:
        q_start, q_goal: ``(7,)`` start and goal positions [rad] (goal inside the model's limits).
        rate: Sampling rate [Hz].
        model: Source of the default limits (``velocity_limits``, ``acceleration_limits``,
            ``jerk_limits``, ``q_min``/``q_max``); default ``pa10_7c``.
        velocity_limits, acceleration_limits, jerk_limits: Per-joint limits overriding the model's
            [rad/s, rad/s², rad/s³] (scalar or ``(7,)``).
        qd_start, qdd_start: Start velocity and acceleration (default rest).

    Returns:
        The sampled trajectory; every joint reaches the goal at the same time, within the limits.

    Raises:
        InputError: bad shapes, non-finite values, a goal outside the position limits, bad limits,
            or ruckig rejecting the input.
    """
    import ruckig

    m = model or default_model()
    rate = _check_rate(rate)
    q0 = _check_joint_vector(q_start, 'q_start')
    q1 = _check_joint_vector(q_goal, 'q_goal')
    v0 = np.zeros(N_JOINTS) if qd_start is None else _check_joint_vector(qd_start, 'qd_start')
    a0 = np.zeros(N_JOINTS) if qdd_start is None else _check_joint_vector(qdd_start, 'qdd_start')
    if np.any(q1 < m.q_min) or np.any(q1 > m.q_max):
        bad = np.flatnonzero((q1 < m.q_min) | (q1 > m.q_max)).tolist()
        raise InputError(f'q_goal: joints {bad} outside the position limits')
    vmax = _limits('velocity_limits', velocity_limits, m.velocity_limits)
    amax = _limits('acceleration_limits', acceleration_limits, m.acceleration_limits)
    jmax = _limits('jerk_limits', jerk_limits, m.jerk_limits)
    otg = ruckig.Ruckig(N_JOINTS)
    inp = ruckig.InputParameter(N_JOINTS)
    inp.current_position, inp.current_velocity, inp.current_acceleration = q0.tolist(), v0.tolist(), a0.tolist()
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * N_JOINTS
    inp.target_acceleration = [0.0] * N_JOINTS
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax.tolist(), amax.tolist(), jmax.tolist()
    traj = ruckig.Trajectory(N_JOINTS)
    try:
        result = otg.calculate(inp, traj)
    except RuntimeError as exc:  # ruckig raises on invalid input
        raise InputError(f'ruckig rejected the move: {exc}') from exc
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise InputError(f'ruckig could not compute the move: {result}')
    t = _sample_times(traj.duration, rate)
    q = np.empty((t.size, N_JOINTS))
    qd = np.empty_like(q)
    qdd = np.empty_like(q)
    for n, tn in enumerate(t):
        p, v, a = traj.at_time(float(tn))[:3]
        q[n], qd[n], qdd[n] = p, v, a
    return JointTrajectory(t, q, qd, qdd)


def _trapezoid_1d(distance: float, v_cruise: float, accel: float, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """One joint's trapezoidal (or triangular) profile at times ``t``; returns ``(s, v, a)``."""
    sign = math.copysign(1.0, distance)
    dist = abs(distance)
    if dist == 0.0:
        z = np.zeros_like(t)
        return z, z.copy(), z.copy()
    t_acc = v_cruise / accel
    if accel * t_acc * t_acc >= dist:  # no cruise phase: triangular profile
        t_acc = math.sqrt(dist / accel)
        v_peak = accel * t_acc
        t_cruise = 0.0
    else:
        v_peak = v_cruise
        t_cruise = (dist - accel * t_acc * t_acc) / v_cruise
    t1, t2, t_end = t_acc, t_acc + t_cruise, 2 * t_acc + t_cruise
    s = np.empty_like(t)
    v = np.empty_like(t)
    a = np.empty_like(t)
    ph1 = t < t1
    ph2 = (t >= t1) & (t < t2)
    ph3 = (t >= t2) & (t < t_end)
    ph4 = t >= t_end
    s[ph1], v[ph1], a[ph1] = 0.5 * accel * t[ph1] ** 2, accel * t[ph1], accel
    s1 = 0.5 * accel * t1 * t1
    s[ph2], v[ph2], a[ph2] = s1 + v_peak * (t[ph2] - t1), v_peak, 0.0
    td = t_end - t[ph3]
    s[ph3], v[ph3], a[ph3] = dist - 0.5 * accel * td**2, accel * td, -accel
    s[ph4], v[ph4], a[ph4] = dist, 0.0, 0.0
    return sign * s, sign * v, sign * a


def trapezoid_duration(distance: float, v_cruise: float, accel: float) -> float:
    """Duration [s] of a trapezoidal (triangular when short) profile over ``|distance|`` [rad]."""
    dist = abs(float(distance))
    if dist == 0:
        return 0.0
    if v_cruise * v_cruise / accel >= dist:
        return 2 * math.sqrt(dist / accel)
    return dist / v_cruise + v_cruise / accel


def trapezoid(
    q_start: object,
    displacement: object,
    v_cruise: object,
    accel: object,
    rate: float,
) -> JointTrajectory:
    """Per-joint trapezoidal velocity profiles (independent, each at its own cruise speed).

    Each joint accelerates at ``accel``, cruises at ``v_cruise`` and decelerates at ``accel``
    (a triangle when the displacement is too short to reach cruise). The acceleration is
    piecewise constant: this is the thesis's profile, not a jerk-limited one.

    Args:
        q_start: ``(7,)`` start positions [rad].
        displacement: ``(7,)`` signed displacement per joint [rad] (0 keeps the joint still).
        v_cruise, accel: Cruise speed [rad/s] and acceleration = deceleration [rad/s²], scalar or ``(7,)``, > 0.
        rate: Sampling rate [Hz].

    Raises:
        InputError: bad shapes or values.
    """
    rate = _check_rate(rate)
    q0 = _check_joint_vector(q_start, 'q_start')
    dq = _check_joint_vector(displacement, 'displacement')
    vc = _limits('v_cruise', v_cruise, np.ones(N_JOINTS))
    ac = _limits('accel', accel, np.ones(N_JOINTS))
    duration = max(trapezoid_duration(d, v, a) for d, v, a in zip(dq, vc, ac))
    t = _sample_times(duration, rate) if duration > 0 else np.zeros(1)
    q = np.empty((t.size, N_JOINTS))
    qd = np.empty_like(q)
    qdd = np.empty_like(q)
    for j in range(N_JOINTS):
        s, v, a = _trapezoid_1d(float(dq[j]), float(vc[j]), float(ac[j]), t)
        q[:, j], qd[:, j], qdd[:, j] = q0[j] + s, v, a
    return JointTrajectory(t, q, qd, qdd)


def e4_profile(q_start: object = E4_START_CONFIGURATIONS['home'], rate: float = 500.0) -> JointTrajectory:
    """The thesis's E4 test profile: every joint but S3 moves +1 rad (0.5 rad/s, 0.8 rad/s², 2.625 s).

    Args:
        q_start: ``(7,)`` start configuration [rad]; S3 must be 0 there (it is locked at 0).
        rate: Sampling rate [Hz].

    Raises:
        InputError: bad ``q_start`` (including a non-zero S3) or rate.
    """
    q0 = _check_joint_vector(q_start, 'q_start')
    if q0[E4_LOCKED_JOINT] != 0.0:
        raise InputError(f'q_start: joint {E4_LOCKED_JOINT + 1} (S3) is locked at 0 in E4, got {q0[E4_LOCKED_JOINT]}')
    dq = np.full(N_JOINTS, E4_DISPLACEMENT)
    dq[E4_LOCKED_JOINT] = 0.0
    return trapezoid(q0, dq, E4_CRUISE_VELOCITY, E4_ACCELERATION, rate)


def finite_difference_check(traj: JointTrajectory) -> float:
    """Largest mismatch between ``qd`` and the central difference of ``q`` [rad/s] (a consistency check)."""
    dt = np.diff(traj.t)
    fd = np.diff(traj.q, axis=0) / dt[:, None]
    mid = 0.5 * (traj.qd[1:] + traj.qd[:-1])
    return float(np.max(np.abs(fd - mid))) if fd.size else 0.0
