"""Velocity-level servoing of the PA10 with the arm angle as a null-space channel (ROS-free core).

One :meth:`Servo.step` per servo cycle turns the latest command (a Cartesian twist, a joint jog, a
pose target, an arm-angle rate) into the next commanded joint state (position, velocity,
acceleration) for the driver's velocity interface. The node (:mod:`pa10_kinematics.nodes.servo`)
only stores incoming messages, calls :meth:`Servo.step` from its loop and publishes the result.

Per cycle, in ``normal`` mode:

1. **Kinematics at the commanded state** (integrate from the commanded state, not the noisy
   measurement): flange pose, Jacobian ``J`` (6×7), arm angle ψ and ``J_ψ = ∂ψ/∂q`` (1×7) from one
   pass over the DH chain (:mod:`pa10_kinematics.servo_kinematics`). The measured state initialises
   the commanded state, resynchronises it when they part by more than ``resync_tolerance``, and
   feeds a joint-space tracking term (``tracking_gain``) computed against the commanded state *at the
   measurement's stamp*, so the driver's arm follows the commanded state whatever the timing of the
   command stream.
2. **Anti-drift**: a Cartesian motion keeps two poses, both starting at the pose where the motion
   started: the *commanded path* (integrated from the raw twists) and the *reference* (integrated
   from the twist after a jerk-limited ruckig ramp, ``cartesian_*`` limits, whose target is the
   command plus ``path_catch_up_gain`` × (path − reference)). The task twist is the ramped twist
   plus ``position_gain · e_p`` and ``orientation_gain · e_o``, the pose error of the commanded state
   against the reference. A start lags smoothly and catches up along the path, a stop ends exactly
   on the commanded end point and holds it, a pure rotation does not move the flange point.
3. **Damped least squares** (:func:`dls_velocity`; the cycle itself takes one 6×6 solve with
   σ_min and σ_max warm-started from the previous cycle, :meth:`Servo._dls_warm`, and the
   eigendecomposition ``J Jᵀ = V Λ Vᵀ`` only where damping or deceleration depend on them):
   ``q̇₁ = Jᵀ (J Jᵀ + λ² I)⁻¹ v``, with ``λ² = λ_max² (1 − (σ_min/ε)²)`` below ``σ_min < ε`` and 0
   elsewhere (Maciejewski & Klein 1988, Chiaverini 1997): exact pseudo-inverse away from
   singularities, bounded joint speeds near them.
4. **Arm angle in the null space**: ``q̇ = q̇₁ + c w`` with ``w = (I − J⁺J) J_ψᵀ`` and
   ``c = (ψ̇_d − J_ψ q̇₁) / (J_ψ w)``, where ``ψ̇_d = ψ̇_cmd + arm_angle_gain · (ψ_ref − ψ)``; ψ_ref is
   ψ at the start of the motion, advanced by a commanded (jerk-limited) arm-angle rate. ``w`` is the
   self-motion direction (the 7-joint arm has a one-dimensional null space), so the flange is not
   disturbed. The hold is the lower-priority task: where it would need more than a joint's speed
   limit it yields first (ψ drifts for a while) before the flange is slowed.
5. **Singularity deceleration** from two condition numbers *along the commanded motion*
   ``κ_v = σ_max |A⁺ v| / |v|`` (it equals ``κ = σ_max / σ_min`` of ``A`` for a motion along the
   weakest direction, and is smaller for motions that do not excite it; MoveIt Servo uses κ itself
   and so locks up also for motions parallel to a singular boundary):

   * of the **wrist centre's position task** (``A = J_w``, 3×4, joints 1-4, m/rad): it loses rank
     only at the stretched or folded elbow, the singularity no self-motion avoids (the elbow angle
     is fixed by the wrist distance); thresholds ``elbow_singularity_lower/hard``;
   * of the **task the servo executes**: ``A = J``, or with the arm angle held ``A = [J; J_ψ]``
     (7×7; it adds the singularities the held ψ creates, e.g. the wrist alignment of a fixed-ψ arm
     where the self-motion is all wrist spin); thresholds ``singularity_lower/hard``, times
     ``held_arm_angle_singularity_multiplier`` with the arm angle held. κ of J alone is not a
     measure of danger for the redundant arm: on the E3 line at ψ = 0 it reaches 27 (σ_min 0.07)
     while the joints need 4 % of their speed.

   Scale 1 below the lower threshold, linear down to 0 at the hard one when approaching (below
   ``HALT_SCALE`` it halts); when the command leads away from the singularity (the binding measure
   is smaller at a probe state ahead along the motion), both thresholds are multiplied by
   ``leaving_singularity_multiplier`` (faster exit). While decelerated or damped the reference
   follows the arm, so no error builds up that would later push into the singularity.
6. **Joint limits**: within ``joint_limit_slowdown`` of the stop point (``joint_limit_margins`` inside
   each limit) a joint may approach only at a speed that falls linearly to zero, never faster than it
   can brake, and near the stop point exponentially; the whole joint velocity is scaled uniformly,
   so the Cartesian direction is kept. Then velocity limits (``velocity_limit_scale`` × model limits),
   also uniform.
7. **Jerk-limited smoothing of the joint command** with ruckig (state-to-state velocity interface,
   per-joint velocity, acceleration and jerk limits from the model): a target velocity that the
   joint state can reach within its acceleration and jerk limits in one cycle is taken as it is
   (the Cartesian ramp keeps smooth commands there); otherwise (joint jogs, stops of a jog, pauses,
   resynchronisation, limits) ruckig brings the commanded joint state to it.

``thesis`` mode is the thesis's open-loop ``q̇ = Jᵀ (J Jᵀ)⁻¹ v``, at the measured state when one is
given, integrated without smoothing, limits or feedback: the comparison baseline of experiment E3.

Frames: twists and poses in ``pa10_base_link`` unless a twist says ``pa10_flange`` (then rotated into
the base by the commanded flange orientation). Units: m, rad, s. No rclpy here.
"""

from __future__ import annotations

import bisect
import dataclasses
import enum
import math
from collections.abc import Sequence
from operator import add as _add
from operator import ge as _ge
from operator import le as _le
from operator import mul as _mul
from operator import sub as _sub
from operator import truediv as _truediv

import numpy as np
from ruckig import ControlInterface, InputParameter, OutputParameter, Ruckig, RuckigError, Synchronization

from pa10_kinematics.errors import InputError
from pa10_kinematics.model import N_JOINTS, Pa10Model, default_model
from pa10_kinematics.servo_kinematics import ServoKinematics, servo_kinematics

__all__ = [
    'CommandKind', 'ServoCode', 'ServoCommand', 'ServoOutput', 'ServoParams', 'Servo', 'thesis_velocity',
    'dls_velocity',
]


class ServoCode(enum.IntEnum):
    """Status of a servo cycle; the values equal the ``ServoStatus.msg`` constants."""

    OK = 0
    DECELERATE_FOR_SINGULARITY = 1
    HALT_FOR_SINGULARITY = 2
    LEAVING_SINGULARITY = 3
    JOINT_LIMIT = 4
    COMMAND_TIMEOUT = 5
    PAUSED = 6
    INVALID_COMMAND = 7
    IDLE = 8
    NO_JOINT_STATE = 9


class CommandKind(enum.Enum):
    """Which input drives the motion."""

    NONE = ''
    TWIST = 'twist'
    JOINT_JOG = 'joint_jog'
    POSE = 'pose'
    ARM_ANGLE_RATE = 'arm_angle_rate'


#: Cycles of commanded state kept to compare delayed measurements with (0.2 s at 500 Hz).
HISTORY_LENGTH = 100

#: A commanded joint speed below this counts as standing still [rad/s].
MOVING_THRESHOLD = 1e-6

#: σ_max of the cycle's warm start takes one power-iteration step every this many cycles.
POWER_STEP_CYCLES = 2

#: A singularity deceleration scale below this halts [-].
HALT_SCALE = 0.01

#: Frames a twist may be expressed in.
TWIST_FRAMES = ('pa10_base_link', 'pa10_flange')


@dataclasses.dataclass
class ServoCommand:
    """The latest command, as the node stored it.

    Attributes:
        kind: The input that drives the motion.
        stamp: Time of the command [s], on the clock the caller passes to :meth:`Servo.step` as
            ``now``; a command older than ``incoming_command_timeout`` brings a smooth halt.
        twist: ``(6,)`` ``[vx, vy, vz, wx, wy, wz]`` [m/s, rad/s] of the flange (``TWIST``).
        frame: Frame of ``twist``: ``pa10_base_link`` or ``pa10_flange``.
        joint_velocity: ``(7,)`` joint velocities [rad/s] (``JOINT_JOG``; unnamed joints 0).
        pose: ``(4, 4)`` flange target in ``pa10_base_link`` (``POSE``).
        arm_angle_rate: Commanded ψ̇ [rad/s], combined with any Cartesian command (or alone).
        arm_angle_rate_stamp: Time of ``arm_angle_rate`` [s] (it times out separately).
    """

    kind: CommandKind = CommandKind.NONE
    stamp: float = -math.inf
    twist: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(6))
    frame: str = 'pa10_base_link'
    joint_velocity: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(N_JOINTS))
    pose: np.ndarray | None = None
    arm_angle_rate: float = 0.0
    arm_angle_rate_stamp: float = -math.inf

    def validate(self) -> None:
        """Raise :class:`~pa10_kinematics.errors.InputError` for a malformed command."""
        if self.kind is not CommandKind.NONE and not math.isfinite(self.stamp):
            raise InputError(f'stamp must be finite, got {self.stamp!r}')
        if self.frame not in TWIST_FRAMES:
            raise InputError(f'unknown twist frame {self.frame!r}; expected one of {list(TWIST_FRAMES)}')
        tw = self.twist if isinstance(self.twist, np.ndarray) else np.asarray(self.twist, dtype=float)
        # A sum is finite only if every element is (a Python sum over the list: cheaper than numpy's
        # for 6 or 7 values, and the same left-to-right order).
        if tw.shape != (6,) or not math.isfinite(sum(tw.tolist())):
            raise InputError(f'twist: expected 6 finite values, got {np.asarray(tw).tolist()}')
        jv = self.joint_velocity
        if not isinstance(jv, np.ndarray):
            jv = np.asarray(jv, dtype=float)
        if jv.shape != (N_JOINTS,) or not math.isfinite(sum(jv.tolist())):
            raise InputError(f'joint_velocity: expected {N_JOINTS} finite values, got {jv.tolist()}')
        if not math.isfinite(self.arm_angle_rate):
            raise InputError(f'arm_angle_rate must be finite, got {self.arm_angle_rate!r}')
        if self.kind is CommandKind.POSE:
            if self.pose is None:
                raise InputError('pose command without a pose')
            T = np.asarray(self.pose, dtype=float)
            if T.shape != (4, 4) or not math.isfinite(float(T.sum())):
                raise InputError('pose: expected a finite 4x4 transform')
            R = T[:3, :3]
            if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
                raise InputError('pose: rotation part is not a proper rotation')


@dataclasses.dataclass
class ServoParams:
    """Tuning of the servo; every default is documented here and in the node's parameter schema.

    Attributes:
        mode: ``'normal'`` or ``'thesis'`` (open-loop ``Jᵀ(JJᵀ)⁻¹ v``, for comparison).
        incoming_command_timeout: Age [s] after which a command counts as stale (smooth halt).
        max_linear_speed, max_angular_speed: Clip of the commanded twist [m/s, rad/s].
        position_gain, orientation_gain: Anti-drift feedback on the pose error [1/s].
        max_reference_error: A pose error above this [m] restarts the reference at the current pose
            (e.g. after a joint limit blocked the motion).
        arm_angle_gain: Feedback on the arm-angle error [1/s] (0 switches the hold off).
        hold_arm_angle: Use the null space to hold / steer ψ (otherwise minimum-norm, like the thesis).
        damping_threshold: ε: damping starts below this smallest singular value of J [m or rad].
        max_damping: λ_max, the damping at σ_min = 0 [m or rad].
        arm_angle_damping: λ_ψ² regularising ``c`` where ψ is barely controllable [-].
        singularity_lower, singularity_hard: Thresholds of κ_v of the executed task: decelerate from
            the lower, halt at the hard one [-] (MoveIt Servo's defaults 17 and 30).
        leaving_singularity_multiplier: Both thresholds are multiplied by this when the motion leads
            away from the singularity [-].
        singularity_probe_time: The probe state ahead is ``q + q̇ · this`` [s].
        joint_limit_margins: ``(7,)`` stop distance inside each position limit [rad].
        joint_limit_slowdown: ``(7,)`` width of the zone before the stop point in which the approach
            speed falls linearly to zero [rad].
        velocity_limit_scale: Fraction of the model's velocity limits the servo commands [-].
        acceleration_limit_scale, jerk_limit_scale: Fractions of the model's limits for ruckig [-].
        cartesian_linear_acceleration, cartesian_linear_jerk: Limits per axis of the jerk-limited
            ramp (ruckig) that the commanded twist passes before the reference integrates it
            [m/s², m/s³]; the angular ones [rad/s², rad/s³]. Starts and stops of a twist stream then
            follow a straight, smooth profile and the joint-level smoothing rarely has to intervene.
        path_catch_up_gain: Rate [1/s] at which the smoothed reference catches up with the commanded
            path (the pose integrated from the raw twist) that its ramps left behind.
        max_arm_angle_rate, arm_angle_acceleration, arm_angle_jerk: Clip and jerk-limited ramp of
            the commanded arm-angle rate [rad/s, rad/s², rad/s³].
        pose_linear_tolerance, pose_angular_tolerance: A pose target counts as reached within these
            [m, rad] (motion stops).
        pose_gain: Proportional gain of pose tracking [1/s] (speed clipped to the max speeds).
        resync_tolerance: Largest |q_measured − q_commanded| [rad] before the commanded state is
            reset to the measurement.
        tracking_gain: Joint-space feedback [1/s] on the arm's tracking error, the commanded state at
            the measurement's stamp minus the measurement (so the measurement delay does not bias it),
            added to the output velocity in ``normal`` mode: the arm follows the commanded state
            whatever the timing of the command stream (0 switches it off).
        arm_angle_rate_timeout: Age [s] after which a commanded arm-angle rate counts as zero.
        held_arm_angle_singularity_multiplier: With the arm angle held, ``singularity_lower/hard``
            apply to κ_v of ``[J; J_ψ]`` times this [-] (module doc, step 5). 2.2 (37/66): the E3
            circle at ψ = 30° reaches 32 and runs undisturbed; at ψ = 0 (the fixed-ψ wrist
            alignment, 208 on the IK path) the servo halts before the held ψ would need the wrist
            beyond its acceleration limit.
        elbow_singularity_lower, elbow_singularity_hard: Thresholds of κ_v of the wrist centre's
            position task (the stretched/folded elbow): decelerate from the lower, halt at the hard
            one [-].
    """

    mode: str = 'normal'
    incoming_command_timeout: float = 0.1
    max_linear_speed: float = 0.25
    max_angular_speed: float = 1.0
    position_gain: float = 10.0
    orientation_gain: float = 10.0
    max_reference_error: float = 0.02
    arm_angle_gain: float = 10.0
    hold_arm_angle: bool = True
    damping_threshold: float = 0.02
    max_damping: float = 0.02
    arm_angle_damping: float = 1e-6
    singularity_lower: float = 17.0
    singularity_hard: float = 30.0
    leaving_singularity_multiplier: float = 1.5
    singularity_probe_time: float = 0.05
    joint_limit_margins: Sequence[float] = (0.02,) * N_JOINTS
    joint_limit_slowdown: Sequence[float] = (0.1,) * N_JOINTS
    velocity_limit_scale: float = 1.0
    acceleration_limit_scale: float = 1.0
    jerk_limit_scale: float = 1.0
    cartesian_linear_acceleration: float = 0.7
    cartesian_linear_jerk: float = 7.0
    cartesian_angular_acceleration: float = 1.0
    cartesian_angular_jerk: float = 10.0
    path_catch_up_gain: float = 4.0
    max_arm_angle_rate: float = 1.0
    arm_angle_acceleration: float = 1.0
    arm_angle_jerk: float = 10.0
    pose_linear_tolerance: float = 2e-4
    pose_angular_tolerance: float = 2e-3
    pose_gain: float = 5.0
    resync_tolerance: float = 0.02
    tracking_gain: float = 10.0
    arm_angle_rate_timeout: float = 0.1
    held_arm_angle_singularity_multiplier: float = 2.2
    elbow_singularity_lower: float = 8.0
    elbow_singularity_hard: float = 15.0

    def validate(self) -> None:
        """Raise ``ValueError`` for an inconsistent parameter set."""
        if self.mode not in ('normal', 'thesis'):
            raise InputError(f'mode must be normal or thesis, got {self.mode!r}')
        if not 1.0 <= self.singularity_lower < self.singularity_hard:
            raise InputError('need 1 <= singularity_lower < singularity_hard')
        if not 1.0 <= self.elbow_singularity_lower < self.elbow_singularity_hard:
            raise InputError('need 1 <= elbow_singularity_lower < elbow_singularity_hard')
        if not self.held_arm_angle_singularity_multiplier >= 1.0:
            raise InputError('held_arm_angle_singularity_multiplier must be >= 1')
        for name in ('joint_limit_margins', 'joint_limit_slowdown'):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (N_JOINTS,) or np.any(v < 0) or not np.all(np.isfinite(v)):
                raise InputError(f'{name}: expected {N_JOINTS} finite values >= 0')
        for name in ('velocity_limit_scale', 'acceleration_limit_scale', 'jerk_limit_scale'):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise InputError(f'{name} must be in (0, 1]')


@dataclasses.dataclass
class ServoOutput:
    """Result of one cycle.

    Attributes:
        position: ``(7,)`` commanded joint angles for ``now + dt`` [rad] (one nominal cycle after the
            cycle's time, whatever its measured duration: a late cycle catches up).
        velocity: ``(7,)`` joint velocity to command for this cycle [rad/s] (the mean over the cycle,
            consistent with ``position``).
        acceleration: ``(7,)`` commanded joint acceleration [rad/s²].
        code: The cycle's :class:`ServoCode`.
        message: Human-readable status.
        active_input: Which input drove the cycle (``CommandKind`` value).
        condition_number: κ of J at the commanded state [-].
        arm_angle: ψ of the commanded state [rad] (nan where undefined).
        arm_angle_target: ψ being held or steered to [rad] (nan when none).
        velocity_scale: Product of the singularity, joint-limit and speed-limit scales (0..1).
        position_error, orientation_error: Pose error against the reference (or pose target) [m, rad].
        moving: The commanded joint velocity is not zero (the node keeps publishing while true).
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    code: ServoCode
    message: str
    active_input: str
    condition_number: float
    arm_angle: float
    arm_angle_target: float
    velocity_scale: float
    position_error: float
    orientation_error: float
    moving: bool


# --- small linear algebra ----------------------------------------------------------------------

try:  # the LAPACK gufunc behind numpy.linalg.eigh, without its ~10 µs of argument checks
    from numpy.linalg import _umath_linalg as _ul

    def _eigh(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _ul.eigh_lo(M, signature='d->dd')

    def _eigvalsh(M: np.ndarray) -> np.ndarray:
        return _ul.eigvalsh_lo(M, signature='d->d')

    def _solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:
        return _ul.solve(A, B, signature='dd->d')
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _eigh, _eigvalsh, _solve = np.linalg.eigh, np.linalg.eigvalsh, np.linalg.solve

#: Identity (6, 6), for the damped system.
_EYE6 = np.eye(6)

def thesis_velocity(J: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The thesis's minimum-norm joint velocity ``Jᵀ (J Jᵀ)⁻¹ v`` [rad/s] for a ``(6,)`` twist."""
    return J.T @ np.linalg.solve(J @ J.T, v)


def dls_velocity(J: np.ndarray, v: np.ndarray, damping_threshold: float, max_damping: float,
                 J_psi: np.ndarray | None = None, psi_rate: float = 0.0,
                 arm_angle_damping: float = 1e-6,
                 null_part: np.ndarray | None = None) -> tuple[np.ndarray, float, float, float, float]:
    """Damped least squares with the arm angle in the null space (module doc, steps 3-4).

    Args:
        J: ``(6, 7)`` geometric Jacobian.
        v: ``(6,)`` task twist [m/s, rad/s], base frame.
        damping_threshold: ε [m or rad]; max_damping: λ_max.
        J_psi: ``(7,)`` arm-angle Jacobian, or ``None`` for the minimum-norm solution.
        psi_rate: Desired ψ̇ [rad/s].
        arm_angle_damping: λ_ψ² of the null-space coefficient.
        null_part: ``(7,)`` array that receives the null-space (arm-angle) part of ``q̇``, if given.

    Returns:
        ``(q̇ (7,), σ_min, σ_max, λ², κ_v)``: κ_v is the condition number along the task direction,
        ``σ_max |J⁺ v| / |v|`` (between 1 and κ; κ when ``v`` points along the weakest direction;
        1 for ``v = 0``).
    """
    qd, null, s_min, s_max, lam2, kappa_v = _dls(J, v, damping_threshold, max_damping, J_psi, psi_rate,
                                                 arm_angle_damping)
    if null_part is not None and J_psi is not None:
        null_part[:] = null
    return np.array(qd), s_min, s_max, lam2, kappa_v


def _dls(J: np.ndarray, v: np.ndarray | Sequence[float], damping_threshold: float, max_damping: float,
         J_psi: np.ndarray | None, psi_rate: float, arm_angle_damping: float,
         dirs: list | None = None, keep: list | None = None) -> tuple[list[float], list[float], float, float, float,
                                                                     float]:
    """:func:`dls_velocity` with lists: ``(q̇, null-space part, σ_min, σ_max, λ², κ_v)``.

    ``dirs``, if given, receives ``[u_min, u_max]``: the left singular vectors (6 floats each) of
    the smallest and the largest singular value (the warm start of :meth:`Servo._dls_warm`);
    ``keep``, if given, receives what :func:`_with_null_space` keeps, and ``vᵀ (J Jᵀ)⁻¹ v``.
    """
    # One eigendecomposition, then few, larger numpy products; the 6- and 7-vectors in floats.
    lam, V = _eigh(J @ J.T)
    if dirs is not None:
        Vt = V.T
        dirs[:] = [Vt[0].tolist(), Vt[-1].tolist()]
    lamL = lam.tolist()
    l_min, l_max = lamL[0], lamL[-1]
    s_min = math.sqrt(l_min if l_min > 0.0 else 0.0)
    s_max = math.sqrt(l_max if l_max > 0.0 else 0.0)
    lam2 = 0.0
    if s_min < damping_threshold:
        lam2 = max_damping * max_damping * (1.0 - (s_min / damping_threshold) ** 2)
    inv = [1.0 / max(x + lam2, 1e-300) for x in lamL]
    vL = v.tolist() if isinstance(v, np.ndarray) else [float(x) for x in v]
    aL = (vL @ V).tolist()
    vv = sum([x * x for x in vL])
    kappa_v = 1.0
    vav = 0.0
    if vv > 0.0:
        vav = sum([x * x / max(y, 1e-300) for x, y in zip(aL, lamL)])
        t = l_max * vav / vv
        kappa_v = math.sqrt(t if t > 1.0 else 1.0)
    if J_psi is None:
        qd = ((V @ np.array([x * y for x, y in zip(inv, aL)])) @ J).tolist()
        return qd, [0.0] * len(qd), s_min, s_max, lam2, kappa_v
    bL = ((J @ J_psi) @ V).tolist()
    C = np.array(([x * y for x, y in zip(inv, aL)], [x * y for x, y in zip(inv, bL)]))
    qdL, ywL = ((C @ V.T) @ J).tolist()
    qd, null = _with_null_space(qdL, ywL, J_psi, psi_rate, arm_angle_damping, keep)
    if keep is not None:
        keep.append(vav)
    return qd, null, s_min, s_max, lam2, kappa_v


def _with_null_space(qdL: list[float], ywL: list[float], J_psi: np.ndarray, psi_rate: float,
                     arm_angle_damping: float, keep: list | None = None) -> tuple[list[float], list[float]]:
    """Add the arm-angle term to ``q̇₁`` (module doc, step 4); ``ywL`` is ``J⁺ J J_ψᵀ``.

    Returns ``(q̇, null-space part)``. ``keep``, if given, receives ``[w, J_ψ w, J_ψ q̇₁]`` (the
    self-motion direction and what a change of the arm-angle rate needs).
    """
    jpL = J_psi.tolist()
    w = list(map(_sub, jpL, ywL))
    m = sum(map(_mul, jpL, w))
    jq = sum(map(_mul, jpL, qdL))
    c = (psi_rate - jq) * m / (m * m + arm_angle_damping)
    cw = [c * x for x in w]
    if keep is not None:
        keep[:] = [w, m, jq]
    return list(map(_add, qdL, cw)), cw


def _wrist_condition(J_w: Sequence[Sequence[float]], a: Sequence[float], d_wf: float,
                     v: Sequence[float]) -> tuple[float, float]:
    """Condition number of the wrist centre's position task, overall and along the commanded twist.

    The wrist centre (shoulder-relative ``e + d_ew z4``) moves with joints 1-4 only, and its
    distance from the shoulder fixes the elbow angle whatever the arm angle: its Jacobian ``J_w``
    (3×4, m/rad; ``J_P + [d_wf a]× J_O`` of the flange Jacobian) loses rank only at the stretched
    or folded elbow, the singularity of the position task that no self-motion avoids
    (pa10_model.md section 5). The wrist singularities of a held arm angle are not in it (the
    self-motion can leave those).

    Args:
        J_w: The wrist centre's Jacobian, 3 rows of 4 (:class:`ServoKinematics` ``J_w``).
        a: ``(3,)`` flange approach vector (z axis); d_wf: wrist→flange [m].
        v: ``(6,)`` twist of the flange [m/s, rad/s].

    Returns:
        ``(κ_w, κ_w,v)``, with ``κ_w,v = σ_max |J_w⁺ v_w| / |v_w|`` (1 for ``v_w = 0``) and
        ``v_w = v + (d_wf a) × ω`` the wrist centre's velocity; ``inf`` where ``J_w`` loses rank.
    """
    (x0, x1, x2, x3), (y0, y1, y2, y3), (z0, z1, z2, z3) = J_w
    cx, cy, cz = d_wf * a[0], d_wf * a[1], d_wf * a[2]
    a00 = x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3
    a11 = y0 * y0 + y1 * y1 + y2 * y2 + y3 * y3
    a22 = z0 * z0 + z1 * z1 + z2 * z2 + z3 * z3
    a01 = x0 * y0 + x1 * y1 + x2 * y2 + x3 * y3
    a02 = x0 * z0 + x1 * z1 + x2 * z2 + x3 * z3
    a12 = y0 * z0 + y1 * z1 + y2 * z2 + y3 * z3
    # Eigenvalues of the symmetric 3×3 J_w J_wᵀ in closed form (trigonometric method).
    qm = (a00 + a11 + a22) / 3.0
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    b00, b11, b22 = a00 - qm, a11 - qm, a22 - qm
    pp = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1) / 6.0)
    if pp <= 1e-15 * max(qm, 1e-300):
        l_max = l_min = qm
    else:
        det_b = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
                 + a02 * (a01 * a12 - b11 * a02)) / (pp * pp * pp)
        phi = math.acos(min(1.0, max(-1.0, 0.5 * det_b))) / 3.0
        l_max = qm + 2.0 * pp * math.cos(phi)
        l_min = qm + 2.0 * pp * math.cos(phi + 2.0 * math.pi / 3.0)
    if l_min <= 0.0:
        return math.inf, math.inf
    kappa = math.sqrt(l_max / l_min)
    w0, w1, w2 = v[3], v[4], v[5]
    v0, v1, v2 = v[0] + cy * w2 - cz * w1, v[1] + cz * w0 - cx * w2, v[2] + cx * w1 - cy * w0
    vv = v0 * v0 + v1 * v1 + v2 * v2
    if vv <= 0.0:
        return kappa, 1.0
    # v_wᵀ (J_w J_wᵀ)⁻¹ v_w through the adjugate.
    c00, c11, c22 = a11 * a22 - a12 * a12, a00 * a22 - a02 * a02, a00 * a11 - a01 * a01
    c01, c02, c12 = a02 * a12 - a01 * a22, a01 * a12 - a02 * a11, a01 * a02 - a00 * a12
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det <= 0.0:
        return math.inf, math.inf
    vav = (v0 * (c00 * v0 + c01 * v1 + c02 * v2) + v1 * (c01 * v0 + c11 * v1 + c12 * v2)
           + v2 * (c02 * v0 + c12 * v1 + c22 * v2)) / det
    return kappa, math.sqrt(max(l_max * vav / vv, 1.0))


def _condition(J: np.ndarray) -> float:
    lam = _eigvalsh(J @ J.T)
    return math.sqrt(max(float(lam[-1]), 0.0) / max(float(lam[0]), 1e-300))


def _rotation_error(Rd: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Angle-axis vector [rad] (base frame) that rotates ``R`` onto ``Rd``."""
    return np.array(_rotation_error_l(Rd, R))


def _rotation_error_l(Rd: np.ndarray, R: np.ndarray) -> list[float]:
    """:func:`_rotation_error` as a list, in floats (``Re = Rd Rᵀ`` written out)."""
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = Rd.tolist()
    (d0, d1, d2), (e0, e1, e2), (f0, f1, f2) = R.tolist()
    vx = (c0 * e0 + c1 * e1 + c2 * e2) - (b0 * f0 + b1 * f1 + b2 * f2)
    vy = (a0 * f0 + a1 * f1 + a2 * f2) - (c0 * d0 + c1 * d1 + c2 * d2)
    vz = (b0 * d0 + b1 * d1 + b2 * d2) - (a0 * e0 + a1 * e1 + a2 * e2)
    tr = (a0 * d0 + a1 * d1 + a2 * d2) + (b0 * e0 + b1 * e1 + b2 * e2) + (c0 * f0 + c1 * f1 + c2 * f2)
    cos_t = max(-1.0, min(1.0, (tr - 1.0) * 0.5))
    theta = math.acos(cos_t)
    if theta < 1e-6:
        return [0.5 * vx, 0.5 * vy, 0.5 * vz]
    if math.pi - theta < 1e-4:
        from pa10_kinematics.kinematics import rotation_error

        return np.asarray(rotation_error(Rd, R), dtype=float).tolist()
    f = theta / (2.0 * math.sin(theta))
    return [f * vx, f * vy, f * vz]


def _exp_so3(w: np.ndarray | Sequence[float]) -> np.ndarray:
    """Rotation matrix of the rotation vector ``w`` [rad] (Rodrigues), written out in floats."""
    w0, w1, w2 = w.tolist() if isinstance(w, np.ndarray) else w
    th = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if th < 1e-12:
        return np.eye(3)
    k0, k1, k2 = w0 / th, w1 / th, w2 / th
    s, c = math.sin(th), 1.0 - math.cos(th)
    k01, k02, k12 = c * (k0 * k1), c * (k0 * k2), c * (k1 * k2)
    s0, s1, s2 = s * k0, s * k1, s * k2
    return np.array(((1.0 - c * (k1 * k1 + k2 * k2), k01 - s2, k02 + s1),
                     (k01 + s2, 1.0 - c * (k0 * k0 + k2 * k2), k12 - s0),
                     (k02 - s1, k12 + s0, 1.0 - c * (k0 * k0 + k1 * k1))))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def future_stamp_error(stamp: float, now: float, timeout: float) -> str:
    """Why a command stamped ``stamp`` is refused at ``now``, or '' when it is not from the future.

    A stamp more than ``timeout`` ahead (another clock, or this one stepped back) would never age
    past the command timeout, so a stream that stopped would never halt.
    """
    ahead = stamp - now
    return f'stamp {ahead:.3f} s in the future (the sender\'s clock differs from this one)' if ahead > timeout else ''


#: The smallest fraction of a joint-velocity change that :class:`Servo` takes as a uniformly scaled
#: step instead of handing the change to ruckig (joint by joint, time-optimal, but not along the task).
UNIFORM_STEP_MIN = 0.5


def _step_fraction(accel: Sequence[float], accel_prev: Sequence[float], a_max: Sequence[float],
                   jerk_step: Sequence[float]) -> float:
    """Largest ``α ≤ 1`` with ``|α a_i| ≤ a_max_i`` and ``|α a_i − a_prev_i| ≤ jerk_step_i`` for all joints.

    ``accel`` is the mean acceleration a full step would take, ``accel_prev`` the previous cycle's,
    ``jerk_step`` the jerk limits times the cycles' spacing. Returns 0 when no ``α ≥ 0`` satisfies
    them (the previous acceleration itself is out of reach of zero change).
    """
    lo, hi = 0.0, 1.0
    for a, ap, am, js in zip(accel, accel_prev, a_max, jerk_step):
        if not (math.isfinite(a) and math.isfinite(ap)):
            return 0.0
        if a == 0.0:
            if abs(ap) > js:
                return 0.0
            continue
        b1, b2 = (ap - js) / a, (ap + js) / a
        if b1 > b2:
            b1, b2 = b2, b1
        lo = max(lo, b1)
        hi = min(hi, b2, am / abs(a))
        if lo > hi:
            return 0.0
    return hi


# --- the servo ----------------------------------------------------------------------------------

class Servo:
    """The servo's state across cycles and its one step per cycle.

    Args:
        params: :class:`ServoParams` (validated).
        model: Robot model; default ``pa10_7c``.
        dt: Nominal cycle [s] (the ruckig cycle; :meth:`step` may pass the measured one).

    Raises:
        InputError: invalid parameters.
    """

    def __init__(self, params: ServoParams | None = None, model: Pa10Model | None = None,
                 dt: float = 0.002) -> None:
        self.params = params or ServoParams()
        self.params.validate()
        self.model = model or default_model()
        self.dt = float(dt)
        m = self.model
        self._q_min = np.asarray(m.q_min, dtype=float)
        self._q_max = np.asarray(m.q_max, dtype=float)
        self._otg = Ruckig(N_JOINTS, self.dt)
        self._inp = InputParameter(N_JOINTS)
        self._out = OutputParameter(N_JOINTS)
        self._inp.control_interface = ControlInterface.Velocity
        self._inp.synchronization = Synchronization.Phase
        self._inp.target_acceleration = [0.0] * N_JOINTS
        self._cotg = Ruckig(6, self.dt)
        self._cinp = InputParameter(6)
        self._cout = OutputParameter(6)
        self._cinp.control_interface = ControlInterface.Velocity
        self._cinp.synchronization = Synchronization.Phase
        self._cinp.target_acceleration = [0.0] * 6
        self._twist = [0.0] * 6
        self._twist_acc = [0.0] * 6
        self._aotg = Ruckig(1, self.dt)
        self._ainp = InputParameter(1)
        self._aout = OutputParameter(1)
        self._ainp.control_interface = ControlInterface.Velocity
        self._ainp.target_acceleration = [0.0]
        self._psi_rate = [0.0, 0.0]  # smoothed ψ̇ [rad/s] and its derivative [rad/s²]
        # Warm start of the singular values (_dls_warm): the previous cycle's weakest and strongest
        # directions of J Jᵀ, and the right-hand sides of its solve.
        self._sv_dirs: list | None = None
        self._rhs = np.zeros((3, 6))
        self._jerk_step: tuple[float, list[float]] = (0.0, [])  # (spacing, joint jerk limits × spacing)
        # The previous cycle's duration: consecutive mean accelerations are (h_prev + h) / 2 apart.
        self._h_prev = self.dt
        self._keep: list = []  # what the null-space term keeps (_with_null_space)
        self._power_phase = 0
        self._l_max = 0.0
        self.apply_params()
        self.q: np.ndarray | None = None
        self._history = []
        self._track: np.ndarray | None = None
        self.qd = np.zeros(N_JOINTS)
        self.qdd = np.zeros(N_JOINTS)
        self.paused = False
        self._reset_reference()
        self._pose_reached = False
        self.last: ServoOutput | None = None

    # ------------------------------------------------------------------ configuration and state
    def apply_params(self, params: ServoParams | None = None) -> None:
        """Install (new) parameters: limits for ruckig and the joint-limit zones."""
        if params is not None:
            params.validate()
            self.params = params
        p, m = self.params, self.model
        self._v_max = np.asarray(m.velocity_limits, dtype=float) * p.velocity_limit_scale
        self._a_max = np.asarray(m.acceleration_limits, dtype=float) * p.acceleration_limit_scale
        self._j_max = np.asarray(m.jerk_limits, dtype=float) * p.jerk_limit_scale
        self._inp.max_velocity = self._v_max.tolist()
        self._inp.max_acceleration = self._a_max.tolist()
        self._inp.max_jerk = self._j_max.tolist()
        self._cinp.max_velocity = [p.max_linear_speed] * 3 + [p.max_angular_speed] * 3
        self._cinp.max_acceleration = [p.cartesian_linear_acceleration] * 3 + [p.cartesian_angular_acceleration] * 3
        self._cinp.max_jerk = [p.cartesian_linear_jerk] * 3 + [p.cartesian_angular_jerk] * 3
        self._twist_limits = (list(self._cinp.max_acceleration), list(self._cinp.max_jerk))
        self._ainp.max_velocity = [p.max_arm_angle_rate]
        self._ainp.max_acceleration = [p.arm_angle_acceleration]
        self._ainp.max_jerk = [p.arm_angle_jerk]
        self._stop_lo = self._q_min + np.asarray(p.joint_limit_margins, dtype=float)
        self._stop_hi = self._q_max - np.asarray(p.joint_limit_margins, dtype=float)
        self._slow = np.maximum(np.asarray(p.joint_limit_slowdown, dtype=float), 1e-9)
        self._jerk_step = (0.0, [])  # recomputed for the new jerk limits at the next step
        self._lim_lists = tuple(x.tolist() for x in (self._stop_lo, self._stop_hi, self._slow, self._v_max,
                                                     self._a_max, self._j_max))
        # Beyond this distance from a stop point no bound of _limit_scale_l is below the velocity
        # limit (with the commanded speed within it): the slow-down zone, the braking distance
        # v²/(2a) plus the jerk build-up v·a/jmax (a = half the acceleration limit), and the
        # exponential tail 2 v amax/jmax.
        vl, al, jl = self._lim_lists[3:6]
        free = [max(sl, vm * vm / am + vm * 0.5 * am / jm, 2.0 * vm * am / jm)
                for sl, vm, am, jm in zip(self._lim_lists[2], vl, al, jl)]
        self._free_zone = ([x + d for x, d in zip(self._lim_lists[0], free)],
                           [x - d for x, d in zip(self._lim_lists[1], free)])
        # Per joint: stop points, slow-down zone, limits, half the acceleration limit and the free
        # distance (_limit_scale_l).
        self._lim_joints = tuple(zip(*(self._lim_lists[:4] + ([0.5 * x for x in al],) + self._lim_lists[4:6]
                                       + (free,))))

    def _reset_reference(self) -> None:
        self._p_ref: list[float] | None = None  # (3,) as floats, like _p_raw
        self._R_ref: np.ndarray | None = None
        self._psi_ref: float | None = None
        self._p_raw: list[float] | None = None
        self._R_raw: np.ndarray | None = None
        self._kind_prev = CommandKind.NONE
        self._twist = [0.0] * 6
        self._twist_acc = [0.0] * 6
        self._reset_path_clock()

    def _reset_path_clock(self) -> None:
        # The commanded path's own timeline (_path_increment): the time up to which it is
        # integrated, the twist in force since the latest sample, that sample's stamp as sent and
        # as used (clamped).
        self._path_time: float | None = None
        self._path_twist = [0.0] * 6
        self._path_sample = math.nan
        self._path_sample_time = -math.inf

    def _path_increment(self, v_new: list[float], stamp: float, now: float) -> list[float]:
        """The commanded path's twist integrated over this cycle, on the command stamps' timeline.

        A twist sample is in force from its stamp until the next sample's stamp (zero-order hold on
        the sender's clock, not on the arrival times): when a new sample arrives, the time the
        previous twist was extrapolated past the new stamp is given back to the new twist. So the
        path the servo commands does not depend on the transport's latency or on when this loop's
        cycles run, and a stream of ``n`` samples ``Δt`` apart moves by ``Σ v Δt`` exactly (a line
        ends on its end point). The cycle at ``now`` integrates up to ``now + dt`` (the time its
        commanded state is for: one nominal cycle ahead, whatever ``h``, so that a late cycle catches
        up the time it lost instead of running ahead by it).

        Stamps are clamped to [previous sample, ``now + dt``] and to at most ``incoming_command_timeout``
        in the past (a sender clock ahead of this one delays its samples by a cycle; a late sample
        never rewrites more than the timeout of the path).

        Returns:
            The 6 components ``∫ v dt`` [m, rad] of this cycle (before velocity scaling).
        """
        t_path = self._path_time
        if t_path is None:  # a new motion: it started at its first sample's stamp
            t_path = min(max(stamp, now - self.params.incoming_command_timeout), now + self.dt)
        end = max(now + self.dt, t_path)  # never backwards
        v_prev = self._path_twist
        if stamp != self._path_sample:
            # The previous twist held from the path's time to the new stamp (back, if it was
            # extrapolated past it), the new one from there to the end of this cycle.
            s = min(max(stamp, self._path_sample_time, t_path - self.params.incoming_command_timeout), end)
            self._path_sample, self._path_sample_time = stamp, s
            a, b = s - t_path, end - s
            inc = [a * x + b * y for x, y in zip(v_prev, v_new)]
        else:
            d = end - t_path
            inc = [d * y for y in v_new]
        self._path_twist = v_new
        self._path_time = end
        return inc

    def reset(self, q: object, qd: object = None) -> None:
        """(Re)start the commanded state at ``q`` ``(7,)`` [rad] (velocity ``qd``, default 0).

        Raises:
            InputError: not 7 finite values.
        """
        qa = np.asarray(q, dtype=float)
        if qa.shape != (N_JOINTS,) or not np.all(np.isfinite(qa)):
            raise InputError(f'q: expected {N_JOINTS} finite values, got {qa!r}')
        self.q = qa.copy()
        self.qd = np.zeros(N_JOINTS) if qd is None else np.clip(np.asarray(qd, dtype=float), -self._v_max,
                                                                 self._v_max)
        self.qdd = np.zeros(N_JOINTS)
        self._history: list[tuple[float, np.ndarray]] = []
        self._reset_reference()

    def _commanded_at(self, t: float) -> np.ndarray:
        """The commanded joint state at time ``t`` [s], interpolated in the recent history."""
        hist = self._history
        assert self.q is not None
        if not hist or t >= hist[-1][0]:
            return self.q
        if t <= hist[0][0]:
            return hist[0][1]
        i = bisect.bisect_left(hist, t, key=lambda e: e[0])
        (t0, q0), (t1, q1) = hist[i - 1], hist[i]
        a = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        return q0 + a * (q1 - q0)

    @property
    def initialised(self) -> bool:
        """A commanded state exists (from :meth:`reset` or a measurement)."""
        return self.q is not None

    def set_paused(self, paused: bool) -> None:
        """Pause (smooth halt, then hold) or resume; a resumed motion starts a new reference."""
        self.paused = bool(paused)
        self._reset_reference()

    # ------------------------------------------------------------------ the cycle
    def step(self, command: ServoCommand, now: float, dt: float | None = None,
             measured: np.ndarray | None = None, measured_stamp: float | None = None) -> ServoOutput:
        """Run one servo cycle.

        Args:
            command: The latest command (validated by the caller or here: an invalid one halts).
            now: Current time [s], same clock as ``command.stamp``.
            dt: Duration of this cycle [s]; default the nominal ``dt``.
            measured: ``(7,)`` measured joint angles [rad], or ``None`` (then the commanded state
                runs alone; the first cycle needs :meth:`reset` or a measurement).
            measured_stamp: Time of ``measured`` [s] (same clock as ``now``); default ``now``. The
                tracking error compares it with the commanded state of that time.

        Returns:
            A :class:`ServoOutput`. Before any state is known: code ``NO_JOINT_STATE``, zeros.
        """
        p = self.params
        h = self.dt if dt is None else float(dt)
        self._track = None
        if measured is not None:
            qm = np.asarray(measured, dtype=float)
            if self.q is not None and p.mode == 'normal':
                self._track = self._commanded_at(now if measured_stamp is None else measured_stamp) - qm
            # (written so that a non-finite commanded state, which can never recover, resynchronises too)
            if (self.q is None or not np.all(np.isfinite(self.q))
                    or (self._track is not None and not np.max(np.abs(self._track)) <= p.resync_tolerance)):
                self.reset(qm)
                self._track = None
            elif p.mode == 'thesis':
                self.q = qm.copy()
        if self.q is None:
            z = np.zeros(N_JOINTS)
            out = ServoOutput(z, z.copy(), z.copy(), ServoCode.NO_JOINT_STATE, 'waiting for joint_states', '',
                              math.nan, math.nan, math.nan, 0.0, 0.0, 0.0, False)
            self.last = out
            return out
        code, message = ServoCode.OK, ''
        kind = command.kind
        try:
            command.validate()
        except InputError as exc:
            kind, code, message = CommandKind.NONE, ServoCode.INVALID_COMMAND, str(exc)
        future = '' if kind is CommandKind.NONE else future_stamp_error(command.stamp, now,
                                                                         p.incoming_command_timeout)
        if future:
            kind, code, message = CommandKind.NONE, ServoCode.INVALID_COMMAND, f'command {future}: halting'
        elif kind is not CommandKind.NONE and now - command.stamp > p.incoming_command_timeout:
            kind, code, message = CommandKind.NONE, ServoCode.COMMAND_TIMEOUT, 'command timed out: halting'
        psi_rate = command.arm_angle_rate if now - command.arm_angle_rate_stamp <= p.arm_angle_rate_timeout else 0.0
        if kind is CommandKind.NONE and psi_rate != 0.0:
            kind, code, message = CommandKind.ARM_ANGLE_RATE, ServoCode.OK, ''
        if self.paused:  # a joint-space halt: zero joint velocities through the smoothing
            command = ServoCommand(kind=CommandKind.JOINT_JOG, stamp=now)
            kind, code, message, psi_rate = CommandKind.JOINT_JOG, ServoCode.PAUSED, 'paused', 0.0
        if p.mode == 'thesis':
            return self._step_thesis(command, kind, code, message, h)
        return self._step_normal(command, kind, code, message, psi_rate, h, now)

    def _step_thesis(self, command: ServoCommand, kind: CommandKind, code: ServoCode, message: str,
                     h: float) -> ServoOutput:
        k = servo_kinematics(self.q.tolist(), self.model)
        v = np.zeros(6)
        if kind is CommandKind.TWIST:
            v = self._base_twist(command, k)
        qd = thesis_velocity(k.J, v) if kind is CommandKind.TWIST else np.zeros(N_JOINTS)
        if kind is CommandKind.JOINT_JOG:
            qd = np.asarray(command.joint_velocity, dtype=float).copy()
        kappa = _condition(k.J)
        q_next = self.q + h * qd
        self.qdd = (qd - self.qd) / h
        self.q, self.qd = q_next, qd
        out = ServoOutput(q_next.copy(), qd.copy(), self.qdd.copy(), code, message or 'thesis mode', kind.value,
                          kappa, k.psi, math.nan, 1.0, 0.0, 0.0, bool(np.any(qd != 0.0)))
        self.last = out
        return out

    def _base_twist(self, command: ServoCommand, k: ServoKinematics) -> np.ndarray:
        return np.array(self._base_twist_l(command, k))

    def _base_twist_l(self, command: ServoCommand, k: ServoKinematics) -> list[float]:
        """The commanded twist in the base frame, clipped to the max speeds, as 6 floats."""
        p = self.params
        tw = command.twist
        v = tw.tolist() if isinstance(tw, np.ndarray) else [float(x) for x in tw]
        if command.frame == 'pa10_flange':
            (r0, r1, r2), (r3, r4, r5), (r6, r7, r8) = k.R.tolist()
            v = [r0 * v[0] + r1 * v[1] + r2 * v[2], r3 * v[0] + r4 * v[1] + r5 * v[2],
                 r6 * v[0] + r7 * v[1] + r8 * v[2],
                 r0 * v[3] + r1 * v[4] + r2 * v[5], r3 * v[3] + r4 * v[4] + r5 * v[5],
                 r6 * v[3] + r7 * v[4] + r8 * v[5]]
        lin = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        ang = math.sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5])
        if lin > p.max_linear_speed:
            f = p.max_linear_speed / lin
            v[0], v[1], v[2] = v[0] * f, v[1] * f, v[2] * f
        if ang > p.max_angular_speed:
            f = p.max_angular_speed / ang
            v[3], v[4], v[5] = v[3] * f, v[4] * f, v[5] * f
        return v

    def _step_normal(self, command: ServoCommand, kind: CommandKind, code: ServoCode, message: str,
                     psi_rate: float, h: float, now: float) -> ServoOutput:
        # 7- and 6-vectors are Python lists of floats here: a numpy call on so small an array costs
        # more than the arithmetic (the state that outlives the cycle stays in numpy arrays).
        p = self.params
        q = self.q
        assert q is not None
        qL = q.tolist()
        # Kinematics at the state predicted for the end of the cycle (velocity and acceleration of
        # the commanded state over h): the task's velocity there is the ramp's at the end of the
        # cycle, so the target joint velocity is the one of that time. Taken at the cycle's start,
        # the target carried an error of h·(dJ⁺/dt)·v that changed with every irregular cycle; read
        # as jerk, it handed smooth motions to ruckig, whose joint-by-joint lag turned the flange
        # (E3 over DDS: 0.06-0.09° at the start of a motion). One evaluation, as before.
        qd_cur, qdd_cur = self.qd.tolist(), self.qdd.tolist()
        hh2 = 0.5 * h * h
        qP = [a + h * b + hh2 * c for a, b, c in zip(qL, qd_cur, qdd_cur)]
        k = servo_kinematics(qP, self.model)
        cartesian = kind in (CommandKind.TWIST, CommandKind.ARM_ANGLE_RATE, CommandKind.NONE)
        if kind in (CommandKind.JOINT_JOG, CommandKind.POSE) or self._kind_prev in (CommandKind.JOINT_JOG,
                                                                                     CommandKind.POSE):
            if kind is not self._kind_prev:
                self._reset_reference()
        self._kind_prev = kind
        zero6 = [0.0] * 6
        v_ff = zero6
        v_cmd = zero6
        e_p, e_o = [0.0] * 3, [0.0] * 3
        task = zero6
        if cartesian:
            if kind is CommandKind.TWIST:
                v_cmd = self._base_twist_l(command, k)
            if self._p_ref is None:
                self._p_ref, self._R_ref = k.p.tolist(), k.R.copy()
                # Shared until a command moves them apart (then each gets a new array).
                self._p_raw, self._R_raw = self._p_ref, self._R_ref
                self._twist, self._twist_acc = [0.0] * 6, [0.0] * 6
            # The smoother follows the commanded twist plus a slow catch-up onto the commanded path
            # (the lag of its own ramps), so the reference is smooth and ends where the command ends.
            assert self._p_raw is not None and self._R_raw is not None
            p_ref = self._p_ref
            if self._p_raw is not p_ref:
                lag = list(map(_sub, self._p_raw, p_ref))
            else:
                lag = [0.0] * 3
            if self._R_raw is not self._R_ref:
                lag += _rotation_error_l(self._R_raw, self._R_ref)
            else:
                lag += [0.0] * 3
            g = p.path_catch_up_gain
            v_target = [v_cmd[0] + g * lag[0], v_cmd[1] + g * lag[1], v_cmd[2] + g * lag[2],
                        v_cmd[3] + g * lag[3], v_cmd[4] + g * lag[4], v_cmd[5] + g * lag[5]]
            v_ff = self._smooth_twist(v_target if kind is CommandKind.TWIST or any(lag) else None, h)
            # The pose error at the end of the cycle: the reference advanced by this cycle's ramp
            # against the predicted pose.
            e_p = [a + h * b - c for a, b, c in zip(p_ref, v_ff[:3], k.p.tolist())]
            R_end = _exp_so3([h * x for x in v_ff[3:]]) @ self._R_ref if any(v_ff[3:]) else self._R_ref
            e_o = _rotation_error_l(R_end, k.R)
            if e_p[0] * e_p[0] + e_p[1] * e_p[1] + e_p[2] * e_p[2] > p.max_reference_error ** 2:
                self._p_ref, self._R_ref = k.p.tolist(), k.R.copy()
                self._p_raw, self._R_raw = self._p_ref, self._R_ref
                self._twist, self._twist_acc = [0.0] * 6, [0.0] * 6
                e_p, e_o = [0.0] * 3, [0.0] * 3
                message = message or 'pose reference restarted (error above max_reference_error)'
            gp, go = p.position_gain, p.orientation_gain
            v_end = self._twist  # the ramp's twist at the end of the cycle, where k is
            task = [v_end[0] + gp * e_p[0], v_end[1] + gp * e_p[1], v_end[2] + gp * e_p[2],
                    v_end[3] + go * e_o[0], v_end[4] + go * e_o[1], v_end[5] + go * e_o[2]]
        elif kind is CommandKind.POSE:
            T = np.asarray(command.pose, dtype=float)
            e_p = (T[:3, 3] - k.p).tolist()
            e_o = _rotation_error_l(T[:3, :3], k.R)
            reached = (math.sqrt(sum(x * x for x in e_p)) <= p.pose_linear_tolerance
                       and math.sqrt(sum(x * x for x in e_o)) <= p.pose_angular_tolerance)
            if reached:
                message = message or 'pose target reached'
            else:
                g = p.pose_gain
                tl, ta = [g * x for x in e_p], [g * x for x in e_o]
                lin, ang = math.sqrt(sum(x * x for x in tl)), math.sqrt(sum(x * x for x in ta))
                if lin > p.max_linear_speed:
                    f = p.max_linear_speed / lin
                    tl = [x * f for x in tl]
                if ang > p.max_angular_speed:
                    f = p.max_angular_speed / ang
                    ta = [x * f for x in ta]
                task = tl + ta
        # Arm angle reference.
        psi_target = math.nan
        use_psi = p.hold_arm_angle and k.psi_valid and kind is not CommandKind.JOINT_JOG
        psi_des = 0.0
        if use_psi:
            if self._psi_ref is None:
                self._psi_ref = k.psi
                self._psi_rate = [0.0, 0.0]
            psi_rate = self._smooth_psi_rate(psi_rate, h)
            psi_target = self._psi_ref
            psi_des = psi_rate + p.arm_angle_gain * _wrap(self._psi_ref - k.psi)
        else:
            psi_rate = 0.0
            self._psi_rate = [0.0, 0.0]
            if not k.psi_valid:
                self._psi_ref = None
        # Joint velocity before scaling.
        kappa = math.nan
        lam2 = 0.0
        if kind is CommandKind.JOINT_JOG:
            jv = command.joint_velocity
            qd = jv.tolist() if isinstance(jv, np.ndarray) else [float(x) for x in jv]
            kappa = _condition(k.J)
            s_sing = 1.0
        else:
            qd, null, s_min, s_max, lam2, kappa_v = self._dls_warm(k.J, task, k.J_psi if use_psi else None,
                                                                   psi_des)
            if use_psi:
                # The arm angle is the lower-priority task: where holding it would need more than a
                # joint's speed limit, it yields (ψ drifts for a while) before the flange slows down.
                alpha = self._null_yield_l(list(map(_sub, qd, null)), null)
                if alpha < 1.0:
                    f = 1.0 - alpha
                    qd = [a - f * b for a, b in zip(qd, null)]
                    if code is ServoCode.OK:
                        message = f'arm-angle hold limited to {alpha:.0%} by joint speed limits'
            kappa = s_max / max(s_min, 1e-300)
            s_sing = 1.0
            if any(qd):
                kw, kw_v = _wrist_condition(k.J_w, k.approach, self.model.d_wf, task)
                held = use_psi and bool(self._keep)
                if held:
                    kappa_v = self._held_condition(s_max, k.J_psi, task)
                mult = p.held_arm_angle_singularity_multiplier if held else 1.0
                if kw_v > p.elbow_singularity_lower or kappa_v > p.singularity_lower * mult:
                    s_sing, code, message = self._singularity_scale(q, np.array(qd), task, held, (kappa, kappa_v, mult),
                                                                    (kw, kw_v), code, message)
        # Joint limits and velocity limits (uniform scaling keeps the direction).
        lo, hi, _slow, vmax, amax, jmax = self._lim_lists
        s_lim = self._limit_scale_l(qL, qd if s_sing == 1.0 else [x * s_sing for x in qd])
        if s_lim < 1.0 and code is ServoCode.OK:
            code, message = ServoCode.JOINT_LIMIT, 'approaching a joint limit: slowing down'
        f = s_sing * s_lim
        peak = abs(f) * max(map(_truediv, map(abs, qd), vmax))
        s_vel = 1.0 / peak if peak > 1.0 else 1.0
        scale = s_sing * s_lim * s_vel
        target = qd if scale == 1.0 else [x * scale for x in qd]
        # Jerk-limited smoothing: the commanded joint state follows the target velocity.
        rh = 1.0 / h
        a_direct = [(a - b) * rh for a, b in zip(target, qd_cur)]
        # a_direct and qdd_cur are mean accelerations over this cycle and the last: their difference
        # is the jerk times the spacing of the two cycles' midpoints.
        spacing = 0.5 * (h + self._h_prev)
        self._h_prev = h
        if self._jerk_step[0] != spacing:
            self._jerk_step = (spacing, [x * spacing for x in jmax])
        direct = (all(map(_le, map(abs, a_direct), amax))
                  and all(map(_le, map(abs, map(_sub, a_direct, qdd_cur)), self._jerk_step[1])))
        alpha = 1.0
        if not direct:
            # A fraction of the step only for a Cartesian motion clear of the joint limits (a jog, a
            # pose, a stop at a limit need ruckig's planned braking: a greedy fraction would lag the
            # target and overrun a slow-down profile).
            alpha = _step_fraction(a_direct, qdd_cur, amax, self._jerk_step[1]) if cartesian and s_lim == 1.0 else 0.0
        if alpha >= UNIFORM_STEP_MIN:
            # The target is reachable within the acceleration and jerk limits in this cycle: take it
            # (ruckig would add a lag of a few cycles to every smooth change, joint by joint). Just
            # out of reach (a smooth command near the limits, read through an irregular cycle):
            # the same fraction of every joint's velocity change, so that the joint velocity keeps
            # the direction the task needs and the flange keeps its orientation; the feedback makes
            # up the rest next cycle.
            if alpha < 1.0:
                target = [a + alpha * (b - a) for a, b in zip(qd_cur, target)]
                a_direct = [alpha * x for x in a_direct]
            qd_next = target
            hh = 0.5 * h
            q_next = [a + hh * (b + c) for a, b, c in zip(qL, qd_cur, qd_next)]
            qdd_next = a_direct
        else:
            qn, qdn, qddn = self._ruckig_step(q, np.array(target), h)
            q_next, qd_next, qdd_next = qn.tolist(), qdn.tolist(), qddn.tolist()
        # Last resort: never command past the stop points.
        stopped = False
        inside = all(map(_le, q_next, hi)) and all(map(_ge, q_next, lo))
        for i in () if inside else range(N_JOINTS):
            x = q_next[i]
            if (x > hi[i] and qd_next[i] > 0) or (x < lo[i] and qd_next[i] < 0):
                q_next[i] = min(max(x, lo[i]), hi[i])
                qd_next[i] = 0.0
                qdd_next[i] = 0.0
                stopped = True
        if stopped and code is ServoCode.OK:
            code, message = ServoCode.JOINT_LIMIT, 'joint at its stop point'
        v_mean = [(a - b) * rh for a, b in zip(q_next, qL)]
        q_arr = np.array(q_next)
        self.q, self.qd, self.qdd = q_arr, np.array(qd_next), np.array(qdd_next)
        self._history.append((now + self.dt, q_arr))
        if len(self._history) > HISTORY_LENGTH:
            del self._history[0]
        if self._track is not None and p.tracking_gain > 0.0:
            v_out = np.minimum(np.maximum(np.array(v_mean) + p.tracking_gain * self._track, -self._v_max),
                               self._v_max)
        else:
            v_out = np.array(v_mean)
        # Advance the references with the scaled feed-forward.
        if cartesian and self._p_ref is not None and self._R_ref is not None:
            f = scale * h
            if kind is CommandKind.TWIST:
                d_raw = self._path_increment(v_cmd, command.stamp, now)
            else:  # no twist in force: the path stops where its last sample left it
                d_raw = zero6
                self._reset_path_clock()
            if d_raw[0] or d_raw[1] or d_raw[2]:
                a0, a1, a2 = self._p_raw
                self._p_raw = [a0 + scale * d_raw[0], a1 + scale * d_raw[1], a2 + scale * d_raw[2]]
            if d_raw[3] or d_raw[4] or d_raw[5]:
                self._R_raw = _exp_so3([scale * x for x in d_raw[3:]]) @ self._R_raw
            if v_ff[0] or v_ff[1] or v_ff[2]:
                a0, a1, a2 = self._p_ref
                self._p_ref = [a0 + f * v_ff[0], a1 + f * v_ff[1], a2 + f * v_ff[2]]
            if v_ff[3] or v_ff[4] or v_ff[5]:
                self._R_ref = _exp_so3([f * x for x in v_ff[3:]]) @ self._R_ref
            if scale < 1.0 - 1e-9 or lam2 > 0.0:
                # Decelerated, halted or damped: the arm cannot follow the command, so the reference
                # follows the arm (no error builds up that would later push into the singularity
                # or the limit).
                d_now = (k.J @ (q_arr - np.array(qP))).tolist()  # from the predicted to the new state
                self._p_ref = [a + b for a, b in zip(k.p.tolist(), d_now[:3])]
                self._R_ref = _exp_so3(d_now[3:]) @ k.R
                self._p_raw, self._R_raw = self._p_ref, self._R_ref
                if scale <= 0.0:  # halted: a new command ramps up from rest
                    self._twist, self._twist_acc = [0.0] * 6, [0.0] * 6
        if use_psi and self._psi_ref is not None and psi_rate != 0.0:
            self._psi_ref = _wrap(self._psi_ref + scale * h * psi_rate)
        moving = max(max(map(abs, qd_next)), max(map(abs, target))) > MOVING_THRESHOLD
        if code is ServoCode.OK and not message:
            message = 'ok' if kind is not CommandKind.NONE else 'holding'
        out_s = ServoOutput(q_arr.copy(), v_out, self.qdd.copy(), code, message, kind.value, kappa, k.psi,
                            psi_target, scale, math.sqrt(e_p[0] * e_p[0] + e_p[1] * e_p[1] + e_p[2] * e_p[2]),
                            math.sqrt(e_o[0] * e_o[0] + e_o[1] * e_o[1] + e_o[2] * e_o[2]), moving)
        self.last = out_s
        return out_s

    def _dls_warm(self, J: np.ndarray, v: list[float], J_psi: np.ndarray | None,
                  psi_rate: float) -> tuple[list[float], list[float], float, float, float, float]:
        """:func:`_dls` of this cycle from one 6×6 solve instead of an eigendecomposition.

        ``J Jᵀ [x_v, x_ψ, y] = [v, J J_ψᵀ, u_min]`` gives the undamped solutions and one step of
        inverse iteration from the previous cycle's weakest direction ``u_min``, whose Rayleigh
        quotient ``u·y / y·y`` estimates σ_min² (from above, with an error quadratic in that of
        ``u_min``); one step of power iteration from the previous strongest direction estimates
        σ_max² (from below). J changes little in a cycle, so the directions stay converged; near a
        singularity the gap to the next singular value is large and one step converges further.
        Where a decision depends on the singular values (σ_min near the damping threshold, κ_v
        of J near its deceleration threshold) the cycle takes the exact eigendecomposition instead,
        so damping and deceleration are those of :func:`_dls`; elsewhere only the reported κ and
        σ_max in the held-arm-angle condition (:meth:`_held_condition`, ≥ κ_v of J) are estimated.
        """
        p = self.params
        dirs = self._sv_dirs
        if dirs is None:
            return self._dls_exact(J, v, J_psi, psi_rate)
        A = J @ J.T
        B = self._rhs
        B[0] = v
        if J_psi is not None:
            B[1] = J @ J_psi
        B[2] = dirs[0]
        Xt = _solve(A, B.T).T
        xv, xb, y = Xt.tolist()
        u_min, u_max = dirs
        xy = sum(map(_mul, u_min, y))
        yy = sum(map(_mul, y, y))
        # σ_max moves slowly: one power step every POWER_STEP_CYCLES cycles.
        self._power_phase = phase = (self._power_phase + 1) % POWER_STEP_CYCLES
        z = None
        if phase == 0 or self._l_max <= 0.0:
            z = (A @ np.array(u_max)).tolist()
            self._l_max = sum(map(_mul, u_max, z))
        l_max = self._l_max
        vv = sum(map(_mul, v, v))
        vx = sum(map(_mul, v, xv))
        if not (xy > 0.0 and yy > 0.0 and l_max > 0.0):  # degenerate: the exact decomposition
            return self._dls_exact(J, v, J_psi, psi_rate)
        l_min = xy / yy
        kappa_v = math.sqrt(max(l_max * vx / vv, 1.0)) if vv > 0.0 else 1.0
        eps = p.damping_threshold
        lower = p.singularity_lower * (p.held_arm_angle_singularity_multiplier if J_psi is not None else 1.0)
        if l_min < 4.0 * eps * eps or kappa_v > 0.8 * lower:
            return self._dls_exact(J, v, J_psi, psi_rate)
        fy = 1.0 / math.sqrt(yy)
        dirs[0] = [b * fy for b in y]
        if z is not None:
            fz = 1.0 / math.sqrt(sum(map(_mul, z, z)))
            dirs[1] = [b * fz for b in z]
        qdL, ywL = (Xt[:2] @ J).tolist()
        s_min, s_max = math.sqrt(l_min), math.sqrt(l_max)
        if J_psi is None:
            return qdL, [0.0] * N_JOINTS, s_min, s_max, 0.0, kappa_v
        qd, null = _with_null_space(qdL, ywL, J_psi, psi_rate, p.arm_angle_damping, self._keep)
        self._keep.append(vx)
        return qd, null, s_min, s_max, 0.0, kappa_v

    def _ruckig_step(self, q: np.ndarray, target: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Jerk-limited step of the commanded joint state toward ``target`` velocities (ruckig)."""
        inp, out = self._inp, self._out
        if self._otg.delta_time != h:
            self._otg.delta_time = h
        inp.current_position = q.tolist()
        inp.current_velocity = self.qd.tolist()
        inp.current_acceleration = self.qdd.tolist()
        inp.target_velocity = target.tolist()
        try:
            self._otg.update(inp, out)
            q_next = np.array(out.new_position)
            qd_next = np.array(out.new_velocity)
            qdd_next = np.array(out.new_acceleration)
        except RuckigError:  # numerically degenerate input: step the velocity within the acceleration limit
            qd_next = self.qd + np.clip(target - self.qd, -self._a_max * h, self._a_max * h)
            q_next = q + 0.5 * h * (self.qd + qd_next)
            qdd_next = (qd_next - self.qd) / h
        return q_next, qd_next, qdd_next

    def _smooth_psi_rate(self, rate: float, h: float) -> float:
        """Jerk-limited ramp of the commanded arm-angle rate; returns the mean rate over ``h`` [rad/s]."""
        if rate == 0.0 and self._psi_rate[0] == 0.0 and self._psi_rate[1] == 0.0:
            return 0.0
        inp, out = self._ainp, self._aout
        if self._aotg.delta_time != h:
            self._aotg.delta_time = h
        inp.current_position = [0.0]
        inp.current_velocity = [self._psi_rate[0]]
        inp.current_acceleration = [self._psi_rate[1]]
        lim = self.params.max_arm_angle_rate
        inp.target_velocity = [min(max(rate, -lim), lim)]
        try:
            self._aotg.update(inp, out)
        except RuckigError:
            self._psi_rate = [inp.target_velocity[0], 0.0]
            return self._psi_rate[0]
        self._psi_rate = [out.new_velocity[0], out.new_acceleration[0]]
        if rate == 0.0 and abs(self._psi_rate[0]) < 1e-12:
            self._psi_rate = [0.0, 0.0]
        return out.new_position[0] / h

    def _smooth_twist(self, v: Sequence[float] | None, h: float) -> list[float]:
        """Jerk-limited ramp of the commanded twist (``None``: ramp to rest); returns the mean over ``h``."""
        if v is None and not any(self._twist) and not any(self._twist_acc):  # at rest: nothing to smooth
            return [0.0] * 6
        target = [0.0] * 6 if v is None else (v.tolist() if isinstance(v, np.ndarray) else list(v))
        if target == self._twist and not any(self._twist_acc):  # steady: the ramp is at its target
            return target
        cur, acc = self._twist, self._twist_acc
        rh = 1.0 / h
        a_direct = [(a - b) * rh for a, b in zip(target, cur)]
        amax, jmax = self._twist_limits
        if (all(map(_le, map(abs, a_direct), amax))
                and all(map(_le, map(abs, map(_sub, a_direct, acc)), [x * 0.5 * (h + self._h_prev) for x in jmax]))):
            # Reachable within the acceleration and jerk limits in this cycle (the slow catch-up
            # onto the path while the command is steady): take it, as the joint smoothing does.
            self._twist, self._twist_acc = target, a_direct
            return [0.5 * (a + b) for a, b in zip(cur, target)]
        inp, out = self._cinp, self._cout
        if self._cotg.delta_time != h:
            self._cotg.delta_time = h
        inp.current_position = [0.0] * 6
        inp.current_velocity = self._twist
        inp.current_acceleration = self._twist_acc
        inp.target_velocity = target
        try:
            self._cotg.update(inp, out)
        except RuckigError:  # numerically degenerate input: take the target at once
            self._twist, self._twist_acc = list(inp.target_velocity), [0.0] * 6
            return list(self._twist)
        self._twist = list(out.new_velocity)
        self._twist_acc = list(out.new_acceleration)
        if v is None and max(abs(x) for x in self._twist) < 1e-12:
            self._twist, self._twist_acc = [0.0] * 6, [0.0] * 6
        return [x / h for x in out.new_position]

    def _dls_exact(self, J: np.ndarray, v: list[float], J_psi: np.ndarray | None,
                   psi_rate: float) -> tuple[list[float], list[float], float, float, float, float]:
        """:func:`_dls` through the eigendecomposition; restarts the warm start of :meth:`_dls_warm`."""
        p = self.params
        if self._sv_dirs is None:
            self._sv_dirs = []
        out = _dls(J, v, p.damping_threshold, p.max_damping, J_psi, psi_rate, p.arm_angle_damping, self._sv_dirs,
                   self._keep)
        self._l_max = out[3] * out[3]
        return out

    def _held_condition(self, s_max: float, J_psi: np.ndarray, v: list[float]) -> float:
        """Condition number along the motion of the task the servo executes with the arm angle held.

        That task is ``J_a q̇ = (v, ψ̇)`` with ``J_a = [J; J_ψ]`` (7×7); its condition along the
        twist, ``σ_max(J_a) |J_a⁻¹ (v, 0)| / |v|``, counts the singularities of J and also those
        the held arm angle adds (the wrist alignment of a fixed-ψ arm, where the self-motion is all
        wrist spin). ``J_a⁻¹ (v, 0) = J⁺ v + c w`` with ``c = −J_ψ J⁺v / J_ψ w`` (regularised as in
        the null-space term), and ``J⁺ v ⊥ w``, ``|w|² = J_ψ w``: so
        ``|J_a⁻¹ (v, 0)|² = vᵀ (J Jᵀ)⁻¹ v + c² J_ψ w`` from what the null-space term kept;
        ``σ_max(J_a)`` is bounded by ``√(σ_max² + |J_ψ|²)``.
        """
        _w, m, jq, vav = self._keep
        vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3] + v[4] * v[4] + v[5] * v[5]
        if vv <= 0.0:
            return 1.0
        c = jq * m / (m * m + self.params.arm_angle_damping)
        j0, j1, j2, j3 = J_psi.tolist()[:4]  # ψ does not depend on q5..q7
        sa2 = s_max * s_max + j0 * j0 + j1 * j1 + j2 * j2 + j3 * j3
        t = sa2 * (vav + c * c * m) / vv
        return math.sqrt(t) if t > 1.0 else 1.0

    def _singularity_scale(self, q: np.ndarray, qd: np.ndarray, v: list[float], held: bool,
                           whole: tuple[float, float, float], wrist: tuple[float, float],
                           code: ServoCode, message: str) -> tuple[float, ServoCode, str]:
        """Deceleration scale (0..1) near a singularity, and the status (module doc, step 5).

        Two measures, each ``(κ, κ along the motion)``: ``whole`` of the task (J, or ``[J; J_ψ]``
        when the arm angle is ``held``, :meth:`_held_condition`; thresholds ``singularity_*`` times
        ``whole[2]``), and ``wrist`` of the wrist centre's position task (:func:`_wrist_condition`;
        thresholds ``elbow_singularity_*``); the smaller scale binds, and the motion leaves the
        singularity when that measure is smaller at a probe state ahead than here.
        """
        p = self.params
        n = float(np.max(np.abs(qd) / self._v_max))
        probe = q + qd * (p.singularity_probe_time / max(n, 1.0))
        kp = servo_kinematics(probe.tolist(), self.model)
        s, leaving = 1.0, False
        for i, (kap, kap_v) in enumerate((whole[:2], wrist)):
            if i == 0:
                lo, hi = p.singularity_lower * whole[2], p.singularity_hard * whole[2]
            else:
                lo, hi = p.elbow_singularity_lower, p.elbow_singularity_hard
            if kap_v <= lo:
                continue
            if i == 1:
                ahead = _wrist_condition(kp.J_w, kp.approach, self.model.d_wf, v)[0]
            elif held:
                kn = servo_kinematics(q.tolist(), self.model)
                kap = _condition(np.vstack((kn.J, kn.J_psi)))
                ahead = _condition(np.vstack((kp.J, kp.J_psi)))
            else:
                ahead = _condition(kp.J)
            away = ahead < kap
            if away:
                lo, hi = lo * p.leaving_singularity_multiplier, hi * p.leaving_singularity_multiplier
            si = min(1.0, max(0.0, (hi - kap_v) / (hi - lo)))
            if si < HALT_SCALE:  # the linear ramp would approach hard only exponentially: halt
                si = 0.0
            if si < s or (si == s and not away):
                s, leaving = si, away
        if code is not ServoCode.OK or s >= 1.0 and not leaving:
            return s, code, message
        what = (f'(condition {whole[0]:.1f}, along the motion {whole[1]:.1f}; of the wrist centre '
                f'{wrist[0]:.1f}, along the motion {wrist[1]:.1f})')
        if leaving:
            return s, ServoCode.LEAVING_SINGULARITY, f'leaving a singularity {what}'
        if s <= 0.0:
            return s, ServoCode.HALT_FOR_SINGULARITY, f'halted at a singularity {what}'
        return s, ServoCode.DECELERATE_FOR_SINGULARITY, f'near a singularity {what}: decelerating'

    def _null_yield(self, task: np.ndarray, null: np.ndarray) -> float:
        """Largest α ∈ [0, 1] with |task + α null| within the velocity limits (where task alone is)."""
        return self._null_yield_l(np.asarray(task, dtype=float).tolist(), np.asarray(null, dtype=float).tolist())

    def _null_yield_l(self, task: list[float], null: list[float]) -> float:
        """:meth:`_null_yield` over lists of floats."""
        vmax = self._lim_lists[3]
        if max(map(_truediv, map(abs, map(_add, task, null)), vmax)) <= 1.0:
            return 1.0
        over = [i for i in range(N_JOINTS) if abs(task[i] + null[i]) > vmax[i]]
        alpha = 1.0
        for i in over:
            b = null[i]
            if abs(task[i]) >= vmax[i] or b == 0.0:
                continue
            bound = (vmax[i] - task[i]) / b if b > 0.0 else (-vmax[i] - task[i]) / b
            alpha = min(alpha, max(bound, 0.0))
        return alpha

    def _limit_scale(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Uniform scale (0..1) that keeps every joint within its slow-down profile (step 6).

        A joint moving toward a limit may be at most as fast as falls linearly to zero over the
        slow-down zone before its stop point, as fast as it can brake before the stop point with
        half its acceleration limit (after the jerk-limited build-up of the deceleration), and near
        the stop point as fast as ``d/τ`` (τ = 2 a/j): an exponential approach that the jerk-limited
        smoothing can follow, so the stop point is never overrun. Scalar code: 7 joints are cheaper
        in floats than in numpy calls.
        """
        return self._limit_scale_l(np.asarray(q, dtype=float).tolist(), np.asarray(qd, dtype=float).tolist())

    def _limit_scale_l(self, q: list[float], qd: list[float]) -> float:
        """:meth:`_limit_scale` over lists of floats.

        A joint farther from its stop point than ``free`` (the distance beyond which none of the
        three bounds is below the velocity limit, for any commanded speed within that limit) is
        bound by its velocity limit alone; where every joint is that far, the scale is that of the
        velocity limits (the same value, without the per-joint bounds).
        """
        free_lo, free_hi = self._free_zone
        qd_cur = self.qd.tolist()
        vlim = self._lim_lists[3]
        if (all(map(_le, q, free_hi)) and all(map(_ge, q, free_lo))
                and max(map(_truediv, map(abs, qd_cur), vlim)) <= 1.0):
            peak = max(map(_truediv, map(abs, qd), vlim))
            return 1.0 / peak if peak > 1.0 else 1.0
        scale = 1.0
        for v, x, c, (lo, hi, slow, vmax, a, amax, jmax, free) in zip(qd, q, qd_cur, self._lim_joints):
            if v == 0.0:
                continue
            d = hi - x if v > 0.0 else x - lo
            speed = abs(v)
            if d >= free and abs(c) <= vmax:
                allowed = vmax
            else:
                if d < 0.0:
                    d = 0.0
                allowed = vmax * d / slow if d < slow else vmax
                rest = d - abs(c) * a / jmax
                brake = math.sqrt(2.0 * a * rest) if rest > 0.0 else 0.0
                tail = d * 0.5 * jmax / amax
                allowed = min(allowed, brake, tail)
            if allowed < speed * scale:
                scale = allowed / speed
        return scale
