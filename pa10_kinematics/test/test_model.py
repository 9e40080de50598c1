"""The model loader: presets exactly as pa10_model.md, overrides, and clear errors."""

import math

import numpy as np
import pytest

from pa10_kinematics import ModelError, available_presets, load_model
from pa10_kinematics.model import available_dynamic_sets


def test_presets_match_the_spec():
    m = load_model()
    assert m.name == 'pa10_7c'
    assert (m.d_bs, m.d_se, m.d_ew, m.d_wf) == (0.317, 0.450, 0.480, 0.070)
    c = load_model('pa10_choreonoid')
    assert (c.d_bs, c.d_se, c.d_ew, c.d_wf) == (0.315, 0.450, 0.500, 0.080)
    assert set(available_presets()) >= {'pa10_7c', 'pa10_choreonoid'}


def test_limits_match_the_spec():
    m = load_model()
    np.testing.assert_allclose(np.degrees(m.q_max), [177, 91, 174, 137, 255, 165, 255])
    np.testing.assert_allclose(m.q_min, -m.q_max)
    np.testing.assert_allclose(m.velocity_limits, [1, 1, 2, 2, 2 * math.pi, 2 * math.pi, 2 * math.pi])
    np.testing.assert_allclose(m.effort_limits, [158, 158, 68, 68, 17, 17, 17])
    np.testing.assert_allclose(m.rated_motor_torques, [4.64, 4.64, 2.0, 2.0, 0.29, 0.29, 0.29])
    assert m.joint_names == ('pa10_s1', 'pa10_s2', 'pa10_s3', 'pa10_e1', 'pa10_e2', 'pa10_w1', 'pa10_w2')


def test_thesis_dynamics_with_provenance_and_defects():
    d = load_model().dynamics
    assert d.name == 'thesis'
    np.testing.assert_allclose(d.masses, [9.22, 4.51, 5.64, 2.04, 2.61, 2.07, 1.05])
    assert math.isclose(float(d.masses.sum()), 27.14)
    assert 'Pholsiri' in d.provenance
    assert any('triangle inequality' in w for w in d.warnings)
    I = d.inertia_tensors()
    # Link 1: symmetric about its own joint axis (z0, which is -y in DH frame 1).
    assert I[0, 1, 1] == pytest.approx(0.550564) and I[0, 0, 0] == pytest.approx(0.122706)
    # Link 7 rotates about z6 = z7: I_par on z.
    assert I[6, 2, 2] == pytest.approx(0.0004)
    assert 'thesis' in available_dynamic_sets()


def test_overrides_apply_per_value():
    m = load_model(d_ew=0.49, velocity_limits=[0.5] * 7, payload_mass=1.5)
    assert m.d_ew == 0.49 and m.d_se == 0.45
    np.testing.assert_allclose(m.velocity_limits, 0.5)
    assert m.dynamics.payload_mass == 1.5


@pytest.mark.parametrize('kwargs, match', [
    ({'preset': 'pa10_6c'}, 'unknown preset'),
    ({'d_se': -0.1}, 'd_se'),
    ({'d_se': float('nan')}, 'd_se'),
    ({'velocity_limits': [1.0] * 6}, 'shape'),
    ({'q_max': [float('nan')] * 7}, 'finite'),
    ({'lenght': 1.0}, 'unknown override'),
    ({'dynamics': 'nope'}, 'unknown dynamic parameter set'),
    ({'tool': np.eye(3)}, 'tool'),
])
def test_invalid_configuration_is_a_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        load_model(**kwargs)
    with pytest.raises(ModelError):
        load_model(**kwargs)
