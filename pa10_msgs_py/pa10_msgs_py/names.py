"""Topic, service and frame names, joint names and QoS profiles of the PA10 suite.

Every node and every test imports its names and QoS from here, so that a stream is named and its
QoS chosen exactly once. Names are relative (no leading slash): they resolve in the node's namespace,
so ``ros2 run ... --ros-args -r __ns:=/left`` moves a whole arm.

QoS policy (style.md 6):

* state streams (``joint_states``, ``kinematic_state``, ``driver_state``, ``servo/status``) are published
  **reliable**, which serves reliable and best-effort subscribers alike (RViz, robot_state_publisher);
* high-rate command streams are subscribed **best-effort, depth 1**, which matches any publisher and
  never queues stale commands;
* ``robot_description`` is **transient local** (latched).
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

# --- Joints and frames -------------------------------------------------------------------------

#: ROS joint names, in DH order S1 S2 S3 E1 E2 W1 W2 (pa10_model.md section 1).
JOINT_NAMES: tuple[str, ...] = (
    'pa10_s1', 'pa10_s2', 'pa10_s3', 'pa10_e1', 'pa10_e2', 'pa10_w1', 'pa10_w2',
)
N_JOINTS = len(JOINT_NAMES)
BASE_FRAME = 'pa10_base_link'
FLANGE_FRAME = 'pa10_flange'

# --- Driver ------------------------------------------------------------------------------------

JOINT_STATES = 'joint_states'
DRIVER_STATE = 'driver_state'
DIAGNOSTICS = '/diagnostics'
ROBOT_DESCRIPTION = 'robot_description'
COMMAND_POSITION = 'command/position'
COMMAND_VELOCITY = 'command/velocity'
COMMAND_EFFORT = 'command/effort'
JOINT_TRAJECTORY = 'joint_trajectory'
SET_MODE = 'set_mode'
ENABLE = 'enable'
DISABLE = 'disable'
ESTOP = 'estop'
RESET = 'reset'

# --- Kinematics --------------------------------------------------------------------------------

SOLVE_IK = 'solve_ik'
KINEMATIC_STATE = 'kinematic_state'

# --- Servo -------------------------------------------------------------------------------------

SERVO_TWIST = 'servo/twist'
SERVO_JOINT_JOG = 'servo/joint_jog'
SERVO_POSE = 'servo/pose'
SERVO_ARM_ANGLE_RATE = 'servo/arm_angle_rate'
SERVO_STATUS = 'servo/status'
SERVO_PAUSE = 'servo/pause'

# --- Dynamics ----------------------------------------------------------------------------------

COMPUTED_TORQUE_REFERENCE = 'computed_torque/reference'
INVERSE_DYNAMICS = 'inverse_dynamics'
COMPUTED_TORQUE_STATUS = 'computed_torque/status'

# --- Teleoperation (Phantom Omni, CRTK names in omni_base, phantom_omni.md 3.11) -----------------

OMNI_NAMESPACE = 'omni'
OMNI_MEASURED_CP = 'omni/measured_cp'
OMNI_MEASURED_CV = 'omni/measured_cv'
OMNI_MEASURED_JS = 'omni/measured_js'
OMNI_BUTTON1 = 'omni/button1'
OMNI_BUTTON2 = 'omni/button2'
OMNI_SERVO_CF = 'omni/servo_cf'
OMNI_OPERATING_STATE = 'omni/operating_state'
OMNI_BASE_FRAME = 'omni_base'
#: The topics of each Omni driver family (the bridge's input profiles, the simulator's output
#: profiles; docs/phantom_omni.md): pose (PoseStamped), twist (TwistStamped, '' = none), joints
#: (JointState), buttons (one sensor_msgs/Joy per button with one message per edge, or one Joy that
#: carries both), force (WrenchStamped, the standard-message mirror where the family has its own
#: type), extra (a status Joy: omni_msgs state flags, geomagic_control joy).
OMNI_PROFILE_TOPICS: dict[str, dict] = {
    'crtk': {'pose': OMNI_MEASURED_CP, 'twist': OMNI_MEASURED_CV, 'joints': OMNI_MEASURED_JS,
             'buttons': (OMNI_BUTTON1, OMNI_BUTTON2), 'force': OMNI_SERVO_CF, 'extra': ''},
    'saw': {'pose': 'arm/measured_cp', 'twist': 'arm/measured_cv', 'joints': 'arm/measured_js',
            'buttons': ('arm/button1', 'arm/button2'), 'force': 'arm/servo_cf', 'extra': ''},
    'omni_msgs': {'pose': 'phantom/pose', 'twist': 'phantom/twist', 'joints': 'phantom/joint_states',
                  'buttons': ('phantom/button_joy',), 'force': 'phantom/force_feedback_wrench',
                  'extra': 'phantom/state_flags'},
    'geomagic_control': {'pose': 'Geomagic/pose', 'twist': '', 'joints': 'Geomagic/joint_states',
                         'buttons': ('Geomagic/button',), 'force': 'Geomagic/force_feedback_wrench',
                         'extra': 'Geomagic/joy'},
}
#: sawSensablePhantom's button topics after its 2025 rename (front = button 1, back = button 2).
SAW_RENAMED_BUTTONS = ('arm/front', 'arm/back')
#: The simulator's own topics and services: the force its motors apply, and the start of its script.
OMNI_SIM_APPLIED_FORCE = 'omni_sim/applied_force'
OMNI_SIM_START = 'omni_sim/start'
#: The teleop bridge: its status, engage/disengage (std_srvs/SetBool) and reset of FAULT (std_srvs/Trigger).
TELEOP_STATUS = 'teleop/status'
TELEOP_ENGAGE = 'teleop/engage'
TELEOP_RESET = 'teleop/reset'

# --- QoS ---------------------------------------------------------------------------------------

#: State streams: reliable, keep last 100, volatile. The depth is a 200 ms buffer at 500 Hz: with
#: depth 10 a recorder that stalled for ~20 ms on a loaded machine lost samples that the reliable
#: publisher had already dropped from its history.
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Subscribing to a state stream where every sample matters (recording, tests): reliable, deep queue.
STATE_RECORD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Subscribing to a high-rate command stream: best effort, depth 1 (matches any publisher; a late
#: command is replaced, never queued).
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

#: A controller's feedback (joint_states into a control loop): only the newest state matters, so
#: best effort, depth 1. With STATE_QOS's 100-deep queue a controller that fell behind for a moment
#: kept computing from states up to 200 ms old (measured: latency median 39 ms on a loaded machine).
FEEDBACK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

#: Publishing commands: reliable, so that both best-effort and reliable subscribers match.
COMMAND_PUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Trajectories and references are few and each one matters: reliable, keep last 10.
TRAJECTORY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Latched topics (robot_description): reliable, transient local, keep last 1.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: Every suite topic with its message type (the recorder's default topic set).
SUITE_TOPICS: dict[str, str] = {
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    DRIVER_STATE: 'pa10_msgs_py/msg/DriverState',
    ROBOT_DESCRIPTION: 'std_msgs/msg/String',
    COMMAND_POSITION: 'sensor_msgs/msg/JointState',
    COMMAND_VELOCITY: 'sensor_msgs/msg/JointState',
    COMMAND_EFFORT: 'sensor_msgs/msg/JointState',
    JOINT_TRAJECTORY: 'trajectory_msgs/msg/JointTrajectory',
    KINEMATIC_STATE: 'pa10_msgs_py/msg/KinematicState',
    SERVO_TWIST: 'geometry_msgs/msg/TwistStamped',
    SERVO_JOINT_JOG: 'sensor_msgs/msg/JointState',
    SERVO_POSE: 'geometry_msgs/msg/PoseStamped',
    SERVO_ARM_ANGLE_RATE: 'std_msgs/msg/Float64',
    SERVO_STATUS: 'pa10_msgs_py/msg/ServoStatus',
    COMPUTED_TORQUE_REFERENCE: 'trajectory_msgs/msg/JointTrajectory',
    COMPUTED_TORQUE_STATUS: 'diagnostic_msgs/msg/DiagnosticStatus',
    OMNI_MEASURED_CP: 'geometry_msgs/msg/PoseStamped',
    OMNI_BUTTON1: 'sensor_msgs/msg/Joy',
    OMNI_BUTTON2: 'sensor_msgs/msg/Joy',
    OMNI_SERVO_CF: 'geometry_msgs/msg/WrenchStamped',
}
