"""Test helper (not a test): publish suite-like topics with sequence numbers, in its own process.

Run as ``python -P test/bag_test_publisher.py --duration 10`` inside the suite environment (the
integration test starts it with the test's ROS domain). It

1. publishes one latched ``robot_description`` (transient local) at once;
2. waits (bounded) until every stream publisher has ``--subscribers`` subscribers;
3. publishes (history ``--depth``, see :func:`qos`) for ``--duration`` seconds on a 2 ms grid:
   ``joint_states`` and ``command/velocity`` at
   500 Hz, ``driver_state``, ``kinematic_state``, ``servo/status``, ``servo/twist`` at 100 Hz;
4. waits until every reliable message is acknowledged, prints ``published <topic> <count>`` lines
   and ``done``, then keeps the latched publisher alive until SIGINT/SIGTERM.

Message ``seq`` of a topic is :func:`make` ``(topic, seq)``: content, including the header stamp, is a
function of the sequence number alone, so a test can check every recorded message field by field.
"""

from __future__ import annotations

import argparse
import sys
import time

from geometry_msgs.msg import TwistStamped
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from pa10_msgs_py.msg import DriverState, KinematicState, ServoStatus
from pa10_msgs_py.names import (
    COMMAND_PUB_QOS,
    COMMAND_VELOCITY,
    DRIVER_STATE,
    JOINT_NAMES,
    JOINT_STATES,
    KINEMATIC_STATE,
    LATCHED_QOS,
    ROBOT_DESCRIPTION,
    SERVO_STATUS,
    SERVO_TWIST,
    STATE_QOS,
)

T0 = 1_700_000_000_000_000_000  # [ns] stamp of message 0
TICK = 0.002  # [s] publishing grid (500 Hz)
#: topic → (type, ticks between messages, QoS)
STREAMS = {
    JOINT_STATES: (JointState, 1, STATE_QOS),
    COMMAND_VELOCITY: (JointState, 1, COMMAND_PUB_QOS),
    DRIVER_STATE: (DriverState, 5, STATE_QOS),
    KINEMATIC_STATE: (KinematicState, 5, STATE_QOS),
    SERVO_STATUS: (ServoStatus, 5, STATE_QOS),
    SERVO_TWIST: (TwistStamped, 5, COMMAND_PUB_QOS),
}
ROBOT_DESCRIPTION_TEXT = '<robot name="pa10"><link name="pa10_base_link"/></robot>'


def make(topic: str, seq: int):
    """Message number ``seq`` of ``topic`` (deterministic)."""
    cls, every, _ = STREAMS[topic]
    msg = cls()
    ns = T0 + seq * every * int(TICK * 1e9)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    msg.header.frame_id = f'seq{seq}'
    if cls is JointState:
        msg.name = list(JOINT_NAMES)
        msg.position = [seq + 0.1 * k for k in range(7)]
        msg.velocity = [-0.01 * seq * k for k in range(7)]
        msg.effort = [float(seq % 97)] * 7
    elif cls is DriverState:
        msg.backend, msg.cycles, msg.alarm_codes = 'sim', seq, [seq % 65536] * 7
    elif cls is KinematicState:
        msg.positions, msg.arm_angle = [0.5 * seq] * 7, 1e-3 * seq
    elif cls is ServoStatus:
        msg.code, msg.message, msg.invalid_commands = seq % 10, f'status {seq}', seq
    elif cls is TwistStamped:
        msg.twist.linear.x, msg.twist.angular.z = 1e-3 * seq, -1e-3 * seq
    return msg


def qos(profile: QoSProfile, depth: int) -> QoSProfile:
    """``profile`` with a deeper history (the suite's reliability and durability).

    With the suite's depth (10, or 1 for commands) a reliable writer overwrites samples not yet
    acknowledged when the reader's process is starved for more than depth / rate (20 ms at 500 Hz):
    the samples are then lost at the DDS level, for any subscriber. On this shared 2-core machine
    (load average 10 while other engineers test) that happens, so the loss test publishes with
    2 s of history and checks what the recorder can be responsible for.
    """
    if depth <= 0:
        return profile
    return QoSProfile(history=profile.history, depth=depth, reliability=profile.reliability,
                      durability=profile.durability)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--duration', type=float, default=10.0, help='publishing time [s]')
    parser.add_argument('--subscribers', type=int, default=1, help='wait for this many subscribers per topic')
    parser.add_argument('--topics', nargs='*', default=list(STREAMS), help='streams to publish')
    parser.add_argument('--depth', type=int, default=1000,
                        help='history depth of the stream publishers (0 = the suite QoS depth as it is)')
    args = parser.parse_args()

    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException

    rclpy.init()
    node = rclpy.create_node('bag_test_publisher')
    try:
        latched = node.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        latched.publish(String(data=ROBOT_DESCRIPTION_TEXT))
        pubs = {t: node.create_publisher(STREAMS[t][0], t, qos(STREAMS[t][2], args.depth)) for t in args.topics}
        deadline = time.monotonic() + 20.0
        while any(p.get_subscription_count() < args.subscribers for p in pubs.values()):
            if time.monotonic() > deadline:
                print('no subscribers', flush=True)
                return 1
            time.sleep(0.01)  # polling discovery with a bound
        ticks = int(round(args.duration / TICK))
        counts = dict.fromkeys(pubs, 0)
        start = time.monotonic()
        for tick in range(ticks):
            delay = start + tick * TICK - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            for topic, pub in pubs.items():
                every = STREAMS[topic][1]
                if tick % every == 0:
                    pub.publish(make(topic, tick // every))
                    counts[topic] += 1
        for pub in pubs.values():
            pub.wait_for_all_acked(Duration(seconds=10.0))
        elapsed = time.monotonic() - start
        for topic, n in counts.items():
            print(f'published {topic} {n}', flush=True)
        print(f'done in {elapsed:.3f} s', flush=True)
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
