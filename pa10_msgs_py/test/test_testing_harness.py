"""The launch-free harness itself: domains, in-process nodes, processes, bounded waits, teardown."""

import signal

import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_msgs.msg import String

from pa10_msgs_py import names
from pa10_msgs_py.testing import RosHarness, WaitTimeout, executable_path, reserved_domain_id, ros_args

pytestmark = pytest.mark.integration


def test_domain_ids_are_exclusive():
    with reserved_domain_id(seed=1) as a, reserved_domain_id(seed=1) as b:
        assert a != b and 1 <= a <= 232 and 1 <= b <= 232


def test_ros_args_match_ros2_run():
    args = ros_args({'rate': 500.0, 'on': True, 'gains': [1.0, 2.0], 'name': 'x'}, {'joint_states': 'js'},
                    node_name='n', namespace='/arm')
    assert args == ['--ros-args', '-p', 'rate:=500.0', '-p', 'on:=true', '-p', 'gains:=[1.0, 2.0]', '-p', 'name:=x',
                    '-r', 'joint_states:=js', '-r', '__node:=n', '-r', '__ns:=/arm']


def test_executable_lookup_errors_are_specific():
    assert executable_path('pa10_teleop', 'omni_sim').endswith('lib/pa10_teleop/omni_sim')
    with pytest.raises(FileNotFoundError, match='not found in the ament index'):
        executable_path('no_such_package', 'x')
    with pytest.raises(FileNotFoundError, match='no executable'):
        executable_path('pa10_teleop', 'no_such_exe')


def test_in_process_node_and_bounded_waits():
    with RosHarness() as ros:
        talker = ros.add_node(Node('talker', **ros.node_kwargs()))
        pub = talker.create_publisher(String, 'chatter', 10)
        heard = ros.collect('chatter', String)
        ros.wait_for_subscribers(pub, 1, timeout=10.0)
        for i in range(5):
            pub.publish(String(data=f'hello {i}'))
        msgs = heard.wait_for_count(5, timeout=10.0)
        assert [m.data for m in msgs] == [f'hello {i}' for i in range(5)]
        with pytest.raises(WaitTimeout, match='5 messages received on chatter'):
            heard.wait_for(lambda m: len(m) > 5, timeout=0.2)


def test_process_like_ros2_run_with_parameters_and_remap():
    with RosHarness() as ros:
        proc = ros.run('pa10_teleop', 'omni_sim', parameters={'rate': 200.0, 'radius': 0.02},
                       remappings={names.OMNI_MEASURED_CP: 'stylus'})
        poses = ros.collect('stylus', PoseStamped)
        first = poses.wait_for_message(timeout=15.0)
        assert first.header.frame_id == names.OMNI_BASE_FRAME
        poses.wait_for_count(50, timeout=10.0)
        ys = [m.pose.position.y for m in poses.snapshot()]
        assert max(abs(y) for y in ys) <= 0.02 + 1e-9
        assert proc.alive()
    assert proc.returncode == 0, proc.report()


def test_process_exit_code_reported_on_failure():
    with pytest.raises(AssertionError, match='exited with an error'):
        with RosHarness() as ros:
            proc = ros.run('pa10_teleop', 'omni_sim', parameters={'script': 'no_such_script'})
            ros.wait_until(lambda: not proc.alive(), timeout=15.0, what='omni_sim to refuse its parameters')
    assert proc.returncode not in (0, -signal.SIGINT)
    assert 'no_such_script' in proc.output()
