"""Phantom Omni / Geomagic Touch kinematics and frames (docs/phantom_omni.md sections 2-3), ROS-free.

Frames (docs/phantom_omni.md, "Frames"):

* ``omni_hd``: the OpenHaptics device frame, x to the operator's right, y up, z toward the operator.
* ``omni_drv``: the axes of the omni_msgs-family drivers' ``pose``: x right, y away, z up.
* ``omni_base``: ours, REP-103 seen by the operator: x forward (away), y left, z up; same origin as
  ``omni_hd``. ``omni_stylus`` sits at the gimbal centre, x along the pen toward the tip, z toward the
  buttons; it equals the ``omni_base`` axes at zero joint angles.

Joint vector ``q = (waist, shoulder, elbow, yaw, pitch, roll)`` [rad] in the sawSensablePhantom
convention (the elbow relative to the upper arm); the OpenHaptics angles are
``theta = (-q0, q1, q1 + q2, q3, q4, q5)`` (its third angle is absolute).
Units: m, rad, N.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

#: R_base←hd: p_base = C p_hd (x_b = -z_h, y_b = -x_h, z_b = y_h).
C_BASE_HD = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: R_drv←hd: p_drv = (x, -z, y)_hd.
R_DRV_HD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: R_base←drv: x_b = y_d, y_b = -x_d, z_b = z_d.
R_BASE_DRV = C_BASE_HD @ R_DRV_HD.T
for _m in (C_BASE_HD, R_DRV_HD, R_BASE_DRV):
    _m.setflags(write=False)

#: Joint names of ``measured_js`` in our convention (CRTK profile).
JOINT_NAMES = ('omni_waist', 'omni_shoulder', 'omni_elbow', 'omni_yaw', 'omni_pitch', 'omni_roll')
#: Joint names the drivers publish (saw, omni_msgs, geomagic_control).
DRIVER_JOINT_NAMES = ('waist', 'shoulder', 'elbow', 'yaw', 'pitch', 'roll')


def rot_x(a: float) -> np.ndarray:
    """Rotation about x by ``a`` [rad], (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation about y by ``a`` [rad], (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation about z by ``a`` [rad], (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclasses.dataclass(frozen=True)
class OmniGeometry:
    """Lengths and limits of the device (docs/phantom_omni.md, "Device facts").

    Attributes:
        l1, l2: Upper and lower arm [m] (133.35 mm each).
        origin_hd: OpenHaptics origin offset ``o`` in ``omni_hd`` [m] (Geomagic Touch value).
        tip: Gimbal centre → pen tip along +x of ``omni_stylus`` [m].
        q_min, q_max: Box joint ranges of ``q`` [rad] (sawSensablePhantom's ranges).
        elbow_coupling: ``(shoulder_from, shoulder_to, elbow_max_at_to)`` [rad]: the elbow's upper
            limit falls linearly from ``q_max[2]`` at ``shoulder_from`` to ``elbow_max_at_to`` at
            ``shoulder_to`` (the mechanical interference of the two links; shape assumed).
    """

    l1: float = 0.13335
    l2: float = 0.13335
    origin_hd: tuple[float, float, float] = (0.0, -0.110, -0.035)
    tip: float = 0.039
    q_min: tuple[float, ...] = tuple(math.radians(v) for v in (-55.0, 0.0, -45.0, -145.0, -80.0, -150.0))
    q_max: tuple[float, ...] = tuple(math.radians(v) for v in (55.0, 100.0, 70.0, 145.0, 55.0, 150.0))
    elbow_coupling: tuple[float, float, float] = (math.radians(80.0), math.radians(100.0), math.radians(50.0))

    @property
    def shoulder_base(self) -> np.ndarray:
        """Shoulder point (waist ∩ shoulder axes) in ``omni_base`` [m], (3,)."""
        return np.array([self.l1, 0.0, self.l2]) + C_BASE_HD @ np.asarray(self.origin_hd)

    @functools.cached_property
    def _shoulder(self) -> tuple[float, float, float]:
        x, y, z = self.shoulder_base
        return float(x), float(y), float(z)


def elbow_upper_limit(shoulder: float, geo: OmniGeometry) -> float:
    """Upper elbow limit [rad] at a shoulder angle [rad] (box limit reduced by the coupling)."""
    s0, s1, e1 = geo.elbow_coupling
    e0 = geo.q_max[2]
    if shoulder <= s0:
        return e0
    f = min(1.0, (shoulder - s0) / (s1 - s0))
    return e0 + f * (e1 - e0)


def clamp_arm(w: float, s: float, e: float, geo: OmniGeometry) -> tuple[float, float, float, bool]:
    """Clamp the actuated joints [rad] into their ranges and the coupling; the last item: clamped."""
    lo, hi = geo.q_min, geo.q_max
    wc, sc = min(max(w, lo[0]), hi[0]), min(max(s, lo[1]), hi[1])
    ec = min(max(e, lo[2]), hi[2], elbow_upper_limit(sc, geo))
    return wc, sc, ec, (wc != w or sc != s or ec != e)


def clamp_joints(q: np.ndarray, geo: OmniGeometry) -> tuple[np.ndarray, bool]:
    """Clamp ``q`` (6,) [rad] into the box ranges and the shoulder-elbow coupling.

    Returns:
        ``(q_clamped, at_limit)``.
    """
    qc = np.clip(np.asarray(q, dtype=float), geo.q_min, geo.q_max)
    w, s, e, arm = clamp_arm(float(q[0]), float(q[1]), float(q[2]), geo)
    qc[:3] = (w, s, e)
    return qc, bool(arm or np.any(qc[3:] != q[3:]))


def fk_arm(w: float, s: float, e: float, geo: OmniGeometry) -> tuple[float, float, float]:
    """Gimbal-centre position in ``omni_base`` [m] from the actuated joints [rad] (floats, the 1 kHz path)."""
    r = geo.l1 * math.cos(s) + geo.l2 * math.sin(s + e)
    h = geo.l1 * math.sin(s) - geo.l2 * math.cos(s + e)
    x0, y0, z0 = geo._shoulder
    return x0 - r * math.cos(w), y0 - r * math.sin(w), z0 + h


def fk_position(q: np.ndarray, geo: OmniGeometry) -> np.ndarray:
    """Gimbal-centre position in ``omni_base`` [m], (3,), from the actuated joints ``q[:3]`` [rad]."""
    return np.array(fk_arm(float(q[0]), float(q[1]), float(q[2]), geo))


def fk_rotation(q: np.ndarray) -> np.ndarray:
    """``R_base←stylus`` (3, 3) = Rz(w) Ry(s + e) Rz(yaw) Ry(pitch) Rx(roll)."""
    return rot_z(q[0]) @ rot_y(q[1] + q[2]) @ rot_z(q[3]) @ rot_y(q[4]) @ rot_x(q[5])


def fk(q: np.ndarray, geo: OmniGeometry) -> tuple[np.ndarray, np.ndarray]:
    """``(p (3,) [m], R (3, 3))`` of ``omni_stylus`` in ``omni_base``."""
    return fk_position(q, geo), fk_rotation(q)


def ik_arm(x: float, y: float, z: float, geo: OmniGeometry) -> tuple[float, float, float, bool]:
    """Actuated joints [rad] that put the gimbal centre at ``(x, y, z)`` (omni_base [m]).

    The principal elbow branch (|elbow| ≤ 90°). An unreachable point is projected: the distance
    from the shoulder is clamped to the links' range. The last item: reachable.
    """
    x0, y0, z0 = geo._shoulder
    dx, dy, h = x - x0, y - y0, z - z0
    r = math.hypot(dx, dy)
    w = math.atan2(-dy, -dx) if r > 1e-12 else 0.0
    l1, l2 = geo.l1, geo.l2
    sin_e = (r * r + h * h - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    e = math.asin(min(1.0, max(-1.0, sin_e)))
    s = math.atan2(h, r) + math.atan2(l2 * math.cos(e), l1 + l2 * math.sin(e))
    return w, s, e, -1.0 <= sin_e <= 1.0


def ik_position(p: np.ndarray, geo: OmniGeometry) -> tuple[np.ndarray, bool]:
    """Actuated joints (3,) [rad] that put the gimbal centre at ``p`` (omni_base [m]); see :func:`ik_arm`.

    Returns:
        ``(q[:3], reachable)``.
    """
    w, s, e, reachable = ik_arm(float(p[0]), float(p[1]), float(p[2]), geo)
    return np.array([w, s, e]), reachable


def gimbal_from_rotation(q_arm: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Gimbal angles (yaw, pitch, roll) [rad] that give the stylus orientation ``R`` (omni_base).

    ``Rz(yaw) Ry(pitch) Rx(roll) = (Rz(w) Ry(s + e))ᵀ R``, a ZYX decomposition.
    """
    M = (rot_z(q_arm[0]) @ rot_y(q_arm[1] + q_arm[2])).T @ R
    yaw = math.atan2(M[1, 0], M[0, 0])
    pitch = math.atan2(-M[2, 0], math.hypot(M[0, 0], M[1, 0]))
    roll = math.atan2(M[2, 1], M[2, 2])
    return np.array([yaw, pitch, roll])


def ik(p: np.ndarray, R: np.ndarray, geo: OmniGeometry) -> tuple[np.ndarray, bool]:
    """Joint vector (6,) [rad] for the stylus pose ``(p, R)`` in ``omni_base``, clamped to the limits.

    Returns:
        ``(q, exact)``: ``exact`` is false when the pose was out of reach or of the joint ranges.
    """
    qa, reachable = ik_position(p, geo)
    q = np.concatenate([qa, gimbal_from_rotation(qa, R)])
    qc, limited = clamp_joints(q, geo)
    return qc, reachable and not limited


def position_jacobian(q: np.ndarray, geo: OmniGeometry, h: float = 1e-6) -> np.ndarray:
    """∂p_base/∂q[:3] (3, 3) [m/rad] by central differences (the force → torque map τ = Jᵀ F)."""
    J = np.empty((3, 3))
    for i in range(3):
        dq = np.zeros(6)
        dq[i] = h
        J[:, i] = (fk_position(q + dq, geo) - fk_position(q - dq, geo)) / (2 * h)
    return J


def openhaptics_angles(q: np.ndarray) -> np.ndarray:
    """OpenHaptics ``theta`` (6,) [rad] from our ``q`` (θ1 = -waist, θ3 absolute)."""
    return np.array([-q[0], q[1], q[1] + q[2], q[3], q[4], q[5]])


def driver_joint_positions(q: np.ndarray, family: str) -> np.ndarray:
    """What a driver family publishes in its ``joint_states`` (6,) [rad] for our ``q``.

    ``family``: ``saw`` (our convention), ``omni_msgs`` (π − θ4, −θ5 − 3π/4, −θ6 − π on the gimbal)
    or ``geomagic_control`` (the same with the roll sign flipped: θ6 + π).
    """
    th = openhaptics_angles(q)
    if family == 'saw':
        return np.asarray(q, dtype=float).copy()
    arm = [-th[0], th[1], th[2] - th[1]]
    roll = -th[5] - math.pi if family == 'omni_msgs' else th[5] + math.pi
    if family not in ('omni_msgs', 'geomagic_control'):
        raise ValueError(f'unknown driver family {family!r}')
    return np.array(arm + [math.pi - th[3], -th[4] - 0.75 * math.pi, roll])


def joints_from_driver(values: np.ndarray, family: str) -> np.ndarray:
    """Inverse of :func:`driver_joint_positions`: our ``q`` (6,) [rad]."""
    v = np.asarray(values, dtype=float)
    if family == 'saw':
        return v.copy()
    roll = -(v[5] + math.pi) if family == 'omni_msgs' else v[5] - math.pi
    return np.array([v[0], v[1], v[2], math.pi - v[3], -(v[4] + 0.75 * math.pi), roll])
