"""The record / play nodes' ROS surface in-process: parameters from the schema, QoS matching rules.

Marked ``integration``: the nodes live in a real rclpy context (own domain id, localhost only),
although nothing crosses a process boundary.
"""

from __future__ import annotations

import os

import pytest
import rclpy
from rclpy.context import Context
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from pa10_msgs_py import bag
from pa10_msgs_py.bag_play import SCHEMA as PLAY_SCHEMA
from pa10_msgs_py.bag_play import Player, offer_qos
from pa10_msgs_py.bag_record import SCHEMA as RECORD_SCHEMA
from pa10_msgs_py.bag_record import Recorder, request_qos
from pa10_msgs_py.names import COMMAND_QOS, LATCHED_QOS, STATE_QOS, SUITE_TOPICS
from pa10_msgs_py.testing import reserved_domain_id

pytestmark = pytest.mark.integration


@pytest.fixture
def context():
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    with reserved_domain_id() as dom:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=dom)
        try:
            yield ctx
        finally:
            rclpy.try_shutdown(context=ctx)


def test_recorder_declares_its_schema(context, tmp_path):
    node = Recorder({'output': str(tmp_path / 'b'), 'max_bag_duration': 5.0}, context=context)
    try:
        for p in RECORD_SCHEMA:
            assert node.has_parameter(p.name), p.name
        assert node.get_parameter('topics').value == list(SUITE_TOPICS)
        assert node.get_parameter('max_bag_duration').value == 5.0
        assert node.get_parameter('compression').value == 'zstd'
        assert not node.set_parameters([rclpy.parameter.Parameter('compression', value='lz4')])[0].successful
        with pytest.raises(bag.UnknownTypeError, match="foo_msgs/msg/Bar.*No module named 'foo_msgs'"):
            node._subscribe('/foreign', 'foo_msgs/msg/Bar', [STATE_QOS])
        assert '/foreign' not in node.writer.topics
    finally:
        node.finish()
        node.destroy_node()
    assert (tmp_path / 'b' / 'metadata.yaml').is_file()
    assert bag.BagReader(tmp_path / 'b').message_count == 0


def test_player_declares_its_schema_and_offers_recorded_qos(context, tmp_path):
    with bag.BagWriter(tmp_path / 'b') as w:
        w.add_topic('robot_description', 'std_msgs/msg/String', [LATCHED_QOS])
        w.write_message('robot_description', String(data='x'), 1)
    node = Player({'bag': str(tmp_path / 'b'), 'rate': 3.0}, context=context)
    try:
        for p in PLAY_SCHEMA:
            assert node.has_parameter(p.name), p.name
        assert node.get_parameter('rate').value == 3.0
        assert node.get_parameter('topics').value == ['*']
        (info,) = node.get_publishers_info_by_topic('/robot_description')
        assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    finally:
        node.destroy_node()
    with pytest.raises(bag.BagNotFoundError):
        Player({'bag': str(tmp_path / 'nope')}, context=context)


def test_request_qos_matches_every_publisher():
    q = request_qos([STATE_QOS, STATE_QOS], 1000)
    assert (q.reliability, q.durability, q.history, q.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, HistoryPolicy.KEEP_LAST, 1000)
    assert request_qos([STATE_QOS, COMMAND_QOS], 10).reliability == ReliabilityPolicy.BEST_EFFORT
    assert request_qos([LATCHED_QOS], 10).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert request_qos([LATCHED_QOS, STATE_QOS], 10).durability == DurabilityPolicy.VOLATILE


def test_offer_qos_follows_rosbag2():
    def topic(*profiles):
        return bag.TopicInfo('/t', 'std_msgs/msg/String', offered_qos_profiles=[bag.qos_dict(p) for p in profiles])

    q = offer_qos(topic(LATCHED_QOS))
    assert (q.reliability, q.durability, q.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 10)
    q = offer_qos(topic(COMMAND_QOS), depth=1000)
    assert q.reliability == ReliabilityPolicy.BEST_EFFORT and q.depth == 1000
    assert offer_qos(topic(LATCHED_QOS), depth=1000).depth == 10
    mixed = offer_qos(topic(STATE_QOS, COMMAND_QOS))  # disagree → rosbag2's default offer
    assert (mixed.reliability, mixed.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    assert offer_qos(topic()).reliability == ReliabilityPolicy.RELIABLE
    discovered = bag.qos_dict({**bag.qos_dict(QoSProfile(depth=1)), 'history': 'unknown', 'depth': 0,
                               'deadline': bag.INFINITE_NS})
    q = offer_qos(bag.TopicInfo('/t', 'std_msgs/msg/String', offered_qos_profiles=[discovered]))
    assert q.history == HistoryPolicy.KEEP_LAST and q.depth == 10
    assert q.deadline.nanoseconds == bag.INFINITE_NS
