"""Error measures of the experiments: pure functions over numpy arrays (no ROS).

Frames: points and rotations in ``pa10_base_link``. Units: m, rad, s (callers convert for the report).
"""

from __future__ import annotations

import numpy as np


def distance_to_line(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance [m] of points ``(N, 3)`` from the straight line through ``a`` and ``b`` ``(3,)``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    u = (b - a) / np.linalg.norm(b - a)
    d = np.asarray(p, dtype=float) - a
    return np.linalg.norm(d - np.outer(d @ u, u), axis=1)


def distance_to_circle(p: np.ndarray, centre: np.ndarray, radius: float, normal: np.ndarray) -> np.ndarray:
    """Distance [m] of points ``(N, 3)`` from a circle (``centre`` ``(3,)``, ``radius``, plane ``normal``).

    The distance is ``√(radial² + axial²)``: ``radial`` is the in-plane distance from the circle,
    ``axial`` the distance from the circle's plane.
    """
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    d = np.asarray(p, dtype=float) - np.asarray(centre, dtype=float)
    axial = d @ n
    radial = np.linalg.norm(d - np.outer(axial, n), axis=1) - radius
    return np.hypot(radial, axial)


def rotation_angle(R: np.ndarray, R_ref: np.ndarray) -> np.ndarray:
    """Angle [rad] of the rotation between each ``R`` ``(N, 3, 3)`` and ``R_ref`` ``(3, 3)`` or ``(N, 3, 3)``."""
    M = np.einsum('...ji,...jk->...ik', np.broadcast_to(R_ref, np.shape(R)), R)
    return np.arccos(np.clip((np.trace(M, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0))


def rms(x: np.ndarray) -> float:
    """Root mean square of ``x`` (0 for an empty array)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def peak(x: np.ndarray) -> float:
    """Largest absolute value of ``x`` (0 for an empty array)."""
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else 0.0


def quantiles(x: np.ndarray) -> dict[str, float]:
    """``{'median', 'p99', 'max'}`` of ``x`` (NaN for an empty array)."""
    x = np.asarray(x, dtype=float)
    if not x.size:
        return {'median': float('nan'), 'p99': float('nan'), 'max': float('nan')}
    return {'median': float(np.median(x)), 'p99': float(np.percentile(x, 99)), 'max': float(np.max(x))}


def zyz_angles(R: np.ndarray) -> np.ndarray:
    """ZYZ Euler angles ``(N, 3)`` [rad] (φ, θ, ψ with ``R = Rz(φ) Ry(θ) Rz(ψ)``), θ in [0, π].

    The thesis compared the Omni's and the PA10's orientations in these angles; they are singular at
    θ = 0 and θ = π (tool straight up or down), where φ and ψ are split arbitrarily (here ψ = 0).
    """
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    theta = np.arctan2(np.hypot(R[:, 0, 2], R[:, 1, 2]), R[:, 2, 2])
    phi = np.arctan2(R[:, 1, 2], R[:, 0, 2])
    psi = np.arctan2(R[:, 2, 1], -R[:, 2, 0])
    degenerate = np.hypot(R[:, 0, 2], R[:, 1, 2]) < 1e-9
    phi = np.where(degenerate, np.arctan2(R[:, 1, 0], R[:, 0, 0]), phi)
    psi = np.where(degenerate, 0.0, psi)
    return np.column_stack([phi, theta, psi])


def time_lag(t: np.ndarray, x: np.ndarray, t_ref: np.ndarray, x_ref: np.ndarray,
             lags: np.ndarray) -> tuple[float, float]:
    """The lag [s] among ``lags`` that best explains ``x(t)`` as ``x_ref(t − lag)``, and its RMS error.

    ``x`` ``(N, k)`` at times ``t`` ``(N,)``; ``x_ref`` ``(M, k)`` at increasing times ``t_ref`` ``(M,)``
    (linearly interpolated, held at its ends).
    """
    x, x_ref = np.atleast_2d(np.asarray(x, dtype=float).T).T, np.atleast_2d(np.asarray(x_ref, dtype=float).T).T
    best = (float('nan'), float('inf'))
    for lag in lags:
        ref = np.column_stack([np.interp(t - lag, t_ref, x_ref[:, j]) for j in range(x_ref.shape[1])])
        e = rms(np.linalg.norm(x - ref, axis=1))
        if e < best[1]:
            best = (float(lag), e)
    return best
