"""PA10-7C kinematics: the robot model, forward kinematics, Jacobian, arm angle and analytic IK.

Rule of the package: the core modules (everything outside ``nodes/``) never import ``rclpy``; they
are pure functions and small classes over numpy arrays, testable without ROS. The ROS node layer
lives in :mod:`pa10_kinematics.nodes` and only declares parameters, converts messages and calls the
core.

Frames: ``pa10_base_link`` (floor mount, z up) and ``pa10_flange``. Units: m, rad, s.
"""

from pa10_kinematics.errors import IKCode, IKError, InputError, ModelError, Pa10Error, SingularityError
from pa10_kinematics.ik import (
    IKRequestResult,
    IKSolution,
    feasible_arm_angles,
    ik,
    ik_all,
    ik_nearest,
    limit_margin,
    max_margin_arm_angle,
    solve_ik,
    wrap_to_limits,
)
from pa10_kinematics.ik_batch import IKBatchResult, ik_batch, ik_batch_all, ik_path
from pa10_kinematics.kinematics import (
    arm_angle,
    configuration_from_index,
    configuration_index,
    fk,
    fk_tool,
    frames,
    global_configuration,
    jacobian,
    manipulability,
    rotation_error,
    wrist_centre,
)
from pa10_kinematics.model import (
    DynamicParameters,
    Pa10Model,
    available_dynamic_sets,
    available_presets,
    default_model,
    load_dynamic_parameters,
    load_model,
)
from pa10_kinematics.servo import (
    CommandKind,
    Servo,
    ServoCode,
    ServoCommand,
    ServoOutput,
    ServoParams,
    dls_velocity,
    thesis_velocity,
)
from pa10_kinematics.servo_kinematics import ServoKinematics, servo_kinematics

__all__ = [
    'DynamicParameters', 'InputError', 'ModelError', 'Pa10Error', 'Pa10Model', 'SingularityError',
    'arm_angle', 'available_dynamic_sets', 'available_presets', 'configuration_from_index',
    'configuration_index', 'default_model', 'fk', 'fk_tool', 'frames', 'global_configuration',
    'jacobian', 'load_dynamic_parameters', 'load_model', 'manipulability', 'rotation_error',
    'wrist_centre',
    # analytic IK (ik.py, ik_batch.py)
    'IKBatchResult', 'IKCode', 'IKError', 'IKRequestResult', 'IKSolution', 'feasible_arm_angles', 'ik', 'ik_all',
    'ik_batch', 'ik_batch_all', 'ik_nearest', 'ik_path', 'limit_margin', 'max_margin_arm_angle', 'solve_ik',
    'wrap_to_limits',
    # velocity-level servo (servo.py, servo_kinematics.py)
    'CommandKind', 'Servo', 'ServoCode', 'ServoCommand', 'ServoKinematics', 'ServoOutput', 'ServoParams',
    'dls_velocity', 'servo_kinematics', 'thesis_velocity',
]
