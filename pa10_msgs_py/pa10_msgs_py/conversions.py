"""Conversions between ROS messages and numpy arrays, shared by every node.

All functions are pure. Functions that read a message validate it and raise
:class:`MessageError` (a ``ValueError``) with a message that says what is wrong, so that nodes can log
it, count it and refuse the input without crashing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, Quaternion, Transform, Twist, Vector3

from pa10_msgs_py.names import JOINT_NAMES


class MessageError(ValueError):
    """A message is malformed: wrong length, unknown joint name, NaN, non-unit quaternion, ..."""


# --- time --------------------------------------------------------------------------------------

def time_to_sec(stamp: Time) -> float:
    """``builtin_interfaces/Time`` → seconds (float)."""
    return stamp.sec + stamp.nanosec * 1e-9


def time_to_ns(stamp: Time) -> int:
    """``builtin_interfaces/Time`` → integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_time(ns: int) -> Time:
    """Integer nanoseconds → ``builtin_interfaces/Time``."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def duration_to_sec(d: Duration) -> float:
    """``builtin_interfaces/Duration`` → seconds."""
    return d.sec + d.nanosec * 1e-9


def sec_to_duration(t: float) -> Duration:
    """Seconds (≥ 0) → ``builtin_interfaces/Duration``."""
    ns = int(round(t * 1e9))
    sec, nsec = divmod(ns, 1_000_000_000)
    return Duration(sec=sec, nanosec=nsec)


# --- joint vectors -----------------------------------------------------------------------------

def finite_vector(values: Sequence[float], n: int, what: str) -> np.ndarray:
    """Return ``values`` as a ``(n,)`` float array, or raise :class:`MessageError`."""
    arr = np.asarray(values, dtype=float)
    if arr.shape != (n,):
        raise MessageError(f'{what}: expected {n} values, got {arr.size}')
    if not np.all(np.isfinite(arr)):
        bad = [int(i) for i in np.flatnonzero(~np.isfinite(arr))]
        raise MessageError(f'{what}: non-finite value at index {bad}')
    return arr


def joint_indices(names: Sequence[str], joint_names: Sequence[str] = JOINT_NAMES) -> np.ndarray:
    """Map message joint names to indices into ``joint_names``.

    Raises:
        MessageError: an unknown or repeated name.
    """
    lookup = {n: i for i, n in enumerate(joint_names)}
    idx = []
    for name in names:
        if name not in lookup:
            raise MessageError(f'unknown joint name {name!r}; expected a subset of {list(joint_names)}')
        idx.append(lookup[name])
    if len(set(idx)) != len(idx):
        raise MessageError(f'repeated joint names in {list(names)}')
    return np.asarray(idx, dtype=int)


def joint_field(msg, field: str, joint_names: Sequence[str] = JOINT_NAMES,
                require_all: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Read one field of a ``sensor_msgs/JointState`` by joint name.

    Args:
        msg: The JointState.
        field: ``'position'``, ``'velocity'`` or ``'effort'``.
        joint_names: The joint order of the result.
        require_all: Refuse a message that does not name every joint.

    Returns:
        ``(indices, values)``: indices into ``joint_names`` and the finite values for them. An empty
        name list with exactly ``len(joint_names)`` values is read in joint order.

    Raises:
        MessageError: unknown or repeated names, length mismatch, non-finite values, missing joints.
    """
    values = getattr(msg, field)
    if len(msg.name) == 0:
        if len(values) != len(joint_names):
            raise MessageError(
                f'{field}: no joint names, so expected {len(joint_names)} values in joint order, got {len(values)}')
        idx = np.arange(len(joint_names))
    else:
        idx = joint_indices(msg.name, joint_names)
        if len(values) != len(idx):
            raise MessageError(f'{field}: {len(msg.name)} joint names but {len(values)} values')
    if require_all and len(idx) != len(joint_names):
        missing = sorted(set(joint_names) - {joint_names[i] for i in idx})
        raise MessageError(f'{field}: missing joints {missing}')
    arr = finite_vector(values, len(idx), field)
    return idx, arr


def joint_state_arrays(msg, joint_names: Sequence[str] = JOINT_NAMES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(position, velocity, effort)`` of a full JointState in ``joint_names`` order.

    Velocity and effort may be empty (→ zeros). Raises :class:`MessageError` otherwise.
    """
    n = len(joint_names)
    idx, pos = joint_field(msg, 'position', joint_names, require_all=True)
    out = [np.empty(n), np.zeros(n), np.zeros(n)]
    out[0][idx] = pos
    for k, field in ((1, 'velocity'), (2, 'effort')):
        if len(getattr(msg, field)):
            i2, v = joint_field(msg, field, joint_names, require_all=True)
            out[k][i2] = v
    return out[0], out[1], out[2]


def fill_joint_state(msg, position=None, velocity=None, effort=None,
                     joint_names: Sequence[str] = JOINT_NAMES):
    """Fill a ``sensor_msgs/JointState`` (names and the given fields) in place and return it."""
    msg.name = list(joint_names)
    msg.position = [] if position is None else [float(v) for v in position]
    msg.velocity = [] if velocity is None else [float(v) for v in velocity]
    msg.effort = [] if effort is None else [float(v) for v in effort]
    return msg


# --- poses -------------------------------------------------------------------------------------

def quaternion_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Unit quaternion → 3×3 rotation matrix."""
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """3×3 rotation matrix → unit quaternion ``(x, y, z, w)`` with w ≥ 0 (Shepperd's method)."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    return x / n, y / n, z / n, w / n


def pose_to_matrix(pose: Pose, unit_tolerance: float = 1e-3) -> np.ndarray:
    """``geometry_msgs/Pose`` → 4×4 transform.

    Raises:
        MessageError: a non-finite value, or a quaternion whose norm differs from 1 by more than
            ``unit_tolerance`` (a zero quaternion included). Within tolerance it is normalised.
    """
    p, q = pose.position, pose.orientation
    vals = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in vals):
        raise MessageError('pose: non-finite value')
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if abs(norm - 1.0) > unit_tolerance:
        raise MessageError(f'pose: orientation quaternion is not unit (norm {norm:.6g})')
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(q.x / norm, q.y / norm, q.z / norm, q.w / norm)
    T[:3, 3] = (p.x, p.y, p.z)
    return T


def matrix_to_pose(T: np.ndarray) -> Pose:
    """4×4 transform → ``geometry_msgs/Pose``."""
    x, y, z, w = matrix_to_quaternion(T[:3, :3])
    return Pose(position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                orientation=Quaternion(x=x, y=y, z=z, w=w))


def matrix_to_transform(T: np.ndarray) -> Transform:
    """4×4 transform → ``geometry_msgs/Transform``."""
    x, y, z, w = matrix_to_quaternion(T[:3, :3])
    return Transform(translation=Vector3(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                     rotation=Quaternion(x=x, y=y, z=z, w=w))


def twist_to_array(twist: Twist) -> np.ndarray:
    """``geometry_msgs/Twist`` → ``(6,)`` ``[vx, vy, vz, wx, wy, wz]``; raises on non-finite values."""
    v = np.array([twist.linear.x, twist.linear.y, twist.linear.z,
                  twist.angular.x, twist.angular.y, twist.angular.z])
    if not np.all(np.isfinite(v)):
        raise MessageError('twist: non-finite value')
    return v


def array_to_twist(v: Sequence[float]) -> Twist:
    """``(6,)`` ``[vx, vy, vz, wx, wy, wz]`` → ``geometry_msgs/Twist``."""
    t = Twist()
    t.linear.x, t.linear.y, t.linear.z = (float(a) for a in v[:3])
    t.angular.x, t.angular.y, t.angular.z = (float(a) for a in v[3:6])
    return t
