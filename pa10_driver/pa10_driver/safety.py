"""Pure limit functions of the driver: clamping, limit-zone scaling, controlled stops.

Every function takes and returns ``(7,)`` numpy arrays (rad, rad/s, N·m) and never mutates its
inputs. No rclpy (core module).
"""

from __future__ import annotations

import numpy as np


def clamp(values: np.ndarray, limits: np.ndarray) -> tuple[np.ndarray, bool]:
    """Clip ``values`` into ``[-limits, limits]``.

    Returns:
        ``(clipped, changed)``: the clipped ``(7,)`` array and whether any element was clipped.
    """
    out = np.minimum(np.maximum(values, -limits), limits)
    return out, bool(np.any(out != values))


def clamp_positions(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, margin: float) -> tuple[np.ndarray, bool]:
    """Clip position targets into ``[q_min + margin, q_max − margin]`` [rad].

    Returns:
        ``(clipped, changed)``.
    """
    lo, hi = q_min + margin, q_max - margin
    out = np.minimum(np.maximum(q, lo), hi)
    return out, bool(np.any(out != q))


def limit_zone_scale(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray,
                     margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Largest allowed speed fraction towards the upper and the lower position limit.

    Inside the margin zone the fraction falls linearly from 1 (at ``margin`` from the limit) to 0
    (at the limit and beyond), so that a speed command towards a limit is scaled down and never
    crosses it.

    Args:
        q: ``(7,)`` measured joint angles [rad].
        q_min, q_max: ``(7,)`` limits [rad].
        margin: Width of the zone [rad], > 0.

    Returns:
        ``(up, down)``: ``(7,)`` fractions in [0, 1] for positive and negative speed.
    """
    up = np.clip((q_max - q) / margin, 0.0, 1.0)
    down = np.clip((q - q_min) / margin, 0.0, 1.0)
    return up, down


def limit_speed_near_limits(v: np.ndarray, q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray,
                            v_max: np.ndarray, margin: float) -> tuple[np.ndarray, bool]:
    """Scale a speed command down inside the limit zone (only the component towards the limit).

    The allowed speed towards a limit is ``v_max · fraction`` (:func:`limit_zone_scale`); a speed
    away from the limit is untouched.

    Returns:
        ``(v_limited, changed)``, ``(7,)`` [rad/s].
    """
    up, down = limit_zone_scale(q, q_min, q_max, margin)
    out = np.minimum(np.maximum(v, -v_max * down), v_max * up)
    return out, bool(np.any(out != v))


def torque_pushes_into_limit(tau: np.ndarray, qd: np.ndarray, q: np.ndarray, q_min: np.ndarray,
                             q_max: np.ndarray, margin: float) -> np.ndarray:
    """Axes inside the limit zone whose torque or speed points towards the near limit.

    Returns:
        ``(7,)`` bool; the servo loop takes those axes out of torque mode and stops them.
    """
    near_hi = q >= q_max - margin
    near_lo = q <= q_min + margin
    return (near_hi & ((tau > 0) | (qd > 0))) | (near_lo & ((tau < 0) | (qd < 0)))


def ramp_towards(v: np.ndarray, target: np.ndarray, a_max: np.ndarray, dt: float) -> np.ndarray:
    """Move a speed ``v`` towards ``target`` by at most ``a_max · dt`` per axis [rad/s]."""
    step = a_max * dt
    return v + np.minimum(np.maximum(target - v, -step), step)
