"""The generated URDF: structure, limits, valid inertias, and pinocchio FK equal to the DH FK."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from pa10_kinematics import fk, frames, load_model
from pa10_kinematics.urdf import armature, pinocchio_model, urdf_string

RNG = np.random.default_rng(7)


def test_urdf_structure_and_limits():
    m = load_model()
    root = ET.fromstring(urdf_string(m))
    links = [link.get('name') for link in root.findall('link')]
    assert links[0] == 'pa10_base_link' and links[-1] == 'pa10_flange'
    joints = [j for j in root.findall('joint') if j.get('type') == 'revolute']
    assert [j.get('name') for j in joints] == list(m.joint_names)
    for j, lo, hi, v, e in zip(joints, m.q_min, m.q_max, m.velocity_limits, m.effort_limits):
        lim = j.find('limit')
        assert float(lim.get('lower')) == np.float64(f'{lo:.10g}')
        assert abs(float(lim.get('upper')) - hi) < 1e-9
        assert abs(float(lim.get('velocity')) - v) < 1e-9 and abs(float(lim.get('effort')) - e) < 1e-9


def test_urdf_inertias_are_physically_valid():
    root = ET.fromstring(urdf_string())
    for link in root.findall('link'):
        inertia = link.find('inertial/inertia')
        if inertia is None:
            continue
        ixx, iyy, izz = (float(inertia.get(k)) for k in ('ixx', 'iyy', 'izz'))
        assert ixx > 0 and iyy > 0 and izz > 0
        assert ixx + iyy >= izz and ixx + izz >= iyy and iyy + izz >= ixx, link.get('name')


def test_pinocchio_from_urdf_matches_dh_fk():
    m = load_model()
    pm = pin.buildModelFromXML(urdf_string(m))
    data = pm.createData()
    fid = pm.getFrameId('pa10_flange')
    assert pm.nq == 7
    for _ in range(100):
        q = RNG.uniform(m.q_min, m.q_max)
        pin.framesForwardKinematics(pm, data, q)
        np.testing.assert_allclose(data.oMf[fid].homogeneous, fk(q, m), atol=1e-12)
        F = frames(q, m)
        for i in range(1, 8):
            # URDF link i frame = DH frame i-1 rotated by q_i about its z axis.
            oM = data.oMf[pm.getFrameId(f'pa10_link{i}')].homogeneous
            np.testing.assert_allclose(oM[:3, 2], F[i - 1][:3, 2], atol=1e-12)
            np.testing.assert_allclose(oM[:3, 3], F[i - 1][:3, 3], atol=1e-12)


def test_direct_pinocchio_model_matches_urdf_model_dynamics():
    """Raw thesis tensor vs valid export + armature: identical mass matrix and gravity."""
    m = load_model()
    raw = pinocchio_model(m, valid_tensors=False)
    valid = pinocchio_model(m, valid_tensors=True)
    from_urdf = pin.buildModelFromXML(urdf_string(m))
    from_urdf.armature = armature(m)
    for _ in range(20):
        q = RNG.uniform(m.q_min, m.q_max)
        Ms = [pin.crba(pm, pm.createData(), q) for pm in (raw, valid, from_urdf)]
        for M in Ms:
            M[np.tril_indices(7, -1)] = M.T[np.tril_indices(7, -1)]
        np.testing.assert_allclose(Ms[0], Ms[1], atol=1e-12)
        np.testing.assert_allclose(Ms[0], Ms[2], atol=1e-9)
        gs = [pin.computeGeneralizedGravity(pm, pm.createData(), q) for pm in (raw, from_urdf)]
        np.testing.assert_allclose(gs[0], gs[1], atol=1e-9)
