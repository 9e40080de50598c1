"""Forward kinematics, geometric Jacobian and arm angle of the PA10 (pa10_model.md sections 1-3).

Frames: every pose is expressed in ``pa10_base_link`` (floor mount, z up). DH frame 0 sits at the
shoulder centre, ``Tz(d_bs)`` above the base; DH frame i moves with link i; the flange frame
``pa10_flange`` is ``Tz(d_wf)`` after DH frame 7. Units: m, rad.

All functions accept one configuration ``(7,)``; :func:`frames` and :func:`fk` also accept a batch
``(N, 7)``.
"""

from __future__ import annotations

import math

import numpy as np

from pa10_kinematics.errors import InputError, SingularityError
from pa10_kinematics.model import N_JOINTS, Pa10Model, default_model

#: Below this |sin q4| the elbow is treated as stretched or folded (no arm angle) [-].
ELBOW_SINGULAR_TOL = 1e-9
#: Below this horizontal wrist distance from the S1 axis the arm-angle reference is undefined [m].
SHOULDER_SINGULAR_TOL = 1e-9


def check_q(q: object, name: str = 'q', batch: bool = False) -> np.ndarray:
    """Return ``q`` as a float array of shape ``(7,)`` (or ``(N, 7)`` with ``batch``), finite.

    Raises:
        InputError: wrong shape or a NaN / infinite value (a ``ValueError``).
    """
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f'{name}: expected {N_JOINTS} joint values, got {q!r}') from exc
    ok = arr.shape == (N_JOINTS,) or (batch and arr.ndim == 2 and arr.shape[1] == N_JOINTS)
    if not ok:
        want = f'({N_JOINTS},) or (N, {N_JOINTS})' if batch else f'({N_JOINTS},)'
        raise InputError(f'{name}: expected shape {want}, got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr)).ravel().tolist()
        raise InputError(f'{name}: values must be finite; non-finite at index {bad}')
    return arr


def check_pose(T: object, name: str = 'T') -> np.ndarray:
    """Return ``T`` as a finite ``(4, 4)`` homogeneous transform with a proper rotation.

    Raises:
        InputError: wrong shape, non-finite, or the rotation part is not orthonormal (tolerance 1e-6).
    """
    try:
        arr = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f'{name}: expected a 4x4 transform, got {T!r}') from exc
    if arr.shape != (4, 4):
        raise InputError(f'{name}: expected shape (4, 4), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise InputError(f'{name}: values must be finite')
    R = arr[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise InputError(f'{name}: rotation part is not a proper rotation matrix')
    if not np.allclose(arr[3], [0, 0, 0, 1]):
        raise InputError(f'{name}: last row must be [0, 0, 0, 1]')
    return arr


def _dh(theta: np.ndarray, d: float, alpha: float) -> np.ndarray:
    """DH transforms ``Rz(θ) Tz(d) Rx(α)`` (a = 0) for a batch of angles, shape ``(N, 4, 4)``."""
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = round(math.cos(alpha), 15), round(math.sin(alpha), 15)
    A = np.zeros(theta.shape + (4, 4))
    A[..., 0, 0] = c
    A[..., 0, 1] = -s * ca
    A[..., 0, 2] = s * sa
    A[..., 1, 0] = s
    A[..., 1, 1] = c * ca
    A[..., 1, 2] = -c * sa
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = d
    A[..., 3, 3] = 1.0
    return A


def frames(q: object, model: Pa10Model | None = None) -> np.ndarray:
    """Return the DH frames 0..7 and the flange in the base frame.

    Args:
        q: ``(7,)`` or ``(N, 7)`` joint angles [rad].
        model: Robot model; default ``pa10_7c``.

    Returns:
        ``(9, 4, 4)`` (or ``(N, 9, 4, 4)``): index 0 is DH frame 0 (shoulder centre, axis of S1),
        index i in 1..7 is DH frame i, index 8 is ``pa10_flange``.
    """
    m = model or default_model()
    qa = check_q(q, batch=True)
    if qa.ndim == 1:
        return _frames_single(qa, m)
    qb = qa
    n = qb.shape[0]
    out = np.empty((n, 9, 4, 4))
    T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    T[:, 2, 3] = m.d_bs
    out[:, 0] = T
    d, alpha = m.dh_d, m.dh_alpha
    for i in range(N_JOINTS):
        T = T @ _dh(qb[:, i], d[i], alpha[i])
        out[:, i + 1] = T
    flange = T.copy()
    flange[:, :3, 3] += m.d_wf * T[:, :3, 2]
    out[:, 8] = flange
    return out


def _frames_single(q: np.ndarray, m: Pa10Model) -> np.ndarray:
    """:func:`frames` for one configuration, with scalar trigonometry (about 8x faster)."""
    out = np.empty((9, 4, 4))
    T = np.eye(4)
    T[2, 3] = m.d_bs
    out[0] = T
    d = (0.0, 0.0, m.d_se, 0.0, m.d_ew, 0.0, 0.0)
    for i in range(N_JOINTS):
        c, s = math.cos(q[i]), math.sin(q[i])
        sa = _SIN_ALPHA[i]
        ca = 1.0 if i == 6 else 0.0
        A = np.array((
            (c, -s * ca, s * sa, 0.0),
            (s, c * ca, -c * sa, 0.0),
            (0.0, sa, ca, d[i]),
            (0.0, 0.0, 0.0, 1.0),
        ))
        T = T @ A
        out[i + 1] = T
    out[8] = T
    out[8, :3, 3] += m.d_wf * T[:3, 2]
    return out


_SIN_ALPHA = (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, 0.0)


def fk(q: object, model: Pa10Model | None = None) -> np.ndarray:
    """Return the flange pose ``T_base→flange`` (4×4; ``(N, 4, 4)`` for a batch)."""
    F = frames(q, model)
    return F[..., 8, :, :]


def fk_tool(q: object, model: Pa10Model | None = None) -> np.ndarray:
    """Return the tool-centre-point pose ``T_base→flange · tool`` (the model's tool offset)."""
    m = model or default_model()
    return fk(q, m) @ m.tool


def jacobian(q: object, model: Pa10Model | None = None) -> np.ndarray:
    """Return the 6×7 geometric Jacobian of the flange in the base frame.

    Rows 0-2 are the linear velocity of the flange point, rows 3-5 the angular velocity:
    column i = ``[z_{i-1} × (p − p_{i-1}); z_{i-1}]`` (pa10_model.md section 2).
    """
    F = frames(q, model)
    z = F[:7, :3, 2]  # z_0 .. z_6
    o = F[:7, :3, 3]
    p = F[8, :3, 3]
    r = p - o
    J = np.empty((6, N_JOINTS))
    # Cross product written out (np.cross costs ~6x more on small arrays).
    J[0] = z[:, 1] * r[:, 2] - z[:, 2] * r[:, 1]
    J[1] = z[:, 2] * r[:, 0] - z[:, 0] * r[:, 2]
    J[2] = z[:, 0] * r[:, 1] - z[:, 1] * r[:, 0]
    J[3:] = z.T
    return J


def wrist_centre(q: object, model: Pa10Model | None = None) -> np.ndarray:
    """Wrist centre relative to the shoulder centre, ``p_w = d_se·z2 + d_ew·z4`` [m], base axes."""
    m = model or default_model()
    F = frames(q, m)
    return m.d_se * F[2, :3, 2] + m.d_ew * F[4, :3, 2]


def reference_elbow(p_w: np.ndarray, model: Pa10Model | None = None) -> np.ndarray:
    """Reference elbow ``p'_e`` of pa10_model.md section 3 for a wrist centre ``p_w`` (shoulder-relative).

    The elbow position the arm would have with q3 = 0 and the elbow bent positively.

    Raises:
        SingularityError: ``'shoulder'`` when the wrist is on the S1 axis; ``'elbow'`` when the
            wrist is out of reach or the arm would be stretched/folded.
    """
    m = model or default_model()
    px, py, pz = (float(v) for v in p_w)
    rho = math.hypot(px, py)
    dist2 = px * px + py * py + pz * pz
    if rho < SHOULDER_SINGULAR_TOL:
        raise SingularityError('shoulder', 'wrist centre on the S1 axis: arm-angle reference plane undefined')
    c4 = (dist2 - m.d_se**2 - m.d_ew**2) / (2 * m.d_se * m.d_ew)
    if abs(c4) > 1.0:
        raise SingularityError('elbow', f'wrist centre out of reach (cos q4 = {c4:.6g})')
    t4 = math.acos(c4)
    t1 = math.atan2(py, px)
    t2 = math.atan2(rho, pz) - math.atan2(m.d_ew * math.sin(t4), m.d_se + m.d_ew * math.cos(t4))
    return m.d_se * np.array([math.cos(t1) * math.sin(t2), math.sin(t1) * math.sin(t2), math.cos(t2)])


def arm_angle(q: object, model: Pa10Model | None = None) -> float:
    """Return the arm angle ψ of a configuration [rad], in (−π, π].

    ψ is the signed rotation about the shoulder→wrist line (right-hand rule) that takes the reference
    elbow (q3 = 0 plane) to the actual elbow ``p_e = d_se·z2`` (pa10_model.md section 3).

    Raises:
        InputError: bad ``q``.
        SingularityError: ``'elbow'`` (sin q4 = 0: the elbow circle collapses) or ``'shoulder'``
            (wrist on the S1 axis: reference undefined).
    """
    m = model or default_model()
    qa = check_q(q)
    q1, q2, q3, q4 = qa[:4].tolist()
    s4 = math.sin(q4)
    if abs(s4) < ELBOW_SINGULAR_TOL:
        raise SingularityError('elbow', f'elbow stretched or folded (q4 = {q4:.6g} rad): arm angle undefined')
    # Scalar form of the DH product (R_0^2 = Rz(q1) Ry(q2); R_0^3 = Rz(q1) Ry(q2) Rz(q3) Rx(-pi/2)):
    # z2 = (c1 s2, s1 s2, c2), z4 = s4 * M[:, 0] + c4 * z2 with M = Rz(q1) Ry(q2) Rz(q3).
    c1, s1, c2, s2, c3, s3, c4 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2), math.cos(q3), math.sin(q3), \
        math.cos(q4)
    z2x, z2y, z2z = c1 * s2, s1 * s2, c2
    z4x = s4 * (c1 * c2 * c3 - s1 * s3) + c4 * z2x
    z4y = s4 * (s1 * c2 * c3 + c1 * s3) + c4 * z2y
    z4z = -s4 * s2 * c3 + c4 * z2z
    d_se, d_ew = m.d_se, m.d_ew
    ex, ey, ez = d_se * z2x, d_se * z2y, d_se * z2z
    wx, wy, wz = ex + d_ew * z4x, ey + d_ew * z4y, ez + d_ew * z4z
    # Reference elbow (as reference_elbow(), written out).
    rho = math.hypot(wx, wy)
    dist2 = wx * wx + wy * wy + wz * wz
    if rho < SHOULDER_SINGULAR_TOL:
        raise SingularityError('shoulder', 'wrist centre on the S1 axis: arm-angle reference plane undefined')
    c4r = (dist2 - d_se**2 - d_ew**2) / (2 * d_se * d_ew)
    if abs(c4r) > 1.0:
        raise SingularityError('elbow', f'wrist centre out of reach (cos q4 = {c4r:.6g})')
    t4 = math.acos(c4r)
    t2 = math.atan2(rho, wz) - math.atan2(d_ew * math.sin(t4), d_se + d_ew * math.cos(t4))
    st2 = math.sin(t2)
    rx, ry, rz = d_se * wx / rho * st2, d_se * wy / rho * st2, d_se * math.cos(t2)
    dn = math.sqrt(dist2)
    nx, ny, nz = wx / dn, wy / dn, wz / dn
    nr = nx * rx + ny * ry + nz * rz
    ne = nx * ex + ny * ey + nz * ez
    ax, ay, az = rx - nx * nr, ry - ny * nr, rz - nz * nr
    bx, by, bz = ex - nx * ne, ey - ny * ne, ez - nz * ne
    cross_n = nx * (ay * bz - az * by) + ny * (az * bx - ax * bz) + nz * (ax * by - ay * bx)
    return math.atan2(cross_n, ax * bx + ay * by + az * bz)


def global_configuration(q: object) -> tuple[int, int, int]:
    """Return GC = (sign q2, sign q4, sign q6) as ±1 each (zero counts as +1)."""
    qa = check_q(q)
    return tuple(1 if qa[k] >= 0 else -1 for k in (1, 3, 5))  # type: ignore[return-value]


def configuration_index(gc: tuple[int, int, int]) -> int:
    """Encode a GC as 0..7: bit k set when the k-th of (q2, q4, q6) is negative (SolveIK convention)."""
    if len(gc) != 3 or any(g not in (1, -1) for g in gc):
        raise InputError(f'gc: expected three values of +1 or -1, got {gc!r}')
    return sum(1 << k for k, g in enumerate(gc) if g < 0)


def configuration_from_index(index: int) -> tuple[int, int, int]:
    """Decode 0..7 into a GC (inverse of :func:`configuration_index`)."""
    if not 0 <= int(index) <= 7:
        raise InputError(f'configuration index must be 0..7, got {index!r}')
    return tuple(-1 if (int(index) >> k) & 1 else 1 for k in range(3))  # type: ignore[return-value]


def manipulability(J: np.ndarray) -> float:
    """Yoshikawa manipulability ``sqrt(det(J Jᵀ))`` of a 6×7 Jacobian."""
    return math.sqrt(max(float(np.linalg.det(J @ J.T)), 0.0))


def rotation_error(R_desired: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Angle-axis vector ``ω`` [rad] (base frame) that rotates ``R`` onto ``R_desired``."""
    Re = R_desired @ R.T
    cos_t = max(-1.0, min(1.0, (np.trace(Re) - 1.0) / 2.0))
    v = np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
    theta = math.acos(cos_t)
    if theta < 1e-9:
        return 0.5 * v
    if math.pi - theta < 1e-6:
        # Near π: axis from the symmetric part.
        M = (Re + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(M)))
        axis = M[:, k] / math.sqrt(max(M[k, k], 1e-300))
        if axis @ v < 0:
            axis = -axis
        return theta * axis / np.linalg.norm(axis)
    return theta / (2.0 * math.sin(theta)) * v
