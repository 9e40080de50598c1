"""The built workspace: every package in the ament index, every executable where ros2 run looks, and runs.

Node executables are started as processes and must join the graph and exit 0 on SIGINT;
command-line tools must answer --help with exit status 0.
"""

import os
import subprocess

import pytest
from ament_index_python.packages import get_package_prefix, get_packages_with_prefixes

from pa10_msgs_py.testing import RosHarness, executable_path

pytestmark = pytest.mark.integration

PACKAGES = ('pa10_msgs_py', 'pa10_kinematics', 'pa10_dynamics', 'pa10_driver', 'pa10_teleop')

#: (package, executable, node name it creates)
NODES = [
    ('pa10_driver', 'driver', 'pa10_driver'),
    ('pa10_kinematics', 'ik_service', 'ik_service'),
    ('pa10_kinematics', 'servo', 'servo'),
    ('pa10_dynamics', 'computed_torque', 'computed_torque'),
    ('pa10_teleop', 'omni_sim', 'omni_sim'),
]
TOOLS = [
    ('pa10_msgs_py', 'record'),
    ('pa10_msgs_py', 'play'),
    ('pa10_driver', 'arcnet_emulator'),
    ('pa10_kinematics', 'urdf'),
]


def test_ament_index_lists_every_package():
    known = get_packages_with_prefixes()
    for pkg in PACKAGES:
        assert pkg in known, pkg
        assert os.path.isfile(os.path.join(get_package_prefix(pkg), 'share', pkg, 'package.xml'))


@pytest.mark.parametrize('package, executable', [(p, e) for p, e, _ in NODES] + TOOLS)
def test_executable_is_where_ros2_run_looks(package, executable):
    path = executable_path(package, executable)
    assert path == os.path.join(get_package_prefix(package), 'lib', package, executable)


@pytest.mark.parametrize('package, executable', TOOLS)
def test_tool_answers_help(package, executable):
    args = [] if executable == 'urdf' else ['--help']
    res = subprocess.run([executable_path(package, executable), *args], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip()


def test_every_node_joins_the_graph_and_exits_cleanly_on_sigint():
    with RosHarness() as ros:
        procs = {name: ros.run(pkg, exe) for pkg, exe, name in NODES}

        def joined():
            present = set(ros.node.get_node_names())
            return all(name in present for name in procs)

        ros.wait_until(joined, timeout=60.0, what=f'nodes {sorted(procs)} in the graph')
        for proc in procs.values():
            assert proc.alive(), proc.report()
    for proc in procs.values():
        assert proc.returncode == 0, proc.report()
