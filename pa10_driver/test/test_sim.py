"""ArmPhysics / SimBackend: controller rules of pa10_arcnet_protocol.md 6.3 on pinocchio dynamics."""

import numpy as np
import pinocchio as pin
import pytest

from pa10_driver.backend import AxisCommand, AxisMode, BackendError
from pa10_driver.sim import ArmPhysics, SimBackend
from pa10_kinematics import load_model
from pa10_kinematics.urdf import pinocchio_model

MODEL = load_model()
DT = 0.002  # [s] one controller cycle


def free_speed(v):
    c = AxisCommand.hold(brakes=False)
    c.value[:] = v
    return c


def torque(tau):
    c = AxisCommand.hold(brakes=False)
    c.mode[:] = AxisMode.TORQUE
    c.value[:] = tau
    return c


def gravity(q):
    pm = pinocchio_model(MODEL)
    return pin.computeGeneralizedGravity(pm, pm.createData(), np.asarray(q, dtype=float))


def run(p, cmd, seconds):
    s = p.state
    for _ in range(int(round(seconds / DT))):
        s = p.step(cmd, DT)
    return s


def test_brake_locks_and_reports_gravity_holding_torque():
    p = ArmPhysics(MODEL, MODEL.ready_pose)
    s = run(p, AxisCommand.hold(brakes=True), 0.2)
    np.testing.assert_allclose(s.position, MODEL.ready_pose, atol=0.0)
    np.testing.assert_allclose(s.velocity, 0.0, atol=0.0)
    np.testing.assert_allclose(s.effort, gravity(MODEL.ready_pose), rtol=1e-9, atol=1e-9)
    assert s.brake_on.all()


def test_servo_off_locks_even_with_brake_released():
    p = ArmPhysics(MODEL, MODEL.ready_pose)
    c = free_speed(0.5)
    c.servo_on[:] = False
    s = run(p, c, 0.1)
    np.testing.assert_allclose(s.position, MODEL.ready_pose, atol=0.0)
    assert not s.powered.any()


def test_speed_mode_tracks_command_and_saturates_at_velocity_limit():
    p = ArmPhysics(MODEL, MODEL.ready_pose)
    s = run(p, free_speed(0.3), 0.15)
    # the servo's velocity loop: within 1 % of the command after 0.15 s (time constant ~ 7 ms)
    np.testing.assert_allclose(s.velocity, 0.3, rtol=0.01)
    p.reset(MODEL.ready_pose)
    s = run(p, free_speed(100.0), 0.6)  # every axis at once: coupling torques saturate some loops
    assert np.all(np.abs(s.velocity) <= MODEL.velocity_limits + 1e-9)
    for axis in range(7):
        p.reset(MODEL.ready_pose)
        c = free_speed(0.0)
        c.value[axis] = 100.0  # [rad/s], far beyond the limit
        s = run(p, c, 0.3)
        assert s.velocity[axis] == pytest.approx(MODEL.velocity_limits[axis], rel=0.02) or s.at_limit[axis]


def test_speed_mode_torque_is_saturated_at_effort_limits():
    p = ArmPhysics(MODEL, MODEL.ready_pose)
    s = run(p, free_speed(-100.0), 0.01)  # a violent step: the loop torque saturates
    assert np.all(np.abs(s.effort) <= MODEL.effort_limits + 1e-9)
    assert np.any(np.isclose(np.abs(s.effort), MODEL.effort_limits))


def test_torque_mode_gravity_compensation_holds_and_zero_torque_falls():
    p = ArmPhysics(MODEL, MODEL.ready_pose)
    s = run(p, torque(gravity(MODEL.ready_pose)), 0.2)
    # gravity changes as the arm moves, so hold only approximately (equilibrium): < 1 mrad in 0.2 s
    assert np.max(np.abs(s.position - MODEL.ready_pose)) < 1e-3
    p.reset(MODEL.ready_pose)
    s = run(p, torque(np.zeros(7)), 0.2)
    assert abs(s.position[1] - MODEL.ready_pose[1]) > 0.05  # S2 falls under gravity


def test_torque_command_is_saturated():
    p1 = ArmPhysics(MODEL, MODEL.ready_pose)
    p2 = ArmPhysics(MODEL, MODEL.ready_pose)
    s1 = run(p1, torque(np.full(7, 1e6)), 0.02)
    s2 = run(p2, torque(MODEL.effort_limits), 0.02)
    np.testing.assert_allclose(s1.position, s2.position, atol=1e-12)
    np.testing.assert_allclose(s1.effort, MODEL.effort_limits)


def test_joint_limits_are_hard_stops_with_flags():
    q0 = MODEL.q_max - 0.1  # [rad] close to every upper limit
    p = ArmPhysics(MODEL, q0)
    s = run(p, free_speed(MODEL.velocity_limits), 0.5)
    assert np.all(s.position <= MODEL.q_max)
    np.testing.assert_allclose(s.position, MODEL.q_max, atol=1e-9)
    assert s.at_limit.all()
    np.testing.assert_allclose(s.velocity, 0.0, atol=1e-9)
    s = run(p, free_speed(-0.5), 0.1)  # moving away is allowed
    assert np.all(s.position < MODEL.q_max) and not s.at_limit.any()


def test_mixed_locked_and_free_axes():
    p = ArmPhysics(MODEL, MODEL.ready_pose)
    c = free_speed(0.4)
    c.brake_on[2] = True
    s = run(p, c, 0.3)
    assert s.position[2] == MODEL.ready_pose[2]
    np.testing.assert_allclose(np.delete(s.velocity, 2), 0.4, rtol=0.02)


def test_viscous_friction_gives_terminal_speed_tau_over_b():
    # Only S1 free (vertical axis: no gravity torque); constant torque against viscous friction b
    # reaches the terminal speed tau / b (time constant I/b < 0.19 s for I <= 3.7 kg m^2, b = 20).
    b = 20.0  # [N m s/rad]
    p = ArmPhysics(MODEL, MODEL.ready_pose, viscous_friction=np.full(7, b))
    c = torque(np.zeros(7))
    c.value[0] = 1.0  # [N m]
    c.brake_on[1:] = True
    s = run(p, c, 1.5)
    assert s.velocity[0] == pytest.approx(1.0 / b, rel=0.01)
    p0 = ArmPhysics(MODEL, MODEL.ready_pose)
    assert run(p0, c, 0.2).velocity[0] > s.velocity[0]  # without friction it keeps accelerating


def test_fresh_start_is_deterministic_and_noise_follows_the_seed():
    kw = dict(position_noise_std=1e-4, velocity_noise_std=1e-3)
    runs = []
    for seed in (3, 3, 4):
        p = ArmPhysics(MODEL, MODEL.ready_pose, seed=seed, **kw)
        runs.append(np.array([p.step(free_speed(0.2), DT).position for _ in range(20)]))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    p = ArmPhysics(MODEL, MODEL.ready_pose, seed=3, **kw)
    p.step(free_speed(0.2), DT)
    p.reset(MODEL.ready_pose)
    again = np.array([p.step(free_speed(0.2), DT).position for _ in range(20)])
    np.testing.assert_array_equal(again, runs[0])


def test_substeps_cover_a_long_dt_without_instability():
    p = ArmPhysics(MODEL, MODEL.ready_pose)
    s = p.step(free_speed(0.5), 0.05)  # a 50 ms gap = 100 substeps
    assert s.stamp == pytest.approx(0.05)
    assert np.all(np.isfinite(s.position)) and np.all(np.abs(s.velocity) <= MODEL.velocity_limits + 1e-6)


def test_bad_arguments_raise_value_error():
    with pytest.raises(ValueError):
        ArmPhysics(MODEL, MODEL.ready_pose, integration_dt=0.01)
    with pytest.raises(ValueError):
        ArmPhysics(MODEL, [0.0] * 6)
    with pytest.raises(ValueError):
        ArmPhysics(MODEL, MODEL.ready_pose).step(AxisCommand.hold(), float('nan'))


def test_sim_backend_lifecycle():
    b = SimBackend(MODEL)
    with pytest.raises(BackendError):
        b.exchange(AxisCommand.hold(), DT)
    s0 = b.open()
    np.testing.assert_allclose(s0.position, MODEL.ready_pose)
    s = b.exchange(free_speed(0.1), DT)
    assert s.stamp == pytest.approx(DT)
    assert b.exchange(free_speed(0.1), float('nan')) is b.physics.state  # never raises for bad dt
    b.close()
    b.close()
    with pytest.raises(BackendError):
        SimBackend(MODEL, velocity_loop_gain=-1.0).open()
