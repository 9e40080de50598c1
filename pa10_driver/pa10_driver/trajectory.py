"""Jerk-limited joint references with ruckig (state-to-state targets only; no cloud, no Pro API).

:class:`ReferenceGenerator` keeps a reference state ``(q_ref, qd_ref, qdd_ref)`` and moves it, one
servo cycle at a time, towards a position target (POSITION and HOLD modes) or along a list of
waypoints (TRAJECTORY mode), within the model's velocity, acceleration and jerk limits. A new
target or a new trajectory starts from the current reference state, so replacing a running
motion is smooth (continuous position, velocity and acceleration).

No rclpy (core module). Units: rad, rad/s, rad/s², rad/s³, s. Shapes ``(7,)``.
"""

from __future__ import annotations

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig


def waypoint_velocities(times: np.ndarray, positions: np.ndarray, v_max: np.ndarray) -> np.ndarray:
    """Velocities at waypoints where the trajectory gives none: central differences, zero at the ends.

    The first point takes the current state (no target velocity), the last is a stop, and a joint
    whose path turns back at a point gets zero velocity there (it keeps its position between the
    neighbours). Vectorised: a long trajectory costs microseconds per thousand points.

    Args:
        times: ``(n,)`` [s], non-decreasing.
        positions: ``(n, k)`` [rad].
        v_max: ``(k,)`` velocity limits [rad/s] (the result is clipped to them).

    Returns:
        ``(n, k)`` [rad/s].
    """
    positions = np.asarray(positions, dtype=float)
    v = np.zeros_like(positions)
    if len(times) < 3:
        return v
    times = np.asarray(times, dtype=float)
    dt = (times[2:] - times[:-2])[:, None]
    inner = np.divide(positions[2:] - positions[:-2], dt, out=np.zeros_like(positions[1:-1]), where=dt > 0)
    turning = (positions[1:-1] - positions[:-2]) * (positions[2:] - positions[1:-1]) <= 0
    inner[turning] = 0.0
    v[1:-1] = inner
    return np.clip(v, -v_max, v_max)


class ReferenceGenerator:
    """Online jerk-limited reference for 7 joints.

    Args:
        v_max, a_max, j_max: ``(7,)`` velocity, acceleration and jerk limits [rad/s, rad/s², rad/s³].
        period: Nominal servo cycle [s].
    """

    def __init__(self, v_max: np.ndarray, a_max: np.ndarray, j_max: np.ndarray, period: float) -> None:
        self.n = len(v_max)
        self.period = float(period)
        self._otg = Ruckig(self.n, self.period)
        self._inp = InputParameter(self.n)
        self._out = OutputParameter(self.n)
        self._inp.max_velocity = list(map(float, v_max))
        self._inp.max_acceleration = list(map(float, a_max))
        self._inp.max_jerk = list(map(float, j_max))
        self.v_max = np.asarray(v_max, dtype=float)
        self.q = np.zeros(self.n)
        self.qd = np.zeros(self.n)
        self.qdd = np.zeros(self.n)
        # waypoints as arrays (times (n,), positions and velocities (n, 7)) and the next one's index
        self._wp_times = np.zeros(0)
        self._wp_pos = np.zeros((0, self.n))
        self._wp_vel = np.zeros((0, self.n))
        self._wp_next = 0
        self._segment_start = 0.0
        self._elapsed = 0.0
        self.active = False
        self.error = ''

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set the reference state to ``q`` (and ``qd``, default 0), acceleration 0, and stop."""
        self.q = np.array(q, dtype=float)
        self.qd = np.zeros(self.n) if qd is None else np.clip(np.asarray(qd, dtype=float), -self.v_max, self.v_max)
        self.qdd = np.zeros(self.n)
        self._clear_waypoints()
        self.active = False
        self._set_target(self.q if qd is None else self.q, np.zeros(self.n), 0.0)

    def _set_target(self, q: np.ndarray, qd: np.ndarray, min_duration: float) -> None:
        inp = self._inp
        inp.current_position = self.q.tolist()
        inp.current_velocity = self.qd.tolist()
        inp.current_acceleration = self.qdd.tolist()
        inp.target_position = np.asarray(q, dtype=float).tolist()
        inp.target_velocity = np.asarray(qd, dtype=float).tolist()
        inp.target_acceleration = [0.0] * self.n
        inp.minimum_duration = float(min_duration) if min_duration > 0 else None

    def set_target(self, q: np.ndarray, qd: np.ndarray | None = None, min_duration: float = 0.0) -> None:
        """Move to the position target ``q`` ``(7,)`` [rad] (from the current reference).

        Args:
            q: Target [rad].
            qd: Velocity at the target [rad/s] (default 0: stop there). With a non-zero velocity
                (a streamed target moving on), the reference arrives moving and then, unless a new
                target came meanwhile, stops smoothly and comes back to ``q``.
            min_duration: The motion takes at least this long [s] (a streamed target re-set every
                cycle with a horizon: the reference then moves with the stream instead of racing it).
        """
        self._clear_waypoints()
        v = np.zeros(self.n) if qd is None else np.clip(np.asarray(qd, dtype=float), -self.v_max, self.v_max)
        self._set_target(q, v, min_duration)
        self.active = True

    def set_waypoint_arrays(self, times: np.ndarray, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Follow the waypoints ``times`` ``(n,)`` [s], ``positions``, ``velocities`` ``(n, 7)`` in order.

        Replaces any running motion smoothly; O(1) in ``n`` (the arrays are kept, not copied into objects).
        """
        self._wp_times, self._wp_pos, self._wp_vel = times, positions, velocities
        self._wp_next = 0
        self._elapsed = 0.0
        self._segment_start = 0.0
        self.active = len(times) > 0
        if self.active:
            self._next_waypoint()

    def _clear_waypoints(self) -> None:
        self._wp_next = len(self._wp_times)

    @property
    def _waypoints_left(self) -> bool:
        return self._wp_next < len(self._wp_times)

    def _next_waypoint(self) -> None:
        k = self._wp_next
        self._wp_next += 1
        self._set_target(self._wp_pos[k], self._wp_vel[k], float(self._wp_times[k]) - self._elapsed)

    @property
    def trajectory_active(self) -> bool:
        """True while waypoints remain or the last segment runs."""
        return self.active

    @property
    def target(self) -> np.ndarray:
        """The current segment's target position ``(7,)`` [rad]."""
        return np.asarray(self._inp.target_position, dtype=float)

    def step(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance the reference by ``dt`` [s]; return ``(q_ref, qd_ref)``."""
        if not self.active:
            return self.q, np.zeros(self.n)
        self._otg.delta_time = float(dt)
        res = self._otg.update(self._inp, self._out)
        if res not in (Result.Working, Result.Finished):
            # Infeasible target (should not happen with clipped inputs): stop where we are.
            self.error = f'ruckig: {res}'
            self._clear_waypoints()
            self._set_target(self.q, np.zeros(self.n), 0.0)
            res = self._otg.update(self._inp, self._out)
            if res not in (Result.Working, Result.Finished):
                self.active = False
                self.qd = np.zeros(self.n)
                return self.q, self.qd
        out = self._out
        self.q = np.array(out.new_position)
        self.qd = np.array(out.new_velocity)
        self.qdd = np.array(out.new_acceleration)
        out.pass_to_input(self._inp)
        self._elapsed += dt
        if res == Result.Finished:
            if self._waypoints_left:
                self._next_waypoint()
            elif any(self._inp.target_velocity):
                self._set_target(self.target, np.zeros(self.n), 0.0)  # arrived moving: stop, come back
            else:
                self.active = False
                self.qd = np.zeros(self.n)
                self.qdd = np.zeros(self.n)
        return self.q, self.qd
