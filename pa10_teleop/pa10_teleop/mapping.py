"""Device → robot mapping of the teleop bridge (docs/phantom_omni.md, "Teleoperation"), ROS-free.

Pure functions over numpy arrays. Device quantities are in ``omni_base`` (stylus pose, m), robot
quantities in ``pa10_base_link`` (flange pose, m). ``R_align`` (3, 3) maps ``omni_base`` axes onto
``pa10_base_link`` axes; ``scale`` (3,) is per device axis.
"""

from __future__ import annotations

import math

import numpy as np


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of the rotation vector ``w`` (3,) [rad] (Rodrigues)."""
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return np.eye(3)
    k = np.asarray(w, dtype=float) / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(th) * K + (1.0 - math.cos(th)) * (K @ K)


def log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) [rad] of the rotation matrix ``R`` (3, 3), angle in [0, π]."""
    c = max(-1.0, min(1.0, 0.5 * (float(np.trace(R)) - 1.0)))
    th = math.acos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-9:
        return 0.5 * v
    if math.pi - th < 1e-6:  # near π, R ≈ 2kkᵀ − I: the axis from the column of (R + I)/2
        S = 0.5 * (np.asarray(R, dtype=float) + np.eye(3))
        i = int(np.argmax(np.diag(S)))
        k = S[:, i] / math.sqrt(max(S[i, i], 1e-300))
        if float(k @ v) < 0:
            k = -k
        return th * k / np.linalg.norm(k)
    return th / (2.0 * math.sin(th)) * v


def relative_position(p_dev: np.ndarray, p_dev0: np.ndarray, p_robot0: np.ndarray, R_align: np.ndarray,
                      scale: np.ndarray) -> np.ndarray:
    """``p_robot0 + R_align · diag(scale) · (p_dev − p_dev0)`` [m], (3,)."""
    return p_robot0 + R_align @ (scale * (p_dev - p_dev0))


def relative_rotation(R_dev: np.ndarray, R_dev0: np.ndarray, R_robot0: np.ndarray, R_align: np.ndarray,
                      rotation_scale: float) -> np.ndarray:
    """``(R_align · (R_dev R_dev0ᵀ)^s · R_alignᵀ) · R_robot0``: the device's spatial rotation since the
    latch, scaled by ``s`` (along the geodesic), re-expressed in the robot base, applied to the robot."""
    R_rel = R_dev @ R_dev0.T
    if rotation_scale != 1.0:
        R_rel = exp_so3(rotation_scale * log_so3(R_rel))
    return R_align @ R_rel @ R_align.T @ R_robot0


def deadband(d: np.ndarray, radius: float) -> np.ndarray:
    """Spherical deadband: ``d`` shortened by ``radius`` (zero inside)."""
    n = float(np.linalg.norm(d))
    return np.zeros_like(d) if n <= radius else d * (1.0 - radius / n)


def clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    """``v`` scaled down to norm ``limit`` if longer."""
    n = float(np.linalg.norm(v))
    return v * (limit / n) if n > limit else v


def rate_twist(d: np.ndarray, w: np.ndarray, R_align: np.ndarray, gain: float, band: float, vmax: float,
               angular_gain: float, angular_band: float, wmax: float) -> np.ndarray:
    """Rate mode: base twist (6,) [m/s, rad/s] from the device offset ``d`` (3,) [m] from the rate
    centre and its rotation vector ``w`` (3,) [rad] from the centre orientation (both omni_base)."""
    v = clip_norm(R_align @ (gain * deadband(d, band)), vmax)
    om = clip_norm(R_align @ (angular_gain * deadband(w, angular_band)), wmax)
    return np.concatenate([v, om])


def bubble_split(d: np.ndarray, semi_axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hybrid mode: split the offset ``d`` (3,) from the bubble centre into its part inside the
    ellipsoid with ``semi_axes`` (3,) [m] (radial projection onto it) and the rest beyond it."""
    rho = math.sqrt(float(np.sum((d / semi_axes) ** 2)))
    if rho <= 1.0:
        return d, np.zeros(3)
    inside = d / rho
    return inside, d - inside


def box_excess(p: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    """How far ``p`` (3,) lies outside the box ``centre ± half`` per axis (zero inside) [m]."""
    lo, hi = centre - half, centre + half
    return p - np.clip(p, lo, hi)


def cap_step(p_prev: np.ndarray, R_prev: np.ndarray, p: np.ndarray, R: np.ndarray, dt: float, vmax: float,
             wmax: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """Limit a command step to ``vmax·dt`` [m] and ``wmax·dt`` [rad] from the previous command.

    Returns:
        ``(p, R, capped)``.
    """
    dp = p - p_prev
    lim = vmax * dt
    n = float(np.linalg.norm(dp))
    capped = n > lim
    if capped:
        p = p_prev + dp * (lim / n)
    w = log_so3(R @ R_prev.T)
    a = float(np.linalg.norm(w))
    if a > wmax * dt:
        R = exp_so3(w * (wmax * dt / a)) @ R_prev
        capped = True
    return p, R, capped


class PoseLowPass:
    """First-order low-pass of a pose sampled at irregular stamps (cut-off ``cutoff`` [Hz]; 0 = off).

    Position: exponential smoothing with ``α = 1 − exp(−2π f dt)``; orientation: the same fraction
    along the geodesic.
    """

    def __init__(self, cutoff: float) -> None:
        self.cutoff = cutoff
        self.p: np.ndarray | None = None
        self.R: np.ndarray | None = None
        self.t = 0.0

    def reset(self) -> None:
        """Forget the state: the next sample passes unfiltered."""
        self.p = self.R = None

    def __call__(self, t: float, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filter one sample at stamp ``t`` [s]; return the filtered ``(p, R)``."""
        if self.p is None or self.R is None or self.cutoff <= 0.0:
            self.p, self.R, self.t = p.copy(), R.copy(), t
            return self.p, self.R
        dt = max(t - self.t, 0.0)
        self.t = t
        a = 1.0 - math.exp(-2.0 * math.pi * self.cutoff * dt)
        self.p = self.p + a * (p - self.p)
        self.R = exp_so3(a * log_so3(R @ self.R.T)) @ self.R
        return self.p, self.R


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` of ``rpy = (roll, pitch, yaw)`` [rad]."""
    r, p, y = (float(x) for x in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def roll_about_pen(R_dev: np.ndarray, R_dev0: np.ndarray) -> float:
    """Roll of the stylus about its pen axis (x) since ``R_dev0`` [rad], in (−π, π]."""
    M = R_dev0.T @ R_dev
    return math.atan2(M[2, 1], M[2, 2])
