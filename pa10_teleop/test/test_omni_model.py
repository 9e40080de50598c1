"""Device kinematics, frames and the driver families' conversions (docs/phantom_omni.md)."""

import math

import numpy as np
import pytest

from pa10_teleop import omni_model as om
from pa10_teleop.profiles import PROFILES, from_profile, profile, to_profile, vector_from_profile, vector_to_profile
from pa10_teleop.scripted import CircleScript

G0 = om.OmniGeometry(origin_hd=(0.0, 0.0, 0.0))
G = om.OmniGeometry()


def test_worked_example_position_orientation_and_tip():
    # docs/phantom_omni.md worked example: q = (20, 40, -10, 30, -20, 45) deg, o = 0.
    q = np.radians([20.0, 40.0, -10.0, 30.0, -20.0, 45.0])
    p, R = om.fk(q, G0)
    np.testing.assert_allclose(p * 1e3, [-25.296, -57.742, 103.581], atol=1e-3)
    np.testing.assert_allclose(R, [[0.6623, -0.3141, 0.6803], [0.7410, 0.4087, -0.5328],
                                   [-0.1107, 0.8569, 0.5034]], atol=1e-4)
    np.testing.assert_allclose((p + 0.039 * R[:, 0]) * 1e3, [0.533, -28.842, 99.264], atol=1e-3)


def test_inkwell_prediction_with_the_touch_origin():
    p, _ = om.fk(np.radians([0.0, 15.0, -36.0, 0.0, 45.0, 0.0]), G)
    np.testing.assert_allclose(p * 1e3, [87.33, 0.0, -66.63], atol=0.02)


def test_ik_inverts_fk_inside_the_ranges():
    rng = np.random.default_rng(3)
    for _ in range(500):
        q = rng.uniform(G.q_min, G.q_max)
        q, _ = om.clamp_joints(q, G)
        p, R = om.fk(q, G)
        q2, exact = om.ik(p, R, G)
        assert exact
        np.testing.assert_allclose(q2, q, atol=1e-9)


def test_unreachable_point_is_projected_and_flagged():
    q, exact = om.ik(np.array([0.5, 0.0, 0.0]), np.eye(3), G)
    assert not exact
    assert np.all(q >= np.array(G.q_min) - 1e-12) and np.all(q <= np.array(G.q_max) + 1e-12)


def test_elbow_coupling_lowers_the_elbow_limit_at_a_high_shoulder():
    q, limited = om.clamp_joints(np.radians([0.0, 100.0, 70.0, 0, 0, 0]), G)
    assert limited and math.degrees(q[2]) == pytest.approx(50.0)


def test_pa10_circle_stays_inside_the_joint_ranges():
    c = CircleScript()
    for t in np.linspace(0.0, 10.0, 200):
        _, exact = om.ik(c.position(t), np.eye(3), G)
        assert exact, t


def test_frame_matrices_are_proper_rotations_and_consistent():
    for M in (om.C_BASE_HD, om.R_DRV_HD, om.R_BASE_DRV):
        np.testing.assert_allclose(M @ M.T, np.eye(3), atol=0)
        assert np.linalg.det(M) == pytest.approx(1.0)
    np.testing.assert_allclose(om.C_BASE_HD @ [1.0, 2.0, 3.0], [-3.0, -1.0, 2.0])


@pytest.mark.parametrize('name', sorted(PROFILES))
def test_every_profile_round_trips_a_pose_to_a_micrometre(name):
    prof = profile(name)
    q = np.radians([10.0, 35.0, -5.0, 20.0, -10.0, 30.0])
    p, R = om.fk(q, G)
    pp, RR = to_profile(prof, p, R)
    p2, R2 = from_profile(prof, pp, RR)
    assert np.linalg.norm(p2 - p) < 1e-6
    np.testing.assert_allclose(R2, R, atol=1e-12)
    f = np.array([0.3, -0.2, 0.1])
    np.testing.assert_allclose(vector_from_profile(prof, vector_to_profile(prof, f)), f, atol=1e-15)


def test_profile_axes_and_units():
    p = np.array([0.01, 0.02, 0.03])  # forward, left, up in omni_base
    hd, _ = to_profile(profile('saw'), p, np.eye(3))
    np.testing.assert_allclose(hd, [-0.02, 0.03, -0.01])  # x right, y up, z toward the operator
    mm, _ = to_profile(profile('geomagic_control'), p, np.eye(3))
    np.testing.assert_allclose(mm, [-20.0, 30.0, -10.0])
    drv, _ = to_profile(profile('omni_msgs'), p, np.eye(3))
    np.testing.assert_allclose(drv, [-0.02, 0.01, 0.03])  # x right, y away, z up
    km, _ = to_profile(profile('omni_msgs'), p, np.eye(3), length_unit=1e3)
    np.testing.assert_allclose(km, drv * 1e-3)


def test_omni_msgs_orientation_quirk():
    # the published quaternion is R_hd · Rz(-90°), not the rotation in omni_drv axes
    _, R = to_profile(profile('omni_msgs'), np.zeros(3), np.eye(3))
    np.testing.assert_allclose(R, om.rot_z(-math.pi / 2), atol=1e-15)


def test_driver_joint_conventions_invert():
    q = np.radians([10.0, 35.0, -5.0, 20.0, -10.0, 30.0])
    for fam in ('saw', 'omni_msgs', 'geomagic_control'):
        np.testing.assert_allclose(om.joints_from_driver(om.driver_joint_positions(q, fam), fam), q, atol=1e-12)
    th = om.openhaptics_angles(q)
    assert om.driver_joint_positions(q, 'omni_msgs')[3] == pytest.approx(math.pi - th[3])
