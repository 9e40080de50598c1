"""The bridge core: state machine, mapping, validation, force feedback (no ROS)."""

import math

import numpy as np
import pytest

from pa10_teleop.bridge import Bridge, BridgeParams, DeviceSample, Rejection, TeleopState
from pa10_teleop.mapping import rpy_matrix

DT = 0.002  # device samples at 500 Hz
T_ROBOT = np.eye(4)
T_ROBOT[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
T_ROBOT[:3, 3] = [0.6, 0.0, 0.6]


class Rig:
    """The bridge fed at 500 Hz by a scripted device; the robot follows each pose command exactly."""

    def __init__(self, **kw):
        kw.setdefault('lowpass_cutoff', 0.0)
        self.b = Bridge(BridgeParams(**kw))
        self.t = 100.0
        self.p = np.zeros(3)
        self.R = np.eye(3)
        self.T = T_ROBOT.copy()
        self.commands, self.forces, self.states = [], [], []
        self.b.robot_status(True, '', '')
        self.buttons = [False, False]

    def run(self, seconds, move=None, sample=True):
        n = int(round(seconds / DT))
        for _ in range(n):
            self.t += DT
            if move is not None:
                self.p = self.p + np.asarray(move) * DT
            self.b.robot(self.T.copy(), 0.5, self.t)
            for i in (1, 2):
                self.b.button(i, self.buttons[i - 1], self.t)
            if sample:
                self.b.sample(DeviceSample(self.t, self.p.copy(), self.R.copy(), np.zeros(3)), self.t)
            out = self.b.step(self.t)
            if out.command is not None:
                self.commands.append(out.command)
                if out.command.kind == 'pose':
                    self.T = out.command.T.copy()
            self.forces.append(self.b.force_step(self.t))
            self.states.append(out.state)
        return self.b.state

    def engage(self):
        self.buttons[1] = True
        self.run(0.4)
        self.buttons[1] = False
        self.run(0.05)
        assert self.b.state is TeleopState.ENGAGED, self.b.reason


def test_engage_needs_a_held_press_and_starts_at_the_robot_pose():
    r = Rig()
    r.run(0.1)
    r.buttons[1] = True
    r.run(0.2)
    assert r.b.state is TeleopState.DISABLED  # 0.2 s is not yet an engage
    r.run(0.15)
    assert r.b.state is TeleopState.ENGAGED
    first = r.commands[0]
    np.testing.assert_allclose(first.T, T_ROBOT, atol=1e-12)
    assert first.stamp == pytest.approx(r.commands[0].stamp)


def test_every_command_carries_its_device_sample_stamp():
    r = Rig()
    r.run(0.1)
    r.engage()
    r.run(0.1, move=[0.01, 0, 0])
    stamps = [c.stamp for c in r.commands]
    assert all(abs((s - 100.0) / DT - round((s - 100.0) / DT)) < 1e-6 for s in stamps)
    assert stamps == sorted(stamps)


@pytest.mark.parametrize('axis', [0, 1, 2])
@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_scale_per_axis_and_alignment_signs(axis, sign):
    align = rpy_matrix([0.0, 0.0, math.pi / 2])  # device x → robot y, device y → robot -x
    r = Rig(scale=(2.0, 3.0, 4.0), alignment=align)
    r.run(0.05)
    r.engage()
    v = np.zeros(3)
    v[axis] = sign * 0.02
    r.run(0.5, move=v)
    r.run(0.1)
    d = r.commands[-1].T[:3, 3] - T_ROBOT[:3, 3]
    expect = align @ (np.array([2.0, 3.0, 4.0]) * v * 0.5)
    np.testing.assert_allclose(d, expect, atol=1e-9)


def test_clutch_ratchet_travel_and_no_motion_while_clutched():
    r = Rig(scale=(2.0, 2.0, 2.0))
    r.run(0.05)
    r.engage()
    for _ in range(3):
        r.run(2.0, move=[0.03, 0, 0])  # +60 mm
        r.buttons[0] = True
        r.run(0.05)
        assert r.b.state is TeleopState.CLUTCHED
        n = len(r.commands)
        r.run(2.0, move=[-0.03, 0, 0])  # back while clutched
        held = [c.T[:3, 3] for c in r.commands[n:]]
        assert np.ptp(np.array(held), axis=0).max() == 0.0
        r.buttons[0] = False
        before = r.commands[-1].T[:3, 3].copy()
        r.run(0.05)
        assert r.b.state is TeleopState.ENGAGED
        assert np.linalg.norm(r.commands[-1].T[:3, 3] - before) < 1e-9  # no jump on release
    travel = r.commands[-1].T[0, 3] - T_ROBOT[0, 3]
    assert travel == pytest.approx(3 * 0.060 * 2.0, abs=1e-6)


def test_a_stale_stream_disengages_within_50_ms():
    r = Rig()
    r.run(0.05)
    r.engage()
    t_last = r.t
    for _ in range(40):
        r.run(DT, sample=False)
        if r.b.state is TeleopState.DISABLED:
            break
    assert r.b.state is TeleopState.DISABLED and 'stale' in r.b.reason
    assert r.t - t_last <= 0.05 + DT + 1e-9


def test_nan_is_refused_persistent_nan_faults_and_reset_clears():
    r = Rig()
    r.run(0.05)
    r.engage()
    T_before = r.T.copy()
    r.p = np.array([np.nan, 0.0, 0.0])
    r.run(DT)
    assert r.b.counts[Rejection.NON_FINITE] == 1 and r.b.state is TeleopState.ENGAGED
    r.run(0.12)
    assert r.b.state is TeleopState.FAULT
    np.testing.assert_allclose(r.T, T_before)  # the arm held
    r.p = np.zeros(3)
    r.run(0.05)
    assert r.b.state is TeleopState.FAULT
    r.b.request(reset=True)
    r.run(DT)
    assert r.b.state is TeleopState.DISABLED


def test_one_sample_glitch_is_refused_and_a_confirmed_jump_relatches():
    r = Rig()
    r.run(0.05)
    r.engage()
    r.p = np.array([0.0, 0.03, 0.0])
    r.run(DT)
    r.p = np.zeros(3)
    r.run(0.05)
    assert r.b.counts[Rejection.GLITCH] == 1
    np.testing.assert_allclose(r.T, T_ROBOT, atol=1e-12)
    r.p = np.array([0.0, 0.03, 0.0])  # the device really is elsewhere now (a stall, an encoder reset)
    r.run(0.05)
    np.testing.assert_allclose(r.T, T_ROBOT, atol=1e-12)  # re-latched, no jump
    r.run(0.2, move=[0.0, 0.01, 0.0])
    assert r.T[1, 3] - T_ROBOT[1, 3] == pytest.approx(3.0 * 0.002, abs=1e-9)


def test_millimetres_as_metres_are_refused_and_fault():
    r = Rig()
    r.p = np.array([0.0, -110.0, -35.0]) * 1e-3 * 1e3
    r.run(0.2)
    assert r.b.counts[Rejection.UNITS] > 0 and 'millimetres' in r.b.last_rejection
    assert r.b.state is TeleopState.FAULT
    assert r.commands == []


def test_a_press_with_the_other_button_never_engages_and_a_stuck_engage_button_disengages():
    r = Rig(button_stuck_time=1.0)
    r.run(0.1)
    r.buttons = [True, True]  # the legacy lock chord
    r.run(1.0)
    assert r.b.state is TeleopState.DISABLED
    r.buttons = [False, False]
    r.run(0.1)
    r.buttons[1] = True  # engages after 0.3 s, then stays down
    r.run(0.5)
    assert r.b.state is TeleopState.ENGAGED
    r.run(1.0)
    assert r.b.state is TeleopState.DISABLED and 'stuck' in r.b.reason
    r.run(1.0)
    assert r.b.state is TeleopState.DISABLED


def test_stuck_clutch_holds_the_arm_and_is_reported():
    r = Rig(button_stuck_time=0.5)
    r.run(0.05)
    r.engage()
    r.buttons[0] = True
    r.run(0.05)
    T_clutch = r.T.copy()
    r.run(1.0, move=[0.02, 0, 0])
    assert r.b.state is TeleopState.CLUTCHED and r.b.stuck_events == 1
    np.testing.assert_allclose(r.T, T_clutch, atol=1e-12)


def test_toggle_off_and_deadman_release_disengage():
    r = Rig()
    r.run(0.05)
    r.engage()
    r.engage_off = r.buttons[1] = True
    r.run(0.4)
    assert r.b.state is TeleopState.DISABLED and 'toggled off' in r.b.reason
    h = Rig(engage_mode='hold')
    h.run(0.05)
    h.buttons[1] = True
    h.run(0.4)
    assert h.b.state is TeleopState.ENGAGED
    h.buttons[1] = False
    h.run(0.02)
    assert h.b.state is TeleopState.DISABLED and 'deadman' in h.b.reason


def test_leaving_the_deadman_volume_disengages():
    r = Rig()
    r.run(0.05)
    r.engage()
    r.run(3.0, move=[0.05, 0, 0])
    assert r.b.state is TeleopState.DISABLED and 'deadman volume' in r.b.reason


def test_rate_mode_twist_direction_deadband_and_limit():
    r = Rig(mode='rate')
    r.run(0.05)
    r.engage()
    r.run(0.1, move=[0.0, 0.02, 0.0])  # 2 mm: inside the 5 mm deadband
    assert np.all(r.commands[-1].twist == 0)
    r.run(0.9, move=[0.0, 0.02, 0.0])  # 20 mm to the left
    tw = r.commands[-1].twist
    assert tw[1] == pytest.approx(2.0 * 0.015, rel=1e-6) and abs(tw[0]) < 1e-12
    r.run(2.0, move=[0.0, 0.05, 0.0])
    assert np.linalg.norm(r.commands[-1].twist[:3]) == pytest.approx(0.15)


def test_hybrid_is_position_inside_the_bubble_and_rate_outside():
    r = Rig(mode='hybrid', scale=(1.0, 1.0, 1.0))
    r.run(0.05)
    r.engage()
    r.run(1.0, move=[0.0, 0.05, 0.0])  # 50 mm: inside the 60 mm semi-axis
    assert r.T[1, 3] - T_ROBOT[1, 3] == pytest.approx(0.05, abs=1e-9)
    r.run(0.4, move=[0.0, 0.05, 0.0])  # 70 mm: 10 mm beyond, rate 20 mm/s
    y1 = r.T[1, 3]
    r.run(0.5)
    assert r.T[1, 3] - y1 == pytest.approx(0.5 * 2.0 * 0.010, rel=0.02)


def test_boundary_force_points_back_inside_and_is_capped():
    r = Rig(force_rate=500.0)
    r.run(0.05)
    r.engage()
    r.run(1.0)  # past the ramp
    r.p = np.array([0.045, 0.0, 0.0])  # 10 mm beyond the +x face
    r.b.discontinuity = False
    r.run(0.01)
    f = r.forces[-1]
    assert f[0] < 0 and abs(f[1]) < 1e-9
    assert np.linalg.norm(f) <= 2.0 + 1e-12
    assert max(np.linalg.norm(x) for x in r.forces) <= 2.0 + 1e-12


def test_tracking_force_pulls_toward_a_robot_that_stopped():
    r = Rig(force_rate=500.0)
    r.run(0.05)
    r.engage()
    r.run(0.6)  # past the ramp
    stuck = r.T.copy()
    for _ in range(100):  # the robot does not follow: it stays at the latch pose
        r.t += DT
        r.p = r.p + np.array([0.0, 0.02, 0.0]) * DT
        r.b.robot(stuck, 0.5, r.t)
        r.b.sample(DeviceSample(r.t, r.p.copy(), np.eye(3), np.zeros(3)), r.t)
        r.b.step(r.t)
        force = r.b.force_step(r.t)
    assert force[1] < 0  # pulled back against the motion (+y)
    # 4 mm of device motion that the robot did not follow: 50 N/m x 4 mm
    assert abs(force[1]) == pytest.approx(50.0 * 0.004, rel=0.01)


def test_force_is_zero_when_disabled_and_ramps_in():
    r = Rig(force_rate=500.0)
    r.p = np.array([0.05, 0.0, 0.0])
    r.run(0.1)
    assert all(np.all(f == 0) for f in r.forces)
    r.engage()
    mags = [np.linalg.norm(f) for f in r.forces[-25:]]
    assert mags[-1] < 1.5 * 0.5  # ramping: below the 1.5 N of the spring


def test_rms_guard_limits_a_sustained_force():
    r = Rig(force_rate=500.0)
    r.run(0.05)
    r.engage()
    r.p = np.array([0.050, 0.0, 0.0])
    r.b.discontinuity = False
    r.run(3.0)
    tail = np.array([np.linalg.norm(f) for f in r.forces[-500:]])
    assert math.sqrt(np.mean(tail ** 2)) <= 0.88 + 1e-9


def test_no_drift_while_the_device_holds_still_with_noise():
    r = Rig(lowpass_cutoff=20.0)
    r.run(0.05)
    r.engage()
    rng = np.random.default_rng(1)
    for _ in range(2500):  # 5 s of a still stylus: quantised position, noisy gimbal
        r.t += DT
        R = rpy_matrix(rng.normal(0.0, 1.5e-3, 3))
        p = np.round(rng.normal(0.0, 2e-5, 3) / 5.5e-5) * 5.5e-5
        r.b.robot(r.T, 0.5, r.t)
        r.b.sample(DeviceSample(r.t, p, R, np.zeros(3)), r.t)
        out = r.b.step(r.t)
        if out.command is not None:
            r.T = out.command.T
    drift = np.linalg.norm(r.T[:3, 3] - T_ROBOT[:3, 3]) / 5.0
    assert drift < 1e-4  # < 0.1 mm/s


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match='rate mode'):
        Bridge(BridgeParams(mode='rate', output='ik_position'))
    with pytest.raises(ValueError, match='mode'):
        Bridge(BridgeParams(mode='velocity'))


def test_a_clutch_that_arrives_before_the_last_samples_of_a_stroke_lets_the_stroke_through():
    r = Rig(scale=(1.0, 1.0, 1.0))
    r.run(0.05)
    r.engage()
    r.run(0.5, move=[0.02, 0, 0])  # +10 mm
    t_edge = r.t + DT
    r.b.button(1, True, t_edge + 0.02)  # the press, stamped 20 ms after the newest sample, arrives early
    r.buttons[0] = True
    for _ in range(10):  # the samples of those 20 ms arrive after it: still mapped
        r.t += DT
        r.p = r.p + np.array([0.02, 0, 0]) * DT
        r.b.sample(DeviceSample(r.t, r.p.copy(), r.R.copy()), r.t)
        out = r.b.step(r.t)
        if out.command is not None:
            r.T = out.command.T
    assert r.b.state is TeleopState.ENGAGED
    r.run(0.05)
    assert r.b.state is TeleopState.CLUTCHED
    assert r.T[0, 3] - T_ROBOT[0, 3] == pytest.approx(0.010 + 0.0004, abs=2e-5)


def test_after_a_gap_in_the_stream_the_motion_is_not_taken_for_a_glitch():
    r = Rig(scale=(1.0, 1.0, 1.0), stale_timeout=1.0)
    r.run(0.05)
    r.engage()
    r.run(0.5, move=[0.0, 0.05, 0.0])
    r.run(0.2, move=[0.0, 0.05, 0.0], sample=False)  # 200 ms without samples: the stylus moves 10 mm
    r.run(0.3, move=[0.0, 0.05, 0.0])
    assert r.b.counts[Rejection.GLITCH] == 2  # held back until the next samples confirm the jump
    assert r.T[1, 3] - T_ROBOT[1, 3] == pytest.approx(0.050, abs=1e-9)  # then mapped: nothing lost


def test_a_glitch_after_a_gap_is_still_refused():
    r = Rig(stale_timeout=1.0)
    r.run(0.05)
    r.engage()
    r.run(0.1, sample=False)  # a 100 ms gap
    r.p = np.array([0.0, 0.03, 0.0])  # and then a one-sample 30 mm jump
    r.run(DT)
    r.p = np.zeros(3)
    r.run(0.05)
    assert r.b.counts[Rejection.GLITCH] == 1
    np.testing.assert_allclose(r.T, T_ROBOT, atol=1e-12)
