"""Vectorised analytic IK for many poses at once (numpy), for trajectories and benchmarks.

The same closed form as :mod:`pa10_kinematics.ik` (it shares its formulas: the scalar helpers work
on numpy arrays unchanged), evaluated over ``N`` poses in one pass. Nothing raises per pose: every
row gets an :class:`~pa10_kinematics.errors.IKCode` in ``code`` and NaN joint values when it failed.

Frames: ``pa10_flange`` in ``pa10_base_link``. Units: m, rad. Shapes: poses ``(N, 4, 4)``, joint
vectors ``(N, 7)``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pa10_kinematics.errors import IKCode, IKError
from pa10_kinematics.ik import (
    _K,
    ALL_CONFIGURATIONS,
    ELBOW_AXIS_TOL,
    ELBOW_TOL,
    ORTHO_TOL,
    REACH_TOL,
    SHOULDER_TOL,
    TWO_PI,
    WRIST_TOL,
    _consts,
    _Geo,
    _quantities,
)
from pa10_kinematics.model import N_JOINTS, Pa10Model

__all__ = ['IKBatchResult', 'ik_batch', 'ik_batch_all', 'ik_path', 'max_joint_step']


@dataclasses.dataclass(frozen=True)
class IKBatchResult:
    """Solutions of a batch.

    Attributes:
        q: ``(N, 7)`` joint angles [rad] (``(N, 8, 7)`` for :func:`ik_batch_all`); NaN where the
            solve failed.
        code: ``(N,)`` (or ``(N, 8)``) ``uint8`` :class:`IKCode` values; 0 = OK.
    """

    q: np.ndarray
    code: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the successful solves."""
        return self.code == IKCode.OK


def _poses(T: object) -> tuple[np.ndarray, np.ndarray]:
    """``(N, 4, 4)`` float array and a per-row INVALID_INPUT mask."""
    try:
        A = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as exc:
        raise IKError(IKCode.INVALID_INPUT, f'T: expected an (N, 4, 4) array of poses, got {T!r}') from exc
    if A.ndim == 2 and A.shape == (4, 4):
        A = A[None]
    if A.ndim != 3 or A.shape[1:] != (4, 4):
        raise IKError(IKCode.INVALID_INPUT, f'T: expected shape (N, 4, 4), got {A.shape}')
    with np.errstate(invalid='ignore'):
        finite = np.isfinite(A).all(axis=(1, 2))
        R = A[:, :3, :3]
        c1, c2, c3 = R[:, :, 0], R[:, :, 1], R[:, :, 2]
        cr = np.stack([c1[:, 1] * c2[:, 2] - c1[:, 2] * c2[:, 1], c1[:, 2] * c2[:, 0] - c1[:, 0] * c2[:, 2],
                       c1[:, 0] * c2[:, 1] - c1[:, 1] * c2[:, 0]], axis=1)
        e = (np.abs((c1 * c1).sum(1) - 1.0) + np.abs((c2 * c2).sum(1) - 1.0) + np.abs((c1 * c2).sum(1))
             + np.abs(cr - c3).sum(1))
        last = np.abs(A[:, 3, :3]).sum(1) + np.abs(A[:, 3, 3] - 1.0)
        bad = ~finite | ~(e <= ORTHO_TOL) | ~(last <= 1e-9)
    return A, bad


def _geometry(A: np.ndarray, K: _K) -> tuple[_Geo, np.ndarray]:
    """Vectorised :func:`pa10_kinematics.ik._geometry`: the geometry and a per-row code array."""
    n = A.shape[0]
    code = np.zeros(n, dtype=np.uint8)
    r = [A[:, i, j] for i in range(3) for j in range(3)]
    wx = A[:, 0, 3] - K.d_wf * r[2]
    wy = A[:, 1, 3] - K.d_wf * r[5]
    wz = A[:, 2, 3] - K.d_wf * r[8] - K.d_bs
    d2 = wx * wx + wy * wy + wz * wz
    c4 = (d2 - K.dse2 - K.dew2) / K.two_se_ew
    unreachable = (c4 > 1.0 + REACH_TOL) | (c4 < -1.0 - REACH_TOL)
    code[unreachable] = IKCode.UNREACHABLE
    c4 = np.clip(c4, -1.0, 1.0)
    s4r = np.sqrt((1.0 - c4) * (1.0 + c4))
    rho = np.hypot(wx, wy)
    singular = (s4r < ELBOW_TOL) | (rho < SHOULDER_TOL)
    code[singular & (code == 0)] = IKCode.SINGULAR
    rho_safe = np.where(rho < SHOULDER_TOL, 1.0, rho)
    d = np.sqrt(d2)
    d_safe = np.where(d > 0, d, 1.0)
    nx, ny, nz = wx / d_safe, wy / d_safe, wz / d_safe
    t2 = np.arctan2(rho, wz) - np.arctan2(K.d_ew * s4r, K.d_se + K.d_ew * c4)
    st2 = np.sin(t2)
    ux, uy, uz = wx / rho_safe * st2, wy / rho_safe * st2, np.cos(t2)
    nu = nx * ux + ny * uy + nz * uz
    cx, cy, cz = nx * nu, ny * nu, nz * nu
    G = _Geo(tuple(r), (wx, wy, wz), c4, np.where(s4r < ELBOW_TOL, 1.0, s4r), np.arccos(c4),
             (ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux), (ux - cx, uy - cy, uz - cz), (cx, cy, cz))
    return G, code


def _angles(G: _Geo, s: np.ndarray, c: np.ndarray, g2, g4, g6, K: _K):  # noqa: ANN001 - arrays or ints
    a, b, cc = G.a, G.b, G.c
    ux = a[0] * s + b[0] * c + cc[0]
    uy = a[1] * s + b[1] * c + cc[1]
    uz = a[2] * s + b[2] * c + cc[2]
    n1, d1, x2, n3, d3, n5, d5, x6, n7, d7 = _quantities(ux, uy, uz, g4 * G.s4r, G, K)
    rho_e = np.hypot(ux, uy)
    s6 = np.hypot(n5, d5)
    q = np.stack([np.arctan2(g2 * n1, g2 * d1), g2 * np.arctan2(rho_e, x2), np.arctan2(g2 * n3, g2 * d3),
                  g4 * G.t4r, np.arctan2(g6 * n5, g6 * d5), g6 * np.arctan2(s6, x6), np.arctan2(g6 * n7, g6 * d7)],
                 axis=-1)
    return q, (rho_e < ELBOW_AXIS_TOL) | (s6 < WRIST_TOL)


def _wrap(q: np.ndarray, ref: np.ndarray | None, K: _K) -> np.ndarray:
    """Vectorised representative choice: nearest ``ref`` (or zero), moved inside the range if possible."""
    lo, hi = np.array(K.lo), np.array(K.hi)
    v = q if ref is None else q + TWO_PI * np.round((ref - q) / TWO_PI)
    v = np.where(v > hi, v - TWO_PI * np.ceil((v - hi) / TWO_PI), v)
    v = np.where(v < lo, v + TWO_PI * np.ceil((lo - v) / TWO_PI), v)
    return np.where((v >= lo) & (v <= hi), v, q)


def _check_inputs(T: object, psi: object, gc: object, seed: object, model: Pa10Model | None):
    K = _consts(model)
    A, bad = _poses(T)
    n = A.shape[0]
    try:
        p = np.broadcast_to(np.asarray(psi, dtype=float), (n,))
    except (TypeError, ValueError) as exc:
        raise IKError(IKCode.INVALID_INPUT, f'psi: expected a number or shape ({n},), got {np.shape(psi)}') from exc
    G_ok = np.asarray(gc)
    if G_ok.shape not in ((3,), (n, 3)) or not np.all(np.isin(G_ok, (1, -1))):
        raise IKError(IKCode.INVALID_INPUT, f'gc: expected three signs (+1/-1) or an ({n}, 3) array of them')
    ref = None
    if seed is not None:
        try:
            ref = np.broadcast_to(np.asarray(seed, dtype=float), (n, N_JOINTS))
        except (TypeError, ValueError) as exc:
            raise IKError(IKCode.INVALID_INPUT, f'seed: expected shape (7,) or ({n}, 7), got {np.shape(seed)}') from exc
        bad = bad | ~np.isfinite(ref).all(axis=1)
    bad = bad | ~np.isfinite(p)
    if bad.any():
        A = A.copy()
        A[bad] = np.eye(4)
        A[bad, 0, 3] = 0.5  # a harmless reachable placeholder; the row is reported INVALID_INPUT
        A[bad, 2, 3] = 0.8
        p = np.where(bad, 0.0, p)
        if ref is not None:
            ref = np.where(bad[:, None], 0.0, ref)
    return K, A, bad, p, G_ok.astype(float), ref


def _finish(q: np.ndarray, code: np.ndarray, sing: np.ndarray, ref: np.ndarray | None, K: _K,
            check_limits: bool) -> IKBatchResult:
    code = code.copy()
    code[sing & (code == 0)] = IKCode.SINGULAR
    q = _wrap(q, ref, K)
    if check_limits:
        out = ((q < np.array(K.lo)) | (q > np.array(K.hi))).any(axis=-1)
        code[out & (code == 0)] = IKCode.JOINT_LIMITS
    q = np.where((code == 0)[..., None], q, np.nan)
    return IKBatchResult(q, code)


def ik_batch(T: object, psi: object, gc: object = (1, 1, 1), seed: object = None, model: Pa10Model | None = None,
             check_limits: bool = True) -> IKBatchResult:
    """IK for ``N`` poses at once (same closed form as :func:`pa10_kinematics.ik`).

    Args:
        T: ``(N, 4, 4)`` flange poses in ``pa10_base_link`` [m] (a single ``(4, 4)`` is N = 1).
        psi: Arm angle(s) [rad]: a number or ``(N,)``.
        gc: ``(3,)`` configuration ``(g2, g4, g6)`` for every pose, or ``(N, 3)``.
        seed: ``None``, ``(7,)`` or ``(N, 7)``: representatives nearest to it (else nearest zero).
        model: Robot model; default ``pa10_7c``.
        check_limits: Mark rows outside the joint limits ``JOINT_LIMITS``.

    Returns:
        :class:`IKBatchResult` with ``q`` ``(N, 7)`` and ``code`` ``(N,)``. Per-row failures are
        codes (INVALID_INPUT for a malformed pose or non-finite ψ/seed row), never exceptions.

    Raises:
        IKError: ``INVALID_INPUT`` when the arrays themselves have wrong shapes.
    """
    K, A, bad, p, gcs, ref = _check_inputs(T, psi, gc, seed, model)
    with np.errstate(invalid='ignore', divide='ignore'):
        G, code = _geometry(A, K)
        code[bad] = IKCode.INVALID_INPUT
        g2, g4, g6 = (gcs[..., k] for k in range(3))
        q, sing = _angles(G, np.sin(p), np.cos(p), g2, g4, g6, K)
    return _finish(q, code, sing, ref, K, check_limits)


def ik_batch_all(T: object, psi: object, seed: object = None, model: Pa10Model | None = None,
                 check_limits: bool = True) -> IKBatchResult:
    """All eight configurations for ``N`` poses.

    Returns:
        :class:`IKBatchResult` with ``q`` ``(N, 8, 7)`` and ``code`` ``(N, 8)``; axis 1 in SolveIK
        index order (:data:`pa10_kinematics.ik.ALL_CONFIGURATIONS`).
    """
    K, A, bad, p, _, ref = _check_inputs(T, psi, (1, 1, 1), seed, model)
    with np.errstate(invalid='ignore', divide='ignore'):
        G, code = _geometry(A, K)
        code[bad] = IKCode.INVALID_INPUT
        s, c = np.sin(p), np.cos(p)
        qs, sings = [], []
        for g2, g4, g6 in ALL_CONFIGURATIONS:
            q, sing = _angles(G, s, c, g2, g4, g6, K)
            qs.append(q)
            sings.append(sing)
    q = np.stack(qs, axis=1)
    sing = np.stack(sings, axis=1)
    codes = np.repeat(code[:, None], 8, axis=1)
    return _finish(q, codes, sing, None if ref is None else ref[:, None, :], K, check_limits)


def ik_path(T: object, psi: object, gc: object = (1, 1, 1), seed: object = None,
            model: Pa10Model | None = None) -> IKBatchResult:
    """IK along a path (poses in order) with a continuous joint trajectory.

    Joints whose range exceeds a full turn (E2, W2) follow the representative nearest the previous
    sample (``np.unwrap``), starting from the one nearest ``seed`` (or zero); only where that
    continuous branch would leave the joint range is it moved back inside by 2π (a jump that no
    within-limit trajectory avoids). Other arguments as :func:`ik_batch`.
    """
    K = _consts(model)
    res = ik_batch(T, psi, gc, None, model, check_limits=False)
    q, code = res.q.copy(), res.code.copy()
    ok = code == 0
    if ok.any():
        idx = np.where(ok, np.arange(len(ok)), 0)
        np.maximum.accumulate(idx, out=idx)  # forward fill failed rows for the unwrap
        first = int(np.argmax(ok))
        idx[:first] = first
        filled = q[idx]
        cont = np.unwrap(filled, axis=0)
        s0 = np.zeros(N_JOINTS) if seed is None else np.asarray(seed, dtype=float)
        if s0.shape != (N_JOINTS,) or not np.all(np.isfinite(s0)):
            raise IKError(IKCode.INVALID_INPUT, 'seed: expected 7 finite joint values')
        cont = cont + TWO_PI * np.round((s0 - cont[first]) / TWO_PI)
        lo, hi = np.array(K.lo), np.array(K.hi)
        # Shift the whole branch into range at its start if that is possible, then fix stragglers.
        start = _wrap(cont[first], None if seed is None else s0, K)
        cont = cont + (start - cont[first])
        inside = (cont >= lo) & (cont <= hi)
        cont = np.where(inside, cont, _wrap(cont, cont, K))
        q = np.where(ok[:, None], cont, np.nan)
        out = ((q < lo) | (q > hi)).any(axis=1) & ok
        code[out] = IKCode.JOINT_LIMITS
        q[out] = np.nan
    return IKBatchResult(q, code)


def max_joint_step(q: np.ndarray) -> float:
    """Largest absolute joint change between consecutive rows of ``(N, 7)`` [rad] (NaN rows skipped)."""
    q = np.asarray(q, dtype=float)
    d = np.abs(np.diff(q, axis=0))
    return float(np.nanmax(d)) if d.size and np.isfinite(d).any() else math.nan
