"""Equations of motion: thesis model vs pinocchio, structure of B and C, static checks, energy.

Tolerances are stated where they are used. Agreement of two independent algorithms to 1e-9 N·m is
the issue's target; the static checks compute their expected numbers by hand from pa10_model.md 7.2
(masses, centres of mass) and the pa10_7c lengths.
"""

import numpy as np
import pytest

from pa10_dynamics.dynamics import (
    PinocchioDynamics,
    ThesisDynamics,
    load_dynamics,
    scaled_parameters,
)
from pa10_dynamics.simulation import passive_swing
from pa10_kinematics import load_model
from pa10_kinematics.errors import ModelError, Pa10Error

RNG = np.random.default_rng(20071)
G = 9.81  # [m/s²], pa10_model.md 1
#: pa10_model.md 7.2, links 1..7 [kg].
MASSES = [9.22, 4.51, 5.64, 2.04, 2.61, 2.07, 1.05]
#: pa10_7c lengths [m] (pa10_model.md 1.2).
D_BS, D_SE, D_EW, D_WF = 0.317, 0.450, 0.480, 0.070
AGREE_TOL = 1e-9  # [N·m], [kg·m²]: the target for thesis model vs pinocchio


@pytest.fixture(scope='module', params=[0.0, 1.5], ids=['no_payload', 'payload'])
def pair(request):
    kw = {'payload_mass': request.param, 'payload_com': (0.01, -0.02, 0.05)}
    return load_dynamics('thesis', **kw), load_dynamics('pinocchio', **kw)


def random_state(model):
    q = RNG.uniform(model.q_min, model.q_max)
    return q, RNG.uniform(-2.0, 2.0, 7), RNG.uniform(-5.0, 5.0, 7)


def test_thesis_and_pinocchio_agree_at_random_states(pair):
    th, pn = pair
    worst = dict(tau=0.0, B=0.0, Cqd=0.0, g=0.0)
    for _ in range(40):
        q, qd, qdd = random_state(th.model)
        d_tau = th.inverse_dynamics(q, qd, qdd) - pn.inverse_dynamics(q, qd, qdd)
        worst['tau'] = max(worst['tau'], np.abs(d_tau).max())
        worst['B'] = max(worst['B'], np.abs(th.mass_matrix(q) - pn.mass_matrix(q)).max())
        worst['Cqd'] = max(worst['Cqd'], np.abs(th.coriolis_matrix(q, qd) @ qd - pn.coriolis_matrix(q, qd) @ qd).max())
        worst['g'] = max(worst['g'], np.abs(th.gravity(q) - pn.gravity(q)).max())
    assert all(v < AGREE_TOL for v in worst.values()), worst


def test_forward_dynamics_inverts_inverse_dynamics(pair):
    th, pn = pair
    for _ in range(10):
        q, qd, qdd = random_state(th.model)
        for dyn in (th, pn):
            tau = dyn.inverse_dynamics(q, qd, qdd)
            np.testing.assert_allclose(dyn.forward_dynamics(q, qd, tau), qdd, atol=1e-8)
        # and the two forward dynamics agree (relative to the size of the accelerations)
        tau = pn.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(th.forward_dynamics(q, qd, tau), pn.forward_dynamics(q, qd, tau), atol=1e-8)


def test_energies_agree(pair):
    th, pn = pair
    q, qd, _ = random_state(th.model)
    assert abs(th.kinetic_energy(q, qd) - pn.kinetic_energy(q, qd)) < 1e-10
    assert abs(th.potential_energy(q) - pn.potential_energy(q)) < 1e-10


def test_mass_matrix_symmetric_positive_definite():
    th = ThesisDynamics()
    for _ in range(50):
        q, _, _ = random_state(th.model)
        B = th.mass_matrix(q)
        np.testing.assert_array_equal(B, B.T)
        assert np.linalg.eigvalsh(B).min() > 1e-4  # [kg·m²]: wrist inertias are ~1e-3


def test_exact_partials_match_finite_differences():
    th = ThesisDynamics()
    h = 1e-6  # [rad]; central difference error ~h² · |∂³B| and round-off ~1e-16/h
    for _ in range(5):
        q, _, _ = random_state(th.model)
        D = th.mass_matrix_partials(q)
        fd = np.array([(th.mass_matrix(q + h * e) - th.mass_matrix(q - h * e)) / (2 * h) for e in np.eye(7)])
        np.testing.assert_allclose(D, fd, atol=1e-7)


def test_christoffel_c_makes_bdot_minus_2c_skew_and_thesis_h_does_not():
    th = ThesisDynamics()
    worst_h = 0.0
    for _ in range(20):
        q, qd, _ = random_state(th.model)
        Bdot = th.mass_matrix_derivative(q, qd)
        N = Bdot - 2 * th.coriolis_matrix(q, qd)
        assert np.abs(N + N.T).max() < 1e-12
        Ch = th.coriolis_matrix_thesis(q, qd)
        # same C q̇ ...
        np.testing.assert_allclose(Ch @ qd, th.coriolis_matrix(q, qd) @ qd, atol=1e-12)
        Nh = Bdot - 2 * Ch
        worst_h = max(worst_h, np.abs(Nh + Nh.T).max())
    # ... but not skew: far from round-off
    assert worst_h > 1e-2


def test_bdot_equals_time_derivative_along_a_motion():
    th = ThesisDynamics()
    q, qd, _ = random_state(th.model)
    h = 1e-6
    fd = (th.mass_matrix(q + h * qd) - th.mass_matrix(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(th.mass_matrix_derivative(q, qd), fd, atol=1e-7)


# --- static checks of pa10_model.md 7.4 ----------------------------------------------------------------
#
# Lever arms of each link's centre of mass from pa10_model.md 7.2 and the pa10_7c lengths [m]:
# link 2 0.200 from the shoulder, link 3 d_se - 0.035, link 4 0.115 past the elbow, link 5 d_ew - 0.084
# past the elbow, links 6 / 7 0.042 / 0.022 past the wrist. Link 1 sits on the S1 axis.
# With the DH table of pa10_model.md 1.1 and q3 = 0, the S2 and E1 axes are parallel (z3 = z1), so the
# heights above the shoulder are r cos q2 (upper arm) and d_se cos q2 + r cos(q2 + q4) (forearm),
# and g_i = ∂U/∂q_i. At q2 = +π/2 the arm points along +x and falls toward larger q2, so the holding
# torque is negative: g2 = -G Σ m r.

UPPER = {2: 0.200, 3: D_SE - 0.035}  # from the shoulder
FORE = {4: 0.115, 5: D_EW - 0.084, 6: D_EW + 0.042, 7: D_EW + 0.022}  # from the elbow


def m(i):
    return MASSES[i - 1]


def test_gravity_zero_with_arm_straight_up():
    for dyn in (ThesisDynamics(), PinocchioDynamics()):
        np.testing.assert_allclose(dyn.gravity(np.zeros(7)), 0.0, atol=1e-12)


def test_gravity_arm_straight_out():
    q = np.array([0.0, np.pi / 2, 0, 0, 0, 0, 0])
    s2 = G * (sum(m(i) * r for i, r in UPPER.items()) + sum(m(i) * (D_SE + r) for i, r in FORE.items()))
    e1 = G * sum(m(i) * r for i, r in FORE.items())
    w1 = G * (m(6) * 0.042 + m(7) * 0.022)  # W1 holds links 6 and 7 about the wrist centre
    assert abs(s2 - 94.3222) < 1e-3 and abs(e1 - 28.2116) < 1e-3  # the hand-computed numbers
    for dyn in (ThesisDynamics(), PinocchioDynamics()):
        g = dyn.gravity(q)
        assert g[1] == pytest.approx(-s2, abs=1e-9)
        assert g[3] == pytest.approx(-e1, abs=1e-9)
        assert g[5] == pytest.approx(-w1, abs=1e-9)
        np.testing.assert_allclose(g[[0, 2, 4, 6]], 0.0, atol=1e-12)  # S1, S3, E2, W2 hold nothing


@pytest.mark.parametrize('q4', [np.pi / 2, -np.pi / 2], ids=['forearm_down', 'forearm_up'])
def test_gravity_upper_arm_horizontal_forearm_vertical(q4):
    # pa10_model.md 7.4 says q4 = -π/2 hangs the forearm down; with its own DH table q4 = -π/2 points
    # it straight up and q4 = +π/2 down. Both leave the forearm vertical, with the same static torques.
    q = np.array([0.0, np.pi / 2, 0, q4, 0, 0, 0])
    s2 = G * (m(2) * UPPER[2] + m(3) * UPPER[3] + sum(m(i) for i in FORE) * D_SE)
    for dyn in (ThesisDynamics(), PinocchioDynamics()):
        g = dyn.gravity(q)
        assert g[1] == pytest.approx(-s2, abs=1e-9)
        np.testing.assert_allclose(g[3:], 0.0, atol=1e-12)  # E1 and the wrist hold nothing
        np.testing.assert_allclose(g[[0, 2]], 0.0, atol=1e-12)
    # the direction claim itself: forearm centre of mass below the shoulder for q4 = +π/2
    z_link4 = ThesisDynamics().com_positions(q)[3, 2]
    assert (z_link4 < D_BS) == (q4 > 0)


def test_payload_adds_its_weight_at_its_lever():
    q = np.array([0.0, np.pi / 2, 0, 0, 0, 0, 0])
    mp = 2.0  # [kg] at the flange (payload_com = 0)
    base = load_dynamics('pinocchio').gravity(q)
    for impl in ('thesis', 'pinocchio'):
        g = load_dynamics(impl, payload_mass=mp).gravity(q)
        assert g[1] - base[1] == pytest.approx(-G * mp * (D_SE + D_EW + D_WF), abs=1e-9)
        assert g[3] - base[3] == pytest.approx(-G * mp * (D_EW + D_WF), abs=1e-9)


def test_gravity_is_minus_gradient_of_potential_energy():
    th = ThesisDynamics()
    h = 1e-6
    for _ in range(10):
        q, _, _ = random_state(th.model)
        fd = np.array([(th.potential_energy(q + h * e) - th.potential_energy(q - h * e)) / (2 * h) for e in np.eye(7)])
        # g(q) = ∂U/∂q (the torque that holds the arm); the gravity *force* is -∂U/∂q.
        np.testing.assert_allclose(th.gravity(q), fd, atol=1e-7)


def test_energy_of_a_torque_free_swing_is_conserved():
    pn = PinocchioDynamics()
    q0 = np.array([0.0, np.pi / 4, 0, np.pi / 2, 0, np.pi / 4, 0])
    res = passive_swing(pn, q0, duration=1.0, dt=1e-3)  # RK4 at 1 kHz
    assert np.abs(res.q[-1] - q0).max() > 0.1  # it really swings
    assert res.drift < 1e-5  # [J], out of ~110 J (measured 7e-7 J)


# --- parameter sets and input checks ----------------------------------------------------------------------


def test_parameter_set_by_name_with_provenance():
    dyn = load_dynamics('pinocchio', 'thesis')
    info = dyn.describe()
    assert info['parameter_set'] == 'thesis' and 'Pholsiri' in info['provenance']
    assert any('triangle' in w for w in info['warnings'])
    with pytest.raises(ModelError, match='unknown dynamic parameter set'):
        load_dynamics('pinocchio', 'no_such_set')
    with pytest.raises(ValueError, match='unknown dynamics implementation'):
        load_dynamics('featherstone')


def test_scaled_parameters_scale_torques_linearly():
    q, qd, qdd = random_state(load_model())
    tau = load_dynamics().inverse_dynamics(q, qd, qdd)
    tau12 = load_dynamics(mass_factor=1.2).inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(tau12, 1.2 * tau, atol=1e-9)
    p = scaled_parameters(load_model().dynamics, 0.9)
    assert p.name == 'thesis*0.9' and p.masses[0] == pytest.approx(0.9 * 9.22)
    with pytest.raises(ValueError, match='mass_factor'):
        scaled_parameters(p, -1.0)


@pytest.mark.parametrize('impl', ['thesis', 'pinocchio'])
def test_bad_inputs_raise_value_error_with_message(impl):
    dyn = load_dynamics(impl)
    q = np.zeros(7)
    with pytest.raises(ValueError, match=r'q: expected shape \(7,\)'):
        dyn.mass_matrix(np.zeros(6))
    with pytest.raises(ValueError, match=r'qd: values must be finite'):
        dyn.coriolis_matrix(q, [0, 0, np.nan, 0, 0, 0, 0])
    with pytest.raises(ValueError, match='qdd'):
        dyn.inverse_dynamics(q, q, 'x')
    with pytest.raises(Pa10Error, match='tau'):
        dyn.forward_dynamics(q, q, [np.inf] * 7)
    with pytest.raises(ValueError, match='q'):
        dyn.gravity([[0.0] * 7])


def test_parameter_set_from_a_data_file(tmp_path):
    """Sets other than ``thesis`` come as data: a YAML file with ``dynamic_parameter_sets``."""
    import yaml

    src = load_model().dynamics
    doc = {'dynamic_parameter_sets': {'heavy_wrist': {
        'provenance': 'test set: thesis with a 1 kg heavier link 7',
        'warnings': ['made up for a test'],
        'masses': [*src.masses[:6].tolist(), float(src.masses[6]) + 1.0],
        'com': src.com.tolist(), 'inertia_perp': src.inertia_perp.tolist(), 'inertia_par': src.inertia_par.tolist(),
    }}}
    path = tmp_path / 'sets.yaml'
    path.write_text(yaml.safe_dump(doc))
    q = np.array([0.0, np.pi / 2, 0, 0, 0, 0, 0])
    for impl in ('thesis', 'pinocchio'):
        dyn = load_dynamics(impl, 'heavy_wrist', parameter_file=str(path))
        assert dyn.parameter_set == 'heavy_wrist' and dyn.provenance.startswith('test set')
        extra = dyn.gravity(q) - load_dynamics(impl).gravity(q)
        # 1 kg more at link 7's centre of mass, 0.022 m past the wrist: S2 lever d_se + d_ew + 0.022
        assert extra[1] == pytest.approx(-G * 1.0 * (D_SE + D_EW + 0.022), abs=1e-9)


def test_valid_export_with_armature_gives_identical_dynamics():
    """pa10_model.md 7.2: link 1's valid tensor plus the S1 armature equals the raw thesis tensor."""
    raw, valid = PinocchioDynamics(), PinocchioDynamics(valid_tensors=True)
    assert valid.pin_model.armature[0] > 0.4 and raw.pin_model.armature[0] == 0.0
    for _ in range(10):
        q, qd, qdd = random_state(raw.model)
        np.testing.assert_allclose(valid.inverse_dynamics(q, qd, qdd), raw.inverse_dynamics(q, qd, qdd), atol=1e-9)
        np.testing.assert_allclose(valid.forward_dynamics(q, qd, qdd), raw.forward_dynamics(q, qd, qdd), atol=1e-8)
        assert valid.total_energy(q, qd) == pytest.approx(raw.total_energy(q, qd), abs=1e-9)
