"""Kinematic state of a configuration: flange pose, arm angle, configuration, Jacobian measures.

The ROS-free core of the ``kinematic_state`` topic (``pa10_msgs_py/msg/KinematicState``).
Frames: ``pa10_base_link``, ``pa10_flange``. Units: m, rad.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pa10_kinematics.errors import SingularityError
from pa10_kinematics.kinematics import (
    arm_angle,
    check_q,
    configuration_index,
    frames,
    global_configuration,
)
from pa10_kinematics.model import N_JOINTS, Pa10Model, default_model

#: Default thresholds of the ``near_*`` flags: |sin q4| [-], |sin q6| [-], wrist distance from S1 [m].
NEAR_ELBOW = 0.05
NEAR_WRIST = 0.05
NEAR_SHOULDER = 0.05


@dataclasses.dataclass(frozen=True)
class KinematicSummary:
    """Kinematic state of one configuration.

    Attributes:
        q: ``(7,)`` joint angles [rad].
        flange: ``(4, 4)`` pose of ``pa10_flange`` in ``pa10_base_link``.
        arm_angle: ψ [rad], NaN when undefined (``arm_angle_valid`` false).
        arm_angle_valid: ψ is defined (elbow not stretched, wrist off the S1 axis).
        configuration: SolveIK index 0..7 of (sign q2, sign q4, sign q6).
        jacobian: ``(6, 7)`` geometric flange Jacobian.
        singular_values: ``(6,)`` of the Jacobian, descending.
        manipulability: ``sqrt(det(J Jᵀ))``.
        condition_number: σ_max / σ_min (inf when σ_min = 0).
        near_elbow, near_wrist, near_shoulder: Which singular sets are near.
    """

    q: np.ndarray
    flange: np.ndarray
    arm_angle: float
    arm_angle_valid: bool
    configuration: int
    jacobian: np.ndarray
    singular_values: np.ndarray
    manipulability: float
    condition_number: float
    near_elbow: bool
    near_wrist: bool
    near_shoulder: bool


def kinematic_summary(q: object, model: Pa10Model | None = None, near_elbow: float = NEAR_ELBOW,
                      near_wrist: float = NEAR_WRIST, near_shoulder: float = NEAR_SHOULDER) -> KinematicSummary:
    """Compute the kinematic state of ``q``.

    Args:
        q: ``(7,)`` joint angles [rad].
        model: Robot model; default ``pa10_7c``.
        near_elbow: ``near_elbow`` is set when |sin q4| < this [-].
        near_wrist: ``near_wrist`` is set when |sin q6| < this [-].
        near_shoulder: ``near_shoulder`` is set when the wrist centre is closer than this to the
            S1 axis [m].

    Raises:
        InputError: bad ``q``.
    """
    m = model or default_model()
    qa = check_q(q)
    F = frames(qa, m)
    z = F[:7, :3, 2]
    r = F[8, :3, 3] - F[:7, :3, 3]
    J = np.empty((6, N_JOINTS))
    J[0] = z[:, 1] * r[:, 2] - z[:, 2] * r[:, 1]
    J[1] = z[:, 2] * r[:, 0] - z[:, 0] * r[:, 2]
    J[2] = z[:, 0] * r[:, 1] - z[:, 1] * r[:, 0]
    J[3:] = z.T
    sv = np.linalg.svd(J, compute_uv=False)
    p_w = m.d_se * F[2, :3, 2] + m.d_ew * F[4, :3, 2]
    try:
        psi, valid = arm_angle(qa, m), True
    except SingularityError:
        psi, valid = math.nan, False
    return KinematicSummary(
        q=qa, flange=F[8].copy(), arm_angle=psi, arm_angle_valid=valid,
        configuration=configuration_index(global_configuration(qa)),
        jacobian=J, singular_values=sv, manipulability=float(np.prod(sv)),
        condition_number=float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf,
        near_elbow=abs(math.sin(qa[3])) < near_elbow, near_wrist=abs(math.sin(qa[5])) < near_wrist,
        near_shoulder=math.hypot(p_w[0], p_w[1]) < near_shoulder,
    )
