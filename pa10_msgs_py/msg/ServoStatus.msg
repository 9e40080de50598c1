# Status of the servo node, published every servo cycle.

uint8 OK=0
uint8 DECELERATE_FOR_SINGULARITY=1
uint8 HALT_FOR_SINGULARITY=2
uint8 LEAVING_SINGULARITY=3
uint8 JOINT_LIMIT=4
uint8 COMMAND_TIMEOUT=5
uint8 PAUSED=6
uint8 INVALID_COMMAND=7
uint8 IDLE=8
uint8 NO_JOINT_STATE=9

std_msgs/Header header
uint8 code
string message
# Which input drives the motion: "twist", "joint_jog", "pose", "arm_angle_rate" or "".
string active_input
float64 condition_number
# Arm angle of the commanded state [rad] and the arm angle being held [rad].
float64 arm_angle
float64 arm_angle_target
# Velocity scale applied for singularity and joint-limit proximity (0..1).
float64 velocity_scale
# Position and orientation error against the motion's reference pose [m, rad].
float64 position_error
float64 orientation_error
uint64 invalid_commands
