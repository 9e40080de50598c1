"""Integration tests of the servo node with the simulated driver, through real DDS (launch-free).

Few and short: the core's behaviour is unit-tested in ``pa10_kinematics/test/test_servo.py``; these
check that each input reaches the arm through the ROS interface, that a stale stream halts, that
invalid input is refused with the node alive, and that pause works. Tolerances are loose because
the figures depend on the machine's load (the servo's exact figures are in E3).
"""

import math
import threading

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header
from std_srvs.srv import SetBool

from pa10_kinematics import arm_angle, fk, load_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import matrix_to_pose, time_to_sec
from pa10_msgs_py.msg import ServoStatus
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration

M = load_model()
#: A bent start pose away from singularities and limits [rad].
Q0 = [0.0, 0.6, 0.3, 1.4, -0.4, 0.9, 0.2]


class Streamer:
    """Publish a message factory's output at ``rate`` Hz on a thread, stamped now, until stopped."""

    def __init__(self, ros, pub, make, rate=100.0):
        self.ros, self.pub, self.make, self.period = ros, pub, make, 1.0 / rate
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            msg = self.make()
            if hasattr(msg, 'header'):
                msg.header.stamp = self.ros.node.get_clock().now().to_msg()
            self.pub.publish(msg)
            self._stop.wait(self.period)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(2.0)


def start(ros):
    ros.run('pa10_driver', 'driver', parameters={'initial_positions': Q0})
    ros.run('pa10_kinematics', 'servo')
    js = ros.collect(names.JOINT_STATES, JointState, keep=20)
    status = ros.collect(names.SERVO_STATUS, ServoStatus, keep=200)
    js.wait_for_count(1, 60.0)
    status.wait_for(lambda m: bool(m) and m[-1].code == ServoStatus.IDLE, 60.0, 'servo IDLE')
    return js, status


def q_now(js):
    return np.array(js.last.position)


def settled(js, tol=1e-3):
    return lambda: js.last is not None and max(abs(v) for v in js.last.velocity) < tol


def test_twist_moves_the_flange_then_a_stale_stream_halts_and_holds():
    with RosHarness() as ros:
        js, status = start(ros)
        pub = ros.publisher(names.SERVO_TWIST, TwistStamped, names.COMMAND_PUB_QOS)
        ros.wait_for_subscribers(pub, 1, 30.0)
        T0 = fk(q_now(js), M)

        def twist():
            m = TwistStamped()
            m.header.frame_id = names.BASE_FRAME
            m.twist.linear.z = 0.05  # [m/s]
            return m
        with Streamer(ros, pub, twist):
            js.wait_for(lambda m: fk(np.array(m[-1].position), M)[2, 3] - T0[2, 3] > 0.03, 30.0, 'flange +30 mm z')
        status.wait_for(lambda m: m[-1].code == ServoStatus.COMMAND_TIMEOUT, 10.0, 'COMMAND_TIMEOUT')
        ros.wait_until(settled(js), 10.0, 'arm at rest')
        T1 = fk(q_now(js), M)
        d = T1[:3, 3] - T0[:3, 3]
        assert d[2] > 0.03
        assert math.hypot(d[0], d[1]) < 0.002 * d[2] / 0.03  # moved along z (< 2 mm sideways per 30 mm)
        R = T1[:3, :3] @ T0[:3, :3].T
        assert math.degrees(math.acos(min(1.0, (np.trace(R) - 1) / 2))) < 0.5
        # Held: no drift while stale.
        p_hold = T1[:3, 3].copy()
        t_hold = time_to_sec(js.last.header.stamp)
        js.wait_for(lambda m: time_to_sec(m[-1].header.stamp) - t_hold > 0.5, 10.0, '0.5 s of joint_states')
        assert np.linalg.norm(fk(q_now(js), M)[:3, 3] - p_hold) < 2e-4


def publish_until(ros, pub, make_msg, status, predicate, what, timeout=10.0):
    """Publish ``make_msg()`` every poll until the newest ``servo/status`` satisfies ``predicate``."""
    def attempt():
        pub.publish(make_msg())
        last = status.last
        return last is not None and predicate(last)

    ros.wait_until(attempt, timeout, f'servo/status to report {what}')


def test_joint_jog_pose_arm_angle_rate_pause_and_invalid_input():
    with RosHarness() as ros:
        js, status = start(ros)
        jog = ros.publisher(names.SERVO_JOINT_JOG, JointState, names.COMMAND_PUB_QOS)
        tw = ros.publisher(names.SERVO_TWIST, TwistStamped, names.COMMAND_PUB_QOS)
        pose = ros.publisher(names.SERVO_POSE, PoseStamped, names.COMMAND_PUB_QOS)
        rate = ros.publisher(names.SERVO_ARM_ANGLE_RATE, Float64, names.COMMAND_PUB_QOS)
        for p in (jog, tw, pose, rate):
            ros.wait_for_subscribers(p, 1, 30.0)

        # Invalid input: refused with a status, the node keeps running. The command topics are
        # best effort (a single sample can be lost before the subscription has matched), so each
        # bad command is re-sent until the servo reports it.
        def bad_frame():
            m = TwistStamped()
            m.header.frame_id = 'world'
            m.header.stamp = ros.node.get_clock().now().to_msg()
            return m

        publish_until(ros, tw, bad_frame, status, lambda m: m.code == ServoStatus.INVALID_COMMAND, 'refusal')
        st = status.last
        assert st.invalid_commands >= 1 and 'world' in st.message
        refused = st.invalid_commands

        def nan_twist():
            m = TwistStamped()
            m.header.stamp = ros.node.get_clock().now().to_msg()
            m.twist.linear.x = float('nan')
            return m

        publish_until(ros, tw, nan_twist, status, lambda m: m.invalid_commands > refused, 'a NaN refusal')
        refused = status.last.invalid_commands

        def future_twist():  # stamped by a clock 10 s ahead: it would never time out
            m = TwistStamped()
            m.header.stamp = (ros.node.get_clock().now() + Duration(seconds=10.0)).to_msg()
            m.twist.linear.z = 0.01
            return m

        publish_until(ros, tw, future_twist, status,
                      lambda m: m.invalid_commands > refused and 'future' in m.message, 'a future-stamp refusal')

        # Joint jog: pa10_e2 at 0.3 rad/s.
        q0 = q_now(js)

        def jog_msg():
            m = JointState()
            m.name = ['pa10_e2']
            m.velocity = [0.3]
            return m
        with Streamer(ros, jog, jog_msg):
            js.wait_for(lambda m: m[-1].position[4] - q0[4] > 0.1, 20.0, 'pa10_e2 +0.1 rad')
        ros.wait_until(settled(js), 10.0, 'arm at rest')
        dq = q_now(js) - q0
        assert dq[4] > 0.1 and np.max(np.abs(np.delete(dq, 4))) < 0.01

        # Arm-angle rate: the elbow turns, the flange stays.
        q1 = q_now(js)
        T1 = fk(q1, M)
        psi1 = arm_angle(q1, M)
        with Streamer(ros, rate, lambda: Float64(data=0.3)):
            js.wait_for(lambda m: abs(math.remainder(arm_angle(np.array(m[-1].position), M) - psi1, 2 * math.pi))
                        > 0.1, 20.0, 'arm angle +0.1 rad')
        ros.wait_until(settled(js), 10.0, 'arm at rest')
        q2 = q_now(js)
        assert math.remainder(arm_angle(q2, M) - psi1, 2 * math.pi) > 0.1
        assert np.linalg.norm(fk(q2, M)[:3, 3] - T1[:3, 3]) < 2e-3

        # Pose target 20 mm away: reached within 1 mm.
        T_goal = fk(q2, M).copy()
        T_goal[:3, 3] += [0.0, 0.02, 0.0]

        def pose_msg():
            m = PoseStamped()
            m.header.frame_id = names.BASE_FRAME
            m.pose = matrix_to_pose(T_goal)
            return m
        with Streamer(ros, pose, pose_msg, rate=50.0):
            js.wait_for(lambda m: np.linalg.norm(fk(np.array(m[-1].position), M)[:3, 3] - T_goal[:3, 3]) < 1e-3,
                        30.0, 'pose target within 1 mm')

        # Pause: refused motion while paused.
        cli = ros.client(SetBool, names.SERVO_PAUSE)
        assert ros.call(cli, SetBool.Request(data=True), 10.0).success
        with Streamer(ros, tw, lambda: TwistStamped(header=Header(frame_id=names.BASE_FRAME))):
            status.wait_for_message(lambda m: m.code == ServoStatus.PAUSED, 10.0)
        assert ros.call(cli, SetBool.Request(data=False), 10.0).success
