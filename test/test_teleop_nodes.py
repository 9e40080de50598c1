"""The teleop nodes' ROS surface: every schema parameter reaches the core; the arm angle is live."""

import dataclasses

import pytest
from rclpy.parameter import Parameter

from pa10_teleop.bridge import BridgeParams
from pa10_teleop.force import ForceParams
from pa10_teleop.nodes import omni_bridge

pytestmark = pytest.mark.integration

#: Bridge parameters that configure the node, not the core.
NODE_ONLY = {'input_profile', 'frame_id', 'pose_unit', 'saw_front_back', 'status_rate', 'model_preset',
             'realtime_priority', 'alignment_rpy'}
#: Schema names of the core's force parameters.
FORCE = {'boundary_stiffness': 'boundary_stiffness', 'tracking_stiffness': 'tracking_stiffness', 'damping': 'damping',
         'force_cap': 'cap', 'force_rms_limit': 'rms_limit', 'force_ramp': 'ramp'}


def test_every_bridge_parameter_reaches_the_core():
    """A parameter missing from the mapping would be declared and silently not applied."""
    base = {p.name: p.default for p in omni_bridge.SCHEMA}
    ref = omni_bridge.bridge_params(base)
    core = {f.name for f in dataclasses.fields(BridgeParams)}
    for p in omni_bridge.SCHEMA:
        if p.name in NODE_ONLY or isinstance(p.default, str):
            continue
        changed = dict(base)
        if isinstance(p.default, bool):
            changed[p.name] = not p.default
        elif isinstance(p.default, list):
            changed[p.name] = [x * 0.5 + 0.01 for x in p.default]
        else:
            changed[p.name] = type(p.default)(p.range[0] if p.default != p.range[0] else p.range[1])
        got = omni_bridge.bridge_params(changed)
        if p.name in FORCE:
            assert getattr(got.force, FORCE[p.name]) != getattr(ref.force, FORCE[p.name]), p.name
        else:
            assert p.name in core, p.name
            assert getattr(got, p.name) != getattr(ref, p.name), p.name
    assert {f.name for f in dataclasses.fields(ForceParams)} >= set(FORCE.values())


def test_bridge_parameters_follow_the_schema_and_the_arm_angle_is_live():
    from pa10_msgs_py.testing import RosHarness

    with RosHarness() as ros:
        node = ros.add_node(omni_bridge.OmniBridge(**ros.node_kwargs(), parameter_overrides=[
            Parameter('realtime_priority', value=0)]))
        for p in omni_bridge.SCHEMA:
            assert node.has_parameter(p.name), p.name
            assert node.describe_parameter(p.name).read_only == p.read_only, p.name
        assert not node.set_parameters([Parameter('scale', value=[1.0, 1.0, 1.0])])[0].successful  # read-only
        assert node.set_parameters([Parameter('arm_angle', value=0.7)])[0].successful
        ros.wait_until(lambda: node.bridge.p.arm_angle == 0.7, 5.0, 'arm_angle applied')
