"""Control laws, reference interpolation and blending, and the controller's safe-hold logic."""

import numpy as np
import pytest

from pa10_dynamics.control import (
    BlendedReference,
    ComputedTorqueController,
    ControlLaw,
    Gains,
    LoopStats,
    Reference,
    Status,
    computed_torque,
    gravity_compensation,
    pd_gravity,
    saturate,
)
from pa10_dynamics.dynamics import load_dynamics
from pa10_dynamics.simulation import simulate_tracking
from pa10_dynamics.trajectories import e4_profile, point_to_point

DYN = load_dynamics('pinocchio')
MODEL = DYN.model
Q0 = np.array([0.0, np.pi / 4, 0, np.pi / 2, 0, np.pi / 4, 0])


def test_gains_from_natural_frequency():
    g = Gains.from_natural_frequency([10.0] * 7, 0.7)
    np.testing.assert_allclose(g.kp, 100.0)
    np.testing.assert_allclose(g.kd, 14.0)
    with pytest.raises(ValueError, match='natural frequency'):
        Gains.from_natural_frequency(0.0)
    with pytest.raises(ValueError, match='gains.kd'):
        Gains(kp=np.ones(7), kd=[-1.0] * 7)


def test_computed_torque_is_inverse_dynamics_of_the_corrected_acceleration():
    rng = np.random.default_rng(3)
    q, qd, qr, qdr, qddr = (rng.uniform(-1, 1, 7) for _ in range(5))
    g = Gains.from_natural_frequency(20.0, 1.0)
    tau = computed_torque(DYN, q, qd, qr, qdr, qddr, g)
    a = qddr + g.kd * (qdr - qd) + g.kp * (qr - q)
    expected = DYN.mass_matrix(q) @ a + DYN.coriolis_matrix(q, qd) @ qd + DYN.gravity(q)
    np.testing.assert_allclose(tau, expected, atol=1e-10)
    # on the reference, at rest: only gravity (plus the feed-forward)
    np.testing.assert_allclose(computed_torque(DYN, q, 0 * q, q, 0 * q, 0 * q, g), DYN.gravity(q), atol=1e-12)


def test_pd_gravity_and_gravity_laws():
    g = Gains(kp=np.full(7, 4.0), kd=np.full(7, 1.0))
    diag = np.diag(DYN.mass_matrix(MODEL.ready_pose))
    e = np.full(7, 0.01)
    tau = pd_gravity(DYN, Q0, np.zeros(7), Q0 + e, np.zeros(7), g, diag)
    np.testing.assert_allclose(tau - DYN.gravity(Q0), diag * 4.0 * 0.01, atol=1e-12)
    np.testing.assert_allclose(gravity_compensation(DYN, Q0), DYN.gravity(Q0))


def test_saturate():
    lim = MODEL.effort_limits
    tau, sat = saturate(np.array([200.0, -200, 0, 0, 0, 0, 20]), lim)
    assert sat and tau[0] == 158.0 and tau[1] == -158.0 and tau[6] == 17.0
    assert not saturate(np.zeros(7), lim)[1]


def test_quintic_reference_reproduces_a_quintic_exactly():
    c = np.random.default_rng(5).uniform(-1, 1, (6, 7))
    t = np.linspace(0.0, 1.0, 6)

    def poly(tt, d):
        P = np.polynomial.polynomial
        return np.array([P.polyval(tt, P.polyder(c[:, j], d)) if d else P.polyval(tt, c[:, j]) for j in range(7)]).T

    ref = Reference(t, poly(t, 0), poly(t, 1), poly(t, 2), start=3.0)
    for tt in (0.05, 0.33, 0.71, 0.99):
        s = ref.sample(3.0 + tt)
        np.testing.assert_allclose(s[0], poly(np.array([tt]), 0)[0], atol=1e-12)
        np.testing.assert_allclose(s[1], poly(np.array([tt]), 1)[0], atol=1e-10)
        np.testing.assert_allclose(s[2], poly(np.array([tt]), 2)[0], atol=1e-8)
    # holds before and after
    np.testing.assert_allclose(ref.sample(0.0)[0], poly(np.array([0.0]), 0)[0])
    np.testing.assert_array_equal(ref.sample(100.0)[1:], 0.0)
    assert ref.finished(4.0) and not ref.finished(3.5)


def test_cubic_reference_and_bad_references():
    t = np.array([0.0, 1.0])
    q = np.array([np.zeros(7), np.ones(7)])
    ref = Reference(t, q, np.zeros((2, 7)))
    np.testing.assert_allclose(ref.sample(0.5)[0], 0.5)
    np.testing.assert_allclose(ref.sample(0.5)[1], 1.5)  # cubic smoothstep 3t² - 2t³
    with pytest.raises(ValueError, match='strictly increasing'):
        Reference([0.0, 0.0], q)
    with pytest.raises(ValueError, match='shape'):
        Reference(t, np.zeros((2, 6)))
    with pytest.raises(ValueError, match='non-finite'):
        Reference(t, np.full((2, 7), np.nan))
    with pytest.raises(ValueError, match='no points'):
        Reference([], np.zeros((0, 7)))


def test_blend_is_continuous_in_position_velocity_acceleration():
    old = Reference.hold(np.zeros(7))
    new = Reference.hold(np.ones(7))
    b = BlendedReference(old, new, t_switch=1.0, blend_time=0.5)
    np.testing.assert_allclose(b.sample(1.0), old.sample(1.0), atol=1e-12)
    np.testing.assert_allclose(b.sample(1.5), new.sample(1.5), atol=1e-12)
    ts = np.linspace(0.9, 1.6, 7001)
    s = np.array([b.sample(t) for t in ts])
    dt = ts[1] - ts[0]
    np.testing.assert_allclose(np.gradient(s[:, 0, 0], dt), s[:, 1, 0], atol=1e-4)
    np.testing.assert_allclose(np.gradient(s[:, 1, 0], dt), s[:, 2, 0], atol=2e-2)  # O(dt) at the ends
    assert np.abs(np.diff(s[:, 2, 0])).max() < 0.1  # no acceleration jump


def test_new_reference_replaces_old_smoothly():
    ctl = ComputedTorqueController(DYN)
    ctl.update_state(Q0, np.zeros(7), 0.0, 0.0)
    first = e4_profile(Q0, 500.0)
    # starts where the arm is: no blend
    assert ctl.set_reference(Reference(first.t, first.q, first.qd, first.qdd, start=0.0), 0.0) == 'direct'
    before = ctl.current_reference(1.0)
    # a new reference somewhere else, starting now: blended in
    other = point_to_point(Q0, Q0 + 0.3, 500.0, MODEL)
    assert ctl.set_reference(Reference(other.t, other.q, other.qd, other.qdd, start=1.0), 1.0) == 'blended'
    np.testing.assert_allclose(ctl.current_reference(1.0), before, atol=1e-12)
    np.testing.assert_allclose(ctl.current_reference(1.0 + ctl.blend_time + 0.01),
                               Reference(other.t, other.q, other.qd, other.qdd, start=1.0).sample(
                                   1.0 + ctl.blend_time + 0.01), atol=1e-12)


def test_no_state_commands_nothing():
    ctl = ComputedTorqueController(DYN)
    out = ctl.step(0.0)
    assert out.tau is None and out.status == Status.NO_STATE


def test_stale_state_holds_last_good_position_and_recovers():
    ctl = ComputedTorqueController(DYN, state_timeout=0.05)
    ctl.update_state(Q0, np.zeros(7), 10.0, 100.0)
    traj = e4_profile(Q0, 500.0)
    ctl.set_reference(Reference(traj.t, traj.q, traj.qd, traj.qdd, start=10.0), 10.0)
    ctl.update_state(Q0 + 0.001, np.full(7, 0.2), 10.1, 100.1)
    assert ctl.step(100.12).status == Status.TRACKING
    out = ctl.step(100.2)  # 0.1 s without a state
    assert out.status == Status.STALE_HOLD and out.entered_fault
    # holds the last good position: the gravity torque there (zero velocity, zero error)
    np.testing.assert_allclose(out.tau, DYN.gravity(Q0 + 0.001), atol=1e-9)
    assert not ctl.step(100.21).entered_fault  # entered once
    assert ctl.counters.stale_events == 1
    assert ctl.set_reference(Reference.hold(Q0), 10.3) == 'refused'
    # fresh states again: holding that position with feedback, the old reference dropped
    ctl.update_state(Q0, np.zeros(7), 10.4, 100.4)
    out = ctl.step(100.4)
    assert out.status == Status.HOLDING
    np.testing.assert_allclose(out.error, 0.001, atol=1e-12)


def test_invalid_state_enters_hold_and_counts():
    ctl = ComputedTorqueController(DYN)
    ctl.update_state(Q0, np.zeros(7), 0.0, 0.0)
    with pytest.raises(ValueError, match='finite'):
        ctl.update_state([np.nan] * 7, np.zeros(7), 0.01, 0.01)
    out = ctl.step(0.01)
    assert out.status == Status.INVALID_HOLD and out.entered_fault
    assert ctl.counters.states_rejected == 1
    np.testing.assert_allclose(out.tau, DYN.gravity(Q0), atol=1e-9)


def test_torques_within_limits():
    ctl = ComputedTorqueController(DYN)
    ctl.update_state(Q0, np.zeros(7), 0.0, 0.0)
    ctl.set_reference(Reference.hold(Q0 + 1.0), 0.0)  # a huge error, blended in
    ctl.blend_time = 1e-3
    for _ in range(5):
        out = ctl.step(0.0)
    ctl.update_state(Q0, np.zeros(7), 0.5, 0.0)
    out = ctl.step(0.0)
    assert out.saturated and ctl.counters.saturated_cycles >= 1
    assert np.all(np.abs(out.tau) <= MODEL.effort_limits)


@pytest.mark.parametrize('law', [ControlLaw.COMPUTED_TORQUE, ControlLaw.PD_GRAVITY])
def test_laws_track_on_the_simulated_arm(law):
    traj = point_to_point(Q0, Q0 + 0.2, 500.0, MODEL)
    ctl = ComputedTorqueController(load_dynamics(), law=law, gains=Gains.from_natural_frequency(30.0, 1.0))
    res = simulate_tracking(DYN, ctl, traj, 500.0, substeps=2, settle=0.2)
    limit = 1e-3 if law is ControlLaw.COMPUTED_TORQUE else 5e-2  # [rad]; PD has no model feed-forward
    assert res.max_error().max() < limit
    assert np.abs(res.q[-1] - traj.q[-1]).max() < limit


def test_gravity_law_holds_a_pose_at_rest():
    ctl = ComputedTorqueController(DYN, law='gravity')
    res = simulate_tracking(DYN, ctl, e4_profile(Q0, 500.0), settle=0.0)
    # gravity only: the arm stays where it is (within integration error) while the reference moves
    assert np.abs(res.q - Q0).max() < 1e-6
    assert res.max_error().max() > 0.9


def test_loop_stats():
    s = LoopStats(0.002)
    t = 0.0
    for k in range(100):
        s.record(t, 1e-5)
        t += 0.002 if k != 50 else 0.008  # one gap of 4 periods: 3 missed
    assert s.missed == 3 and s.max_consecutive_missed == 3
    assert s.period_summary()['median'] == pytest.approx(0.002)
    assert s.compute_summary()['max'] == pytest.approx(1e-5)


def test_prediction_horizon_uses_the_state_ahead_against_the_reference_ahead():
    # a reference with constant acceleration: on it, the predicted state is the reference at t + h,
    # so the computed torque is the inverse dynamics there (no feedback term)
    h, a = 0.004, np.full(7, 0.5)
    t = np.linspace(0.0, 2.0, 401)
    q = Q0 + 0.5 * a * t[:, None] ** 2
    qd = a * t[:, None]
    ref = Reference(t, q, qd, np.tile(a, (t.size, 1)), start=0.0)
    ctl = ComputedTorqueController(DYN, prediction_horizon=h, blend_time=0.0)  # switch at once
    t_meas = 1.0
    state = ref.sample(t_meas)
    ctl.update_state(state[0], state[1], t_meas, 0.0)
    assert ctl.set_reference(ref, t_meas) == 'direct'
    out = ctl.step(0.0)
    ahead = ref.sample(t_meas + h)
    np.testing.assert_allclose(out.tau, DYN.inverse_dynamics(ahead[0], ahead[1], ahead[2]), atol=1e-6)
    np.testing.assert_allclose(out.error, 0.0, atol=1e-12)  # the reported error is the measured one
    without = ComputedTorqueController(DYN, blend_time=0.0)
    without.update_state(state[0], state[1], t_meas, 0.0)
    without.set_reference(ref, t_meas)
    assert np.abs(np.asarray(without.step(0.0).tau) - np.asarray(out.tau)).max() > 1e-4  # it changes the torque
    with pytest.raises(ValueError, match='prediction_horizon'):
        ComputedTorqueController(DYN, prediction_horizon=-1.0)
