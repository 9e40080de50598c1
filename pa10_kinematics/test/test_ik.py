"""Analytic IK (ik.py, ik_batch.py) against FK, the arm-angle definition and an independent transcription.

Tolerances: FK(IK(T)) reproduces T to 1e-9 (m and rotation-matrix entries) away from the singular
sets (|sin q4|, |sin q6|, the wrist's and the elbow's distance from the S1 axis all > 0.05); the
transcription ``ref_ik`` of test_kinematics.py agrees to 1e-9 rad modulo 2π. Interval tests keep
1e-7 rad away from interval ends (the roots are exact to round-off, ~1e-13).
"""

import importlib.util
import math
import os

import numpy as np
import pytest

from pa10_kinematics import (
    IKCode,
    IKError,
    Pa10Error,
    arm_angle,
    feasible_arm_angles,
    fk,
    global_configuration,
    ik,
    ik_all,
    ik_batch,
    ik_batch_all,
    ik_nearest,
    ik_path,
    limit_margin,
    load_model,
    max_margin_arm_angle,
    wrap_to_limits,
    wrist_centre,
)
from pa10_kinematics.ik import ALL_CONFIGURATIONS
from pa10_kinematics.ik_batch import max_joint_step
from pa10_kinematics.paths import EXPERIMENT_ARM_ANGLES, FORWARD_ROTATION, e1_circle

MODEL = load_model()
RNG = np.random.default_rng(3141)
PSIS = (0.0, math.pi / 6, math.pi / 3, math.pi / 2, -2.5, 3.0)


def _load_ref_ik():
    spec = importlib.util.spec_from_file_location(
        'pa10_test_kinematics_ref', os.path.join(os.path.dirname(__file__), 'test_kinematics.py'))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.ref_ik


ref_ik = _load_ref_ik()


def regular_q(n, model=MODEL, rng=RNG):
    """Random within-limit configurations away from every singular set."""
    out = []
    while len(out) < n:
        q = rng.uniform(model.q_min, model.q_max)
        w = wrist_centre(q, model)
        elbow_rho = abs(math.sin(q[1]))
        if min(abs(math.sin(q[3])), abs(math.sin(q[5])), math.hypot(w[0], w[1]), elbow_rho) > 0.05:
            out.append(q)
    return np.array(out)


def circ_diff(a, b):
    return np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)


def not_near_singular(q):
    return abs(math.sin(q[5])) > 1e-3 and abs(math.sin(q[1])) > 1e-3


# --- round trip and agreement with the independent transcription ------------------------------

def test_fk_of_ik_reproduces_the_pose_for_every_psi_and_configuration():
    worst, count = 0.0, 0
    for q0 in regular_q(150):
        T = fk(q0)
        for psi in PSIS:
            for gc in ALL_CONFIGURATIONS:
                q = ik(T, psi, gc, check_limits=False)
                if not not_near_singular(q):
                    continue
                worst = max(worst, float(np.abs(fk(q) - T).max()))
                assert global_configuration(q) == gc
                assert abs(math.remainder(arm_angle(q) - psi, 2 * math.pi)) < 1e-9
                count += 1
    assert count > 6000
    assert worst <= 1e-9, worst


def test_ik_agrees_with_the_transcription_of_the_spec():
    for q0 in regular_q(60):
        T = fk(q0)
        for psi in PSIS:
            for gc in ALL_CONFIGURATIONS:
                q = ik(T, psi, gc, check_limits=False)
                assert circ_diff(q, ref_ik(T, psi, gc)).max() < 1e-9


def test_ik_recovers_the_configuration_it_came_from():
    for q0 in regular_q(200):
        q = ik(fk(q0), arm_angle(q0), global_configuration(q0), seed=q0)
        np.testing.assert_allclose(q, q0, atol=1e-9)


def test_other_model_presets_and_overrides():
    for model in (load_model('pa10_choreonoid'), load_model(d_se=0.4, d_ew=0.55, d_wf=0.1)):
        for q0 in regular_q(30, model):
            T = fk(q0, model)
            q = ik(T, 0.7, (1, -1, 1), model=model, check_limits=False)
            np.testing.assert_allclose(fk(q, model), T, atol=1e-9)
            q = ik(T, arm_angle(q0, model), global_configuration(q0), seed=q0, model=model)
            np.testing.assert_allclose(q, q0, atol=1e-9)


# --- configurations and representatives -----------------------------------------------------

def test_all_eight_configurations_share_the_elbow_and_obey_the_flip_relations():
    for q0 in regular_q(40):
        T = fk(q0)
        sols = ik_all(T, 0.4, check_limits=False)
        assert [s.configuration for s in sols] == list(range(8))
        Q = np.array([s.q for s in sols])
        for s in sols:
            np.testing.assert_allclose(fk(s.q), T, atol=1e-9)
            assert global_configuration(s.q) == s.gc
        # shoulder flip: index bit 0 -> (q1 + pi, -q2), q4..q7 unchanged (the elbow stays put)
        np.testing.assert_allclose(circ_diff(Q[1, 0], Q[0, 0] + math.pi), 0, atol=1e-9)
        np.testing.assert_allclose(Q[1, 1], -Q[0, 1], atol=1e-9)
        np.testing.assert_allclose(circ_diff(Q[1, 3:], Q[0, 3:]), 0, atol=1e-9)
        # elbow flip: bit 1 -> q4 -> -q4
        np.testing.assert_allclose(Q[2, 3], -Q[0, 3], atol=1e-12)
        # wrist flip: bit 2 -> (q5 + pi, -q6, q7 + pi), q1..q4 unchanged
        np.testing.assert_allclose(circ_diff(Q[4, :4], Q[0, :4]), 0, atol=1e-9)
        np.testing.assert_allclose(circ_diff(Q[4, 4], Q[0, 4] + math.pi), 0, atol=1e-9)
        np.testing.assert_allclose(Q[4, 5], -Q[0, 5], atol=1e-9)
        np.testing.assert_allclose(circ_diff(Q[4, 6], Q[0, 6] + math.pi), 0, atol=1e-9)


def test_representatives_beyond_pi_follow_the_seed():
    q0 = MODEL.ready_pose.copy()
    q0[4], q0[6] = math.radians(230.0), math.radians(-200.0)  # E2, W2 range is +-255 deg
    T, psi, gc = fk(q0), arm_angle(q0), global_configuration(q0)
    np.testing.assert_allclose(ik(T, psi, gc, seed=q0), q0, atol=1e-9)
    q = ik(T, psi, gc)  # no seed: nearest zero
    np.testing.assert_allclose(q[[4, 6]], [math.radians(230.0 - 360.0), math.radians(160.0)], atol=1e-9)
    np.testing.assert_allclose(wrap_to_limits(q, seed=q0), q0, atol=1e-9)
    # a seed far outside the range still yields an in-range representative
    far = q0 + 4 * math.pi
    assert np.all(MODEL.within_limits(ik(T, psi, gc, seed=far)))


def test_solution_is_returned_inside_the_joint_ranges():
    for q0 in regular_q(100):
        T = fk(q0)
        for s in ik_all(T, arm_angle(q0)):
            if s.ok:
                assert np.all(MODEL.within_limits(s.q))
            else:
                assert s.error.code in (IKCode.JOINT_LIMITS, IKCode.SINGULAR)


# --- feasible arm-angle intervals -----------------------------------------------------------

def test_feasible_intervals_are_exact():
    """psi inside an interval -> within-limit solution; outside -> JOINT_LIMITS (property test)."""
    inside = outside = 0
    for q0 in regular_q(120):
        T = fk(q0)
        for gc in ALL_CONFIGURATIONS:
            iv = feasible_arm_angles(T, gc)
            assert iv == sorted(iv)
            for a, b in iv:
                assert -math.pi <= a < b <= math.pi
            for psi in RNG.uniform(-math.pi, math.pi, 16):
                if any(abs(psi - e) < 1e-7 for ab in iv for e in ab):
                    continue
                expect = any(a < psi < b for a, b in iv)
                try:
                    q = ik(T, psi, gc)
                    got = True
                    assert np.all(MODEL.within_limits(q))
                except IKError as e:
                    if e.code == IKCode.SINGULAR:
                        continue
                    assert e.code == IKCode.JOINT_LIMITS
                    got = False
                assert got == expect, (gc, psi, iv)
                inside += got
                outside += not got
    assert inside > 1000 and outside > 1000


def test_interval_ends_are_limit_contacts():
    checked = 0
    for q0 in regular_q(40):
        T = fk(q0)
        for gc in ALL_CONFIGURATIONS:
            for a, b in feasible_arm_angles(T, gc):
                for e in (a, b):
                    if abs(abs(e) - math.pi) < 1e-12:
                        continue  # the circle's cut, not a limit
                    q = ik(T, e, gc, check_limits=False)
                    gap = np.minimum(np.abs(q - MODEL.q_min), np.abs(q - MODEL.q_max)).min()
                    assert gap < 1e-8, (e, gap)
                    checked += 1
    assert checked > 50


def test_reachable_without_limits_gives_full_circle_and_unreachable_q4_gives_none():
    wide = load_model(position_limits_deg=[359.0] * 7)
    q0 = regular_q(1)[0]
    assert feasible_arm_angles(fk(q0, wide), (1, 1, 1), wide) in ([(-math.pi, math.pi)], )
    q = MODEL.ready_pose.copy()
    q[3] = math.radians(150.0)  # beyond the E1 limit of 137 deg
    T = fk(q)
    assert feasible_arm_angles(T, (1, 1, 1)) == []
    with pytest.raises(IKError) as e:
        ik(T, 0.0)
    assert e.value.code == IKCode.JOINT_LIMITS and 3 in e.value.joints
    with pytest.raises(IKError) as e:
        max_margin_arm_angle(T)
    assert e.value.code == IKCode.JOINT_LIMITS


def test_max_margin_arm_angle_is_the_best_on_a_dense_grid():
    for q0 in regular_q(15):
        T = fk(q0)
        for gc in ((1, 1, 1), (-1, 1, -1)):
            if not feasible_arm_angles(T, gc):
                continue
            psi, m = max_margin_arm_angle(T, gc)
            q = ik(T, psi, gc)
            assert limit_margin(q) == pytest.approx(m, abs=1e-9)
            best_grid = -np.inf
            for p in np.linspace(-math.pi, math.pi, 3001):
                try:
                    best_grid = max(best_grid, limit_margin(ik(T, p, gc, check_limits=False)))
                except IKError:
                    pass
            assert m >= best_grid - 1e-9


def test_limit_margin_values():
    assert limit_margin(np.zeros(7)) == pytest.approx(1.0)
    q = np.zeros(7)
    q[1] = MODEL.q_max[1]
    assert limit_margin(q) == pytest.approx(0.0, abs=1e-12)
    q[1] = MODEL.q_max[1] + 0.1
    assert limit_margin(q) < 0


# --- nearest to a seed, paths ----------------------------------------------------------------

def test_nearest_to_seed_picks_the_seed_configuration_and_arm_angle():
    for q0 in regular_q(60):
        seed = q0 + RNG.normal(0, 0.01, 7)
        sol = ik_nearest(fk(q0), seed)
        assert sol.gc == global_configuration(q0)
        assert np.abs(sol.q - q0).max() < 0.1
        np.testing.assert_allclose(fk(sol.q), fk(q0), atol=1e-9)
        # fixed psi and configuration: the exact original
        sol = ik_nearest(fk(q0), seed, psi=arm_angle(q0), gc=global_configuration(q0))
        np.testing.assert_allclose(sol.q, q0, atol=1e-9)


def test_nearest_to_seed_is_continuous_along_the_e1_circle():
    _, poses = e1_circle(dt=0.05)
    seed = ik(poses[0], math.pi / 3)
    path = [seed]
    for T in poses[1:]:
        sol = ik_nearest(T, path[-1])
        path.append(sol.q)
    path = np.array(path)
    assert max_joint_step(path) < 0.05
    assert np.abs(np.array([arm_angle(q) for q in path]) - math.pi / 3).max() < 1e-6


def test_e1_circle_geometry_and_feasibility():
    t, T = e1_circle()
    assert T.shape == (1001, 4, 4) and t[-1] == pytest.approx(10.0)
    np.testing.assert_allclose(T[0, :3, 3], [0.6, 0.2, 0.6])
    np.testing.assert_allclose(T[250, :3, 3], [0.6, 0.0, 0.8], atol=1e-12)  # a quarter turn: +z (CCW from +x)
    np.testing.assert_allclose(T[:, :3, :3], np.broadcast_to(FORWARD_ROTATION, (1001, 3, 3)))
    for psi in EXPERIMENT_ARM_ANGLES:
        res = ik_path(T, psi)
        assert np.all(res.ok)
        np.testing.assert_allclose(fk(res.q), T, atol=1e-9)
        # continuous: every step within the joint's speed limit over 10 ms (E2/W2 are fast near the
        # wrist singularity at psi = pi/6, where q6 comes within 2.4 deg of zero)
        assert np.all(np.abs(np.diff(res.q, axis=0)).max(axis=0) <= MODEL.velocity_limits * 0.010)


# --- batch -----------------------------------------------------------------------------------

def test_batch_equals_single_including_error_codes():
    qs = RNG.uniform(MODEL.q_min, MODEL.q_max, size=(400, 7))
    T = fk(qs)
    T[5, 0, 3] = 3.0  # unreachable
    T[6, 0, 0] = np.nan  # invalid
    T[7] = fk(np.zeros(7))  # stretched: singular
    psi = RNG.uniform(-math.pi, math.pi, 400)
    seed = RNG.uniform(MODEL.q_min, MODEL.q_max, size=(400, 7))
    for gc in ALL_CONFIGURATIONS:
        res = ik_batch(T, psi, gc, seed=seed)
        for i in range(len(T)):
            try:
                q = ik(T[i], psi[i], gc, seed=seed[i])
            except IKError as e:
                assert res.code[i] == e.code, (i, gc)
                assert np.all(np.isnan(res.q[i]))
                continue
            assert res.code[i] == IKCode.OK
            np.testing.assert_allclose(res.q[i], q, atol=1e-12)
    assert res.code[5] == IKCode.UNREACHABLE and res.code[6] == IKCode.INVALID_INPUT
    assert res.code[7] == IKCode.SINGULAR
    allres = ik_batch_all(T, psi)
    assert allres.q.shape == (400, 8, 7)
    for k, gc in enumerate(ALL_CONFIGURATIONS):
        np.testing.assert_array_equal(allres.code[:, k], ik_batch(T, psi, gc).code)
        np.testing.assert_allclose(allres.q[:, k], ik_batch(T, psi, gc).q, atol=1e-12)


def test_batch_with_per_row_configurations_and_shape_errors():
    qs = regular_q(50)
    gcs = np.array([global_configuration(q) for q in qs])
    psis = np.array([arm_angle(q) for q in qs])
    res = ik_batch(fk(qs), psis, gcs, seed=qs)
    np.testing.assert_allclose(res.q, qs, atol=1e-9)
    with pytest.raises(IKError) as e:
        ik_batch(np.zeros((3, 3, 3)), 0.0)
    assert e.value.code == IKCode.INVALID_INPUT
    with pytest.raises(IKError):
        ik_batch(fk(qs), np.zeros(3))
    with pytest.raises(IKError):
        ik_batch(fk(qs), 0.0, gc=(1, 0, 1))


# --- every failure is specific ---------------------------------------------------------------

def _code(fn, *args, **kw):
    with pytest.raises(IKError) as e:
        fn(*args, **kw)
    return e.value


def test_unreachable():
    T = np.eye(4)
    T[:3, 3] = [2.0, 0.0, 0.5]
    e = _code(ik, T, 0.0)
    assert e.code == IKCode.UNREACHABLE and e.data['distance'] > MODEL.reach
    T[:3, 3] = [0.0, 0.01, MODEL.d_bs + MODEL.d_wf + 0.01]  # wrist centre too close to the shoulder
    assert _code(ik, T, 0.0).code == IKCode.UNREACHABLE
    assert _code(feasible_arm_angles, T).code == IKCode.UNREACHABLE


def test_joint_limits_name_the_joints():
    q0 = regular_q(1)[0]
    for q0 in regular_q(50):
        T = fk(q0)
        iv = feasible_arm_angles(T)
        if iv and iv != [(-math.pi, math.pi)]:
            break
    psi = math.remainder(iv[0][0] - 1e-3, 2 * math.pi)
    e = _code(ik, T, psi)
    assert e.code == IKCode.JOINT_LIMITS and e.joints
    q = e.data['q']
    for j in e.joints:
        assert not MODEL.q_min[j] <= q[j] <= MODEL.q_max[j]
        assert MODEL.joint_names[j] in e.message
    np.testing.assert_allclose(fk(q), T, atol=1e-9)  # the solution itself is still exact


def test_singular_elbow_stretched():
    e = _code(ik, fk(np.zeros(7)), 0.0)
    assert e.code == IKCode.SINGULAR and e.kind == 'elbow'


def test_singular_wrist_on_the_s1_axis():
    q4 = 1.0
    q2 = math.atan2(MODEL.d_ew * math.sin(q4), MODEL.d_se + MODEL.d_ew * math.cos(q4))
    q = np.array([0.3, -q2, 0.0, q4, 0.2, 0.7, 0.1])
    assert np.hypot(*wrist_centre(q)[:2]) < 1e-12
    e = _code(ik, fk(q), 0.0)
    assert e.code == IKCode.SINGULAR and e.kind == 'shoulder'
    assert _code(feasible_arm_angles, fk(q)).kind == 'shoulder'


def test_singular_elbow_on_the_s1_axis():
    q = np.array([0.4, 0.0, 0.3, 1.1, 0.2, 0.9, 0.1])
    e = _code(ik, fk(q), arm_angle(q), global_configuration(q))
    assert e.code == IKCode.SINGULAR and e.kind == 'elbow_on_axis'


def test_singular_wrist_sin_q6_zero():
    q = np.array([0.4, 0.5, 0.3, 1.1, 0.2, 0.0, 0.1])
    e = _code(ik, fk(q), arm_angle(q))
    assert e.code == IKCode.SINGULAR and e.kind == 'wrist'


@pytest.mark.parametrize('kwargs', [
    {'T': np.full((4, 4), np.nan)},
    {'T': np.eye(3)},
    {'T': 'pose'},
    {'T': np.diag([1.0, 1.0, -1.0, 1.0])},  # improper rotation
    {'T': np.diag([2.0, 1.0, 1.0, 1.0])},  # not orthonormal
    {'psi': float('nan')},
    {'psi': 'a'},
    {'gc': (1, 0, 1)},
    {'gc': (1, 1)},
    {'seed': np.zeros(6)},
    {'seed': [0, 0, 0, float('inf'), 0, 0, 0]},
])
def test_invalid_input(kwargs):
    args = {'T': fk(MODEL.ready_pose), 'psi': 0.1, 'gc': (1, 1, 1), 'seed': None} | kwargs
    e = _code(ik, args['T'], args['psi'], args['gc'], args['seed'])
    assert e.code == IKCode.INVALID_INPUT and e.message


def test_error_tree_and_codes():
    e = _code(ik, fk(np.zeros(7)), 0.0)
    assert isinstance(e, Pa10Error) and isinstance(e, ValueError)
    assert [int(c) for c in IKCode] == [0, 1, 2, 3, 4]
    assert [c.name for c in IKCode] == ['OK', 'UNREACHABLE', 'JOINT_LIMITS', 'SINGULAR', 'INVALID_INPUT']
    assert 'SINGULAR' in repr(e) and "'elbow'" in repr(e)


# --- solve_ik: the SolveIK semantics, ROS-free ------------------------------------------------

def test_solve_ik_modes():
    from pa10_kinematics.ik import FIXED, MAX_LIMIT_MARGIN, NEAREST_TO_SEED, solve_ik

    for q0 in regular_q(20):
        T, psi0, gc0 = fk(q0), arm_angle(q0), global_configuration(q0)
        idx = ALL_CONFIGURATIONS.index(gc0)
        if not np.all(MODEL.within_limits(q0)):
            continue
        res = solve_ik(T, FIXED, psi0, idx, q0)
        np.testing.assert_allclose(res.solution.q, q0, atol=1e-9)
        assert res.feasible == feasible_arm_angles(T, gc0)
        assert res.margin == pytest.approx(limit_margin(q0))
        res = solve_ik(T, NEAREST_TO_SEED, 0.0, -1, q0)
        np.testing.assert_allclose(res.solution.q, q0, atol=1e-9)
        res = solve_ik(T, MAX_LIMIT_MARGIN, 0.0, -1)
        best = max(max_margin_arm_angle(T, g)[1] for g in ALL_CONFIGURATIONS if feasible_arm_angles(T, g))
        assert res.margin == pytest.approx(best, abs=1e-6)
        # any configuration at a fixed psi: nearest zero without a seed
        res = solve_ik(T, FIXED, psi0, -1)
        cands = [s.q for s in ik_all(T, psi0) if s.ok]
        assert np.linalg.norm(res.solution.q) == pytest.approx(min(np.linalg.norm(c) for c in cands))


def test_solve_ik_rejects_malformed_requests():
    from pa10_kinematics.ik import NEAREST_TO_SEED, solve_ik

    T = fk(MODEL.ready_pose)
    for kw in ({'mode': 3}, {'configuration': 8}, {'configuration': -2}, {'mode': NEAREST_TO_SEED},
               {'seed': np.zeros(5)}, {'psi': math.inf}):
        assert _code(solve_ik, T, **kw).code == IKCode.INVALID_INPUT


def test_kinematic_summary():
    from pa10_kinematics import jacobian, manipulability
    from pa10_kinematics.state import kinematic_summary

    q = regular_q(1)[0]
    s = kinematic_summary(q)
    np.testing.assert_allclose(s.flange, fk(q), atol=1e-15)
    np.testing.assert_allclose(s.jacobian, jacobian(q), atol=1e-15)
    assert s.manipulability == pytest.approx(manipulability(jacobian(q)), rel=1e-9)
    assert s.arm_angle == pytest.approx(arm_angle(q)) and s.arm_angle_valid
    assert not (s.near_elbow or s.near_wrist or s.near_shoulder)
    h = kinematic_summary(np.zeros(7))
    assert not h.arm_angle_valid and h.near_elbow and h.near_wrist and h.near_shoulder
    assert h.singular_values[-1] < 1e-12
