"""Analytic inverse kinematics of the PA10 with the arm angle (pa10_model.md sections 3-5).

For a flange pose ``T`` (4×4, ``pa10_flange`` in ``pa10_base_link``), an arm angle ψ [rad] and a
global configuration ``gc = (g2, g4, g6)`` (the signs of q2, q4, q6, each ±1) the S-R-S arm has
exactly one joint vector. This module computes it in closed form (the corrected thesis algorithm of
pa10_model.md section 4, written as Shimizu et al. 2008 do), and on top of that:

* :func:`ik` -- one solution, wrapped into the joint ranges (the representative nearest a seed);
* :func:`ik_all` -- the eight configurations at once;
* :func:`feasible_arm_angles` -- the exact set of ψ for which a configuration is inside every joint
  limit, as intervals (each joint angle is an analytic function of ψ; its limits map to roots of
  ``α sin ψ + β cos ψ + γ = 0``);
* :func:`max_margin_arm_angle` -- the ψ that maximises the smallest normalised distance to the limits;
* :func:`ik_nearest` -- the solution nearest a seed configuration over arm angle, configuration and
  2π representatives (for continuity along a path);
* :func:`solve_ik` -- one request with the semantics of ``SolveIK.srv`` (arm-angle mode, configuration
  or "any", seed), the core of the ``ik_service`` node;
* :func:`limit_margin`, :func:`wrap_to_limits`.

How ψ enters. With ``u(ψ)`` the unit vector shoulder→elbow, obtained by rotating the reference elbow
``u'`` (q3 = 0 plane, section 3) about the shoulder→wrist axis ``n``:
``u(ψ) = a sin ψ + b cos ψ + c`` with ``a = n × u'``, ``b = u' − n (n·u')``, ``c = n (n·u')``. The
shoulder frame is then ``R_0^3 = [x3, y3, z3]`` with ``y3 = −u``, ``x3 = (f − cos q4 · u) / sin q4``,
``z3 = u × p_w / (d_ew sin q4)`` (``f`` the forearm direction), and the wrist rotation is
``R_4^7 = (R_0^4)ᵀ R``. Every quantity the joint angles are read from is affine in ``u``, hence of the
form ``α sin ψ + β cos ψ + γ``: q1, q3, q5, q7 are ``atan2`` of two such functions ("tangent type"),
q2 and q6 are ``acos`` of one ("cosine type"); q4 does not depend on ψ.

Frames: ``pa10_base_link``; DH frames as in :mod:`pa10_kinematics.kinematics`. Units: m, rad.
Failures raise :class:`~pa10_kinematics.errors.IKError` with a specific :class:`IKCode`.

Speed: the single solve is scalar ``math`` with hand-expanded products (numpy calls on 3-vectors cost
about 1 µs each); a vectorised version for many poses is :mod:`pa10_kinematics.ik_batch`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from pa10_kinematics.errors import IKCode, IKError, SingularityError
from pa10_kinematics.model import N_JOINTS, Pa10Model, default_model

__all__ = [
    'ALL_CONFIGURATIONS', 'ARM_ANGLE_MODES', 'ELBOW_AXIS_TOL', 'ELBOW_TOL', 'FIXED', 'IKRequestResult',
    'IKSolution', 'MAX_LIMIT_MARGIN', 'NEAREST_TO_SEED', 'SHOULDER_TOL', 'WRIST_TOL', 'feasible_arm_angles',
    'ik', 'ik_all', 'ik_nearest', 'limit_margin', 'max_margin_arm_angle', 'solve_ik', 'wrap_to_limits',
]

TWO_PI = 2.0 * math.pi

#: |sin q4| below which the elbow is stretched or folded: ψ has no effect, q3 indeterminate [-].
#: (sin q4 comes from cos q4 = f(|p_w|²), so a pose's round-off alone makes it ~1e-8 at the stretched
#: pose; below 1e-7 the round trip could no longer be held to 1e-9.)
ELBOW_TOL = 1e-7
#: Horizontal distance of the wrist centre from the S1 axis below which the ψ reference is undefined [m].
SHOULDER_TOL = 1e-9
#: Horizontal distance of the elbow from the S1 axis (relative to d_se) below which only q1 + q3 is
#: determined [-].
ELBOW_AXIS_TOL = 1e-9
#: |sin q6| below which only q5 + q7 is determined [-].
WRIST_TOL = 1e-9
#: |cos q4| may exceed 1 by this much from round-off and still count as reachable (then singular) [-].
REACH_TOL = 1e-12
#: Tolerance of the orthonormality check of the input rotation [-].
ORTHO_TOL = 1e-6

#: The eight global configurations in SolveIK index order (bit k set when the k-th of q2, q4, q6 < 0).
ALL_CONFIGURATIONS: tuple[tuple[int, int, int], ...] = tuple(
    tuple(-1 if (i >> k) & 1 else 1 for k in range(3)) for i in range(8))  # type: ignore[misc]


# --- model constants as plain floats (cached per model object) -------------------------------

class _K:
    """Model constants as Python floats, for the scalar code paths."""

    __slots__ = ('model', 'd_bs', 'd_se', 'd_ew', 'd_wf', 'dse2', 'dew2', 'two_se_ew', 'lo', 'hi', 'mid',
                 'half', 'wide')

    def __init__(self, m: Pa10Model) -> None:
        self.model = m
        self.d_bs, self.d_se, self.d_ew, self.d_wf = float(m.d_bs), float(m.d_se), float(m.d_ew), float(m.d_wf)
        self.dse2, self.dew2 = self.d_se**2, self.d_ew**2
        self.two_se_ew = 2.0 * self.d_se * self.d_ew
        self.lo = tuple(float(v) for v in m.q_min)
        self.hi = tuple(float(v) for v in m.q_max)
        self.mid = tuple(0.5 * (a + b) for a, b in zip(self.lo, self.hi, strict=True))
        self.half = tuple(0.5 * (b - a) for a, b in zip(self.lo, self.hi, strict=True))
        #: Joints whose range covers a full turn: every angle has a representative inside.
        self.wide = tuple(b - a >= TWO_PI for a, b in zip(self.lo, self.hi, strict=True))


_K_CACHE: dict[int, _K] = {}


def _consts(model: Pa10Model | None) -> _K:
    m = model if model is not None else default_model()
    k = _K_CACHE.get(id(m))
    if k is None or k.model is not m:
        if len(_K_CACHE) > 64:
            _K_CACHE.clear()
        k = _K_CACHE[id(m)] = _K(m)
    return k


# --- input validation (scalar, fast) --------------------------------------------------------

def _pose(T: object) -> tuple[float, ...]:
    """Validate a 4×4 pose; return ``(r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz)``."""
    try:
        rows = T.tolist() if isinstance(T, np.ndarray) else np.asarray(T, dtype=float).tolist()  # type: ignore[union-attr]
        (r11, r12, r13, px), (r21, r22, r23, py), (r31, r32, r33, pz), (l0, l1, l2, l3) = rows
        vals = (r11, r12, r13, r21, r22, r23, r31, r32, r33, float(px), float(py), float(pz))
        total = math.fsum(vals) + l0 + l1 + l2 + l3
    except (TypeError, ValueError) as exc:
        raise IKError(IKCode.INVALID_INPUT, f'T: expected a 4x4 homogeneous transform, got {T!r}') from exc
    if not math.isfinite(total):
        raise IKError(IKCode.INVALID_INPUT, 'T: values must be finite')
    if abs(l0) + abs(l1) + abs(l2) + abs(l3 - 1.0) > 1e-9:
        raise IKError(IKCode.INVALID_INPUT, 'T: last row must be [0, 0, 0, 1]')
    # Columns orthonormal and right-handed (third column = first × second).
    e = (abs(r11 * r11 + r21 * r21 + r31 * r31 - 1.0) + abs(r12 * r12 + r22 * r22 + r32 * r32 - 1.0)
         + abs(r11 * r12 + r21 * r22 + r31 * r32)
         + abs(r21 * r32 - r31 * r22 - r13) + abs(r31 * r12 - r11 * r32 - r23) + abs(r11 * r22 - r21 * r12 - r33))
    if e > ORTHO_TOL:
        raise IKError(IKCode.INVALID_INPUT, 'T: rotation part is not a proper rotation matrix')
    return vals


def _gc(gc: object) -> tuple[int, int, int]:
    try:
        g2, g4, g6 = gc  # type: ignore[misc]
    except (TypeError, ValueError) as exc:
        raise IKError(IKCode.INVALID_INPUT, f'gc: expected three signs (+1/-1), got {gc!r}') from exc
    if g2 not in (1, -1) or g4 not in (1, -1) or g6 not in (1, -1):
        raise IKError(IKCode.INVALID_INPUT, f'gc: expected three signs (+1/-1), got {gc!r}')
    return int(g2), int(g4), int(g6)


def _psi(psi: object) -> float:
    try:
        v = float(psi)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise IKError(IKCode.INVALID_INPUT, f'psi: expected a number, got {psi!r}') from exc
    if not math.isfinite(v):
        raise IKError(IKCode.INVALID_INPUT, f'psi: must be finite, got {psi!r}')
    return v


def _seed(seed: object, name: str = 'seed') -> tuple[float, ...] | None:
    if seed is None:
        return None
    try:
        s = tuple(float(v) for v in (seed.tolist() if isinstance(seed, np.ndarray) else seed))  # type: ignore[union-attr,attr-defined]
    except (TypeError, ValueError) as exc:
        raise IKError(IKCode.INVALID_INPUT, f'{name}: expected {N_JOINTS} joint values, got {seed!r}') from exc
    if len(s) != N_JOINTS:
        raise IKError(IKCode.INVALID_INPUT, f'{name}: expected {N_JOINTS} joint values, got {len(s)}')
    if not math.isfinite(math.fsum(s)):
        raise IKError(IKCode.INVALID_INPUT, f'{name}: values must be finite')
    return s


# --- the closed form ------------------------------------------------------------------------

class _Geo:
    """Everything about a pose that does not depend on ψ or the configuration."""

    __slots__ = ('R', 'w', 'c4', 's4r', 't4r', 'a', 'b', 'c')

    def __init__(self, R, w, c4, s4r, t4r, a, b, c) -> None:  # noqa: ANN001 - internal
        self.R, self.w, self.c4, self.s4r, self.t4r, self.a, self.b, self.c = R, w, c4, s4r, t4r, a, b, c


def _geometry(P: tuple[float, ...], K: _K) -> _Geo:
    """Wrist centre, elbow angle and the elbow circle of a validated pose.

    Raises:
        IKError: UNREACHABLE, or SINGULAR ('elbow' stretched/folded, 'shoulder' wrist on the S1 axis).
    """
    r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz = P
    wx = px - K.d_wf * r13
    wy = py - K.d_wf * r23
    wz = pz - K.d_wf * r33 - K.d_bs
    d2 = wx * wx + wy * wy + wz * wz
    c4 = (d2 - K.dse2 - K.dew2) / K.two_se_ew
    if c4 > 1.0 + REACH_TOL or c4 < -1.0 - REACH_TOL:
        d = math.sqrt(d2)
        raise IKError(IKCode.UNREACHABLE,
                      f'wrist centre at {d:.6g} m from the shoulder, reachable range is '
                      f'[{abs(K.d_se - K.d_ew):.6g}, {K.d_se + K.d_ew:.6g}] m',
                      data={'distance': d, 'reach': (abs(K.d_se - K.d_ew), K.d_se + K.d_ew)})
    c4 = 1.0 if c4 > 1.0 else (-1.0 if c4 < -1.0 else c4)
    s4r = math.sqrt((1.0 - c4) * (1.0 + c4))
    if s4r < ELBOW_TOL:
        raise IKError(IKCode.SINGULAR, f'elbow {"stretched" if c4 > 0 else "folded"} (sin q4 = {s4r:.3g}): '
                      'the arm angle has no effect and q3 is indeterminate', kind='elbow')
    rho = math.hypot(wx, wy)
    if rho < SHOULDER_TOL:
        raise IKError(IKCode.SINGULAR, 'wrist centre on the S1 axis: the arm-angle reference plane is undefined',
                      kind='shoulder')
    d = math.sqrt(d2)
    nx, ny, nz = wx / d, wy / d, wz / d
    # Reference elbow direction u' (pa10_model.md section 3).
    t2 = math.atan2(rho, wz) - math.atan2(K.d_ew * s4r, K.d_se + K.d_ew * c4)
    st2 = math.sin(t2)
    ux, uy, uz = wx / rho * st2, wy / rho * st2, math.cos(t2)
    nu = nx * ux + ny * uy + nz * uz
    cx, cy, cz = nx * nu, ny * nu, nz * nu
    return _Geo((r11, r12, r13, r21, r22, r23, r31, r32, r33), (wx, wy, wz), c4, s4r, math.acos(c4),
                (ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux), (ux - cx, uy - cy, uz - cz), (cx, cy, cz))


def _quantities(ux: float, uy: float, uz: float, s4: float, G: _Geo, K: _K) -> tuple[float, ...]:
    """The ten (affine in ``u``) quantities the joint angles are read from.

    Returns ``(n1, d1, x2, n3, d3, n5, d5, x6, n7, d7)``: q1 = atan2(g2 n1, g2 d1), q2 = g2 acos(x2),
    q3 = atan2(g2 n3, g2 d3), q5 = atan2(g6 n5, g6 d5), q6 = g6 acos(x6), q7 = atan2(g6 n7, g6 d7).
    """
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = G.R
    wx, wy, wz = G.w
    c4 = G.c4
    ie = 1.0 / K.d_ew
    d_se = K.d_se
    # forearm direction f = z4
    fx, fy, fz = (wx - d_se * ux) * ie, (wy - d_se * uy) * ie, (wz - d_se * uz) * ie
    i4 = 1.0 / s4
    x3x, x3y, x3z = (fx - c4 * ux) * i4, (fy - c4 * uy) * i4, (fz - c4 * uz) * i4
    k = ie * i4
    z3x, z3y, z3z = (uy * wz - uz * wy) * k, (uz * wx - ux * wz) * k, (ux * wy - uy * wx) * k
    x4x, x4y, x4z = c4 * x3x - s4 * ux, c4 * x3y - s4 * uy, c4 * x3z - s4 * uz
    return (uy, ux, uz, z3z, -x3z,
            z3x * r13 + z3y * r23 + z3z * r33,  # W23 = y4 . r3 (y4 = z3)
            x4x * r13 + x4y * r23 + x4z * r33,  # W13
            fx * r13 + fy * r23 + fz * r33,  # W33
            fx * r12 + fy * r22 + fz * r32,  # W32
            -(fx * r11 + fy * r21 + fz * r31))  # -W31


def _angles(G: _Geo, s: float, c: float, g2: int, g4: int, g6: int, K: _K) -> tuple[list[float], float, float]:
    """Principal joint angles at (sin ψ, cos ψ) for one configuration, plus |sin q2|·1 and |sin q6|."""
    a, b, cc = G.a, G.b, G.c
    ux = a[0] * s + b[0] * c + cc[0]
    uy = a[1] * s + b[1] * c + cc[1]
    uz = a[2] * s + b[2] * c + cc[2]
    n1, d1, x2, n3, d3, n5, d5, x6, n7, d7 = _quantities(ux, uy, uz, g4 * G.s4r, G, K)
    rho_e = math.hypot(ux, uy)
    s6 = math.hypot(n5, d5)
    q = [math.atan2(g2 * n1, g2 * d1), g2 * math.atan2(rho_e, x2), math.atan2(g2 * n3, g2 * d3), g4 * G.t4r,
         math.atan2(g6 * n5, g6 * d5), g6 * math.atan2(s6, x6), math.atan2(g6 * n7, g6 * d7)]
    return q, rho_e, s6


def _wrap(q: list[float], ref: Sequence[float] | None, K: _K) -> list[float]:
    """Move each angle to its 2π representative nearest ``ref`` (or zero) that lies inside the range.

    An angle with no representative inside its range keeps its principal value.
    """
    lo, hi = K.lo, K.hi
    out = []
    for j in range(N_JOINTS):
        v0 = q[j]
        v = v0
        if ref is not None:
            k = round((ref[j] - v) / TWO_PI)
            if k:
                v += k * TWO_PI
        if v > hi[j]:
            v -= TWO_PI * math.ceil((v - hi[j]) / TWO_PI)
        elif v < lo[j]:
            v += TWO_PI * math.ceil((lo[j] - v) / TWO_PI)
        out.append(v if lo[j] <= v <= hi[j] else v0)
    return out


def _violations(q: Sequence[float], K: _K) -> list[int]:
    lo, hi = K.lo, K.hi
    return [j for j in range(N_JOINTS) if not lo[j] <= q[j] <= hi[j]]


def _limit_error(q: Sequence[float], bad: list[int], K: _K, psi: float, gc: tuple[int, int, int]) -> IKError:
    names = K.model.joint_names
    parts = ', '.join(f'{names[j]} = {math.degrees(q[j]):.2f} deg not in [{math.degrees(K.lo[j]):.1f}, '
                      f'{math.degrees(K.hi[j]):.1f}]' for j in bad)
    return IKError(IKCode.JOINT_LIMITS, f'outside joint limits at psi = {psi:.6g} rad, gc = {gc}: {parts}',
                   joints=bad, data={'q': np.array(q), 'psi': psi, 'gc': gc})


def _solve(G: _Geo, psi: float, gc: tuple[int, int, int], ref: Sequence[float] | None, K: _K,
           check_limits: bool) -> list[float]:
    """One configuration at one ψ, wrapped; raises SINGULAR / JOINT_LIMITS."""
    g2, g4, g6 = gc
    q, rho_e, s6 = _angles(G, math.sin(psi), math.cos(psi), g2, g4, g6, K)
    if rho_e < ELBOW_AXIS_TOL:
        raise IKError(IKCode.SINGULAR, f'elbow on the S1 axis at psi = {psi:.6g} rad: only q1 + q3 is determined',
                      kind='elbow_on_axis', data={'psi': psi})
    if s6 < WRIST_TOL:
        raise IKError(IKCode.SINGULAR, f'wrist singular (sin q6 = 0) at psi = {psi:.6g} rad: only q5 + q7 is '
                      'determined', kind='wrist', data={'psi': psi})
    q = _wrap(q, ref, K)
    if check_limits:
        bad = _violations(q, K)
        if bad:
            raise _limit_error(q, bad, K, psi, gc)
    return q


# --- public API -----------------------------------------------------------------------------

def ik(T: object, psi: float, gc: Sequence[int] = (1, 1, 1), seed: object = None, model: Pa10Model | None = None,
       check_limits: bool = True) -> np.ndarray:
    """Inverse kinematics for a flange pose, an arm angle and a global configuration.

    Args:
        T: ``(4, 4)`` pose of ``pa10_flange`` in ``pa10_base_link`` [m]. Its rotation must be
            orthonormal to 1e-6.
        psi: Arm angle ψ [rad] (pa10_model.md section 3; any real value, 2π-periodic).
        gc: Global configuration ``(g2, g4, g6)``, the signs (±1) of q2, q4, q6.
        seed: ``(7,)`` joint vector [rad]; each angle is returned as its 2π representative nearest to
            the seed's inside the joint range (matters for E2 and W2, whose range is ±255°).
            ``None``: the representative nearest zero.
        model: Robot model (lengths and limits); default ``pa10_7c``.
        check_limits: Raise ``JOINT_LIMITS`` when a joint has no representative inside its range.

    Returns:
        ``(7,)`` joint angles [rad], within the joint ranges (with ``check_limits``).

    Raises:
        IKError: ``code`` is ``INVALID_INPUT`` (bad T, psi, gc or seed), ``UNREACHABLE`` (wrist centre
            out of the annulus), ``SINGULAR`` (``kind`` 'elbow', 'shoulder', 'elbow_on_axis' or
            'wrist'), or ``JOINT_LIMITS`` (``joints`` lists the offending joints, 0-based; ``data['q']``
            holds the solution anyway).
    """
    K = _consts(model)
    P = _pose(T)
    p = _psi(psi)
    g = _gc(gc)
    ref = _seed(seed)
    G = _geometry(P, K)
    return np.array(_solve(G, p, g, ref, K, check_limits))


@dataclasses.dataclass(frozen=True)
class IKSolution:
    """One configuration's outcome.

    Attributes:
        gc: The configuration ``(g2, g4, g6)``.
        configuration: Its SolveIK index 0..7.
        psi: The arm angle used [rad].
        q: ``(7,)`` joint angles [rad], or ``None`` when the solve failed.
        error: The failure, or ``None``.
    """

    gc: tuple[int, int, int]
    configuration: int
    psi: float
    q: np.ndarray | None
    error: IKError | None = None

    @property
    def ok(self) -> bool:
        """True when ``q`` is a valid within-limit solution."""
        return self.error is None


def ik_all(T: object, psi: float, seed: object = None, model: Pa10Model | None = None,
           check_limits: bool = True) -> list[IKSolution]:
    """All eight configurations at one arm angle.

    Args: as :func:`ik`.

    Returns:
        Eight :class:`IKSolution` in SolveIK index order (bit k set when the k-th of q2, q4, q6 is
        negative). A configuration outside the limits or singular carries its ``error``.

    Raises:
        IKError: ``INVALID_INPUT``, ``UNREACHABLE`` or a pose-level ``SINGULAR`` ('elbow',
            'shoulder'), which concern every configuration alike.
    """
    K = _consts(model)
    P = _pose(T)
    p = _psi(psi)
    ref = _seed(seed)
    G = _geometry(P, K)
    out = []
    for i, gc in enumerate(ALL_CONFIGURATIONS):
        try:
            out.append(IKSolution(gc, i, p, np.array(_solve(G, p, gc, ref, K, check_limits))))
        except IKError as e:
            out.append(IKSolution(gc, i, p, None, e))
    return out


# --- joint angles as functions of psi, and the feasible intervals ----------------------------

def _coefficients(G: _Geo, g4: int, K: _K) -> list[tuple[float, float, float]]:
    """``(α, β, γ)`` of each of the ten quantities: ``Q(ψ) = α sin ψ + β cos ψ + γ``."""
    s4 = g4 * G.s4r
    Q0 = _quantities(0.0, 0.0, 0.0, s4, G, K)
    Qa = _quantities(*G.a, s4, G, K)
    Qb = _quantities(*G.b, s4, G, K)
    Qc = _quantities(*G.c, s4, G, K)
    return [(qa - q0, qb - q0, qc) for q0, qa, qb, qc in zip(Q0, Qa, Qb, Qc, strict=True)]


def _roots(al: float, be: float, ga: float, out: list[float]) -> None:
    """Append the roots in [-π, π) of ``al sin ψ + be cos ψ + ga = 0``."""
    r = math.hypot(al, be)
    if r < 1e-15:
        return
    x = -ga / r
    if x > 1.0 or x < -1.0:
        return
    phi = math.atan2(al, be)
    dp = math.acos(x)
    out.append(math.remainder(phi + dp, TWO_PI))
    out.append(math.remainder(phi - dp, TWO_PI))


#: (joint index, kind, index of num/x in the quantities, index of den, which sign g)
_JOINT_FUNCS = ((0, 'tan', 0, 1, 0), (1, 'cos', 2, -1, 0), (2, 'tan', 3, 4, 0),
                (4, 'tan', 5, 6, 2), (5, 'cos', 7, -1, 2), (6, 'tan', 8, 9, 2))


def _boundary_roots(coef: list[tuple[float, float, float]], gc: tuple[int, int, int], K: _K) -> list[float]:
    """Every ψ at which some joint of configuration ``gc`` meets a limit (plus harmless extra roots)."""
    roots: list[float] = []
    for j, kind, i_num, i_den, gi in _JOINT_FUNCS:
        lo, hi = K.lo[j], K.hi[j]
        if kind == 'tan':
            if K.wide[j]:
                continue  # every angle has a representative inside the range
            na, nb, nc = coef[i_num]
            da, db, dc = coef[i_den]
            for L in (lo, hi):
                sL, cL = math.sin(L), math.cos(L)
                # atan2(g num, g den) = L  =>  sin L · den − cos L · num = 0
                _roots(sL * da - cL * na, sL * db - cL * nb, sL * dc - cL * nc, roots)
        else:
            g = gc[gi]
            xa, xb, xc = coef[i_num]
            for B in (lo, hi):
                if 0.0 < g * B < math.pi:  # g acos(x) = B  <=>  x = cos B
                    _roots(xa, xb, xc - math.cos(B), roots)
    return roots


class _Curves:
    """Joint angles and limit margin of one pose as vectorised functions of ψ, for several configurations."""

    def __init__(self, G: _Geo, K: _K) -> None:
        self.G, self.K = G, K
        self._coef: dict[int, list[tuple[float, float, float]]] = {}
        self._coef_np: dict[int, np.ndarray] = {}
        self.mid = np.array(K.mid)[None, :, None]
        self.half = np.array(K.half)[None, :, None]

    def coef(self, g4: int) -> list[tuple[float, float, float]]:
        c = self._coef.get(g4)
        if c is None:
            c = self._coef[g4] = _coefficients(self.G, g4, self.K)
            self._coef_np[g4] = np.array(c)
        return c

    def margins(self, gcs: Sequence[tuple[int, int, int]], psi: np.ndarray) -> np.ndarray:
        """``(len(gcs), P)`` smallest normalised limit margin at arm angles ``psi`` ``(P,)`` or ``(len(gcs), P)``."""
        n = len(gcs)
        psi = np.broadcast_to(psi, (n, psi.shape[-1]))
        for g in gcs:
            self.coef(g[1])
        C = np.stack([self._coef_np[g[1]] for g in gcs])  # (n, 10, 3)
        gg = np.array(gcs, dtype=float)
        g2, g4, g6 = gg[:, 0:1], gg[:, 1:2], gg[:, 2:3]
        s, c = np.sin(psi)[:, None, :], np.cos(psi)[:, None, :]
        Q = C[:, :, 0:1] * s + C[:, :, 1:2] * c + C[:, :, 2:3]  # (n, 10, P)
        q = np.empty((n, N_JOINTS, psi.shape[-1]))
        q[:, 0] = np.arctan2(g2 * Q[:, 0], g2 * Q[:, 1])
        q[:, 1] = g2 * np.arctan2(np.hypot(Q[:, 0], Q[:, 1]), Q[:, 2])
        q[:, 2] = np.arctan2(g2 * Q[:, 3], g2 * Q[:, 4])
        q[:, 3] = g4 * self.G.t4r
        q[:, 4] = np.arctan2(g6 * Q[:, 5], g6 * Q[:, 6])
        q[:, 5] = g6 * np.arctan2(np.hypot(Q[:, 5], Q[:, 6]), Q[:, 7])
        q[:, 6] = np.arctan2(g6 * Q[:, 8], g6 * Q[:, 9])
        v = np.abs(np.remainder(q - self.mid + math.pi, TWO_PI) - math.pi)
        return np.min((self.half - v) / self.half, axis=1)

    def _roots_and_mids(self, gcs: Sequence[tuple[int, int, int]]) -> tuple[list[list[float]], np.ndarray]:
        roots_per = [sorted(set(_boundary_roots(self.coef(g[1]), g, self.K))) for g in gcs]
        width = max(1, max(len(r) for r in roots_per))
        mids = np.zeros((len(gcs), width))
        for k, r in enumerate(roots_per):
            if r:
                ext = r + [r[0] + TWO_PI]
                mids[k, :len(r)] = [0.5 * (a + b) for a, b in zip(ext[:-1], ext[1:], strict=True)]
        return roots_per, mids

    def intervals(self, gcs: Sequence[tuple[int, int, int]]) -> list[list[tuple[float, float]]]:
        """Feasible ψ intervals of each configuration (see :func:`feasible_arm_angles`)."""
        roots_per, mids = self._roots_and_mids(gcs)
        feas = self.margins(gcs, mids) >= 0.0
        return [_arcs(r, feas[k]) for k, r in enumerate(roots_per)]

    def optimise(self, gcs: Sequence[tuple[int, int, int]]
                 ) -> tuple[list[list[tuple[float, float]]], list[tuple[float, float]]]:
        """Feasible intervals and ``(psi, margin)`` of the largest margin, for each configuration.

        One vectorised pass evaluates the margin at every arc midpoint (which classifies the arcs) and
        on a 2° grid; four zoom rounds around the best point follow (resolution ~5e-7 rad).
        """
        roots_per, mids = self._roots_and_mids(gcs)
        n, w = mids.shape
        pts = np.concatenate([mids, np.broadcast_to(_GRID, (n, _GRID.size))], axis=1)
        m = self.margins(gcs, pts)
        ivs = [_arcs(r, m[k, :w] >= 0.0) for k, r in enumerate(roots_per)]
        rows = np.arange(n)
        k = np.argmax(m, axis=1)
        best, best_m = pts[rows, k], m[rows, k]
        h = _GRID[1] - _GRID[0]
        for _ in range(4):
            cand = best[:, None] + h * _ZOOM[None, :]
            mc = self.margins(gcs, cand)
            k = np.argmax(mc, axis=1)
            better = mc[rows, k] >= best_m
            best = np.where(better, cand[rows, k], best)
            best_m = np.where(better, mc[rows, k], best_m)
            h *= _ZOOM[1] - _ZOOM[0]
        return ivs, [(math.remainder(float(p), TWO_PI), float(v)) for p, v in zip(best, best_m, strict=True)]


_GRID = np.linspace(-math.pi, math.pi, 181)[:-1]
_ZOOM = np.linspace(-1.0, 1.0, 33)


def _arcs(roots: list[float], feasible: np.ndarray) -> list[tuple[float, float]]:
    """Intervals in [-π, π] from the sorted roots and the feasibility of each arc after each root."""
    if not roots:
        return [(-math.pi, math.pi)] if feasible[0] else []
    m = len(roots)
    arcs: list[tuple[float, float]] = []  # feasible arcs (start, end), end possibly beyond π (the wrap arc)
    for i in range(m):
        a = roots[i]
        b = roots[i + 1] if i + 1 < m else roots[0] + TWO_PI
        if b - a <= 0.0 or not feasible[i]:
            continue
        if arcs and arcs[-1][1] == a:
            arcs[-1] = (arcs[-1][0], b)
        else:
            arcs.append((a, b))
    if not arcs:
        return []
    if len(arcs) > 1 and arcs[-1][1] - TWO_PI == arcs[0][0]:  # the wrap arc continues the first
        first = arcs.pop(0)
        last = arcs.pop()
        arcs.append((last[0], first[1] + TWO_PI))
    if len(arcs) == 1 and arcs[0][1] - arcs[0][0] >= TWO_PI - 1e-15:
        return [(-math.pi, math.pi)]
    out = []
    for a, b in arcs:
        if b > math.pi:
            out.append((a, math.pi))
            out.append((-math.pi, b - TWO_PI))
        else:
            out.append((a, b))
    return sorted(out)


def _intervals(G: _Geo, gc: tuple[int, int, int], K: _K) -> list[tuple[float, float]]:
    return _Curves(G, K).intervals((gc,))[0]


def feasible_arm_angles(T: object, gc: Sequence[int] = (1, 1, 1),
                        model: Pa10Model | None = None) -> list[tuple[float, float]]:
    """The exact set of arm angles for which configuration ``gc`` of pose ``T`` is within the limits.

    Each joint angle is an analytic function of ψ (tangent type for q1, q3, q5, q7; cosine type for
    q2, q6; q4 constant). Each limit maps to the roots of ``α sin ψ + β cos ψ + γ = 0`` (closed form);
    the roots of all joints cut the circle into arcs on which no joint crosses a limit, and each arc
    is classified by the closed-form solution at its midpoint. This yields the intersection of the
    per-joint feasible sets exactly (up to round-off in the roots), without sampling. Joints whose
    range covers a full turn (E2, W2: ±255°) never constrain ψ. Isolated singular arm angles
    (elbow on the S1 axis, sin q6 = 0) may lie inside an interval.

    Args:
        T: ``(4, 4)`` flange pose in ``pa10_base_link``.
        gc: Global configuration ``(g2, g4, g6)``.
        model: Robot model; default ``pa10_7c``.

    Returns:
        Sorted, disjoint closed intervals ``[(lo, hi), ...]`` within ``[-π, π]`` [rad]; an interval
        ending at π continues at −π. ``[(-π, π)]``: every ψ; ``[]``: none.

    Raises:
        IKError: ``INVALID_INPUT``, ``UNREACHABLE``, or ``SINGULAR`` ('elbow': ψ has no meaning;
            'shoulder': ψ's reference is undefined).
    """
    K = _consts(model)
    G = _geometry(_pose(T), K)
    return _intervals(G, _gc(gc), K)


def _margin_q(q: Sequence[float], K: _K) -> float:
    """Smallest normalised distance to the limits, using each joint's best representative."""
    worst = math.inf
    for j in range(N_JOINTS):
        c, h = K.mid[j], K.half[j]
        v = c + math.remainder(q[j] - c, TWO_PI)
        m = (h - abs(v - c)) / h
        if m < worst:
            worst = m
    return worst


def limit_margin(q: object, model: Pa10Model | None = None) -> float:
    """Smallest normalised distance of ``q`` to the joint limits.

    For joint j, ``(distance to the nearer limit) / (half the range)``, with each angle taken as its
    2π representative nearest the middle of the range: 1 at the middle of every range, 0 on a
    limit, negative outside.

    Args:
        q: ``(7,)`` joint angles [rad].
        model: Robot model; default ``pa10_7c``.
    """
    K = _consts(model)
    s = _seed(q, 'q')
    if s is None:
        raise IKError(IKCode.INVALID_INPUT, 'q: expected 7 joint values, got None')
    return _margin_q(s, K)


def _best_psi(G: _Geo, gc: tuple[int, int, int], K: _K) -> tuple[float, float]:
    return _Curves(G, K).optimise((gc,))[1][0]


def max_margin_arm_angle(T: object, gc: Sequence[int] = (1, 1, 1),
                         model: Pa10Model | None = None) -> tuple[float, float]:
    """The arm angle that maximises the smallest normalised distance to the joint limits.

    The objective ``min_j margin_j(ψ)`` (see :func:`limit_margin`) is evaluated with the closed form
    (vectorised) on a 2° grid plus the midpoints of the arcs between limit contacts (so no feasible
    interval is missed), then refined around the best point in four zoom rounds to about 5e-7 rad.

    Returns:
        ``(psi, margin)``: ψ [rad] in [-π, π] and its margin (> 0 when feasible).

    Raises:
        IKError: as :func:`feasible_arm_angles`; ``JOINT_LIMITS`` when no ψ is feasible.
    """
    K = _consts(model)
    G = _geometry(_pose(T), K)
    g = _gc(gc)
    psi, m = _best_psi(G, g, K)
    if m <= 0.0:
        q, _, _ = _angles(G, math.sin(psi), math.cos(psi), *g, K)
        q = _wrap(q, None, K)
        e = _limit_error(q, _violations(q, K), K, psi, g)
        raise IKError(IKCode.JOINT_LIMITS, f'no arm angle puts configuration {g} inside the limits '
                      f'(best: {e.message})', joints=e.joints, data=e.data)
    return psi, m


def _clip_into(psi: float, intervals: list[tuple[float, float]], inset: float = 1e-9) -> float:
    """The point of ``intervals`` nearest to ``psi`` (circular), moved ``inset`` inside."""
    psi = math.remainder(psi, TWO_PI)
    best, best_d = psi, math.inf
    for a, b in intervals:
        if a <= psi <= b:
            return psi
        for e, inward in ((a, 1.0), (b, -1.0)):
            d = abs(math.remainder(psi - e, TWO_PI))
            if d < best_d:
                best_d = d
                best = e + inward * min(inset, 0.5 * (b - a))
    return best


def _choose_psi(G: _Geo, cur: _Curves, g: tuple[int, int, int], K: _K, psi: float | None,
                seed_psi: float | None, ref: Sequence[float] | None) -> tuple[float, list[tuple[float, float]] | None]:
    """Arm angle for one configuration: ``psi`` if given; else the seed's arm angle if it is feasible,
    else moved into the feasible set; without a seed arm angle, the max-margin one.

    Returns ``(psi, intervals or None if they were not needed)``.
    """
    if psi is not None:
        return psi, None
    if seed_psi is not None:
        try:
            _solve(G, seed_psi, g, ref, K, True)
            return seed_psi, None
        except IKError as e:
            if e.code != IKCode.JOINT_LIMITS:
                raise
    if seed_psi is not None:
        iv = cur.intervals((g,))[0]
        if iv:
            return _clip_into(seed_psi, iv), iv
    else:
        ivs, bests = cur.optimise((g,))
        iv = ivs[0]
        if iv:
            return bests[0][0], iv
    raise IKError(IKCode.JOINT_LIMITS, f'configuration {g}: no arm angle is within the joint limits')


def ik_nearest(T: object, seed: object, psi: float | None = None, gc: Sequence[int] | None = None,
               model: Pa10Model | None = None) -> IKSolution:
    """The within-limit solution nearest to a seed configuration (for continuity along a path).

    Args:
        T: ``(4, 4)`` flange pose in ``pa10_base_link``.
        seed: ``(7,)`` joint angles [rad], e.g. the previous sample's solution.
        psi: Arm angle [rad]; ``None``: the seed's own arm angle, moved into each configuration's
            feasible set (nearest feasible ψ); when the seed's arm angle is undefined, the
            max-margin arm angle.
        gc: Configuration; ``None``: every configuration is tried.
        model: Robot model; default ``pa10_7c``.

    Returns:
        The solution with the smallest Euclidean joint distance to ``seed``, every angle at its 2π
        representative nearest the seed's.

    Raises:
        IKError: ``INVALID_INPUT``, ``UNREACHABLE``, pose-level ``SINGULAR``, or the error of the
            (last tried) configuration when none has a within-limit solution.
    """
    from pa10_kinematics.kinematics import arm_angle

    K = _consts(model)
    G = _geometry(_pose(T), K)
    ref = _seed(seed)
    if ref is None:
        raise IKError(IKCode.INVALID_INPUT, 'seed: ik_nearest needs 7 joint values')
    if psi is not None:
        psi = _psi(psi)
    gcs = ALL_CONFIGURATIONS if gc is None else (_gc(gc),)
    seed_psi: float | None = None
    if psi is None:
        try:
            seed_psi = arm_angle(np.array(ref), K.model)
        except SingularityError:
            seed_psi = None
    best: IKSolution | None = None
    best_d = math.inf
    last_err: IKError | None = None
    cur = _Curves(G, K)
    for g in gcs:
        try:
            p = _choose_psi(G, cur, g, K, psi, seed_psi, ref)[0]
            q = _solve(G, p, g, ref, K, True)
        except IKError as e:
            last_err = e
            continue
        dist = math.fsum((a - b) ** 2 for a, b in zip(q, ref, strict=True))
        if dist < best_d:
            best_d = dist
            best = IKSolution(g, ALL_CONFIGURATIONS.index(g), p, np.array(q))
    if best is None:
        assert last_err is not None
        if len(gcs) > 1 and last_err.code == IKCode.JOINT_LIMITS:
            raise IKError(IKCode.JOINT_LIMITS, f'no configuration is within the limits ({last_err.message})',
                          joints=last_err.joints, data=last_err.data)
        raise last_err
    return best


def wrap_to_limits(q: object, seed: object = None, model: Pa10Model | None = None) -> np.ndarray:
    """Each angle of ``q`` at its 2π representative nearest ``seed`` (or zero) inside its range.

    An angle without a representative inside its range is returned at its principal value
    (in (-π, π]) so that a later limit check reports it.
    """
    K = _consts(model)
    s = _seed(q, 'q')
    if s is None:
        raise IKError(IKCode.INVALID_INPUT, 'q: expected 7 joint values, got None')
    principal = [math.remainder(v, TWO_PI) for v in s]
    return np.array(_wrap(principal, _seed(seed), K))


# --- one request, as the SolveIK service states it -----------------------------------------------

#: Arm-angle modes, equal to the SolveIK.srv constants.
FIXED, NEAREST_TO_SEED, MAX_LIMIT_MARGIN = 0, 1, 2
ARM_ANGLE_MODES = {FIXED: 'FIXED', NEAREST_TO_SEED: 'NEAREST_TO_SEED', MAX_LIMIT_MARGIN: 'MAX_LIMIT_MARGIN'}


@dataclasses.dataclass(frozen=True)
class IKRequestResult:
    """Answer to :func:`solve_ik`.

    Attributes:
        solution: The chosen configuration's solution (``q`` within limits).
        feasible: Feasible arm-angle intervals of the chosen configuration [rad].
        margin: :func:`limit_margin` of the solution.
    """

    solution: IKSolution
    feasible: list[tuple[float, float]]
    margin: float


def solve_ik(T: object, mode: int = FIXED, psi: float = 0.0, configuration: int = -1, seed: object = None,
             model: Pa10Model | None = None) -> IKRequestResult:
    """Solve one IK request with the semantics of ``pa10_msgs_py/srv/SolveIK`` (ROS-free).

    Args:
        T: ``(4, 4)`` flange pose in ``pa10_base_link``.
        mode: ``FIXED`` (use ``psi``), ``NEAREST_TO_SEED`` (the seed's arm angle, moved into the
            configuration's feasible set; needs a seed) or ``MAX_LIMIT_MARGIN``
            (:func:`max_margin_arm_angle`).
        psi: Arm angle for ``FIXED`` [rad].
        configuration: 0..7 (SolveIK index), or -1 for every configuration: then the solution
            nearest the seed (nearest zero without a seed; with ``MAX_LIMIT_MARGIN`` and no seed, the
            one of largest margin).
        seed: ``(7,)`` joint angles [rad] or ``None``.
        model: Robot model; default ``pa10_7c``.

    Returns:
        :class:`IKRequestResult`.

    Raises:
        IKError: ``INVALID_INPUT`` for an unknown mode, a configuration outside -1..7, a bad
            seed/pose/psi, or ``NEAREST_TO_SEED`` without a seed; otherwise the failure of the
            requested configuration (or, for -1, ``JOINT_LIMITS`` when any configuration had a
            solution outside the limits, else the common failure).
    """
    from pa10_kinematics.kinematics import arm_angle

    K = _consts(model)
    if mode not in ARM_ANGLE_MODES:
        raise IKError(IKCode.INVALID_INPUT, f'unknown arm_angle_mode {mode!r}; expected one of '
                      + ', '.join(f'{k} ({v})' for k, v in ARM_ANGLE_MODES.items()))
    if not isinstance(configuration, (int, np.integer)) or not -1 <= configuration <= 7:
        raise IKError(IKCode.INVALID_INPUT, f'configuration must be -1 (any) or 0..7, got {configuration!r}')
    P = _pose(T)
    ref = _seed(seed)
    if mode == FIXED:
        psi = _psi(psi)
    if mode == NEAREST_TO_SEED and ref is None:
        raise IKError(IKCode.INVALID_INPUT, 'arm_angle_mode NEAREST_TO_SEED needs a seed of 7 joint values')
    G = _geometry(P, K)
    gcs = ALL_CONFIGURATIONS if configuration == -1 else (ALL_CONFIGURATIONS[configuration],)
    seed_psi: float | None = None
    if mode == NEAREST_TO_SEED:
        try:
            seed_psi = arm_angle(np.array(ref), K.model)
        except SingularityError:
            seed_psi = None  # the seed has no arm angle: fall back to the largest margin
    target = ref if ref is not None else (0.0,) * N_JOINTS
    cur = _Curves(G, K)
    chosen: dict[tuple[int, int, int], tuple[float, list[tuple[float, float]] | None]] = {}
    errors: list[IKError] = []
    if mode == MAX_LIMIT_MARGIN or (mode == NEAREST_TO_SEED and seed_psi is None):
        ivs, bests = cur.optimise(gcs)
        for g, iv, (p, _) in zip(gcs, ivs, bests, strict=True):
            if iv:
                chosen[g] = (p, iv)
            else:
                errors.append(IKError(IKCode.JOINT_LIMITS, f'configuration {g}: no arm angle is within the '
                                      'joint limits'))
    elif mode == NEAREST_TO_SEED:
        assert seed_psi is not None
        need = []
        for g in gcs:
            try:
                _solve(G, seed_psi, g, ref, K, True)
                chosen[g] = (seed_psi, None)
            except IKError as e:
                if e.code == IKCode.JOINT_LIMITS:
                    need.append(g)  # move psi into this configuration's feasible set
                else:
                    errors.append(e)
        for g, iv in zip(need, cur.intervals(need) if need else (), strict=True):
            if iv:
                chosen[g] = (_clip_into(seed_psi, iv), iv)
            else:
                errors.append(IKError(IKCode.JOINT_LIMITS, f'configuration {g}: no arm angle is within the '
                                      'joint limits'))
    else:
        for g in gcs:
            chosen[g] = (psi, None)
    best: tuple[float, IKSolution, list[tuple[float, float]] | None, float] | None = None
    for g, (p, iv) in chosen.items():
        try:
            q = _solve(G, p, g, ref, K, True)
        except IKError as e:
            errors.append(e)
            continue
        margin = _margin_q(q, K)
        if mode == MAX_LIMIT_MARGIN and ref is None:
            score = -margin
        else:
            score = math.fsum((a - b) ** 2 for a, b in zip(q, target, strict=True))
        if best is None or score < best[0]:
            best = (score, IKSolution(g, ALL_CONFIGURATIONS.index(g), p, np.array(q)), iv, margin)
    if best is None:
        if len(errors) == 1:
            raise errors[0]
        limits = [e for e in errors if e.code == IKCode.JOINT_LIMITS]
        if limits:
            raise IKError(IKCode.JOINT_LIMITS, f'no configuration is within the joint limits '
                          f'({len(limits)} of 8 fail on limits; e.g. {limits[0].message})',
                          joints=limits[0].joints, data=limits[0].data)
        raise IKError(errors[0].code, f'no configuration has a solution (e.g. {errors[0].message})',
                      kind=errors[0].kind, data=errors[0].data)
    iv = best[2] if best[2] is not None else cur.intervals((best[1].gc,))[0]
    return IKRequestResult(best[1], iv, best[3])
