"""Unit tests of the servo core (ROS-free): kinematics, each input, anti-drift, arm angle, limits.

Every scenario runs the core on its own commanded state at 500 Hz (the commanded state is what the
driver tracks), for at most a few simulated seconds. Tolerances are stated where they are used.
"""

import math

import numpy as np
import pytest

from pa10_kinematics import arm_angle, fk, frames, jacobian, load_model
from pa10_kinematics.servo import (
    CommandKind,
    Servo,
    ServoCode,
    ServoCommand,
    ServoParams,
    dls_velocity,
    thesis_velocity,
)
from pa10_kinematics.servo_kinematics import servo_kinematics

M = load_model()
DT = 0.002
R_FORWARD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def start_pose(psi=math.pi / 3, p=(0.6, 0.0, 0.6)):
    from pa10_kinematics.ik import ik

    T = np.eye(4)
    T[:3, :3] = R_FORWARD
    T[:3, 3] = p
    return ik(T, psi, model=M)


def run(servo, command_at, duration, t0=0.0):
    """Step ``servo`` for ``duration`` s; ``command_at(t)`` returns the ServoCommand (stamped by us)."""
    outs = []
    n = int(round(duration / DT))
    for i in range(n):
        t = t0 + i * DT
        cmd = command_at(t)
        outs.append(servo.step(cmd, t))
    return outs


def twist_cmd(v, frame='pa10_base_link'):
    def at(t):
        return ServoCommand(kind=CommandKind.TWIST, stamp=t, twist=np.asarray(v, float), frame=frame)
    return at


def none_cmd(t):
    return ServoCommand()


# --- kinematics ----------------------------------------------------------------------------------

def test_servo_kinematics_matches_reference_functions():
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.uniform(M.q_min, M.q_max)
        k = servo_kinematics(q, M)
        T = fk(q, M)
        assert np.allclose(k.p, T[:3, 3], atol=1e-12)
        assert np.allclose(k.R, T[:3, :3], atol=1e-12)
        assert np.allclose(k.J, jacobian(q, M), atol=1e-12)
        assert abs(math.remainder(k.psi - arm_angle(q, M), 2 * math.pi)) < 1e-10


def test_arm_angle_jacobian_against_finite_differences():
    rng = np.random.default_rng(8)
    h = 1e-6
    worst = 0.0
    for _ in range(100):
        q = rng.uniform(M.q_min, M.q_max)
        if abs(math.sin(q[3])) < 0.1:
            continue
        k = servo_kinematics(q, M)
        fd = np.array([math.remainder(arm_angle(q + h * e, M) - arm_angle(q - h * e, M), 2 * math.pi) / (2 * h)
                       for e in np.eye(7)])
        worst = max(worst, float(np.max(np.abs(fd - k.J_psi)) / max(1.0, float(np.max(np.abs(fd))))))
        assert np.all(k.J_psi[4:] == 0.0)
    assert worst < 1e-6  # central differences, h = 1e-6 rad


def test_arm_angle_undefined_at_stretched_elbow():
    q = M.ready_pose.copy()
    q[3] = 0.0
    k = servo_kinematics(q, M)
    assert not k.psi_valid and math.isnan(k.psi) and np.all(k.J_psi == 0.0)


def test_dls_equals_pseudo_inverse_away_from_singularity():
    J = jacobian(M.ready_pose, M)
    v = np.array([0.01, -0.02, 0.03, 0.1, 0.0, -0.1])
    qd, s_min, s_max, lam2, kappa_v = dls_velocity(J, v, 0.02, 0.02)
    assert lam2 == 0.0 and s_min > 0.02
    assert np.allclose(qd, np.linalg.pinv(J) @ v, atol=1e-12)
    assert np.allclose(qd, thesis_velocity(J, v), atol=1e-12)
    assert 1.0 <= kappa_v <= s_max / s_min + 1e-9


def test_dls_null_space_term_sets_arm_angle_rate_without_moving_the_flange():
    q = start_pose()
    k = servo_kinematics(q, M)
    v = np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0])
    qd, *_ = dls_velocity(k.J, v, 0.02, 0.02, k.J_psi, 0.3, 0.0)
    assert np.allclose(k.J @ qd, v, atol=1e-12)
    assert abs(k.J_psi @ qd - 0.3) < 1e-9


def test_scalar_helpers_match_their_matrix_definitions():
    """The float-only rewrites of the per-cycle helpers equal the numpy formulas they replace."""
    from pa10_kinematics.kinematics import rotation_error
    from pa10_kinematics.servo import _exp_so3, _rotation_error

    rng = np.random.default_rng(7)
    for scale in (1e-9, 1e-3, 1.0, 3.1):
        w = rng.normal(size=3)
        w *= scale / np.linalg.norm(w)
        th = np.linalg.norm(w)
        K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]]) / th
        R_ref = np.eye(3) + math.sin(th) * K + (1.0 - math.cos(th)) * (K @ K)
        E = _exp_so3(w)
        assert np.allclose(E, R_ref, atol=1e-14) and np.allclose(_exp_so3(list(w)), E, atol=0.0)
        R = _exp_so3(rng.normal(size=3))
        assert np.allclose(_rotation_error(E @ R, R), w, atol=1e-9)
        assert np.allclose(_rotation_error(E @ R, R), rotation_error(E @ R, R), atol=1e-9)
    assert np.array_equal(_exp_so3(np.zeros(3)), np.eye(3))


def test_dls_matches_the_damped_formula_near_a_singularity():
    q = start_pose()
    q[3] = 1e-3  # elbow almost stretched: σ_min below the damping threshold
    J = jacobian(q, M)
    v = np.array([0.01, -0.02, 0.03, 0.1, 0.0, -0.1])
    part = np.zeros(7)
    qd, s_min, s_max, lam2, kappa_v = dls_velocity(J, v, 0.02, 0.02, None, 0.0, 1e-6, part)
    sv = np.linalg.svd(J, compute_uv=False)
    assert math.isclose(s_min, sv[-1], rel_tol=1e-6) and math.isclose(s_max, sv[0], rel_tol=1e-9)
    assert lam2 > 0.0 and np.array_equal(part, np.zeros(7))
    assert np.allclose(qd, J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), v), atol=1e-9)
    assert math.isclose(kappa_v, math.sqrt(max(sv[0] ** 2 * float(v @ np.linalg.solve(J @ J.T, v)) / (v @ v), 1.0)),
                        rel_tol=1e-6)


# --- inputs move the flange as commanded ---------------------------------------------------------

def test_twist_in_base_frame_moves_the_flange_along_the_command():
    s = Servo(model=M)
    q0 = start_pose()
    s.reset(q0)
    v = np.array([0.0, 0.03, -0.02, 0.0, 0.0, 0.0])
    run(s, twist_cmd(v), 1.0)
    run(s, none_cmd, 2.5, 1.0)  # timeout: smooth halt onto the end of the commanded path, hold
    T0, T1 = fk(q0, M), fk(s.q, M)
    d = T1[:3, 3] - T0[:3, 3]
    # Ends exactly where the commanded path ends (1 s of v), within 0.05 mm; orientation kept (1e-5 rad).
    assert np.linalg.norm(d - v[:3] * 1.0) < 5e-5
    assert np.linalg.norm(T1[:3, :3] - T0[:3, :3]) < 1e-5


def _stream_with_irregular_cycles(servo, v, duration, latency, periods):
    """Stream ``v`` (samples every DT, stamped when sent) for ``duration`` s, then zeros for 3 s,
    to a servo whose cycles run at ``periods`` (cycled) and see the newest sample older than
    ``latency(t)``; each cycle integrates its measured period, as the node's loop does."""
    t, i, prev = 0.0, 0, 0.0
    while t < duration + 3.0:
        t += periods[i % len(periods)]
        i += 1
        stamp = math.floor((t - latency(t)) / DT) * DT
        twist = np.asarray(v, float) if 0.0 <= stamp < duration - 1e-9 else np.zeros(6)
        servo.step(ServoCommand(kind=CommandKind.TWIST, stamp=stamp, twist=twist), t, t - prev if i > 1 else DT)
        prev = t


def test_commanded_path_follows_the_stamps_whatever_the_latency_and_cycle_timing():
    # A sample holds from its stamp to the next one's: the line ends on its end point although the
    # transport was slow at the start (3 ms) and fast at the end (0.5 ms) and the loop stalled (12 ms
    # cycles, then short ones). Integrating each sample from its arrival, the path would end
    # v * 2.5 ms = 0.125 mm short.
    s = Servo(model=M)
    q0 = start_pose()
    s.reset(q0)
    v = [0.0, 0.05, 0.0, 0.0, 0.0, 0.0]
    periods = [DT, DT, 0.0025, 0.0015, 0.012, 0.0005, 0.0005, DT, 0.003, 0.001]
    _stream_with_irregular_cycles(s, v, 1.0, lambda t: 0.003 if t < 0.5 else 0.0005, periods)
    d = fk(s.q, M)[:3, 3] - fk(q0, M)[:3, 3]
    assert np.linalg.norm(d - np.array(v[:3]) * 1.0) < 1e-5


def test_orientation_holds_through_irregular_cycles():
    # A line started and stopped abruptly (the ramps near the joint jerk limits), through cycles of
    # irregular length, as a loaded machine runs them: the commanded flange keeps its orientation.
    # With the Jacobian taken at the cycle's start, the target joint velocity carried an error that
    # changed with each cycle's length, ruckig took over joint by joint, and the flange turned 0.06°.
    s = Servo(model=M)
    q0 = start_pose(psi=math.pi / 6)
    s.reset(q0)
    R0 = fk(q0, M)[:3, :3]
    periods = [DT, 0.0021, 0.0019, 0.0052, 0.001, 0.0023, 0.0017, DT, 0.0024, 0.0016]
    t, i, worst = 0.0, 0, 0.0
    while t < 3.0:
        h = periods[i % len(periods)]
        t += h
        i += 1
        stamp = math.floor((t - 0.001) / DT) * DT
        twist = np.array([0.0, 0.05, 0.05, 0.0, 0.0, 0.0]) if stamp < 1.0 else np.zeros(6)
        out = s.step(ServoCommand(kind=CommandKind.TWIST, stamp=stamp, twist=twist), t, h if i > 1 else DT)
        R = fk(out.position, M)[:3, :3] @ R0.T
        worst = max(worst, math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))
    assert math.degrees(worst) < 0.005


def test_commands_from_the_future_or_with_a_nan_stamp_are_refused_and_halt():
    # A stamp from another clock (or this one stepped back) would never age past the timeout: a
    # stream that stopped would drive on. It is refused, as is a NaN stamp, and the arm halts.
    for stamp_offset in (10.0, math.nan):
        s = Servo(model=M)
        q0 = start_pose()
        s.reset(q0)
        run(s, twist_cmd([0.0, 0.0, 0.02, 0.0, 0.0, 0.0]), 0.2)
        outs = []
        for i in range(1500):  # 3 s: the halt, then the reference's catch-up onto the path's end
            t = 0.2 + i * DT
            up = np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.0])
            cmd = ServoCommand(kind=CommandKind.TWIST, stamp=t + stamp_offset, twist=up)
            outs.append(s.step(cmd, t, measured=s.q.copy() if i % 2 else None))
        assert outs[0].code is ServoCode.INVALID_COMMAND
        assert np.all(np.isfinite(outs[-1].position)) and not outs[-1].moving
        assert np.linalg.norm(fk(s.q, M)[:3, 3] - fk(q0, M)[:3, 3]) < 0.02 * 0.2 + 2e-3  # halted near where it was


def test_twist_in_flange_frame_is_rotated_into_the_base():
    s = Servo(model=M)
    q0 = start_pose()
    s.reset(q0)
    run(s, twist_cmd([0.0, 0.0, 0.02, 0.0, 0.0, 0.0], 'pa10_flange'), 0.5)  # flange z = base +x here
    run(s, none_cmd, 2.5, 0.5)
    d = fk(s.q, M)[:3, 3] - fk(q0, M)[:3, 3]
    assert np.allclose(d, [0.01, 0.0, 0.0], atol=5e-5)


def test_pure_rotation_does_not_move_the_flange_point():
    s = Servo(model=M)
    q0 = start_pose()
    s.reset(q0)
    outs = run(s, twist_cmd([0, 0, 0, 0.0, 0.0, 0.3]), 1.0)
    run(s, none_cmd, 2.5, 1.0)
    p0 = fk(q0, M)[:3, 3]
    worst = max(np.linalg.norm(fk(o.position, M)[:3, 3] - p0) for o in outs[::10])
    assert worst < 2e-4  # < 0.2 mm during the rotation (anti-drift), at rest below 1 µm
    assert np.linalg.norm(fk(s.q, M)[:3, 3] - p0) < 1e-6
    R_err = fk(s.q, M)[:3, :3] @ fk(q0, M)[:3, :3].T
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R_err) - 1) / 2)))
    assert abs(angle - 0.3) < 1e-4


def test_stop_holds_the_pose_exactly():
    s = Servo(model=M)
    s.reset(start_pose())
    run(s, twist_cmd([0.02, 0.0, 0.0, 0.0, 0.0, 0.0]), 0.5)
    zero = twist_cmd(np.zeros(6))
    run(s, zero, 3.0, 0.5)  # the stop ramps, then settles onto the commanded end point
    p_end = fk(start_pose(), M)[:3, 3] + [0.01, 0.0, 0.0]
    p_stop = fk(s.q, M)[:3, 3].copy()
    assert np.linalg.norm(p_stop - p_end) < 1e-7
    outs = run(s, zero, 1.0, 3.5)
    assert np.linalg.norm(fk(s.q, M)[:3, 3] - p_stop) < 1e-8  # held: < 10 nm over 1 s
    assert max(np.max(np.abs(o.velocity)) for o in outs) < 1e-6


def test_joint_jog_moves_the_named_joint():
    s = Servo(model=M)
    q0 = M.ready_pose.copy()
    s.reset(q0)
    jv = np.zeros(7)
    jv[4] = 0.2

    def at(t):
        return ServoCommand(kind=CommandKind.JOINT_JOG, stamp=t, joint_velocity=jv)
    run(s, at, 1.0)
    run(s, none_cmd, 0.5, 1.0)
    dq = s.q - q0
    assert abs(dq[4] - 0.2) < 0.01  # ramps of the jerk-limited smoothing: < 0.01 rad short/long
    assert np.all(np.abs(np.delete(dq, 4)) < 1e-5)  # the pose hold after the jog: < 1e-5 rad


def test_pose_target_is_reached_within_tolerance():
    p = ServoParams()
    s = Servo(p, M)
    q0 = start_pose()
    s.reset(q0)
    T = fk(q0, M).copy()
    T[:3, 3] += [0.02, -0.01, 0.03]

    def at(t):
        return ServoCommand(kind=CommandKind.POSE, stamp=t, pose=T)
    outs = run(s, at, 3.0)
    Tf = fk(s.q, M)
    assert np.linalg.norm(Tf[:3, 3] - T[:3, 3]) <= p.pose_linear_tolerance * 1.05
    assert outs[-1].message == 'pose target reached'


# --- arm angle ----------------------------------------------------------------------------------------

def test_arm_angle_is_held_during_a_long_line_and_drifts_in_thesis_mode():
    results = {}
    for mode in ('normal', 'thesis'):
        s = Servo(ServoParams(mode=mode), M)
        q0 = start_pose(math.pi / 6, (0.6, -0.1, 0.5))
        s.reset(q0)
        run(s, twist_cmd([0.0, 0.05, 0.05, 0.0, 0.0, 0.0]), 4.0)
        results[mode] = abs(math.remainder(arm_angle(s.q, M) - math.pi / 6, 2 * math.pi))
    assert results['normal'] < 1e-4  # held to 0.006 deg over 0.28 m
    assert results['thesis'] > 0.05  # the minimum-norm solution lets the elbow drift (> 3 deg)


def test_arm_angle_follows_a_commanded_rate_with_the_flange_fixed():
    s = Servo(model=M)
    q0 = start_pose(0.5)
    s.reset(q0)
    rate = 0.2

    def at(t):
        return ServoCommand(arm_angle_rate=rate, arm_angle_rate_stamp=t)
    outs = run(s, at, 2.0)
    run(s, none_cmd, 0.5, 2.0)
    assert outs[-1].active_input == 'arm_angle_rate'
    dpsi = math.remainder(arm_angle(s.q, M) - 0.5, 2 * math.pi)
    assert abs(dpsi - rate * 2.0) < 0.01  # the rate's ramps, < 0.6 deg
    assert np.linalg.norm(fk(s.q, M)[:3, 3] - fk(q0, M)[:3, 3]) < 1e-5
    assert np.linalg.norm(fk(s.q, M)[:3, :3] - fk(q0, M)[:3, :3]) < 1e-5


# --- singularity -----------------------------------------------------------------------------------

def _radial(q):
    F = frames(q, M)
    w = F[5, :3, 3] - F[0, :3, 3]
    return w / np.linalg.norm(w)


def test_driving_into_the_stretched_elbow_decelerates_and_halts_without_a_speed_spike():
    s = Servo(model=M)
    q0 = np.radians([0.0, 30.0, 0.0, 40.0, 0.0, 60.0, 0.0])
    s.reset(q0)
    u = _radial(q0)
    outs = run(s, twist_cmd(np.r_[0.1 * u, 0, 0, 0]), 4.0)
    codes = [o.code for o in outs]
    assert ServoCode.DECELERATE_FOR_SINGULARITY in codes
    assert codes[-1] is ServoCode.HALT_FOR_SINGULARITY
    peak = max(float(np.max(np.abs(o.velocity) / M.velocity_limits)) for o in outs)
    assert peak < 1.0  # no spike: every joint stays below its velocity limit
    assert abs(math.sin(s.q[3])) > 0.05  # halted before the stretched elbow
    assert np.max(np.abs(outs[-1].velocity)) < 1e-3
    # Leaving: the opposite direction is allowed at once.
    outs2 = run(s, twist_cmd(np.r_[-0.05 * u, 0, 0, 0]), 1.0, 4.0)
    assert outs2[5].code is ServoCode.LEAVING_SINGULARITY
    assert outs2[-1].velocity_scale == 1.0
    assert abs(math.sin(s.q[3])) > abs(math.sin(outs[-1].position[3])) + 0.02


# --- joint limits, timeout, invalid input, pause ---------------------------------------------------

def test_joint_jog_stops_inside_the_joint_limit_margin():
    p = ServoParams()
    s = Servo(p, M)
    q0 = M.ready_pose.copy()
    q0[2] = M.q_max[2] - 0.3
    s.reset(q0)
    jv = np.zeros(7)
    jv[2] = 1.0

    def at(t):
        return ServoCommand(kind=CommandKind.JOINT_JOG, stamp=t, joint_velocity=jv)
    outs = run(s, at, 2.0)
    stop = M.q_max[2] - p.joint_limit_margins[2]
    assert max(o.position[2] for o in outs) <= stop + 1e-12
    assert s.q[2] > stop - 0.01  # reached the stop point
    assert ServoCode.JOINT_LIMIT in [o.code for o in outs]
    acc = np.diff([o.velocity[2] for o in outs]) / DT
    assert np.max(np.abs(acc)) <= M.acceleration_limits[2] * 1.01


def test_stale_command_halts_smoothly_within_the_limits():
    s = Servo(model=M)
    s.reset(start_pose())
    v = twist_cmd([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    run(s, v, 0.5)
    stamp = 0.5

    def stale(t):
        return ServoCommand(kind=CommandKind.TWIST, stamp=stamp, twist=np.array([0.0, 0.1, 0, 0, 0, 0]))
    outs = run(s, stale, 3.0, 0.5)
    timed_out = [o for o in outs if o.code is ServoCode.COMMAND_TIMEOUT]
    assert timed_out and outs[-1].code is ServoCode.COMMAND_TIMEOUT
    vel = np.array([o.velocity for o in outs])
    acc = np.diff(vel, axis=0) / DT
    assert np.all(np.abs(acc) <= M.acceleration_limits * 1.01)
    assert np.max(np.abs(vel[-1])) < 1e-5


def test_invalid_commands_are_refused_and_do_not_move_the_arm():
    s = Servo(model=M)
    q0 = start_pose()
    s.reset(q0)
    bad = [
        ServoCommand(kind=CommandKind.TWIST, stamp=0.0, twist=np.array([np.nan, 0, 0, 0, 0, 0])),
        ServoCommand(kind=CommandKind.TWIST, stamp=0.0, twist=np.zeros(6), frame='world'),
        ServoCommand(kind=CommandKind.JOINT_JOG, stamp=0.0, joint_velocity=np.full(7, np.inf)),
        ServoCommand(kind=CommandKind.POSE, stamp=0.0, pose=np.full((4, 4), 2.0)),
    ]
    for cmd in bad:
        out = s.step(cmd, 0.0)
        assert out.code is ServoCode.INVALID_COMMAND and out.message
    assert np.allclose(s.q, q0, atol=1e-12)


def test_pause_halts_and_resume_moves_again():
    s = Servo(model=M)
    s.reset(start_pose())
    v = twist_cmd([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    run(s, v, 0.3)
    s.set_paused(True)
    outs = run(s, v, 0.5, 0.3)
    assert outs[-1].code is ServoCode.PAUSED and np.max(np.abs(outs[-1].velocity)) < 1e-6
    s.set_paused(False)
    outs = run(s, v, 0.3, 0.8)
    assert outs[-1].code is ServoCode.OK and np.max(np.abs(outs[-1].velocity)) > 1e-3


def test_measured_state_initialises_and_resynchronises():
    s = Servo(model=M)
    out = s.step(ServoCommand(), 0.0)
    assert out.code is ServoCode.NO_JOINT_STATE
    q0 = start_pose()
    s.step(ServoCommand(), 0.0, measured=q0)
    assert np.allclose(s.q, q0)
    q1 = q0 + 0.2
    s.step(ServoCommand(), 0.002, measured=q1)
    assert np.max(np.abs(s.q - q1)) < 1e-6


def test_invalid_parameters_are_refused():
    with pytest.raises(ValueError):
        Servo(ServoParams(singularity_lower=40.0, singularity_hard=30.0), M)
    with pytest.raises(ValueError):
        Servo(ServoParams(mode='fast'), M)


def test_arm_angle_hold_yields_to_joint_speed_limits_before_the_flange_slows():
    s = Servo(model=M)
    task = np.zeros(7)
    task[0] = 0.5 * M.velocity_limits[0]
    null = np.zeros(7)
    null[0] = M.velocity_limits[0]  # task + null = 1.5 x the limit of S1
    alpha = s._null_yield(task, null)
    assert abs(alpha - 0.5) < 1e-12  # S1 exactly at its limit
    assert s._null_yield(task, 0.1 * null) == 1.0
    # dls_velocity reports the null-space part it added.
    k = servo_kinematics(start_pose(), M)
    part = np.zeros(7)
    qd, *_ = dls_velocity(k.J, np.zeros(6), 0.02, 0.02, k.J_psi, 0.2, 0.0, part)
    assert np.allclose(qd, part) and abs(k.J_psi @ part - 0.2) < 1e-9


# --- per-cycle shortcuts equal their definitions ----------------------------------------------------

def test_wrist_centre_jacobian_and_condition_match_their_definitions():
    from pa10_kinematics.servo import _wrist_condition

    rng = np.random.default_rng(9)
    worst = 0.0
    for _ in range(200):
        q = rng.uniform(M.q_min, M.q_max)
        k = servo_kinematics(q, M)
        a = k.R[:, 2]
        Jw = (k.J[:3] + np.cross(M.d_wf * a, k.J[3:], axisa=0, axisb=0, axisc=0))[:, :4]
        assert np.allclose(np.array(k.J_w), Jw, atol=1e-12)
        v = rng.normal(size=6)
        vw = v[:3] + np.cross(M.d_wf * a, v[3:])
        sv = np.linalg.svd(Jw, compute_uv=False)
        kappa_v = max(sv[0] * np.linalg.norm(np.linalg.pinv(Jw) @ vw) / np.linalg.norm(vw), 1.0)
        kw, kw_v = _wrist_condition(k.J_w, a.tolist(), M.d_wf, v.tolist())
        worst = max(worst, abs(kw / (sv[0] / sv[-1]) - 1.0), abs(kw_v / kappa_v - 1.0))
    assert worst < 1e-6  # closed-form 3x3 eigenvalues vs SVD, relative


def test_warm_started_singular_values_track_the_eigendecomposition():
    """The servo's per-cycle σ estimates (one solve, warm-started) against the exact κ of J."""
    from pa10_kinematics.servo import _condition

    s = Servo(model=M)
    s.reset(start_pose(math.pi / 6, (0.6, -0.1, 0.5)))
    cmd = twist_cmd([0.0, 0.05, 0.05, 0.0, 0.1, 0.0])
    worst = 0.0
    for i in range(1500):
        q = s.q.copy()
        out = s.step(cmd(i * DT), i * DT)
        worst = max(worst, abs(out.condition_number / _condition(jacobian(q, M)) - 1.0))
    assert worst < 2e-2  # relative (σ_max by a power step every other cycle); damping and deceleration use the exact
    # decomposition wherever they act


# --- singularities the arm angle hold can or cannot leave ------------------------------------------

def test_line_at_arm_angle_zero_is_not_decelerated_far_from_a_singularity():
    """E3c at ψ = 0: κ of J reaches ~27 (σ_min 0.07), yet the joints need 4 % of their speed."""
    s = Servo(model=M)
    p0 = np.array([0.6, -0.1, 0.5])
    s.reset(start_pose(0.0, p0))
    v = np.array([0.0, 0.02, 0.02, 0.0, 0.0, 0.0])
    outs = run(s, twist_cmd(v), 10.0)
    run(s, none_cmd, 2.0, 10.0)
    assert all(o.code is ServoCode.OK for o in outs)
    assert max(o.condition_number for o in outs) > 20.0
    assert np.linalg.norm(fk(s.q, M)[:3, 3] - (p0 + 10.0 * v[:3])) < 1e-5  # on the end point, 10 µm
    assert abs(math.remainder(arm_angle(s.q, M), 2 * math.pi)) < 1e-4


def test_held_arm_angle_into_the_fixed_psi_wrist_singularity_halts_without_a_spike():
    """E3d at ψ = 0: near the top of the circle q2 ≈ 6° and q6 ≈ 3° (S1 ∥ S3 and E2 ∥ W2), where
    holding ψ would need the wrist beyond its acceleration limit; the servo slows and halts first."""
    s = Servo(model=M)
    r, om = 0.15, 0.2 * math.pi
    s.reset(start_pose(0.0, (0.6, r, 0.6)))

    def at(t):
        v = [0.0, -r * om * math.sin(om * t), r * om * math.cos(om * t), 0.0, 0.0, 0.0]
        return ServoCommand(kind=CommandKind.TWIST, stamp=t, twist=np.array(v))
    outs = run(s, at, 3.0)
    codes = [o.code for o in outs]
    assert ServoCode.DECELERATE_FOR_SINGULARITY in codes and ServoCode.HALT_FOR_SINGULARITY in codes
    assert max(float(np.max(np.abs(o.velocity) / M.velocity_limits)) for o in outs) < 0.5
    assert max(abs(math.remainder(o.arm_angle, 2 * math.pi)) for o in outs) < 0.01  # ψ held, 0.6 deg
    assert min(o.orientation_error for o in outs) < 1e-3 and max(o.orientation_error for o in outs) < 0.01


def test_joint_limit_scale_shortcuts_equal_the_per_joint_bounds():
    """The free-zone shortcuts of the joint-limit scale give exactly the per-joint formula."""
    s = Servo(model=M)
    lo, hi, slow, vmax, amax, jmax = s._lim_lists

    def reference(q, qd, qd_cur):
        scale = 1.0
        for i in range(7):
            v = qd[i]
            if v == 0.0:
                continue
            d = max(hi[i] - q[i] if v > 0.0 else q[i] - lo[i], 0.0)
            a = 0.5 * amax[i]
            allowed = vmax[i] * d / slow[i] if d < slow[i] else vmax[i]
            rest = d - abs(qd_cur[i]) * a / jmax[i]
            brake = math.sqrt(2.0 * a * rest) if rest > 0.0 else 0.0
            allowed = min(allowed, brake, d * 0.5 * jmax[i] / amax[i])
            if allowed < abs(v) * scale:
                scale = allowed / abs(v)
        return scale

    rng = np.random.default_rng(11)
    for _ in range(3000):
        q = rng.uniform(M.q_min, M.q_max)
        if rng.random() < 0.5:
            q = M.ready_pose + rng.normal(scale=0.3, size=7)
        s.qd = rng.uniform(-1.0, 1.0, 7) * np.asarray(vmax) * rng.choice([0.1, 1.0])
        qd = (rng.normal(size=7) * np.asarray(vmax)).tolist()
        assert s._limit_scale_l(q.tolist(), qd) == pytest.approx(reference(q, qd, s.qd.tolist()), rel=1e-12, abs=0.0)
