"""Force feedback of the teleop bridge (docs/phantom_omni.md, "Force feedback"), ROS-free.

The force for the device (omni_base, N) is a sum, then ramped, capped and kept under an RMS limit:

1. a workspace spring outside the box ``centre ± half`` (and, in rate and hybrid modes, outside the
   rate deadband or bubble), with damping of the outward velocity;
2. the PA10's tracking error ``−k_te · diag(1/scale) · R_alignᵀ (p_cmd − p_meas)``: the robot lags
   or stops (joint limit, singularity slow-down, collision) and the operator is pulled back toward it;
3. optional viscous damping ``−b · v``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pa10_teleop.mapping import box_excess


@dataclasses.dataclass(frozen=True)
class ForceParams:
    """Gains and limits (defaults: docs/phantom_omni.md).

    Attributes:
        boundary_stiffness: Workspace spring [N/m] (the device's recommended maximum is 500).
        boundary_damping: Damping of the outward velocity beyond the boundary [N·s/m].
        tracking_stiffness: Tracking-error spring [N/m] per metre of device-scaled error.
        damping: Viscous damping everywhere [N·s/m]; ``rate_damping`` in rate and hybrid modes.
        rate_damping: [N·s/m].
        cap: Largest force norm [N] (the device's peak is 3.3).
        rms_limit: Largest 1 s RMS [N] (the device's continuous force); above it the force is
            scaled down.
        ramp: Time to ramp the force in after engage [s].
    """

    boundary_stiffness: float = 100.0
    boundary_damping: float = 2.0
    tracking_stiffness: float = 50.0
    damping: float = 0.0
    rate_damping: float = 2.0
    cap: float = 2.0
    rms_limit: float = 0.88
    ramp: float = 0.5


def boundary_force(p: np.ndarray, v: np.ndarray, centre: np.ndarray, half: np.ndarray, k: float,
                   b: float) -> np.ndarray:
    """Spring back into the box ``centre ± half`` plus damping of the outward velocity (3,) [N]."""
    e = box_excess(p, centre, half)
    n = float(np.linalg.norm(e))
    if n == 0.0:
        return np.zeros(3)
    u = e / n
    return -k * e - b * max(float(v @ u), 0.0) * u


def tracking_force(p_cmd: np.ndarray, p_meas: np.ndarray, R_align: np.ndarray, scale: np.ndarray,
                   k: float) -> np.ndarray:
    """Pull toward the robot's measured position, mapped back to the device (3,) [N] (omni_base)."""
    return -k * (R_align.T @ (p_cmd - p_meas)) / scale


class ForceShaper:
    """Ramp, cap and 1 s RMS limit of the force stream (one call per published force)."""

    def __init__(self, p: ForceParams, rate: float) -> None:
        self.p = p
        self.n = max(1, int(round(rate)))
        self.sq = np.zeros(self.n)
        self.k = 0
        self.capped = 0

    def rms(self) -> float:
        """RMS of the last second of shaped forces [N]."""
        return math.sqrt(float(np.mean(self.sq)))

    def __call__(self, f: np.ndarray, ramp_fraction: float) -> np.ndarray:
        """Shape one force (3,) [N]; ``ramp_fraction`` ∈ [0, 1] (0 gives an exact zero)."""
        f = np.asarray(f, dtype=float) * min(1.0, max(0.0, ramp_fraction))
        n = float(np.linalg.norm(f))
        if n > self.p.cap:
            f = f * (self.p.cap / n)
            self.capped += 1
        # the RMS with this sample included must stay at the limit
        others = float(np.sum(self.sq)) - self.sq[self.k]
        s = float(f @ f)
        budget = self.p.rms_limit ** 2 * self.n - others
        if s > budget:
            f = f * math.sqrt(max(budget, 0.0) / s)
            s = float(f @ f)
        self.sq[self.k] = s
        self.k = (self.k + 1) % self.n
        return f
