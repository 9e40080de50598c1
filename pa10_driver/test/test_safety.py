"""Safety rules of the driver core (controller + servo loop) against the trivial MockBackend."""

import numpy as np
import pytest

from pa10_driver import safety
from pa10_driver.backend import AxisCommand, AxisMode
from pa10_driver.controller import CommandRefused, Controller, ControllerConfig, Mode
from pa10_driver.mock_backend import MockBackend
from pa10_driver.servo_loop import ServoLoop
from pa10_kinematics import load_model

MODEL = load_model()
DT = 0.002  # [s]
ALL = np.arange(7)


class Rig:
    """A controller + servo loop + mock arm driven cycle by cycle with a fake clock."""

    def __init__(self, q0=None, **cfg):
        self.backend = MockBackend(MODEL.ready_pose if q0 is None else q0)
        self.ctrl = Controller(MODEL, ControllerConfig(**cfg), enabled=True)
        self.loop = ServoLoop(self.backend, self.ctrl, DT)
        self.loop.open_for_test()
        self.t = 100.0  # [s] fake monotonic clock

    def cycles(self, n, dt=DT):
        snap = None
        for _ in range(n):
            self.t += dt
            snap = self.loop.step(dt, int(self.t * 1e9))
        return snap

    def mode(self, m):
        self.ctrl.request_mode(m)
        return self.cycles(1)

    @property
    def q(self):
        return self.backend.q

    @property
    def cmd(self):
        return self.backend.commands[-1]


def test_pure_limit_functions():
    v, changed = safety.clamp(np.array([3.0, -3.0, 0.5]), np.array([1.0, 1.0, 1.0]))
    assert changed and v.tolist() == [1.0, -1.0, 0.5]
    q, changed = safety.clamp_positions(np.array([5.0, 0.0]), np.array([-1.0, -1.0]), np.array([1.0, 1.0]), 0.1)
    assert changed and q.tolist() == [0.9, 0.0]
    lim = dict(q_min=np.array([-1.0]), q_max=np.array([1.0]), v_max=np.array([2.0]), margin=0.2)
    assert safety.limit_speed_near_limits(np.array([2.0]), np.array([0.9]), **lim)[0][0] == pytest.approx(1.0)
    assert safety.limit_speed_near_limits(np.array([2.0]), np.array([1.0]), **lim)[0][0] == 0.0
    assert safety.limit_speed_near_limits(np.array([-2.0]), np.array([1.0]), **lim)[0][0] == -2.0  # away
    r = safety.ramp_towards(np.array([1.0]), np.array([0.0]), np.array([10.0]), 0.002)
    assert r[0] == pytest.approx(0.98)


def test_commands_in_the_wrong_mode_are_refused_and_counted():
    rig = Rig()
    rig.mode(Mode.POSITION)
    with pytest.raises(CommandRefused, match='mode POSITION'):
        rig.ctrl.command_velocity(ALL, np.zeros(7), rig.t)
    with pytest.raises(CommandRefused):
        rig.ctrl.command_effort(ALL, np.zeros(7), rig.t)
    with pytest.raises(CommandRefused):
        rig.ctrl.command_trajectory(ALL, np.array([1.0]), MODEL.ready_pose[None], None)
    assert rig.ctrl.counters.commands_wrong_mode == 3
    assert rig.ctrl.counters.commands_accepted == 0
    rig.ctrl.command_position(ALL, MODEL.ready_pose)
    assert rig.ctrl.counters.commands_accepted == 1
    with pytest.raises(CommandRefused, match='unknown mode'):
        rig.ctrl.request_mode(9)


def test_velocity_command_moves_clamped_and_acceleration_limited():
    rig = Rig()
    rig.mode(Mode.VELOCITY)
    rig.ctrl.command_velocity(ALL, np.full(7, 100.0), rig.t)
    assert rig.ctrl.counters.commands_clamped == 1
    prev = np.zeros(7)
    for _ in range(50):
        rig.cycles(1)
        v = rig.cmd.value
        assert np.all(np.abs(v - prev) <= MODEL.acceleration_limits * DT + 1e-12)  # never a jump
        prev = v.copy()
        rig.ctrl.command_velocity(ALL, np.full(7, 100.0), rig.t)
    rig.cycles(500)
    rig.ctrl.command_velocity(ALL, np.full(7, 100.0), rig.t)
    rig.cycles(1)
    assert np.all(np.abs(rig.cmd.value) <= MODEL.velocity_limits + 1e-12)


class SlowArm(MockBackend):
    """A speed loop that reaches 95 % of the commanded speed (a real amplifier's gain error)."""

    def exchange(self, command, dt):
        command = AxisCommand(mode=command.mode, value=0.95 * np.asarray(command.value), servo_on=command.servo_on,
                              brake_on=command.brake_on)
        return super().exchange(command, dt)


@pytest.mark.parametrize('with_position', [True, False])
def test_position_and_velocity_commands_servo_the_arm_to_the_senders_state(with_position):
    # The sender streams its commanded state q_c(t) (position for t + one cycle, and velocity)
    # with irregular timing: bursts of late commands, a 12 ms gap. With the position the arm
    # follows q_c within 2 mrad despite a 5 % speed-loop error; as a speed only it drifts.
    rig = Rig()
    rig.backend = SlowArm(rig.q)
    rig.loop = ServoLoop(rig.backend, rig.ctrl, DT)
    rig.loop.open_for_test()
    rig.mode(Mode.VELOCITY)
    q0 = rig.q.copy()
    t0 = rig.t
    amp, w = 0.3, 2.0  # rad, rad/s

    def q_c(t):
        return q0 + amp * (1 - np.cos(w * (t - t0)))

    def qd_c(t):
        return amp * w * np.sin(w * (t - t0)) * np.ones(7)

    gaps = [1, 1, 1, 3, 1, 1, 6, 1, 2, 1]
    worst, k = 0.0, 0
    while rig.t - t0 < 2.0:
        label = rig.t + DT
        rig.ctrl.command_velocity(ALL, qd_c(rig.t), rig.t, position=q_c(label) if with_position else None,
                                  position_time=label)
        rig.cycles(gaps[k % len(gaps)])
        k += 1
        worst = max(worst, float(np.max(np.abs(rig.q - q_c(rig.t)))))
    if with_position:
        assert worst < 2e-3
        assert rig.ctrl.counters.commands_clamped == 0
    else:
        assert worst > 1e-2


def test_a_position_far_from_the_arm_is_followed_as_a_speed_only_and_counted():
    rig = Rig(velocity_position_tolerance=0.05)
    rig.mode(Mode.VELOCITY)
    q = rig.q.copy()
    prev = rig.cmd.value.copy()
    for _ in range(100):
        rig.ctrl.command_velocity(ALL, np.full(7, 0.1), rig.t, position=q + 0.3, position_time=rig.t)
        rig.cycles(1)
        assert np.all(np.abs(rig.cmd.value - prev) <= MODEL.acceleration_limits * DT + 1e-12)  # never a jump
        prev = rig.cmd.value.copy()
    assert rig.ctrl.counters.commands_clamped == 100
    assert 'followed as a speed only' in rig.ctrl.counters.last_rejection
    assert rig.cmd.value[0] == pytest.approx(0.1)  # the speed alone, no pull towards the far position
    rig.ctrl.command_velocity(ALL, np.full(7, 0.1), rig.t, position=np.full(7, np.nan), position_time=rig.t)
    assert rig.ctrl.counters.commands_clamped == 101


def test_a_reference_engaging_away_from_the_arm_pulls_it_at_most_the_correction_bound():
    # After a stop the sender's commanded state may lie a little away from the arm; its first
    # position + velocity command (zero speed) brings the arm there, never faster than the bound.
    rig = Rig(velocity_position_tolerance=0.02, velocity_position_max_correction=0.1)
    rig.mode(Mode.VELOCITY)
    target = rig.q + 0.015
    peak = 0.0
    for _ in range(500):
        rig.ctrl.command_velocity(ALL, np.zeros(7), rig.t, position=target, position_time=rig.t)
        rig.cycles(1)
        peak = max(peak, float(np.max(np.abs(rig.cmd.value))))
    assert peak <= 0.1 + 1e-12
    np.testing.assert_allclose(rig.q, target, atol=1e-4)
    assert rig.ctrl.counters.commands_clamped == 0


def test_approaching_a_position_limit_scales_the_speed_down_and_never_crosses():
    q0 = MODEL.ready_pose.copy()
    q0[0] = MODEL.q_max[0] - 0.3
    rig = Rig(q0, limit_margin=0.1)
    rig.mode(Mode.VELOCITY)
    for _ in range(1500):
        rig.ctrl.command_velocity(np.array([0]), np.array([1.0]), rig.t)
        rig.cycles(1)
        assert rig.q[0] <= MODEL.q_max[0]
    assert rig.q[0] > MODEL.q_max[0] - 0.1  # inside the zone
    assert rig.cmd.value[0] < 0.05  # scaled down near the limit


def test_position_targets_beyond_limits_are_clamped_to_the_margin():
    rig = Rig(limit_margin=0.05)
    rig.mode(Mode.POSITION)
    target = MODEL.ready_pose.copy()
    target[2] = 10.0  # [rad] far beyond S3's limit
    rig.ctrl.command_position(ALL, target)
    assert rig.ctrl.counters.commands_clamped == 1
    rig.cycles(3000)
    assert rig.q[2] == pytest.approx(MODEL.q_max[2] - 0.05, abs=1e-4)


def test_stale_stream_stops_within_acceleration_limits_then_holds():
    rig = Rig(command_timeout=0.1)
    rig.mode(Mode.VELOCITY)
    for _ in range(300):
        rig.ctrl.command_velocity(ALL, np.full(7, 0.5), rig.t)
        rig.cycles(1)
    assert rig.cmd.value[0] == pytest.approx(0.5)
    rig.cycles(45)  # 0.09 s of silence: not yet stale
    assert not rig.ctrl.command_timed_out
    prev = rig.cmd.value.copy()
    for _ in range(300):
        rig.cycles(1)
        assert np.all(np.abs(rig.cmd.value - prev) <= MODEL.acceleration_limits * DT + 1e-9)
        prev = rig.cmd.value.copy()
    assert rig.ctrl.command_timed_out and rig.ctrl.counters.command_timeouts == 1
    q_hold = rig.q.copy()
    rig.cycles(100)
    np.testing.assert_allclose(rig.q, q_hold, atol=1e-9)  # holds
    rig.ctrl.command_velocity(ALL, np.full(7, 0.1), rig.t)  # a fresh stream resumes
    rig.cycles(10)
    assert not rig.ctrl.command_timed_out and rig.cmd.value[0] > 0


def test_effort_mode_torque_axes_and_timeout():
    rig = Rig(command_timeout=0.05)
    rig.mode(Mode.EFFORT)
    rig.cycles(5)
    assert np.all(rig.cmd.mode == AxisMode.SPEED)  # holds until the first effort command
    rig.ctrl.command_effort(np.array([0, 1]), np.array([1.0, 1e4]), rig.t)
    assert rig.ctrl.counters.commands_clamped == 1
    rig.cycles(1)
    assert rig.cmd.mode.tolist() == [1, 1, 0, 0, 0, 0, 0]
    assert rig.cmd.value[1] == MODEL.effort_limits[1]
    rig.cycles(40)
    assert rig.ctrl.command_timed_out
    assert np.all(rig.cmd.mode == AxisMode.SPEED)


def test_estop_brakes_at_once_and_stays_latched_until_reset():
    rig = Rig()
    rig.mode(Mode.VELOCITY)
    rig.ctrl.command_velocity(ALL, np.full(7, 0.3), rig.t)
    rig.cycles(100)
    rig.ctrl.estop()
    rig.cycles(1)
    assert rig.cmd.brake_on.all() and np.all(rig.cmd.value == 0)
    q = rig.q.copy()
    with pytest.raises(CommandRefused):
        rig.ctrl.command_velocity(ALL, np.full(7, 0.3), rig.t)
    with pytest.raises(CommandRefused, match='e-stop'):
        rig.ctrl.enable()
    with pytest.raises(CommandRefused, match='e-stop'):
        rig.ctrl.request_mode(Mode.VELOCITY)
    rig.cycles(100)
    np.testing.assert_array_equal(rig.q, q)
    assert rig.ctrl.estop_latched
    rig.ctrl.reset()
    rig.cycles(1)
    assert rig.backend.cleared == 1 and not rig.ctrl.estop_latched
    assert rig.cmd.brake_on.all()  # still disabled until enable
    rig.ctrl.enable()
    rig.mode(Mode.VELOCITY)
    rig.ctrl.command_velocity(ALL, np.full(7, 0.3), rig.t)
    rig.cycles(50)
    assert not rig.cmd.brake_on.any() and np.any(rig.q != q)


@pytest.mark.parametrize('fault', ['fault', 'alarm', 'missed'])
def test_backend_fault_brakes_and_latches(fault):
    rig = Rig()
    rig.cycles(5)
    if fault == 'fault':
        rig.backend.fault = 'reply timeout'
    elif fault == 'alarm':
        rig.backend.alarm_codes[3] = 0x08
    else:
        rig.backend.missed = True
        rig.cycles(2)
        assert not rig.ctrl.fault_latched  # two missed replies are tolerated
    rig.cycles(2)
    assert rig.ctrl.fault_latched and rig.ctrl.fault_message
    assert rig.cmd.brake_on.all()
    rig.backend.missed = False
    rig.ctrl.reset()
    rig.cycles(2)
    assert not rig.ctrl.fault_latched
    rig.ctrl.enable()
    rig.cycles(2)
    assert not rig.cmd.brake_on.any()


def test_disable_and_enable():
    rig = Rig()
    rig.ctrl.disable()
    rig.cycles(1)
    assert rig.cmd.brake_on.all() and not rig.cmd.servo_on.any()
    rig.mode(Mode.VELOCITY)
    with pytest.raises(CommandRefused, match='disabled'):
        rig.ctrl.command_velocity(ALL, np.zeros(7), rig.t)
    rig.ctrl.enable()
    rig.cycles(1)
    assert rig.cmd.servo_on.all() and not rig.cmd.brake_on.any()


def test_a_late_cycle_never_produces_a_jump():
    rig = Rig()
    rig.mode(Mode.VELOCITY)
    rig.ctrl.command_velocity(ALL, np.full(7, 1.0), rig.t)
    rig.cycles(1, dt=1.0)  # a 1 s stall
    max_dt = ControllerConfig().max_dt_factor * DT
    assert np.all(np.abs(rig.cmd.value) <= MODEL.acceleration_limits * max_dt + 1e-12)


def test_malformed_input_counter():
    rig = Rig()
    rig.ctrl.refuse('velocity: non-finite value at index [0]')
    assert rig.ctrl.counters.commands_rejected == 1
    assert 'non-finite' in rig.ctrl.counters.last_rejection


def test_a_command_right_after_a_mode_switch_is_kept():
    rig = Rig()
    rig.cycles(2)
    rig.ctrl.request_mode(Mode.POSITION)  # no cycle in between: the next command must not be lost
    target = MODEL.ready_pose.copy()
    target[0] += 0.2
    rig.ctrl.command_position(ALL, target)
    rig.cycles(1500)
    assert rig.q[0] == pytest.approx(target[0], abs=1e-6)
    rig.ctrl.request_mode(Mode.TRAJECTORY)
    rig.ctrl.command_trajectory(np.array([1]), np.array([0.5]), np.array([[MODEL.ready_pose[1] + 0.1]]), None)
    rig.cycles(1000)
    assert rig.q[1] == pytest.approx(MODEL.ready_pose[1] + 0.1, abs=1e-6)
