"""FK, Jacobian and arm angle against an independent implementation of pa10_model.md sections 1-4.

Tolerances: FK and Jacobian agree with the reference to 1e-12 (both are exact; only round-off
differs); the Jacobian agrees with central finite differences of fk to 1e-6 (step 1e-6, error
O(h²) plus round-off / h).
"""

import math

import numpy as np
import pytest

from pa10_kinematics import InputError, SingularityError, arm_angle, fk, frames, jacobian, load_model, wrist_centre

MODEL = load_model()
RNG = np.random.default_rng(20071)


def random_q(n):
    return RNG.uniform(MODEL.q_min, MODEL.q_max, size=(n, 7))


# --- independent reference: the DH table of pa10_model.md 1.1, written from scratch -------------

def ref_dh(theta, d, alpha):
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    Rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    Tz = np.eye(4)
    Tz[2, 3] = d
    Rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
    return Rz @ Tz @ Rx


def ref_frames(q, d_bs=0.317, d_se=0.450, d_ew=0.480, d_wf=0.070):
    table = [(-math.pi / 2, 0), (math.pi / 2, 0), (-math.pi / 2, d_se), (math.pi / 2, 0),
             (-math.pi / 2, d_ew), (math.pi / 2, 0), (0.0, 0)]
    T = np.eye(4)
    T[2, 3] = d_bs
    out = [T]
    for qi, (alpha, d) in zip(q, table):
        T = T @ ref_dh(qi, d, alpha)
        out.append(T)
    Tw = np.eye(4)
    Tw[2, 3] = d_wf
    out.append(T @ Tw)
    return out


def ref_jacobian(q):
    F = ref_frames(q)
    p = F[8][:3, 3]
    cols = []
    for i in range(7):
        z, o = F[i][:3, 2], F[i][:3, 3]
        cols.append(np.concatenate([np.cross(z, p - o), z]))
    return np.array(cols).T


def ref_ik(T, psi, gc=(1, 1, 1), d_bs=0.317, d_se=0.450, d_ew=0.480, d_wf=0.070):
    """pa10_model.md section 4, transcribed line by line (the test's own copy)."""
    g2, g4, g6 = gc
    R, p = T[:3, :3], T[:3, 3]
    p_w = p - d_wf * R[:, 2] - np.array([0, 0, d_bs])
    d = np.linalg.norm(p_w)
    n = p_w / d
    c4 = (d * d - d_se**2 - d_ew**2) / (2 * d_se * d_ew)
    t4r = math.acos(c4)
    t1 = math.atan2(p_w[1], p_w[0])
    t2 = math.atan2(math.hypot(p_w[0], p_w[1]), p_w[2]) - math.atan2(d_ew * math.sin(t4r), d_se + d_ew * math.cos(t4r))
    pe_ref = d_se * np.array([math.cos(t1) * math.sin(t2), math.sin(t1) * math.sin(t2), math.cos(t2)])
    # Rodrigues
    pe = (pe_ref * math.cos(psi) + np.cross(n, pe_ref) * math.sin(psi) + n * (n @ pe_ref) * (1 - math.cos(psi)))
    q1 = math.atan2(g2 * pe[1], g2 * pe[0])
    q2 = g2 * math.atan2(math.hypot(pe[0], pe[1]), pe[2])
    q4 = g4 * t4r
    F = ref_frames([q1, q2, 0, q4, 0, 0, 0], d_bs, d_se, d_ew, d_wf)
    z2 = F[2][:3, 2]
    a = d_ew * F[4][:3, 2]
    b = p_w - pe
    q3 = math.atan2(z2 @ np.cross(a, b), a @ b - (z2 @ a) * (z2 @ b))
    R04 = ref_frames([q1, q2, q3, q4, 0, 0, 0], d_bs, d_se, d_ew, d_wf)[4][:3, :3]
    W = R04.T @ R
    q5 = math.atan2(g6 * W[1, 2], g6 * W[0, 2])
    q6 = math.atan2(W[0, 2] * math.cos(q5) + W[1, 2] * math.sin(q5), W[2, 2])
    q7 = math.atan2(-W[0, 0] * math.sin(q5) + W[1, 0] * math.cos(q5), -W[0, 1] * math.sin(q5) + W[1, 1] * math.cos(q5))
    return np.array([q1, q2, q3, q4, q5, q6, q7])


# --- tests -------------------------------------------------------------------------------------

def test_home_pose_points_straight_up():
    T = fk(np.zeros(7))
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], [0, 0, 0.317 + 0.450 + 0.480 + 0.070], atol=1e-15)


def test_fk_of_every_frame_matches_the_dh_reference():
    for q in random_q(200):
        F = frames(q)
        for k, Tk in enumerate(ref_frames(q)):
            np.testing.assert_allclose(F[k], Tk, atol=1e-12, err_msg=f'frame {k}')


def test_batch_fk_matches_single():
    qs = random_q(50)
    Tb = fk(qs)
    for q, T in zip(qs, Tb):
        np.testing.assert_allclose(T, fk(q), atol=1e-14)


def test_jacobian_matches_reference():
    for q in random_q(200):
        np.testing.assert_allclose(jacobian(q), ref_jacobian(q), atol=1e-12)


def test_jacobian_matches_finite_differences_of_fk():
    h = 1e-6
    for q in random_q(50):
        J = jacobian(q)
        T0 = fk(q)
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = h
            Tp, Tm = fk(q + dq), fk(q - dq)
            v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T  # = [ω]×
            w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
            np.testing.assert_allclose(J[:3, i], v, atol=1e-6)
            np.testing.assert_allclose(J[3:, i], w, atol=1e-6)


def test_flange_jacobian_is_the_wrist_jacobian_with_the_lever_arm():
    for q in random_q(20):
        F = frames(q)
        a = F[8][:3, 2]
        r = MODEL.d_wf * a
        skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        Jw = ref_jacobian(q)
        # wrist Jacobian: linear part about the wrist centre
        Jwrist = Jw.copy()
        Jwrist[:3] = Jw[:3] + skew @ Jw[3:]
        M = np.block([[np.eye(3), -skew], [np.zeros((3, 3)), np.eye(3)]])
        np.testing.assert_allclose(M @ Jwrist, jacobian(q), atol=1e-12)
        np.testing.assert_allclose(Jwrist[:3, 4:], 0, atol=1e-12)


def test_home_jacobian_has_rank_3():
    assert np.linalg.matrix_rank(jacobian(np.zeros(7)), tol=1e-9) == 3
    assert np.linalg.matrix_rank(jacobian(MODEL.ready_pose), tol=1e-9) == 6


def test_arm_angle_of_ik_solutions_returns_psi():
    """arm_angle(ik(T, ψ)) == ψ for every GC, at the thesis's four arm angles and random ones."""
    count = 0
    for q in random_q(300):
        if abs(math.sin(q[3])) < 0.05:
            continue
        T = fk(q)
        for psi in [0.0, math.pi / 6, math.pi / 3, math.pi / 2, *RNG.uniform(-math.pi, math.pi, 2)]:
            for gc in [(1, 1, 1), (-1, 1, 1), (1, -1, 1), (1, 1, -1), (-1, -1, -1)]:
                qs = ref_ik(T, psi, gc)
                np.testing.assert_allclose(fk(qs), T, atol=1e-9)
                got = arm_angle(qs)
                assert abs(math.remainder(got - psi, 2 * math.pi)) < 1e-9, (psi, gc, got)
                count += 1
    assert count > 1000


def test_arm_angle_zero_means_q3_zero():
    for q in random_q(100):
        q[2] = 0.0
        if abs(math.sin(q[3])) < 0.05 or q[3] < 0:
            continue
        # q3 = 0 with the elbow bent positively: the reference plane itself (psi = 0), or the
        # opposite shoulder branch, which lies in the same plane (psi = 0 or pi).
        psi = arm_angle(q)
        assert min(abs(psi), abs(abs(psi) - math.pi)) < 1e-9


def test_arm_angle_singular_sets_are_reported():
    q = MODEL.ready_pose.copy()
    q[3] = 0.0
    with pytest.raises(SingularityError) as e:
        arm_angle(q)
    assert e.value.kind == 'elbow'
    # Wrist centre on the S1 axis: with q3 = 0 the upper arm leans back by the angle that cancels
    # the forearm's horizontal reach.
    q4 = 1.0
    for sign in (1, -1):
        q2 = sign * math.atan2(MODEL.d_ew * math.sin(q4), MODEL.d_se + MODEL.d_ew * math.cos(q4))
        q = np.array([0.3, q2, 0.0, q4, 0.2, 0.7, 0.1])
        if np.hypot(*wrist_centre(q)[:2]) < 1e-12:
            break
    assert np.hypot(*wrist_centre(q)[:2]) < 1e-12
    with pytest.raises(SingularityError) as e:
        arm_angle(q)
    assert e.value.kind == 'shoulder'


@pytest.mark.parametrize('bad', [np.zeros(6), np.zeros((7, 1)), [0, 0, 0, float('nan'), 0, 0, 0],
                                 [0, 0, 0, 0, float('inf'), 0, 0], 'abc'])
def test_bad_q_is_a_value_error(bad):
    for f in (fk, jacobian, arm_angle):
        with pytest.raises(ValueError):
            f(bad)
    with pytest.raises(InputError):
        fk(bad)
