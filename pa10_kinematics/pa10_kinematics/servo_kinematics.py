"""Per-cycle kinematics of the servo: flange pose, geometric Jacobian, arm angle and its Jacobian.

One call of :func:`servo_kinematics` does what the servo needs every cycle from one pass over the DH
chain, in scalar ``math`` (numpy calls on 3-vectors cost about 1 µs each, so a 7-joint chain written
out in floats is several times faster than :func:`pa10_kinematics.kinematics.frames`; the test
compares the two).

The arm angle (pa10_model.md section 3) in closed form. With ``w`` the wrist centre and ``e`` the
elbow, both relative to the shoulder, the reference elbow of section 3 lies in the vertical plane
through the S1 axis and ``w``, on the ``+z`` side of the shoulder→wrist line; so ψ is the signed
angle about ``n = w/|w|`` from the projection of ``ẑ`` to the projection of ``e``:

    ψ = atan2(Y, X),   Y = |w| · w·(ẑ × e),   X = |w|² e_z − w_z (w·e)

(both scaled by the positive factor |w|², which atan2 ignores). Its gradient is exact:
``dψ = (X dY − Y dX) / (X² + Y²)`` with

    ∂Y/∂e = |w| (w_y, −w_x, 0)             ∂Y/∂w = (s/|w|) w + |w| (−e_y, e_x, 0),  s = w·(ẑ × e)
    ∂X/∂e = |w|² ẑ − w_z w                 ∂X/∂w = 2 e_z w − w_z e − (w·e) ẑ

and the arm-angle Jacobian is ``J_ψ = ∂ψ/∂e · J_e + ∂ψ/∂w · J_w``, with ``J_e``, ``J_w`` the
position Jacobians of the elbow (joints 1-2) and of the wrist centre (joints 1-4). ψ does not depend
on q5..q7. ψ is undefined (``psi_valid`` false) where ``X² + Y²`` vanishes: the elbow stretched or
folded (sin q4 = 0) or the wrist on the S1 axis.

Frames: ``pa10_base_link``. Units: m, rad. No rclpy (core module).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pa10_kinematics.model import Pa10Model

#: sin α_i of the DH table (pa10_model.md 1.1); cos α_i is 0 for i < 7 and 1 for i = 7.
_SIN_ALPHA = (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, 0.0)

#: |sin q4| below which the elbow is treated as stretched/folded and ψ as undefined [-].
PSI_ELBOW_TOL = 1e-6
#: Horizontal wrist distance from the S1 axis (relative to d_se + d_ew) below which ψ is undefined [-].
PSI_SHOULDER_TOL = 1e-6


@dataclasses.dataclass
class ServoKinematics:
    """What one servo cycle needs about a configuration.

    Attributes:
        p: ``(3,)`` flange position in ``pa10_base_link`` [m].
        R: ``(3, 3)`` flange orientation in ``pa10_base_link``.
        J: ``(6, 7)`` geometric Jacobian of the flange (linear [m/rad]; angular [-]), base frame.
        psi: Arm angle [rad] in (−π, π], ``nan`` when undefined.
        J_psi: ``(7,)`` ``∂ψ/∂q`` [-] (zeros when ψ is undefined).
        psi_valid: ψ and J_psi are defined here.
        sin_q4: sin of the elbow angle (0 at the stretched/folded singularity) [-].
        J_w: The wrist centre's position Jacobian (joints 1-4; joints 5-7 do not move it) as three
            rows of 4 floats [m/rad], base frame.
        approach: The flange z axis (``R[:, 2]``) as 3 floats.
    """

    p: np.ndarray
    R: np.ndarray
    J: np.ndarray
    psi: float
    J_psi: np.ndarray
    psi_valid: bool
    sin_q4: float
    J_w: tuple[tuple[float, ...], ...] = ()
    approach: tuple[float, ...] = ()


def servo_kinematics(q: np.ndarray | list[float], model: Pa10Model) -> ServoKinematics:
    """Return flange pose, Jacobian, arm angle and arm-angle Jacobian of ``q`` in one pass.

    Args:
        q: ``(7,)`` joint angles [rad] (assumed finite: the servo checks its inputs).
        model: The robot model (lengths).

    Returns:
        A :class:`ServoKinematics`.
    """
    return _finish(q, model, model.d_se, model.d_ew, model.d_wf)


def _chain(q: np.ndarray | list[float]) -> tuple[list[tuple[float, float, float]], tuple[float, ...]]:
    """DH rotation chain: the z axes z_0..z_7 and the final frame's x, y columns (base axes)."""
    xx, xy, xz = 1.0, 0.0, 0.0
    yx, yy, yz = 0.0, 1.0, 0.0
    zx, zy, zz = 0.0, 0.0, 1.0
    zs = [(zx, zy, zz)]
    cos, sin = math.cos, math.sin
    for i in range(6):
        c, s = cos(q[i]), sin(q[i])
        sa = _SIN_ALPHA[i]
        # R_i = R_{i-1} Rz(q) Rx(α) with cos α = 0: x' = c x + s y, y' = sa z, z' = sa (s x − c y).
        nx, ny, nz = c * xx + s * yx, c * xy + s * yy, c * xz + s * yz
        mx, my, mz = sa * (s * xx - c * yx), sa * (s * xy - c * yy), sa * (s * xz - c * yz)
        yx, yy, yz = sa * zx, sa * zy, sa * zz
        xx, xy, xz = nx, ny, nz
        zx, zy, zz = mx, my, mz
        zs.append((zx, zy, zz))
    c, s = cos(q[6]), sin(q[6])
    # α_7 = 0: x' = c x + s y, y' = −s x + c y, z' = z.
    x7 = (c * xx + s * yx, c * xy + s * yy, c * xz + s * yz)
    y7 = (-s * xx + c * yx, -s * xy + c * yy, -s * xz + c * yz)
    zs.append((zx, zy, zz))
    return zs, x7 + y7


def _finish(q, model: Pa10Model, d_se: float, d_ew: float, d_wf: float) -> ServoKinematics:
    zs, xy7 = _chain(q)
    z2, z4, z7 = zs[2], zs[4], zs[7]
    # Points relative to the shoulder centre (DH frame 0): elbow = o3 = o4, wrist = o5 = o6 = o7.
    ex, ey, ez = d_se * z2[0], d_se * z2[1], d_se * z2[2]
    wx, wy, wz = ex + d_ew * z4[0], ey + d_ew * z4[1], ez + d_ew * z4[2]
    px, py, pz = wx + d_wf * z7[0], wy + d_wf * z7[1], wz + d_wf * z7[2]
    # Geometric Jacobian, column i: [z_{i-1} × (p − o_{i-1}); z_{i-1}] (the lever arms: from the
    # shoulder for joints 1-3, the elbow for 4-5, the wrist for 6-7), written out.
    ax, ay, az = zs[0]
    bx, by, bz = zs[1]
    cx, cy, cz = zs[2]
    dx, dy, dz = zs[3]
    fx, fy, fz = zs[4]
    gx, gy, gz = zs[5]
    hx, hy, hz = zs[6]
    sx, sy, sz = px - ex, py - ey, pz - ez
    tx, ty, tz = px - wx, py - wy, pz - wz
    J = np.array((
        ay * pz - az * py, by * pz - bz * py, cy * pz - cz * py, dy * sz - dz * sy, fy * sz - fz * sy,
        gy * tz - gz * ty, hy * tz - hz * ty,
        az * px - ax * pz, bz * px - bx * pz, cz * px - cx * pz, dz * sx - dx * sz, fz * sx - fx * sz,
        gz * tx - gx * tz, hz * tx - hx * tz,
        ax * py - ay * px, bx * py - by * px, cx * py - cy * px, dx * sy - dy * sx, fx * sy - fy * sx,
        gx * ty - gy * tx, hx * ty - hy * tx,
        ax, bx, cx, dx, fx, gx, hx,
        ay, by, cy, dy, fy, gy, hy,
        az, bz, cz, dz, fz, gz, hz)).reshape(6, 7)
    p = np.array((px, py, pz + model.d_bs))
    R = np.array(((xy7[0], xy7[3], z7[0]), (xy7[1], xy7[4], z7[1]), (xy7[2], xy7[5], z7[2])))
    sin_q4 = math.sin(q[3])
    psi, J_psi, valid = _arm_angle(zs, ex, ey, ez, wx, wy, wz, d_ew, d_se + d_ew, sin_q4)
    # Wrist centre: columns z_{j-1} × (w − o_{j-1}), o = shoulder for joints 1-3, elbow for joint 4.
    ux, uy, uz = wx - ex, wy - ey, wz - ez
    J_w = ((ay * wz - az * wy, by * wz - bz * wy, cy * wz - cz * wy, dy * uz - dz * uy),
           (az * wx - ax * wz, bz * wx - bx * wz, cz * wx - cx * wz, dz * ux - dx * uz),
           (ax * wy - ay * wx, bx * wy - by * wx, cx * wy - cy * wx, dx * uy - dy * ux))
    return ServoKinematics(p=p, R=R, J=J, psi=psi, J_psi=J_psi, psi_valid=valid, sin_q4=sin_q4, J_w=J_w,
                           approach=z7)


def _arm_angle(zs, ex, ey, ez, wx, wy, wz, d_ew, reach, sin_q4):
    """ψ and ∂ψ/∂q from elbow ``e`` and wrist ``w`` (shoulder-relative) and the z axes (module doc)."""
    rho = math.hypot(wx, wy)
    if abs(sin_q4) < PSI_ELBOW_TOL or rho < PSI_SHOULDER_TOL * reach:
        return math.nan, np.zeros(7), False
    r2 = wx * wx + wy * wy + wz * wz
    r = math.sqrt(r2)
    s = wy * ex - wx * ey
    k = wx * ex + wy * ey + wz * ez
    Y = r * s
    X = r2 * ez - wz * k
    D = X * X + Y * Y
    psi = math.atan2(Y, X)
    # ∂ψ/∂e and ∂ψ/∂w.
    f = 1.0 / D
    dYe = (r * wy, -r * wx, 0.0)
    dXe = (-wz * wx, -wz * wy, r2 - wz * wz)
    sr = s / r
    dYw = (sr * wx - r * ey, sr * wy + r * ex, sr * wz)
    dXw = (2 * ez * wx - wz * ex, 2 * ez * wy - wz * ey, 2 * ez * wz - wz * ez - k)
    fX, fY = f * X, f * Y
    ge = (fX * dYe[0] - fY * dXe[0], fX * dYe[1] - fY * dXe[1], fX * dYe[2] - fY * dXe[2])
    gw = (fX * dYw[0] - fY * dXw[0], fX * dYw[1] - fY * dXw[1], fX * dYw[2] - fY * dXw[2])
    # Columns of J_e (joints 1, 2: z_{j-1} × e) and J_w (joints 1-3: z_{j-1} × w; joint 4: z_3 × (w − e)):
    # ∂ψ/∂q_j = g_w · (z_{j-1} × r) + g_e · (z_{j-1} × e) = z_{j-1} · (r × g_w + e × g_e).
    g0, g1, g2 = gw
    h0, h1, h2 = ge
    # r × g_w with r = w (joints 1-3) and r = w − e (joint 4); e × g_e (joints 1, 2).
    m0, m1, m2 = wy * g2 - wz * g1, wz * g0 - wx * g2, wx * g1 - wy * g0
    n0, n1, n2 = ey * h2 - ez * h1, ez * h0 - ex * h2, ex * h1 - ey * h0
    ux, uy, uz = wx - ex, wy - ey, wz - ez
    k0, k1, k2 = uy * g2 - uz * g1, uz * g0 - ux * g2, ux * g1 - uy * g0
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2), (d0, d1, d2) = zs[0], zs[1], zs[2], zs[3]
    s0, s1, s2 = m0 + n0, m1 + n1, m2 + n2
    Jpsi = (a0 * s0 + a1 * s1 + a2 * s2, b0 * s0 + b1 * s1 + b2 * s2, c0 * m0 + c1 * m1 + c2 * m2,
            d0 * k0 + d1 * k1 + d2 * k2, 0.0, 0.0, 0.0)
    return psi, np.array(Jpsi), True
