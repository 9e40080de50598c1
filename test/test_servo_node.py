"""The servo node's ROS surface in-process: parameters agree with the schema, live changes apply."""

import pytest
from rclpy.parameter import Parameter

from pa10_kinematics.nodes.servo import SCHEMA, ServoNode
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration


def test_parameters_follow_the_schema_and_live_changes_reach_the_core():
    with RosHarness() as ros:
        node = ros.add_node(ServoNode(**ros.node_kwargs(), parameter_overrides=[Parameter('rate', value=250.0)]))
        for p in SCHEMA:
            assert node.has_parameter(p.name), p.name
            value = node.get_parameter(p.name).value
            expected = 250.0 if p.name == 'rate' else p.default
            assert (list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') else value) == (
                list(expected) if isinstance(expected, (list, tuple)) else expected), p.name
            desc = node.describe_parameter(p.name)
            assert desc.read_only == p.read_only, p.name
        assert node.servo.dt == pytest.approx(1.0 / 250.0)
        # Out of range and read-only writes are refused; a valid one reaches the core.
        assert not node.set_parameters([Parameter('singularity_hard', value=-1.0)])[0].successful
        assert not node.set_parameters([Parameter('rate', value=100.0)])[0].successful
        assert not node.set_parameters([Parameter('mode', value='fast')])[0].successful
        assert node.set_parameters([Parameter('position_gain', value=7.5)])[0].successful
        ros.wait_until(lambda: node.servo.params.position_gain == 7.5, 5.0, 'position_gain applied by the loop')
