"""The ``ik_service`` node: analytic IK as a service, and the arm's kinematic state as a topic.

Interfaces (names from :mod:`pa10_msgs_py.names`, relative to the node's namespace):

* service ``solve_ik`` (``pa10_msgs_py/srv/SolveIK``): the request's ``target`` is the tool centre
  point in ``pa10_base_link`` (the flange itself with the default identity tool offset); the
  response carries ``positions`` (pa10_s1 ... pa10_w2, rad), the arm angle and configuration used,
  and the feasible arm-angle intervals of that configuration. Failures are
  ``error_code`` + ``message``, never an exception in the node (:func:`pa10_kinematics.ik.solve_ik`).
* subscribes ``joint_states`` (``sensor_msgs/JointState``, reliable) and publishes, for every valid
  message, ``kinematic_state`` (``pa10_msgs_py/msg/KinematicState``, reliable, same stamp). Invalid
  messages are counted and logged (throttled), never fatal.

Parameters: see :data:`SCHEMA` (``python -m pa10_kinematics.nodes.ik_service --params-md`` prints
the table).
"""

from __future__ import annotations

import math
import sys

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from pa10_kinematics.errors import IKCode, IKError, ModelError
from pa10_kinematics.ik import ARM_ANGLE_MODES, solve_ik
from pa10_kinematics.model import LENGTH_NAMES, available_presets, load_model, pose_matrix
from pa10_kinematics.state import NEAR_ELBOW, NEAR_SHOULDER, NEAR_WRIST, kinematic_summary
from pa10_msgs_py import names
from pa10_msgs_py.conversions import MessageError, joint_state_arrays, matrix_to_pose, pose_to_matrix
from pa10_msgs_py.msg import KinematicState
from pa10_msgs_py.node_main import run_node
from pa10_msgs_py.params import Param, declare, values
from pa10_msgs_py.srv import SolveIK

SCHEMA: tuple[Param, ...] = (
    Param('model_preset', 'pa10_7c', 'robot model preset (pa10_model.yaml)', read_only=True,
          choices=available_presets()),
    *(Param(n, 0.0, f'override of the preset length {n}; 0 keeps the preset value', 'm', (0.0, 5.0),
            read_only=True) for n in LENGTH_NAMES),
    Param('tool_xyz', [0.0, 0.0, 0.0], 'tool centre point in the flange frame; the request target is the '
          'TCP pose', 'm', (-5.0, 5.0), read_only=True),
    Param('tool_quat_xyzw', [0.0, 0.0, 0.0, 1.0], 'tool orientation in the flange frame (unit quaternion '
          'x, y, z, w)', '', (-1.0, 1.0), read_only=True),
    Param('quaternion_tolerance', 1e-3, 'largest |norm - 1| of a request orientation that is accepted (and '
          'normalised); larger, or a zero quaternion, is INVALID_INPUT', '', (0.0, 0.5)),
    Param('near_elbow_threshold', NEAR_ELBOW, 'near_elbow_singularity when |sin q4| is below this', '',
          (0.0, 1.0)),
    Param('near_wrist_threshold', NEAR_WRIST, 'near_wrist_singularity when |sin q6| is below this', '',
          (0.0, 1.0)),
    Param('near_shoulder_threshold', NEAR_SHOULDER, 'near_shoulder_singularity when the wrist centre is '
          'closer than this to the S1 axis', 'm', (0.0, 2.0)),
    Param('publish_kinematic_state', True, 'compute kinematic_state from joint_states', read_only=True),
)


class IKServiceNode(Node):
    """Serves ``solve_ik`` and publishes ``kinematic_state`` (thin layer over the ROS-free core)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('ik_service', **kwargs)
        declare(self, SCHEMA)
        cfg = values(self, SCHEMA)
        overrides = {n: cfg[n] for n in LENGTH_NAMES if cfg[n] > 0.0}
        try:
            tool = pose_matrix(cfg['tool_xyz'], cfg['tool_quat_xyzw'])
            self.model = load_model(cfg['model_preset'], tool=tool, **overrides)
        except ModelError as exc:
            raise ModelError(f'ik_service: invalid model parameters: {exc}') from exc
        self._tool_inv = np.linalg.inv(self.model.tool)
        self._tool_identity = bool(np.allclose(self.model.tool, np.eye(4), atol=0.0))
        self.rejected_requests = 0
        self.rejected_joint_states = 0
        self.srv = self.create_service(SolveIK, names.SOLVE_IK, self._on_solve_ik)
        self.pub = None
        if cfg['publish_kinematic_state']:
            self.pub = self.create_publisher(KinematicState, names.KINEMATIC_STATE, names.STATE_QOS)
            self.sub = self.create_subscription(JointState, names.JOINT_STATES, self._on_joint_states,
                                                names.STATE_QOS)
        self.get_logger().info(
            f'ik_service ready: model {self.model.name} (d_bs={self.model.d_bs}, d_se={self.model.d_se}, '
            f'd_ew={self.model.d_ew}, d_wf={self.model.d_wf}), tool {"identity" if self._tool_identity else "set"}')

    # --- solve_ik -----------------------------------------------------------------------------

    def _on_solve_ik(self, request: SolveIK.Request, response: SolveIK.Response) -> SolveIK.Response:
        try:
            self._solve(request, response)
        except IKError as exc:
            self._fail(response, exc.code, exc.message)
            if exc.code == IKCode.INVALID_INPUT:
                self.rejected_requests += 1
        except Exception as exc:  # noqa: BLE001 - the service must answer, never crash the node
            self.get_logger().error(f'solve_ik: unexpected {type(exc).__name__}: {exc}')
            self._fail(response, IKCode.INVALID_INPUT, f'internal error: {type(exc).__name__}: {exc}')
        return response

    @staticmethod
    def _fail(response: SolveIK.Response, code: IKCode, message: str) -> None:
        response.success = False
        response.error_code = int(code)
        response.message = message
        response.positions = []

    def _solve(self, request: SolveIK.Request, response: SolveIK.Response) -> None:
        tol = float(self.get_parameter('quaternion_tolerance').value)
        try:
            T = pose_to_matrix(request.target, unit_tolerance=tol)
        except MessageError as exc:
            raise IKError(IKCode.INVALID_INPUT, f'target: {exc}') from exc
        if request.arm_angle_mode not in ARM_ANGLE_MODES:
            raise IKError(IKCode.INVALID_INPUT, f'unknown arm_angle_mode {request.arm_angle_mode}; expected '
                          + ', '.join(f'{k} ({v})' for k, v in ARM_ANGLE_MODES.items()))
        if request.arm_angle_mode == SolveIK.Request.FIXED and not math.isfinite(request.arm_angle):
            raise IKError(IKCode.INVALID_INPUT, f'arm_angle must be finite with FIXED, got {request.arm_angle}')
        seed = None
        if len(request.seed):
            if len(request.seed) != len(names.JOINT_NAMES):
                raise IKError(IKCode.INVALID_INPUT, f'seed: expected {len(names.JOINT_NAMES)} values '
                              f'({", ".join(names.JOINT_NAMES)}) or none, got {len(request.seed)}')
            seed = np.asarray(request.seed, dtype=float)
        if not self._tool_identity:
            T = T @ self._tool_inv  # target is the TCP: flange = T_tcp · tool⁻¹
        result = solve_ik(T, int(request.arm_angle_mode), float(request.arm_angle), int(request.configuration),
                          seed, self.model)
        sol = result.solution
        response.success = True
        response.error_code = int(IKCode.OK)
        response.message = (f'{ARM_ANGLE_MODES[request.arm_angle_mode]}: psi = {sol.psi:.6g} rad, '
                            f'configuration {sol.configuration}, limit margin {result.margin:.3g}')
        response.positions = [float(v) for v in sol.q]
        response.arm_angle = float(sol.psi)
        response.configuration = int(sol.configuration)
        response.feasible_arm_angles = [float(v) for ab in result.feasible for v in ab]

    # --- kinematic_state ------------------------------------------------------------------------

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            q, _, _ = joint_state_arrays(msg)
        except MessageError as exc:
            self.rejected_joint_states += 1
            self.get_logger().warning(f'joint_states rejected ({self.rejected_joint_states} so far): {exc}',
                                      throttle_duration_sec=5.0)
            return
        p = self.get_parameter
        s = kinematic_summary(q, self.model, float(p('near_elbow_threshold').value),
                              float(p('near_wrist_threshold').value), float(p('near_shoulder_threshold').value))
        out = KinematicState()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = self.model.base_frame
        out.positions = [float(v) for v in q]
        out.flange_pose = matrix_to_pose(s.flange)
        out.arm_angle = float(s.arm_angle)
        out.arm_angle_valid = s.arm_angle_valid
        out.configuration = s.configuration
        out.manipulability = s.manipulability
        out.condition_number = s.condition_number
        out.min_singular_value = float(s.singular_values[-1])
        out.near_elbow_singularity = s.near_elbow
        out.near_wrist_singularity = s.near_wrist
        out.near_shoulder_singularity = s.near_shoulder
        self.pub.publish(out)


def main(args: list[str] | None = None) -> int:
    """Run the node (``ros2 run pa10_kinematics ik_service``); exits 0 on Ctrl-C."""
    return run_node(IKServiceNode, args, schema=SCHEMA)


if __name__ == '__main__':
    sys.exit(main())
