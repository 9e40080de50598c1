"""The teleop bridge driving the simulated PA10 (driver + servo), from the simulated Omni, over DDS.

Each test starts the driver (sim backend), the servo, the simulator and the bridge as processes.
The operator's motions and presses are the simulator's scripts; nothing is stubbed. Figures are
checked on what the bridge commands (``servo/pose``, ``servo/twist``, ``omni/servo_cf``, each
stamped with its device sample) and on the arm's measured joint states.
"""

import math
import os
import tempfile

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from pa10_kinematics import fk, load_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import time_to_sec
from pa10_msgs_py.msg import ServoStatus, TeleopStatus
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration
M = load_model()
Q0 = [0.0, 0.6, 0.3, 1.4, -0.4, 0.9, 0.2]  # bent, away from limits and singularities [rad]
#: The bridge's stale timeout in the tests whose subject is not the stale stream. On this shared
#: 2-core machine the simulator's stream stalls when other processes load it (measured: stamp gaps
#: of 56-337 ms at load average 8-12); at the default 50 ms such a stall disengages the bridge, which
#: is right for a real operator and wrong for a test of the clutch. The stale stream itself is
#: tested at the default.
STALL_TOLERANT = {'stale_timeout': 1.0}
#: The servo's joint_states watchdog likewise (its default 0.5 s was seen to expire under that load).
SERVO_TOLERANT = {'joint_state_timeout': 2.0}


def start_pa10(ros, q0=Q0):
    ros.run('pa10_driver', 'driver', parameters={'initial_positions': list(q0)})
    ros.run('pa10_kinematics', 'servo', parameters=SERVO_TOLERANT)
    js = ros.collect(names.JOINT_STATES, JointState, keep=2000)
    servo = ros.collect(names.SERVO_STATUS, ServoStatus, keep=2000)
    js.wait_for_count(1, 60.0)
    servo.wait_for(lambda m: bool(m) and m[-1].code == ServoStatus.IDLE, 60.0, 'servo IDLE')
    return js, servo


def start_teleop(ros, sim=None, bridge=None):
    """Simulator (not started) and bridge; returns the status, pose and force collectors."""
    simp = {'autostart': False, 'stall_probability': 0.0, **(sim or {})}
    ps = ros.run('pa10_teleop', 'omni_sim', parameters=simp)
    pb = ros.run('pa10_teleop', 'omni_bridge', parameters=bridge or {})
    status = ros.collect(names.TELEOP_STATUS, TeleopStatus)
    poses = ros.collect(names.SERVO_POSE, PoseStamped)
    forces = ros.collect(names.OMNI_SERVO_CF, WrenchStamped)
    status.wait_for_message(lambda m: m.samples_accepted > 10 and m.robot_ready, 60.0,
                            'the bridge reading the device, the PA10 ready')
    ros.wait_until(lambda: ros.node.count_subscribers(names.SERVO_POSE) >= 2, 30.0, 'servo/pose matched')
    return status, poses, forces, (ps, pb)


def start_script(ros):
    ros.call(ros.client(Trigger, names.OMNI_SIM_START), Trigger.Request(), 30.0, attempts=3)


def flange(msg):
    return fk(np.array(msg.position), M)[:3, 3]


def positions(poses):
    return np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in poses])


def transitions(status):
    """(stamp, state, reason) of every transition seen."""
    out, last = [], None
    for m in status.snapshot():
        key = (time_to_sec(m.transition_stamp), m.state)
        if key != last:
            out.append((key[0], m.state, m.reason))
            last = key
    return out


def test_clutch_ratchet_travel_no_motion_while_clutched_and_no_jump_on_release():
    stroke_time = 1.0
    duration = 1.5 + 3 * (2 * stroke_time + 1.2)  # the script's three strokes
    with RosHarness() as ros:
        js, _ = start_pa10(ros)
        status, poses, _, _ = start_teleop(
            ros, sim={'script': 'clutch_ratchet', 'stroke_time': stroke_time, 'rigid_hand': True,
                      'presses': [f'2@{duration + 0.3}+0.5']},  # and a toggle off at the end
            bridge={'scale': [1.0, 1.0, 1.0], **STALL_TOLERANT})
        p_start = flange(js.last)
        start_script(ros)
        status.wait_for_message(lambda m: m.state == TeleopStatus.DISABLED and 'toggled off' in m.reason,
                                duration + 20.0, 'the toggle off after the strokes')
        tr = transitions(status)
        states = [s for _, s, _ in tr]
        assert states.count(TeleopStatus.CLUTCHED) == 3 and TeleopStatus.FAULT not in states, tr
        cmd = poses.snapshot()
        p = positions(cmd)
        t = np.array([time_to_sec(m.header.stamp) for m in cmd])
        # travel: 3 strokes x 60 mm x scale 1, within 1 mm (the commanded path and the arm)
        assert p[-1, 0] - p[0, 0] == pytest.approx(0.180, abs=1e-3), (tr, p[::200, 0])
        js.wait_for(lambda m: max(abs(v) for v in m[-1].velocity) < 1e-3, 10.0, 'the arm at rest')
        assert flange(js.last)[0] - p_start[0] == pytest.approx(0.180, abs=1e-3)
        for (t_in, s_in, _), (t_out, _, why) in zip(tr, tr[1:]):
            if s_in != TeleopStatus.CLUTCHED:
                continue
            held = p[(t >= t_in) & (t < t_out)]
            assert len(held) > 50 and np.ptp(held, axis=0).max() < 1e-9  # nothing while clutched
            before, after = p[t < t_out][-1], p[t >= t_out][:5]
            assert np.linalg.norm(after - before, axis=1).max() < 1e-3, why  # no jump on release


def test_a_stale_stream_disengages_within_50_ms_and_the_arm_holds():
    with RosHarness() as ros:
        js, _ = start_pa10(ros)
        status, poses, forces, _ = start_teleop(
            ros, sim={'script': 'hold', 'presses': ['2@0.2+0.5'], 'faults': ['stream_stop@2.0']})
        start_script(ros)
        status.wait_for_message(lambda m: m.state == TeleopStatus.ENGAGED, 20.0, 'engaged')
        end = status.wait_for_message(lambda m: m.state == TeleopStatus.DISABLED and 'stale' in m.reason, 20.0,
                                      'the stale stream to disengage')
        # no valid sample for 50 ms disengages at the next loop tick (5 ms)
        delay = time_to_sec(end.transition_stamp) - time_to_sec(end.last_sample_stamp)
        assert 0.05 < delay <= 0.05 + 0.010, delay
        forces.wait_for(lambda m: any(time_to_sec(x.header.stamp) > time_to_sec(end.transition_stamp) for x in m),
                        5.0, 'a force after the disengage')
        after = [x for x in forces.snapshot() if time_to_sec(x.header.stamp) > time_to_sec(end.transition_stamp)]
        assert all(x.wrench.force.x == x.wrench.force.y == x.wrench.force.z == 0.0 for x in after)
        p = positions(poses.snapshot())
        assert np.linalg.norm(p - p[0], axis=1).max() < 0.5e-3


def test_glitches_nan_a_stuck_clutch_and_millimetres_are_refused_and_the_arm_holds():
    with RosHarness() as ros:
        js, _ = start_pa10(ros)
        # each one-sample fault four times: the stream is best effort, and a loaded bridge may miss a sample
        faults = [f'{f}@{t + 0.1 * k:.1f}' for f, t in (('glitch', 1.2), ('nan_sample', 1.7), ('duplicate_stamp', 2.2))
                  for k in range(4)] + ['button_stuck@2.8+2.0', 'millimetres@5.3']
        status, poses, _, _ = start_teleop(
            ros, sim={'script': 'hold', 'centre': [0.0, 0.020, 0.010], 'presses': ['2@0.3+0.5'], 'faults': faults,
                      'fault_button': 1},
            bridge={'button_stuck_time': 1.0, **STALL_TOLERANT})
        p0 = flange(js.last)
        start_script(ros)
        status.wait_for_message(lambda m: m.state == TeleopStatus.ENGAGED, 20.0, 'engaged')
        end = status.wait_for_message(lambda m: m.state == TeleopStatus.FAULT, 30.0, 'FAULT on millimetres')
        assert end.glitches >= 1 and end.non_finite_samples >= 1 and end.unit_errors >= 1
        assert 'millimetres' in end.reason
        seen = status.snapshot()
        assert any(m.state == TeleopStatus.CLUTCHED and m.button_stuck for m in seen)
        p = positions(poses.snapshot())
        assert len(p) > 100 and np.linalg.norm(p - p[0], axis=1).max() < 0.5e-3  # noise only
        arm = np.array([flange(m) for m in js.snapshot()])
        assert np.linalg.norm(arm - p0, axis=1).max() < 0.5e-3


def test_scale_and_alignment_per_axis_then_rate_and_hybrid_modes():
    align = [0.0, 0.0, math.pi / 2]  # device x → robot y, device y → robot -x, z → z
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    scale = np.array([1.5, 2.0, 2.5])
    period = 2.0  # axis_sines: 0 → +40 mm → 0 on x, then y, then z
    with RosHarness() as ros:
        js, _ = start_pa10(ros)
        sim = {'script': 'axis_sines', 'period': period, 'presses': ['2@0.2+0.5'], 'lead_in': 1.0,
               'rigid_hand': True}
        device = ros.collect(names.OMNI_MEASURED_CP, PoseStamped)
        bridge = {'scale': [float(x) for x in scale], 'alignment_rpy': align, 'lowpass_cutoff': 0.0,
                  **STALL_TOLERANT}
        status, poses, _, procs = start_teleop(ros, sim=sim, bridge=bridge)
        start_script(ros)
        status.wait_for_message(lambda m: m.state == TeleopStatus.ENGAGED, 20.0, 'engaged')
        poses.wait_for(lambda m: len(m) > 0 and time_to_sec(m[-1].header.stamp) > time_to_sec(m[0].header.stamp)
                       + 1.0 + 3 * period, 30.0, 'the three axes')
        cmd = poses.snapshot()
        p, t = positions(cmd), np.array([time_to_sec(m.header.stamp) for m in cmd])
        dev = {time_to_sec(m.header.stamp): m.pose.position for m in device.snapshot()}
        both = [(k, dev[t[k]]) for k in range(len(t)) if t[k] in dev]  # the command and its own sample
        assert len(both) > 100  # (this process keeps what it can of the 500 Hz streams on a loaded machine)
        k0, d0 = both[0]
        d0 = np.array([d0.x, d0.y, d0.z])
        for k, d in both:  # every command is the device's displacement, scaled per axis and aligned
            expect = R @ (scale * (np.array([d.x, d.y, d.z]) - d0))
            assert np.linalg.norm(p[k] - p[k0] - expect) < 0.5e-3, (t[k] - t[k0], p[k] - p[k0], expect)
        for axis in range(3):  # and each axis went its full 40 mm, with its sign
            reach = ((p - p[0]) @ R[:, axis]).max()
            assert reach == pytest.approx(0.040 * scale[axis], abs=1e-3), (axis, np.ptp(p, axis=0))
        for proc in procs:
            proc.stop()
        # rate mode: the offset from the engage point commands a twist
        twists = ros.collect(names.SERVO_TWIST, TwistStamped)
        status, _, _, procs = start_teleop(ros, sim=sim, bridge={'mode': 'rate', 'alignment_rpy': align,
                                                                 **STALL_TOLERANT})
        start_script(ros)
        twists.wait_for(lambda m: sum(1 for x in m if x.twist.linear.z > 0.05) > 10, 30.0, 'rate along +z')
        tw = np.array([[m.twist.linear.x, m.twist.linear.y, m.twist.linear.z] for m in twists.snapshot()])
        peak = tw[np.argmax(np.linalg.norm(tw, axis=1))]
        assert np.linalg.norm(peak) == pytest.approx(2.0 * (0.040 - 0.005), rel=0.1)  # gain x (offset - deadband)
        assert tw[:, 1].max() == pytest.approx(0.07, rel=0.1) and tw[:, 0].min() == pytest.approx(-0.07, rel=0.1)
        for proc in procs:
            proc.stop()
        # hybrid: position inside the bubble (x semi-axis 30 mm), rate beyond it (the +x leg reaches 55 mm)
        status, poses, _, procs = start_teleop(
            ros, sim={'script': 'boundary_probe', 'presses': ['2@0.2+0.5'], 'lead_in': 1.0, 'rigid_hand': True},
            bridge={'mode': 'hybrid', 'scale': [1.0, 1.0, 1.0], **STALL_TOLERANT})
        start_script(ros)
        leg = 2 * 0.055 / 0.05
        poses.wait_for(lambda m: len(m) > 0 and time_to_sec(m[-1].header.stamp) > time_to_sec(m[0].header.stamp)
                       + 0.5 + leg + 0.3, 30.0, 'the +x leg and back')
        cmd = poses.snapshot()
        p, t = positions(cmd), np.array([time_to_sec(m.header.stamp) for m in cmd])
        back = int(np.argmin(np.abs(t - (t[0] + 0.5 + leg))))
        offset = p[back, 0] - p[0, 0]  # the device is back at the centre: the robot kept the rate offset
        expect = 2 * 2.0 * 0.025 ** 2 / (2 * 0.05)  # ∫ gain·(x − 30 mm) dt over out and back at 50 mm/s
        assert offset == pytest.approx(expect, rel=0.25)
        assert p[:back, 0].max() - p[0, 0] > 0.030 + 0.8 * expect


def test_force_feedback_appears_at_a_joint_limit_points_back_and_never_exceeds_the_cap():
    q0 = [math.radians(169.0), 0.5, 0.0, 1.2, 0.0, 0.8, 0.0]  # S1 8° from its +177° limit
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, 'push.csv')
        with open(path, 'w', encoding='utf-8') as f:  # the operator pushes 40 mm toward -y (S1 → +limit)
            f.write('t,' + ','.join(f'm{i}' for i in range(16)) + '\n')
            for t in np.arange(0.0, 4.01, 0.01):
                y = -0.040 * min(1.0, max(0.0, (t - 0.8) / 2.0))
                T = np.eye(4)
                T[1, 3] = y
                f.write(f'{t:.3f},' + ','.join(f'{v:.9g}' for v in T.ravel()) + '\n')
        with RosHarness() as ros:
            js, servo = start_pa10(ros, q0)
            status, _, forces, _ = start_teleop(
                ros, sim={'script': 'replay', 'replay_file': path, 'presses': ['2@0.1+0.5']}, bridge=STALL_TOLERANT)
            start_script(ros)
            servo.wait_for(lambda m: any(x.code == ServoStatus.JOINT_LIMIT for x in m), 30.0, 'servo JOINT_LIMIT')
            forces.wait_for(lambda m: any(x.wrench.force.y > 0.3 for x in m), 20.0, 'a force back toward +y')
            f = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in forces.snapshot()])
            k = int(np.argmax(np.linalg.norm(f, axis=1)))
            assert f[k, 1] > 0 and abs(f[k, 1]) > 3 * max(abs(f[k, 0]), abs(f[k, 2]))  # back against the push
            assert np.linalg.norm(f, axis=1).max() <= 2.0 + 1e-9
            assert status.last.state == TeleopStatus.ENGAGED
            q = np.array(js.last.position)
            assert q[0] < M.q_max[0]  # the servo kept S1 inside its limit
