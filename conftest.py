"""Workspace-wide pytest set-up.

Import the installed suite packages before collection: pytest's importlib mode names a test module
after its path (``pa10_kinematics.test.test_model``) and would otherwise create an empty namespace
module ``pa10_kinematics`` from the source folder, shadowing the installed package.
"""

import os

import pa10_driver  # noqa: F401
import pa10_dynamics  # noqa: F401
import pa10_kinematics  # noqa: F401
import pa10_msgs_py  # noqa: F401
import pa10_teleop  # noqa: F401

# Nothing in the tests may leave this machine.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

